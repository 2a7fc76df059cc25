//! Normal damping, tangential friction and the random force of a connection (S12–S14).
//!
//! With `u = v_p − Σ w_k v_k` the velocity of `p` relative to the bilayer at `q` (the same
//! weights `w` that hand the reaction to the triangle) and `n` the unit normal of the triangle
//! holding `q`, the force on `p` is
//! `F = −Γ u + F_R`, `Γ = cbs n n + fbs (1 − n n)`,
//! and `−w_k F` goes to triangle vertex `k`. S14's random force,
//! `F_R Δt = √(2kBT) (√(2 fbs) dW^A + √(3 cbs) tr[dW]/3 · 1)·n`, has covariance
//! `⟨F_R F_Rᵀ⟩ = (2 kBT/Δt) Γ` (the fluctuation–dissipation relation for Γ):
//! `dW^A n = ω × n` with `ω` the three independent entries of the antisymmetric part, each of
//! variance Δt/2, so `⟨(dW^A n)(dW^A n)ᵀ⟩ = (Δt/2)(1 − n n)`; `tr[dW]/3` has variance Δt/3 and
//! is independent of `ω` (diagonal versus off-diagonal entries). The same distribution is drawn
//! here from three standard normals `ξ` (of one Philox block):
//! `F_R = √(2kBT/Δt) (√fbs ξ + (√cbs − √fbs)(ξ·n) n)`: its normal part `√cbs (ξ·n)` and its
//! tangential part `√fbs (ξ − (ξ·n) n)` are independent Gaussians of variances cbs and
//! fbs (1 − n n), as required. Written this way, the force depends on `n` only through
//! `cbs − fbs`: with the paper's `cbs = fbs` the whole dissipative force is `−fbs u + √fbs ξ`,
//! independent of which of two triangles meeting at an edge or a vertex holds `q`. The triangle
//! choice there is decided by round-off (the normal jumps, `q` and the weights do not), so a
//! form that changed with `n` would turn round-off into an O(1) change of the noise and make
//! two correct codes (or two rank layouts) part after the first such step.
//! Because the force on `p` and its reactions use the same weights as `u`, the pair obeys
//! fluctuation–dissipation for any weights, exact or one-third.

use super::{element_indices, is_finite, project_all, Coupling, CouplingMap, Projections, TERM};
use crate::geom::{area_vector2, Vec3};
use crate::kernels::rng::{pair_normals, Stream};
use crate::kernels::viscosity::check_timestep;
use crate::kernels::{scatter, KernelError, Tally};

/// Dissipation and noise of the connections (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thermostat {
    /// Normal damping coefficient cbs (≥ 0).
    pub cbs: f64,
    /// Tangential friction coefficient fbs (≥ 0).
    pub fbs: f64,
    /// Thermal energy kBT (≥ 0).
    pub kbt: f64,
    /// Timestep Δt (> 0): the random force is an impulse per step.
    pub dt: f64,
    /// Seed of the counter-based random numbers.
    pub seed: u32,
}

impl Thermostat {
    pub fn validate(&self) -> Result<(), KernelError> {
        for (name, value) in [("cbs", self.cbs), ("fbs", self.fbs), ("kbt", self.kbt)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(super::invalid(name, value, "must be finite and >= 0"));
            }
        }
        check_timestep(TERM, self.dt)
    }
}

/// `u = v_p − Σ w_k v_k` from the velocities `[v_p, v_a, v_b, v_c]`.
#[inline]
pub fn relative_velocity(v: &[Vec3; 4], weights: &[f64; 3]) -> Vec3 {
    v[0] - v[1] * weights[0] - v[2] * weights[1] - v[3] * weights[2]
}

/// The force on `p`: `−fbs u − (cbs − fbs)(u·n) n + √(2kBT/Δt) (√fbs ξ + (√cbs − √fbs)(ξ·n) n)`
/// with `ξ = zeta[0..3]`, for unit normal `n` and standard normals `zeta` (`zeta[3]` unused).
#[inline]
pub fn connection_force(th: &Thermostat, u: &Vec3, n: &Vec3, zeta: &[f64; 4]) -> Vec3 {
    let scale = (2.0 * th.kbt / th.dt).sqrt();
    let xi = Vec3::new(zeta[0], zeta[1], zeta[2]);
    let (sqrt_c, sqrt_f) = (th.cbs.sqrt(), th.fbs.sqrt());
    let random = (xi * sqrt_f + n * ((sqrt_c - sqrt_f) * xi.dot(n))) * scale;
    u * (-th.fbs) - n * ((th.cbs - th.fbs) * u.dot(n)) + random
}

/// Adds the dissipative and random forces of all intact connections to `f`, at `step`, with
/// the global particle ids `ids` keying the random numbers (so the result does not depend on
/// the order of the connections or on how they are split between calls). `broken` is read
/// only: call [`super::elastic::accumulate`] first in a step so that a bond breaking now also
/// stops its friction now; `centres` are the search centres, as there. For a step with both,
/// [`super::accumulate`] does them from one search. The tally has zero energy and the virial of
/// these forces.
#[allow(clippy::too_many_arguments)]
pub fn accumulate(
    params: &Coupling,
    th: &Thermostat,
    map: &CouplingMap,
    x: &[Vec3],
    v: &[Vec3],
    ids: &[u32],
    step: u64,
    broken: &[bool],
    centres: &mut [u32],
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    th.validate()?;
    check_arrays(map, v, ids, f)?;
    let mut work = Projections::new();
    project_all(map, x, broken, centres, &mut work)?;
    accumulate_projected(params, th, map, x, v, ids, step, &work, broken, f)
}

/// Checks the arrays only this part reads (positions and state are checked by the search).
pub(super) fn check_arrays(map: &CouplingMap, v: &[Vec3], ids: &[u32], f: &[Vec3]) -> Result<(), KernelError> {
    map.check_len("velocity", v.len())?;
    map.check_len("id", ids.len())?;
    map.check_len("force", f.len())
}

/// The dissipative and random forces at the projections of `work` (found for these positions),
/// skipping the connections `broken` now marks, including those that broke since the search.
#[allow(clippy::too_many_arguments)]
pub(super) fn accumulate_projected(
    params: &Coupling,
    th: &Thermostat,
    map: &CouplingMap,
    x: &[Vec3],
    v: &[Vec3],
    ids: &[u32],
    step: u64,
    work: &Projections,
    broken: &[bool],
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    let mut tally = Tally::default();
    for (j, proj) in work.found.iter().enumerate() {
        let Some(proj) = proj.as_ref().filter(|_| !broken[j]) else { continue };
        let idx = element_indices(map, j, proj);
        let xe = idx.map(|i| x[i as usize]);
        let ve = idx.map(|i| v[i as usize]);
        if !ve.iter().all(is_finite) {
            return Err(KernelError::NonFinite { term: TERM, element: j });
        }
        let weights = params.reaction.weights(&proj.closest.weights);
        let u = relative_velocity(&ve, &weights);
        let n = area_vector2(&xe[1], &xe[2], &xe[3]).normalize();
        let [cyto, partner] = map.connections[j];
        let partner = map.vertices[partner as usize];
        let zeta = pair_normals(th.seed, step, Stream::Coupling, 0, ids[cyto as usize], ids[partner as usize]);
        let fp = connection_force(th, &u, &n, &zeta);
        let fe = [fp, fp * -weights[0], fp * -weights[1], fp * -weights[2]];
        tally.add(0.0, &xe, &fe);
        scatter(f, &idx, &fe);
    }
    Ok(tally)
}
