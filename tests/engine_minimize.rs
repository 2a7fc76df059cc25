//! FIRE 2.0 and L-BFGS minimisation (and overdamped relaxation) against problems with a known minimum: harmonic springs to fixed anchors
//! (the minimum of each particle is the stiffness-weighted mean of its anchors) and two DPD
//! particles whose conservative repulsion vanishes only at separations ≥ rc.

use rbc::engine::fire2::{minimize_fire2, Fire2};
use rbc::engine::lbfgs::{minimize_lbfgs, Lbfgs};
use rbc::engine::minimize::{relax_overdamped, MinimizeStep, Overdamped, StopCriteria, StopReason};
use rbc::engine::{Contribution, EngineError, ForceContext, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::dpd::{Dpd, DpdCoeffs};
use rbc::kernels::Tally;
use rbc::Vec3;

/// Springs `½ k |x_id − anchor|²` from particles (by id) to fixed points. After `poison_after`
/// evaluations its energy turns NaN, to test the error path.
struct Anchors {
    springs: Vec<(u32, Vec3, f64)>,
    poison_after: Option<usize>,
    calls: usize,
}

impl Contribution for Anchors {
    fn name(&self) -> &str {
        "anchors"
    }

    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        self.calls += 1;
        let index = ctx.state.index_of_ids();
        let mut tally = Tally::default();
        for &(id, anchor, k) in &self.springs {
            let i = index[id as usize] as usize;
            let d = ctx.state.x[i] - anchor;
            f[i] -= d * k;
            tally.energy += 0.5 * k * d.norm_squared();
        }
        if self.poison_after.is_some_and(|n| self.calls > n) {
            tally.energy = f64::NAN;
        }
        Ok(tally)
    }
}

fn particle(id: u32, x: Vec3, kind: u32, frozen: bool) -> Particle {
    Particle { x, v: Vec3::new(0.3, -0.2, 0.1), kind, id, molecule: 0, frozen }
}

/// Particle 0 (mass 1) and 1 (mass 3) each pulled by three springs; particle 2 frozen, with a
/// spring of its own that pulls it away from where it is. No DPD interaction (a = γ = 0).
/// Returns the simulation and the analytic minimum of the mobile particles and its energy.
fn anchored(poison_after: Option<usize>) -> (Simulation, [Vec3; 2], f64) {
    let mut state = State::new(vec![1.0, 3.0]);
    state.push(particle(0, Vec3::new(4.0, 5.0, 6.0), 0, false));
    state.push(particle(1, Vec3::new(6.5, 3.0, 5.0), 1, false));
    state.push(particle(2, Vec3::new(5.0, 5.0, 5.0), 0, true));
    let springs = vec![
        (0, Vec3::new(4.0, 4.0, 4.0), 1.0),
        (0, Vec3::new(6.0, 5.0, 4.0), 3.0),
        (0, Vec3::new(5.0, 7.0, 5.5), 0.5),
        (1, Vec3::new(3.0, 6.0, 5.0), 2.0),
        (1, Vec3::new(7.0, 6.0, 6.0), 4.0),
        (1, Vec3::new(5.0, 3.0, 3.0), 0.25),
        (2, Vec3::new(6.0, 6.0, 6.0), 1.0),
    ];
    let mut minimum = [Vec3::zeros(); 2];
    let mut energy = 0.0;
    for (p, m) in minimum.iter_mut().enumerate() {
        let mine: Vec<_> = springs.iter().filter(|s| s.0 == p as u32).collect();
        let k_sum: f64 = mine.iter().map(|s| s.2).sum();
        *m = mine.iter().map(|s| s.1 * s.2).sum::<Vec3>() / k_sum;
        energy += mine.iter().map(|s| 0.5 * s.2 * (*m - s.1).norm_squared()).sum::<f64>();
    }
    energy += 0.5 * (Vec3::new(5.0, 5.0, 5.0) - Vec3::new(6.0, 6.0, 6.0)).norm_squared();
    let off = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 1.0 };
    let dpd = Dpd::new(1.0, 2, &[(0, 0, off), (0, 1, off), (1, 1, off)]).unwrap();
    let mut sim = Simulation::new(state, SimBox::cube(10.0).unwrap(), dpd, Settings::default()).unwrap();
    sim.add_contribution(Box::new(Anchors { springs, poison_after, calls: 0 })).unwrap();
    (sim, minimum, energy)
}

