//! `rbc check`: LAMMPS against the native engine on one scene. This part is independent of
//! either back end: which comparisons a scene gets, how a deviation is measured, the
//! thresholds, and the report. The runs themselves are in `lammps::check` (feature `lammps`).
//!
//! 1. **Forces per term at step 0.** For each term of the scene alone (each membrane term with
//!    the fluid taken out, the DPD pairs with every membrane term off, the loads alone), the
//!    forces on every particle from the plugin and from the native engine. The deviation of a
//!    term is `max_i |F_i^LAMMPS − F_i^native| / max_i |F_i^native|`: relative to the term's
//!    largest force, so a near-zero force on one particle does not blow it up. Deterministic and
//!    random forces alike are held to [`FORCE_TOLERANCE`]: both back ends call the same kernels
//!    with the same counter-based noise, so only the order of floating-point sums differs.
//! 2. **A short trajectory.** Dynamic scenes: the whole scene for a few steps in both, positions
//!    compared by id after every step; the deviation grows from round-off (chaotic DPD doubles it
//!    every few steps), so the bound is [`TRAJECTORY_TOLERANCE`] over [`TRAJECTORY_STEPS`].
//!    Quasi-static scenes: the first stage minimised in both (LAMMPS's FIRE and the engine's are
//!    different algorithms), the end shapes compared against [`MINIMUM_TOLERANCE`].

use super::model::Model;
use super::{Fluid, Load, Protocol};
use crate::engine::membrane::MembraneTerms;
use crate::engine::State;
use crate::model::params::Repulsion;
use crate::Vec3;
use serde::Serialize;

/// Largest accepted relative force deviation of a term at step 0.
pub const FORCE_TOLERANCE: f64 = 1e-10;
/// Steps of the trajectory comparison of dynamic scenes.
pub const TRAJECTORY_STEPS: u64 = 100;
/// Largest accepted position deviation (model lengths) over [`TRAJECTORY_STEPS`].
pub const TRAJECTORY_TOLERANCE: f64 = 1e-6;
/// Largest accepted deviation of the minimised positions (model lengths).
pub const MINIMUM_TOLERANCE: f64 = 1e-2;

/// One scene variant to compare at step 0: its name and the model holding only that term.
pub struct TermCase {
    pub term: &'static str,
    pub model: Model,
}

/// The single-term variants of `model` (see the module docs). Terms that exert no force on
/// this scene (C/A on a stress-free network) are left out.
pub fn term_cases(model: &Model) -> Vec<TermCase> {
    let t = &model.terms;
    let none = MembraneTerms { coupling_reaction: t.coupling_reaction, fold_limit: t.fold_limit, ..MembraneTerms::none() };
    let mean_l0 = model.shape.edge_length.iter().sum::<f64>() / model.shape.edge_length.len() as f64;
    let membrane_only = |terms: MembraneTerms| {
        let mut m = without_fluid(model);
        m.terms = terms;
        m.load = Load::None;
        m.initial = deformed(&m.initial, &model.fixed, model.scene.seed, mean_l0);
        m
    };
    let prestressed = matches!(model.params.two().map(|p| p.cytoskeleton.repulsion), Some(Repulsion::Area { .. }));
    let mut cases = Vec::new();
    let mut term = |on: bool, name: &'static str, terms: MembraneTerms| {
        if on {
            cases.push(TermCase { term: name, model: membrane_only(terms) });
        }
    };
    term(t.springs, "springs", MembraneTerms { springs: true, ..none });
    term(t.area_repulsion && prestressed, "area_repulsion", MembraneTerms { area_repulsion: true, ..none });
    term(t.bending, "bending", MembraneTerms { bending: true, ..none });
    term(t.local_area, "local_area", MembraneTerms { local_area: true, ..none });
    term(t.global_area, "global_area", MembraneTerms { global_area: true, bilayer_ka: t.bilayer_ka, ..none });
    term(t.volume, "volume", MembraneTerms { volume: true, ..none });
    term(t.coupling_elastic, "coupling_elastic", MembraneTerms { coupling_elastic: true, ..none });
    // The thermostat of the connections acts only with their springs (fix rbc/coupling needs kbs).
    term(t.coupling_dissipative, "coupling_with_friction", MembraneTerms { coupling_elastic: true, coupling_dissipative: true, ..none });
    term(t.viscosity, "viscosity", MembraneTerms { viscosity: true, ..none });
    if model.fluid.is_some() {
        let mut m = model.clone();
        m.terms = none;
        m.load = Load::None;
        cases.push(TermCase { term: "dpd_pairs", model: m });
    }
    if model.load != Load::None {
        let mut m = membrane_only(none);
        m.load = model.load.clone();
        cases.push(TermCase { term: "load", model: m });
    }
    cases
}

