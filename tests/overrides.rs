//! `--set KEY=VALUE` overrides of a scene (rbc run|gen|check|sweep): applied to the scene's TOML
//! before validation, validated like the file, errors naming the override.

use rbc::scene::{Override, SceneError, SourcedScene};
use rbc::scene::spec::Experiment;
use std::process::Command;

fn load(name: &str, sets: &[&str]) -> Result<SourcedScene, SceneError> {
    let overrides: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    SourcedScene::load_with(name, &overrides)
}

#[test]
fn overrides_change_numbers_lists_strings_and_inline_tables() {
    let s = load("stretching", &["cell.nv=300", "experiment.forces=[0, 50, 100]", "cell.model=one-component", "cell.coupling_stiffness=", "run.minimize.ftol=2e-3"]).unwrap();
    assert_eq!(s.scene.cell.nv, Some(300));
    match &s.scene.experiment {
        Experiment::Stretching { forces, .. } => assert_eq!(forces, &[0.0, 50.0, 100.0]),
        other => panic!("{other:?}"),
    }
    assert_eq!(s.scene.cell.model, rbc::scene::spec::CellModel::OneComponent);
    assert_eq!(s.scene.cell.coupling_stiffness, None, "an empty value removes the key");
    let m = s.scene.run.minimize.unwrap();
    assert_eq!((m.ftol, m.maxiter, m.tmax), (2e-3, 50000, 5.0), "a key inside an inline table keeps its neighbours");
    // Applied in order: the later one wins.
    assert_eq!(load("stretching", &["cell.nv=300", "cell.nv=400"]).unwrap().scene.cell.nv, Some(400));
    // The same values in the file give the same scene.
    let text = include_str!("../scenes/stretching.toml").replace("nv = 500", "nv = 300");
    let from_file = SourcedScene::parse(&text, "edited", std::path::Path::new(".")).unwrap();
    assert_eq!(load("stretching", &["cell.nv=300"]).unwrap().scene, from_file.scene);
}

#[test]
fn a_refused_override_names_its_key() {
    let message = |sets: &[&str]| load("stretching", sets).unwrap_err().to_string();
    // Validation (a range), the parser (a type), an unknown key, a key under a number.
    for (sets, wanted) in [
        (&["run.minimize.ftol=-1"][..], "--set run.minimize.ftol=-1: run.minimize"),
        (&["cell.nv=\"many\""][..], "--set cell.nv=\"many\""),
        (&["cell.nvv=300"][..], "--set cell.nvv=300"),
        (&["cell.nv.x=3"][..], "--set cell.nv.x=3: `cell.nv` is a value (integer), not a table"),
        (&["cell.nv=300", "experiment.patch_diameter=0"][..], "--set experiment.patch_diameter=0"),
        (&["run.minimize.method=\"newton\""][..], "--set run.minimize.method=\"newton\""),
        (&["run.minimize.memory=0"][..], "memory = 0 must be from 1 to 1000"),
    ] {
        let m = message(sets);
        assert!(m.contains(wanted), "{sets:?}: {m}");
    }
    for (text, wanted) in [("cell.nv", "expected KEY=VALUE"), ("=3", "not a dotted key"), ("cell..nv=3", "not a dotted key"), ("cell.nv=[1,", "not a TOML value")] {
        let m = Override::parse(text).unwrap_err().to_string();
        assert!(m.starts_with(&format!("--set {text}")) && m.contains(wanted), "{text}: {m}");
    }
}

/// L-BFGS's line search needs forces that derive from the energy; the micropipette's suction
/// does not, so the scene refuses the method and says why.
#[test]
fn lbfgs_is_refused_where_a_force_has_no_energy() {
    let m = load("micropipette", &["run.minimize.method=\"lbfgs\""]).unwrap_err().to_string();
    assert!(m.contains("run.minimize") && m.contains("suction does not"), "{m}");
    let s = load("stretching", &["run.minimize.method=\"lbfgs\"", "run.minimize.memory=5"]).unwrap();
    let m = s.scene.run.minimize.unwrap();
    assert_eq!((m.method, m.memory), (rbc::scene::spec::MinimizeMethod::Lbfgs, 5));
}

#[test]
fn every_scene_command_takes_set() {
    let dir = std::env::temp_dir().join(format!("rbc-set-{}", std::process::id()));
    let rbc = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_rbc")).args(args).output().unwrap();
    let out = rbc(&["gen", "stretching", "--set", "cell.nv=200", "--set", "experiment.forces=[0,10]", "-o", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let deck = std::fs::read_to_string(dir.join("in.stretching")).unwrap();
    assert!(deck.contains("# stage 2 of 2: F = 10 pN") && !deck.contains("stage 3"), "the deck has the overridden forces");
    assert!(std::fs::read_to_string(dir.join("stretching.data")).unwrap().lines().any(|l| l.trim() == "400 atoms"));
    for command in ["run", "gen", "check", "sweep"] {
        let mut args = vec![command, "stretching", "--set", "cell.nv=abc"];
        if command != "check" {
            args.extend(["-o", dir.to_str().unwrap()]);
        }
        let out = rbc(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{command}");
        // check without the lammps feature refuses before reading the scene.
        assert!(err.contains("--set cell.nv=abc") || err.contains("built without LAMMPS"), "{command}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
