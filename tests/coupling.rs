//! Bilayer–cytoskeleton coupling (S10–S15): the closest point on a triangle (against an
//! independent reference implementation), the search (culling never changes it, re-centring
//! follows a cytoskeleton vertex across the bilayer and keeps the exact distance), the elastic
//! forces as the exact gradient (and what the paper's one-third rule does instead), momentum and
//! angular momentum, bond breaking, the dissipative and random forces (their covariance and
//! equipartition), call-order independence, the combined one-search driver (bitwise the separate
//! ones), and the error cases.
mod common;

use rand::{rngs::StdRng, Rng, SeedableRng};
use rbc::geom::{closest_point_on_triangle, ClosestPoint, TriangleFeature};
use rbc::kernels::coupling::dissipative::{self, Thermostat};
use rbc::kernels::coupling::{self, elastic, Candidate, Coupling, CouplingMap, Projections, Reaction};
use rbc::kernels::rng::{pair_normals, Stream};
use rbc::kernels::KernelError;
use rbc::mesh::Topology;
use rbc::Vec3;

const KBS: f64 = 50.0;

fn params(reaction: Reaction) -> Coupling {
    Coupling { kbs: KBS, d0: 0.0, sigma_bs: None, reaction }
}

const THERMOSTAT: Thermostat = Thermostat { cbs: 2.0, fbs: 0.7, kbt: 0.3, dt: 0.01, seed: 1234 };

// ---------------------------------------------------------------------------------------------
// Closest point on a triangle
// ---------------------------------------------------------------------------------------------

fn random_vec(rng: &mut StdRng, half_width: f64) -> Vec3 {
    Vec3::new(
        rng.gen_range(-half_width..half_width),
        rng.gen_range(-half_width..half_width),
        rng.gen_range(-half_width..half_width),
    )
}

/// Checks `cp` against an independent characterisation of the projection onto a convex set:
/// `q` lies in the triangle (weights ≥ 0 summing to 1, `q = Σ w_k x_k`) and
/// `(p − q)·(y − q) ≤ 0` for every point `y` of the triangle, which, being linear in `y`,
/// needs checking only at the three vertices. These two conditions determine `q` uniquely.
fn assert_is_projection(p: &Vec3, x: &[Vec3; 3], cp: &ClosestPoint) {
    let scale = x.iter().map(|v| (v - p).norm()).fold(0.0, f64::max);
    let w = cp.weights;
    assert!(w.iter().all(|&wk| (0.0..=1.0).contains(&wk)), "weights {w:?}");
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14, "weights {w:?}");
    let q = x[0] * w[0] + x[1] * w[1] + x[2] * w[2];
    assert!((q - cp.point).norm() <= 1e-13 * scale, "point {:?} vs weights' {q:?}", cp.point);
    for y in x {
        let s = (p - cp.point).dot(&(y - cp.point));
        assert!(s <= 1e-12 * scale * scale, "(p - q)·(y - q) = {s:e} > 0: not the closest point");
    }
    match cp.feature {
        TriangleFeature::Face => assert!(w.iter().all(|&wk| wk >= 0.0)),
        TriangleFeature::Edge(k) => {
            let k = k as usize;
            assert!(w[(k + 2) % 3] == 0.0 && w[k] > 0.0 && w[(k + 1) % 3] > 0.0, "edge {k}: {w:?}");
        }
        TriangleFeature::Vertex(k) => assert_eq!(w[k as usize], 1.0, "vertex {k}: {w:?}"),
    }
}

/// Minimum distance from `p` to the triangle over a barycentric grid with `n` intervals.
fn sampled_distance(p: &Vec3, x: &[Vec3; 3], n: usize) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..=n {
        for j in 0..=n - i {
            let (v, w) = (i as f64 / n as f64, j as f64 / n as f64);
            let y = x[0] * (1.0 - v - w) + x[1] * v + x[2] * w;
            best = best.min((p - y).norm());
        }
    }
    best
}

#[test]
fn closest_point_matches_brute_force_in_all_seven_regions() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut hits = std::collections::HashMap::new();
    let n = 80;
    for _ in 0..3000 {
        let x = loop {
            let x = [random_vec(&mut rng, 1.0), random_vec(&mut rng, 1.0), random_vec(&mut rng, 1.0)];
            if rbc::geom::triangle_area(&x[0], &x[1], &x[2]) > 0.05 {
                break x;
            }
        };
        let centroid = (x[0] + x[1] + x[2]) / 3.0;
        let p = centroid + random_vec(&mut rng, 2.0);
        let cp = closest_point_on_triangle(&p, &x[0], &x[1], &x[2]).expect("non-degenerate triangle");
        assert_is_projection(&p, &x, &cp);
        // Dense sampling: no sample is closer, and the best sample is within the grid's reach
        // (the distance is 1-Lipschitz and every point of the triangle is within
        // longest edge / n of a grid point).
        let d = (p - cp.point).norm();
        let sampled = sampled_distance(&p, &x, n);
        let longest = (0..3).map(|k| (x[(k + 1) % 3] - x[k]).norm()).fold(0.0, f64::max);
        assert!(d <= sampled + 1e-12, "a sample is closer: {sampled} < {d}");
        assert!(sampled - d <= longest / n as f64, "sampled {sampled}, claimed {d}");
        *hits.entry(cp.feature).or_insert(0) += 1;
    }
    let regions = [
        TriangleFeature::Face,
        TriangleFeature::Edge(0),
        TriangleFeature::Edge(1),
        TriangleFeature::Edge(2),
        TriangleFeature::Vertex(0),
        TriangleFeature::Vertex(1),
        TriangleFeature::Vertex(2),
    ];
    for r in regions {
        assert!(hits.get(&r).copied().unwrap_or(0) >= 50, "region {r:?} hit only {:?} times", hits.get(&r));
    }
}

#[test]
fn closest_point_on_exact_features_and_far_away() {
    let x = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
    // On the triangle: its own point, with weights that reproduce it.
    for p in [x[0], x[1], x[2], (x[0] + x[1]) / 2.0, Vec3::new(0.5, 0.25, 0.0)] {
        let cp = closest_point_on_triangle(&p, &x[0], &x[1], &x[2]).unwrap();
        assert!((cp.point - p).norm() < 1e-15, "{p:?} -> {:?}", cp.point);
        assert_is_projection(&p, &x, &cp);
    }
    // Directly above the interior: the foot of the perpendicular.
    let cp = closest_point_on_triangle(&Vec3::new(0.5, 0.25, -3.0), &x[0], &x[1], &x[2]).unwrap();
    assert_eq!(cp.feature, TriangleFeature::Face);
    assert!((cp.point - Vec3::new(0.5, 0.25, 0.0)).norm() < 1e-15);
    assert!((cp.weights[1] - 0.25).abs() < 1e-15 && (cp.weights[2] - 0.25).abs() < 1e-15);
    // Far away, in the Voronoi region of vertex 1: exactly that vertex, finite weights.
    let cp = closest_point_on_triangle(&Vec3::new(1e9, -1e9, 1e9), &x[0], &x[1], &x[2]).unwrap();
    assert_eq!(cp.feature, TriangleFeature::Vertex(1));
    assert_eq!(cp.point, x[1]);
}

#[test]
fn degenerate_triangles_have_no_closest_point_and_slivers_stay_finite() {
    let p = Vec3::new(0.3, 0.4, 0.5);
    let (a, b) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0));
    for c in [a, b, Vec3::new(3.0, 0.0, 0.0), Vec3::new(0.5, 0.0, 0.0), Vec3::new(f64::NAN, 0.0, 0.0)] {
        assert!(closest_point_on_triangle(&p, &a, &b, &c).is_none(), "c = {c:?}");
    }
    assert!(closest_point_on_triangle(&p, &a, &a, &a).is_none());
    // A sliver with an apex angle of 1e-9 rad is still a triangle: an answer, a finite one.
    let c = Vec3::new(1.0, 1e-9, 0.0);
    for q in [p, Vec3::new(0.5, 0.0, 1.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(-1.0, 0.0, 0.0)] {
        let cp = closest_point_on_triangle(&q, &a, &b, &c).expect("a sliver is not degenerate");
        assert!(cp.point.iter().chain(&cp.weights).all(|v| v.is_finite()), "{cp:?}");
        assert!(cp.weights.iter().all(|&w| (0.0..=1.0).contains(&w)), "{cp:?}");
    }
}

