//! Area repulsion of the prestressed cytoskeleton (the `C/A` alternative of S6–S7):
//! `U = C / A` for each cytoskeleton triangle, replacing the springs' power-law term.
//!
//! The force `(C/A²) ∇A` pushes the triangle's vertices apart and diverges as the area goes to
//! zero, so a collapsed triangle is an error. Per triangle it is translation- and
//! rotation-invariant: it conserves momentum and angular momentum.

use super::area::{area_and_gradient, triangle_error};
use super::bonded::{self, NativeBonded};
use super::{KernelError, Tally};
use crate::geom::Vec3;

const TERM: &str = "C/A repulsion";

/// The coefficient `C` (energy × area, model units), the same for every triangle or one per
/// triangle. Every `C` must be finite and `>= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Strength<'a> {
    Uniform(f64),
    PerTriangle(&'a [f64]),
}

/// Energy `C/A` of one triangle and its forces `(C/A²) ∇A`; `None` if it has collapsed.
#[inline]
pub fn triangle(c: f64, x: &[Vec3; 3]) -> Option<(f64, [Vec3; 3])> {
    let (area, grad) = area_and_gradient(x)?;
    let energy = c / area;
    let push = energy / area;
    Some((energy, grad.map(|g| g * push)))
}

/// The C/A term of a set of triangles.
struct Triangles<'a> {
    strength: Strength<'a>,
}

impl NativeBonded<3> for Triangles<'_> {
    /// A uniform C was checked by [`accumulate`]; a per-triangle one is checked here.
    #[inline]
    fn eval(&self, t: usize, tri: &[u32; 3], _: &[usize; 3], x: &[Vec3; 3]) -> Result<(f64, [Vec3; 3]), KernelError> {
        let c = match self.strength {
            Strength::Uniform(c) => c,
            Strength::PerTriangle(cs) => check_c(Some(t), cs[t]).map(|_| cs[t])?,
        };
        triangle(c, x).ok_or_else(|| triangle_error(TERM, t, tri, x, None))
    }
}

/// Adds the C/A forces of all `triangles`.
pub fn accumulate(strength: &Strength, triangles: &[[u32; 3]], x: &[Vec3], f: &mut [Vec3]) -> Result<Tally, KernelError> {
    match *strength {
        Strength::Uniform(c) => check_c(None, c)?,
        Strength::PerTriangle(cs) => assert_eq!(cs.len(), triangles.len(), "one C per triangle"),
    }
    bonded::accumulate(&Triangles { strength: *strength }, triangles, x, f)
}

fn check_c(triangle: Option<usize>, c: f64) -> Result<(), KernelError> {
    if c.is_finite() && c >= 0.0 {
        return Ok(());
    }
    let name = triangle.map_or_else(|| "C".to_string(), |t| format!("C[{t}]"));
    Err(KernelError::BadParameter { term: TERM, problem: format!("{name} = {c} must be finite and >= 0") })
}
