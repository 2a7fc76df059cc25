//! `fix rbc/bounce`: bounce-back of fluid atoms off moving bilayers, with the rule of
//! [`crate::kernels::bounce`] that the native engine's [`crate::engine::bounce`] uses, and its C
//! ABI for `lammps-plugin/fix_rbc_bounce.cpp`.
//!
//! Every rank holds the bilayer triangles of the whole system by atom ID (the angles of one
//! type, gathered once per run by the C++ class, 12 bytes a triangle), split into closed
//! surfaces ([`BounceMesh`]), but the positions only of the atoms it has: owned and ghost. After
//! each neighbour-list build the C++ class finds, for every local image of a triangle's first
//! corner, the nearest images of the other two (`domain->closest_image`); those that form a
//! triangle shorter than half the box along every periodic axis are this rank's instances of
//! the triangle ([`LocalSurfaces`]), in the global order of the triangles. Each rank bounces its
//! owned fluid atoms off the instances near them, in its own coordinates (ghost atoms are the
//! periodic images near the subdomain), surface by surface as the engine's
//! [`crate::engine::bounce::bounce_particles`] does, the earliest hit of a surface winning (ties
//! to the lowest global triangle index). The positions before the drift are recorded in
//! `initial_integrate` (ghosts are current then); after `fix nve`'s drift the C++ class
//! forward-communicates the bilayer atoms' new positions to their ghosts before the bounce.
//!
//! The reactions on the corners ([`crate::kernels::bounce`]) are summed per local atom, owned or
//! ghost; the C++ class sends the ghosts' sums to their owners (`comm->reverse_comm`) and each
//! owner applies `v += R_k / m_k`, in `post_integrate` as the engine does in its `after_drift`.
//! Every bounce is computed once, by the owner of the fluid atom, and each ghost's share reaches
//! its owner once, so the result is the one-rank result up to the round-off of the sums.
//!
//! This needs every corner of a triangle an owned fluid atom can hit among the ghosts: each step
//! measures what the ghost cutoff must cover ([`Reach`]) for the C++ class to check. The leak
//! check (a winding number over whole surfaces) and the orientation check at setup still gather
//! the positions of all bilayer atoms, on the check steps only.

use super::abi::{slice, slice_mut, vec3s, vec3s_mut, write_message, RbcReport, RBC_OK};
use crate::engine::bounce::wrong_side;
use crate::engine::fill::{CellSurface, TriangleGrid};
use crate::engine::SimBox;
use crate::geom::Vec3;
use crate::kernels::bounce::bounce_off_surface;
use std::collections::{HashMap, HashSet};
use std::ffi::c_char;

const STYLE: &str = "Fix rbc/bounce";

/// The bilayer surfaces of the whole system: vertices numbered surface by surface, within a
/// surface in order of atom ID; triangles in order of their corner IDs (so the same on any
/// number of ranks, whatever order the ranks gathered them in).
///
/// A triangle's global index counts the triangles surface by surface, in that order.
#[derive(Debug, Clone)]
pub struct BounceMesh {
    vertex_tag: Vec<i32>,
    vertex_of_tag: HashMap<i32, u32>,
    surfaces: Vec<CellSurface>,
    /// Surface of each triangle (global index).
    surface_of_triangle: Vec<u32>,
    /// `(global index, first corner, second, third)` by atom ID of every triangle, grouped by
    /// its first corner's vertex; `first_offsets[k]..first_offsets[k + 1]` are vertex `k`'s.
    first_corner_rows: Vec<[i32; 4]>,
    first_offsets: Vec<u32>,
}

impl BounceMesh {
    /// The surfaces of `triangles` given by atom IDs. Refuses non-positive or repeated IDs in a
    /// triangle, a triangle given twice and surfaces that are not closed and consistently
    /// oriented (every edge in exactly two triangles, once each way), since the side test needs
    /// closed surfaces.
    pub fn new(triangles: &[[i32; 3]]) -> Result<BounceMesh, String> {
        let mut sorted = triangles.to_vec();
        sorted.sort_unstable();
        let mut edges: HashMap<(i32, i32), [i32; 3]> = HashMap::new();
        for t in &sorted {
            if t.iter().any(|&id| id <= 0) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(format!("triangle {t:?} (atom IDs) must have three different, positive atom IDs"));
            }
            for k in 0..3 {
                if let Some(other) = edges.insert((t[k], t[(k + 1) % 3]), *t) {
                    return Err(format!(
                        "triangles {other:?} and {t:?} (atom IDs) both run along the edge {} -> {}: the \
                         triangles are given twice or not consistently oriented",
                        t[k],
                        t[(k + 1) % 3]
                    ));
                }
            }
        }
        if let Some(((a, b), t)) = edges.iter().filter(|(&(a, b), _)| !edges.contains_key(&(b, a))).min() {
            return Err(format!(
                "the edge {a} -> {b} of triangle {t:?} (atom IDs) has no triangle on its other side: the \
                 triangles of a bilayer must form closed surfaces"
            ));
        }

