//! Bilayer–cytoskeleton coupling (eqs. S10–S15): one connection per cytoskeleton vertex, tying
//! it to the closest point `q` of the bilayer surface.
//!
//! - [`elastic`]: the spring `U = kbs d² / 2`, `d = |p − q|` (d0 = 0), its exact gradient or the
//!   paper's one-third reaction, and bond breaking at `kbs d > σbs`.
//! - [`dissipative`]: normal damping `cbs`, tangential friction `fbs` and the random force of
//!   S14 on the velocity of `p` relative to the bilayer at `q`.
//! - [`accumulate`]: both, from one search per connection: the default for a dynamics step.
//!
//! All find `q` the same way ([`project_all`], or [`project`] for one connection): among the
//! candidate bilayer triangles of the connection's *search centre*, a bilayer vertex (the
//! triangles around it and around its 1-ring neighbours, [`CouplingMap`]). The centre starts at
//! the partner vertex and is per-connection state owned by the caller: when the triangle holding
//! `q` reaches the rim of the searched patch, the centre moves to its vertex nearest to `q` and
//! the search repeats, so a cytoskeleton vertex can slip over the bilayer without limit. Candidates whose
//! bounding sphere is farther than the best so far are skipped, which never changes the answer.
//! `q` is expressed by barycentric weights on the triangle holding it, and every force on `q` is
//! handed to that triangle's vertices with the weights of [`Reaction`].

pub mod dissipative;
pub mod elastic;

use super::{KernelError, Tally};
use crate::geom::{area_vector2, closest_point_on_triangle, ClosestPoint, Vec3};
use crate::mesh::Topology;
use dissipative::Thermostat;
use elastic::ElasticOutcome;

const TERM: &str = "coupling";

/// The most times one search may move its centre in one call. A move goes one or two edges
/// towards `q`, so this follows a cytoskeleton vertex that jumped some twenty edges in one
/// call; steady slip needs about one move per edge.
pub const MAX_RECENTRES: usize = 16;

/// Relative safety margin of the culling bound: a candidate is skipped only when its bounding
/// sphere is farther than the best distance by half this fraction of `radius + best`. That is far
/// more than the round-off of the distances compared (a few ε of the coordinates, even for
/// coordinates a million edge lengths from the origin), so a skipped candidate could not have
/// won even by round-off and culling never changes the answer; and it is far too small to cost
/// a measurable number of culls.
const CULL_MARGIN: f64 = 1e-6;

/// How a force acting at the projection point `q` is shared by the triangle's vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reaction {
    /// By the barycentric weights of `q`: the exact gradient of the coupling energy; conserves
    /// momentum and angular momentum.
    #[default]
    Exact,
    /// One third each, as the paper prints it: conserves momentum but not angular momentum,
    /// and is not the gradient of any energy.
    OneThird,
}

impl Reaction {
    /// The weights that hand a force at `q` (barycentric weights `barycentric`) to the vertices.
    #[inline]
    pub fn weights(self, barycentric: &[f64; 3]) -> [f64; 3] {
        match self {
            Reaction::Exact => *barycentric,
            Reaction::OneThird => [1.0 / 3.0; 3],
        }
    }
}

/// The elastic connection (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    /// Spring constant kbs; must be > 0.
    pub kbs: f64,
    /// Rest distance d0; must be 0 (see [`Coupling::validate`]).
    pub d0: f64,
    /// Bond strength σbs: a connection whose elastic force `kbs d` exceeds it breaks for good.
    /// `None`: unbreakable.
    pub sigma_bs: Option<f64>,
    /// How the reaction (elastic and dissipative alike) reaches the bilayer vertices.
    pub reaction: Reaction,
}

impl Coupling {
    /// Checks the parameters. `d0 ≠ 0` is refused: `d` is an unsigned distance, so a spring
    /// with rest length d0 > 0 would push `p` away from the surface along `(p − q)/d`, a
    /// direction that does not exist at `d = 0`, where every connection starts.
    pub fn validate(&self) -> Result<(), KernelError> {
        if !(self.kbs.is_finite() && self.kbs > 0.0) {
            return Err(invalid("kbs", self.kbs, "the spring constant must be finite and > 0"));
        }
        if self.d0 != 0.0 {
            return Err(invalid(
                "d0",
                self.d0,
                "only d0 = 0 is implemented (as in the paper): the distance to the bilayer is \
                 unsigned, so a rest length d0 > 0 has no direction at d = 0, where every \
                 connection starts",
            ));
        }
        if let Some(s) = self.sigma_bs {
            if !(s.is_finite() && s > 0.0) {
                return Err(invalid("sigma_bs", s, "the bond strength must be finite and > 0 (None for unbreakable)"));
            }
        }
        Ok(())
    }
}