fn position_of(sim: &Simulation, id: u32) -> Vec3 {
    let s = sim.state();
    s.x[s.ids.iter().position(|&i| i == id).unwrap()]
}

#[test]
fn fire_reaches_the_analytic_minimum_of_anchored_springs() {
    let (mut sim, minimum, e_min) = anchored(None);
    let frozen_before = position_of(&sim, 2);
    let e_start = sim.tally().energy;
    let ftol = 1e-9;
    let stop = StopCriteria { etol: 0.0, ftol, max_iterations: 10_000 };
    let mut steps: Vec<MinimizeStep> = Vec::new();
    let report = minimize_fire2(&mut sim, &Fire2::lammps(), 0.05, &stop, |s| steps.push(*s)).unwrap();
    assert_eq!(report.reason, StopReason::ForceTolerance, "{report:?}");
    assert!(report.max_force < ftol);
    assert_eq!(report.iterations as usize, steps.len());
    // |F| = k_sum |x − x*| for each particle, so ftol bounds the distance to the minimum.
    for (id, m) in minimum.iter().enumerate() {
        let err = (position_of(&sim, id as u32) - m).norm();
        assert!(err <= ftol / 4.5, "particle {id} is {err} from the minimum");
    }
    assert!((report.energy - e_min).abs() <= 1e-12 * e_min, "{} vs {e_min}", report.energy);
    assert_eq!(position_of(&sim, 2), frozen_before, "the frozen particle moved");
    // The energy at FIRE's checkpoints (where the kinetic energy is dropped) never rises.
    let checkpoints: Vec<f64> =
        std::iter::once(e_start).chain(steps.iter().filter(|s| s.uphill).map(|s| s.energy)).collect();
    assert!(checkpoints.len() > 2, "no restart happened: {checkpoints:?}");
    for w in checkpoints.windows(2) {
        assert!(w[1] <= w[0], "energy rose between checkpoints: {checkpoints:?}");
    }
    // The mobile particles end at rest; the frozen one keeps its velocity.
    let s = sim.state();
    for i in 0..s.len() {
        assert_eq!(s.v[i] == Vec3::zeros(), !s.frozen[i]);
    }
    assert_eq!(sim.step(), 0);
}

#[test]
fn the_energy_criterion_stops_near_the_minimum() {
    let (mut sim, _, e_min) = anchored(None);
    let stop = StopCriteria { etol: 1e-10, ftol: 0.0, max_iterations: 10_000 };
    let report = minimize_fire2(&mut sim, &Fire2::lammps(), 0.05, &stop, |_| {}).unwrap();
    assert_eq!(report.reason, StopReason::EnergyTolerance, "{report:?}");
    assert!((report.energy - e_min) / e_min < 1e-6, "{} vs {e_min}", report.energy);
}

#[test]
fn maxiter_is_honoured() {
    let (mut sim, _, _) = anchored(None);
    let stop = StopCriteria { etol: 0.0, ftol: 0.0, max_iterations: 7 };
    let mut calls = 0;
    let report = minimize_fire2(&mut sim, &Fire2::lammps(), 0.05, &stop, |_| calls += 1).unwrap();
    assert_eq!((report.reason, report.iterations, calls), (StopReason::MaxIterations, 7, 7));
    assert!(report.max_force > 0.0);
}

