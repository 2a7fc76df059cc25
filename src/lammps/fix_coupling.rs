//! `fix rbc/coupling`: the bilayer–cytoskeleton coupling ([`crate::kernels::coupling`]) on
//! LAMMPS's owned and ghost atoms, and its C ABI for `lammps-plugin/fix_rbc_coupling.cpp`.
//!
//! The kernel searches each connection's closest bilayer point among the triangles around a
//! *search centre* (a bilayer vertex) and moves the centre as the cytoskeleton slips. On one
//! rank that search needs the bilayer triangles near each owned cytoskeleton atom, including
//! triangles whose atoms are all ghosts, which LAMMPS's angle list does not hold (it lists the
//! angles stored by owned atoms). So:
//!
//! - [`GlobalMesh`]: every rank holds the bilayer triangles of the whole system by atom ID (the
//!   angles of one type, gathered once per run by the C++ class);
//! - [`LocalMesh`], rebuilt at each reneighbouring: every image of a triangle whose three atoms
//!   this rank holds (owned or ghost, nearest images), the search patch of each such vertex,
//!   and whether the patch is complete (no triangle of it missing beyond the ghost cutoff);
//! - the connections of the owned cytoskeleton atoms, their partner and centre resolved to the
//!   images nearest to them. The per-connection state (partner, centre, broken) lives in
//!   per-atom integer vectors of `fix property/atom` (IDs, so it migrates and is restarted by
//!   LAMMPS); this module reads it at each rebuild and writes it back after each compute.
//!
//! A connection whose search ends at a centre with an incomplete patch is an error: its result
//! could miss a triangle held by no rank's ghosts here. The forces land on owned and ghost atoms
//! of a buffer the C++ class sends back with a reverse communication.

use super::abi::{outer, slice, slice_mut, vec3s, vec3s_mut, write_message, PerAtom, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::Vec3;
use crate::kernels::coupling::{self, dissipative::Thermostat, elastic, Candidate, Coupling, CouplingMap, Projections, Reaction};
use crate::kernels::{KernelError, Tally};
use std::collections::HashMap;
use std::ffi::c_char;

const STYLE: &str = "Fix rbc/coupling";

/// The bilayer triangles of the whole system, by atom ID.
#[derive(Debug, Clone)]
pub struct GlobalMesh {
    /// Vertex index of each bilayer atom ID, numbered in order of first appearance.
    vertex_of_tag: HashMap<i32, u32>,
    /// Triangles as vertex indices, corners in the order given (outward).
    triangles: Vec<[u32; 3]>,
    /// Triangles around vertex `g`: `incident[offsets[g]..offsets[g + 1]]`.
    offsets: Vec<u32>,
    incident: Vec<u32>,
}

impl GlobalMesh {
    /// The mesh of `triangles` given by atom IDs, in any order (ranks gather them in an order
    /// that depends on the decomposition). They are put in the order of their corner IDs
    /// (lexicographic, corners as given), so that the candidates of every search come in one
    /// order on any number of ranks: the kernel takes the first of equally near candidates,
    /// and near-ties are common (a point beyond a convex edge is nearest to that edge in both
    /// triangles), where the triangle chosen sets the normal of the damping. Refuses
    /// non-positive IDs, a triangle with a repeated atom and a triangle given twice (in any
    /// corner order).
    pub fn new(triangles: &[[i32; 3]]) -> Result<GlobalMesh, String> {
        let mut sorted = triangles.to_vec();
        sorted.sort_unstable();
        let mut vertex_of_tag: HashMap<i32, u32> = HashMap::new();
        let mut seen = HashMap::new();
        let mut tris = Vec::with_capacity(sorted.len());
        for tri in &sorted {
            if tri.iter().any(|&id| id <= 0) || tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return Err(format!("triangle {tri:?} (atom IDs) must have three different, positive atom IDs"));
            }
            let mut key = *tri;
            key.sort_unstable();
            if let Some(first) = seen.insert(key, *tri) {
                return Err(format!("triangle {tri:?} (atom IDs) is given twice (also as {first:?})"));
            }
            tris.push(tri.map(|id| {
                let next = vertex_of_tag.len() as u32;
                *vertex_of_tag.entry(id).or_insert(next)
            }));
        }
        let nv = vertex_of_tag.len();
        let mut offsets = vec![0u32; nv + 1];
        for tri in &tris {
            for &g in tri {
                offsets[g as usize + 1] += 1;
            }
        }
        for g in 0..nv {
            offsets[g + 1] += offsets[g];
        }
        let mut fill = offsets.clone();
        let mut incident = vec![0u32; 3 * tris.len()];
        for (t, tri) in tris.iter().enumerate() {
            for &g in tri {
                incident[fill[g as usize] as usize] = t as u32;
                fill[g as usize] += 1;
            }
        }
        Ok(GlobalMesh { vertex_of_tag, triangles: tris, offsets, incident })
    }

    fn triangles_of(&self, g: u32) -> &[u32] {
        &self.incident[self.offsets[g as usize] as usize..self.offsets[g as usize + 1] as usize]
    }
}

