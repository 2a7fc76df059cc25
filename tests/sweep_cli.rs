//! `rbc sweep` runs a grid of setups of a scene for the same simulated time and compares each
//! setup's observable with the finest one's (docs/sweep.md). The sweeps here are tiny (a few
//! tens of steps of a small cell), so the numbers are not physics; what is checked is what the
//! command promises: the columns, the grid, the same simulated time, the deviation's
//! definition, determinism, and clear refusals of bad flags.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const DYNAMIC_COLUMNS: &str = "nv,dt_model,dt_s,steps,simulated_time_s,build_wall_s,run_wall_s,wall_s_per_simulated_s,\
height_rms_nm,height_rms_error_nm,deviation_nm,deviation_error_nm,relative_deviation,reference";
const QUASI_STATIC_COLUMNS: &str = "nv,ftol_model,iterations,build_wall_s,run_wall_s,wall_s,\
axial_diameter_um,axial_diameter_error_um,deviation_um,deviation_error_um,relative_deviation,reference";

fn out_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rbc-sweep-{name}-{}", std::process::id()))
}

fn rbc_sweep(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rbc")).arg("sweep").args(args).arg("-o").arg(dir).output().expect("run rbc")
}

fn succeeded(out: &Output) {
    assert!(out.status.success(), "rbc sweep failed:\n{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
}

/// The CSV's column line and its rows, each cell as written (to compare exactly) and parsed.
fn csv(dir: &Path) -> (String, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("sweep.csv")).expect("sweep.csv");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().expect("a column line").to_string();
    (header, lines.map(|l| l.split(',').map(String::from).collect()).collect())
}

fn column(header: &str, rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let k = header.split(',').position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[k].parse().unwrap()).collect()
}

fn raw(header: &str, rows: &[Vec<String>], name: &str) -> Vec<String> {
    let k = header.split(',').position(|c| c == name).unwrap();
    rows.iter().map(|r| r[k].clone()).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-7 * a.abs().max(b.abs()) + 1e-12
}