/// The closest point by the previous method, kept here as an independent check of the fast
/// one: solve the 2 × 2 normal equations for the projection onto the plane; inside the face
/// that is the answer, otherwise the nearest of the three clamped edge projections.
fn reference_closest_point(p: &Vec3, x: &[Vec3; 3]) -> Option<(Vec3, [f64; 3])> {
    let (ab, ac) = (x[1] - x[0], x[2] - x[0]);
    let (e11, e22, e12) = (ab.norm_squared(), ac.norm_squared(), ab.dot(&ac));
    let det = ab.cross(&ac).norm_squared();
    if !(det > 64.0 * f64::EPSILON * f64::EPSILON * e11 * e22) {
        return None;
    }
    let ap = p - x[0];
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    let v = (e22 * d1 - e12 * d2) / det;
    let w = (e11 * d2 - e12 * d1) / det;
    if v >= 0.0 && w >= 0.0 && v + w <= 1.0 {
        return Some((x[0] + ab * v + ac * w, [1.0 - v - w, v, w]));
    }
    (0..3)
        .map(|k| {
            let (s, e) = (x[k], x[(k + 1) % 3]);
            let t = ((p - s).dot(&(e - s)) / (e - s).norm_squared()).clamp(0.0, 1.0);
            let mut weights = [0.0; 3];
            weights[k] = 1.0 - t;
            weights[(k + 1) % 3] = t;
            (s * (1.0 - t) + e * t, weights)
        })
        .min_by(|a, b| (p - a.0).norm_squared().total_cmp(&(p - b.0).norm_squared()))
}

/// A random rotation.
fn random_rotation(rng: &mut StdRng) -> nalgebra::Rotation3<f64> {
    let axis = nalgebra::Unit::new_normalize(random_vec(rng, 1.0) + Vec3::new(1e-3, 0.0, 0.0));
    nalgebra::Rotation3::from_axis_angle(&axis, rng.gen_range(0.0..std::f64::consts::TAU))
}

#[test]
fn fast_closest_point_equals_the_reference_method() {
    // Generic, very obtuse, needle-like and small-and-distant triangles, each rotated and
    // moved at random, with query points from near the plane to far away: the same answer as
    // the reference, the same degeneracy decision, and the same feature except within
    // round-off of a region boundary.
    let mut rng = StdRng::seed_from_u64(17);
    let mut hits = std::collections::HashMap::new();
    let mut feature_differs = 0;
    let cases = 40_000;
    for i in 0..cases {
        let local = match i % 4 {
            0 => [random_vec(&mut rng, 1.0), random_vec(&mut rng, 1.0), random_vec(&mut rng, 1.0)],
            1 => [Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), Vec3::new(rng.gen_range(-3.0..4.0), rng.gen_range(1e-3..0.05), 0.0)],
            2 => [Vec3::zeros(), Vec3::new(rng.gen_range(1e-6..1e-2), 0.0, 0.0), Vec3::new(rng.gen_range(-1.0..1.0), 1.0, 0.0)],
            _ => [Vec3::zeros(), Vec3::new(1e-3, 0.0, 0.0), Vec3::new(rng.gen_range(-1e-3..2e-3), 1e-3, 0.0)],
        };
        let rotation = random_rotation(&mut rng);
        let shift = random_vec(&mut rng, 10.0);
        let x = local.map(|v| rotation * v + shift);
        let size = (0..3).map(|k| (x[(k + 1) % 3] - x[k]).norm()).fold(0.0, f64::max);
        let reach = [0.01, 1.0, 100.0][rng.gen_range(0..3)] * size;
        let p = (x[0] + x[1] + x[2]) / 3.0 + random_vec(&mut rng, reach);
        let fast = closest_point_on_triangle(&p, &x[0], &x[1], &x[2]);
        let reference = reference_closest_point(&p, &x);
        assert_eq!(fast.is_some(), reference.is_some(), "case {i}: degeneracy decided differently");
        let (Some(cp), Some((q, w))) = (fast, reference) else { continue };
        // Distances agree to the round-off of the coordinates. Points agree to the square
        // root of it: near a tie of two edges the minimiser is ill-conditioned, since
        // |q₁ − q₂|² ≤ 2(d₁² + d₂²) − 4 d² for any two points of a convex set at distances
        // d₁, d₂ from p (d the minimum).
        let scale = x[0].norm() + (p - x[0]).norm() + size;
        let (d_fast, d_ref) = ((p - cp.point).norm(), (p - q).norm());
        assert!((d_fast - d_ref).abs() <= 1e-13 * scale, "case {i}: distance {d_fast} vs {d_ref}");
        assert!((cp.point - q).norm() <= 1e-7 * scale, "case {i}: point {:?} vs {q:?}", cp.point);
        assert!(d_fast <= d_ref + 1e-13 * scale, "case {i}: the reference found a closer point");
        if i % 4 == 0 {
            assert_is_projection(&p, &x, &cp);
        }
        let zero_pattern = |w: &[f64; 3]| w.map(|wk| wk == 0.0);
        if zero_pattern(&cp.weights) != zero_pattern(&w) {
            feature_differs += 1;
            let gap = (0..3).map(|k| (cp.weights[k] - w[k]).abs()).fold(0.0, f64::max);
            assert!(gap < 1e-6, "case {i}: {:?} with weights {:?}, reference weights {w:?}", cp.feature, cp.weights);
        }
        *hits.entry(cp.feature).or_insert(0) += 1;
    }
    assert!(feature_differs < cases / 1000, "features differ in {feature_differs} cases");
    assert_eq!(hits.len(), 7, "all seven regions: {hits:?}");
    assert!(hits.values().all(|&n| n >= 100), "{hits:?}");
}

// ---------------------------------------------------------------------------------------------
// Two-component cells
// ---------------------------------------------------------------------------------------------

/// A cell with particles `0..nv` the bilayer (the biconcave mesh, each vertex displaced within
/// `bilayer_amplitude` mean edges) and `nv..2nv` the cytoskeleton (each vertex displaced from
/// its partner bilayer vertex within `cyto_amplitude` mean edges).
struct Cell {
    nv: usize,
    edge: f64,
    triangles: Vec<[u32; 3]>,
    topo: Topology,
    map: CouplingMap,
    x: Vec<Vec3>,
}

fn cell(nv: usize, seed: u64, bilayer_amplitude: f64, cyto_amplitude: f64) -> Cell {
    let (mesh, topo) = common::deformed_cell(nv, seed, bilayer_amplitude);
    let edge = common::mean_edge(&mesh, &topo);
    let mut rng = StdRng::seed_from_u64(seed + 1000);
    let mut x = mesh.vertices.clone();
    x.extend(mesh.vertices.iter().map(|v| v + common::random_in_ball(&mut rng, cyto_amplitude * edge)));
    let map = CouplingMap::for_cell(&mesh.triangles, &topo, 0, nv as u32).unwrap();
    Cell { nv, edge, triangles: mesh.triangles, topo, map, x }
}

/// The area-weighted unit normal of bilayer vertex `j` (outward).
fn vertex_normal(c: &Cell, x: &[Vec3], j: usize) -> Vec3 {
    let sum: Vec3 = c.topo.triangles_of(j).iter().map(|&t| {
        let [a, b, cc] = c.triangles[t as usize].map(|v| x[v as usize]);
        rbc::geom::area_vector2(&a, &b, &cc)
    }).sum();
    sum.normalize()
}

