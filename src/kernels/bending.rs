//! Bilayer bending over dihedrals (eq. S8): `U = kb [1 - cos(θ - θ0)]`.
//!
//! A dihedral `[a, b, c, d]` is the one [`crate::mesh::Topology`] produces: shared edge `b-c`,
//! faces `(a, b, c)` and `(d, c, b)`, both outward oriented, with normals
//! `n1 = (b - a) × (c - a)` and `n2 = (c - d) × (b - d)`. θ is the angle between `n1` and `n2`,
//! signed: positive where the surface is convex across the edge (a sphere has θ > 0 on every
//! edge), negative where it is concave (the dimples of the biconcave cell):
//! `θ = atan2((n̂1 × n̂2)·ê, n̂1·n̂2)`, `ê = (c - b)/|c - b|`.
//!
//! LAMMPS's dihedral angle φ of the same four atoms is `φ = θ - π` (a flat pair has φ = 180°),
//! so `dihedral_style fourier` with `1 kb 1 θ0[deg]` is the same energy; see
//! docs/kernels/bending.md.
//!
//! Forces are the exact gradient. With `h = |n|/|c - b|` each face's height over the edge,
//! `∂θ/∂a = -n1 |c-b| / |n1|²`, `∂θ/∂d = -n2 |c-b| / |n2|²`, and the edge vertices take the
//! reaction split by where `a` and `d` project onto the edge, which makes the forces sum to
//! zero with zero torque.

use super::area::{triangle_error, COLLAPSE_RATIO};
use super::bonded::{self, NativeBonded};
use super::{KernelError, Tally};
use crate::geom::Vec3;
use std::f64::consts::PI;

const TERM: &str = "bending";

/// Bending parameters, checked and with the trigonometry of θ0 and the fold limit done once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bending {
    kb: f64,
    theta0: f64,
    fold_limit: f64,
    cos_theta0: f64,
    sin_theta0: f64,
    cos_fold_limit: f64,
}

impl Bending {
    /// Default fold limit: adjacent normals more than 120° apart mean a folded membrane.
    pub const DEFAULT_FOLD_LIMIT: f64 = 2.0 * PI / 3.0;

    /// `kb` (energy, `>= 0`; the paper's `kb = 2 kc/√3`), spontaneous angle `theta0` (radians,
    /// `|θ0| <= π`, sign as in the module docs), and `fold_limit` (radians, in `(0, π]`; `π`
    /// turns the check off): the largest angle between adjacent normals accepted.
    pub fn new(kb: f64, theta0: f64, fold_limit: f64) -> Result<Bending, KernelError> {
        let invalid = |parameter: &str, value: f64, requirement: &str| KernelError::BadParameter {
            term: TERM,
            problem: format!("{parameter} = {value} must be {requirement}"),
        };
        if !(kb.is_finite() && kb >= 0.0) {
            return Err(invalid("kb", kb, "finite and >= 0"));
        }
        if theta0.is_nan() || theta0.abs() > PI {
            return Err(invalid("theta0", theta0, "in [-pi, pi] radians"));
        }
        if !(fold_limit > 0.0 && fold_limit <= PI) {
            return Err(invalid("fold_limit", fold_limit, "in (0, pi] radians"));
        }
        Ok(Bending {
            kb,
            theta0,
            fold_limit,
            cos_theta0: theta0.cos(),
            sin_theta0: theta0.sin(),
            cos_fold_limit: if fold_limit < PI { fold_limit.cos() } else { f64::NEG_INFINITY },
        })
    }

    pub fn kb(&self) -> f64 {
        self.kb
    }

    pub fn theta0(&self) -> f64 {
        self.theta0
    }

    pub fn fold_limit(&self) -> f64 {
        self.fold_limit
    }
}

/// Why [`hinge`] refused a dihedral.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HingeFault {
    /// Face 0 `(a, b, c)` or face 1 `(d, c, b)` has collapsed or has a non-finite vertex.
    CollapsedFace(usize),
    /// The normals are `angle` radians apart, beyond the fold limit.
    Folded { angle: f64 },
}

/// The signed angle θ of dihedral `x = [a, b, c, d]` (radians, in (-π, π]). For reporting and
/// tests; [`hinge`] never computes θ itself, only its cosine and sine.
pub fn angle(x: &[Vec3; 4]) -> f64 {
    let [a, b, c, d] = x;
    let n1 = (b - a).cross(&(c - a));
    let n2 = (c - d).cross(&(b - d));
    n1.cross(&n2).dot(&(c - b).normalize()).atan2(n1.dot(&n2))
}

