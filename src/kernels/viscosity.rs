//! Membrane viscosity on the edges of either network (eqs. S16–S17, Fedosov et al. 2010).
//!
//! Dissipative force on end `i` of edge `ij`: `F_D = -γT v_ij - γC (v_ij·e_ij) e_ij`.
//! Random force: the paper writes it (S17) as `F_R Δt = √(2kBT) (√(2γT) dW̄ˢ + √(3γC - γT)
//! tr[dW]/3 · 1)·e_ij` with `dW` a 3×3 matrix of Wiener increments. That vector is Gaussian
//! with covariance `2kBT/Δt (γT 1 + γC e e)`, the fluctuation–dissipation partner of `F_D`;
//! only this distribution matters, so the kernel draws it from three normals `ξ` instead of
//! nine: `F_R = √(2kBT/Δt) [√γT ξ + (√(γT + γC) - √γT)(ξ·e) e]`, which has exactly the same
//! covariance (derivation in docs/kernels/viscosity.md). The term carries no energy. The `γC`
//! parts are central; the `γT` parts are not, so the term conserves momentum but not angular
//! momentum unless `γT = 0`.

use super::rng::{pair_normals, Stream};
use super::bonded::{self, Motion, NativeBonded};
use super::{KernelError, Tally};
use crate::geom::Vec3;

const TERM: &str = "membrane viscosity";

/// Friction coefficients of one network and the temperature they equilibrate to (model units).
/// Built only through [`Viscosity::new`], which enforces `3γC > γT`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viscosity {
    gamma_t: f64,
    gamma_c: f64,
    kbt: f64,
}

/// The two random-force amplitudes for one timestep: `√(2kBT γT/Δt)` on every direction and
/// the extra `√(2kBT/Δt) (√(γT + γC) - √γT)` along the edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseAmplitudes {
    isotropic: f64,
    axial: f64,
}

impl Viscosity {
    /// Checks `γT ≥ 0`, `3γC > γT` (the trace amplitude `√(3γC - γT)` must be real; the paper
    /// requires the strict inequality) and `kBT ≥ 0`, all finite.
    pub fn new(gamma_t: f64, gamma_c: f64, kbt: f64) -> Result<Viscosity, KernelError> {
        let bad = |problem: String| Err(KernelError::BadParameter { term: TERM, problem });
        if !(gamma_t.is_finite() && gamma_t >= 0.0) {
            return bad(format!("γT = {gamma_t} must be finite and ≥ 0"));
        }
        if !(gamma_c.is_finite() && 3.0 * gamma_c > gamma_t) {
            return bad(format!(
                "needs 3γC > γT for a real random trace amplitude √(3γC - γT), \
                 but γT = {gamma_t} and γC = {gamma_c} (3γC = {})",
                3.0 * gamma_c
            ));
        }
        if !(kbt.is_finite() && kbt >= 0.0) {
            return bad(format!("kBT = {kbt} must be finite and ≥ 0"));
        }
        Ok(Viscosity { gamma_t, gamma_c, kbt })
    }

    pub fn gamma_t(&self) -> f64 {
        self.gamma_t
    }

    pub fn gamma_c(&self) -> f64 {
        self.gamma_c
    }

    pub fn kbt(&self) -> f64 {
        self.kbt
    }

    /// The 2-D membrane viscosity of a regular triangular network, `η = √3 γT + √3 γC / 4` (S18).
    pub fn membrane_viscosity(&self) -> f64 {
        3f64.sqrt() * (self.gamma_t + 0.25 * self.gamma_c)
    }

    /// The random-force amplitudes at timestep `dt` (> 0).
    pub fn noise_amplitudes(&self, dt: f64) -> Result<NoiseAmplitudes, KernelError> {
        check_timestep(TERM, dt)?;
        let scale = (2.0 * self.kbt / dt).sqrt();
        let isotropic = scale * self.gamma_t.sqrt();
        Ok(NoiseAmplitudes { isotropic, axial: scale * (self.gamma_t + self.gamma_c).sqrt() - isotropic })
    }
}

