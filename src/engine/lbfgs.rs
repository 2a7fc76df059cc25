//! Limited-memory BFGS (Nocedal, Math. Comp. 35, 773 (1980); Nocedal & Wright, *Numerical
//! Optimization*, 2nd ed., Alg. 7.4 and 7.5) with a backtracking Armijo line search, for the
//! quasi-static scenes whose forces all derive from an energy (optical-tweezers stretching).
//!
//! Why a second minimiser: a cell's membrane is stiff (volume and area penalties, the
//! bilayer–cytoskeleton springs) and soft (shear, bending) at once, and FIRE's inertial steps
//! crawl along the soft modes once the stiff ones have relaxed: 7,000–32,000 iterations per
//! stretching stage at Nv = 500 (docs/quasistatic.md). L-BFGS builds a curvature model from
//! its last `memory` steps and takes the soft modes in long strides.
//!
//! LAMMPS has no L-BFGS, so a scene minimised here runs FIRE 2.0 in its deck to the same
//! `ftol`; `rbc check` compares the two converged end shapes, not the paths.
//!
//! One iteration, with `g = −F` over the mobile particles in id order:
//! 1. the direction `d = −H g` from the two-loop recursion, `H₀ = (s·y / y·y) I` from the
//!    newest pair; with no pair yet, or when `d` is not a descent direction, `d = −g`;
//! 2. `d` is shortened so that no coordinate moves more than `max_step` (as FIRE's `dmax`);
//! 3. backtracking from the full step: accept the first `α` with
//!    `E(α) ≤ E₀ + c₁ α g·d` (`c₁` = 10⁻⁴), allowing the energy's round-off; otherwise
//!    `α` shrinks by a safeguarded quadratic interpolation. A search that fails from `d = −g`
//!    stops the minimisation ([`StopReason::LineSearch`], LAMMPS's "linesearch alpha is
//!    zero");
//! 4. the pair `s = α d`, `y = g_new − g` is kept when `s·y > 0` (the curvature condition that
//!    keeps `H` positive definite), else skipped;
//! 5. stop on force (largest force on a particle below `ftol`) or energy (`etol`, LAMMPS's
//!    relative change) as [`super::fire2`] does.
//!
//! Positions change only by increments (`x += Δα d`), so a neighbour-list rebuild that wraps
//! particles into the box between trial steps cannot shift them.

use super::minimize::{evaluate, MinimizeReport, MinimizeStep, MobileOrder, StopCriteria, StopReason};
use super::{EngineError, Simulation};
use crate::geom::Vec3;
use std::collections::VecDeque;

/// L-BFGS parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lbfgs {
    /// Correction pairs kept (Nocedal & Wright recommend 3–20).
    pub memory: usize,
    /// Largest move of a coordinate in one iteration (model lengths).
    pub max_step: f64,
}

/// Sufficient-decrease constant of the Armijo condition.
const ARMIJO: f64 = 1e-4;
/// Trial steps of one line search before it gives up.
const MAX_BACKTRACKS: u32 = 30;
/// Energy round-off allowed in the Armijo test, relative to the energy's magnitude (none at
/// an energy of zero, so that forces without an energy never pass it).
const ENERGY_ROUNDOFF: f64 = 1e-13;
/// Minimum normalisation of the energy criterion, as in LAMMPS.
const EPS_ENERGY: f64 = 1e-8;

fn dot(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.dot(q)).sum()
}

/// The gradient `−F` of the mobile particles in id order.
fn gradient(sim: &Simulation, order: &[usize], g: &mut Vec<Vec3>) {
    let s = sim.state();
    g.clear();
    g.extend(order.iter().map(|&i| -s.f[i]));
}

/// Moves the mobile particles by `scale · d`.
fn displace(sim: &mut Simulation, order: &[usize], d: &[Vec3], scale: f64) {
    let s = sim.state_mut();
    for (&i, di) in order.iter().zip(d) {
        s.x[i] += di * scale;
    }
}

/// `d = −H g` by the two-loop recursion over `pairs` (oldest first: `(s, y, 1/(y·s))`).
fn direction(g: &[Vec3], pairs: &VecDeque<(Vec<Vec3>, Vec<Vec3>, f64)>, d: &mut Vec<Vec3>) {
    d.clear();
    d.extend(g.iter().map(|v| -v));
    let mut alphas = Vec::with_capacity(pairs.len());
    for (s, y, rho) in pairs.iter().rev() {
        let a = rho * dot(s, d);
        d.iter_mut().zip(y).for_each(|(di, yi)| *di -= yi * a);
        alphas.push(a);
    }
    if let Some((s, y, _)) = pairs.back() {
        let gamma = dot(s, y) / dot(y, y);
        d.iter_mut().for_each(|di| *di *= gamma);
    }
    for ((s, y, rho), a) in pairs.iter().zip(alphas.iter().rev()) {
        let b = rho * dot(y, d);
        d.iter_mut().zip(s).for_each(|(di, si)| *di += si * (a - b));
    }
}