        // Connected components by union-find over atom IDs.
        let mut index: HashMap<i32, usize> = HashMap::new();
        let mut tags: Vec<i32> = sorted.iter().flatten().copied().collect();
        tags.sort_unstable();
        tags.dedup();
        for (k, &id) in tags.iter().enumerate() {
            index.insert(id, k);
        }
        let mut parent: Vec<usize> = (0..tags.len()).collect();
        fn root(parent: &mut [usize], mut k: usize) -> usize {
            while parent[k] != k {
                parent[k] = parent[parent[k]];
                k = parent[k];
            }
            k
        }
        for t in &sorted {
            let [a, b, c] = t.map(|id| index[&id]);
            for (p, q) in [(a, b), (b, c)] {
                let (rp, rq) = (root(&mut parent, p), root(&mut parent, q));
                parent[rp.max(rq)] = rp.min(rq);
            }
        }
        // Roots are the smallest index of their component, so components come in order of their
        // smallest atom ID, and each one's vertices in order of ID.
        let component: Vec<usize> = (0..tags.len()).map(|k| root(&mut parent, k)).collect();
        let mut roots: Vec<usize> = component.clone();
        roots.sort_unstable();
        roots.dedup();
        let mut vertex_tag = Vec::with_capacity(tags.len());
        let mut vertex_of_tag = HashMap::new();
        let mut surfaces = Vec::with_capacity(roots.len());
        for &r in &roots {
            let first = vertex_tag.len();
            for (k, &id) in tags.iter().enumerate() {
                if component[k] == r {
                    vertex_of_tag.insert(id, vertex_tag.len() as u32);
                    vertex_tag.push(id);
                }
            }
            surfaces.push(CellSurface { triangles: Vec::new(), vertices: first..vertex_tag.len() });
        }
        let surface_of_root: HashMap<usize, usize> = roots.iter().enumerate().map(|(s, &r)| (r, s)).collect();
        for t in &sorted {
            let s = surface_of_root[&component[index[&t[0]]]];
            surfaces[s].triangles.push(t.map(|id| vertex_of_tag[&id]));
        }
        let mut surface_of_triangle = Vec::with_capacity(sorted.len());
        let mut first_offsets = vec![0u32; vertex_tag.len() + 1];
        for (s, surface) in surfaces.iter().enumerate() {
            for t in &surface.triangles {
                surface_of_triangle.push(s as u32);
                first_offsets[t[0] as usize + 1] += 1;
            }
        }
        for k in 0..vertex_tag.len() {
            first_offsets[k + 1] += first_offsets[k];
        }
        let mut fill = first_offsets.clone();
        let mut first_corner_rows = vec![[0; 4]; sorted.len()];
        for (g, t) in surfaces.iter().flat_map(|s| &s.triangles).enumerate() {
            let slot = &mut fill[t[0] as usize];
            first_corner_rows[*slot as usize] = [g as i32, vertex_tag[t[0] as usize], vertex_tag[t[1] as usize], vertex_tag[t[2] as usize]];
            *slot += 1;
        }
        Ok(BounceMesh { vertex_tag, vertex_of_tag, surfaces, surface_of_triangle, first_corner_rows, first_offsets })
    }

    /// The rows `(global index, first corner, second, third)` by atom ID of the triangles whose
    /// first corner is atom `tag` (none if it is no vertex).
    pub fn triangles_from(&self, tag: i32) -> &[[i32; 4]] {
        match self.vertex(tag) {
            Some(k) => &self.first_corner_rows[self.first_offsets[k as usize] as usize..self.first_offsets[k as usize + 1] as usize],
            None => &[],
        }
    }

    pub fn nvertices(&self) -> usize {
        self.vertex_tag.len()
    }

    pub fn surfaces(&self) -> &[CellSurface] {
        &self.surfaces
    }

    /// The vertex of atom ID `tag`, if it is one.
    pub fn vertex(&self, tag: i32) -> Option<u32> {
        self.vertex_of_tag.get(&tag).copied()
    }

    /// Vertex positions from `(tag, x)` pairs, every vertex exactly once.
    pub fn positions(&self, tags: &[i32], x: &[Vec3], out: &mut Vec<Vec3>) -> Result<(), String> {
        out.clear();
        out.resize(self.nvertices(), Vec3::repeat(f64::NAN));
        let mut seen = vec![false; self.nvertices()];
        for (&tag, p) in tags.iter().zip(x) {
            let Some(k) = self.vertex(tag) else {
                return Err(format!("atom {tag} was sent as a bilayer vertex but is none (internal error)"));
            };
            if std::mem::replace(&mut seen[k as usize], true) {
                return Err(format!("bilayer atom {tag} is owned by two ranks (internal error)"));
            }
            out[k as usize] = *p;
        }
        match seen.iter().position(|&s| !s) {
            Some(k) => Err(format!("bilayer atom {} is owned by no rank: it was lost", self.vertex_tag[k])),
            None => Ok(()),
        }
    }

    /// Refuses surfaces that enclose a non-positive volume at `x` (triangles oriented inward:
    /// the side test would swap inside and outside).
    pub fn check_orientation(&self, x: &[Vec3]) -> Result<(), String> {
        for s in &self.surfaces {
            let volume: f64 = s
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|k| x[k as usize]);
                    a.dot(&b.cross(&c)) / 6.0
                })
                .sum();
            if !(volume > 0.0) {
                let first = self.vertex_tag[s.vertices.start];
                return Err(format!(
                    "the bilayer surface with atom {first} encloses volume {volume:.6e}: its triangles \
                     must be ordered counter-clockwise seen from outside (outward normals)"
                ));
            }
        }
        Ok(())
    }
}

