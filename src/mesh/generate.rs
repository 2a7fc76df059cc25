//! Cell meshes for any vertex count: a sphere and the Evans–Fung biconcave disc.
//!
//! Each shape is a smooth map `u ↦ X(u)` from the unit sphere onto the surface; every vertex
//! is `X(u)` of a parameter point `u`, so vertices lie exactly on the analytic surface.
//!
//! 1. Start: a golden-angle (Fibonacci) spiral whose latitudes are spaced by equal *mapped*
//!    area, so the starting density is already uniform on the target surface.
//! 2. Triangulate: convex hull of the parameter points (their spherical Delaunay
//!    triangulation), then edge flips to the Delaunay triangulation of the mapped surface.
//! 3. Relax: every edge is a linear spring towards the common RMS edge length, and each
//!    vertex steps along its net spring force, i.e. gradient descent on
//!    `Σ (l - L)²`. A vertex's 3-D step is mapped back to the sphere by the least-squares
//!    inverse of the map's differential, so the surface's steep rim and flat dimple get the
//!    same spacing. Flips keep the triangulation Delaunay while the vertices move.
//!    (Repulsion-only springs, as in DistMesh, act like a pressure: on coarse meshes of the
//!    thin cell they push the vertices out of the dimples onto two rings at the rim.)
//!
//! Lengths are in µm.

use super::{hull::sphere_hull, Mesh, MeshError};
use crate::geom::Vec3;

/// Evans–Fung shape parameters of a healthy cell (docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvansFung {
    /// Diameter D0 (µm).
    pub d0: f64,
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
}

impl Default for EvansFung {
    fn default() -> Self {
        EvansFung { d0: 7.82, a0: 0.0518, a1: 2.0026, a2: -4.491 }
    }
}

impl EvansFung {
    /// Half-thickness `z(r) = D0 √(1 - 4r²/D0²) (a0 + a1 r²/D0² + a2 r⁴/D0⁴)` for
    /// `0 ≤ r ≤ D0/2` (the surface is `±z(r)`); 0 beyond the rim.
    pub fn height(&self, r: f64) -> f64 {
        let s = (r / self.d0).powi(2);
        self.d0 * (1.0 - 4.0 * s).max(0.0).sqrt() * self.p(s)
    }

    /// `P(s) = a0 + a1 s + a2 s²`, with `s = r²/D0² ∈ [0, 1/4]`.
    fn p(&self, s: f64) -> f64 {
        self.a0 + self.a1 * s + self.a2 * s * s
    }

    /// The surface is a closed, embedded disc iff `D0 > 0` and `P > 0` on `[0, 1/4]`.
    fn check(&self) -> Result<(), MeshError> {
        let finite = [self.d0, self.a0, self.a1, self.a2].iter().all(|c| c.is_finite());
        if !(finite && self.d0 > 0.0) {
            return Err(MeshError::Generation(format!("Evans-Fung diameter must be positive and finite, got {self:?}")));
        }
        // A quadratic's minimum on an interval is at an end or at its vertex.
        let mut candidates = vec![0.0, 0.25];
        if self.a2 != 0.0 {
            let vertex = -self.a1 / (2.0 * self.a2);
            if (0.0..=0.25).contains(&vertex) {
                candidates.push(vertex);
            }
        }
        match candidates.into_iter().find(|&s| self.p(s) <= 0.0) {
            Some(s) => Err(MeshError::Generation(format!(
                "Evans-Fung shape {self:?} has zero or negative thickness at r = {:.4} µm: not a closed cell",
                self.d0 * s.sqrt()
            ))),
            None => Ok(()),
        }
    }
}

/// A smooth orientation-preserving map from the unit sphere onto a closed surface, symmetric
/// about the z axis (azimuth is preserved).
trait SurfaceMap {
    fn map(&self, u: &Vec3) -> Vec3;
    /// The differential: `J du`, the image of a tangent vector `du` at `u`.
    fn push_forward(&self, u: &Vec3, du: &Vec3) -> Vec3;
}

struct Sphere(f64);

impl SurfaceMap for Sphere {
    fn map(&self, u: &Vec3) -> Vec3 {
        u * self.0
    }
    fn push_forward(&self, _u: &Vec3, du: &Vec3) -> Vec3 {
        du * self.0
    }
}

