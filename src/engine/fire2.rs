//! FIRE 2.0 as LAMMPS's `min_style fire` runs it (Guénolé et al., Comput. Mater. Sci. 175,
//! 109584 (2020); LAMMPS's defaults: semi-implicit Euler, half step back, `dmax` 0.1,
//! `delaystep` 20, `dtgrow` 1.1, `dtshrink` 0.5, `alpha0` 0.25, `alphashrink` 0.99, `tmax` 10,
//! `tmin` 0.02, at most 2000 uphill restarts), step for step, so that a quasi-static scene
//! minimised here and in LAMMPS follows the same path to round-off.
//!
//! One iteration, with `P = Σ v·F` over the mobile particles at the current forces:
//!
//! 1. `P > 0`: mixing coefficients `1 − α` and `α |v|/|F|`; more than `delaystep` iterations
//!    after the last uphill one, `Δt ← min(Δt·dtgrow, tmax·Δt0)` and `α ← α·alphashrink`.
//!    `P ≤ 0`: remember the iteration; unless still within `delaystep` of the start,
//!    `α ← α0` and `Δt ← Δt·dtshrink` (not below `tmin·Δt0`); `x ← x − ½Δt v` (with the new
//!    Δt); `v ← 0`; the forces are evaluated again at the new `x`.
//! 2. The step `Δt_v = Δt`, cut so that no coordinate moves more than `dmax`, judged on
//!    `v = Δt F/m` after a restart (the velocities are then zero again).
//! 3. `v ← v + Δt_v F/m`, mixed `v ← (1 − α) v + α |v|/|F| F` when `P > 0`, `x ← x + Δt_v v`,
//!    forces at the new `x`.
//! 4. Stop on energy (`etol`, checked more than `delaystep` iterations after an uphill one) or
//!    on force (the largest force on a particle below `ftol`, LAMMPS `min_modify norm max`).
//!
//! Sums over particles run in id order, as LAMMPS's single rank sums its atoms when their order
//! is the data file's (the scene decks switch LAMMPS's atom sorting off for that reason).

use super::minimize::{evaluate, MinimizeReport, MobileOrder, MinimizeStep, StopCriteria, StopReason};
use super::{EngineError, Simulation};
use crate::geom::Vec3;

/// FIRE 2.0's parameters (LAMMPS `min_modify` keywords of the same names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fire2 {
    pub dmax: f64,
    pub delaystep: u64,
    pub dtgrow: f64,
    pub dtshrink: f64,
    pub alpha0: f64,
    pub alphashrink: f64,
    pub tmax: f64,
    pub tmin: f64,
    /// Stop (short of the tolerance, [`StopReason::UphillLimit`]) after this many uphill
    /// iterations in all (LAMMPS's `vdfmax`, fixed at 2000 in LAMMPS 2025); 0 never stops.
    pub max_uphill: u64,
}

impl Fire2 {
    /// LAMMPS's defaults.
    pub fn lammps() -> Fire2 {
        Fire2 { dmax: 0.1, delaystep: 20, dtgrow: 1.1, dtshrink: 0.5, alpha0: 0.25, alphashrink: 0.99, tmax: 10.0, tmin: 0.02, max_uphill: 2000 }
    }
}

/// Minimum normalisation of the energy criterion, as in LAMMPS.
const EPS_ENERGY: f64 = 1e-8;