/// What the ghost cutoff must cover this step, measured on one rank's atoms (the C++ class
/// takes the maxima over the ranks), all lengths along one axis (the largest coordinate
/// difference), since the ghosts of a rank are the atoms within the cutoff of its subdomain along
/// each axis. A fluid atom hits a triangle at a point of its segment, which is within its
/// `fluid_since_build` of where the atom was at the latest neighbour-list build (in the
/// subdomain then); the hit point, a barycentric mix of the corners, is within an `edge` of each
/// corner, and a corner then is within `vertex_since_build` of where it was at the build. So a
/// ghost cutoff of at least [`Reach::needed`] held every corner of every triangle an owned fluid
/// atom can hit, in the image near it. The steps tell how much more the next step may need.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reach {
    /// Longest edge of a bilayer triangle before or after the drift (measured on the rank that
    /// owns its first corner).
    pub edge: f64,
    /// Longest displacement since the latest neighbour-list build of a fluid atom (before the
    /// drift, after it and where it was bounced to) and of a bilayer atom (before and after the
    /// drift).
    pub fluid_since_build: f64,
    pub vertex_since_build: f64,
    /// Longest step of a fluid atom (to where it drifted and where it was bounced) and of a
    /// bilayer atom.
    pub fluid_step: f64,
    pub vertex_step: f64,
}

impl Reach {
    pub fn needed(&self) -> f64 {
        self.edge + self.fluid_since_build + self.vertex_since_build
    }
}

/// This rank's instances of the bilayer triangles: one per local image of a triangle's first
/// corner whose other two corners are here too (their images nearest to it), in the global
/// order of the triangles, so surface by surface.
#[derive(Debug, Clone, Default)]
pub struct LocalSurfaces {
    /// Local atom index (owned or ghost) of each local vertex.
    atoms: Vec<u32>,
    /// Corners of each instance as local vertices.
    triangles: Vec<[u32; 3]>,
    /// Surface of each instance.
    surface: Vec<u32>,
    /// The instances whose first corner this rank owns: each triangle has exactly one, on one
    /// rank, where its edges are measured.
    anchored_here: Vec<bool>,
    /// Local vertex positions before and after the drift, inverse masses (0: held), and the
    /// step's reaction impulses.
    old: Vec<Vec3>,
    new: Vec<Vec3>,
    inverse_masses: Vec<f64>,
    reactions: Vec<Vec3>,
    /// Owned atoms' positions at the build (for [`Reach`]) and before the drift.
    x_build: Vec<Vec3>,
    x_old: Vec<Vec3>,
    /// Work space of the candidate search.
    boxes: Vec<(Vec3, Vec3)>,
    candidates: Vec<u32>,
}

/// An instance `(global triangle, [first, second, third corner as local atoms])`.
pub type Instance = (u32, [u32; 3]);

