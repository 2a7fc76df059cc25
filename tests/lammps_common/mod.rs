//! Shared support of the LAMMPS tests of the pair and coupling styles (feature `lammps`): the
//! plugin to test (refused when older than its sources), a LAMMPS with it loaded, scratch
//! folders, and `lmp` under the `mpich` wheel's `mpirun` as a subprocess for multi-rank runs.
//! Everything here fails loudly, never skips, when LAMMPS or the plugin is missing.
#![allow(dead_code)]

use rbc::lammps::driver::Lammps;
use rbc::Vec3;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The plugin to test: `$RBC_LAMMPS_PLUGIN`, or `target/<profile>/librbc_lammps_plugin.so`
/// next to this test's `deps/` folder. `cargo test` does not build it (scripts/test.sh does), so
/// a plugin older than the sources it is built from is refused rather than tested.
pub fn plugin_path() -> PathBuf {
    if let Some(p) = std::env::var_os("RBC_LAMMPS_PLUGIN") {
        return p.into();
    }
    let exe = std::env::current_exe().expect("test executable path");
    let path = exe.parent().and_then(Path::parent).expect("target/<profile>/deps").join("librbc_lammps_plugin.so");
    let build = "cargo build --profile test -p rbc-lammps-plugin (scripts/test.sh does it)";
    let built = std::fs::metadata(&path)
        .and_then(|m| m.modified())
        .unwrap_or_else(|_| panic!("no LAMMPS plugin at {}: build it with {build}", path.display()));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut newest = (std::time::SystemTime::UNIX_EPOCH, PathBuf::new());
    for dir in ["src", "lammps-plugin"] {
        newest_source(&root.join(dir), &mut newest);
    }
    assert!(built >= newest.0, "the plugin {} is older than {}: rebuild it with {build}", path.display(), newest.1.display());
    path
}

/// The most recently modified source file (.rs, .cpp, .h) under `dir`.
fn newest_source(dir: &Path, newest: &mut (std::time::SystemTime, PathBuf)) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            newest_source(&path, newest);
        } else if matches!(path.extension().and_then(|e| e.to_str()), Some("rs" | "cpp" | "h")) {
            let modified = entry.metadata().and_then(|m| m.modified()).unwrap();
            if modified > newest.0 {
                *newest = (modified, path);
            }
        }
    }
}

/// A quiet in-process LAMMPS with the plugin loaded and `styles` checked to exist.
pub fn lammps(styles: &[(&str, &str)]) -> Lammps {
    let mut lmp = Lammps::open(&["-screen", "none", "-log", "none", "-nocite"])
        .unwrap_or_else(|e| panic!("LAMMPS did not start: {e}"));
    lmp.load_plugin(&plugin_path(), styles).unwrap_or_else(|e| panic!("{e}"));
    lmp
}

/// Runs `script`, panicking with LAMMPS's message on failure.
pub fn run(lmp: &mut Lammps, script: &str) {
    lmp.commands(script).unwrap_or_else(|e| panic!("{e}"));
}

/// A fresh folder `target/tmp/<suite>/<name>`.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(suite).join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The virtual environment of scripts/setup-lammps.sh (`$LAMMPS_PREFIX`, relative to the
/// workspace root, or `.venv`), as the build scripts find it.
fn prefix() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.join(std::env::var_os("LAMMPS_PREFIX").unwrap_or_else(|| ".venv".into()))
}

/// The wheel's `lmp` binary, which must exist.
pub fn lmp_binary() -> PathBuf {
    let lmp = prefix().join("bin").join("lmp");
    assert!(lmp.is_file(), "{} is missing: run `bash scripts/setup-lammps.sh`", lmp.display());
    lmp
}

/// Runs the deck `input` (in its folder) with `lmp` on `ranks` MPI ranks under the `mpich`
/// wheel's `mpirun`, with the plugin on `LAMMPS_PLUGIN_PATH`; returns the screen output, or
/// panics with it when LAMMPS fails.
pub fn mpirun_lmp(ranks: usize, input: &Path) -> String {
    let bin = prefix().join("bin");
    let (mpirun, lmp) = (bin.join("mpirun"), bin.join("lmp"));
    for exe in [&mpirun, &lmp] {
        assert!(exe.is_file(), "{} is missing: run `bash scripts/setup-lammps.sh`", exe.display());
    }
    let plugin = plugin_path();
    let out = Command::new(&mpirun)
        .args(["-np", &ranks.to_string()])
        .arg(&lmp)
        .args(["-in", input.file_name().unwrap().to_str().unwrap(), "-log", "none", "-nocite"])
        .current_dir(input.parent().unwrap())
        .env("LAMMPS_PLUGIN_PATH", plugin.parent().unwrap())
        .output()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", mpirun.display()));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && !text.contains("ERROR"), "mpirun -np {ranks} lmp -in {} failed:\n{text}", input.display());
    text
}

/// The value after `key` on the line of `output` that starts with `key` (e.g. a deck's
/// `print "E0 ..."`).
pub fn printed(output: &str, key: &str) -> f64 {
    let line = output
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no line starting with {key:?} in the LAMMPS output:\n{output}"));
    line[key.len()..].trim().parse().unwrap_or_else(|e| panic!("{line:?}: {e}"))
}

/// Largest difference between two vector sets relative to the largest component of `b`.
pub fn max_relative(a: &[rbc::Vec3], b: &[rbc::Vec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().flat_map(|v| v.iter()).fold(0.0f64, |m, c| m.max(c.abs()));
    assert!(scale > 0.0, "all zero: the comparison would be vacuous");
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max) / scale
}

/// The value of a LAMMPS immediate expression such as `f_ID[1]` or `v_name`, which the library
/// API's thermo look-up does not evaluate: printed with all digits to a file and read back.
pub fn evaluate(lmp: &mut Lammps, expression: &str) -> f64 {
    let dir = scratch("lammps_common", "evaluate");
    let file = dir.join(format!("{}-{:?}.txt", std::process::id(), std::thread::current().id()));
    run(lmp, &format!("print \"$({expression}:%.17g)\" file {} screen no", file.display()));
    let text = std::fs::read_to_string(&file).unwrap();
    text.trim().parse().unwrap_or_else(|e| panic!("{expression} = {text:?}: {e}"))
}

/// `|a - b| / |b|`.
pub fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Each virial component within `tol` of the largest component of `want`.
pub fn assert_virial(got: &[f64; 6], want: &[f64; 6], tol: f64, what: &str) {
    let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    for k in 0..6 {
        assert!((got[k] - want[k]).abs() <= tol * scale, "{what}: virial[{k}] {} vs native {}", got[k], want[k]);
    }
}

/// The three columns after the id of a `write_dump ... custom id c1 c2 c3` file, in file order.
pub fn read_dump(path: &Path) -> Vec<Vec3> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(9)
        .map(|l| {
            let c: Vec<f64> = l.split_whitespace().skip(1).map(|w| w.parse().unwrap()).collect();
            Vec3::new(c[0], c[1], c[2])
        })
        .collect()
}
