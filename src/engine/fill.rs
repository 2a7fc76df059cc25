//! Fluid around and inside cells: filling a box with DPD particles, and which side of a
//! membrane a point is on.
//!
//! Inside/outside is the *generalized winding number* `w(p) = Σ_t Ω_t(p) / 4π` of the cell's
//! closed, outward-oriented surface, `Ω_t` the signed solid angle triangle `t` subtends at `p`
//! (Van Oosterom–Strackee). It is 1 inside and 0 outside exactly for a closed surface and
//! degrades gracefully near it, with no ray to get lucky or unlucky with edges and vertices;
//! `w > 1/2` is inside.

use super::boxes::SimBox;
use super::state::Particle;
use super::EngineError;
use crate::geom::{closest_point_on_triangle, Vec3};
use crate::model::cell::{CellKind, Membrane};
use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::StandardNormal;

/// Signed solid angle of triangle `(a, b, c)` seen from the origin (positive when the
/// origin is on its inner side, i.e. behind its outward normal).
#[inline]
pub fn solid_angle(a: &Vec3, b: &Vec3, c: &Vec3) -> f64 {
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let numerator = a.dot(&b.cross(c));
    let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * numerator.atan2(denominator)
}

/// Generalized winding number of the closed surface `triangles` (indices into `x`) at `p`.
pub fn winding_number(p: &Vec3, x: &[Vec3], triangles: &[[u32; 3]]) -> f64 {
    let sum: f64 = triangles
        .iter()
        .map(|t| solid_angle(&(x[t[0] as usize] - p), &(x[t[1] as usize] - p), &(x[t[2] as usize] - p)))
        .sum();
    sum / (4.0 * std::f64::consts::PI)
}

/// One cell's closed surface (bilayer or single network), for side tests and bounce-back.
#[derive(Debug, Clone, PartialEq)]
pub struct CellSurface {
    /// Triangles in membrane ids.
    pub triangles: Vec<[u32; 3]>,
    /// Membrane ids of the surface's vertices.
    pub vertices: std::ops::Range<usize>,
}

impl CellSurface {
    /// The surfaces of all cells of `membrane`.
    pub fn of_membrane(membrane: &Membrane) -> Vec<CellSurface> {
        membrane
            .cells
            .iter()
            .map(|c| {
                let network = match c.kind {
                    CellKind::TwoComponent => &membrane.bilayer,
                    CellKind::OneComponent => &membrane.combined,
                };
                CellSurface {
                    triangles: network.triangles[c.triangles.clone()].to_vec(),
                    vertices: c.first as usize..(c.first + c.nv) as usize,
                }
            })
            .collect()
    }

    /// Bounding box `(lo, hi)` of the surface at positions `x` (membrane ids).
    pub fn bounds(&self, x: &[Vec3]) -> (Vec3, Vec3) {
        let pts = &x[self.vertices.clone()];
        let lo = pts.iter().fold(Vec3::repeat(f64::INFINITY), |m, p| m.inf(p));
        let hi = pts.iter().fold(Vec3::repeat(f64::NEG_INFINITY), |m, p| m.sup(p));
        (lo, hi)
    }

    /// The surface's bounding box at `x`, for repeated side tests.
    pub fn frame(&self, x: &[Vec3]) -> Frame {
        let (lo, hi) = self.bounds(x);
        Frame { lo, hi }
    }

    /// Whether `p` (already in the frame of `x`, see [`Frame::image_of`]) is enclosed.
    pub fn contains(&self, x: &[Vec3], frame: &Frame, p: &Vec3) -> bool {
        if (0..3).any(|d| p[d] < frame.lo[d] || p[d] > frame.hi[d]) {
            return false;
        }
        winding_number(p, x, &self.triangles) > 0.5
    }
}

/// A surface's bounding box at some positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Frame {
    /// The periodic image of `p` nearest the box centre: the frame of the surface's positions.
    pub fn image_of(&self, sim_box: &SimBox, p: &Vec3) -> Vec3 {
        let centre = 0.5 * (self.lo + self.hi);
        centre + sim_box.minimum_image(&(p - centre))
    }
}