impl LocalSurfaces {
    /// The instances among `found` (corners as local atoms, any order) whose corners are less
    /// than `half_box` apart along each axis (infinite for non-periodic ones; nearer images of
    /// a shorter triangle are no instance of it: a wrong image of a corner is found where the
    /// right one is not here). Refuses a triangle with an owned first corner that has no such
    /// instance there: then its corners are farther apart than the ghost cutoff `cutoff`.
    pub fn new(mesh: &BounceMesh, found: &[Instance], x: &[Vec3], tags: &[i32], nlocal: usize, half_box: &[f64; 3], cutoff: f64) -> Result<LocalSurfaces, String> {
        let near = |p: &Vec3, q: &Vec3| (0..3).all(|d| (p[d] - q[d]).abs() < half_box[d]);
        let mut kept: Vec<Instance> = found
            .iter()
            .filter(|(_, c)| {
                let [a, b, c] = c.map(|i| x[i as usize]);
                near(&a, &b) && near(&b, &c) && near(&a, &c)
            })
            .copied()
            .collect();
        kept.sort_unstable();
        kept.dedup();
        let anchored: HashSet<(u32, u32)> = kept.iter().filter(|(_, c)| (c[0] as usize) < nlocal).map(|&(t, c)| (t, c[0])).collect();
        for (i, &tag) in tags.iter().enumerate().take(nlocal) {
            for row in mesh.triangles_from(tag) {
                if !anchored.contains(&(row[0] as u32, i as u32)) {
                    return Err(format!(
                        "the bilayer triangle {:?} (atom IDs) has no complete image on the rank that owns atom {tag}: its corners \
                         are farther apart than the ghost cutoff {cutoff} (or half the box); set a larger comm_modify cutoff",
                        &row[1..]
                    ));
                }
            }
        }
        let mut local = LocalSurfaces::default();
        let mut vertex_of_atom = vec![u32::MAX; x.len()];
        for &(t, corners) in &kept {
            local.triangles.push(corners.map(|i| {
                let k = &mut vertex_of_atom[i as usize];
                if *k == u32::MAX {
                    *k = local.atoms.len() as u32;
                    local.atoms.push(i);
                }
                *k
            }));
            local.surface.push(mesh.surface_of_triangle[t as usize]);
            local.anchored_here.push((corners[0] as usize) < nlocal);
        }
        local.x_build = x[..nlocal].to_vec();
        Ok(local)
    }

    /// Records the positions before the drift: the owned atoms' and the local vertices' (`x`
    /// with all local atoms, ghosts current), and the vertices' inverse masses.
    pub fn record(&mut self, x: &[Vec3], nlocal: usize, inverse_mass: &[f64]) {
        self.x_old.clear();
        self.x_old.extend_from_slice(&x[..nlocal]);
        self.old.clear();
        self.old.extend(self.atoms.iter().map(|&i| x[i as usize]));
        self.inverse_masses.clear();
        self.inverse_masses.extend(self.atoms.iter().map(|&i| inverse_mass[i as usize]));
    }