pub(crate) fn invalid(name: &str, value: f64, requirement: &str) -> KernelError {
    KernelError::BadParameter { term: TERM, problem: format!("{name} = {value}: {requirement}") }
}

fn invalid_input(message: String) -> KernelError {
    KernelError::InvalidInput { term: TERM, message }
}

/// One candidate triangle of a search patch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Candidate {
    /// Index into [`CouplingMap::triangles`].
    pub triangle: u32,
    /// Every triangle sharing a vertex with this one is in the patch too. Only then is a
    /// closest point on it known to beat the whole surface around it: on a faceted surface any
    /// face holding the foot of the perpendicular from `p` is a local minimum of the distance,
    /// so a win on a triangle at the rim may be beaten just beyond it.
    pub interior: bool,
}

/// The connections, the bilayer's vertices and triangles, and the search patch of every
/// bilayer vertex, precomputed once.
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingMap {
    /// `[cytoskeleton particle, partner bilayer vertex]` per connection.
    connections: Vec<[u32; 2]>,
    /// Particle index of each bilayer vertex.
    vertices: Vec<u32>,
    /// Bilayer triangles as vertex indices (into `vertices`).
    corners: Vec<[u32; 3]>,
    /// The same triangles as particle indices, for gathering.
    triangles: Vec<[u32; 3]>,
    /// Patch of centre `k`: `candidates[offsets[k]..offsets[k + 1]]`.
    offsets: Vec<u32>,
    /// Global ids of each triangle's corners: an exact tie between candidates (a cytoskeleton
    /// vertex on a bilayer vertex is as close to all its triangles) goes to the smallest, so
    /// every back end and rank layout picks the same triangle whatever its patch order.
    tie_keys: Vec<[u32; 3]>,
    candidates: Vec<Candidate>,
    min_len: usize,
}

impl CouplingMap {
    /// The `Nv` connections of one cell whose bilayer and cytoskeleton both use the mesh
    /// (`triangles`, `topo`): bilayer vertex `j` is particle `bilayer_base + j`, cytoskeleton
    /// vertex `j` is particle `cyto_base + j`, and connection `j` joins them. The patch of
    /// vertex `k` is the triangles around it (listed first: they hold `q` while the cytoskeleton
    /// vertex is near its centre, so the culling bound is tight early) and then those around each
    /// of its 1-ring neighbours.
    pub fn for_cell(
        triangles: &[[u32; 3]],
        topo: &Topology,
        bilayer_base: u32,
        cyto_base: u32,
    ) -> Result<CouplingMap, KernelError> {
        let nv = topo.vertex_offsets.len().saturating_sub(1);
        if let Some(t) = triangles.iter().position(|tri| tri.iter().any(|&v| v as usize >= nv)) {
            return Err(invalid_input(format!(
                "triangle {t} {:?} refers to a vertex beyond the topology's {nv}",
                triangles[t]
            )));
        }
        if topo.vertex_triangles.iter().any(|&t| t as usize >= triangles.len()) {
            return Err(invalid_input(format!(
                "the topology refers to triangles beyond the {} given; build both from the same mesh",
                triangles.len()
            )));
        }
        let shift = |base: u32, v: u32| {
            base.checked_add(v).ok_or_else(|| invalid_input(format!("particle index {base} + {v} overflows u32")))
        };
        let connections = (0..nv as u32)
            .map(|j| Ok([shift(cyto_base, j)?, j]))
            .collect::<Result<Vec<_>, KernelError>>()?;
        let vertices = (0..nv as u32).map(|k| shift(bilayer_base, k)).collect::<Result<Vec<_>, KernelError>>()?;

        let mut offsets = Vec::with_capacity(nv + 1);
        offsets.push(0u32);
        let mut candidates = Vec::new();
        let (mut ring, mut patch) = (Vec::new(), Vec::new());
        for k in 0..nv {
            let fan = topo.triangles_of(k);
            ring.clear();
            ring.extend(fan.iter().flat_map(|&t| triangles[t as usize]));
            ring.sort_unstable();
            ring.dedup();
            patch.clear();
            patch.extend(ring.iter().flat_map(|&v| topo.triangles_of(v as usize).iter().copied()));
            patch.sort_unstable();
            patch.dedup();
            let in_patch = |t: u32| patch.binary_search(&t).is_ok();
            let fan_first = fan.iter().copied().chain(patch.iter().copied().filter(|t| !fan.contains(t)));
            for t in fan_first {
                let interior =
                    triangles[t as usize].iter().all(|&v| topo.triangles_of(v as usize).iter().all(|&s| in_patch(s)));
                candidates.push(Candidate { triangle: t, interior });
            }
            offsets.push(candidates.len() as u32);
        }
        CouplingMap::from_parts(connections, vertices, triangles.to_vec(), offsets, candidates)
    }