/// This rank's atoms as a compute sees them: owned then ghost atoms.
pub struct LocalAtoms<'a> {
    pub x: &'a [Vec3],
    pub tags: &'a [i32],
    pub nlocal: usize,
    /// Images farther apart than this are not neighbours (half the shortest periodic box edge;
    /// infinite without periodic dimensions).
    pub half_box: f64,
}

/// The per-connection state of the owned atoms (`fix property/atom` integer vectors).
pub struct ConnectionState<'a> {
    /// Atom ID of the partner bilayer atom; 0 for an atom without a connection.
    pub partner: &'a [i32],
    /// Atom ID of the search centre; 0 means "the partner".
    pub centre: &'a mut [i32],
    /// Non-zero once broken.
    pub broken: &'a mut [i32],
}

/// Why a rebuild or compute failed; `atom` is a local atom index.
#[derive(Debug, Clone, PartialEq)]
pub enum CouplingFault {
    /// The kernel's error; its connection and particle indices are those of [`LocalMesh`].
    Kernel(KernelError),
    /// A partner or centre ID that is no bilayer vertex.
    NotABilayerVertex { atom: usize, what: &'static str, tag: i32 },
    /// A partner or centre this rank holds no image of (within half a box).
    NotOnThisRank { atom: usize, what: &'static str, tag: i32 },
    /// The search of the connection of `atom` ended at a centre whose patch this rank does not
    /// hold completely.
    CentreBeyondGhosts { atom: usize, centre: i32 },
    /// Per-atom output was asked for while the cytoskeleton atom `atom` of a connection is also
    /// a bilayer triangle corner, so the force of its own connection cannot be told apart.
    PerAtomUndefined { atom: usize },
}

/// One image of each bilayer triangle this rank holds, and the search patches.
pub struct LocalMesh {
    map: CouplingMap,
    /// Atom ID of each local vertex.
    vertex_tag: Vec<i32>,
    /// Whether the patch of each local vertex has all its triangles here.
    patch_complete: Vec<bool>,
    /// Owned cytoskeleton atom of each connection.
    atom: Vec<u32>,
    /// A connection's cytoskeleton atom that is also a bilayer vertex here, if any.
    cyto_on_bilayer: Option<u32>,
    centres: Vec<u32>,
    broken: Vec<bool>,
    work: Projections,
}

/// The local images of the present vertices, grouped by global vertex, for nearest-image
/// look-ups.
struct Images {
    /// `(global vertex, local atom)`, sorted.
    list: Vec<(u32, u32)>,
    range: HashMap<u32, (u32, u32)>,
}

impl Images {
    fn new(global: &GlobalMesh, tags: &[i32]) -> Images {
        let mut list: Vec<(u32, u32)> = tags
            .iter()
            .enumerate()
            .filter_map(|(k, id)| global.vertex_of_tag.get(id).map(|&g| (g, k as u32)))
            .collect();
        list.sort_unstable();
        let mut range = HashMap::new();
        let mut start = 0;
        for k in 1..=list.len() {
            if k == list.len() || list[k].0 != list[start].0 {
                range.insert(list[start].0, (start as u32, k as u32));
                start = k;
            }
        }
        Images { list, range }
    }

    fn of(&self, g: u32) -> impl Iterator<Item = u32> + '_ {
        let (a, b) = self.range.get(&g).copied().unwrap_or((0, 0));
        self.list[a as usize..b as usize].iter().map(|&(_, k)| k)
    }

    fn groups(&self) -> impl Iterator<Item = u32> + '_ {
        self.list.iter().enumerate().filter(|(k, e)| *k == 0 || self.list[k - 1].0 != e.0).map(|(_, e)| e.0)
    }

    /// The image of vertex `g` nearest to `p`, among those `accept`ed, if nearer than `reach`.
    fn nearest(&self, g: u32, p: &Vec3, x: &[Vec3], reach: f64, accept: impl Fn(u32) -> bool) -> Option<u32> {
        self.of(g)
            .filter(|&k| accept(k))
            .map(|k| ((x[k as usize] - p).norm_squared(), k))
            .filter(|(d2, _)| *d2 < reach * reach)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, k)| k)
    }
}