    /// Bounces the owned atoms `i` for which `fluid_inverse_mass(i)` gives an inverse mass off the
    /// instances, from the recorded positions to `x` (after the drift; the vertices' there too,
    /// ghosts communicated), surface by surface as the engine's `bounce_particles`; adds each
    /// local atom's reaction impulses into `reactions` (all local atoms) and returns the number
    /// of bounces and this rank's [`Reach`].
    pub fn bounce(
        &mut self,
        x: &mut [Vec3],
        v: &mut [Vec3],
        nlocal: usize,
        fluid_inverse_mass: impl Fn(usize) -> Option<f64>,
        dt: f64,
        reactions: &mut [Vec3],
    ) -> (u64, Reach) {
        self.new.clear();
        self.new.extend(self.atoms.iter().map(|&i| x[i as usize]));
        self.reactions.clear();
        self.reactions.resize(self.atoms.len(), Vec3::zeros());
        let mut reach = Reach::default();
        self.boxes.clear();
        for (t, tri) in self.triangles.iter().enumerate() {
            let (a, b) = (tri.map(|k| self.old[k as usize]), tri.map(|k| self.new[k as usize]));
            let lo = a.iter().chain(&b).fold(Vec3::repeat(f64::INFINITY), |m, p| m.inf(p));
            let hi = a.iter().chain(&b).fold(Vec3::repeat(f64::NEG_INFINITY), |m, p| m.sup(p));
            self.boxes.push((lo, hi));
            if self.anchored_here[t] {
                for p in [a, b] {
                    reach.edge = reach.edge.max((p[1] - p[0]).amax()).max((p[2] - p[1]).amax()).max((p[0] - p[2]).amax());
                }
            }
        }
        for (k, &i) in self.atoms.iter().enumerate() {
            let i = i as usize;
            if i < nlocal {
                reach.vertex_step = reach.vertex_step.max((self.new[k] - self.old[k]).amax());
                let since = (self.new[k] - self.x_build[i]).amax().max((self.old[k] - self.x_build[i]).amax());
                reach.vertex_since_build = reach.vertex_since_build.max(since);
            }
        }
        let grid = (!self.boxes.is_empty()).then(|| TriangleGrid::new(&self.boxes, self.bin()));
        let mut reflections = 0;
        for i in 0..nlocal {
            let Some(inverse_mass) = fluid_inverse_mass(i) else { continue };
            let (p0, at_build) = (self.x_old[i], self.x_build[i]);
            let moved = |p: &Vec3, reach: &mut Reach| {
                reach.fluid_step = reach.fluid_step.max((p - p0).amax());
                reach.fluid_since_build = reach.fluid_since_build.max((p - at_build).amax());
            };
            moved(&p0, &mut reach);
            moved(&x[i], &mut reach);
            let Some(grid) = &grid else { continue };
            // Surfaces before `next` are done; after a bounce the segment changed and the
            // candidates of the later surfaces are searched again.
            let mut next = 0;
            'search: loop {
                let p1 = x[i];
                self.candidates.clear();
                let surface = &self.surface;
                let candidates = &mut self.candidates;
                grid.for_triangles(&p0.inf(&p1), &p0.sup(&p1), |t| {
                    if surface[t] >= next {
                        candidates.push(t as u32);
                    }
                });
                candidates.sort_unstable();
                candidates.dedup();
                for group in candidates.chunk_by(|a, b| surface[*a as usize] == surface[*b as usize]) {
                    let s = surface[group[0] as usize];
                    next = s + 1;
                    let visit = |f: &mut dyn FnMut(usize)| group.iter().for_each(|&t| f(t as usize));
                    let hit = bounce_off_surface(&p0, &p1, &v[i], inverse_mass, dt, &self.triangles, &self.old, &self.new, &self.inverse_masses, visit);
                    if let Some(b) = hit {
                        x[i] = b.bounced.x;
                        v[i] = b.bounced.v;
                        for (&k, r) in self.triangles[b.triangle].iter().zip(b.reactions()) {
                            self.reactions[k as usize] += r;
                        }
                        reflections += 1;
                        moved(&x[i], &mut reach);
                        continue 'search;
                    }
                }
                break;
            }
        }
        for (&i, r) in self.atoms.iter().zip(&self.reactions) {
            reactions[i as usize] += r;
        }
        (reflections, reach)
    }

    /// Bins of side 1 (the engine's), coarser where the instances are sparse over a large
    /// subdomain, so that there are about no more bins than 8 per instance.
    fn bin(&self) -> f64 {
        let lo = self.boxes.iter().fold(Vec3::repeat(f64::INFINITY), |m, b| m.inf(&b.0));
        let hi = self.boxes.iter().fold(Vec3::repeat(f64::NEG_INFINITY), |m, b| m.sup(&b.1));
        let volume: f64 = (hi - lo).iter().map(|e| e.max(1.0)).product();
        (volume / (8.0 * self.boxes.len() as f64)).cbrt().max(1.0)
    }
}

/// The state one fix instance keeps between calls.
pub struct RbcBounceSite {
    mesh: BounceMesh,
    local: Option<LocalSurfaces>,
    /// Unwrapped positions of all bilayer atoms, gathered for the checks.
    whole: Vec<Vec3>,
}

/// This rank's atoms, as LAMMPS holds them.
#[repr(C)]
pub struct RbcBounceAtoms {
    /// `atom->x[0]`, `atom->v[0]`: nall rows.
    pub x: *mut [f64; 3],
    pub v: *mut [f64; 3],
    /// `atom->tag`, `atom->type`, `atom->mask`: nall each.
    pub tag: *const i32,
    pub kind: *const i32,
    pub mask: *const i32,
    pub groupbit: i32,
    pub nlocal: i32,
    /// The atom types of the fluid inside and outside the cells.
    pub inner_type: i32,
    pub outer_type: i32,
    /// `domain->boxlo`, `domain->boxhi`, `domain->periodicity`.
    pub boxlo: [f64; 3],
    pub boxhi: [f64; 3],
    pub periodic: [i32; 3],
    /// `atom->nlocal + atom->nghost`.
    pub nall: i32,
}

