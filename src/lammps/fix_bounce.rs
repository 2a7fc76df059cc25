//! `fix rbc/bounce`: bounce-back of fluid atoms off moving bilayers, on the native engine's loop
//! ([`crate::engine::bounce::bounce_particles`], rule in [`crate::kernels::bounce`]), and its C
//! ABI for `lammps-plugin/fix_rbc_bounce.cpp`.
//!
//! Every rank holds the whole membrane: the bilayer triangles by atom ID (the angles of one type,
//! gathered once per run by the C++ class), split into closed surfaces (connected components),
//! and at each step the unwrapped positions of all their vertices before and after the drift
//! (each rank sends its owned vertices to all). Each rank then bounces its own fluid atoms
//! against all triangles, exactly as the engine bounces all its particles, so no ghost atoms
//! are needed and the result does not depend on the number of ranks. The positions of the
//! fluid atoms before the drift are recorded in `initial_integrate` (the fix comes before
//! `fix nve`), as the engine records them before its drift.
//!
//! The reactions of the bounces on the bilayer atoms ([`crate::kernels::bounce`]) are summed
//! per bilayer vertex on each rank, summed over the ranks by one `MPI_Allreduce` per step, and
//! each rank applies them to the vertices it owns, `v += R_k / m_k`; so the vertices' velocities
//! change in `post_integrate` as the engine changes them in its `after_drift`.

use super::abi::{slice, slice_mut, vec3s, vec3s_mut, write_message, RbcReport, RBC_OK};
use crate::engine::bounce::{bounce_particles, wrong_side};
use crate::engine::fill::CellSurface;
use crate::engine::SimBox;
use crate::geom::Vec3;
use std::collections::HashMap;
use std::ffi::c_char;

const STYLE: &str = "Fix rbc/bounce";

/// The bilayer surfaces of the whole system: vertices numbered surface by surface, within a
/// surface in order of atom ID; triangles in order of their corner IDs (so the same on any
/// number of ranks, whatever order the ranks gathered them in).
#[derive(Debug, Clone)]
pub struct BounceMesh {
    vertex_tag: Vec<i32>,
    vertex_of_tag: HashMap<i32, u32>,
    surfaces: Vec<CellSurface>,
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
        Ok(BounceMesh { vertex_tag, vertex_of_tag, surfaces })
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

/// The state one fix instance keeps between calls.
pub struct RbcBounceSite {
    mesh: BounceMesh,
    /// Unwrapped vertex positions before and after the drift.
    old: Vec<Vec3>,
    new: Vec<Vec3>,
    /// Positions of the owned atoms before the drift.
    x_old: Vec<Vec3>,
    /// Inverse masses of the vertices (0: held), as of the latest sharing of positions.
    inverse_masses: Vec<f64>,
}

/// This rank's owned atoms, as LAMMPS holds them.
#[repr(C)]
pub struct RbcBounceAtoms {
    /// `atom->x[0]`, `atom->v[0]`: nlocal rows.
    pub x: *mut [f64; 3],
    pub v: *mut [f64; 3],
    /// `atom->tag`, `atom->type`, `atom->mask`: nlocal each.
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
}

impl RbcBounceAtoms {
    fn sim_box(&self) -> Result<SimBox, String> {
        SimBox::new(Vec3::from(self.boxlo), Vec3::from(self.boxhi), self.periodic.map(|p| p != 0)).map_err(|e| format!("{STYLE}: {e}"))
    }