/// Energy and forces of the elastic driver from fresh state (every centre at its partner).
fn elastic_forces(c: &Coupling, map: &CouplingMap, x: &[Vec3]) -> (f64, Vec<Vec3>) {
    let mut f = vec![Vec3::zeros(); x.len()];
    let mut broken = vec![false; map.len()];
    let out = elastic::accumulate(c, map, x, &mut broken, &mut map.initial_centres(), &mut f).unwrap();
    assert!(out.newly_broken.is_empty());
    (out.tally.energy, f)
}

/// The projection of connection `j` by the plain (unculled) search from its partner.
fn project_from_partner(map: &CouplingMap, x: &[Vec3], j: usize) -> coupling::Projection {
    coupling::project(map, x, j, &mut map.connections()[j][1].clone()).unwrap()
}

#[test]
fn search_patches_are_the_triangles_around_a_vertex_and_its_neighbours_its_own_first() {
    let c = cell(200, 1, 0.15, 0.2);
    assert_eq!(c.map.len(), c.nv);
    assert_eq!(c.map.vertices(), (0..c.nv as u32).collect::<Vec<_>>());
    assert_eq!(c.map.corners(), c.triangles);
    assert_eq!(c.map.initial_centres(), (0..c.nv as u32).collect::<Vec<_>>());
    for j in 0..c.nv {
        assert_eq!(c.map.connections()[j], [(c.nv + j) as u32, j as u32]);
        // Independent: the closed 1-ring of j from the edge list, then every triangle touching it.
        let mut ring: Vec<u32> = c.topo.edges.iter().filter(|e| e.contains(&(j as u32))).flatten().copied().collect();
        ring.push(j as u32);
        let expected: Vec<u32> = (0..c.triangles.len() as u32)
            .filter(|&t| c.triangles[t as usize].iter().any(|v| ring.contains(v)))
            .collect();
        let own: Vec<u32> = (0..c.triangles.len() as u32).filter(|&t| c.triangles[t as usize].contains(&(j as u32))).collect();
        let mut got: Vec<u32> = c.map.patch(j).iter().map(|cand| cand.triangle).collect();
        // Its own triangles first (in increasing order), then the rest (likewise).
        assert_eq!(got[..own.len()], own, "patch {j}");
        assert!(got[own.len()..].windows(2).all(|w| w[0] < w[1]), "patch {j}: {got:?}");
        got.sort_unstable();
        assert_eq!(got, expected, "patch {j}");
        // A candidate is interior when every triangle sharing a vertex with it is a candidate:
        // those with all three vertices in the closed 1-ring, the vertex's own triangles (and on
        // an irregular mesh possibly one of three neighbours).
        let tris = &c.triangles;
        for cand in c.map.patch(j) {
            let tri = tris[cand.triangle as usize];
            let neighbours = (0..tris.len() as u32).filter(|&t| tris[t as usize].iter().any(|v| tri.contains(v)));
            assert_eq!(cand.interior, neighbours.clone().all(|t| expected.contains(&t)), "patch {j}, triangle {}", cand.triangle);
            assert_eq!(cand.interior, tri.iter().all(|v| ring.contains(v)), "patch {j}, triangle {}", cand.triangle);
        }
        assert!(c.map.patch(j)[..own.len()].iter().all(|cand| cand.interior), "patch {j}");
    }
}

/// For each particle, the connections whose energy depends on it (as cytoskeleton vertex or as
/// a vertex of a triangle of the patches searched, from the partner and from where the search
/// ends): perturbing one particle changes only their energies, so a finite difference need
/// evaluate no more.
fn users_by_particle(map: &CouplingMap, x: &[Vec3]) -> Vec<Vec<usize>> {
    let mut users = vec![Vec::new(); map.min_len()];
    for (j, &[cyto, partner]) in map.connections().iter().enumerate() {
        let mut centre = partner;
        coupling::project(map, x, j, &mut centre).unwrap();
        users[cyto as usize].push(j);
        for cand in map.patch(partner as usize).iter().chain(map.patch(centre as usize)) {
            for v in map.triangles()[cand.triangle as usize] {
                users[v as usize].push(j);
            }
        }
    }
    users.iter_mut().for_each(|js| js.dedup());
    users
}

/// `kbs d² / 2` of connection `j`, with `d` the distance to the point of the plain search.
fn connection_energy(kbs: f64, map: &CouplingMap, x: &[Vec3], j: usize) -> f64 {
    let q = project_from_partner(map, x, j).closest.point;
    0.5 * kbs * (x[map.connections()[j][0] as usize] - q).norm_squared()
}

#[test]
fn elastic_forces_are_the_exact_gradient_on_deformed_cells() {
    let c_exact = params(Reaction::Exact);
    for seed in [1, 2, 3] {
        let mut c = cell(500, seed, 0.15, 0.3);
        // Every fourth cytoskeleton vertex sits instead straight off its partner, along ± the
        // vertex normal: near a vertex that bulges towards it, its closest point is the vertex.
        for j in (0..c.nv).step_by(4) {
            let side = if j % 8 == 0 { 1.0 } else { -1.0 };
            c.x[c.nv + j] = c.x[j] + vertex_normal(&c, &c.x, j) * (side * 0.3 * c.edge);
        }
        // The configurations exercise every kind of projection: faces, edges and vertices.
        let mut kinds = [0usize; 3];
        for j in 0..c.map.len() {
            let proj = project_from_partner(&c.map, &c.x, j);
            kinds[match proj.closest.feature {
                TriangleFeature::Face => 0,
                TriangleFeature::Edge(_) => 1,
                TriangleFeature::Vertex(_) => 2,
            }] += 1;
        }
        assert!(kinds.iter().all(|&k| k >= 10), "projections (face, edge, vertex): {kinds:?}");

        let (energy, f) = elastic_forces(&c_exact, &c.map, &c.x);
        assert!(energy > 0.0);
        let users = users_by_particle(&c.map, &c.x);
        let energy = |y: &[Vec3]| {
            let moved = (0..y.len()).find(|&i| y[i] != c.x[i]).expect("one particle is displaced");
            users[moved].iter().map(|&j| connection_energy(KBS, &c.map, y, j)).sum::<f64>()
        };
        common::assert_forces_match_fd(&c.x, &f, energy, 1e-6, 1e-6);
        let (net, torque) = common::relative_net_force_and_torque(&c.x, &f);
        assert!(net < 1e-14 && torque < 1e-14, "exact reaction: net force {net:e}, torque {torque:e}");
    }
}

#[test]
fn energy_is_half_kbs_distance_squared_to_the_bilayer() {
    let c = cell(200, 4, 0.0, 0.0);
    let scale = KBS * c.edge;
    let (energy, f) = elastic_forces(&params(Reaction::Exact), &c.map, &c.x);
    assert!(energy < 1e-25 * scale * c.edge, "coincident networks: energy {energy:e}");
    assert!(f.iter().all(|fi| fi.norm() < 1e-12 * scale), "coincident networks are force-free");
    // Lift cytoskeleton vertex j to height h above the centroid of one of its partner's
    // triangles, along that triangle's outward normal. On the undeformed cell (convex there
    // or nearly so), the closest point is that centroid: U = kbs h² / 2 and the force on the
    // cytoskeleton vertex is −kbs h n.
    let j = 17;
    let t = c.topo.triangles_of(j)[0];
    let [a, b, cc] = c.triangles[t as usize].map(|v| c.x[v as usize]);
    let n = rbc::geom::area_vector2(&a, &b, &cc).normalize();
    let h = 0.02 * c.edge;
    let mut x = c.x.clone();
    x[c.nv + j] = (a + b + cc) / 3.0 + n * h;
    let proj = project_from_partner(&c.map, &x, j);
    assert_eq!((proj.triangle, proj.closest.feature), (t, TriangleFeature::Face));
    let (energy, f) = elastic_forces(&params(Reaction::Exact), &c.map, &x);
    let expected = 0.5 * KBS * h * h;
    assert!((energy - expected).abs() < 1e-10 * expected, "{energy} vs {expected}");
    assert!((f[c.nv + j] + n * (KBS * h)).norm() < 1e-10 * KBS * h);
    // The reaction on the triangle is +kbs h n, a third on each vertex (the centroid's weights).
    for v in c.triangles[t as usize] {
        assert!((f[v as usize] - n * (KBS * h / 3.0)).norm() < 1e-10 * KBS * h);
    }
}

