//! Energy minimisation for quasi-static scenes (micropipette aspiration, optical tweezers:
//! relax the shape under the load, change the load, relax again): the stopping criteria,
//! reports and per-iteration records shared by the two minimisers, and overdamped relaxation.
//! The scenes minimise by FIRE 2.0 exactly as LAMMPS's `min_style fire` does
//! ([`super::fire2`]), so that both back ends follow the same path, or, where every force
//! derives from an energy, by L-BFGS ([`super::lbfgs`]), which LAMMPS lacks.
//!
//! A minimiser drives the [`Simulation`]'s forces as they are: the DPD pairs and every
//! [`Contribution`](super::Contribution). A minimisation is meaningful only for conservative
//! forces, so the caller switches dissipative and random terms off (DPD γ = 0, no thermostats).
//! The velocities of mobile particles are zero at the start and at the end. Frozen particles
//! neither move nor count in the force criterion.

use super::{EngineError, Simulation};

/// When to stop, as LAMMPS's `minimize etol ftol maxiter maxeval`, with the force criterion on
/// the largest force on one particle. The comparisons are strict, as in LAMMPS, so a tolerance
/// of 0 switches its criterion off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopCriteria {
    /// Stop when `|E_k − E_{k−1}| < etol · ½(|E_k| + |E_{k−1}| + 10⁻⁸)` (LAMMPS's relative
    /// energy change). FIRE 2.0 checks it only more than `delaystep` iterations after the last
    /// uphill one (as LAMMPS), where the energy would be stationary only because the system
    /// stopped at a turn; overdamped relaxation every iteration.
    pub etol: f64,
    /// Stop when every mobile particle feels a force of norm < ftol.
    pub ftol: f64,
    pub max_iterations: u64,
}

impl StopCriteria {
    pub fn validate(&self) -> Result<(), EngineError> {
        if !(self.etol >= 0.0 && self.ftol >= 0.0) {
            return Err(EngineError::BadParameter(format!("etol = {} and ftol = {} must be ≥ 0", self.etol, self.ftol)));
        }
        Ok(())
    }
}

/// Guard of the relative energy criterion against an energy of zero, as in LAMMPS.
const ENERGY_EPSILON: f64 = 1e-8;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    EnergyTolerance,
    ForceTolerance,
    MaxIterations,
    /// FIRE made more uphill restarts than its limit (LAMMPS `vdfmax`).
    UphillLimit,
    /// L-BFGS: no step along the gradient lowered the energy (LAMMPS's "linesearch alpha is
    /// zero"), at a point where the force is still above ftol: round-off or forces that do not
    /// derive from the energy.
    LineSearch,
}

impl StopReason {
    /// The words LAMMPS's minimize prints for the same stop (and summary.json's `stop`).
    pub fn describe(self) -> &'static str {
        match self {
            StopReason::EnergyTolerance => "energy tolerance",
            StopReason::ForceTolerance => "force tolerance",
            StopReason::MaxIterations => "max iterations",
            StopReason::UphillLimit => "max number of uphill restarts (vdfmax)",
            StopReason::LineSearch => "linesearch alpha is zero",
        }
    }
}

/// The outcome of a minimisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimizeReport {
    pub iterations: u64,
    /// Potential energy, all terms, at the final positions.
    pub energy: f64,
    /// Largest force norm on a mobile particle there.
    pub max_force: f64,
    pub reason: StopReason,
}

/// What a minimiser's observer sees after each iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimizeStep {
    pub iteration: u64,
    pub energy: f64,
    pub max_force: f64,
    /// FIRE: the iteration began uphill (`F·v ≤ 0`, past a minimum along the path) and
    /// restarted, dropping the velocities. Overdamped relaxation: the energy rose.
    pub uphill: bool,
    pub dt: f64,
}

/// The mobile particles' state indices in id order, re-sorted only when the state's order
/// changed (the engine re-sorts at neighbour-list rebuilds). Sums over them run in id order,
/// as LAMMPS's single rank sums its atoms in the data file's order.
#[derive(Debug, Default)]
pub(super) struct MobileOrder {
    ids: Vec<u32>,
    frozen: Vec<bool>,
    order: Vec<usize>,
}