/// Energy and forces of one dihedral `x = [a, b, c, d]`. Two square roots and three divisions
/// (the cost LAMMPS's own dihedral styles have): the faces enter through `|n|²`, and
/// `1/(|n1||n2|) = √(1/|n1|² · 1/|n2|²)`. Always inlined: called out of line (LLVM's choice once it
/// has several callers) it costs twice as much, its positions making a round trip through memory.
#[inline(always)]
pub fn hinge(p: &Bending, x: &[Vec3; 4]) -> Result<(f64, [Vec3; 4]), HingeFault> {
    let [a, b, c, d] = x;
    let (ab, ac, db, dc) = (b - a, c - a, b - d, c - d);
    let n1 = ab.cross(&ac);
    let n2 = dc.cross(&db);
    let edge = c - b;
    let edge_sq = edge.norm_squared();
    let n1_sq = resolved_norm_squared(&n1, ab.norm_squared().max(ac.norm_squared()).max(edge_sq))
        .ok_or(HingeFault::CollapsedFace(0))?;
    let n2_sq = resolved_norm_squared(&n2, dc.norm_squared().max(db.norm_squared()).max(edge_sq))
        .ok_or(HingeFault::CollapsedFace(1))?;
    let edge_len = edge_sq.sqrt();
    let inv_edge_sq = 1.0 / edge_sq;
    let (inv_n1_sq, inv_n2_sq) = (1.0 / n1_sq, 1.0 / n2_sq);
    let inv_n1n2 = (inv_n1_sq * inv_n2_sq).sqrt();
    let cos = n1.dot(&n2) * inv_n1n2;
    // The triple product over |n1||n2||c - b|, with 1/|c - b| = |c - b|/|c - b|².
    let sin = n1.cross(&n2).dot(&edge) * (inv_n1n2 * edge_len * inv_edge_sq);
    if cos < p.cos_fold_limit {
        return Err(HingeFault::Folded { angle: sin.abs().atan2(cos) });
    }
    let energy = p.kb * (1.0 - (cos * p.cos_theta0 + sin * p.sin_theta0));
    let du_dtheta = p.kb * (sin * p.cos_theta0 - cos * p.sin_theta0);
    let grad_a = n1 * (-edge_len * inv_n1_sq);
    let grad_d = n2 * (-edge_len * inv_n2_sq);
    let along_a = (a - b).dot(&edge) * inv_edge_sq;
    let along_d = (d - b).dot(&edge) * inv_edge_sq;
    let grad_b = grad_a * (along_a - 1.0) + grad_d * (along_d - 1.0);
    let grad_c = grad_a * -along_a + grad_d * -along_d;
    let force = -du_dtheta;
    Ok((energy, [grad_a * force, grad_b * force, grad_c * force, grad_d * force]))
}

/// `|n|²` of a face with doubled area vector `n` and longest squared edge `longest_sq`, or `None`
/// if the face has collapsed by the rule of [`super::area::COLLAPSE_RATIO`]
/// (`|n| <= ratio · longest edge²`, compared squared so that no square root is taken) or has a
/// non-finite vertex.
#[inline]
fn resolved_norm_squared(n: &Vec3, longest_sq: f64) -> Option<f64> {
    let n_sq = n.norm_squared();
    let limit = COLLAPSE_RATIO * longest_sq;
    (n_sq > limit * limit).then_some(n_sq)
}

/// The bending term of a set of dihedrals with their faces (see [`accumulate`]).
struct Dihedrals<'a> {
    p: &'a Bending,
    faces: &'a [[u32; 2]],
}

impl NativeBonded<4> for Dihedrals<'_> {
    #[inline]
    fn eval(&self, k: usize, quad: &[u32; 4], _: &[usize; 4], x: &[Vec3; 4]) -> Result<(f64, [Vec3; 4]), KernelError> {
        hinge(self.p, x).map_err(|fault| dihedral_error(k, quad, &self.faces[k], x, fault, self.p.fold_limit))
    }
}

/// Adds the bending forces of all `dihedrals`. `faces[k]` are the numbers of dihedral `k`'s faces
/// `(a, b, c)` and `(d, c, b)` ([`crate::mesh::Topology::edge_triangles`]); they only name the
/// triangles in errors.
pub fn accumulate(
    p: &Bending,
    dihedrals: &[[u32; 4]],
    faces: &[[u32; 2]],
    x: &[Vec3],
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    assert_eq!(dihedrals.len(), faces.len(), "one face pair per dihedral");
    bonded::accumulate(&Dihedrals { p, faces }, dihedrals, x, f)
}

/// The error for dihedral `k` (vertices `quad`, faces `pair`) that [`hinge`] refused. A fold
/// is reported on the second face `(d, c, b)`: which of the two turned over is not defined;
/// the message gives the fold limit (radians) it went beyond.
pub fn dihedral_error(k: usize, quad: &[u32; 4], pair: &[u32; 2], x: &[Vec3; 4], fault: HingeFault, fold_limit: f64) -> KernelError {
    if !x.iter().all(|p| p.iter().all(|c| c.is_finite())) {
        return KernelError::NonFinite { term: TERM, element: k };
    }
    let [a, b, c, d] = *quad;
    match fault {
        HingeFault::CollapsedFace(0) => {
            triangle_error(TERM, pair[0] as usize, &[a, b, c], &[x[0], x[1], x[2]], None)
        }
        HingeFault::CollapsedFace(_) => {
            triangle_error(TERM, pair[1] as usize, &[d, c, b], &[x[3], x[2], x[1]], None)
        }
        HingeFault::Folded { angle } => KernelError::InvertedTriangle {
            term: TERM,
            triangle: pair[1] as usize,
            vertices: [d as usize, c as usize, b as usize],
            dihedral: k,
            angle_deg: angle.to_degrees(),
            limit_deg: fold_limit.to_degrees(),
        },
    }
}