impl LocalMesh {
    /// Builds the local images of `global` and the connections of the owned atoms that are
    /// `in_group`.
    pub fn build(
        global: &GlobalMesh,
        atoms: &LocalAtoms,
        in_group: &[bool],
        state: &ConnectionState,
    ) -> Result<LocalMesh, CouplingFault> {
        let (x, nall) = (atoms.x, atoms.x.len().min(atoms.tags.len()));
        let images = Images::new(global, &atoms.tags[..nall]);

        // One instance per image of each triangle's first corner, with its other corners' images
        // nearest to it; in the global order of the triangles, which then orders every patch.
        let mut instances: Vec<(u32, [u32; 3])> = Vec::new();
        for g in images.groups() {
            for &t in global.triangles_of(g) {
                let tri = global.triangles[t as usize];
                if tri[0] != g {
                    continue;
                }
                for a in images.of(g) {
                    let p = &x[a as usize];
                    let near = |c: u32| images.nearest(c, p, x, atoms.half_box, |_| true);
                    if let (Some(b), Some(c)) = (near(tri[1]), near(tri[2])) {
                        instances.push((t, [a, b, c]));
                    }
                }
            }
        }
        instances.sort_by_key(|&(t, _)| t);

        // Local vertices, numbered in order of appearance.
        let mut vertex_of_atom = vec![u32::MAX; nall];
        let mut vertices: Vec<u32> = Vec::new();
        let tris: Vec<[u32; 3]> = instances
            .iter()
            .map(|(_, inst)| {
                inst.map(|k| {
                    if vertex_of_atom[k as usize] == u32::MAX {
                        vertex_of_atom[k as usize] = vertices.len() as u32;
                        vertices.push(k);
                    }
                    vertex_of_atom[k as usize]
                })
            })
            .collect();
        let nv = vertices.len();
        let vertex_tag: Vec<i32> = vertices.iter().map(|&k| atoms.tags[k as usize]).collect();
        let degree = |v: usize| global.triangles_of(global.vertex_of_tag[&vertex_tag[v]]).len();

        let mut fan_offsets = vec![0u32; nv + 1];
        for tri in &tris {
            for &v in tri {
                fan_offsets[v as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            fan_offsets[v + 1] += fan_offsets[v];
        }
        let mut fill = fan_offsets.clone();
        let mut fan_list = vec![0u32; 3 * tris.len()];
        for (t, tri) in tris.iter().enumerate() {
            for &v in tri {
                fan_list[fill[v as usize] as usize] = t as u32;
                fill[v as usize] += 1;
            }
        }
        let fan = |v: u32| &fan_list[fan_offsets[v as usize] as usize..fan_offsets[v as usize + 1] as usize];
        let complete: Vec<bool> = (0..nv).map(|v| fan(v as u32).len() == degree(v)).collect();

        // The patch of v: its own triangles first, then those around its 1-ring, as the kernel's
        // own CouplingMap::for_cell orders them. A candidate is interior (a win on it is final)
        // only if every triangle sharing a vertex with it is in the patch and on this rank
        // (those of the 1-ring are by construction).
        let mut offsets = Vec::with_capacity(nv + 1);
        offsets.push(0u32);
        let mut candidates = Vec::new();
        let mut patch_complete = Vec::with_capacity(nv);
        // Membership of the 1-ring and the patch of the vertex at hand: marked with its index.
        let (mut in_ring, mut in_patch) = (vec![u32::MAX; nv], vec![u32::MAX; tris.len()]);
        let (mut ring, mut rest) = (Vec::new(), Vec::new());
        for v in 0..nv as u32 {
            let own = fan(v);
            ring.clear();
            for &t in own {
                in_patch[t as usize] = v;
                for w in tris[t as usize] {
                    if in_ring[w as usize] != v {
                        in_ring[w as usize] = v;
                        ring.push(w);
                    }
                }
            }
            rest.clear();
            for &r in &ring {
                for &t in fan(r) {
                    if in_patch[t as usize] != v {
                        in_patch[t as usize] = v;
                        rest.push(t);
                    }
                }
            }
            rest.sort_unstable();
            patch_complete.push(ring.iter().all(|&r| complete[r as usize]));
            let held = |t: u32| in_patch[t as usize] == v;
            let inner = |w: u32| complete[w as usize] && (in_ring[w as usize] == v || fan(w).iter().all(|&s| held(s)));
            for &t in own.iter().chain(&rest) {
                candidates.push(Candidate { triangle: t, interior: tris[t as usize].iter().all(|&w| inner(w)) });
            }
            offsets.push(candidates.len() as u32);
        }

        // The connections of the owned atoms in the group that have a partner and are intact.
        let is_vertex = |k: u32| vertex_of_atom[k as usize] != u32::MAX;
        let resolve = |i: usize, what: &'static str, tag: i32| -> Result<u32, CouplingFault> {
            let g = *global.vertex_of_tag.get(&tag).ok_or(CouplingFault::NotABilayerVertex { atom: i, what, tag })?;
            let k = images
                .nearest(g, &x[i], x, atoms.half_box, is_vertex)
                .ok_or(CouplingFault::NotOnThisRank { atom: i, what, tag })?;
            Ok(vertex_of_atom[k as usize])
        };
        let (mut connections, mut atom, mut centres) = (Vec::new(), Vec::new(), Vec::new());
        let owned = atoms.nlocal.min(nall);
        for (i, (&member, &partner)) in in_group.iter().zip(state.partner).enumerate().take(owned) {
            if !member || partner == 0 || state.broken[i] != 0 {
                continue;
            }
            let pv = resolve(i, "partner", partner)?;
            let centre = if state.centre[i] == 0 { partner } else { state.centre[i] };
            connections.push([i as u32, pv]);
            centres.push(resolve(i, "search centre", centre)?);
            atom.push(i as u32);
        }
        let n = connections.len();
        let cyto_on_bilayer = atom.iter().copied().find(|&i| is_vertex(i));
        // Ties go to the smallest atom-ID triple, as in the native engine (whose particle
        // indices are the IDs), whatever this rank's vertex numbering.
        let keys = tris.iter().map(|t| t.map(|v| vertex_tag[v as usize] as u32)).collect();
        let map = CouplingMap::from_parts(connections, vertices, tris, offsets, candidates)
            .and_then(|m| m.with_tie_keys(keys))
            .map_err(CouplingFault::Kernel)?;
        Ok(LocalMesh { map, vertex_tag, patch_complete, atom, cyto_on_bilayer, centres, broken: vec![false; n], work: Projections::new() })
    }

    /// Number of connections computed here.
    pub fn len(&self) -> usize {
        self.atom.len()
    }

    pub fn is_empty(&self) -> bool {
        self.atom.is_empty()
    }

    /// The coupling forces (elastic, and with `thermostat` the dissipative and random ones) of
    /// this rank's connections, added to `f` (owned and ghost atoms); breaks connections past
    /// σbs and moves the search centres, writing both back into `state`. Returns the tally
    /// (elastic energy; virial of all forces) and how many connections broke now.
    ///
    /// Into `per_atom` (when asked for) each intact connection gives a quarter of its elastic
    /// energy and of its virial to each of its four atoms (the cytoskeleton atom and the three
    /// corners of the bilayer triangle holding its closest point `q`), owned or ghost. The
    /// virial of a connection whose forces are `F` on `p` and `-w_k F` on the corners is
    /// `(p - Σ w_k x_k) ⊗ F`, with `F` read off the force the connection added to `p`.
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        params: &Coupling,
        thermostat: Option<&Thermostat>,
        x: &[Vec3],
        v: &[Vec3],
        ids: &[u32],
        step: u64,
        state: &mut ConnectionState,
        f: &mut [Vec3],
        per_atom: &mut PerAtom,
    ) -> Result<(Tally, usize), CouplingFault> {
        let wanted = per_atom.wanted() && !self.atom.is_empty();
        if let (true, Some(i)) = (wanted, self.cyto_on_bilayer) {
            return Err(CouplingFault::PerAtomUndefined { atom: i as usize });
        }
        let before: Vec<Vec3> = if wanted { self.atom.iter().map(|&i| f.get(i as usize).copied().unwrap_or_else(Vec3::zeros)).collect() } else { vec![] };
        let (tally, newly_broken) = match thermostat {
            Some(th) => {
                let out = coupling::accumulate(
                    params,
                    th,
                    &self.map,
                    x,
                    v,
                    ids,
                    step,
                    &mut self.broken,
                    &mut self.centres,
                    &mut self.work,
                    f,
                )
                .map_err(|e| self.search_fault(e))?;
                let mut tally = out.elastic.tally;
                tally += out.dissipative;
                (tally, out.elastic.newly_broken)
            }
            None => {
                if wanted {
                    // The projections the elastic driver will find (the same search from the
                    // same centres), kept for the per-atom shares.
                    let mut centres = self.centres.clone();
                    coupling::project_all(&self.map, x, &self.broken, &mut centres, &mut self.work).map_err(|e| self.search_fault(e))?;
                }
                let out = elastic::accumulate(params, &self.map, x, &mut self.broken, &mut self.centres, f)
                    .map_err(|e| self.search_fault(e))?;
                (out.tally, out.newly_broken)
            }
        };
        for (j, &i) in self.atom.iter().enumerate() {
            let i = i as usize;
            let centre = self.centres[j] as usize;
            if !self.broken[j] && !self.patch_complete[centre] {
                return Err(CouplingFault::CentreBeyondGhosts { atom: i, centre: self.vertex_tag[centre] });
            }
            state.centre[i] = self.vertex_tag[centre];
        }
        for &j in &newly_broken {
            state.broken[self.atom[j as usize] as usize] = 1;
        }
        if wanted {
            self.share_per_atom(params, x, f, &before, per_atom);
        }
        Ok((tally, newly_broken.len()))
    }