    unsafe fn in_group(&self) -> Vec<bool> {
        slice(self.mask, self.nlocal.max(0) as usize).iter().map(|m| m & self.groupbit != 0).collect()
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
        Ok(mesh) => Box::into_raw(Box::new(RbcBounceSite { mesh, old: Vec::new(), new: Vec::new(), x_old: Vec::new(), inverse_masses: Vec::new() })),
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

/// Number of bilayer vertices and of closed surfaces, in `out[0]`, `out[1]`.
///
/// # Safety
/// `site` from [`rbc_bounce_create`]; `out` holds 2 ints.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_sizes(site: *const RbcBounceSite, out: *mut i32) {
    let mesh = &(*site).mesh;
    *out = mesh.nvertices() as i32;
    *out.add(1) = mesh.surfaces.len() as i32;
}

/// Writes the local indices of the owned atoms that are bilayer vertices into `index` (room
/// for nlocal) and returns how many; refuses (-1, message in `report`) a vertex atom in the
/// fix group and a group atom whose type is neither the inner nor the outer fluid type.
///
/// # Safety
/// `atoms` with nlocal rows; `index` holds nlocal ints.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_local_vertices(site: *const RbcBounceSite, atoms: *const RbcBounceAtoms, index: *mut i32, report: *const RbcReport) -> i32 {
    let (mesh, a, report) = (&(*site).mesh, &*atoms, &*report);
    let n = a.nlocal.max(0) as usize;
    let (tags, kinds, in_group) = (slice(a.tag, n), slice(a.kind, n), a.in_group());
    let index = slice_mut(index, n);
    let mut count = 0;
    for i in 0..n {
        let vertex = mesh.vertex(tags[i]).is_some();
        if in_group[i] && vertex {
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
        if vertex {
            index[count] = i as i32;
            count += 1;
        }
    }
    count as i32
}

/// Sets the vertex positions before (`after` = 0) or after (`after` ≠ 0) the drift, and the
/// vertices' inverse masses, from the `n` gathered atom IDs and rows (unwrapped x, y, z, inverse
/// mass with 0 for a held atom) of all ranks; before the first run (`check` ≠ 0) also checks
/// the surfaces' orientation.
///
/// # Safety
/// `tags` and `rows` hold `n` entries.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_vertices(
    site: *mut RbcBounceSite,
    after: i32,
    check: i32,
    tags: *const i32,
    rows: *const [f64; 4],
    n: i32,
    report: *const RbcReport,
) -> i32 {
    let (site, report) = (&mut *site, &*report);
    let n = n.max(0) as usize;
    let (tags, rows) = (slice(tags, n), slice(rows, n));
    let x: Vec<Vec3> = rows.iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect();
    let out = if after != 0 { &mut site.new } else { &mut site.old };
    let result = site.mesh.positions(tags, &x, out);
    let result = result.and_then(|()| if check != 0 { site.mesh.check_orientation(out) } else { Ok(()) });
    if result.is_ok() {
        // Every tag is a vertex, each once: positions() checked that.
        site.inverse_masses.resize(site.mesh.nvertices(), 0.0);
        for (tag, r) in tags.iter().zip(rows) {
            if let Some(k) = site.mesh.vertex(*tag) {
                site.inverse_masses[k as usize] = r[3];
            }
        }
    }
    match result {
        Ok(()) => RBC_OK,
        Err(e) => report.fail(&format!("{STYLE}: on step {}, {e}", report.step)),
    }
}

/// Records the positions of the owned atoms before the drift.
///
/// # Safety
/// `atoms` with nlocal rows.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_record(site: *mut RbcBounceSite, atoms: *const RbcBounceAtoms) {
    let (site, a) = (&mut *site, &*atoms);
    site.x_old.clear();
    site.x_old.extend_from_slice(vec3s(a.x, a.nlocal.max(0) as usize));
}