#[test]
fn one_third_rule_conserves_momentum_but_not_angular_momentum() {
    let c = cell(500, 5, 0.15, 0.3);
    let (e_exact, f_exact) = elastic_forces(&params(Reaction::Exact), &c.map, &c.x);
    let (e_third, f_third) = elastic_forces(&params(Reaction::OneThird), &c.map, &c.x);
    // Same energy and same force on every cytoskeleton vertex; only the reaction differs.
    assert_eq!(e_exact, e_third);
    assert_eq!(f_exact[c.nv..], f_third[c.nv..]);
    let (net, torque) = common::relative_net_force_and_torque(&c.x, &f_third);
    assert!(net < 1e-14, "net force {net:e}");
    assert!(torque > 1e-3, "torque {torque:e}: the one-third rule should not conserve angular momentum");
    // The net torque is exactly Σ_j (centroid_j − q_j) × f_j: the reaction acts at the centroid.
    let mut predicted = Vec3::zeros();
    for j in 0..c.map.len() {
        let proj = project_from_partner(&c.map, &c.x, j);
        let [a, b, cc] = c.map.triangles()[proj.triangle as usize].map(|v| c.x[v as usize]);
        predicted += (proj.closest.point - (a + b + cc) / 3.0).cross(&f_third[c.nv + j]);
    }
    let actual: Vec3 = c.x.iter().zip(&f_third).map(|(r, f)| r.cross(f)).sum();
    assert!((actual - predicted).norm() < 1e-10 * predicted.norm(), "{actual:?} vs {predicted:?}");
    // And it is not the gradient of the energy, which the exact reaction is (proven above):
    // the two differ on the bilayer vertices by a good fraction of the force scale.
    let scale = f_exact.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let diff = f_exact[..c.nv].iter().zip(&f_third[..c.nv]).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(diff > 0.1 * scale, "one-third and exact reactions differ by only {diff:e} (scale {scale:e})");
}

// ---------------------------------------------------------------------------------------------
// The search: culling and re-centring
// ---------------------------------------------------------------------------------------------

/// The same bilayer and patches with only the connections `js`.
fn only(map: &CouplingMap, js: &[usize]) -> CouplingMap {
    let mut offsets = vec![0u32];
    let mut candidates = Vec::new();
    for k in 0..map.vertices().len() {
        candidates.extend_from_slice(map.patch(k));
        offsets.push(candidates.len() as u32);
    }
    let connections = js.iter().map(|&j| map.connections()[j]).collect();
    CouplingMap::from_parts(connections, map.vertices().to_vec(), map.corners().to_vec(), offsets, candidates).unwrap()
}

/// The point of the whole surface (every triangle) closest to `p`.
fn brute_force_closest(triangles: &[[u32; 3]], x: &[Vec3], p: &Vec3) -> Vec3 {
    triangles
        .iter()
        .map(|tri| {
            let [a, b, c] = tri.map(|v| x[v as usize]);
            closest_point_on_triangle(p, &a, &b, &c).unwrap().point
        })
        .min_by(|a, b| (p - a).norm_squared().total_cmp(&(p - b).norm_squared()))
        .unwrap()
}

#[test]
fn culling_never_changes_the_projection_on_deformed_cells() {
    // The drivers' culled search against the plain one, connection by connection from the same
    // centre: the same projection bit for bit, and the same new centre. The configurations
    // include exact ties (cytoskeleton on its partner, or straight off it along the vertex
    // normal, where every triangle around the vertex offers the vertex itself) and slips of up
    // to 2.2 edges, some of which re-centre.
    let mut recentred = 0;
    for (seed, bilayer, cyto) in [(21, 0.15, 0.0), (22, 0.15, 0.3), (23, 0.25, 0.6), (24, 0.1, 2.2)] {
        let mut c = cell(500, seed, bilayer, cyto);
        if cyto == 0.0 {
            for j in (0..c.nv).step_by(3) {
                c.x[c.nv + j] = c.x[j] + vertex_normal(&c, &c.x, j) * (0.2 * c.edge);
            }
        }
        let mut centres = c.map.initial_centres();
        let mut work = Projections::new();
        coupling::project_all(&c.map, &c.x, &vec![false; c.nv], &mut centres, &mut work).unwrap();
        for j in 0..c.nv {
            let mut centre = c.map.connections()[j][1];
            let plain = coupling::project(&c.map, &c.x, j, &mut centre).unwrap();
            assert_eq!(work.get(j), Some(&plain), "seed {seed}, connection {j}");
            assert_eq!(centres[j], centre, "seed {seed}, connection {j}");
            recentred += usize::from(centre != j as u32);
        }
    }
    assert!(recentred > 20, "only {recentred} searches re-centred: the slips are too small to test that");
}

#[test]
fn recentring_follows_a_cytoskeleton_vertex_dragged_across_a_sphere() {
    // One cytoskeleton vertex dragged along a great circle over eight edges, a tenth of an
    // edge per call, outside the bilayer and inside it, the centre carried from call to call:
    // the energy is kbs d²/2 with d the distance to the closest point of the whole sphere (brute
    // force over every triangle), the force on it is −kbs (p − q), and the centre follows.
    let nv = 500;
    let mesh = rbc::mesh::generate::sphere(nv, 4.0).unwrap();
    let topo = mesh.validate().unwrap();
    let edge = common::mean_edge(&mesh, &topo);
    let full = CouplingMap::for_cell(&mesh.triangles, &topo, 0, nv as u32).unwrap();
    let j = 17;
    let map = only(&full, &[j]);
    let radius = mesh.vertices[j].norm();
    let u0 = mesh.vertices[j] / radius;
    let t0 = u0.cross(&Vec3::new(0.3, -0.5, 0.8)).normalize();
    let arc = 8.0 * edge / radius;
    let mut x: Vec<Vec3> = mesh.vertices.iter().chain(&mesh.vertices).copied().collect();
    let c = params(Reaction::Exact);
    for height in [0.2 * edge, -0.2 * edge] {
        let mut centres = map.initial_centres();
        let mut visited = vec![centres[0]];
        let steps = 80;
        for i in 0..=steps {
            let theta = arc * i as f64 / steps as f64;
            let p = (u0 * theta.cos() + t0 * theta.sin()) * (radius + height);
            x[nv + j] = p;
            let mut f = vec![Vec3::zeros(); x.len()];
            let out = elastic::accumulate(&c, &map, &x, &mut [false], &mut centres, &mut f).unwrap();
            let q = brute_force_closest(&mesh.triangles, &x, &p);
            let expected = 0.5 * KBS * (p - q).norm_squared();
            assert!((out.tally.energy - expected).abs() <= 1e-12 * expected, "step {i}: {} vs {expected}", out.tally.energy);
            assert!((f[nv + j] + (p - q) * KBS).norm() <= 1e-12 * KBS * edge, "step {i}: force");
            if *visited.last().unwrap() != centres[0] {
                visited.push(centres[0]);
            }
        }
        // The centre moved a handful of times, each time about two edges on, and ends near q.
        let q = brute_force_closest(&mesh.triangles, &x, &x[nv + j]);
        assert!(visited.len() >= 3, "height {height}: the centre moved only along {visited:?}");
        assert!((mesh.vertices[centres[0] as usize] - q).norm() < 2.5 * edge, "height {height}: the centre lags behind");

        // The same displacement in one call: several moves in one search, the same answer.
        let mut f = vec![Vec3::zeros(); x.len()];
        let mut fresh = map.initial_centres();
        let out = elastic::accumulate(&c, &map, &x, &mut [false], &mut fresh, &mut f).unwrap();
        assert!((out.tally.energy - 0.5 * KBS * (x[nv + j] - q).norm_squared()).abs() <= 1e-12 * out.tally.energy);
        let (start, end) = (mesh.vertices[j], mesh.vertices[fresh[0] as usize]);
        assert!((end - q).norm() < 2.5 * edge && (end - start).norm() > 5.0 * edge, "height {height}: one call moved to {end:?}");

        // And the forces there, on all four particles, are still the exact gradient (a finite
        // difference of the energy, each evaluation from the carried centre).
        let energy = |y: &[Vec3]| {
            let mut f = vec![Vec3::zeros(); y.len()];
            elastic::accumulate(&c, &map, y, &mut [false], &mut centres.clone(), &mut f).unwrap().tally.energy
        };
        let mut f = vec![Vec3::zeros(); x.len()];
        elastic::accumulate(&c, &map, &x, &mut [false], &mut centres.clone(), &mut f).unwrap();
        common::assert_forces_match_fd(&x, &f, energy, 1e-6, 1e-6);
    }
}