#[test]
fn a_non_finite_energy_names_the_iteration() {
    // Evaluations: one when added, one at the start of the minimisation, one more in the first
    // iteration (FIRE 2.0 starts as just restarted and judges its step on fresh forces), then
    // one per iteration: the sixth, NaN, is iteration 3's.
    let (mut sim, _, _) = anchored(Some(5));
    let stop = StopCriteria { etol: 0.0, ftol: 0.0, max_iterations: 100 };
    let err = minimize_fire2(&mut sim, &Fire2::lammps(), 0.05, &stop, |_| {}).unwrap_err();
    assert!(matches!(err, EngineError::Minimize { iteration: 3, .. }), "{err}");
}

#[test]
fn bad_parameters_are_refused() {
    let (mut sim, _, _) = anchored(None);
    let stop = StopCriteria { etol: 0.0, ftol: 1e-6, max_iterations: 10 };
    let fire = Fire2 { dtshrink: 1.5, ..Fire2::lammps() };
    assert!(matches!(minimize_fire2(&mut sim, &fire, 0.05, &stop, |_| {}), Err(EngineError::BadParameter(_))));
    let stop = StopCriteria { ftol: -1.0, ..stop };
    assert!(matches!(minimize_fire2(&mut sim, &Fire2::lammps(), 0.05, &stop, |_| {}), Err(EngineError::BadParameter(_))));
}

#[test]
fn two_dpd_particles_relax_to_the_cutoff() {
    // U = ½ a rc (1 − r/rc)² for r < rc, zero beyond; |F| = a (1 − r/rc). Across the periodic
    // boundary, so the minimum image is what relaxes.
    let coeffs = DpdCoeffs { a: 25.0, gamma: 0.0, rc: 1.0, s: 1.0 };
    let dpd = Dpd::new(1.0, 1, &[(0, 0, coeffs)]).unwrap();
    let sim_box = SimBox::cube(4.0).unwrap();
    let mut state = State::new(vec![1.0]);
    state.push(particle(0, Vec3::new(0.2, 2.0, 2.0), 0, false));
    state.push(particle(1, Vec3::new(3.7, 2.1, 2.0), 0, false));
    let mut sim = Simulation::new(state, sim_box, dpd, Settings::default()).unwrap();
    let ftol = 1e-8;
    let stop = StopCriteria { etol: 0.0, ftol, max_iterations: 10_000 };
    let report = minimize_fire2(&mut sim, &Fire2::lammps(), 0.01, &stop, |_| {}).unwrap();
    assert_eq!(report.reason, StopReason::ForceTolerance, "{report:?}");
    let d = SimBox::cube(4.0).unwrap().minimum_image(&(position_of(&sim, 1) - position_of(&sim, 0)));
    assert!(d.norm() >= coeffs.rc * (1.0 - ftol / coeffs.a), "separation {}", d.norm());
    assert!(report.energy <= 0.5 * coeffs.a * coeffs.rc * (ftol / coeffs.a).powi(2));
}

/// Overdamped relaxation on the anchored springs: each mobile particle feels
/// `F = −k_sum (x − x*)`, so explicit Euler gives `x_n − x* = (1 − μΔt k_sum)^n (x_0 − x*)`
/// exactly (its mass plays no part).
#[test]
fn overdamped_relaxation_follows_the_exact_euler_decay() {
    let (mut sim, minimum, e_min) = anchored(None);
    let start = [position_of(&sim, 0), position_of(&sim, 1)];
    let k_sum = [4.5, 6.25];
    let flow = Overdamped { mobility: 0.5, dt: 0.1 };
    let stop = StopCriteria { etol: 0.0, ftol: 0.0, max_iterations: 40 };
    let mut energies = Vec::new();
    let report = relax_overdamped(&mut sim, &flow, &stop, |s| energies.push(s.energy)).unwrap();
    assert_eq!((report.reason, report.iterations), (StopReason::MaxIterations, 40));
    for p in 0..2 {
        let factor = (1.0 - flow.mobility * flow.dt * k_sum[p]).powi(40);
        let want = minimum[p] + (start[p] - minimum[p]) * factor;
        let err = (position_of(&sim, p as u32) - want).norm();
        assert!(err <= 1e-12, "particle {p}: {err} from the exact Euler iterate");
    }
    assert!(energies.windows(2).all(|w| w[1] <= w[0]), "the energy of a stable gradient flow never rises");
    assert!(report.energy - e_min < 1e-6 * e_min);
    assert!(sim.state().frozen.iter().zip(&sim.state().v).all(|(&frozen, v)| frozen || *v == Vec3::zeros()));

    // Past the stability limit μΔt k_sum > 2 the iterate oscillates with growing energy.
    let (mut sim, _, _) = anchored(None);
    let err = relax_overdamped(&mut sim, &Overdamped { mobility: 1.0, dt: 0.5 }, &stop, |_| {}).unwrap_err().to_string();
    assert!(err.contains("iteration 1") && err.contains("unstable") && err.contains("reduce mobility × dt = 0.5"), "{err}");
    let (mut sim, _, _) = anchored(None);
    assert!(relax_overdamped(&mut sim, &Overdamped { mobility: -1.0, dt: 0.1 }, &stop, |_| {}).is_err());
}

