//! `rbc check` on every built-in scene (feature `lammps`): per-term forces at step 0 and a
//! short trajectory, LAMMPS with the plugin against the native engine, within the thresholds
//! of docs/check.md; and `rbc run --engine lammps` gives the native run's observables.

mod lammps_common;

use lammps_common::{plugin_path, scratch};
use rbc::lammps::check;
use rbc::scene::check::{FORCE_TOLERANCE, TRAJECTORY_TOLERANCE};
use rbc::scene::native::{self, Event};
use rbc::scene::{Model, SourcedScene, BUILTIN};

fn model(name: &str) -> Model {
    Model::build(&SourcedScene::load(name).unwrap()).unwrap()
}

#[test]
fn every_builtin_scene_passes_the_cross_check() {
    let plugin = plugin_path();
    for (name, _) in BUILTIN {
        let report = check::check(&model(name), &plugin).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        eprintln!("{}", report.table());
        assert!(report.passed, "{name}:\n{}", report.table());
        assert!(report.max_rel_force_error <= FORCE_TOLERANCE);
        // Every term of the scene took part, and none compared zero against zero.
        assert!(report.terms.len() >= 5, "{name}: {:?}", report.terms.iter().map(|t| &t.term).collect::<Vec<_>>());
        for t in &report.terms {
            assert!(t.max_force > 0.0, "{name}: {} exerts no force, so its comparison proves nothing", t.term);
        }
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["max_rel_force_error"].as_f64(), Some(report.max_rel_force_error));
    }
}

/// The comparison can fail: a deck whose volume stiffness differs by one part in 10⁶ from the
/// native model's is caught at step 0, and a trajectory with a different seed parts at once.
#[test]
fn the_cross_check_catches_a_changed_parameter_and_seed() {
    let plugin = plugin_path();
    let mut native = model("fluctuations");
    let lammps_side = native.clone();
    if let rbc::scene::CellParams::Two(p) = &mut native.params {
        p.kv *= 1.0 + 1e-6;
    }
    // The native side with the changed kv, LAMMPS with the scene's: the volume term differs.
    let cases_native = rbc::scene::check::term_cases(&native);
    let cases_lammps = rbc::scene::check::term_cases(&lammps_side);
    let volume = |cases: &[rbc::scene::check::TermCase]| cases.iter().position(|c| c.term == "volume").unwrap();
    let (n, l) = (volume(&cases_native), volume(&cases_lammps));
    let got = check::term_report("volume", &cases_lammps[l].model, &cases_native[n].model, &plugin, None).unwrap();
    assert!(got.max_rel_force_error > 1e-8, "a changed kv went unnoticed: {}", got.max_rel_force_error);

    let mut reseeded = lammps_side.clone();
    reseeded.scene.seed += 1;
    let report = check::compare_trajectories(&lammps_side, &reseeded, &plugin).unwrap();
    let worst = report.max_deviation.iter().copied().fold(0.0, f64::max);
    assert!(worst > TRAJECTORY_TOLERANCE, "another seed gave the same trajectory ({worst})");
}

/// `rbc run --engine lammps` samples the same observables as the native run of the scene.
#[test]
fn a_lammps_run_samples_what_the_native_run_samples() {
    let plugin = plugin_path();
    let model = model("tank-treading");
    let dir = scratch("lammps_check", "run");
    let (mut lammps, mut engine) = (Vec::new(), Vec::new());
    rbc::lammps::run::drive(&model, &dir, &plugin, Some(60), 20, |e| {
        if let Event::Sample(s) = e {
            lammps.push((s.thermo.step, s.x.clone(), s.membrane.total_energy()));
        }
    })
    .unwrap();
    native::simulation(&model, 1)
        .unwrap()
        .drive(&model, Some(60), 20, |e| {
            if let Event::Sample(s) = e {
                engine.push((s.thermo.step, s.x.clone(), s.membrane.total_energy()));
            }
        })
        .unwrap();
    assert_eq!(lammps.iter().map(|s| s.0).collect::<Vec<_>>(), vec![0, 20, 40, 60]);
    assert_eq!(lammps.len(), engine.len());
    for ((step, xl, el), (_, xn, en)) in lammps.iter().zip(&engine) {
        let dx = xl.iter().zip(xn).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(dx < 1e-10, "step {step}: positions differ by {dx}");
        assert!((el - en).abs() <= 1e-10 * en.abs(), "step {step}: membrane energy {el} vs {en}");
    }
}

/// The engine's minimiser is LAMMPS's FIRE 2.0 step for step: 40 iterations of the 25 pN
/// stretching stage from the same start end at the same shape to round-off in both codes.
#[test]
fn the_native_minimiser_follows_lammps_fire_step_for_step() {
    let plugin = plugin_path();
    let mut model = model("stretching");
    if let rbc::scene::Protocol::QuasiStatic { stages, .. } = &mut model.protocol {
        stages.drain(..1);
        stages.truncate(1);
    }
    let dir = scratch("lammps_check", "fire");
    let end = |samples: &mut Vec<Vec<rbc::Vec3>>, e: Event| {
        if let Event::Sample(s) = e {
            if s.stage.is_some() {
                samples.push(s.x.clone());
            }
        }
    };
    let (mut lammps, mut engine) = (Vec::new(), Vec::new());
    rbc::lammps::run::drive(&model, &dir, &plugin, Some(40), 1, |e| end(&mut lammps, e)).unwrap();
    native::simulation(&model, 1).unwrap().drive(&model, Some(40), 1, |e| end(&mut engine, e)).unwrap();
    let start = &model.membrane.positions;
    let moved = lammps[0].iter().zip(start).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    let dx = lammps[0].iter().zip(&engine[0]).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(moved > 1e-4, "the stage did not move the cell ({moved})");
    assert!(dx < 1e-12, "after 40 FIRE iterations LAMMPS and the engine differ by {dx} (moved {moved})");
}