impl MobileOrder {
    pub(super) fn refresh(&mut self, sim: &Simulation) -> &[usize] {
        let s = sim.state();
        if s.ids != self.ids || s.frozen != self.frozen {
            self.ids.clone_from(&s.ids);
            self.frozen.clone_from(&s.frozen);
            self.order = (0..s.len()).filter(|&i| !s.frozen[i]).collect();
            self.order.sort_unstable_by_key(|&i| s.ids[i]);
        }
        &self.order
    }
}

/// Energy and largest mobile force at the current positions, checked finite.
pub(super) fn evaluate(sim: &mut Simulation, iteration: u64) -> Result<(f64, f64), EngineError> {
    let fail = |problem: String| EngineError::Minimize { iteration, problem };
    let energy = sim.evaluate_forces().map_err(|e| EngineError::MinimizeForces { iteration, source: Box::new(e) })?.energy;
    if !energy.is_finite() {
        return Err(fail(format!("the energy is {energy}")));
    }
    let s = sim.state();
    let mut max_force: f64 = 0.0;
    for i in 0..s.len() {
        let norm = s.f[i].norm();
        if !norm.is_finite() {
            return Err(fail(format!("particle id {} feels a non-finite force {:?}", s.ids[i], s.f[i])));
        }
        if !s.frozen[i] {
            max_force = max_force.max(norm);
        }
    }
    Ok((energy, max_force))
}

/// Overdamped relaxation: gradient flow `dx/dt = μ F` integrated by explicit Euler,
/// `x ← x + μ Δt F` for every mobile particle (velocities stay zero). The physical alternative
/// to FIRE for a quasi-static shape change: each iteration moves along the force, so the path
/// follows the energy landscape rather than FIRE's inertial shortcuts. The step `μ Δt` is
/// fixed; explicit Euler is stable only while it is below 2 / (the stiffest mode's force
/// constant), and an energy that rises shows it is not, so a rise stops the run with an
/// error naming the iteration instead of diverging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overdamped {
    /// Mobility μ (velocity per force, model units).
    pub mobility: f64,
    pub dt: f64,
}

/// Relaxes `sim` by [`Overdamped`] steps until one of `stop` holds (the energy criterion is
/// checked every iteration), calling `observe` after every iteration.
pub fn relax_overdamped(
    sim: &mut Simulation,
    flow: &Overdamped,
    stop: &StopCriteria,
    mut observe: impl FnMut(&MinimizeStep),
) -> Result<MinimizeReport, EngineError> {
    let step = flow.mobility * flow.dt;
    if !(step.is_finite() && step > 0.0) {
        return Err(EngineError::BadParameter(format!(
            "overdamped relaxation: mobility {} and dt {} must be positive and finite",
            flow.mobility, flow.dt
        )));
    }
    stop.validate()?;
    sim.state_mut().zero_mobile_velocities();
    let (mut energy, mut max_force) = evaluate(sim, 0)?;
    let mut iteration = 0;
    let reason = loop {
        if max_force < stop.ftol {
            break StopReason::ForceTolerance;
        }
        if iteration == stop.max_iterations {
            break StopReason::MaxIterations;
        }
        iteration += 1;
        let s = sim.state_mut();
        for i in 0..s.len() {
            if !s.frozen[i] {
                let f = s.f[i];
                s.x[i] += f * step;
            }
        }
        let previous = energy;
        (energy, max_force) = evaluate(sim, iteration)?;
        observe(&MinimizeStep { iteration, energy, max_force, uphill: energy > previous, dt: flow.dt });
        if energy > previous + 1e-12 * previous.abs().max(1.0) {
            return Err(EngineError::Minimize {
                iteration,
                problem: format!(
                    "overdamped relaxation is unstable: the energy rose from {previous} to {energy}; reduce mobility × dt = {step}"
                ),
            });
        }
        if (energy - previous).abs() < stop.etol * 0.5 * (energy.abs() + previous.abs() + ENERGY_EPSILON) {
            break StopReason::EnergyTolerance;
        }
    };
    Ok(MinimizeReport { iterations: iteration, energy, max_force, reason })
}