    /// A map from explicit parts: `connections[j] = [cytoskeleton particle, partner bilayer
    /// vertex]`, the particle index of each bilayer vertex (`vertices`), the bilayer `triangles`
    /// as vertex indices (into `vertices`), and the search patch of each vertex `k` as
    /// `candidates[offsets[k]..offsets[k + 1]]` (at least one each).
    ///
    /// Re-centring moves a search to a vertex of a winning triangle that is not interior, so
    /// every vertex's patch should hold that vertex's own triangles as interior candidates (as
    /// [`CouplingMap::for_cell`]'s patches do); otherwise the search may not converge, which is
    /// an error.
    pub fn from_parts(
        connections: Vec<[u32; 2]>,
        vertices: Vec<u32>,
        triangles: Vec<[u32; 3]>,
        offsets: Vec<u32>,
        candidates: Vec<Candidate>,
    ) -> Result<CouplingMap, KernelError> {
        let nv = vertices.len();
        if offsets.len() != nv + 1 || offsets[0] != 0 {
            return Err(invalid_input(format!(
                "{} offsets for {nv} bilayer vertices; need one more than vertices, starting at 0",
                offsets.len(),
            )));
        }
        if let Some(k) = offsets.windows(2).position(|w| w[1] <= w[0]) {
            return Err(invalid_input(format!("bilayer vertex {k} has no candidate triangles (offsets not increasing)")));
        }
        if offsets[nv] as usize != candidates.len() {
            return Err(invalid_input(format!(
                "the offsets end at {} but there are {} candidates",
                offsets[nv],
                candidates.len()
            )));
        }
        if let Some(c) = candidates.iter().find(|c| c.triangle as usize >= triangles.len()) {
            return Err(invalid_input(format!(
                "candidate triangle {} is beyond the {} triangles",
                c.triangle,
                triangles.len()
            )));
        }
        if let Some(t) = triangles.iter().position(|tri| tri.iter().any(|&k| k as usize >= nv)) {
            return Err(invalid_input(format!("triangle {t} {:?} refers to a vertex beyond the {nv} given", triangles[t])));
        }
        if let Some(j) = connections.iter().position(|c| c[1] as usize >= nv) {
            return Err(invalid_input(format!(
                "connection {j}'s partner vertex {} is beyond the {nv} bilayer vertices",
                connections[j][1]
            )));
        }
        let particles: Vec<[u32; 3]> = triangles.iter().map(|tri| tri.map(|k| vertices[k as usize])).collect();
        let max_index = connections.iter().map(|c| c[0]).chain(vertices.iter().copied()).max();
        let min_len = max_index.map_or(0, |m| m as usize + 1);
        let tie_keys = particles.clone();
        Ok(CouplingMap { connections, vertices, corners: triangles, triangles: particles, offsets, candidates, min_len, tie_keys })
    }

    /// Replaces the tie-break keys (by default the triangles' particle indices, which are global
    /// ids only where particles are indexed by id): one global id triple per triangle, corners
    /// in the triangle's own order.
    pub fn with_tie_keys(mut self, keys: Vec<[u32; 3]>) -> Result<CouplingMap, KernelError> {
        if keys.len() != self.corners.len() {
            return Err(invalid_input(format!("{} tie keys for {} triangles", keys.len(), self.corners.len())));
        }
        self.tie_keys = keys;
        Ok(self)
    }