impl RbcBounceAtoms {
    fn sim_box(&self) -> Result<SimBox, String> {
        SimBox::new(Vec3::from(self.boxlo), Vec3::from(self.boxhi), self.periodic.map(|p| p != 0)).map_err(|e| format!("{STYLE}: {e}"))
    }

    fn sizes(&self) -> (usize, usize) {
        (self.nlocal.max(0) as usize, self.nall.max(self.nlocal).max(0) as usize)
    }

    unsafe fn in_group(&self) -> Vec<bool> {
        slice(self.mask, self.nlocal.max(0) as usize).iter().map(|m| m & self.groupbit != 0).collect()
    }

    /// Half the box along the periodic axes, infinite along the others.
    fn half_box(&self) -> [f64; 3] {
        [0, 1, 2].map(|d| if self.periodic[d] != 0 { 0.5 * (self.boxhi[d] - self.boxlo[d]) } else { f64::INFINITY })
    }
}

/// Creates the fix's state from the bilayer triangles of the whole system (`ntri` rows of atom
/// IDs); null with the reason in `message` when they are no closed surfaces.
///
/// # Safety
/// `tri` must hold `ntri` rows; `message` must hold `capacity` bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_create(tri: *const [i32; 3], ntri: i32, message: *mut c_char, capacity: usize) -> *mut RbcBounceSite {
    match BounceMesh::new(slice(tri, ntri.max(0) as usize)) {
        Ok(mesh) => Box::into_raw(Box::new(RbcBounceSite { mesh, local: None, whole: Vec::new() })),
        Err(e) => {
            write_message(message, capacity, &format!("{STYLE}: {e}"));
            std::ptr::null_mut()
        }
    }
}

/// Frees what [`rbc_bounce_create`] made (null is ignored).
///
/// # Safety
/// `site` must come from [`rbc_bounce_create`] and not be used afterwards.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_destroy(site: *mut RbcBounceSite) {
    if !site.is_null() {
        drop(Box::from_raw(site));
    }
}

/// Marks the local atoms (owned and ghost) that are bilayer vertices in `vertex` (1, else 0;
/// nall entries) and returns how many of the owned ones are; refuses (-1, message in `report`)
/// an owned vertex atom in the fix group and a group atom whose type is neither the inner nor
/// the outer fluid type.
///
/// # Safety
/// `atoms` with nall rows; `vertex` holds nall ints.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_classify(site: *const RbcBounceSite, atoms: *const RbcBounceAtoms, vertex: *mut i32, report: *const RbcReport) -> i32 {
    let (mesh, a, report) = (&(*site).mesh, &*atoms, &*report);
    let (nlocal, nall) = a.sizes();
    let (tags, kinds, in_group) = (slice(a.tag, nall), slice(a.kind, nlocal), a.in_group());
    let vertex = slice_mut(vertex, nall);
    let mut owned = 0;
    for i in 0..nall {
        let is_vertex = mesh.vertex(tags[i]).is_some();
        vertex[i] = is_vertex as i32;
        if i >= nlocal {
            continue;
        }
        if in_group[i] && is_vertex {
            report.fail(&format!("{STYLE}: atom {} is a bilayer vertex and in the fix group; the group must hold the fluid only", tags[i]));
            return -1;
        }
        if in_group[i] && kinds[i] != a.inner_type && kinds[i] != a.outer_type {
            report.fail(&format!(
                "{STYLE}: atom {} of the fix group has type {}, neither the inner ({}) nor the outer ({}) fluid type",
                tags[i], kinds[i], a.inner_type, a.outer_type
            ));
            return -1;
        }
        owned += is_vertex as i32;
    }
    owned
}

/// The triangles whose first corner is atom `tag`: sets `*rows` to their rows `(global index,
/// first, second, third corner by atom ID)` and returns how many (0 for no vertex).
///
/// # Safety
/// `site` from [`rbc_bounce_create`]; `*rows` stays valid until the site is destroyed.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_triangles_from(site: *const RbcBounceSite, tag: i32, rows: *mut *const [i32; 4]) -> i32 {
    let found = (*site).mesh.triangles_from(tag);
    *rows = found.as_ptr();
    found.len() as i32
}