    /// The per-atom shares of [`LocalMesh::compute`], after it.
    fn share_per_atom(&self, params: &Coupling, x: &[Vec3], f: &[Vec3], before: &[Vec3], per_atom: &mut PerAtom) {
        for (j, &p) in self.atom.iter().enumerate() {
            let Some(proj) = self.work.get(j).filter(|_| !self.broken[j]) else { continue };
            let p = p as usize;
            let corners = self.map.triangles()[proj.triangle as usize].map(|k| k as usize);
            let weights = params.reaction.weights(&proj.closest.weights);
            let (energy, _) = elastic::connection_force(params.kbs, &x[p], &proj.closest.point, &weights);
            let reaction_point: Vec3 = corners.iter().zip(&weights).map(|(&k, &w)| x[k] * w).sum();
            let w = outer(&(x[p] - reaction_point), &(f[p] - before[j])).map(|c| 0.25 * c);
            for i in [p, corners[0], corners[1], corners[2]] {
                per_atom.add_energy(i, 0.25 * energy);
                per_atom.add_virial(i, &w);
            }
        }
    }

    /// A search that could not settle on a centre whose patch is incomplete here ran out of
    /// ghost atoms, not out of re-centrings: say so, since the remedy is the comm cutoff.
    fn search_fault(&self, e: KernelError) -> CouplingFault {
        match e {
            KernelError::CouplingSearchNotConverged { connection, centre, .. } if !self.patch_complete[centre] => {
                CouplingFault::CentreBeyondGhosts { atom: self.atom[connection] as usize, centre: self.vertex_tag[centre] }
            }
            e => CouplingFault::Kernel(e),
        }
    }