/// A uniform grid of bins over a region, each bin listing the triangles whose box touches it.
#[derive(Debug, Clone)]
pub(crate) struct TriangleGrid {
    lo: Vec3,
    inv_bin: f64,
    dims: [usize; 3],
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl TriangleGrid {
    /// Bins of side about `bin` over the union of `boxes` (one `(lo, hi)` per triangle).
    pub(crate) fn new(boxes: &[(Vec3, Vec3)], bin: f64) -> TriangleGrid {
        let lo = boxes.iter().fold(Vec3::repeat(f64::INFINITY), |m, b| m.inf(&b.0));
        let hi = boxes.iter().fold(Vec3::repeat(f64::NEG_INFINITY), |m, b| m.sup(&b.1));
        let dims = [0, 1, 2].map(|d| (((hi[d] - lo[d]) / bin).floor() as usize + 1).clamp(1, 256));
        let mut grid = TriangleGrid { lo, inv_bin: 1.0 / bin, dims, offsets: Vec::new(), items: Vec::new() };
        let nbins = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0u32; nbins + 1];
        for b in boxes {
            grid.for_bins(&b.0, &b.1, |k| counts[k + 1] += 1);
        }
        for k in 0..nbins {
            counts[k + 1] += counts[k];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[nbins] as usize];
        for (t, b) in boxes.iter().enumerate() {
            grid.for_bins(&b.0, &b.1, |k| {
                items[fill[k] as usize] = t as u32;
                fill[k] += 1;
            });
        }
        grid.offsets = counts;
        grid.items = items;
        grid
    }

    fn bin_range(&self, lo: &Vec3, hi: &Vec3) -> Option<[[usize; 2]; 3]> {
        let mut r = [[0; 2]; 3];
        for d in 0..3 {
            let a = ((lo[d] - self.lo[d]) * self.inv_bin).floor();
            let b = ((hi[d] - self.lo[d]) * self.inv_bin).floor();
            if b < 0.0 || a >= self.dims[d] as f64 || a.is_nan() || b.is_nan() {
                return None;
            }
            r[d] = [a.max(0.0) as usize, (b as usize).min(self.dims[d] - 1)];
        }
        Some(r)
    }

    fn for_bins(&self, lo: &Vec3, hi: &Vec3, mut visit: impl FnMut(usize)) {
        let Some(r) = self.bin_range(lo, hi) else { return };
        for i in r[0][0]..=r[0][1] {
            for j in r[1][0]..=r[1][1] {
                for k in r[2][0]..=r[2][1] {
                    visit((i * self.dims[1] + j) * self.dims[2] + k);
                }
            }
        }
    }

    /// Calls `visit` with every triangle in a bin the box `(lo, hi)` touches (a triangle may
    /// come more than once).
    pub(crate) fn for_triangles(&self, lo: &Vec3, hi: &Vec3, mut visit: impl FnMut(usize)) {
        self.for_bins(lo, hi, |b| {
            for &t in &self.items[self.offsets[b] as usize..self.offsets[b + 1] as usize] {
                visit(t as usize);
            }
        });
    }
}

/// How to fill a box with fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidFill {
    /// Number density ρ of the fluid away from membranes.
    pub density: f64,
    /// No fluid particle is placed closer than this to a membrane triangle.
    pub shell: f64,
    /// Type of particles enclosed by a cell (cytoplasm) and of the others (plasma).
    pub inner_type: u32,
    pub outer_type: u32,
    pub kbt: f64,
    /// Id of the first fluid particle; the others follow.
    pub first_id: u32,
    pub seed: u64,
}