/// Two resolutions of the fluctuations scene: the documented columns, one row per setup in grid
/// order, the same simulated time, the finest as reference, and the deviation and its error as
/// defined (computed here from the CSV's own values).
#[test]
fn a_tiny_sweep_writes_the_documented_columns() {
    let dir = out_dir("tiny");
    let out = rbc_sweep(&["fluctuations", "--nv", "100,150", "--steps", "20", "--samples", "10"], &dir);
    succeeded(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("[1/2] Nv = 100") && stderr.contains("[2/2] Nv = 150") && stderr.contains("100.0 %"), "no progress lines:\n{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.lines().any(|l| l.trim_start().starts_with("150") && l.ends_with("reference")), "no reference row in the table:\n{stdout}");

    let (header, rows) = csv(&dir);
    assert_eq!(header, DYNAMIC_COLUMNS);
    assert_eq!(rows.len(), 2);
    let col = |name| column(&header, &rows, name);
    assert!(rows.iter().flatten().all(|c| c.parse::<f64>().unwrap().is_finite()), "{rows:?}");
    assert_eq!(col("nv"), [100.0, 150.0]);
    assert_eq!(col("reference"), [0.0, 1.0], "the larger Nv is the reference");
    assert_eq!(col("steps"), [20.0, 20.0]);
    let (time, dt_s, steps) = (col("simulated_time_s"), col("dt_s"), col("steps"));
    assert_eq!(time[0], time[1]);
    assert!(close(time[0], dt_s[0] * steps[0]), "{time:?} {dt_s:?}");
    let (run, cost) = (col("run_wall_s"), col("wall_s_per_simulated_s"));
    assert!(close(cost[0], run[0] / time[0]) && close(cost[1], run[1] / time[1]));
    let (value, error, deviation, deviation_error) = (col("height_rms_nm"), col("height_rms_error_nm"), col("deviation_nm"), col("deviation_error_nm"));
    assert!(value.iter().all(|v| *v > 0.0) && error.iter().all(|e| *e > 0.0), "{value:?} ± {error:?}");
    // The CSV's 9 significant digits of each value bound the difference's precision.
    assert!((deviation[0] - (value[0] - value[1])).abs() <= 1e-8 * value[0].max(value[1]), "{deviation:?} against {value:?}");
    assert!(close(deviation_error[0], error[0].hypot(error[1])));
    assert!(close(col("relative_deviation")[0], deviation[0] / value[1]));
    let png = std::fs::read(dir.join("sweep.png")).expect("sweep.png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The same setup run twice with the scene's seed gives bit-identical observables, so its
/// deviation from the reference (its first run) is exactly zero; half the timestep runs twice
/// the steps over the same simulated time and gives a different value.
#[test]
fn a_repeated_setup_deviates_by_exactly_zero_and_another_timestep_does_not() {
    let dir = out_dir("repeat");
    let out = rbc_sweep(&["fluctuations", "--nv", "100", "--dt-factor", "0.5,0.5,1", "--steps", "20", "--samples", "10"], &dir);
    succeeded(&out);
    let (header, rows) = csv(&dir);
    assert_eq!(header, DYNAMIC_COLUMNS);
    assert_eq!(column(&header, &rows, "reference"), [1.0, 0.0, 0.0], "the first of the two smallest Δt is the reference");
    assert_eq!(column(&header, &rows, "steps"), [40.0, 40.0, 20.0]);
    let time = column(&header, &rows, "simulated_time_s");
    assert!(time.iter().all(|t| *t == time[0]), "{time:?}");
    let value = raw(&header, &rows, "height_rms_nm");
    assert_eq!(value[0], value[1], "the repeated run differs");
    let deviation = column(&header, &rows, "deviation_nm");
    assert_eq!(deviation[1], 0.0);
    assert!(deviation[2] != 0.0 && deviation[2].is_finite(), "Δt made no difference: {deviation:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A quasi-static scene sweeps Nv and the minimisation's tolerance ftol, with its own columns:
/// FIRE iterations instead of steps, the whole wall time instead of a cost per simulated second.
#[test]
fn a_quasi_static_sweep_reports_iterations_and_wall_time() {
    let dir = out_dir("quasi-static");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/stretching.toml")).unwrap();
    let forces = text.lines().find(|l| l.starts_with("forces =")).expect("a forces line").to_string();
    let scene = dir.join("two-forces.toml");
    std::fs::write(&scene, text.replace(&forces, "forces = [0.0, 10.0]")).unwrap();
    let out = rbc_sweep(&[scene.to_str().unwrap(), "--nv", "100", "--ftol", "1e-2,1e-3", "--steps", "30"], &dir);
    succeeded(&out);
    let (header, rows) = csv(&dir);
    assert_eq!(header, QUASI_STATIC_COLUMNS);
    assert_eq!(column(&header, &rows, "ftol_model"), [1e-2, 1e-3]);
    assert_eq!(column(&header, &rows, "reference"), [0.0, 1.0], "the smaller ftol is the reference");
    for (iterations, wall) in column(&header, &rows, "iterations").iter().zip(column(&header, &rows, "wall_s")) {
        assert!(*iterations >= 2.0 && *iterations <= 2.0 * 30.0, "two stages of at most 30 iterations: {iterations}");
        assert!(wall > 0.0);
    }
    let diameter = column(&header, &rows, "axial_diameter_um");
    assert!(diameter.iter().all(|d| *d > 5.0 && *d < 12.0), "an axial diameter of a 7.8 µm cell: {diameter:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad flags are refused before anything runs, each with a message naming what is wrong.
#[test]
fn bad_flags_are_refused_with_clear_errors() {
    let dir = out_dir("bad");
    let cases: [(&[&str], &str); 8] = [
        (&["fluctuations", "--nv", ""], "an empty list"),
        (&["fluctuations", "--nv", "500,"], "cannot parse integer from empty string"),
        (&["fluctuations", "--dt", "-1e-4"], "--dt: -0.0001 is not a positive timestep"),
        (&["fluctuations", "--dt-factor", "1,0"], "--dt-factor: 0 is not a positive multiple"),
        (&["fluctuations", "--nv", "100,5"], "cell.nv: 5 vertices: at least 12 are needed"),
        (&["fluctuations", "--ftol", "1e-3"], "--ftol: fluctuations is dynamic"),
        (&["stretching", "--dt", "1e-4"], "--dt: stretching is quasi-static"),
        (&["tank-treading", "--time", "0"], "--time: 0 s is not a positive simulated time"),
    ];
    for (args, message) in cases {
        let out = rbc_sweep(args, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(message), "{args:?}: expected {message:?} in\n{stderr}");
        assert!(!stderr.contains("[1/"), "{args:?}: a setup ran before the refusal");
    }
    assert!(!dir.exists(), "a refused sweep wrote {}", dir.display());
}