    /// Number of connections.
    pub fn len(&self) -> usize {
        self.connections.len()
    }

    pub fn is_empty(&self) -> bool {
        self.connections.is_empty()
    }

    /// `[cytoskeleton particle, partner bilayer vertex]` of each connection.
    pub fn connections(&self) -> &[[u32; 2]] {
        &self.connections
    }

    /// Particle index of each bilayer vertex.
    pub fn vertices(&self) -> &[u32] {
        &self.vertices
    }

    /// The bilayer triangles, as particle indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The bilayer triangles, as bilayer vertex indices.
    pub fn corners(&self) -> &[[u32; 3]] {
        &self.corners
    }

    /// The candidate triangles searched around centre `k` (a bilayer vertex).
    pub fn patch(&self, k: usize) -> &[Candidate] {
        &self.candidates[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }

    /// The search centres every connection starts with: its partner vertex.
    pub fn initial_centres(&self) -> Vec<u32> {
        self.connections.iter().map(|c| c[1]).collect()
    }

    /// The number of particles the position, velocity, id and force arrays must at least hold.
    pub fn min_len(&self) -> usize {
        self.min_len
    }

    /// Checks an array the drivers index by particle.
    fn check_len(&self, what: &str, len: usize) -> Result<(), KernelError> {
        if len < self.min_len {
            return Err(invalid_input(format!(
                "the {what} array has {len} entries, but the connections refer to particle {}",
                self.min_len - 1
            )));
        }
        Ok(())
    }

    /// Checks the caller-owned per-connection state: broken flags and search centres.
    fn check_state(&self, broken: usize, centres: &[u32]) -> Result<(), KernelError> {
        if broken != self.len() {
            return Err(invalid_input(format!("{broken} broken flags for {} connections", self.len())));
        }
        if centres.len() != self.len() {
            return Err(invalid_input(format!("{} search centres for {} connections", centres.len(), self.len())));
        }
        self.check_centre(centres.iter().position(|&k| k as usize >= self.vertices.len()).map(|j| (j, centres[j])))
    }

    fn check_centre(&self, bad: Option<(usize, u32)>) -> Result<(), KernelError> {
        match bad {
            Some((j, k)) => Err(invalid_input(format!(
                "connection {j}'s search centre {k} is beyond the {} bilayer vertices",
                self.vertices.len()
            ))),
            None => Ok(()),
        }
    }
}

/// Where a connection meets the bilayer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Index into [`CouplingMap::triangles`] of the triangle holding `q`.
    pub triangle: u32,
    /// `q`, its barycentric weights on that triangle and the feature it lies on.
    pub closest: ClosestPoint,
}

/// A sphere holding one bilayer triangle: around its centroid, through its farthest vertex.
/// `|p − centre| − radius` is a lower bound of the distance from `p` to the triangle.
#[derive(Debug, Clone, Copy)]
struct Bound {
    centre: Vec3,
    radius: f64,
}

impl Bound {
    #[inline]
    fn of(a: &Vec3, b: &Vec3, c: &Vec3) -> Bound {
        let centre = (a + b + c) / 3.0;
        let r2 = (a - centre).norm_squared().max((b - centre).norm_squared()).max((c - centre).norm_squared());
        Bound { centre, radius: r2.sqrt() }
    }

    /// Whether the triangle is certainly farther from `p` than `reach` (a NaN bound, from a
    /// non-finite vertex, is never culled, so the search meets and reports it).
    #[inline]
    fn beyond(&self, p: &Vec3, reach: f64) -> bool {
        let s = self.radius + reach;
        (p - self.centre).norm_squared() > s * s * (1.0 + CULL_MARGIN)
    }
}

/// The drivers' scratch, kept by the caller between steps so that a step allocates nothing:
/// a bounding sphere per bilayer triangle (the culling bound) and the projection of each
/// connection, found once per step and shared by the elastic and the dissipative forces.
#[derive(Debug, Clone, Default)]
pub struct Projections {
    bounds: Vec<Bound>,
    found: Vec<Option<Projection>>,
}