/// Bounces the group's owned atoms (inverse masses `inverse_mass`, nlocal) off all surfaces
/// after the drift of `dt`, from the recorded positions and the vertex positions set before and
/// after the drift; writes this rank's reaction impulses on the vertices into `reactions` (one
/// row per vertex, in the mesh's vertex order) and adds the number of bounces to
/// `*reflections`.
///
/// # Safety
/// `atoms` with nlocal rows, the same atoms as at [`rbc_bounce_record`]; `inverse_mass` holds
/// nlocal values, `reactions` as many rows as [`rbc_bounce_sizes`] gives vertices.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_apply(
    site: *mut RbcBounceSite,
    atoms: *const RbcBounceAtoms,
    inverse_mass: *const f64,
    dt: f64,
    reactions: *mut [f64; 3],
    reflections: *mut i64,
    report: *const RbcReport,
) -> i32 {
    let (site, a, report) = (&mut *site, &*atoms, &*report);
    let n = a.nlocal.max(0) as usize;
    if site.x_old.len() != n {
        return report.fail(&format!(
            "{STYLE}: on step {}, {} atoms here after the drift but {} before (internal error)",
            report.step,
            n,
            site.x_old.len()
        ));
    }
    let sim_box = match a.sim_box() {
        Ok(b) => b,
        Err(e) => return report.fail(&e),
    };
    if site.inverse_masses.len() != site.mesh.nvertices() {
        return report.fail(&format!("{STYLE}: on step {}, bounce before the vertices were shared (internal error)", report.step));
    }
    let (in_group, inverse_mass) = (a.in_group(), slice(inverse_mass, n));
    let reactions = vec3s_mut(reactions, site.mesh.nvertices());
    reactions.fill(Vec3::zeros());
    let count = bounce_particles(
        &site.mesh.surfaces,
        &site.old,
        &site.new,
        &site.inverse_masses,
        &sim_box,
        &site.x_old,
        vec3s_mut(a.x, n),
        vec3s_mut(a.v, n),
        |i| in_group[i].then_some(inverse_mass[i]),
        dt,
        reactions,
    );
    *reflections += count as i64;
    RBC_OK
}

/// Applies the reaction impulses of all ranks (`reactions`, one row per vertex) to the owned
/// vertex atoms at the local indices `index` (`n` of them): `v += R_k / m_k`, nothing for held
/// ones.
///
/// # Safety
/// `atoms` with nlocal rows; `index` holds `n` local indices of vertex atoms; `reactions` as
/// many rows as [`rbc_bounce_sizes`] gives vertices.
#[no_mangle]
pub unsafe extern "C" fn rbc_bounce_react(
    site: *const RbcBounceSite,
    atoms: *const RbcBounceAtoms,
    index: *const i32,
    n: i32,
    reactions: *const [f64; 3],
    report: *const RbcReport,
) -> i32 {
    let (site, a, report) = (&*site, &*atoms, &*report);
    let nlocal = a.nlocal.max(0) as usize;
    let (tags, v) = (slice(a.tag, nlocal), vec3s_mut(a.v, nlocal));
    let reactions = vec3s(reactions, site.mesh.nvertices());
    for &i in slice(index, n.max(0) as usize) {
        let i = i as usize;
        let Some(k) = tags.get(i).and_then(|&tag| site.mesh.vertex(tag)) else {
            return report.fail(&format!("{STYLE}: on step {}, local atom {i} is no bilayer vertex (internal error)", report.step));
        };
        let k = k as usize;
        v[i] += reactions[k] * site.inverse_masses[k];
    }
    RBC_OK
}

/// Counts the group's owned atoms on the wrong side of the surfaces at the vertex positions
/// after the drift (inner type enclosed by none, outer type enclosed by one) into `*count` and
/// writes the first `capacity` of their atom IDs into `ids`.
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
    let wrong = wrong_side(&site.mesh.surfaces, &site.new, &sim_box, points);
    *count = wrong.len() as i64;
    let ids = slice_mut(ids, capacity.max(0) as usize);
    for (slot, &i) in ids.iter_mut().zip(&wrong) {
        *slot = tags[i];
    }
    RBC_OK
}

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

// The size the C++ header asserts too (lammps-plugin/rbc_kernels.h).
const _: () = assert!(std::mem::size_of::<RbcBounceAtoms>() == 120);