/// Relaxes `sim` by FIRE 2.0 from the initial step `dt0` (LAMMPS's `timestep`) until one of
/// `stop` holds, calling `observe` after every iteration. The step counter of `sim` does not
/// advance.
pub fn minimize_fire2(
    sim: &mut Simulation,
    fire: &Fire2,
    dt0: f64,
    stop: &StopCriteria,
    mut observe: impl FnMut(&MinimizeStep),
) -> Result<MinimizeReport, EngineError> {
    if !(dt0.is_finite() && dt0 > 0.0 && fire.dmax > 0.0 && fire.tmax >= fire.tmin && fire.dtgrow >= 1.0 && fire.dtshrink <= 1.0) {
        return Err(EngineError::BadParameter(format!("FIRE 2.0: dt0 = {dt0} and {fire:?} are not a valid set")));
    }
    stop.validate()?;
    // Mobile particles in id order; the state is re-sorted by the engine at list rebuilds.
    let mut order = MobileOrder::default();
    sim.state_mut().zero_mobile_velocities();
    let (mut energy, _) = evaluate(sim, 0)?;
    let (mut dt, mut alpha) = (dt0, fire.alpha0);
    let (dtmax, dtmin) = (fire.tmax * dt0, fire.tmin * dt0);
    let (mut last_uphill, mut uphill_count, mut restarted) = (0u64, 0u64, true);
    let mut iteration = 0u64;
    let reason = loop {
        if iteration == stop.max_iterations {
            break StopReason::MaxIterations;
        }
        iteration += 1;
        let mobile = order.refresh(sim);
        let s = sim.state();
        let power: f64 = mobile.iter().map(|&i| s.v[i].dot(&s.f[i])).sum();
        let (mut keep, mut steer) = (1.0, 0.0);
        if power > 0.0 {
            let v2: f64 = mobile.iter().map(|&i| s.v[i].norm_squared()).sum();
            let f2: f64 = mobile.iter().map(|&i| s.f[i].norm_squared()).sum();
            keep = 1.0 - alpha;
            steer = if f2 <= 1e-20 { 0.0 } else { alpha * (v2 / f2).sqrt() };
            if iteration - last_uphill > fire.delaystep {
                dt = (dt * fire.dtgrow).min(dtmax);
                alpha *= fire.alphashrink;
            }
        } else {
            last_uphill = iteration;
            if iteration >= fire.delaystep {
                alpha = fire.alpha0;
                if dt * fire.dtshrink >= dtmin {
                    dt *= fire.dtshrink;
                }
            }
            uphill_count += 1;
            if fire.max_uphill > 0 && uphill_count > fire.max_uphill {
                // LAMMPS returns here too (vdfmax): not an error, a stop short of the tolerance.
                break StopReason::UphillLimit;
            }
            let s = sim.state_mut();
            for &i in mobile {
                let v = s.v[i];
                s.x[i] -= v * (0.5 * dt);
                s.v[i] = Vec3::zeros();
            }
            restarted = true;
        }
        if restarted {
            // The step limit is judged on the velocity one step of the forces would give (as in
            // LAMMPS, this evaluation's energy is not the iteration's).
            evaluate(sim, iteration)?;
        }
        let mobile = order.refresh(sim);
        let s = sim.state();
        let mass = |i: usize| s.masses[s.types[i] as usize];
        let mut dtv = dt;
        for &i in mobile {
            let v = if restarted { s.f[i] * (dt / mass(i)) } else { s.v[i] };
            let vmax = v.x.abs().max(v.y.abs()).max(v.z.abs());
            if dtv * vmax > fire.dmax {
                dtv = fire.dmax / vmax;
            }
        }
        let s = sim.state_mut();
        for &i in mobile {
            let f = s.f[i];
            let mut v = s.v[i] + f * (dtv / s.masses[s.types[i] as usize]);
            if power > 0.0 {
                v = v * keep + f * steer;
            }
            s.v[i] = v;
            s.x[i] += v * dtv;
        }
        restarted = false;
        let previous = energy;
        let max_force;
        (energy, max_force) = evaluate(sim, iteration)?;
        observe(&MinimizeStep { iteration, energy, max_force, uphill: power <= 0.0, dt });
        if stop.etol > 0.0
            && iteration - last_uphill > fire.delaystep
            && (energy - previous).abs() < stop.etol * 0.5 * (energy.abs() + previous.abs() + EPS_ENERGY)
        {
            break StopReason::EnergyTolerance;
        }
        if stop.ftol > 0.0 && max_force * max_force < stop.ftol * stop.ftol {
            break StopReason::ForceTolerance;
        }
    };
    sim.state_mut().zero_mobile_velocities();
    let s = sim.state();
    let max_force = (0..s.len()).filter(|&i| !s.frozen[i]).map(|i| s.f[i].norm()).fold(0.0, f64::max);
    Ok(MinimizeReport { iterations: iteration, energy, max_force, reason })
}
