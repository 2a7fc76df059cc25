//! `rbc run` runs a scene to completion and writes what it promises.

use std::process::Command;

fn rbc(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rbc")).args(args).arg("-o").arg(dir).output().expect("run rbc")
}

fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines().filter(|l| !l.starts_with('#')).skip(1).map(|r| r.split(',').map(|c| c.parse().unwrap()).collect()).collect()
}

#[test]
fn rbc_run_of_a_dynamic_scene_writes_every_output() {
    let dir = std::env::temp_dir().join(format!("rbc-run-test-{}", std::process::id()));
    let out = rbc(&["run", "fluctuations", "--steps", "60", "--set", "run.thermo_every=20", "--set", "run.dump_every=100"], &dir);
    assert!(out.status.success(), "rbc run failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("100.0 %"), "no progress line");
    let observables = std::fs::read_to_string(dir.join("observables.csv")).unwrap();
    assert!(observables.lines().any(|l| l.starts_with("step,time_s,top_height_nm,height_rms_nm")), "{observables}");
    let o = rows(&observables);
    assert_eq!(o.len(), 1 + 60 / 20, "the start and one row per 20 steps");
    assert!(o.iter().flatten().all(|v| v.is_finite()));
    let t = rows(&std::fs::read_to_string(dir.join("thermo.csv")).unwrap());
    assert_eq!(t.len(), o.len());
    let column = |name: &str| rbc::observe::thermo::COLUMNS.iter().position(|c| *c == name).unwrap();
    for row in &t {
        assert!(row.iter().all(|c| c.is_finite()), "{row:?}");
        // Area and volume ratios stay at their constraints; nothing leaks.
        assert!((row[column("area_ratio")] - 1.0).abs() < 0.01 && (row[column("volume_ratio")] - 1.0).abs() < 0.01, "{row:?}");
        assert_eq!(row[column("leaked")], 0.0, "leaked particles: {row:?}");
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

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// A stage that stops at its iteration limit is recorded, not fatal: every stage has its row in
/// observables.csv, its entry in summary.json and its point in the plot; the command exits
/// non-zero naming the stage that did not converge. Here ftol = 0.05 model units: the
/// unloaded stage gets there within 600 FIRE iterations, the 25-pN stage not (its residual is
/// still about 0.3 after 600).
#[test]
fn a_stage_that_cannot_converge_is_recorded_and_the_run_fails_naming_it() {
    let dir = std::env::temp_dir().join(format!("rbc-run-unconverged-{}", std::process::id()));
    let sets = ["cell.nv=300", "experiment.forces=[0,25]", "run.minimize.ftol=0.05", "run.minimize.maxiter=600"];
    let mut args = vec!["run", "stretching"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let out = rbc(&args, &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a stage did not converge, yet rbc run succeeded");
    assert!(err.contains("1 of 2 stages did not converge") && err.contains("stage 2 (F = 25 pN): max iterations after 600 iterations"), "{err}");
    assert!(!err.contains("stage 1 (F = 0 pN)"), "stage 1 converged: {err}");
    let o = rows(&std::fs::read_to_string(dir.join("observables.csv")).unwrap());
    assert_eq!(o.len(), 2, "both stages are in the CSV");
    let converged: Vec<f64> = o.iter().map(|r| *r.last().unwrap()).collect();
    assert_eq!(converged, [1.0, 0.0]);
    assert!(o[1][6] > 0.05, "the residual of stage 2 is in the CSV: {:?}", o[1]);
    let summary = json(&dir.join("summary.json"));
    let stages = summary["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 2);
    assert_eq!((stages[0]["converged"].as_bool(), stages[1]["converged"].as_bool()), (Some(true), Some(false)));
    assert_eq!(stages[1]["stop"], "max iterations");
    assert!(stages[1]["residual_force_model"].as_f64().unwrap() > 0.05);
    assert!(stages[0]["axial_diameter_um"].as_f64().unwrap() > 7.0 && stages[1]["axial_diameter_um"].as_f64().is_some());
    assert_eq!(summary["converged"], false);
    assert!(std::fs::read_to_string(dir.join("summary.txt")).unwrap().contains("F = 25 pN: axial diameter") );
    assert_eq!(&std::fs::read(dir.join("stretching.png")).unwrap()[..4], b"\x89PNG");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// summary.json of a dynamic run: the scene, the engine, Nv, the wall time and the headline
/// numbers; and a new run into the folder removes what an earlier run left there.
#[test]
fn every_run_writes_summary_json_and_clears_the_last_runs_outputs() {
    let dir = std::env::temp_dir().join(format!("rbc-run-summary-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(".rbc-run-outputs"), "stretching.png\nprofiles.csv\n").unwrap();
    for stale in ["stretching.png", "profiles.csv", "keep.txt"] {
        std::fs::write(dir.join(stale), "from an earlier run").unwrap();
    }
    let out = rbc(&["run", "fluctuations", "--steps", "40", "--set", "run.thermo_every=20"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!dir.join("stretching.png").exists() && !dir.join("profiles.csv").exists(), "the earlier run's outputs are gone");
    assert!(dir.join("keep.txt").exists(), "files no run wrote stay");
    let s = json(&dir.join("summary.json"));
    assert_eq!((s["scene"].as_str(), s["engine"].as_str(), s["nv"].as_u64()), (Some("fluctuations"), Some("native"), Some(500)));
    assert!(s["wall_s"].as_f64().unwrap() > 0.0);
    let rms = s["headline"]["height_rms_nm"].as_f64().unwrap();
    assert!(rms > 0.0 && rms.is_finite(), "{s}");
    let manifest = std::fs::read_to_string(dir.join(".rbc-run-outputs")).unwrap();
    assert!(manifest.lines().any(|l| l == "summary.json") && manifest.lines().any(|l| l == "fluctuations.png"), "{manifest}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The first run a newcomer sees (README, "First run"): `rbc run` without a scene is the
/// built-in stretching scene; every stage reaches the scene's force tolerance (its own
/// convergence criterion), and the README quotes its output exactly as the program prints it
/// (the header line, the result lines and the files, all but the wall time).
#[test]
fn the_default_run_converges_and_the_readme_quotes_its_output() {
    let dir = std::env::temp_dir().join(format!("rbc-run-default-{}", std::process::id()));
    let out = rbc(&["run"], &dir);
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "rbc run failed: {stderr}");
    let s = json(&dir.join("summary.json"));
    assert_eq!(s["scene"].as_str(), Some("stretching"), "{s}");
    assert_eq!(s["converged"].as_bool(), Some(true), "{s}");
    let ftol = s["ftol_model"].as_f64().unwrap();
    let stages = s["stages"].as_array().unwrap();
    assert_eq!(stages.len() as u64, s["stages_planned"].as_u64().unwrap());
    for stage in stages {
        assert_eq!(stage["converged"].as_bool(), Some(true), "{stage}");
        assert!(stage["residual_force_model"].as_f64().unwrap() < ftol, "{stage}");
    }

    // What the program printed, as the README shows it: the header (stderr's first line),
    // then stdout, with this test's output folder written as the default one and the wall
    // time of the last line left out.
    let without_time = |line: &str| line.rfind(" (").map_or(line.to_string(), |k| line[..k].to_string());
    let mut printed: Vec<String> = vec![stderr.lines().next().unwrap_or_default().to_string()];
    printed.extend(stdout.lines().map(|l| l.replace(&format!("{}/", dir.display()), "out/stretching/")));
    let last = printed.len() - 1;
    printed[last] = without_time(&printed[last]);

    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let block = readme
        .split("<!-- first-run -->")
        .nth(1)
        .and_then(|rest| rest.split("<!-- /first-run -->").next())
        .expect("README.md has a <!-- first-run --> ... <!-- /first-run --> block");
    let mut quoted: Vec<String> =
        block.lines().skip_while(|l| !l.starts_with("$ cargo run --release -- run")).skip(1).take_while(|l| !l.starts_with("```")).map(String::from).collect();
    let last = quoted.len().saturating_sub(1);
    if let Some(l) = quoted.get_mut(last) {
        *l = without_time(l);
    }
    assert_eq!(quoted, printed, "README.md's first run is not what `rbc run` prints now: rerun `cargo run --release -- run` and paste its output");
    std::fs::remove_dir_all(&dir).unwrap();
}
