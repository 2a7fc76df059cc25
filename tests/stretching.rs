//! The built-in stretching scene converges: every stage reaches the scene's force tolerance
//! with its shipped minimiser settings (docs/quasistatic.md), and the converged shapes
//! follow the optical-tweezers measurement of Mills et al. (2004).
//!
//! CI runs the scene at Nv = 300 (a few minutes; at Nv = 200 the bilayer folds at 100 pN, the
//! 2-µm bead patch being about two edges across); the shipped Nv = 500 is the ignored test,
//! `cargo test --profile test --features lammps --test stretching -- --ignored` (1 to 2 minutes
//! on a loaded 2-core machine).

use rbc::observe::experiment::MILLS_2004;
use rbc::observe::Observer;
use rbc::scene::native::{self, Event, StageOutcome};
use rbc::scene::{Model, Override, SourcedScene};

/// The stretching scene with `sets` applied, run: the stage outcomes and the diameters
/// `(F pN, D_A µm, D_T µm)` per stage.
fn stretch(sets: &[&str]) -> (Vec<StageOutcome>, Vec<(f64, f64, f64)>) {
    let overrides: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let model = Model::build(&SourcedScene::load_with("stretching", &overrides).unwrap()).unwrap();
    let mut observer = Observer::new(&model).unwrap();
    let mut outcomes = Vec::new();
    native::simulation(&model, 1)
        .unwrap()
        .drive(&model, None, 1, |e| {
            if let Event::Sample(s) = e {
                observer.record(&model, s);
                outcomes.extend(s.stage.clone());
            }
        })
        .unwrap();
    let t = observer.table();
    let (f, a, tr) = (t.column("force_pN").unwrap(), t.column("axial_diameter_um").unwrap(), t.column("transverse_diameter_um").unwrap());
    (outcomes, (0..f.len()).map(|k| (f[k], a[k], tr[k])).collect())
}

fn assert_every_stage_converged(outcomes: &[StageOutcome], stages: usize) {
    assert_eq!(outcomes.len(), stages);
    for o in outcomes {
        assert!(
            o.converged(),
            "stage {} ({}) stopped on {} after {} iterations with a residual of {:.3e}",
            o.index + 1,
            o.stage.label,
            o.minimize.reason.describe(),
            o.minimize.iterations,
            o.minimize.max_force
        );
    }
}

/// Stretching lengthens the cell along the force and narrows it across, at every step of the load.
fn assert_monotonic(d: &[(f64, f64, f64)]) {
    for w in d.windows(2) {
        assert!(w[1].1 > w[0].1 && w[1].2 < w[0].2, "D_A must grow and D_T shrink with the force: {w:?}");
    }
}

#[test]
fn every_stage_of_the_stretching_scene_converges_at_a_reduced_resolution() {
    let (outcomes, d) = stretch(&["cell.nv=300"]);
    assert_every_stage_converged(&outcomes, 6);
    assert_monotonic(&d);
}

/// The shipped scene: every stage converges, and at every force of the measurement from 25 to
/// 193 pN the model's diameters (interpolated linearly between its stages) lie within two
/// standard deviations of the cells Mills et al. measured.
#[test]
#[ignore = "the shipped Nv = 500: 1 to 2 minutes on the 2-core machine; run with -- --ignored"]
fn every_stage_of_the_shipped_stretching_scene_converges_and_follows_mills_2004() {
    let (outcomes, d) = stretch(&[]);
    assert_every_stage_converged(&outcomes, 6);
    assert_monotonic(&d);
    let at = |force: f64, pick: fn(&(f64, f64, f64)) -> f64| {
        let k = d.windows(2).position(|w| w[0].0 <= force && force <= w[1].0).expect("inside the stages' forces");
        let (lo, hi) = (&d[k], &d[k + 1]);
        pick(lo) + (pick(hi) - pick(lo)) * (force - lo.0) / (hi.0 - lo.0)
    };
    for row in MILLS_2004.iter().filter(|r| r[0] >= 25.0) {
        let (f, a, a_sd, t, t_sd) = (row[0], row[1], 0.5 * (row[3] - row[2]), row[4], 0.5 * (row[6] - row[5]));
        let (model_a, model_t) = (at(f, |p| p.1), at(f, |p| p.2));
        assert!((model_a - a).abs() <= 2.0 * a_sd, "F = {f} pN: D_A = {model_a:.3} µm, measured {a} ± {a_sd:.3}");
        assert!((model_t - t).abs() <= 2.0 * t_sd, "F = {f} pN: D_T = {model_t:.3} µm, measured {t} ± {t_sd:.3}");
    }
}