impl Projections {
    pub fn new() -> Projections {
        Projections::default()
    }

    /// The projection of connection `j` found by the last [`project_all`]; `None` for a
    /// connection that was broken then, or beyond those searched.
    pub fn get(&self, j: usize) -> Option<&Projection> {
        self.found.get(j).and_then(Option::as_ref)
    }
}

/// The closest point `q` of the bilayer to the cytoskeleton vertex of connection `j`, searched
/// from `centre` (its search centre, moved when `q` is on a triangle at the rim). This is the
/// plain search without culling, the reference that the drivers' culled [`project_all`]
/// reproduces exactly. Errors: a non-finite position, a zero-area candidate, or re-centring
/// that does not converge in [`MAX_RECENTRES`] moves.
pub fn project(map: &CouplingMap, x: &[Vec3], j: usize, centre: &mut u32) -> Result<Projection, KernelError> {
    map.check_len("position", x.len())?;
    if j >= map.len() {
        return Err(invalid_input(format!("connection {j} does not exist ({} connections)", map.len())));
    }
    map.check_centre(((*centre as usize) >= map.vertices.len()).then_some((j, *centre)))?;
    search(map, x, j, centre, |_, _, _| false)
}

/// The projections of all intact connections into `work`, one culled search each, moving the
/// search centres (one per connection, owned by the caller and kept across calls) as needed.
/// Broken connections are not searched: their cytoskeleton vertices may be anywhere.
pub fn project_all(
    map: &CouplingMap,
    x: &[Vec3],
    broken: &[bool],
    centres: &mut [u32],
    work: &mut Projections,
) -> Result<(), KernelError> {
    map.check_len("position", x.len())?;
    map.check_state(broken.len(), centres)?;
    work.bounds.clear();
    work.bounds.extend(map.triangles.iter().map(|tri| {
        let [a, b, c] = tri.map(|v| &x[v as usize]);
        Bound::of(a, b, c)
    }));
    work.found.clear();
    work.found.resize(map.len(), None);
    let bounds = &work.bounds;
    for (j, found) in work.found.iter_mut().enumerate() {
        if !broken[j] {
            *found = Some(search(map, x, j, &mut centres[j], |p, t, reach| bounds[t as usize].beyond(p, reach))?);
        }
    }
    Ok(())
}

/// What one combined call did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CouplingOutcome {
    /// The elastic energy and virial, and the connections that broke in this call.
    pub elastic: ElasticOutcome,
    /// The virial of the dissipative and random forces (zero energy).
    pub dissipative: Tally,
}

/// One dynamics step of the coupling: the elastic forces (with bond breaking) and the
/// dissipative and random forces of all intact connections, added to `f`, from one search per
/// connection. The forces are bitwise those of [`elastic::accumulate`] followed by
/// [`dissipative::accumulate`], at the cost of one search instead of two. `broken` and `centres`
/// are the caller's per-connection state; `work` is scratch reused across calls. A search error
/// leaves `f` and `broken` unchanged; a non-finite velocity is found after the elastic forces
/// and the dissipative forces of the connections before it were added.
#[allow(clippy::too_many_arguments)]
pub fn accumulate(
    params: &Coupling,
    th: &Thermostat,
    map: &CouplingMap,
    x: &[Vec3],
    v: &[Vec3],
    ids: &[u32],
    step: u64,
    broken: &mut [bool],
    centres: &mut [u32],
    work: &mut Projections,
    f: &mut [Vec3],
) -> Result<CouplingOutcome, KernelError> {
    params.validate()?;
    th.validate()?;
    dissipative::check_arrays(map, v, ids, f)?;
    project_all(map, x, broken, centres, work)?;
    let elastic = elastic::accumulate_projected(params, map, x, work, broken, f);
    let dissipative = dissipative::accumulate_projected(params, th, map, x, v, ids, step, work, broken, f)?;
    Ok(CouplingOutcome { elastic, dissipative })
}