/// Sets this rank's triangle instances ([`LocalSurfaces::new`]) from the `n` rows `(global
/// triangle, first, second, third corner as local atoms)` that the C++ class found after a
/// neighbour-list build, `cutoff` being the ghost cutoff (for the message).
///
/// # Safety
/// `atoms` with nall rows; `found` holds `n` rows of local atom indices below nall.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_rebuild(
    site: *mut RbcBounceSite,
    atoms: *const RbcBounceAtoms,
    found: *const [i32; 4],
    n: i32,
    cutoff: f64,
    report: *const RbcReport,
) -> i32 {
    let (site, a, report) = (&mut *site, &*atoms, &*report);
    let (nlocal, nall) = a.sizes();
    let found: Vec<Instance> = slice(found, n.max(0) as usize).iter().map(|r| (r[0] as u32, [r[1] as u32, r[2] as u32, r[3] as u32])).collect();
    if found.iter().any(|(t, c)| *t as usize >= site.mesh.surface_of_triangle.len() || c.iter().any(|&i| i as usize >= nall)) {
        return report.fail(&format!("{STYLE}: on step {}, a triangle instance out of range (internal error)", report.step));
    }
    site.local = None;
    match LocalSurfaces::new(&site.mesh, &found, vec3s(a.x, nall), slice(a.tag, nall), nlocal, &a.half_box(), cutoff) {
        Ok(local) => {
            site.local = Some(local);
            RBC_OK
        }
        Err(e) => report.fail(&format!("{STYLE}: on step {}, {e}", report.step)),
    }
}

/// Records the positions before the drift ([`LocalSurfaces::record`]); `inverse_mass` holds the
/// inverse masses of all local atoms (0 for held ones, ghosts communicated).
///
/// # Safety
/// `atoms` with nall rows, `inverse_mass` nall values; after a successful
/// [`rbc_bounce_rebuild`].
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_record(site: *mut RbcBounceSite, atoms: *const RbcBounceAtoms, inverse_mass: *const f64, report: *const RbcReport) -> i32 {
    let (site, a, report) = (&mut *site, &*atoms, &*report);
    let (nlocal, nall) = a.sizes();
    let Some(local) = site.local.as_mut() else {
        return report.fail(&format!("{STYLE}: on step {}, record before the rebuild (internal error)", report.step));
    };
    local.record(vec3s(a.x, nall), nlocal, slice(inverse_mass, nall));
    RBC_OK
}

/// Bounces the group's owned atoms ([`LocalSurfaces::bounce`]; `inverse_mass` of all local
/// atoms) after the drift of `dt`, the bilayer atoms' new positions communicated to their
/// ghosts; writes the reaction impulses on the local atoms into `reactions` (nall rows, zeroed
/// here), adds the number of bounces to `*reflections` and writes this rank's [`Reach`].
///
/// # Safety
/// `atoms` with nall rows, the same atoms as at [`rbc_bounce_record`]; `inverse_mass` nall
/// values; `reactions` nall rows.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rbc_bounce_apply(
    site: *mut RbcBounceSite,
    atoms: *const RbcBounceAtoms,
    inverse_mass: *const f64,
    dt: f64,
    reactions: *mut [f64; 3],
    reflections: *mut i64,
    reach: *mut Reach,
    report: *const RbcReport,
) -> i32 {
    let (site, a, report) = (&mut *site, &*atoms, &*report);
    let (nlocal, nall) = a.sizes();
    let Some(local) = site.local.as_mut() else {
        return report.fail(&format!("{STYLE}: on step {}, bounce before the rebuild (internal error)", report.step));
    };
    if local.x_old.len() != nlocal {
        return report.fail(&format!(
            "{STYLE}: on step {}, {} atoms here after the drift but {} before (internal error)",
            report.step,
            nlocal,
            local.x_old.len()
        ));
    }
    let (in_group, inverse_mass) = (a.in_group(), slice(inverse_mass, nall));
    let reactions = vec3s_mut(reactions, nall);
    reactions.fill(Vec3::zeros());
    let (count, measured) =
        local.bounce(vec3s_mut(a.x, nall), vec3s_mut(a.v, nall), nlocal, |i| in_group[i].then_some(inverse_mass[i]), dt, reactions);
    *reflections += count as i64;
    *reach = measured;
    RBC_OK
}

/// Sets the unwrapped positions of all bilayer atoms from the `n` gathered atom IDs and rows of
/// all ranks, for [`rbc_bounce_leaks`]; with `check` ≠ 0 (before the first run) also checks the
/// surfaces' orientation.
///
/// # Safety
/// `tags` and `rows` hold `n` entries.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_whole(site: *mut RbcBounceSite, check: i32, tags: *const i32, rows: *const [f64; 3], n: i32, report: *const RbcReport) -> i32 {
    let (site, report) = (&mut *site, &*report);
    let n = n.max(0) as usize;
    let result = site.mesh.positions(slice(tags, n), vec3s(rows, n), &mut site.whole);
    let result = result.and_then(|()| if check != 0 { site.mesh.check_orientation(&site.whole) } else { Ok(()) });
    match result {
        Ok(()) => RBC_OK,
        Err(e) => report.fail(&format!("{STYLE}: on step {}, {e}", report.step)),
    }
}

