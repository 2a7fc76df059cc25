//! A constant force on a patch of vertices: the bead of an optical-tweezers stretching
//! experiment (docs/scenes.md, stretching), glued to the membrane over a contact about 2 µm across.
//!
//! The total force `F` is shared equally, `F/n` on each of the patch's `n` vertices, with the
//! energy `-F·x/n` per vertex (the potential of a constant force), so that a minimiser sees
//! `E = -F·X̄`, `X̄` the patch's mean position. This is exactly LAMMPS's
//! `fix addforce Fx/n Fy/n Fz/n` on the patch's atoms with `fix_modify energy yes` (whose
//! energy is `-Σ f·x` over unwrapped positions). The virial is `Σ x_a f_b` about the origin.
//!
//! [`select`] picks a patch: the vertices within a distance of the one farthest along a
//! direction (the cell's end along `±x` for a stretch along `x`).

use super::{KernelError, Tally};
use crate::geom::Vec3;

const TERM: &str = "patch force";

/// The total force on one patch (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchForce {
    total: Vec3,
}

impl PatchForce {
    pub fn new(total: Vec3) -> Result<PatchForce, KernelError> {
        if !total.iter().all(|c| c.is_finite()) {
            return Err(KernelError::BadParameter { term: TERM, problem: format!("total force {total:?} is not finite") });
        }
        Ok(PatchForce { total })
    }

    pub fn total(&self) -> Vec3 {
        self.total
    }
}

/// Energy `-F·x/n` and force `F/n` of one vertex of an `n`-vertex patch.
#[inline]
pub fn patch_vertex(p: &PatchForce, n: usize, x: &Vec3) -> (f64, Vec3) {
    let f = p.total / n as f64;
    (-f.dot(x), f)
}

/// Adds `F/n` to each of the patch's `vertices` (distinct, non-empty).
pub fn accumulate(p: &PatchForce, vertices: &[u32], x: &[Vec3], f: &mut [Vec3]) -> Result<Tally, KernelError> {
    if vertices.is_empty() {
        return Err(KernelError::InvalidInput { term: TERM, message: "the patch has no vertices".into() });
    }
    let mut tally = Tally::default();
    for &v in vertices {
        let xv = x[v as usize];
        if !xv.iter().all(|c| c.is_finite()) {
            return Err(KernelError::NonFiniteVertex { term: TERM, vertex: v as usize });
        }
        let (e, fv) = patch_vertex(p, vertices.len(), &xv);
        f[v as usize] += fv;
        tally.energy += e;
        for (w, c) in tally.virial.iter_mut().zip([xv.x * fv.x, xv.y * fv.y, xv.z * fv.z, xv.x * fv.y, xv.x * fv.z, xv.y * fv.z]) {
            *w += c;
        }
    }
    Ok(tally)
}

/// The patch at the end of a cell along `direction`: of the `candidates` (vertex indices, e.g.
/// a cell's bilayer), the one farthest along `direction` (the lowest index among ties) and
/// every other within distance `radius` of it, in increasing index order.
pub fn select(x: &[Vec3], candidates: &[u32], direction: &Vec3, radius: f64) -> Result<Vec<u32>, KernelError> {
    let bad = |problem: String| Err(KernelError::BadParameter { term: TERM, problem });
    if !(direction.iter().all(|c| c.is_finite()) && direction.norm() > 0.0) {
        return bad(format!("patch direction {direction:?} must be finite and non-zero"));
    }
    if !(radius.is_finite() && radius >= 0.0) {
        return bad(format!("patch radius {radius} must be finite and >= 0"));
    }
    let mut sorted = candidates.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let Some(&tip) = sorted.iter().reduce(|best, v| if x[*v as usize].dot(direction) > x[*best as usize].dot(direction) { v } else { best })
    else {
        return Err(KernelError::InvalidInput { term: TERM, message: "no candidate vertices for the patch".into() });
    };
    let centre = x[tip as usize];
    Ok(sorted.into_iter().filter(|&v| (x[v as usize] - centre).norm() <= radius).collect())
}