    /// The message for `error->one`: atom IDs from `atom_id` (by local index), and the step.
    pub fn describe(&self, fault: &CouplingFault, atom_id: impl Fn(usize) -> i64, step: i64) -> String {
        describe(fault, &self.atom, atom_id, step)
    }
}

/// The message of `fault` for `error->one`, with the owned atom of each connection in
/// `connection_atom`, atom IDs from `atom_id` (by local index), and the step.
fn describe(fault: &CouplingFault, connection_atom: &[u32], atom_id: impl Fn(usize) -> i64, step: i64) -> String {
    {
        let cutoff = "the ghost atoms of this rank do not reach far enough around it: raise \
                      'comm_modify cutoff' (the cytoskeleton-bilayer distance plus three bilayer \
                      edge lengths and the skin)";
        let of_connection = |j: usize| connection_atom.get(j).map_or(-1, |&i| atom_id(i as usize));
        match fault {
            CouplingFault::NotABilayerVertex { atom, what, tag } => format!(
                "{STYLE}: the {what} of atom {} is atom {tag}, which is no corner of a bilayer \
                 triangle (an angle of the fix's angle type)",
                atom_id(*atom)
            ),
            CouplingFault::NotOnThisRank { atom, what, tag } => format!(
                "{STYLE}: on step {step}, the {what} {tag} of cytoskeleton atom {} is not among this \
                 rank's owned or ghost bilayer atoms; {cutoff}",
                atom_id(*atom)
            ),
            CouplingFault::PerAtomUndefined { atom } => format!(
                "{STYLE}: per-atom energy or virial (compute pe/atom, stress/atom) is undefined: \
                 cytoskeleton atom {} of a connection is also a corner of a bilayer triangle",
                atom_id(*atom)
            ),
            CouplingFault::CentreBeyondGhosts { atom, centre } => format!(
                "{STYLE}: on step {step}, the closest-point search of cytoskeleton atom {} moved to \
                 bilayer atom {centre}, whose surrounding triangles are not all on this rank; {cutoff}",
                atom_id(*atom)
            ),
            CouplingFault::Kernel(KernelError::CouplingDegenerateTriangle { connection, vertices, area, .. }) => format!(
                "{STYLE}: on step {step}, the bilayer triangle of atoms {:?} near cytoskeleton atom {} \
                 has zero area ({area:.3e}); the bilayer has collapsed there",
                vertices.map(&atom_id),
                of_connection(*connection)
            ),
            CouplingFault::Kernel(KernelError::CouplingSearchNotConverged { connection, centre, distance, recentres, .. }) => {
                format!(
                    "{STYLE}: on step {step}, the closest-point search of cytoskeleton atom {} did not \
                     settle after {recentres} moves (now around bilayer atom {}, distance {distance:.4}): \
                     the cytoskeleton jumped too far in one step, the bilayer is folded there, or {cutoff}",
                    of_connection(*connection),
                    atom_id(*centre)
                )
            }
            CouplingFault::Kernel(KernelError::NonFinite { element, .. }) => format!(
                "{STYLE}: on step {step}, the connection of cytoskeleton atom {} has a non-finite \
                 position or velocity",
                of_connection(*element)
            ),
            CouplingFault::Kernel(other) => format!("{STYLE}: step {step}: {other}"),
        }
    }
}

/// The fix's parameters, as the C++ class parses them.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbcCouplingParams {
    pub kbs: f64,
    /// Bond strength σbs, used when `breakable` is non-zero.
    pub sigma_bs: f64,
    pub breakable: i32,
    /// 0: exact gradient; 1: one third to each triangle vertex.
    pub one_third: i32,
    /// Non-zero: damping, friction and random forces at `kbt` (= boltz · T).
    pub thermostat: i32,
    pub kbt: f64,
    pub cbs: f64,
    pub fbs: f64,
    pub seed: u32,
}

impl RbcCouplingParams {
    pub fn coupling(&self) -> Coupling {
        Coupling {
            kbs: self.kbs,
            d0: 0.0,
            sigma_bs: (self.breakable != 0).then_some(self.sigma_bs),
            reaction: if self.one_third != 0 { Reaction::OneThird } else { Reaction::Exact },
        }
    }