/// `Err` unless `dt` is positive and finite.
pub(crate) fn check_timestep(term: &'static str, dt: f64) -> Result<(), KernelError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(KernelError::BadParameter { term, problem: format!("timestep Δt = {dt} must be positive and finite") })
    }
}

/// The random vector `ξ` (three standard normals) of the directed edge `i → j` (global ids)
/// at `step`, from block 0 of the viscosity stream. It belongs to the edge directed from the
/// lower to the higher id, so `edge_normals(.., j, i) = -edge_normals(.., i, j)`: the random
/// force is then exactly antisymmetric whichever end a caller calls `i`.
#[inline]
pub fn edge_normals(seed: u32, step: u64, i: u32, j: u32) -> [f64; 3] {
    let [a, b, c, _] = pair_normals(seed, step, Stream::MembraneViscosity, 0, i, j);
    if i < j {
        [a, b, c]
    } else {
        [-a, -b, -c]
    }
}

/// Dissipative plus random force on end `j` of one edge, from `d = x_j - x_i`,
/// `w = v_j - v_i` and the edge's normals `xi` (see [`edge_normals`]); the force on `i` is the
/// negative. `None` when `d` has zero or non-finite length.
#[inline]
pub fn edge_force(p: &Viscosity, amp: &NoiseAmplitudes, d: &Vec3, w: &Vec3, xi: &[f64; 3]) -> Option<Vec3> {
    let l2 = d.norm_squared();
    if !(l2 > 0.0 && l2.is_finite()) {
        return None;
    }
    let e = d / l2.sqrt();
    let xi = Vec3::new(xi[0], xi[1], xi[2]);
    let dissipative = -p.gamma_t * w - p.gamma_c * w.dot(&e) * e;
    Some(dissipative + amp.isotropic * xi + amp.axial * xi.dot(&e) * e)
}

/// The viscous edges of one network in motion `m`, with the noise amplitudes at `m.dt`.
struct Edges<'a> {
    p: &'a Viscosity,
    amp: NoiseAmplitudes,
    m: Motion<'a>,
}

impl<'a> Edges<'a> {
    /// `Err` for a timestep [`Viscosity::noise_amplitudes`] refuses.
    fn new(p: &'a Viscosity, m: Motion<'a>) -> Result<Edges<'a>, KernelError> {
        Ok(Edges { p, amp: p.noise_amplitudes(m.dt)?, m })
    }
}

impl NativeBonded<2> for Edges<'_> {
    /// No energy; the dissipative and random force, `[-fj, fj]`.
    #[inline]
    fn eval(&self, k: usize, ends: &[u32; 2], v: &[usize; 2], x: &[Vec3; 2]) -> Result<(f64, [Vec3; 2]), KernelError> {
        let ve = self.m.velocities(v);
        let [i, j] = self.m.ids(v);
        let xi = edge_normals(self.m.seed, self.m.step, i, j);
        let d = x[1] - x[0];
        let fj = edge_force(self.p, &self.amp, &d, &(ve[1] - ve[0]), &xi)
            .filter(|fj| fj.iter().all(|c| c.is_finite()))
            .ok_or_else(|| edge_error(k, ends, &d))?;
        Ok((0.0, [-fj, fj]))
    }
}

/// Adds the viscous and random forces of all `edges` (vertex pairs). `ids` are the global
/// ids that key the noise, `step` the timestep number, `dt` the timestep. The tally has no
/// energy, only the virial.
#[allow(clippy::too_many_arguments)]
pub fn accumulate(
    p: &Viscosity,
    edges: &[[u32; 2]],
    x: &[Vec3],
    v: &[Vec3],
    ids: &[u32],
    seed: u32,
    step: u64,
    dt: f64,
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    assert!(v.len() == x.len() && ids.len() == x.len(), "one velocity and one id per position");
    bonded::accumulate(&Edges::new(p, Motion { v, ids, seed, step, dt })?, edges, x, f)
}

fn edge_error(k: usize, ends: &[u32; 2], d: &Vec3) -> KernelError {
    if d.norm_squared() == 0.0 {
        KernelError::ZeroSeparation { term: TERM, pair: k, i: ends[0] as usize, j: ends[1] as usize }
    } else {
        KernelError::NonFinite { term: TERM, element: k }
    }
}