/// With `r = (D0/2) ρ`, `ρ² = ux² + uy²`, and `√(1 - ρ²) = |uz|`, the Evans–Fung surface is
/// `X = (D0/2 ux, D0/2 uy, D0 uz P(ρ²/4))`, a polynomial map, smooth and regular everywhere
/// (at the rim `uz = 0` its meridian stretch is `D0 P(1/4)`).
impl SurfaceMap for EvansFung {
    fn map(&self, u: &Vec3) -> Vec3 {
        let s = (u.x * u.x + u.y * u.y) / 4.0;
        Vec3::new(0.5 * self.d0 * u.x, 0.5 * self.d0 * u.y, self.d0 * u.z * self.p(s))
    }
    fn push_forward(&self, u: &Vec3, du: &Vec3) -> Vec3 {
        let s = (u.x * u.x + u.y * u.y) / 4.0;
        let dp = self.a1 + 2.0 * self.a2 * s; // dP/ds; ds = (ux dux + uy duy) / 2
        let ds = 0.5 * (u.x * du.x + u.y * du.y);
        Vec3::new(0.5 * self.d0 * du.x, 0.5 * self.d0 * du.y, self.d0 * (du.z * self.p(s) + u.z * dp * ds))
    }
}

/// Smallest vertex count accepted (the icosahedron's). The paper's coarsest cell has 500.
pub const MIN_VERTICES: usize = 12;

/// A sphere of `radius` (µm) with `nv` vertices.
pub fn sphere(nv: usize, radius: f64) -> Result<Mesh, MeshError> {
    if !(radius > 0.0 && radius.is_finite()) {
        return Err(MeshError::Generation(format!("sphere radius must be positive, got {radius}")));
    }
    build(nv, &Sphere(radius), &mut |_| {})
}

/// The healthy biconcave cell (Evans–Fung, D0 = 7.82 µm) with `nv` vertices.
pub fn biconcave(nv: usize) -> Result<Mesh, MeshError> {
    biconcave_with(nv, &EvansFung::default())
}

/// An Evans–Fung cell of any shape parameters that give a closed disc.
pub fn biconcave_with(nv: usize, shape: &EvansFung) -> Result<Mesh, MeshError> {
    shape.check()?;
    build(nv, shape, &mut |_| {})
}

/// Vertex counts from which generation takes more than a few seconds and reports progress.
pub const PROGRESS_FROM_NV: usize = 20_000;

/// A progress reporter for [`biconcave_with_progress`]: for `nv ≥ PROGRESS_FROM_NV`, a line
/// on standard error every tenth of the relaxation; silent for smaller meshes.
pub fn stderr_progress(nv: usize) -> impl FnMut(f64) {
    let mut next = 0.1;
    let start = std::time::Instant::now();
    move |done: f64| {
        if nv >= PROGRESS_FROM_NV && done + 1e-12 >= next {
            eprintln!("generating a {nv}-vertex mesh: {:.0} % of the relaxation at most, {:.1} s", 100.0 * done, start.elapsed().as_secs_f64());
            next += 0.1;
        }
    }
}

/// The healthy biconcave cell with `nv` vertices, calling `progress` with the fraction done
/// (0 to 1) after each relaxation iteration (generation takes about 0.15 ms per vertex).
pub fn biconcave_with_progress(nv: usize, progress: &mut dyn FnMut(f64)) -> Result<Mesh, MeshError> {
    build(nv, &EvansFung::default(), progress)
}

/// Relaxation budget. The edge and angle extremes stop improving after about 50 iterations at
/// every Nv; the spread (std) of the edge lengths still shrinks slowly after that.
const MAX_ITERATIONS: usize = 150;
/// ... or it stops earlier when the RMS vertex step falls below this fraction of an edge.
const CONVERGED_RMS_STEP: f64 = 3e-4;
/// Step = `STEP ×` net spring force (about 0.6 of a Newton step for valence 6).
const STEP: f64 = 0.2;
/// No vertex moves more than this fraction of the RMS edge length per iteration.
const MAX_STEP: f64 = 0.1;
/// Flips are checked after every iteration while vertices still move far, then every few.
const EARLY_ITERATIONS: usize = 8;
const FLIP_INTERVAL: usize = 4;

