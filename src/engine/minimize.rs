//! Energy minimisation by FIRE (Bitzek et al., PRL 97, 170201 (2006)) for quasi-static scenes
//! (micropipette aspiration, optical tweezers): relax the shape under the load, change the
//! load, relax again.
//!
//! It drives the [`Simulation`]'s forces as they are: the DPD pairs and every
//! [`Contribution`](super::Contribution). A minimisation is meaningful only for conservative
//! forces, so the caller switches dissipative and random terms off (DPD γ = 0, no thermostats).
//! The FIRE velocities live in the state's velocities, so they follow the particles when the
//! neighbour list re-sorts them; the velocities of mobile particles are zero at the start and
//! at the end. Frozen particles neither move nor count in the power or the force criterion.
//!
//! One iteration, from positions `x` with forces `F`, power `P = F·v` (sums over mobile
//! particles, norms `|v|`, `|F|` over the whole vector):
//!
//! 1. if `P > 0`: `v ← (1−α) v + α |v| F/|F|`, and once more than `N_min` such steps have
//!    passed since the last restart, `Δt ← min(f_inc Δt, Δt_max)`, `α ← f_α α`;
//!    if `P ≤ 0`: restart, `v ← 0`, `Δt ← f_dec Δt`, `α ← α0`;
//! 2. semi-implicit Euler: `v ← v + Δt F/m`, `x ← x + Δt v`; forces at the new `x`.
//!
//! The run starts as just restarted (`v = 0`, `Δt = Δt0`, `α = α0`).

use super::{EngineError, Simulation};
use crate::geom::Vec3;

/// FIRE's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fire {
    /// Initial timestep Δt0.
    pub dt0: f64,
    /// Downhill steps after a restart before Δt may grow and α shrink.
    pub n_min: u32,
    pub f_inc: f64,
    pub f_dec: f64,
    pub alpha0: f64,
    pub f_alpha: f64,
    pub dt_max: f64,
}

impl Fire {
    /// The paper's parameters: N_min = 5, f_inc = 1.1, f_dec = 0.5, α0 = 0.1, f_α = 0.99,
    /// Δt_max = 10 Δt0.
    pub fn standard(dt0: f64) -> Fire {
        Fire { dt0, n_min: 5, f_inc: 1.1, f_dec: 0.5, alpha0: 0.1, f_alpha: 0.99, dt_max: 10.0 * dt0 }
    }

    pub fn validate(&self) -> Result<(), EngineError> {
        let bad = |what: &str| Err(EngineError::BadParameter(format!("FIRE {what} ({self:?})")));
        if !(self.dt0.is_finite() && self.dt0 > 0.0) {
            return bad("Δt0 must be positive and finite");
        }
        if !(self.dt_max.is_finite() && self.dt_max >= self.dt0) {
            return bad("Δt_max must be finite and at least Δt0");
        }
        if !(self.f_inc >= 1.0 && self.f_inc.is_finite()) {
            return bad("f_inc must be finite and at least 1");
        }
        if !(self.f_dec > 0.0 && self.f_dec < 1.0) {
            return bad("f_dec must lie in (0, 1)");
        }
        if !(self.alpha0 > 0.0 && self.alpha0 < 1.0) {
            return bad("α0 must lie in (0, 1)");
        }
        if !(self.f_alpha > 0.0 && self.f_alpha <= 1.0) {
            return bad("f_α must lie in (0, 1]");
        }
        Ok(())
    }
}

/// When to stop, as LAMMPS's `minimize etol ftol maxiter maxeval`, with the force criterion on
/// the largest force on one particle. The comparisons are strict, as in LAMMPS, so a tolerance
/// of 0 switches its criterion off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopCriteria {
    /// Stop when `|E_k − E_{k−1}| < etol · ½(|E_k| + |E_{k−1}| + 10⁻⁸)` (LAMMPS's relative
    /// energy change). Checked only after more than N_min downhill steps since the last
    /// restart, where the energy is stationary only because the system stopped at a turn.
    pub etol: f64,
    /// Stop when every mobile particle feels a force of norm < ftol.
    pub ftol: f64,
    pub max_iterations: u64,
}

/// Guard of the relative energy criterion against an energy of zero, as in LAMMPS.
const ENERGY_EPSILON: f64 = 1e-8;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    EnergyTolerance,
    ForceTolerance,
    MaxIterations,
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

/// What the observer of [`minimize`] sees after each iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimizeStep {
    pub iteration: u64,
    pub energy: f64,
    pub max_force: f64,
    /// `F·v ≤ 0` at the new positions: the system went past a minimum along its path and the
    /// next iteration restarts. These are FIRE's checkpoints, where the kinetic energy is
    /// dropped.
    pub uphill: bool,
    pub dt: f64,
}