const LBFGS: Lbfgs = Lbfgs { memory: 10, max_step: 0.1 };

#[test]
fn lbfgs_reaches_the_analytic_minimum_of_anchored_springs() {
    let (mut sim, minimum, e_min) = anchored(None);
    let frozen_before = position_of(&sim, 2);
    let e_start = sim.tally().energy;
    let ftol = 1e-9;
    let stop = StopCriteria { etol: 0.0, ftol, max_iterations: 10_000 };
    let mut steps: Vec<MinimizeStep> = Vec::new();
    let report = minimize_lbfgs(&mut sim, &LBFGS, &stop, |s| steps.push(*s)).unwrap();
    assert_eq!(report.reason, StopReason::ForceTolerance, "{report:?}");
    assert_eq!(report.iterations as usize, steps.len());
    for (id, m) in minimum.iter().enumerate() {
        let err = (position_of(&sim, id as u32) - m).norm();
        assert!(err <= ftol / 4.5, "particle {id} is {err} from the minimum");
    }
    assert!((report.energy - e_min).abs() <= 1e-12 * e_min, "{} vs {e_min}", report.energy);
    assert_eq!(position_of(&sim, 2), frozen_before, "the frozen particle moved");
    // Every accepted step satisfies the Armijo condition: the energy never rises.
    let energies: Vec<f64> = std::iter::once(e_start).chain(steps.iter().map(|s| s.energy)).collect();
    assert!(energies.windows(2).all(|w| w[1] <= w[0]), "{energies:?}");
    let s = sim.state();
    assert!((0..s.len()).all(|i| s.frozen[i] || s.v[i] == Vec3::zeros()));
    assert_eq!(sim.step(), 0);
}

/// Anchored springs whose stiffnesses span three decades (the stiff-and-soft mix of a membrane's
/// penalties against its bending and shear): L-BFGS's curvature model reaches the tolerance in
/// far fewer iterations than FIRE's inertia, on the same problem from the same start.
fn stiff_and_soft() -> (Simulation, Vec<(u32, Vec3, f64)>) {
    let mut state = State::new(vec![1.0]);
    let mut springs = Vec::new();
    for id in 0..20u32 {
        let k = 10f64.powf(-1.0 + 3.0 * id as f64 / 19.0);
        let anchor = Vec3::new(1.0 + 0.4 * id as f64, 5.0, 5.0);
        state.push(particle(id, anchor + Vec3::new(0.05, -0.03, 0.02), 0, false));
        springs.push((id, anchor, k));
    }
    let off = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 1.0 };
    let dpd = Dpd::new(1.0, 1, &[(0, 0, off)]).unwrap();
    let mut sim = Simulation::new(state, SimBox::cube(10.0).unwrap(), dpd, Settings::default()).unwrap();
    sim.add_contribution(Box::new(Anchors { springs: springs.clone(), poison_after: None, calls: 0 })).unwrap();
    (sim, springs)
}