fn build(nv: usize, surface: &impl SurfaceMap, progress: &mut dyn FnMut(f64)) -> Result<Mesh, MeshError> {
    if nv < MIN_VERTICES {
        return Err(MeshError::Generation(format!("need at least {MIN_VERTICES} vertices, got {nv}")));
    }
    let mut u = equal_area_spiral(nv, surface);
    let mut tri = Triangulation::new(sphere_hull(&u).map_err(MeshError::Generation)?);
    let mut x: Vec<Vec3> = u.iter().map(|p| surface.map(p)).collect();
    tri.make_delaunay(&x, &vertex_normals(surface, &u));

    let mut edges = tri.edges();
    let mut force = vec![Vec3::zeros(); nv];
    for iteration in 1..=MAX_ITERATIONS {
        let rms = (edges.iter().map(|&[i, j]| (x[j as usize] - x[i as usize]).norm_squared()).sum::<f64>()
            / edges.len() as f64)
            .sqrt();
        force.iter_mut().for_each(|f| *f = Vec3::zeros());
        for &[i, j] in &edges {
            let d = x[i as usize] - x[j as usize];
            let l = d.norm();
            let f = d * ((rms - l) / l);
            force[i as usize] += f;
            force[j as usize] -= f;
        }
        let mut sum_sq_step = 0.0;
        for ((p, xp), f) in u.iter_mut().zip(x.iter_mut()).zip(&force) {
            // On a curved surface the force has a normal part; the pull-back keeps the
            // tangential part, which moves the vertex along the surface.
            let mut du = pull_back(surface, p, &(f * STEP));
            // A small step keeps the linearised pull-back accurate and no triangle turns
            // over between flips.
            let len = surface.push_forward(p, &du).norm();
            if len > MAX_STEP * rms {
                du *= MAX_STEP * rms / len;
            }
            *p = (*p + du).normalize();
            let moved = surface.map(p);
            sum_sq_step += (moved - *xp).norm_squared();
            *xp = moved;
        }
        let converged = (sum_sq_step / nv as f64).sqrt() < CONVERGED_RMS_STEP * rms;
        let last = converged || iteration == MAX_ITERATIONS;
        let flip_now = iteration <= EARLY_ITERATIONS || iteration % FLIP_INTERVAL == 0 || last;
        if flip_now && tri.make_delaunay(&x, &vertex_normals(surface, &u)) > 0 {
            edges = tri.edges();
        }
        progress(iteration as f64 / MAX_ITERATIONS as f64);
        if converged {
            break;
        }
    }

    check_orientation(surface, &u, &x, &tri.triangles)?;
    let mesh = Mesh { vertices: x, triangles: tri.triangles };
    mesh.validate()?;
    Ok(mesh)
}

/// The tangent vector `du` at `u` (on the unit sphere) whose image `J du` is closest to the
/// surface displacement `d`: least squares over a tangent basis of the sphere.
fn pull_back(surface: &impl SurfaceMap, u: &Vec3, d: &Vec3) -> Vec3 {
    let (t1, t2) = tangent_basis(u);
    let (a, b) = (surface.push_forward(u, &t1), surface.push_forward(u, &t2));
    let (aa, ab, bb) = (a.dot(&a), a.dot(&b), b.dot(&b));
    let (ad, bd) = (a.dot(d), b.dot(d));
    let det = aa * bb - ab * ab;
    t1 * ((bb * ad - ab * bd) / det) + t2 * ((aa * bd - ab * ad) / det)
}

/// An orthonormal basis of the tangent plane of the unit sphere at `u`.
fn tangent_basis(u: &Vec3) -> (Vec3, Vec3) {
    let helper = if u.x.abs() < 0.6 { Vec3::x() } else { Vec3::y() };
    let t1 = helper.cross(u).normalize();
    (t1, u.cross(&t1))
}