/// Relaxes `sim` by FIRE until one of `stop` holds, calling `observe` after every iteration.
/// The step counter of `sim` does not advance. Failures, non-finite energies or forces
/// included, name the iteration (0: the evaluation at the start).
pub fn minimize(
    sim: &mut Simulation,
    fire: &Fire,
    stop: &StopCriteria,
    mut observe: impl FnMut(&MinimizeStep),
) -> Result<MinimizeReport, EngineError> {
    fire.validate()?;
    if !(stop.etol >= 0.0 && stop.ftol >= 0.0) {
        return Err(EngineError::BadParameter(format!("etol = {} and ftol = {} must be ≥ 0", stop.etol, stop.ftol)));
    }
    {
        let s = sim.state_mut();
        for (v, &frozen) in s.v.iter_mut().zip(&s.frozen) {
            if !frozen {
                *v = Vec3::zeros();
            }
        }
    }
    let (mut energy, mut max_force) = evaluate(sim, 0)?;
    let (mut dt, mut alpha, mut downhill_steps) = (fire.dt0, fire.alpha0, 0u32);
    let s = sim.state();
    let (mut power, mut v_norm, mut f_norm) = power_and_norms(&s.v, &s.f, &s.frozen);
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
        if iteration > 1 {
            if power > 0.0 {
                let steer = alpha * v_norm / f_norm;
                for ((v, f), &frozen) in s.v.iter_mut().zip(&s.f).zip(&s.frozen) {
                    if !frozen {
                        *v = *v * (1.0 - alpha) + f * steer;
                    }
                }
                if downhill_steps > fire.n_min {
                    dt = (dt * fire.f_inc).min(fire.dt_max);
                    alpha *= fire.f_alpha;
                }
                downhill_steps += 1;
            } else {
                dt *= fire.f_dec;
                alpha = fire.alpha0;
                downhill_steps = 0;
                for (v, &frozen) in s.v.iter_mut().zip(&s.frozen) {
                    if !frozen {
                        *v = Vec3::zeros();
                    }
                }
            }
        }
        for i in 0..s.len() {
            if !s.frozen[i] {
                let inverse_mass = 1.0 / s.masses[s.types[i] as usize];
                s.v[i] += s.f[i] * (dt * inverse_mass);
                s.x[i] += s.v[i] * dt;
            }
        }
        let previous = energy;
        (energy, max_force) = evaluate(sim, iteration)?;
        let s = sim.state();
        (power, v_norm, f_norm) = power_and_norms(&s.v, &s.f, &s.frozen);
        observe(&MinimizeStep { iteration, energy, max_force, uphill: power <= 0.0, dt });
        let change = (energy - previous).abs();
        if downhill_steps > fire.n_min
            && change < stop.etol * 0.5 * (energy.abs() + previous.abs() + ENERGY_EPSILON)
        {
            break StopReason::EnergyTolerance;
        }
    };
    let s = sim.state_mut();
    for (v, &frozen) in s.v.iter_mut().zip(&s.frozen) {
        if !frozen {
            *v = Vec3::zeros();
        }
    }
    Ok(MinimizeReport { iterations: iteration, energy, max_force, reason })
}

/// Energy and largest mobile force at the current positions, checked finite.
fn evaluate(sim: &mut Simulation, iteration: u64) -> Result<(f64, f64), EngineError> {
    let fail = |problem: String| EngineError::Minimize { iteration, problem };
    let energy = sim.evaluate_forces().map_err(|e| fail(e.to_string()))?.energy;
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

/// `F·v`, `|v|` and `|F|` over the mobile particles.
fn power_and_norms(v: &[Vec3], f: &[Vec3], frozen: &[bool]) -> (f64, f64, f64) {
    let (mut power, mut v2, mut f2) = (0.0, 0.0, 0.0);
    for ((v, f), &frozen) in v.iter().zip(f).zip(frozen) {
        if !frozen {
            power += f.dot(v);
            v2 += v.norm_squared();
            f2 += f.norm_squared();
        }
    }
    (power, v2.sqrt(), f2.sqrt())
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
    if !(stop.etol >= 0.0 && stop.ftol >= 0.0) {
        return Err(EngineError::BadParameter(format!("etol = {} and ftol = {} must be ≥ 0", stop.etol, stop.ftol)));
    }
    {
        let s = sim.state_mut();
        for (v, &frozen) in s.v.iter_mut().zip(&s.frozen) {
            if !frozen {
                *v = Vec3::zeros();
            }
        }
    }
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
