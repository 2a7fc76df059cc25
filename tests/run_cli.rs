//! `rbc run` runs a scene to completion and writes what it promises.

use std::process::Command;

fn rbc(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rbc")).args(args).arg("-o").arg(dir).output().expect("run rbc")
}

fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines().filter(|l| !l.starts_with('#')).skip(1).map(|r| r.split(',').map(|c| c.parse().unwrap()).collect()).collect()
}

#[test]
fn rbc_run_without_a_scene_runs_the_default_and_writes_every_output() {
    let dir = std::env::temp_dir().join(format!("rbc-run-test-{}", std::process::id()));
    let out = rbc(&["run", "--steps", "60"], &dir);
    assert!(out.status.success(), "rbc run failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("100.0 %"), "no progress line");
    let observables = std::fs::read_to_string(dir.join("observables.csv")).unwrap();
    assert!(observables.lines().any(|l| l.starts_with("step,time_s,top_height_nm,height_rms_nm")), "{observables}");
    let o = rows(&observables);
    assert_eq!(o.len(), 1 + 60 / 20, "the start and one row per 20 steps");
    assert!(o.iter().flatten().all(|v| v.is_finite()));
    let t = rows(&std::fs::read_to_string(dir.join("thermo.csv")).unwrap());
    assert_eq!(t.len(), o.len());
    for row in &t {
        assert!(row.iter().all(|c| c.is_finite()), "{row:?}");
        // Area and volume ratios stay at their constraints; nothing leaks.
        assert!((row[13] - 1.0).abs() < 0.01 && (row[14] - 1.0).abs() < 0.01, "{row:?}");
        assert_eq!(row[17], 0.0, "leaked particles: {row:?}");
    }
    let traj = std::fs::read_to_string(dir.join("traj.lammpstrj")).unwrap();
    assert_eq!(traj.lines().filter(|l| *l == "ITEM: TIMESTEP").count(), 2, "frames at step 0 and at the last step, 60 (the dump interval is 100)");
    assert_eq!(traj.lines().nth(3), Some("1000"), "1000 membrane particles per frame");
    let png = std::fs::read(dir.join("fluctuations.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rbc_run_refuses_a_missing_plugin_and_an_unknown_scene() {
    let dir = std::env::temp_dir().join(format!("rbc-run-lammps-{}", std::process::id()));
    let out = rbc(&["run", "fluctuations", "--engine", "lammps", "--plugin", "/no/such/plugin.so"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("no LAMMPS plugin at /no/such/plugin.so") || err.contains("built without LAMMPS"), "{err}");
    let out = rbc(&["run", "no-such-scene"], &dir);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("not a built-in scene"));
}

/// `rbc mesh --lammps-data` writes a two-component cell on the mesh: 2 Nv atoms, the
/// cytoskeleton springs and both networks' viscous bonds (3 E), the bilayer triangles
/// (F = 2 Nv − 4) and a dihedral per edge (E = 3 Nv − 6), with reference positions.
#[test]
fn rbc_mesh_writes_a_cell_data_file() {
    let path = std::env::temp_dir().join(format!("rbc-mesh-{}.data", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_rbc")).args(["mesh", "--nv", "120", "--lammps-data"]).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&path).unwrap();
    let (nv, edges, faces) = (120, 3 * 120 - 6, 2 * 120 - 4);
    for header in [format!("{} atoms", 2 * nv), format!("{} bonds", 3 * edges), format!("{faces} angles"), format!("{edges} dihedrals")] {
        assert!(text.lines().any(|l| l.trim() == header), "no `{header}` in the header");
    }
    assert!(text.contains("\nrbc_xref\n") && text.contains("\nrbc_link\n"));
    let _ = std::fs::remove_file(&path);
}