/// Golden-angle spiral from the north pole to the south pole with latitudes at equal steps of
/// mapped area, so points start uniformly spread on the target surface, in an order where
/// consecutive points are neighbours (what the incremental hull wants).
fn equal_area_spiral(n: usize, surface: &impl SurfaceMap) -> Vec<Vec3> {
    // Cumulative mapped area of the polar caps θ ≤ θ_k, from frusta between meridian samples.
    const SAMPLES: usize = 4096;
    let meridian = |theta: f64| surface.map(&Vec3::new(theta.sin(), 0.0, theta.cos()));
    let theta: Vec<f64> = (0..=SAMPLES).map(|k| std::f64::consts::PI * k as f64 / SAMPLES as f64).collect();
    let mut cumulative = vec![0.0; SAMPLES + 1];
    for k in 1..=SAMPLES {
        let (p, q) = (meridian(theta[k - 1]), meridian(theta[k]));
        let slant = ((q.x - p.x).powi(2) + (q.z - p.z).powi(2)).sqrt();
        cumulative[k] = cumulative[k - 1] + std::f64::consts::PI * (p.x + q.x) * slant;
    }
    let total = cumulative[SAMPLES];
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut k = 1;
    (0..n)
        .map(|i| {
            let target = total * (i as f64 + 0.5) / n as f64;
            while cumulative[k] < target {
                k += 1;
            }
            let w = (target - cumulative[k - 1]) / (cumulative[k] - cumulative[k - 1]);
            let th = theta[k - 1] + w * (theta[k] - theta[k - 1]);
            let phi = golden * i as f64;
            Vec3::new(th.sin() * phi.cos(), th.sin() * phi.sin(), th.cos())
        })
        .collect()
}

/// The surface's outward normal (not normalised) at each parameter point.
fn vertex_normals(surface: &impl SurfaceMap, u: &[Vec3]) -> Vec<Vec3> {
    u.iter().map(|p| surface_normal(surface, p)).collect()
}

fn surface_normal(surface: &impl SurfaceMap, u: &Vec3) -> Vec3 {
    let (t1, t2) = tangent_basis(u);
    surface.push_forward(u, &t1).cross(&surface.push_forward(u, &t2))
}

/// Every triangle's normal must agree with the surface's outward normal at the triangle: a
/// folded triangle would still make a closed manifold, so `validate` alone would miss it.
fn check_orientation(surface: &impl SurfaceMap, u: &[Vec3], x: &[Vec3], triangles: &[[u32; 3]]) -> Result<(), MeshError> {
    for (t, tri) in triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| i as usize);
        let normal = (x[b] - x[a]).cross(&(x[c] - x[a]));
        let centre = (u[a] + u[b] + u[c]).normalize();
        if normal.dot(&surface_normal(surface, &centre)) <= 0.0 {
            return Err(MeshError::Generation(format!(
                "generated triangle {t} {tri:?} is folded against the surface: too few vertices for this shape"
            )));
        }
    }
    Ok(())
}

/// A closed triangulation with triangle adjacency, for edge flips.
struct Triangulation {
    triangles: Vec<[u32; 3]>,
    /// `adjacent[t][k]`: the triangle across edge `(t[k], t[k+1])`.
    adjacent: Vec<[u32; 3]>,
}