/// Relative amplitude of the random deformation of the step-0 comparison, in mean edge lengths.
pub const DEFORMATION: f64 = 0.1;

/// `state` with every mobile membrane particle displaced at random by up to
/// [`DEFORMATION`] mean edge lengths per axis (the scene's stress-free start exerts almost no
/// force, so a comparison there would compare round-off): bilayer and cytoskeleton separate,
/// springs stretch, triangles shear.
fn deformed(state: &State, fixed: &[u32], seed: u32, mean_l0: f64) -> State {
    use rand::{rngs::StdRng, Rng, SeedableRng};
    let mut rng = StdRng::seed_from_u64(0x5eed_0000 + seed as u64);
    let mut out = state.clone();
    let scale = DEFORMATION * mean_l0;
    for i in 0..out.len() {
        let displacement = Vec3::from_fn(|_, _| rng.gen_range(-scale..scale));
        if fixed.binary_search(&(out.ids[i] - crate::scene::model::FIRST_ID)).is_err() {
            out.x[i] += displacement;
        }
    }
    out
}

/// `model` without its fluid, walls and wall particles: the membrane alone, with its terms and
/// loads.
pub fn without_fluid(model: &Model) -> Model {
    let mut m = model.clone();
    m.fluid = None::<Fluid>;
    m.walls = None;
    m.initial = membrane_state(&model.initial, model.nmembrane());
    m
}

/// The membrane particles (ids below `nmembrane`) of `state`.
fn membrane_state(state: &State, nmembrane: usize) -> State {
    let mut out = State::new(state.masses.clone());
    for i in 0..state.len() {
        if ((state.ids[i] - crate::scene::model::FIRST_ID) as usize) < nmembrane {
            out.push(crate::engine::Particle {
                x: state.x[i],
                v: state.v[i],
                kind: state.types[i],
                id: state.ids[i],
                molecule: state.molecules[i],
                frozen: state.frozen[i],
            });
        }
    }
    out
}

/// For quasi-static scenes, the stage whose load the step-0 comparison applies: the last (the
/// largest load).
pub fn check_stage(model: &Model) -> Option<usize> {
    match &model.protocol {
        Protocol::QuasiStatic { stages, .. } => Some(stages.len() - 1),
        Protocol::Dynamics { .. } => None,
    }
}

/// `max_i |a_i − b_i| / max_i |b_i|` over forces indexed by id (`b` the reference); 0 when
/// both vanish, infinite when only `b` does.
pub fn relative_force_error(got: &[Vec3], reference: &[Vec3]) -> f64 {
    let scale = reference.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let worst = got.iter().zip(reference).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    if worst == 0.0 {
        0.0
    } else if scale == 0.0 {
        f64::INFINITY
    } else {
        worst / scale
    }
}