    pub fn thermostat(&self, dt: f64) -> Option<Thermostat> {
        (self.thermostat != 0).then_some(Thermostat { cbs: self.cbs, fbs: self.fbs, kbt: self.kbt, dt, seed: self.seed })
    }

    pub fn validate(&self) -> Result<(), KernelError> {
        self.coupling().validate()?;
        self.thermostat(1.0).map_or(Ok(()), |th| th.validate())
    }
}

/// The state one fix instance keeps between calls.
pub struct RbcCouplingSite {
    global: GlobalMesh,
    local: Option<LocalMesh>,
}

/// This rank's atoms and per-atom connection state, as LAMMPS holds them.
#[repr(C)]
pub struct RbcCouplingAtoms {
    /// `atom->x[0]`, `atom->v[0]` (v may be null without the thermostat): nall rows.
    pub x: *const [f64; 3],
    pub v: *const [f64; 3],
    /// `atom->tag`: nall; `atom->mask`: nlocal.
    pub tag: *const i32,
    pub mask: *const i32,
    pub groupbit: i32,
    pub nlocal: i32,
    pub nall: i32,
    /// The `fix property/atom` vectors i_rbc_partner, i_rbc_centre, i_rbc_broken: nlocal each.
    pub partner: *const i32,
    pub centre: *mut i32,
    pub broken: *mut i32,
    pub half_box: f64,
}

/// What a compute reports: this rank's elastic energy and the virial of all its coupling forces.
#[repr(C)]
#[derive(Debug, Default)]
pub struct RbcCouplingOut {
    pub energy: f64,
    pub virial: [f64; 6],
}

/// Creates the fix's state from the bilayer triangles of the whole system (`ntri` rows of atom
/// IDs); null with the reason in `message` when they are no valid triangle list.
///
/// # Safety
/// `tri` must hold `ntri` rows; `message` must hold `capacity` bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_coupling_create(
    tri: *const [i32; 3],
    ntri: i32,
    message: *mut c_char,
    capacity: usize,
) -> *mut RbcCouplingSite {
    match GlobalMesh::new(slice(tri, ntri.max(0) as usize)) {
        Ok(global) => Box::into_raw(Box::new(RbcCouplingSite { global, local: None })),
        Err(e) => {
            write_message(message, capacity, &format!("{STYLE}: {e}"));
            std::ptr::null_mut()
        }
    }
}

/// Frees what [`rbc_coupling_create`] made (null is ignored).
///
/// # Safety
/// `site` must come from [`rbc_coupling_create`] and not be used afterwards.
#[no_mangle]
pub unsafe extern "C" fn rbc_coupling_destroy(site: *mut RbcCouplingSite) {
    if !site.is_null() {
        drop(Box::from_raw(site));
    }
}

/// Checks the parameters; on failure writes why into `message`.
///
/// # Safety
/// `params` must be valid; `message` must hold `capacity` bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_coupling_check_params(params: *const RbcCouplingParams, message: *mut c_char, capacity: usize) -> i32 {
    match (*params).validate() {
        Ok(()) => RBC_OK,
        Err(e) => {
            write_message(message, capacity, &format!("{STYLE}: {e}"));
            RBC_ERROR
        }
    }
}

unsafe fn connection_state<'a>(a: &RbcCouplingAtoms) -> ConnectionState<'a> {
    let n = a.nlocal.max(0) as usize;
    ConnectionState {
        partner: slice(a.partner, n),
        centre: slice_mut(a.centre, n),
        broken: slice_mut(a.broken, n),
    }
}

/// Rebuilds the local triangle images and connections (after LAMMPS rebuilt its neighbour
/// lists, so after atoms moved between ranks or were sorted).
///
/// # Safety
/// `site` from [`rbc_coupling_create`]; the arrays of `atoms` with the sizes stated there.
#[no_mangle]
pub unsafe extern "C" fn rbc_coupling_rebuild(site: *mut RbcCouplingSite, atoms: *const RbcCouplingAtoms, report: *const RbcReport) -> i32 {
    let (site, a, report) = (&mut *site, &*atoms, &*report);
    let (nlocal, nall) = (a.nlocal.max(0) as usize, a.nall.max(0) as usize);
    let in_group: Vec<bool> = slice(a.mask, nlocal).iter().map(|m| m & a.groupbit != 0).collect();
    let local = LocalAtoms { x: vec3s(a.x, nall), tags: slice(a.tag, nall), nlocal, half_box: a.half_box };
    let state = connection_state(a);
    site.local = None;
    match LocalMesh::build(&site.global, &local, &in_group, &state) {
        Ok(mesh) => {
            site.local = Some(mesh);
            RBC_OK
        }
        // No connection list yet, so no connection index to name.
        Err(fault) => report.fail(&describe(&fault, &[], |i| report.atom_id(i), report.step)),
    }
}

