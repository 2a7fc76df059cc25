//! Every force term of the model, written once.
//!
//! Each term is a small module with
//! - a parameter struct (model units),
//! - an *element function*: the energy and exact forces of one spring, triangle, dihedral or
//!   connection from its vertex positions; this is the physics and the only place it lives,
//! - an *array driver* that loops the element function over a topology array, accumulates
//!   forces into `f` and returns a [`Tally`] of energy and virial; for the bonded membrane terms
//!   this is the one generic list loop of [`bonded`], which the LAMMPS layer drives too.
//!
//! The native engine and the LAMMPS plugin both call these. Kernels take positions that are
//! already unwrapped (minimum-image resolved) and know nothing about boxes, ranks or ghosts.
//! Nothing here clamps or silently repairs a bad geometry: an element outside the model's
//! domain (a spring at full extension, a zero-area triangle) is a [`KernelError`] naming it.

pub mod rng;
pub mod bonded;
pub mod spring;
pub mod viscosity;
pub mod dpd;
pub mod bending;
pub mod area;
pub mod volume;
pub mod repulsion;
pub mod coupling;
pub mod pipette;
pub mod patch;
pub mod bounce;

use crate::geom::Vec3;
use thiserror::Error;

/// Energy and virial of one term. The virial is `W_ab = Σ_atoms x_a f_b` in LAMMPS's order
/// `[xx, yy, zz, xy, xz, yz]`, computed per element from positions relative to the element's
/// first vertex, so it is independent of periodic images.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tally {
    pub energy: f64,
    pub virial: [f64; 6],
}

impl Tally {
    /// Adds one element: its energy and the forces on its `K` vertices.
    #[inline]
    pub fn add<const K: usize>(&mut self, energy: f64, x: &[Vec3; K], f: &[Vec3; K]) {
        self.energy += energy;
        for k in 1..K {
            let r = x[k] - x[0];
            let fk = &f[k];
            self.virial[0] += r.x * fk.x;
            self.virial[1] += r.y * fk.y;
            self.virial[2] += r.z * fk.z;
            self.virial[3] += r.x * fk.y;
            self.virial[4] += r.x * fk.z;
            self.virial[5] += r.y * fk.z;
        }
    }
}

impl std::ops::AddAssign for Tally {
    fn add_assign(&mut self, other: Tally) {
        self.energy += other.energy;
        for (a, b) in self.virial.iter_mut().zip(other.virial) {
            *a += b;
        }
    }
}

/// A geometry outside a term's domain. Indices are those of the arrays the kernel was given
/// (vertex indices, spring/triangle/dihedral numbers); the LAMMPS layer maps them to atom ids.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KernelError {
    #[error(
        "spring {spring} ({i}-{j}) has length {length:.6} at or beyond its full extension \
         {max_length:.6} (x = {x:.4}); the WLC force diverges there. Reduce the timestep or the load."
    )]
    SpringAtFullExtension { spring: usize, i: usize, j: usize, length: f64, max_length: f64, x: f64 },
    #[error("spring {spring} ({i}-{j}) has zero length; its repulsive force diverges")]
    SpringCollapsed { spring: usize, i: usize, j: usize },
    #[error("{term}: triangle {triangle} {vertices:?} has area {area:.3e} (reference {area0:.3e}); it has collapsed")]
    DegenerateTriangle { term: &'static str, triangle: usize, vertices: [usize; 3], area: f64, area0: f64 },
    #[error(
        "{term}: triangle {triangle} {vertices:?} is inverted (its normal turned by {angle_deg:.1}° \
         against its neighbour across dihedral {dihedral}, beyond the fold limit of {limit_deg:.1}°); \
         the membrane has folded"
    )]
    InvertedTriangle { term: &'static str, triangle: usize, vertices: [usize; 3], dihedral: usize, angle_deg: f64, limit_deg: f64 },
    #[error("{term}: element {element} has a non-finite position or velocity")]
    NonFinite { term: &'static str, element: usize },
    #[error("{term}: vertex {vertex} has a non-finite position")]
    NonFiniteVertex { term: &'static str, vertex: usize },
    #[error(
        "{term}: vertex {vertex} is {depth:.4} deep in the glass at axial position {axial:.4}, more than \
         halfway through the wall: it went through it. Raise the contact stiffness or lower the load step."
    )]
    ThroughWall { term: &'static str, vertex: usize, depth: f64, axial: f64 },
    #[error("{term}: pair {pair} ({i}-{j}) has zero separation; the direction of its force is undefined")]
    ZeroSeparation { term: &'static str, pair: usize, i: usize, j: usize },
    #[error("{term}: {problem}")]
    BadParameter { term: &'static str, problem: String },
    #[error(
        "{term}: cell {cell} encloses volume {volume:.6e} (reference {volume0:.6e}); a cell with \
         non-positive volume has leaked or turned inside out"
    )]
    NonPositiveVolume { term: &'static str, cell: usize, volume: f64, volume0: f64 },
    #[error("{term}: {message}")]
    InvalidInput { term: &'static str, message: String },
    #[error(
        "coupling {connection}: candidate bilayer triangle {triangle} {vertices:?} has zero area \
         ({area:.3e}) to round-off, so it has no closest point or normal; the bilayer has collapsed there"
    )]
    CouplingDegenerateTriangle { connection: usize, triangle: usize, vertices: [usize; 3], area: f64 },
    #[error(
        "coupling {connection}: the search for the bilayer point closest to cytoskeleton vertex \
         {cytoskeleton} still ends on a triangle at the rim of its patch after {recentres} moves \
         of its centre (now bilayer vertex {centre}, distance {distance:.4}); the cytoskeleton \
         has jumped too far over the bilayer in one step, or the surface is folded there"
    )]
    CouplingSearchNotConverged { connection: usize, cytoskeleton: usize, centre: usize, distance: f64, recentres: usize },
}