impl Triangulation {
    fn new(triangles: Vec<[u32; 3]>) -> Triangulation {
        let mut directed: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                directed.push((tri[k], tri[(k + 1) % 3], t as u32, k as u8));
            }
        }
        directed.sort_unstable();
        let mut adjacent = vec![[u32::MAX; 3]; triangles.len()];
        for &(a, b, t, k) in &directed {
            let twin = directed.binary_search_by(|e| (e.0, e.1).cmp(&(b, a))).expect("closed hull");
            adjacent[t as usize][k as usize] = directed[twin].2;
        }
        Triangulation { triangles, adjacent }
    }

    /// Each undirected edge once.
    fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges = Vec::with_capacity(self.triangles.len() * 3 / 2);
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                if (t as u32) < self.adjacent[t][k] {
                    edges.push([tri[k], tri[(k + 1) % 3]]);
                }
            }
        }
        edges
    }

    /// Flips every edge whose two opposite angles sum to more than π (Lawson's algorithm on
    /// the surface) until none is left or a pass limit is hit. Returns the number of flips.
    fn make_delaunay(&mut self, x: &[Vec3], normals: &[Vec3]) -> usize {
        let mut flips = 0;
        for _pass in 0..20 {
            let before = flips;
            for t in 0..self.triangles.len() {
                for k in 0..3 {
                    // Each edge once, from its lower-numbered triangle.
                    if (t as u32) < self.adjacent[t][k] && self.flip_if_not_delaunay(t, k, x, normals) {
                        flips += 1;
                    }
                }
            }
            if flips == before {
                break;
            }
        }
        flips
    }

    /// Triangle `t = (b, c, a)` (edge `k` = b → c) and its neighbour `s = (c, b, d)` become
    /// `(a, b, d)` and `(a, d, c)` if that is more Delaunay and does not fold the surface.
    fn flip_if_not_delaunay(&mut self, t: usize, k: usize, x: &[Vec3], normals: &[Vec3]) -> bool {
        let s = self.adjacent[t][k] as usize;
        let tt = self.triangles[t];
        let (b, c, a) = (tt[k], tt[(k + 1) % 3], tt[(k + 2) % 3]);
        let st = self.triangles[s];
        let j = (0..3).find(|&j| st[j] == c).expect("shared edge");
        let d = st[(j + 2) % 3];
        let [pa, pb, pc, pd] = [a, b, c, d].map(|v| x[v as usize]);
        // The opposite angles α (at a) and δ (at d) sum to more than π iff sin(α + δ) < 0,
        // i.e. cos α sin δ + cos δ sin α < 0; here scaled by the four edge lengths.
        let (ab, ac, db, dc) = (pb - pa, pc - pa, pb - pd, pc - pd);
        let (sin_a, sin_d) = (ab.cross(&ac).norm(), dc.cross(&db).norm());
        let scale = (ab.norm_squared() * ac.norm_squared() * db.norm_squared() * dc.norm_squared()).sqrt();
        if ab.dot(&ac) * sin_d + db.dot(&dc) * sin_a >= -1e-9 * scale {
            return false;
        }
        // The new edge a-d must not exist already (b or c would drop to valence 2).
        if self.vertex_has_neighbour(t, a, d) {
            return false;
        }
        // Both new triangles must face the way the surface does at each of their corners;
        // on a coarse mesh of the thin cell this stops edges cutting through the body.
        let n1 = (pb - pa).cross(&(pd - pa));
        let n2 = (pd - pa).cross(&(pc - pa));
        let faces_out = |n: &Vec3, corners: [u32; 3]| corners.iter().all(|&v| n.dot(&normals[v as usize]) > 0.0);
        if !faces_out(&n1, [a, b, d]) || !faces_out(&n2, [a, d, c]) {
            return false;
        }
        // Outer neighbours: across (a, b) and (c, a) of t; across (b, d) and (d, c) of s.
        let t_ab = self.adjacent[t][(k + 2) % 3];
        let t_ca = self.adjacent[t][(k + 1) % 3];
        let s_bd = self.adjacent[s][(j + 1) % 3];
        let s_dc = self.adjacent[s][(j + 2) % 3];
        self.triangles[t] = [a, b, d];
        self.adjacent[t] = [t_ab, s_bd, s as u32];
        self.triangles[s] = [a, d, c];
        self.adjacent[s] = [t as u32, s_dc, t_ca];
        self.redirect(s_bd, s, t);
        self.redirect(t_ca, t, s);
        true
    }

    /// In triangle `r`, the adjacency entry that pointed to `from` now points to `to`.
    fn redirect(&mut self, r: u32, from: usize, to: usize) {
        let slot = self.adjacent[r as usize].iter_mut().find(|n| **n == from as u32).expect("adjacent");
        *slot = to as u32;
    }

    /// Whether vertex `v` (of triangle `t`) is already joined to `w`: walks `v`'s fan.
    fn vertex_has_neighbour(&self, t: usize, v: u32, w: u32) -> bool {
        let mut r = t;
        loop {
            let tri = self.triangles[r];
            let k = (0..3).find(|&k| tri[k] == v).expect("fan of v");
            if tri[(k + 1) % 3] == w || tri[(k + 2) % 3] == w {
                return true;
            }
            r = self.adjacent[r][k] as usize;
            if r == t {
                return false;
            }
        }
    }
}