/// One compute: adds the coupling forces into `f` (a zeroed buffer of nall rows that the C++
/// class sends back to the owners of ghost atoms), updates the per-atom centres and broken
/// flags, and fills `out`. `dt` and `step` are `update->dt` and `update->ntimestep`;
/// `thermostat` = 0 leaves out the dissipative and random forces (for minimisation).
/// `eatom` and `vatom` (nall rows each, or null) receive the per-atom shares of
/// [`LocalMesh::compute`], owned and ghost atoms, for the C++ class to send back like `f`.
///
/// # Safety
/// As [`rbc_coupling_rebuild`], after a successful rebuild; `f` must hold nall rows; `v` must be
/// valid when the thermostat is on; `eatom`, `vatom` null or nall rows.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rbc_coupling_compute(
    site: *mut RbcCouplingSite,
    atoms: *const RbcCouplingAtoms,
    params: *const RbcCouplingParams,
    thermostat: i32,
    dt: f64,
    f: *mut [f64; 3],
    eatom: *mut f64,
    vatom: *mut [f64; 6],
    out: *mut RbcCouplingOut,
    report: *const RbcReport,
) -> i32 {
    let (site, a, params, report) = (&mut *site, &*atoms, &*params, &*report);
    let Some(local) = site.local.as_mut() else {
        return report.fail(&format!("{STYLE}: compute before the local mesh was built (internal error)"));
    };
    let nall = a.nall.max(0) as usize;
    let mut state = connection_state(a);
    let th = if thermostat != 0 { params.thermostat(dt) } else { None };
    let x = vec3s(a.x, nall);
    let v = if th.is_some() { vec3s(a.v, nall) } else { &[] };
    // Atom IDs are positive ints, bit for bit the u32 ids the noise is keyed on.
    let ids = slice(a.tag as *const u32, nall);
    let step = report.step.max(0) as u64;
    let mut per_atom = PerAtom::new(eatom, vatom, nall);
    match local.compute(&params.coupling(), th.as_ref(), x, v, ids, step, &mut state, vec3s_mut(f, nall), &mut per_atom) {
        Ok((tally, _)) => {
            *out = RbcCouplingOut { energy: tally.energy, virial: tally.virial };
            RBC_OK
        }
        Err(fault) => report.fail(&local.describe(&fault, |i| report.atom_id(i), report.step)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron: 6 vertices (IDs 1..=6), 8 outward triangles.
    fn octahedron() -> (Vec<Vec3>, Vec<[i32; 3]>) {
        let x = vec![
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, -1.0),
        ];
        let tris = vec![[1, 3, 5], [3, 2, 5], [2, 4, 5], [4, 1, 5], [3, 1, 6], [2, 3, 6], [4, 2, 6], [1, 4, 6]];
        (x, tris)
    }

    #[test]
    fn global_mesh_refuses_bad_triangles() {
        assert!(GlobalMesh::new(&[[1, 2, 3], [3, 2, 4]]).is_ok());
        assert!(GlobalMesh::new(&[[1, 2, 2]]).unwrap_err().contains("three different"));
        assert!(GlobalMesh::new(&[[0, 2, 3]]).is_err());
        assert!(GlobalMesh::new(&[[1, 2, 3], [2, 3, 1]]).unwrap_err().contains("given twice"));
    }

    /// All atoms here: every patch complete, connections resolved, the force that of the
    /// kernel's own elastic spring to the nearest face.
    #[test]
    fn complete_mesh_gives_the_kernel_forces() {
        let (mut x, tris) = octahedron();
        let global = GlobalMesh::new(&tris).unwrap();
        // Cytoskeleton atom 7 just outside face (1, 3, 5), partner 1.
        x.push(Vec3::new(0.5, 0.5, 0.5) * 1.1);
        let tags: Vec<i32> = (1..=7).collect();
        let atoms = LocalAtoms { x: &x, tags: &tags, nlocal: 7, half_box: f64::INFINITY };
        let mut partner = vec![0; 7];
        partner[6] = 1;
        let (mut centre, mut broken) = (vec![0; 7], vec![0; 7]);
        let in_group = vec![true; 7];
        let mut state = ConnectionState { partner: &partner, centre: &mut centre, broken: &mut broken };
        let mut mesh = LocalMesh::build(&global, &atoms, &in_group, &state).unwrap();
        assert_eq!(mesh.len(), 1);
        assert!(mesh.patch_complete.iter().all(|&c| c));
        let params = Coupling { kbs: 2.0, d0: 0.0, sigma_bs: None, reaction: Reaction::Exact };
        let mut f = vec![Vec3::zeros(); 7];
        let ids: Vec<u32> = (1..=7).collect();
        let (tally, broke) = mesh.compute(&params, None, &x, &[], &ids, 0, &mut state, &mut f, &mut PerAtom::none()).unwrap();
        assert_eq!(broke, 0);
        // The face plane x + y + z = 1 is at distance (1.65 - 1)/√3 from the atom.
        let d = 0.65 / 3f64.sqrt();
        assert!((tally.energy - 0.5 * 2.0 * d * d).abs() < 1e-14);
        let n = Vec3::new(1.0, 1.0, 1.0).normalize();
        assert!((f[6] + n * 2.0 * d).amax() < 1e-14);
        assert!(f.iter().sum::<Vec3>().amax() < 1e-14, "momentum");
        assert_eq!(state.centre[6], 1, "the centre stays at the partner");
    }

    /// Atom 6 (the bottom vertex) missing: the triangles around it are not here, so the patches
    /// of its neighbours are incomplete and a search that ends around one of them is refused.
    #[test]
    fn incomplete_patches_are_refused() {
        let (mut x, tris) = octahedron();
        let global = GlobalMesh::new(&tris).unwrap();
        x[5] = Vec3::new(0.7, 0.0, -0.8);
        x.push(Vec3::new(0.5, 0.5, 0.5) * 1.1);
        let tags = vec![1, 2, 3, 4, 5, 99, 7];
        let atoms = LocalAtoms { x: &x, tags: &tags, nlocal: 7, half_box: f64::INFINITY };
        let mut partner = vec![0; 7];
        partner[6] = 1;
        let (mut centre, mut broken) = (vec![0; 7], vec![0; 7]);
        let in_group = vec![true; 7];
        let mut state = ConnectionState { partner: &partner, centre: &mut centre, broken: &mut broken };
        let mut mesh = LocalMesh::build(&global, &atoms, &in_group, &state).unwrap();
        assert!(mesh.patch_complete.iter().all(|&c| !c));
        let params = Coupling { kbs: 2.0, d0: 0.0, sigma_bs: None, reaction: Reaction::Exact };
        let mut f = vec![Vec3::zeros(); 7];
        let ids: Vec<u32> = (1..=7).collect();
        let fault = mesh.compute(&params, None, &x, &[], &ids, 3, &mut state, &mut f, &mut PerAtom::none()).unwrap_err();
        assert!(matches!(fault, CouplingFault::CentreBeyondGhosts { atom: 6, .. }), "{fault:?}");
        assert!(mesh.describe(&fault, |i| i as i64 + 1, 3).contains("comm_modify cutoff"));

        partner[6] = 6;
        let state = ConnectionState { partner: &partner, centre: &mut centre, broken: &mut broken };
        let fault = LocalMesh::build(&global, &atoms, &in_group, &state).err().unwrap();
        assert_eq!(fault, CouplingFault::NotOnThisRank { atom: 6, what: "partner", tag: 6 });
        partner[6] = 42;
        let state = ConnectionState { partner: &partner, centre: &mut centre, broken: &mut broken };
        assert!(matches!(LocalMesh::build(&global, &atoms, &in_group, &state), Err(CouplingFault::NotABilayerVertex { .. })));
    }

    /// Two images of the mesh (a periodic copy shifted by a box length): each triangle is
    /// instantiated once per image, never with corners from both.
    #[test]
    fn periodic_images_make_separate_triangles() {
        let (x0, tris) = octahedron();
        let global = GlobalMesh::new(&tris).unwrap();
        let shift = Vec3::new(10.0, 0.0, 0.0);
        let x: Vec<Vec3> = x0.iter().copied().chain(x0.iter().map(|p| p + shift)).collect();
        let tags: Vec<i32> = (1..=6).chain(1..=6).collect();
        let atoms = LocalAtoms { x: &x, tags: &tags, nlocal: 6, half_box: 5.0 };
        let none = vec![0; 6];
        let (mut centre, mut broken) = (vec![0; 6], vec![0; 6]);
        let in_group = vec![true; 6];
        let state = ConnectionState { partner: &none, centre: &mut centre, broken: &mut broken };
        let mesh = LocalMesh::build(&global, &atoms, &in_group, &state).unwrap();
        assert_eq!(mesh.map.triangles().len(), 16);
        for tri in mesh.map.triangles() {
            let sides = tri.map(|k| k >= 6);
            assert!(sides.iter().all(|&s| s == sides[0]), "{tri:?} mixes images");
        }
    }

    #[test]
    fn parameters_are_checked() {
        let ok = RbcCouplingParams { kbs: 1.0, sigma_bs: 0.5, breakable: 1, one_third: 0, thermostat: 1, kbt: 1.0, cbs: 1.0, fbs: 1.0, seed: 1 };
        assert!(ok.validate().is_ok());
        assert!(RbcCouplingParams { kbs: 0.0, ..ok }.validate().is_err());
        assert!(RbcCouplingParams { sigma_bs: -1.0, ..ok }.validate().is_err());
        assert!(RbcCouplingParams { sigma_bs: -1.0, breakable: 0, ..ok }.validate().is_ok());
        assert!(RbcCouplingParams { cbs: -1.0, ..ok }.validate().is_err());
        assert!(RbcCouplingParams { cbs: -1.0, thermostat: 0, ..ok }.validate().is_ok());
    }
}