/// Fluid particles at uniformly random positions in `sim_box` at density ρ, none within
/// `shell` of a membrane triangle (so the density is ρ away from membranes), typed inner or
/// outer by the winding number of each cell's surface at `membrane_x` (membrane ids, any
/// periodic image), with Maxwell–Boltzmann velocities at kBT whose total momentum is removed
/// and which are then scaled to give exactly kBT (3N − 3 degrees of freedom).
pub fn fill(
    sim_box: &SimBox,
    membrane: &Membrane,
    membrane_x: &[Vec3],
    masses: &[f64],
    spec: &FluidFill,
) -> Result<Vec<Particle>, EngineError> {
    if !(spec.density.is_finite() && spec.density > 0.0 && spec.shell.is_finite() && spec.shell >= 0.0) {
        return Err(EngineError::BadParameter(format!(
            "fluid density {} must be positive and shell {} non-negative, both finite",
            spec.density, spec.shell
        )));
    }
    let mass_of = |t: u32| {
        masses.get(t as usize).copied().ok_or_else(|| EngineError::BadParameter(format!("fluid type {t} has no mass")))
    };
    let (m_in, m_out) = (mass_of(spec.inner_type)?, mass_of(spec.outer_type)?);
    if membrane_x.len() != membrane.positions.len() {
        return Err(EngineError::BadParameter(format!(
            "{} membrane positions for {} membrane particles",
            membrane_x.len(),
            membrane.positions.len()
        )));
    }
    let surfaces = CellSurface::of_membrane(membrane);
    let x = membrane_x;
    let frames: Vec<Frame> = surfaces.iter().map(|s| s.frame(x)).collect();
    let grids: Vec<TriangleGrid> = surfaces
        .iter()
        .map(|s| {
            let boxes: Vec<(Vec3, Vec3)> = s
                .triangles
                .iter()
                .map(|t| {
                    let p = t.map(|v| x[v as usize]);
                    (p[0].inf(&p[1]).inf(&p[2]).add_scalar(-spec.shell), p[0].sup(&p[1]).sup(&p[2]).add_scalar(spec.shell))
                })
                .collect();
            TriangleGrid::new(&boxes, spec.shell.max(0.5))
        })
        .collect();
    let n = (spec.density * sim_box.volume()).round() as usize;
    let mut rng = StdRng::seed_from_u64(spec.seed);
    let mut out = Vec::with_capacity(n);
    let mut id = spec.first_id;
    for _ in 0..n {
        let u = Vec3::new(rng.gen(), rng.gen(), rng.gen());
        let p = sim_box.lo() + u.component_mul(&sim_box.len());
        let mut inside = false;
        let mut near = false;
        for ((s, grid), frame) in surfaces.iter().zip(&grids).zip(&frames) {
            let q = frame.image_of(sim_box, &p);
            grid.for_triangles(&q, &q, |t| {
                let [a, b, c] = s.triangles[t].map(|v| x[v as usize]);
                if let Some(cp) = closest_point_on_triangle(&q, &a, &b, &c) {
                    near |= (cp.point - q).norm_squared() < spec.shell * spec.shell;
                }
            });
            inside |= !near && s.contains(x, frame, &q);
        }
        if near {
            continue;
        }
        let (kind, mass) = if inside { (spec.inner_type, m_in) } else { (spec.outer_type, m_out) };
        let v = Vec3::new(rng.sample(StandardNormal), rng.sample(StandardNormal), rng.sample(StandardNormal)) * (spec.kbt / mass).sqrt();
        out.push(Particle { x: p, v, kind, id, molecule: 0, frozen: false });
        id = id.checked_add(1).ok_or_else(|| EngineError::BadParameter("fluid ids overflow u32".into()))?;
    }
    let mass = |p: &Particle| if p.kind == spec.inner_type { m_in } else { m_out };
    let total_mass: f64 = out.iter().map(mass).sum();
    let mean_v = out.iter().map(|p| p.v * mass(p)).sum::<Vec3>() / total_mass.max(f64::MIN_POSITIVE);
    out.iter_mut().for_each(|p| p.v -= mean_v);
    let twice_ke: f64 = out.iter().map(|p| mass(p) * p.v.norm_squared()).sum();
    let dof = 3.0 * out.len() as f64 - 3.0;
    if dof > 0.0 && twice_ke > 0.0 {
        let scale = (spec.kbt * dof / twice_ke).sqrt();
        out.iter_mut().for_each(|p| p.v *= scale);
    }
    Ok(out)
}