/// The search of connection `j` from `centre`, re-centring until `q` is on an interior
/// candidate.
/// `skip(p, triangle, reach)` may cull a candidate certainly farther than `reach` from `p`.
#[inline]
fn search(
    map: &CouplingMap,
    x: &[Vec3],
    j: usize,
    centre: &mut u32,
    skip: impl Fn(&Vec3, u32, f64) -> bool,
) -> Result<Projection, KernelError> {
    let cyto = map.connections[j][0];
    let p = x[cyto as usize];
    if !is_finite(&p) {
        return Err(KernelError::NonFinite { term: TERM, element: j });
    }
    let mut distance = f64::NAN;
    for _ in 0..=MAX_RECENTRES {
        let (cand, closest, reach) = best_in_patch(map, x, j, &p, *centre as usize, &skip)?;
        if cand.interior {
            return Ok(Projection { triangle: cand.triangle, closest });
        }
        // The winner's vertex nearest to q (the first on a tie). It is not the old centre, whose
        // own triangles are interior; and the winner is one of its own triangles, interior in
        // its patch, so the next search finds a point at most as far and a repeat win converges.
        let tri = map.triangles[cand.triangle as usize];
        let gap = |k: usize| (x[tri[k] as usize] - closest.point).norm_squared();
        let nearest = (1..3).fold(0, |best, k| if gap(k) < gap(best) { k } else { best });
        *centre = map.corners[cand.triangle as usize][nearest];
        distance = reach;
    }
    Err(KernelError::CouplingSearchNotConverged {
        connection: j,
        cytoskeleton: cyto as usize,
        centre: map.vertices[*centre as usize] as usize,
        distance,
        recentres: MAX_RECENTRES,
    })
}

/// The nearest candidate of the patch of `centre` to `p` (the smallest tie key on an exact tie),
/// its closest point and distance. Candidates that `skip` culls against the best so far are not
/// evaluated; culling only skips candidates that could not have won, so the answer is the same.
#[inline]
fn best_in_patch(
    map: &CouplingMap,
    x: &[Vec3],
    j: usize,
    p: &Vec3,
    centre: usize,
    skip: &impl Fn(&Vec3, u32, f64) -> bool,
) -> Result<(Candidate, ClosestPoint, f64), KernelError> {
    let patch = map.patch(centre);
    let closest = |t: u32| {
        let [a, b, c] = map.triangles[t as usize];
        closest_point_on_triangle(p, &x[a as usize], &x[b as usize], &x[c as usize])
            .ok_or_else(|| candidate_error(map, x, j, t))
    };
    let mut best = 0;
    let mut best_cp = closest(patch[0].triangle)?;
    let mut best_dist2 = (p - best_cp.point).norm_squared();
    let mut reach = best_dist2.sqrt();
    for (i, cand) in patch.iter().enumerate().skip(1) {
        if skip(p, cand.triangle, reach) {
            continue;
        }
        let cp = closest(cand.triangle)?;
        let dist2 = (p - cp.point).norm_squared();
        let wins_tie = || map.tie_keys[cand.triangle as usize] < map.tie_keys[patch[best].triangle as usize];
        if dist2 < best_dist2 || (dist2 == best_dist2 && wins_tie()) {
            (best, best_cp, best_dist2, reach) = (i, cp, dist2, dist2.sqrt());
        }
    }
    Ok((patch[best], best_cp, reach))
}

/// Why candidate `triangle` of connection `j` has no closest point: a non-finite vertex, or
/// zero area.
#[cold]
fn candidate_error(map: &CouplingMap, x: &[Vec3], j: usize, triangle: u32) -> KernelError {
    let tri = map.triangles[triangle as usize];
    let [a, b, c] = tri.map(|v| x[v as usize]);
    if [a, b, c].iter().all(is_finite) {
        KernelError::CouplingDegenerateTriangle {
            connection: j,
            triangle: triangle as usize,
            vertices: tri.map(|v| v as usize),
            area: 0.5 * area_vector2(&a, &b, &c).norm(),
        }
    } else {
        KernelError::NonFinite { term: TERM, element: j }
    }
}

/// The four particles of connection `j` at projection `proj`: `[p, a, b, c]`.
#[inline]
fn element_indices(map: &CouplingMap, j: usize, proj: &Projection) -> [u32; 4] {
    let [a, b, c] = map.triangles[proj.triangle as usize];
    [map.connections[j][0], a, b, c]
}

#[inline]
fn is_finite(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}