#[test]
fn the_combined_driver_is_bitwise_the_separate_ones() {
    // A step with everything going on: slips that re-centre, bonds that break in this call,
    // bonds broken before; then a second step from the state the first one left.
    let c = cell(500, 31, 0.15, 0.3);
    let mut x = c.x.clone();
    let threshold = 0.5 * c.edge;
    let mut rng = StdRng::seed_from_u64(32);
    for j in (0..c.nv).step_by(10) {
        let n = vertex_normal(&c, &c.x, j);
        let r = random_vec(&mut rng, 1.0);
        x[c.nv + j] = c.x[j] + (r - n * r.dot(&n)).normalize() * (2.5 * c.edge);
    }
    for j in (5..c.nv).step_by(7) {
        x[c.nv + j] = c.x[j] + vertex_normal(&c, &c.x, j) * (1.5 * threshold);
    }
    let v: Vec<Vec3> = (0..x.len()).map(|_| random_vec(&mut rng, 1.0)).collect();
    let ids: Vec<u32> = (0..x.len() as u32).map(|i| 3 * i + 1).collect();
    let broken0: Vec<bool> = (0..c.nv).map(|j| j % 13 == 0).collect();
    for reaction in [Reaction::Exact, Reaction::OneThird] {
        let p = Coupling { sigma_bs: Some(KBS * threshold), ..params(reaction) };
        let (mut broken_a, mut centres_a) = (broken0.clone(), c.map.initial_centres());
        let (mut broken_b, mut centres_b) = (broken0.clone(), c.map.initial_centres());
        let mut work = Projections::new();
        for step in [7, 8] {
            let mut f_a = vec![Vec3::zeros(); x.len()];
            let elastic = elastic::accumulate(&p, &c.map, &x, &mut broken_a, &mut centres_a, &mut f_a).unwrap();
            let dissipative =
                dissipative::accumulate(&p, &THERMOSTAT, &c.map, &x, &v, &ids, step, &broken_a, &mut centres_a, &mut f_a)
                    .unwrap();
            let mut f_b = vec![Vec3::zeros(); x.len()];
            let out = coupling::accumulate(
                &p, &THERMOSTAT, &c.map, &x, &v, &ids, step, &mut broken_b, &mut centres_b, &mut work, &mut f_b,
            )
            .unwrap();
            assert!(f_a == f_b, "{reaction:?}, step {step}: the forces differ");
            assert_eq!((&out.elastic, &out.dissipative), (&elastic, &dissipative), "{reaction:?}, step {step}");
            assert_eq!((&broken_a, &centres_a), (&broken_b, &centres_b), "{reaction:?}, step {step}");
            // The step was not trivial: bonds broke in the first call and none in the second,
            // searches re-centred, and the broken connections exert nothing.
            assert_eq!(elastic.newly_broken.is_empty(), step == 8, "{reaction:?}, step {step}: {:?}", elastic.newly_broken);
            assert!(centres_a.iter().enumerate().filter(|&(j, &k)| k != j as u32).count() >= 20);
            for j in (0..c.nv).filter(|&j| broken_a[j]) {
                assert_eq!(f_a[c.nv + j], Vec3::zeros(), "broken connection {j}");
                assert!(work.get(j).is_none() || elastic.newly_broken.contains(&(j as u32)));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Breaking
// ---------------------------------------------------------------------------------------------

/// An isolated test system: cytoskeleton vertex 0 over bilayer triangle (1, 2, 3), equilateral
/// with edge `side` in the plane z = 0, centred on the origin. The triangle is the whole
/// surface, so it is an interior candidate of every vertex's patch.
fn single(side: f64) -> (CouplingMap, Vec<Vec3>) {
    let r = side / 3f64.sqrt();
    let corner = |k: f64| {
        let phi = std::f64::consts::TAU * k / 3.0;
        Vec3::new(r * phi.cos(), r * phi.sin(), 0.0)
    };
    let x = vec![Vec3::zeros(), corner(0.0), corner(1.0), corner(2.0)];
    let cand = Candidate { triangle: 0, interior: true };
    let map = CouplingMap::from_parts(vec![[0, 0]], vec![1, 2, 3], vec![[0, 1, 2]], vec![0, 1, 2, 3], vec![cand; 3]).unwrap();
    (map, x)
}

#[test]
fn a_connection_pulled_beyond_its_strength_breaks_for_good() {
    let (map, mut x) = single(1.0);
    let sigma = 2.0;
    let c = Coupling { sigma_bs: Some(sigma), ..params(Reaction::Exact) };
    let threshold = sigma / KBS;
    let mut broken = vec![false];
    // Pull along the normal in steps of threshold/8: intact up to and including d = threshold
    // (kbs d = σ does not exceed σ), broken at the first step beyond it.
    for i in 0..=12 {
        let d = threshold * i as f64 / 8.0;
        x[0] = Vec3::new(0.0, 0.0, d);
        let mut f = vec![Vec3::zeros(); 4];
        let out = elastic::accumulate(&c, &map, &x, &mut broken, &mut [0], &mut f).unwrap();
        if i <= 8 {
            assert!(!broken[0] && out.newly_broken.is_empty(), "broke at d = {d} <= {threshold}");
            assert!((f[0].z + KBS * d).abs() < 1e-12 * sigma);
        } else {
            assert!(broken[0], "intact at d = {d} > {threshold}");
            assert_eq!(out.newly_broken, if i == 9 { vec![0] } else { vec![] }, "step {i}");
            assert!(f.iter().all(|fi| *fi == Vec3::zeros()) && out.tally == Default::default());
        }
    }
    // Back on the bilayer it stays broken, elastically and dissipatively.
    x[0] = Vec3::zeros();
    let mut f = vec![Vec3::zeros(); 4];
    let out = elastic::accumulate(&c, &map, &x, &mut broken, &mut [0], &mut f).unwrap();
    assert!(broken[0] && out.newly_broken.is_empty());
    let v = vec![Vec3::new(1.0, 2.0, 3.0), Vec3::zeros(), Vec3::zeros(), Vec3::zeros()];
    dissipative::accumulate(&c, &THERMOSTAT, &map, &x, &v, &[0, 1, 2, 3], 5, &broken, &mut [0], &mut f).unwrap();
    assert!(f.iter().all(|fi| *fi == Vec3::zeros()));
}

#[test]
fn exactly_the_overstretched_connections_of_a_cell_break() {
    let c = cell(500, 6, 0.15, 0.0);
    let (mesh_x, nv) = (&c.x[..c.nv], c.nv);
    let threshold = 0.1 * c.edge;
    let sigma = KBS * threshold;
    let params = Coupling { sigma_bs: Some(sigma), ..params(Reaction::Exact) };
    // Lift every cytoskeleton vertex along its area-weighted vertex normal, some to 1.3× the
    // breaking distance and the rest to 0.7×.
    let mut rng = StdRng::seed_from_u64(66);
    let mut x = c.x.clone();
    for j in 0..nv {
        let lift = if rng.gen_bool(0.2) { 1.3 } else { 0.7 } * threshold;
        x[nv + j] = mesh_x[j] + vertex_normal(&c, mesh_x, j) * lift;
    }
    // Which should break, from an independent distance: the minimum over every triangle of
    // the cell (the local search must agree here), each comfortably away from the threshold.
    let expected: Vec<u32> = (0..nv as u32)
        .filter(|&j| {
            let p = x[nv + j as usize];
            let d = c.triangles.iter().map(|tri| {
                let [a, b, cc] = tri.map(|v| mesh_x[v as usize]);
                (p - closest_point_on_triangle(&p, &a, &b, &cc).unwrap().point).norm()
            }).fold(f64::INFINITY, f64::min);
            assert!((d / threshold - 1.0).abs() > 0.1, "connection {j}: d = {d} too close to the threshold");
            d > threshold
        })
        .collect();
    assert!(expected.len() > 50 && expected.len() < 150, "{} expected to break", expected.len());
    let mut broken = vec![false; nv];
    let mut f = vec![Vec3::zeros(); x.len()];
    let out = elastic::accumulate(&params, &c.map, &x, &mut broken, &mut c.map.initial_centres(), &mut f).unwrap();
    assert_eq!(out.newly_broken, expected);
    for j in 0..nv {
        assert_eq!(broken[j], expected.contains(&(j as u32)), "flag {j}");
        // Cytoskeleton vertices of broken connections feel nothing; intact ones do.
        assert_eq!(f[nv + j] == Vec3::zeros(), broken[j], "force on cytoskeleton vertex {j}");
    }
    // The energy is that of the intact connections only: compare with an unbreakable run on
    // the intact cytoskeleton vertices alone (the broken ones put back on their partners).
    let mut y = x.clone();
    for &j in &expected {
        y[nv + j as usize] = mesh_x[j as usize];
    }
    let (intact_energy, intact_f) = elastic_forces(&Coupling { sigma_bs: None, ..params }, &c.map, &y);
    assert!((out.tally.energy - intact_energy).abs() < 1e-12 * intact_energy);
    assert!(f.iter().zip(&intact_f).all(|(a, b)| (a - b).norm() < 1e-12 * sigma));
    // A second call breaks nothing new and reports nothing.
    let out2 =
        elastic::accumulate(&params, &c.map, &x, &mut broken, &mut c.map.initial_centres(), &mut vec![Vec3::zeros(); x.len()])
            .unwrap();
    assert!(out2.newly_broken.is_empty());
    assert_eq!(out2.tally, out.tally);
}

// ---------------------------------------------------------------------------------------------
// Dissipative and random forces
// ---------------------------------------------------------------------------------------------

#[test]
fn damping_and_friction_act_on_the_velocity_relative_to_the_projection_point() {
    let (map, mut x) = single(1.0);
    let cold = Thermostat { kbt: 0.0, ..THERMOSTAT };
    x[0] = Vec3::new(0.05, -0.02, 0.2);
    let v = vec![Vec3::new(1.0, -2.0, 3.0), Vec3::new(0.5, 0.0, -1.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, 0.0, 1.0)];
    for reaction in [Reaction::Exact, Reaction::OneThird] {
        let c = params(reaction);
        let mut f = vec![Vec3::zeros(); 4];
        dissipative::accumulate(&c, &cold, &map, &x, &v, &[0, 1, 2, 3], 0, &[false], &mut [0], &mut f).unwrap();
        // The triangle lies in z = 0, so n = ±z: damping acts on the z component, friction on
        // x and y of u = v_p − Σ w_k v_k.
        let w = match reaction {
            Reaction::Exact => project_from_partner(&map, &x, 0).closest.weights,
            Reaction::OneThird => [1.0 / 3.0; 3],
        };
        let u = v[0] - v[1] * w[0] - v[2] * w[1] - v[3] * w[2];
        let expected = Vec3::new(-cold.fbs * u.x, -cold.fbs * u.y, -cold.cbs * u.z);
        assert!((f[0] - expected).norm() < 1e-14, "{reaction:?}: {:?} vs {expected:?}", f[0]);
        for k in 0..3 {
            assert!((f[k + 1] + expected * w[k]).norm() < 1e-14, "{reaction:?}: reaction on vertex {k}");
        }
    }
}

/// Γ = cbs n n + fbs (1 − n n).
fn friction_tensor(th: &Thermostat, n: &Vec3) -> nalgebra::Matrix3<f64> {
    let nn = n * n.transpose();
    nn * th.cbs + (nalgebra::Matrix3::identity() - nn) * th.fbs
}

#[test]
fn random_force_covariance_is_the_fluctuation_dissipation_one() {
    // The random force is linear in the four normals: F_R = M ζ, so its covariance is exactly
    // M Mᵀ; M's columns are the forces at ζ = unit vectors (u = 0 leaves only the noise).
    let mut rng = StdRng::seed_from_u64(9);
    for _ in 0..20 {
        let n = random_vec(&mut rng, 1.0).normalize();
        let mut m = nalgebra::Matrix3x4::zeros();
        for i in 0..4 {
            let mut zeta = [0.0; 4];
            zeta[i] = 1.0;
            m.set_column(i, &dissipative::connection_force(&THERMOSTAT, &Vec3::zeros(), &n, &zeta));
        }
        let expected = friction_tensor(&THERMOSTAT, &n) * (2.0 * THERMOSTAT.kbt / THERMOSTAT.dt);
        assert!((m * m.transpose() - expected).norm() < 1e-12 * expected.norm());

        // S14 as printed, with nine Wiener increments dW (each of variance Δt):
        // F_R Δt = √(2kBT) (√(2 fbs) dW^A + √(3 cbs) tr[dW]/3 · 1)·n, also linear, in the nine.
        let th = &THERMOSTAT;
        let mut l = nalgebra::SMatrix::<f64, 3, 9>::zeros();
        for e in 0..9 {
            let mut dw = nalgebra::Matrix3::<f64>::zeros();
            dw[(e / 3, e % 3)] = th.dt.sqrt();
            let anti = (dw - dw.transpose()) * 0.5;
            let iso = nalgebra::Matrix3::identity() * (dw.trace() / 3.0);
            let fr = (anti * (2.0 * th.fbs).sqrt() + iso * (3.0 * th.cbs).sqrt()) * n * (2.0 * th.kbt).sqrt() / th.dt;
            l.set_column(e, &fr);
        }
        assert!((l * l.transpose() - expected).norm() < 1e-12 * expected.norm(), "S14 as printed");
    }
}

#[test]
fn random_numbers_are_symmetric_and_independent_of_call_order() {
    for (i, j) in [(3, 500), (77, 12), (0, u32::MAX)] {
        assert_eq!(pair_normals(5, 9, Stream::Coupling, 0, i, j), pair_normals(5, 9, Stream::Coupling, 0, j, i));
    }
    let c = cell(200, 8, 0.15, 0.3);
    let n = c.x.len();
    let mut rng = StdRng::seed_from_u64(80);
    let v: Vec<Vec3> = (0..n).map(|_| random_vec(&mut rng, 1.0)).collect();
    let ids: Vec<u32> = (0..n as u32).map(|i| 1000 + 7 * i).collect();
    let broken = vec![false; c.map.len()];
    let forces = |map: &CouplingMap, x: &[Vec3], v: &[Vec3], ids: &[u32], step: u64| {
        let mut f = vec![Vec3::zeros(); x.len()];
        for reaction in [Reaction::Exact, Reaction::OneThird] {
            let mut centres = map.initial_centres();
            dissipative::accumulate(&params(reaction), &THERMOSTAT, map, x, v, ids, step, &broken, &mut centres, &mut f)
                .unwrap();
        }
        f
    };
    let f = forces(&c.map, &c.x, &v, &ids, 42);
    let (net, _) = common::relative_net_force_and_torque(&c.x, &f);
    assert!(net < 1e-14, "dissipative forces conserve momentum: net {net:e}");

    // Relabel the particles with a random permutation and list the connections backwards: the
    // force on each particle, found by its global id, is the same.
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        perm.swap(i, rng.gen_range(0..=i));
    }
    let at = |old: u32| perm[old as usize] as u32;
    let mut x2 = vec![Vec3::zeros(); n];
    let (mut v2, mut ids2) = (x2.clone(), vec![0u32; n]);
    for old in 0..n {
        (x2[perm[old]], v2[perm[old]], ids2[perm[old]]) = (c.x[old], v[old], ids[old]);
    }
    // The bilayer vertices relabelled too, listed backwards, with the triangles and patches
    // renumbered to match.
    let new_vertex = |k: u32| (c.nv as u32 - 1) - k;
    let mut offsets = vec![0u32];
    let mut candidates = Vec::new();
    for k in (0..c.nv).rev() {
        candidates.extend_from_slice(c.map.patch(k));
        offsets.push(candidates.len() as u32);
    }
    let map2 = CouplingMap::from_parts(
        c.map.connections().iter().rev().map(|&[cyto, partner]| [at(cyto), new_vertex(partner)]).collect(),
        (0..c.nv as u32).rev().map(|k| at(c.map.vertices()[k as usize])).collect(),
        c.map.corners().iter().map(|t| t.map(new_vertex)).collect(),
        offsets,
        candidates,
    )
    .unwrap();
    // Exact ties between triangles go to the smallest global-id triple, which every caller
    // passes (the default, particle indices, are the ids only in the original labelling).
    let keys = map2.triangles().iter().map(|t| t.map(|p| ids2[p as usize])).collect();
    let map2 = map2.with_tie_keys(keys).unwrap();
    let f2 = forces(&map2, &x2, &v2, &ids2, 42);
    for old in 0..n {
        assert!((f2[perm[old]] - f[old]).norm() < 1e-12, "particle {old}");
    }
    // Another step draws other numbers.
    let f3 = forces(&c.map, &c.x, &v, &ids, 43);
    assert!(f3.iter().zip(&f).all(|(a, b)| a != b || *a == Vec3::zeros()));
}

/// Velocity-Verlet run of the isolated system of [`single`] (unit masses, with stiff springs on
/// the triangle's edges to keep its shape), the coupling spring and thermostat on; returns the
/// block means and errors of the normal and tangential relative kinetic temperatures.
fn relative_temperatures(reaction: Reaction, th: &Thermostat, steps: u64) -> [(f64, f64); 2] {
    let side = 3.0;
    let (map, mut x) = single(side);
    let c = Coupling { kbs: 1.0, ..params(reaction) };
    let mut v = vec![Vec3::zeros(); 4];
    let ids = [11, 22, 33, 44];
    let broken = [false];
    let k_edge = 20.0;
    let mut normal = Vec::with_capacity(steps as usize);
    let mut tangential = Vec::with_capacity(steps as usize);
    common::velocity_verlet(
        &mut x,
        &mut v,
        th.dt,
        steps,
        |step, x, v, f| {
            for (a, b) in [(1, 2), (2, 3), (3, 1)] {
                let r = x[b] - x[a];
                let fb = r * (-k_edge * (r.norm() - side) / r.norm());
                f[b] += fb;
                f[a] -= fb;
            }
            let mut broken_now = [false];
            elastic::accumulate(&c, &map, x, &mut broken_now, &mut [0], f).unwrap();
            dissipative::accumulate(&c, th, &map, x, v, &ids, step, &broken, &mut [0], f).unwrap();
        },
        |_, x, v| {
            // u = v_p − Σ w_k v_k has variance kBT (1 + Σ w_k²) per direction at equilibrium.
            let proj = project_from_partner(&map, x, 0);
            let w = reaction.weights(&proj.closest.weights);
            let u = dissipative::relative_velocity(&[v[0], v[1], v[2], v[3]], &w);
            let n = rbc::geom::area_vector2(&x[1], &x[2], &x[3]).normalize();
            let mass = 1.0 / (1.0 + w.iter().map(|wk| wk * wk).sum::<f64>());
            let un = u.dot(&n);
            normal.push(mass * un * un);
            tangential.push(0.5 * mass * (u.norm_squared() - un * un));
        },
    );
    [common::block_mean(&normal, 100), common::block_mean(&tangential, 100)]
}

#[test]
fn thermostat_equilibrates_the_relative_motion_at_kbt() {
    // 10⁶ steps of 0.02 (2·10⁴ time units, about 10⁵ relaxation times of u) give a standard
    // error near 0.5 %; the discretisation bias of velocity Verlet, O((ω Δt)²) with the stiffest
    // ω² = 40 of the edge springs, is below 0.1 % here (measured at Δt = 0.05: ≤ 0.25 %).
    for (reaction, seed) in [(Reaction::Exact, 77), (Reaction::OneThird, 78)] {
        let th = Thermostat { cbs: 3.0, fbs: 1.5, kbt: 1.0, dt: 0.02, seed };
        for (name, (mean, err)) in ["normal", "tangential"].iter().zip(relative_temperatures(reaction, &th, 1_000_000)) {
            assert!(err < 0.01, "{reaction:?} {name}: standard error {err} too large for a useful test");
            assert!((mean - th.kbt).abs() < 4.0 * err, "{reaction:?} {name}: T = {mean} ± {err}, kBT = {}", th.kbt);
        }
    }
}

/// The table in docs/kernels/coupling.md, 8·10⁶ steps per entry (about a minute):
/// `cargo test --release --test coupling thermostat_table -- --ignored --nocapture`.
#[test]
#[ignore]
fn thermostat_table() {
    for dt in [0.01, 0.02, 0.05] {
        for (reaction, seed) in [(Reaction::Exact, 177), (Reaction::OneThird, 178)] {
            let th = Thermostat { cbs: 3.0, fbs: 1.5, kbt: 1.0, dt, seed };
            let [(n, dn), (t, dtn)] = relative_temperatures(reaction, &th, 8_000_000);
            println!("| {dt} | {reaction:?} | {n:.4} ± {dn:.4} | {t:.4} ± {dtn:.4} |");
            assert!((n - 1.0).abs() < 4.0 * dn && (t - 1.0).abs() < 4.0 * dtn);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// The parameter a `BadParameter` error names first.
fn invalid_name(err: KernelError) -> String {
    match err {
        KernelError::BadParameter { term: "coupling", problem } => problem.split(' ').next().unwrap().to_string(),
        other => panic!("expected a bad coupling parameter, got {other}"),
    }
}

#[test]
fn invalid_parameters_are_refused_by_name() {
    let (map, x) = single(1.0);
    let run = |c: &Coupling| elastic::accumulate(c, &map, &x, &mut [false], &mut [0], &mut [Vec3::zeros(); 4]);
    let base = params(Reaction::Exact);
    let err = run(&Coupling { d0: 0.03, ..base }).unwrap_err();
    assert!(err.to_string().contains("unsigned") && err.to_string().contains("d0"), "{err}");
    assert_eq!(invalid_name(err), "d0");
    for kbs in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(invalid_name(run(&Coupling { kbs, ..base }).unwrap_err()), "kbs");
    }
    for s in [0.0, -1.0, f64::NAN] {
        assert_eq!(invalid_name(run(&Coupling { sigma_bs: Some(s), ..base }).unwrap_err()), "sigma_bs");
    }
    let v = vec![Vec3::zeros(); 4];
    let run_th = |th: &Thermostat| {
        dissipative::accumulate(&base, th, &map, &x, &v, &[0, 1, 2, 3], 0, &[false], &mut [0], &mut [Vec3::zeros(); 4])
    };
    let t = THERMOSTAT;
    for (th, name) in [
        (Thermostat { cbs: -1.0, ..t }, "cbs"),
        (Thermostat { fbs: f64::NAN, ..t }, "fbs"),
        (Thermostat { kbt: -0.1, ..t }, "kbt"),
        (Thermostat { dt: 0.0, ..t }, "timestep"),
    ] {
        assert_eq!(invalid_name(run_th(&th).unwrap_err()), name);
    }
}

#[test]
fn bad_geometry_is_an_error_naming_the_connection() {
    let c = cell(200, 10, 0.15, 0.2);
    let run = |x: &[Vec3]| {
        let mut f = vec![Vec3::zeros(); x.len()];
        let mut broken = vec![false; c.nv];
        let r = elastic::accumulate(&params(Reaction::Exact), &c.map, x, &mut broken, &mut c.map.initial_centres(), &mut f);
        assert!(f.iter().all(|v| *v == Vec3::zeros()), "a failed search added forces");
        r.unwrap_err()
    };
    // Bilayer vertex 41 moved onto its neighbour collapses the two triangles holding that
    // edge. The first connection with one of them among its candidates, its cytoskeleton vertex
    // put on the collapsed edge so that the lower bound cannot cull them, names the first.
    let mut x = c.x.clone();
    let edge = c.topo.edges.iter().find(|e| e.contains(&41)).unwrap();
    x[edge[0] as usize] = x[edge[1] as usize];
    let collapsed = |t: u32| {
        let [a, b, cc] = c.triangles[t as usize].map(|v| x[v as usize]);
        rbc::geom::area_vector2(&a, &b, &cc) == Vec3::zeros()
    };
    let (first, t) = (0..c.nv)
        .find_map(|j| c.map.patch(j).iter().find(|cand| collapsed(cand.triangle)).map(|cand| (j, cand.triangle)))
        .unwrap();
    x[c.nv + first] = x[edge[1] as usize];
    match run(&x) {
        KernelError::CouplingDegenerateTriangle { connection, triangle, vertices, area } => {
            assert_eq!((connection, triangle), (first, t as usize));
            assert_eq!(vertices, c.triangles[t as usize].map(|v| v as usize));
            assert_eq!(area, 0.0);
        }
        other => panic!("{other}"),
    }
    // A non-finite position, of a cytoskeleton vertex or of a bilayer vertex.
    let mut x = c.x.clone();
    x[c.nv + 5].y = f64::NAN;
    assert!(matches!(run(&x), KernelError::NonFinite { element: 5, .. }));
    // A non-finite vertex leaves its triangles' bounds NaN, which are never culled: the first
    // connection with one of them among its candidates meets it.
    let mut x = c.x.clone();
    x[41].x = f64::INFINITY;
    let first = (0..c.nv).find(|&j| c.map.patch(j).iter().any(|cand| c.triangles[cand.triangle as usize].contains(&41)));
    match run(&x) {
        KernelError::NonFinite { element, .. } => assert_eq!(Some(element), first),
        other => panic!("{other}"),
    }
    // A non-finite velocity.
    let mut v = vec![Vec3::zeros(); c.x.len()];
    v[3].z = f64::INFINITY;
    let ids: Vec<u32> = (0..c.x.len() as u32).collect();
    let err = dissipative::accumulate(
        &params(Reaction::Exact),
        &THERMOSTAT,
        &c.map,
        &c.x,
        &v,
        &ids,
        0,
        &vec![false; c.nv],
        &mut c.map.initial_centres(),
        &mut vec![Vec3::zeros(); c.x.len()],
    )
    .unwrap_err();
    assert!(matches!(err, KernelError::NonFinite { .. }), "{err}");
}

#[test]
fn a_search_that_keeps_ending_on_the_rim_is_an_error_naming_the_connection() {
    // A map against the rule that a vertex's own triangles are interior in its patch: the one
    // triangle is not, so each search re-centres to its vertex nearest q and ends on the rim
    // again, until the bound on re-centring stops it.
    let (_, x) = single(1.0);
    let rim = Candidate { triangle: 0, interior: false };
    let map = CouplingMap::from_parts(vec![[0, 0]], vec![1, 2, 3], vec![[0, 1, 2]], vec![0, 1, 2, 3], vec![rim; 3]).unwrap();
    let mut x = x;
    x[0] = x[2] * 1.5 + Vec3::new(0.0, 0.0, 0.1); // beyond vertex 1 (particle 2)
    let mut centre = 0;
    match coupling::project(&map, &x, 0, &mut centre).unwrap_err() {
        KernelError::CouplingSearchNotConverged { connection, cytoskeleton, centre: at, distance, recentres } => {
            assert_eq!((connection, cytoskeleton, at, recentres), (0, 0, 2, coupling::MAX_RECENTRES));
            assert!((distance - (x[0] - x[2]).norm()).abs() < 1e-15, "{distance}");
        }
        other => panic!("{other}"),
    }
    assert_eq!(centre, 1);
    let err = elastic::accumulate(&params(Reaction::Exact), &map, &x, &mut [false], &mut [0], &mut [Vec3::zeros(); 4]);
    assert!(err.unwrap_err().to_string().contains("coupling 0"));
}

#[test]
fn inconsistent_arrays_are_errors_not_panics() {
    let (map, x) = single(1.0);
    let base = params(Reaction::Exact);
    let f4 = || [Vec3::zeros(); 4];
    let short = elastic::accumulate(&base, &map, &x[..3], &mut [false], &mut [0], &mut f4()).unwrap_err();
    assert!(matches!(short, KernelError::InvalidInput { .. }) && short.to_string().contains("position"), "{short}");
    let flags = elastic::accumulate(&base, &map, &x, &mut [false, false], &mut [0], &mut f4()).unwrap_err();
    assert!(flags.to_string().contains("broken flags"), "{flags}");
    let centres = elastic::accumulate(&base, &map, &x, &mut [false], &mut [0, 0], &mut f4()).unwrap_err();
    assert!(centres.to_string().contains("search centres"), "{centres}");
    let beyond = elastic::accumulate(&base, &map, &x, &mut [false], &mut [3], &mut f4()).unwrap_err();
    assert!(beyond.to_string().contains("search centre 3"), "{beyond}");
    let v = vec![Vec3::zeros(); 4];
    let ids = dissipative::accumulate(&base, &THERMOSTAT, &map, &x, &v, &[0, 1], 0, &[false], &mut [0], &mut f4())
        .unwrap_err();
    assert!(ids.to_string().contains("id array"), "{ids}");
    let mut work = Projections::new();
    let combined = coupling::accumulate(&base, &THERMOSTAT, &map, &x, &v[..2], &[0, 1, 2, 3], 0, &mut [false], &mut [0], &mut work, &mut f4());
    assert!(combined.unwrap_err().to_string().contains("velocity"));
    assert!(coupling::project(&map, &x, 1, &mut 0).is_err());
    assert!(coupling::project(&map, &x, 0, &mut 3).is_err());

    // from_parts: offsets per bilayer vertex (3 here), candidates, triangles and partners in range.
    let cand = Candidate { triangle: 0, interior: true };
    let (verts, tris) = (vec![1, 2, 3], vec![[0, 1, 2]]);
    for (offsets, candidates) in [
        (vec![0, 1, 2], vec![cand; 2]),
        (vec![0, 1, 1, 2], vec![cand; 2]),
        (vec![1, 2, 3, 4], vec![cand; 4]),
        (vec![0, 1, 2, 4], vec![cand; 3]),
        (vec![0, 1, 2, 3], vec![cand, cand, Candidate { triangle: 1, ..cand }]),
    ] {
        let err = CouplingMap::from_parts(vec![[0, 0]], verts.clone(), tris.clone(), offsets.clone(), candidates).unwrap_err();
        assert!(matches!(err, KernelError::InvalidInput { .. }), "{offsets:?}: {err}");
    }
    let offsets = vec![0, 1, 2, 3];
    assert!(CouplingMap::from_parts(vec![[0, 3]], verts.clone(), tris.clone(), offsets.clone(), vec![cand; 3]).is_err());
    assert!(CouplingMap::from_parts(vec![[0, 0]], verts.clone(), vec![[0, 1, 3]], offsets.clone(), vec![cand; 3]).is_err());
    assert!(CouplingMap::from_parts(vec![[0, 0]], verts, tris, offsets, vec![cand; 3]).is_ok());
    // A topology from a different mesh than the triangles.
    let (small, small_topo) = common::cell(20);
    let (large, _) = common::cell(40);
    assert!(CouplingMap::for_cell(&large.triangles, &small_topo, 0, 40).is_err());
    assert!(CouplingMap::for_cell(&small.triangles[..10], &small_topo, 0, 20).is_err());
    assert!(CouplingMap::for_cell(&small.triangles, &small_topo, u32::MAX - 5, 0).is_err());
}