/// Relaxes `sim` by L-BFGS until one of `stop` holds, calling `observe` after every iteration
/// (its `dt` is the accepted step length α). Velocities are zero at the start and the end; the
/// step counter of `sim` does not advance.
pub fn minimize_lbfgs(
    sim: &mut Simulation,
    lbfgs: &Lbfgs,
    stop: &StopCriteria,
    mut observe: impl FnMut(&MinimizeStep),
) -> Result<MinimizeReport, EngineError> {
    if !(lbfgs.memory >= 1 && lbfgs.max_step.is_finite() && lbfgs.max_step > 0.0) {
        return Err(EngineError::BadParameter(format!("L-BFGS: {lbfgs:?} is not a valid set (memory ≥ 1, max_step > 0)")));
    }
    stop.validate()?;
    sim.state_mut().zero_mobile_velocities();
    let mut order = MobileOrder::default();
    let (mut energy, mut max_force) = evaluate(sim, 0)?;
    let (mut g, mut g_new, mut d) = (Vec::new(), Vec::new(), Vec::new());
    gradient(sim, order.refresh(sim), &mut g);
    let mut pairs: VecDeque<(Vec<Vec3>, Vec<Vec3>, f64)> = VecDeque::with_capacity(lbfgs.memory);
    let mut iteration = 0u64;
    let reason = loop {
        if stop.ftol > 0.0 && max_force < stop.ftol {
            break StopReason::ForceTolerance;
        }
        if iteration == stop.max_iterations {
            break StopReason::MaxIterations;
        }
        iteration += 1;
        direction(&g, &pairs, &mut d);
        let mut slope = dot(&g, &d);
        if !(slope < 0.0) {
            pairs.clear();
            direction(&g, &pairs, &mut d);
            slope = dot(&g, &d);
        }
        let longest = d.iter().map(|v| v.x.abs().max(v.y.abs()).max(v.z.abs())).fold(0.0, f64::max);
        if longest > lbfgs.max_step {
            let cut = lbfgs.max_step / longest;
            d.iter_mut().for_each(|v| *v *= cut);
            slope *= cut;
        }
        // Backtracking line search along d from the full step.
        let previous = energy;
        let roundoff = ENERGY_ROUNDOFF * previous.abs();
        let (mut alpha, mut moved) = (1.0, 0.0);
        let mut accepted = false;
        for _ in 0..MAX_BACKTRACKS {
            displace(sim, order.refresh(sim), &d, alpha - moved);
            moved = alpha;
            let trial;
            (trial, max_force) = evaluate(sim, iteration)?;
            if trial <= previous + ARMIJO * alpha * slope + roundoff {
                energy = trial;
                accepted = true;
                break;
            }
            // Minimum of the quadratic through E(0), E'(0) and E(α), kept within [0.1, 0.5] α.
            let curvature = trial - previous - slope * alpha;
            let quadratic = if curvature > 0.0 { -slope * alpha * alpha / (2.0 * curvature) } else { 0.5 * alpha };
            alpha = quadratic.clamp(0.1 * alpha, 0.5 * alpha);
        }
        if !accepted {
            displace(sim, order.refresh(sim), &d, -moved);
            (energy, max_force) = evaluate(sim, iteration)?;
            if pairs.is_empty() {
                break StopReason::LineSearch;
            }
            // The curvature model misled the search: forget it and go down the gradient.
            pairs.clear();
            observe(&MinimizeStep { iteration, energy, max_force, uphill: true, dt: 0.0 });
            continue;
        }
        gradient(sim, order.refresh(sim), &mut g_new);
        // The oldest pair's storage is reused once the memory is full.
        let recycled = if pairs.len() == lbfgs.memory { pairs.pop_front() } else { None };
        let (mut s, mut y) = recycled.map_or_else(|| (Vec::new(), Vec::new()), |(s, y, _)| (s, y));
        s.clear();
        s.extend(d.iter().map(|v| v * alpha));
        y.clear();
        y.extend(g_new.iter().zip(&g).map(|(a, b)| a - b));
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            pairs.push_back((s, y, 1.0 / sy));
        }
        std::mem::swap(&mut g, &mut g_new);
        observe(&MinimizeStep { iteration, energy, max_force, uphill: false, dt: alpha });
        if stop.etol > 0.0 && (energy - previous).abs() < stop.etol * 0.5 * (energy.abs() + previous.abs() + EPS_ENERGY) {
            break StopReason::EnergyTolerance;
        }
    };
    sim.state_mut().zero_mobile_velocities();
    Ok(MinimizeReport { iterations: iteration, energy, max_force, reason })
}
