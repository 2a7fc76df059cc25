//! Bilayer area constraints (eq. S9): a local term per triangle and a global term per cell.
//!
//! - Local: `U = kl (A - A0)² / (2 A0)` for each triangle with its own rest area `A0`. The
//!   one-component model's `kd` term is the same function.
//! - Global: `U = ka (A - A0)² / (2 A0)` for each cell, `A` the sum of its triangles' areas.
//!   A cell's triangles may be spread over MPI ranks, so the global term runs in two phases:
//!   [`totals`] gives per-cell partial sums (add them across ranks), then [`accumulate_global`]
//!   takes the reduced totals and adds the forces. Its energy is per cell, not per triangle:
//!   it is written to `cell_energy` so a caller can count each cell once.
//!
//! Both are translation- and rotation-invariant per triangle, so they conserve momentum and
//! angular momentum. The triangle-geometry helpers here ([`area_and_gradient`],
//! [`triangle_error`]) are shared with the bending and C/A terms.

use super::bonded::{self, NativeBonded};
use super::{gather, KernelError, Tally};
use crate::geom::{area_vector2, triangle_area, Vec3};

/// A triangle whose height over its longest edge is at most this fraction of that edge has
/// collapsed: its normal is then lost to rounding (the cross product's relative error is about
/// `ε / ratio`), so neither its direction nor the forces built from it mean anything.
pub const COLLAPSE_RATIO: f64 = 1e-10;

/// Area `|n|/2` of a triangle with doubled area vector `n`, or `None` if it has collapsed
/// (see [`COLLAPSE_RATIO`]) or has a non-finite vertex.
#[inline]
pub(crate) fn resolved_area(n: &Vec3, x: &[Vec3; 3]) -> Option<f64> {
    let n_len = n.norm();
    (n_len > COLLAPSE_RATIO * longest_edge_squared(x)).then_some(0.5 * n_len)
}

#[inline]
fn longest_edge_squared([a, b, c]: &[Vec3; 3]) -> f64 {
    (b - a).norm_squared().max((c - b).norm_squared()).max((a - c).norm_squared())
}

/// Area of triangle `x = [a, b, c]` and its gradient with respect to each vertex,
/// `∂A/∂a = ½ n̂ × (c - b)` and cyclically, or `None` if the triangle has collapsed or has a
/// non-finite vertex. The three gradients sum to zero and have zero net torque.
#[inline]
pub fn area_and_gradient(x: &[Vec3; 3]) -> Option<(f64, [Vec3; 3])> {
    let [a, b, c] = x;
    let n = area_vector2(a, b, c);
    let area = resolved_area(&n, x)?;
    let half_unit_normal = n * (0.25 / area);
    Some((
        area,
        [half_unit_normal.cross(&(c - b)), half_unit_normal.cross(&(a - c)), half_unit_normal.cross(&(b - a))],
    ))
}

/// `k (q - q0)² / (2 q0)` and its derivative `k (q - q0) / q0`: the penalty of the local and
/// global area terms and of the volume term.
#[inline]
pub fn penalty(k: f64, q: f64, q0: f64) -> (f64, f64) {
    let strain = (q - q0) / q0;
    (0.5 * k * strain * (q - q0), k * strain)
}

/// The error for triangle `t` that [`area_and_gradient`] refused: a non-finite vertex, or a
/// collapsed triangle. `area0` is the term's rest area for it; a term without one passes
/// `None` and the area of the equilateral triangle on the longest edge is reported as the
/// scale it collapsed from.
pub fn triangle_error(term: &'static str, t: usize, tri: &[u32; 3], x: &[Vec3; 3], area0: Option<f64>) -> KernelError {
    if !x.iter().all(|p| p.iter().all(|c| c.is_finite())) {
        return KernelError::NonFinite { term, element: t };
    }
    KernelError::DegenerateTriangle {
        term,
        triangle: t,
        vertices: tri.map(|v| v as usize),
        area: triangle_area(&x[0], &x[1], &x[2]),
        area0: area0.unwrap_or_else(|| 0.25 * 3f64.sqrt() * longest_edge_squared(x)),
    }
}

/// Checks a stiffness a user supplied: finite and not negative.
pub(crate) fn check_stiffness(term: &'static str, name: &str, k: f64) -> Result<(), KernelError> {
    if k.is_finite() && k >= 0.0 {
        Ok(())
    } else {
        Err(KernelError::BadParameter { term, problem: format!("{name} = {k} must be finite and >= 0") })
    }
}

/// Checks a rest area or volume (`name[index]`): finite and positive.
#[inline]
pub(crate) fn check_reference(term: &'static str, name: &str, index: usize, q0: f64) -> Result<(), KernelError> {
    if q0.is_finite() && q0 > 0.0 {
        Ok(())
    } else {
        Err(KernelError::BadParameter { term, problem: format!("{name}[{index}] = {q0} must be finite and > 0") })
    }
}

const LOCAL: &str = "local area";
const GLOBAL: &str = "global area";

/// Local area stiffness `kl` (model energy per area; the paper uses 5000).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalArea {
    kl: f64,
}

impl LocalArea {
    pub fn new(kl: f64) -> Result<LocalArea, KernelError> {
        check_stiffness(LOCAL, "kl", kl)?;
        Ok(LocalArea { kl })
    }

    pub fn kl(&self) -> f64 {
        self.kl
    }
}