#[test]
fn lbfgs_needs_a_quarter_of_fires_iterations_on_a_stiff_and_soft_system() {
    let stop = StopCriteria { etol: 0.0, ftol: 1e-8, max_iterations: 100_000 };
    let (mut sim, springs) = stiff_and_soft();
    let report = minimize_lbfgs(&mut sim, &LBFGS, &stop, |_| {}).unwrap();
    assert_eq!(report.reason, StopReason::ForceTolerance, "{report:?}");
    for &(id, anchor, k) in &springs {
        let err = (position_of(&sim, id) - anchor).norm();
        assert!(err <= 1e-8 / k, "particle {id} (k = {k:.1e}) is {err} from its anchor");
    }
    let (mut fire_sim, _) = stiff_and_soft();
    let fire = minimize_fire2(&mut fire_sim, &Fire2::lammps(), 0.05, &stop, |_| {}).unwrap();
    assert_eq!(fire.reason, StopReason::ForceTolerance, "{fire:?}");
    // 232 against 2417 when written; an L-BFGS iteration costs one evaluation unless it backtracks.
    assert!(4 * report.iterations < fire.iterations, "L-BFGS {} iterations, FIRE {}", report.iterations, fire.iterations);
}

/// A force field that is not the gradient of the reported energy (a swirl around an axis, with
/// no energy): no step lowers the energy, and the minimiser stops on the line search, at the
/// start point, instead of wandering or failing.
#[test]
fn lbfgs_stops_on_the_line_search_when_the_forces_have_no_energy() {
    struct Swirl;
    impl Contribution for Swirl {
        fn name(&self) -> &str {
            "swirl"
        }
        fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
            for (i, x) in ctx.state.x.iter().enumerate() {
                f[i] += Vec3::new(-(x.y - 5.0), x.x - 5.0, 0.0);
            }
            Ok(Tally::default())
        }
    }
    let mut state = State::new(vec![1.0]);
    state.push(particle(0, Vec3::new(6.0, 5.0, 5.0), 0, false));
    let off = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 1.0 };
    let mut sim = Simulation::new(state, SimBox::cube(10.0).unwrap(), Dpd::new(1.0, 1, &[(0, 0, off)]).unwrap(), Settings::default()).unwrap();
    sim.add_contribution(Box::new(Swirl)).unwrap();
    let stop = StopCriteria { etol: 0.0, ftol: 1e-6, max_iterations: 100 };
    let report = minimize_lbfgs(&mut sim, &LBFGS, &stop, |_| {}).unwrap();
    assert_eq!((report.reason, report.iterations), (StopReason::LineSearch, 1), "{report:?}");
    assert!((position_of(&sim, 0) - Vec3::new(6.0, 5.0, 5.0)).norm() < 1e-12, "the failed search put the particle back");
    assert!((report.max_force - 1.0).abs() < 1e-12);
}

#[test]
fn lbfgs_refuses_bad_parameters_and_names_the_failing_iteration() {
    let (mut sim, _, _) = anchored(None);
    let stop = StopCriteria { etol: 0.0, ftol: 1e-6, max_iterations: 10 };
    for bad in [Lbfgs { memory: 0, ..LBFGS }, Lbfgs { max_step: 0.0, ..LBFGS }, Lbfgs { max_step: f64::NAN, ..LBFGS }] {
        assert!(matches!(minimize_lbfgs(&mut sim, &bad, &stop, |_| {}), Err(EngineError::BadParameter(_))), "{bad:?}");
    }
    // Evaluations: one when added, one at the start, then one per trial step; the fourth is NaN.
    let (mut sim, _, _) = anchored(Some(3));
    let stop = StopCriteria { etol: 0.0, ftol: 0.0, max_iterations: 100 };
    let err = minimize_lbfgs(&mut sim, &LBFGS, &stop, |_| {}).unwrap_err();
    assert!(matches!(err, EngineError::Minimize { iteration: 2, .. }), "{err}");
}