/// Counts the group's owned atoms on the wrong side of the surfaces at the positions of the
/// latest [`rbc_bounce_whole`] (inner type enclosed by none, outer type enclosed by one) into
/// `*count` and writes the first `capacity` of their atom IDs into `ids`.
///
/// # Safety
/// `atoms` with nlocal rows; `ids` holds `capacity` ints.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_leaks(
    site: *const RbcBounceSite,
    atoms: *const RbcBounceAtoms,
    ids: *mut i32,
    capacity: i32,
    count: *mut i64,
    report: *const RbcReport,
) -> i32 {
    let (site, a, report) = (&*site, &*atoms, &*report);
    let n = a.nlocal.max(0) as usize;
    let sim_box = match a.sim_box() {
        Ok(b) => b,
        Err(e) => return report.fail(&e),
    };
    let (x, tags, kinds, in_group) = (vec3s(a.x, n), slice(a.tag, n), slice(a.kind, n), a.in_group());
    let points = (0..n).filter(|&i| in_group[i]).map(|i| (i, x[i], kinds[i] == a.inner_type));
    let wrong = wrong_side(&site.mesh.surfaces, &site.whole, &sim_box, points);
    *count = wrong.len() as i64;
    let ids = slice_mut(ids, capacity.max(0) as usize);
    for (slot, &i) in ids.iter_mut().zip(&wrong) {
        *slot = tags[i];
    }
    RBC_OK
}

// The size the C++ header asserts too (lammps-plugin/rbc_kernels.h).
const _: () = assert!(std::mem::size_of::<RbcBounceAtoms>() == 120);
const _: () = assert!(std::mem::size_of::<Reach>() == 40);

#[cfg(test)]
mod tests {
    use super::*;

    /// Two octahedra (IDs 1..=6 and 11..=16), outward triangles, given in a scrambled order.
    fn two_octahedra() -> Vec<[i32; 3]> {
        let one = [[1, 3, 5], [3, 2, 5], [2, 4, 5], [4, 1, 5], [3, 1, 6], [2, 3, 6], [4, 2, 6], [1, 4, 6]];
        let mut all: Vec<[i32; 3]> = one.iter().map(|t| t.map(|id| id + 10)).collect();
        all.extend(one.iter().rev());
        all
    }

    #[test]
    fn triangles_split_into_closed_surfaces_in_id_order() {
        let mesh = BounceMesh::new(&two_octahedra()).unwrap();
        assert_eq!(mesh.nvertices(), 12);
        assert_eq!(mesh.surfaces().len(), 2);
        assert_eq!(mesh.surfaces()[0].vertices, 0..6);
        assert_eq!(mesh.surfaces()[1].vertices, 6..12);
        assert_eq!(mesh.vertex(1), Some(0));
        assert_eq!(mesh.vertex(16), Some(11));
        assert!(mesh.surfaces().iter().all(|s| s.triangles.len() == 8));
        // Positions of one octahedron, the other shifted; both enclose positive volume.
        let oct = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
        let tags: Vec<i32> = (1..=6).chain(11..=16).collect();
        let x: Vec<Vec3> = (0..12).map(|k| Vec3::from(oct[k % 6]) + Vec3::repeat(5.0 * (k / 6) as f64)).collect();
        let mut out = Vec::new();
        mesh.positions(&tags, &x, &mut out).unwrap();
        assert_eq!(out[7], x[7]);
        mesh.check_orientation(&out).unwrap();
        let flipped: Vec<Vec3> = out.iter().map(|p| -p).collect();
        assert!(mesh.check_orientation(&flipped).unwrap_err().contains("counter-clockwise"));
        assert!(mesh.positions(&tags[..11], &x[..11], &mut out).unwrap_err().contains("atom 16 is owned by no rank"));
    }

    #[test]
    fn open_duplicated_or_bad_triangles_are_refused() {
        let mut tris = two_octahedra();
        tris.pop();
        assert!(BounceMesh::new(&tris).unwrap_err().contains("closed surfaces"));
        let mut tris = two_octahedra();
        tris.push([5, 1, 3]);
        assert!(BounceMesh::new(&tris).unwrap_err().contains("given twice or not consistently oriented"));
        assert!(BounceMesh::new(&[[1, 2, 2]]).unwrap_err().contains("three different"));
    }
}