impl KernelError {
    /// Whether the error names particles by index (the variants [`Self::with_particle_offset`] renumbers).
    pub fn names_particles(&self) -> bool {
        use KernelError::*;
        matches!(
            self,
            SpringAtFullExtension { .. }
                | SpringCollapsed { .. }
                | DegenerateTriangle { .. }
                | InvertedTriangle { .. }
                | ZeroSeparation { .. }
                | NonFiniteVertex { .. }
                | ThroughWall { .. }
                | CouplingDegenerateTriangle { .. }
                | CouplingSearchNotConverged { .. }
        )
    }

    /// The same error with its particle indices (not its element numbers) raised by `offset`:
    /// the engine turns membrane indices into the atom ids of the deck and the trajectory.
    pub fn with_particle_offset(self, offset: usize) -> KernelError {
        use KernelError::*;
        let o = |i: usize| i + offset;
        match self {
            SpringAtFullExtension { spring, i, j, length, max_length, x } => SpringAtFullExtension { spring, i: o(i), j: o(j), length, max_length, x },
            SpringCollapsed { spring, i, j } => SpringCollapsed { spring, i: o(i), j: o(j) },
            DegenerateTriangle { term, triangle, vertices, area, area0 } => DegenerateTriangle { term, triangle, vertices: vertices.map(o), area, area0 },
            InvertedTriangle { term, triangle, vertices, dihedral, angle_deg, limit_deg } => {
                InvertedTriangle { term, triangle, vertices: vertices.map(o), dihedral, angle_deg, limit_deg }
            }
            ZeroSeparation { term, pair, i, j } => ZeroSeparation { term, pair, i: o(i), j: o(j) },
            NonFiniteVertex { term, vertex } => NonFiniteVertex { term, vertex: o(vertex) },
            ThroughWall { term, vertex, depth, axial } => ThroughWall { term, vertex: o(vertex), depth, axial },
            CouplingDegenerateTriangle { connection, triangle, vertices, area } => CouplingDegenerateTriangle { connection, triangle, vertices: vertices.map(o), area },
            CouplingSearchNotConverged { connection, cytoskeleton, centre, distance, recentres } => {
                CouplingSearchNotConverged { connection, cytoskeleton: o(cytoskeleton), centre: o(centre), distance, recentres }
            }
            other => other,
        }
    }
}

/// Gathers the positions of one element.
#[inline]
pub(crate) fn gather<const K: usize>(x: &[Vec3], idx: &[u32; K]) -> [Vec3; K] {
    idx.map(|i| x[i as usize])
}

/// Adds one element's forces into the force array.
#[inline]
pub(crate) fn scatter<const K: usize>(f: &mut [Vec3], idx: &[u32; K], fe: &[Vec3; K]) {
    for k in 0..K {
        f[idx[k] as usize] += fe[k];
    }
}
