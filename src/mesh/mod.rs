//! Closed triangulated surfaces: the [`Mesh`] (vertices and outward-oriented triangles) and
//! the [`Topology`] derived from it (edges, dihedrals, adjacency), with the checks that make a
//! mesh usable as a cell membrane: closed, two-manifold, consistently and outwardly oriented,
//! genus 0.

pub mod generate;
mod hull;
pub mod intersect;
pub mod io;
pub mod quality;
pub mod topology;

pub use topology::Topology;

use crate::geom::{signed_volume, triangle_area, Vec3};
use thiserror::Error;

/// A triangulated surface. Triangles list vertex indices counter-clockwise seen from outside,
/// so `(b - a) × (c - a)` points out of the enclosed volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a surface cannot be used as a closed membrane. Every variant names the element.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    #[error("triangle {triangle} refers to vertex {vertex}, but the mesh has only {nv} vertices")]
    VertexOutOfRange { triangle: usize, vertex: u32, nv: usize },
    #[error("triangle {triangle} repeats a vertex: {vertices:?}")]
    RepeatedVertex { triangle: usize, vertices: [u32; 3] },
    #[error("edge ({a}, {b}) belongs to only one triangle ({triangle}): the surface is open")]
    OpenEdge { a: u32, b: u32, triangle: usize },
    #[error("edge ({a}, {b}) belongs to {count} triangles: the surface is not a two-manifold")]
    NonManifoldEdge { a: u32, b: u32, count: usize },
    #[error(
        "triangles {t1} and {t2} traverse their shared edge ({a}, {b}) in the same direction: \
         the orientation is inconsistent"
    )]
    InconsistentOrientation { a: u32, b: u32, t1: usize, t2: usize },
    #[error("vertex {vertex} is not on any triangle")]
    IsolatedVertex { vertex: usize },
    #[error(
        "the triangles around vertex {vertex} do not form a single fan: the surface is not a \
         two-manifold there"
    )]
    NonManifoldVertex { vertex: usize },
    #[error(
        "Euler characteristic V - E + F = {chi} (V={nv}, E={ne}, F={nt}); a closed genus-0 \
         surface has 2"
    )]
    NotGenusZero { chi: i64, nv: usize, ne: usize, nt: usize },
    #[error("the triangles are oriented inward (enclosed volume {volume} < 0); flip them")]
    InwardOrientation { volume: f64 },
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex { vertex: usize },
    #[error("triangle {triangle} has zero area (to round-off: {area:.3e} for a longest edge of {longest:.3e})")]
    DegenerateTriangle { triangle: usize, area: f64, longest: f64 },
    #[error("triangles {t1} {v1:?} and {t2} {v2:?} cross each other: the surface intersects itself")]
    SelfIntersection { t1: usize, v1: [u32; 3], t2: usize, v2: [u32; 3] },
    #[error("the triangles enclose no volume (all vertices in one plane?)")]
    ZeroVolume,
    #[error("{0}")]
    Generation(String),
    #[error("{path}:{line}: {message}")]
    Parse { path: String, line: usize, message: String },
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// A mesh read from `path` parsed but is not a valid membrane; `note` maps the element
    /// numbers of `error` back to the file's lines.
    #[error("{path}: {error}{note}")]
    InFile { path: String, error: Box<MeshError>, note: String },
}

/// A triangle whose area is below this fraction of its longest edge squared is degenerate
/// (its vertices are collinear to round-off; an equilateral triangle has 0.43).
pub const DEGENERATE_AREA: f64 = 1e-12;

impl Mesh {
    pub fn nv(&self) -> usize {
        self.vertices.len()
    }

    pub fn area(&self) -> f64 {
        self.triangles.iter().map(|t| {
            let [a, b, c] = t.map(|i| &self.vertices[i as usize]);
            triangle_area(a, b, c)
        }).sum()
    }

    /// Enclosed volume; positive for outward-oriented triangles.
    pub fn volume(&self) -> f64 {
        self.triangles.iter().map(|t| {
            let [a, b, c] = t.map(|i| &self.vertices[i as usize]);
            signed_volume(a, b, c)
        }).sum()
    }

    /// Checks that the mesh is a closed, consistently and outwardly oriented genus-0 surface
    /// with finite coordinates and no zero-area triangle, and returns its topology.
    pub fn validate(&self) -> Result<Topology, MeshError> {
        if let Some(v) = self.vertices.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(MeshError::NonFiniteVertex { vertex: v });
        }
        let topo = Topology::build(self.nv(), &self.triangles)?;
        for (t, tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| &self.vertices[i as usize]);
            let area = triangle_area(a, b, c);
            let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
            // Zero to round-off: the cross product of two edges cancels to its last digits.
            if !(area > DEGENERATE_AREA * longest * longest) {
                return Err(MeshError::DegenerateTriangle { triangle: t, area, longest });
            }
        }
        let volume = self.volume();
        let scale = self.vertices.iter().map(|p| p.norm()).fold(0.0, f64::max);
        if volume.abs() <= DEGENERATE_AREA * scale.powi(3) {
            return Err(MeshError::ZeroVolume);
        }
        if volume < 0.0 {
            return Err(MeshError::InwardOrientation { volume });
        }
        if let Some((t1, t2)) = intersect::first_crossing(&self.vertices, &self.triangles) {
            return Err(MeshError::SelfIntersection { t1, v1: self.triangles[t1], t2, v2: self.triangles[t2] });
        }
        Ok(topo)
    }
}