/// `|a − b| / max(|a|, |b|)`, 0 when both vanish.
pub fn relative_error(a: f64, b: f64) -> f64 {
    let scale = a.abs().max(b.abs());
    if scale == 0.0 {
        0.0
    } else {
        (a - b).abs() / scale
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct TermReport {
    pub term: String,
    pub max_rel_force_error: f64,
    pub energy_native: f64,
    pub energy_lammps: f64,
    pub rel_energy_error: f64,
    /// Largest force of the term (model units), the scale of the relative error.
    pub max_force: f64,
}

/// A deviation beyond round-off: the membrane atom (LAMMPS id) and the step or stage.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Divergence {
    pub frame: u64,
    pub atom: u64,
    pub deviation: f64,
}

/// A position deviation above this (model lengths) is more than round-off growth over a short
/// run; the report names where it first happens.
pub const DIVERGENCE: f64 = 1e-10;

#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryReport {
    /// What was compared: `"dynamics"` (steps) or `"minimisation"` (stage end shapes).
    pub kind: String,
    pub steps: u64,
    /// Largest position deviation after each step (dynamics) or at the end of each stage.
    pub max_deviation: Vec<f64>,
    /// Whether each entry is held to the tolerance: every step of a dynamic run; a stage only
    /// where both minimisations converged (reached ftol).
    pub judged: Vec<bool>,
    /// Where the deviation first exceeds [`DIVERGENCE`] (round-off stays far below it).
    pub first_divergence: Option<Divergence>,
    pub tolerance: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub scene: String,
    pub terms: Vec<TermReport>,
    pub trajectory: Option<TrajectoryReport>,
    /// The worst term's relative force deviation.
    pub max_rel_force_error: f64,
    pub force_tolerance: f64,
    pub passed: bool,
}

impl CheckReport {
    pub fn new(scene: &str, terms: Vec<TermReport>, trajectory: Option<TrajectoryReport>) -> CheckReport {
        let max_rel_force_error = terms.iter().map(|t| t.max_rel_force_error).fold(0.0, f64::max);
        let trajectory_ok = trajectory
            .as_ref()
            .map_or(true, |t| t.max_deviation.iter().zip(&t.judged).all(|(d, &judged)| !judged || *d <= t.tolerance));
        CheckReport {
            scene: scene.to_string(),
            passed: max_rel_force_error <= FORCE_TOLERANCE
                && terms.iter().all(|t| t.rel_energy_error <= FORCE_TOLERANCE)
                && trajectory_ok,
            terms,
            trajectory,
            max_rel_force_error,
            force_tolerance: FORCE_TOLERANCE,
        }
    }

    /// The table `rbc check` prints.
    pub fn table(&self) -> String {
        let mut s = format!("rbc check {}: LAMMPS (plugin) against the native engine\n\n", self.scene);
        s += "term                  max |ΔF|/max|F|   max |F|        E native          E LAMMPS          |ΔE|/|E|\n";
        for t in &self.terms {
            s += &format!(
                "{:<21} {:>10.2e}        {:>10.3e}     {:>16.9e}  {:>16.9e}  {:>9.2e}\n",
                t.term, t.max_rel_force_error, t.max_force, t.energy_native, t.energy_lammps, t.rel_energy_error
            );
        }
        s += &format!("\nworst term: {:.2e} (tolerance {:.0e})\n", self.max_rel_force_error, self.force_tolerance);
        if let Some(tr) = &self.trajectory {
            let worst = tr.max_deviation.iter().copied().fold(0.0, f64::max);
            match tr.kind.as_str() {
                "dynamics" => {
                    s += &format!("trajectory: {} steps, max position deviation {:.2e} (tolerance {:.0e}); per step:", tr.steps, worst, tr.tolerance);
                    for (k, d) in tr.max_deviation.iter().enumerate() {
                        if (k + 1) % 10 == 0 || k == 0 {
                            s += &format!(" {}:{:.1e}", k + 1, d);
                        }
                    }
                    s += "\n";
                    if let Some(d) = &tr.first_divergence {
                        s += &format!("first beyond round-off: step {}, atom {} off by {:.2e}\n", d.frame, d.atom, d.deviation);
                    }
                }
                _ => {
                    s += &format!("minimisation, first {} stages (tolerance {:.0e} where both converged):\n", tr.max_deviation.len(), tr.tolerance);
                    for (k, (d, judged)) in tr.max_deviation.iter().zip(&tr.judged).enumerate() {
                        let verdict = if *judged { "both reached ftol" } else { "not judged: a minimisation stopped at maxiter, so the two FIRE paths differ" };
                        s += &format!("  stage {}: end shapes differ by {d:.2e} ({verdict})\n", k + 1);
                    }
                }
            }
        }
        s += if self.passed { "PASSED\n" } else { "FAILED\n" };
        s
    }
}