/// Energy and forces of one triangle with rest area `area0 > 0`; `None` if it has collapsed.
#[inline]
pub fn local_triangle(p: &LocalArea, area0: f64, x: &[Vec3; 3]) -> Option<(f64, [Vec3; 3])> {
    let (area, grad) = area_and_gradient(x)?;
    let (energy, slope) = penalty(p.kl, area, area0);
    Some((energy, grad.map(|g| g * -slope)))
}

/// The local area term of a set of triangles, each with its own rest area.
struct LocalTriangles<'a> {
    p: &'a LocalArea,
    area0: &'a [f64],
}

impl NativeBonded<3> for LocalTriangles<'_> {
    #[inline]
    fn eval(&self, t: usize, tri: &[u32; 3], _: &[usize; 3], x: &[Vec3; 3]) -> Result<(f64, [Vec3; 3]), KernelError> {
        let a0 = self.area0[t];
        check_reference(LOCAL, "area0", t, a0)?;
        local_triangle(self.p, a0, x).ok_or_else(|| triangle_error(LOCAL, t, tri, x, Some(a0)))
    }
}

/// Adds the local area forces of all `triangles`, each with its own rest area `area0[t]`.
pub fn accumulate_local(
    p: &LocalArea,
    triangles: &[[u32; 3]],
    area0: &[f64],
    x: &[Vec3],
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    assert_eq!(triangles.len(), area0.len(), "one rest area per triangle");
    bonded::accumulate(&LocalTriangles { p, area0 }, triangles, x, f)
}

/// Global (per-cell) area stiffness `ka`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalArea {
    ka: f64,
}

impl GlobalArea {
    pub fn new(ka: f64) -> Result<GlobalArea, KernelError> {
        check_stiffness(GLOBAL, "ka", ka)?;
        Ok(GlobalArea { ka })
    }

    pub fn ka(&self) -> f64 {
        self.ka
    }
}

/// Phase 1: adds each triangle's area to `totals[cell_of_triangle[t]]`. Zero `totals` first;
/// with the triangles split over ranks, sum the ranks' `totals` before phase 2.
pub fn totals(
    triangles: &[[u32; 3]],
    cell_of_triangle: &[u32],
    x: &[Vec3],
    totals: &mut [f64],
) -> Result<(), KernelError> {
    add_cell_sums(GLOBAL, triangles, cell_of_triangle, x, totals, |[a, b, c]| triangle_area(a, b, c))
}

/// Adds `quantity` of each triangle to its cell's entry of `totals`: phase 1 of the per-cell
/// terms (global area, volume). A non-finite contribution is an error naming the triangle.
pub(crate) fn add_cell_sums(
    term: &'static str,
    triangles: &[[u32; 3]],
    cell_of_triangle: &[u32],
    x: &[Vec3],
    totals: &mut [f64],
    quantity: impl Fn(&[Vec3; 3]) -> f64,
) -> Result<(), KernelError> {
    assert_eq!(triangles.len(), cell_of_triangle.len(), "one cell index per triangle");
    for (t, (tri, &cell)) in triangles.iter().zip(cell_of_triangle).enumerate() {
        let q = quantity(&gather(x, tri));
        if !q.is_finite() {
            return Err(KernelError::NonFinite { term, element: t });
        }
        totals[cell as usize] += q;
    }
    Ok(())
}

/// Phase 2: with the reduced per-cell `area` totals and rest areas `area0`, writes each cell's
/// energy to `cell_energy` and adds the forces on `triangles` (this rank's share). The
/// returned tally holds the virial of these triangles; its energy is zero because the energy
/// belongs to cells: add `cell_energy` once per cell.
#[allow(clippy::too_many_arguments)]
pub fn accumulate_global(
    p: &GlobalArea,
    triangles: &[[u32; 3]],
    cell_of_triangle: &[u32],
    area: &[f64],
    area0: &[f64],
    x: &[Vec3],
    f: &mut [Vec3],
    cell_energy: &mut [f64],
) -> Result<Tally, KernelError> {
    assert_eq!(triangles.len(), cell_of_triangle.len(), "one cell index per triangle");
    assert!(area.len() == area0.len() && area.len() == cell_energy.len(), "one total, rest area and energy per cell");
    for (cell, (&a, &a0)) in area.iter().zip(area0).enumerate() {
        check_reference(GLOBAL, "area0", cell, a0)?;
        if !a.is_finite() {
            return Err(KernelError::NonFinite { term: GLOBAL, element: cell });
        }
        cell_energy[cell] = penalty(p.ka, a, a0).0;
    }
    bonded::accumulate(&GlobalTriangles { p, cell_of_triangle, area, area0 }, triangles, x, f)
}

/// The forces of phase 2 of the global area term: each triangle pulled by its cell's strain.
struct GlobalTriangles<'a> {
    p: &'a GlobalArea,
    cell_of_triangle: &'a [u32],
    area: &'a [f64],
    area0: &'a [f64],
}

impl NativeBonded<3> for GlobalTriangles<'_> {
    #[inline]
    fn eval(&self, t: usize, tri: &[u32; 3], _: &[usize; 3], x: &[Vec3; 3]) -> Result<(f64, [Vec3; 3]), KernelError> {
        let cell = self.cell_of_triangle[t] as usize;
        let (_, grad) = area_and_gradient(x).ok_or_else(|| triangle_error(GLOBAL, t, tri, x, None))?;
        let slope = penalty(self.p.ka, self.area[cell], self.area0[cell]).1;
        Ok((0.0, grad.map(|g| g * -slope)))
    }
}
