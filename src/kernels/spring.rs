//! Cytoskeleton spring: worm-like chain plus power-law repulsion (WLC+POW), eq. S6.
//!
//! `U(l) = kBT lm (3x² - 2x³) / (4p (1 - x)) + kp / ((n - 1) l^(n-1))`, `x = l / lm`.
//!
//! Its tension is `dU/dl = (kBT/p) [1/(4(1-x)²) - 1/4 + x] - kp / l^n`. Each spring has its own
//! maximum length `lm = l0 / x0` and its own `kp`, chosen so that the spring is force-free at
//! its stress-free length `l0` (see [`SpringRest::stress_free`]).

use super::bonded::{self, NativeBonded};
use super::{KernelError, Tally};
use crate::geom::Vec3;

/// The force law shared by all springs of a network (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WlcPow {
    /// Thermal energy kBT.
    pub kbt: f64,
    /// Persistence length p.
    pub p: f64,
    /// Integer exponent n of the repulsion (the paper uses 2); must be ≥ 2. An integer keeps
    /// the power a couple of multiplications instead of `powf`.
    pub n: i32,
}

/// What makes one spring different from the others: its maximum extension and repulsion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringRest {
    /// Contour (maximum) length lm.
    pub l_max: f64,
    /// Repulsion coefficient kp.
    pub kp: f64,
}

impl WlcPow {
    /// WLC tension `(kBT/p) [1/(4(1-x)²) - 1/4 + x]` at `x = l/lm`; positive pulls the ends together.
    #[inline]
    pub fn wlc_tension(&self, x: f64) -> f64 {
        let s = 1.0 - x;
        self.kbt / self.p * (0.25 / (s * s) - 0.25 + x)
    }
}

impl SpringRest {
    /// The spring that is force-free at length `l0` with `lm = l0 / x0`:
    /// `kp = l0^n · (kBT/p) [1/(4(1-x0)²) - 1/4 + x0]`.
    pub fn stress_free(law: &WlcPow, l0: f64, x0: f64) -> SpringRest {
        SpringRest { l_max: l0 / x0, kp: int_pow(l0, law.n) * law.wlc_tension(x0) }
    }
}

/// `x^n` for the repulsion exponent: the paper's n = 2 (powers 1 and 2) inline; others through
/// `powi`, a library call for an exponent not known at compile time. The same bits as `powi`.
#[inline]
fn int_pow(x: f64, n: i32) -> f64 {
    match n {
        1 => x,
        2 => x * x,
        _ => x.powi(n),
    }
}

/// Energy of one spring and the force on its second end `j`, from `d = x_j - x_i`
/// (the force on `i` is the negative). `Err(x)` when `x = l/lm ≥ 1`; `Err(0.0)` at `l = 0`.
/// Four divisions (`x`, `1/l`, `1/(1 - x)`, `kBT/p`) and one square root.
#[inline]
pub fn wlc_pow(law: &WlcPow, rest: &SpringRest, d: &Vec3) -> Result<(f64, Vec3), f64> {
    let l = d.norm();
    let x = l / rest.l_max;
    if !(x < 1.0) || l == 0.0 {
        return Err(if l == 0.0 { 0.0 } else { x });
    }
    let (inv_l, inv_s) = (1.0 / l, 1.0 / (1.0 - x));
    let kbt_p = law.kbt / law.p;
    let repulsion = rest.kp * int_pow(inv_l, law.n - 1); // kp / l^(n-1)
    let energy = 0.25 * kbt_p * rest.l_max * x * x * (3.0 - 2.0 * x) * inv_s + repulsion / (law.n - 1) as f64;
    // wlc_tension(x) - kp / l^n, with the reciprocals above.
    let tension = kbt_p * (0.25 * inv_s * inv_s - 0.25 + x) - repulsion * inv_l;
    Ok((energy, d * (-tension * inv_l)))
}

/// The springs of a network: the shared law and each spring's rest parameters.
struct Springs<'a> {
    law: &'a WlcPow,
    rest: &'a [SpringRest],
}

impl NativeBonded<2> for Springs<'_> {
    #[inline]
    fn eval(&self, s: usize, ends: &[u32; 2], _: &[usize; 2], x: &[Vec3; 2]) -> Result<(f64, [Vec3; 2]), KernelError> {
        let rest = &self.rest[s];
        let d = x[1] - x[0];
        let (e, fj) = wlc_pow(self.law, rest, &d).map_err(|xr| spring_error(s, ends, &d, rest, xr))?;
        Ok((e, [-fj, fj]))
    }
}

/// Adds the forces of all `springs` (vertex pairs) with per-spring `rest` parameters.
pub fn accumulate(
    law: &WlcPow,
    springs: &[[u32; 2]],
    rest: &[SpringRest],
    x: &[Vec3],
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    assert_eq!(springs.len(), rest.len(), "one rest state per spring");
    bonded::accumulate(&Springs { law, rest }, springs, x, f)
}

/// The error for spring `s` whose element function refused its length.
pub fn spring_error(s: usize, ends: &[u32; 2], d: &Vec3, rest: &SpringRest, x: f64) -> KernelError {
    let (i, j) = (ends[0] as usize, ends[1] as usize);
    if !d.iter().all(|c| c.is_finite()) {
        KernelError::NonFinite { term: "spring", element: s }
    } else if x == 0.0 {
        KernelError::SpringCollapsed { spring: s, i, j }
    } else {
        KernelError::SpringAtFullExtension { spring: s, i, j, length: d.norm(), max_length: rest.l_max, x }
    }
}
