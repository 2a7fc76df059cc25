//! The loads of the quasi-static scenes (no LAMMPS): the micropipette's contact is the exact
//! negative gradient of its energy and normal to the glass (no friction); its suction has the
//! analytic totals of a known tongue shape; the patch force has total F and the energy of a
//! constant force; both act in the engine (through its id maps) and in its FIRE minimiser,
//! which reaches analytic equilibria.

mod common;

use rbc::engine::loads::{PatchLoad, PipetteLoad};
use rbc::engine::fire2::{minimize_fire2, Fire2};
use rbc::engine::minimize::{StopCriteria, StopReason};
use rbc::engine::{Contribution, EngineError, ForceContext, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::dpd::{Dpd, DpdCoeffs};
use rbc::kernels::patch::{self, PatchForce};
use rbc::kernels::pipette::{self, Contact, Pipette};
use rbc::kernels::{KernelError, Tally};
use rbc::Vec3;
use std::f64::consts::PI;

const RP: f64 = 1.2;
const RIM: f64 = 0.5;
/// The seal band's half-width (rim/5, `Pipette::seal_half_width`).
const SEAL: f64 = 0.2 * RIM;
/// The test tongue's radius: where the scenes' contact holds a tongue (the contact range,
/// 0.4 rim, inside the bore), in the suction's full-weight region r ≤ Rp − SEAL.
const TUBE: f64 = RP - 2.0 * SEAL;
const DELTA: f64 = 0.2;
const K: f64 = 400.0;
/// The engine tests place everything around the centre of a box of edge 2 CENTRE.
const CENTRE: f64 = 10.0;

/// A pipette along +x whose mouth cuts the rim of the biconcave cell 1.8 from its end.
fn pipette_at_cell_end(x_max: f64) -> Pipette {
    Pipette::new(Vec3::new(x_max - 1.8, 0.1, -0.05), Vec3::new(1.0, 0.02, -0.01), RP, RIM).unwrap()
}

/// The deformed 500-vertex cell partly aspirated: every vertex within `RIM` of the mouth plane
/// or inside is squeezed radially (one factor for all) so that the outermost sits `DELTA/2`
/// inside the glass; the rest of the cell is left as it is. Many vertices are then in contact
/// with the inner wall, some with the rounded mouth, and the cap is inside.
fn aspirated_cell(seed: u64) -> (Vec<Vec3>, Vec<[u32; 3]>, Pipette) {
    let (mesh, _) = common::deformed_cell(500, seed, 0.15);
    let x_max = mesh.vertices.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    let p = pipette_at_cell_end(x_max);
    let (m, a) = (p.mouth(), p.axis());
    let radial = |x: &Vec3| (x - m) - a * (x - m).dot(&a);
    let near: Vec<usize> = (0..mesh.vertices.len()).filter(|&i| p.axial(&mesh.vertices[i]) > -RIM).collect();
    let widest = near.iter().map(|&i| radial(&mesh.vertices[i]).norm()).fold(0.0, f64::max);
    let squeeze = (RP + 0.5 * DELTA) / widest;
    let mut x = mesh.vertices.clone();
    for &i in &near {
        let inward = radial(&x[i]) * (1.0 - squeeze);
        x[i] -= inward;
    }
    (x, mesh.triangles, p)
}

fn contact_energy(p: &Pipette, c: &Contact, x: &[Vec3]) -> f64 {
    let all: Vec<u32> = (0..x.len() as u32).collect();
    pipette::accumulate_contact(p, c, &all, x, &mut vec![Vec3::zeros(); x.len()]).unwrap().energy
}

/// On a deformed cell partly inside, and on random points around the rounded mouth, the
/// contact forces are the central finite difference of the energy, and each is along the
/// gradient of the distance to the glass (normal to it: no friction).
#[test]
fn contact_forces_are_the_exact_frictionless_gradient() {
    let (x, _, p) = aspirated_cell(7);
    let c = Contact::new(K, DELTA, &p).unwrap();
    let mut points = x.clone();
    // Points around the mouth's torus (centre circle at s = 0, r = RP + RIM).
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let (m, a) = (p.mouth(), p.axis());
    let e1 = a.cross(&Vec3::z()).normalize();
    let e2 = a.cross(&e1);
    for _ in 0..60 {
        let (phi, theta) = (rng.gen_range(0.0..2.0 * PI), rng.gen_range(PI / 2.0..1.5 * PI));
        let q = rng.gen_range(0.55 * RIM..RIM + DELTA);
        let (s, r) = (q * theta.cos(), RP + RIM + q * theta.sin());
        points.push(m + a * s.min(-1e-3) + (e1 * phi.cos() + e2 * phi.sin()) * r);
    }
    let all: Vec<u32> = (0..points.len() as u32).collect();
    let mut f = vec![Vec3::zeros(); points.len()];
    let tally = pipette::accumulate_contact(&p, &c, &all, &points, &mut f).unwrap();
    let touching = |range: std::ops::Range<usize>| range.filter(|&i| f[i] != Vec3::zeros()).count();
    let (on_cell, on_mouth) = (touching(0..x.len()), touching(x.len()..points.len()));
    assert!(on_cell >= 20 && on_mouth >= 30, "only {on_cell} cell vertices and {on_mouth} mouth points in contact");
    assert!(tally.energy > 0.0);
    common::assert_forces_match_fd(&points, &f, |y| contact_energy(&p, &c, y), 1e-6, 1e-7);

    let h = 1e-6;
    for (i, fi) in f.iter().enumerate().filter(|(_, fi)| **fi != Vec3::zeros()) {
        let grad = Vec3::from_fn(|k, _| {
            let mut y = points[i];
            y[k] += h;
            let up = p.place(&y).unwrap().distance;
            y[k] -= 2.0 * h;
            (up - p.place(&y).unwrap().distance) / (2.0 * h)
        });
        assert!((grad.norm() - 1.0).abs() < 1e-8, "the distance to the glass has gradient norm {}", grad.norm());
        assert!(fi.cross(&grad).norm() <= 1e-7 * fi.norm() && fi.dot(&grad) > 0.0, "point {i}: force {fi} is not along the glass normal {grad}");
    }
}

/// A vertex through the wall (closer to the wall's middle than to its surface) is an error
/// naming it; the axis and points out of range feel nothing.
#[test]
fn a_vertex_through_the_glass_is_an_error() {
    let p = Pipette::new(Vec3::zeros(), Vec3::x(), RP, RIM).unwrap();
    let c = Contact::new(K, DELTA, &p).unwrap();
    let x = [Vec3::new(3.0, 0.0, 0.0), Vec3::new(2.0, 0.0, RP + 0.8 * RIM), Vec3::new(-5.0, 0.0, 0.0)];
    let mut f = vec![Vec3::zeros(); 3];
    let err = pipette::accumulate_contact(&p, &c, &[0, 1, 2], &x, &mut f).unwrap_err();
    assert!(matches!(err, KernelError::ThroughWall { vertex: 1, .. }) && err.to_string().contains("went through"), "{err}");
    let t = pipette::accumulate_contact(&p, &c, &[0, 2], &x, &mut f).unwrap();
    assert_eq!((t.energy, f[0], f[2]), (0.0, Vec3::zeros(), Vec3::zeros()));
    assert!(Contact::new(K, RP, &p).is_err() && Contact::new(-1.0, DELTA, &p).is_err());
}

/// In the engine the same fault names the vertex by its atom id (engine id = offset + index,
/// 1-based as in the deck and the trajectory), as every other membrane term does; it named
/// the kernel's 0-based index.
#[test]
fn the_engine_names_a_vertex_through_the_glass_by_its_atom_id() {
    let p = Pipette::new(Vec3::repeat(CENTRE), Vec3::x(), RP, RIM).unwrap();
    let c = Contact::new(K, DELTA, &p).unwrap();
    let x = [Vec3::new(3.0, 0.0, 0.0), Vec3::new(2.0, 0.0, RP + 0.8 * RIM), Vec3::new(-5.0, 0.0, 0.0)];
    let mut sim = simulation(&x, 1);
    let load = PipetteLoad::new(p, c, 0.0, vec![0, 1, 2], vec![], 1).unwrap();
    let err = sim.add_contribution(Box::new(load)).and_then(|_| sim.setup()).unwrap_err();
    assert!(matches!(err, EngineError::Membrane { source: KernelError::ThroughWall { vertex: 2, .. }, .. }), "{err}");
    let text = err.to_string();
    assert!(text.contains("vertex 2 is") && text.contains("atoms by their ids"), "{text}");
}

/// An open tongue along the pipette axis: a tube of radius `TUBE` from s = -2 (outside) to
/// `L - RP` (rings at multiples of `h`, s = 0 among them), closed by a cap of radius `TUBE`
/// and height `RP` to the pole at s = L; `n` vertices per ring, outward triangles.
fn tongue(p: &Pipette, n: usize, length: f64, h: f64) -> (Vec<Vec3>, Vec<[u32; 3]>, usize) {
    let (m, a) = (p.mouth(), p.axis());
    let e1 = a.cross(&Vec3::new(0.3, 0.5, 0.8)).normalize();
    let e2 = a.cross(&e1);
    let ring = |s: f64, r: f64| (0..n).map(move |j| {
        let phi = 2.0 * PI * j as f64 / n as f64;
        m + a * s + (e1 * phi.cos() + e2 * phi.sin()) * r
    });
    let bands = ((length - RP) / h).round() as usize;
    assert!(((length - RP) - bands as f64 * h).abs() < 1e-12, "L - Rp must be a whole number of bands");
    let mut x: Vec<Vec3> = Vec::new();
    let below = (2.0 / h).round() as i64;
    let mut rings = 0;
    for k in -below..=bands as i64 {
        x.extend(ring(k as f64 * h, TUBE));
        rings += 1;
    }
    let tube_rings = rings;
    for k in 1..8 {
        let t = PI / 2.0 * k as f64 / 8.0;
        x.extend(ring(length - RP + RP * t.sin(), TUBE * t.cos()));
        rings += 1;
    }
    x.push(m + a * length);
    let mut tri = Vec::new();
    let at = |ring: usize, j: usize| (ring * n + j % n) as u32;
    for r in 0..rings - 1 {
        for j in 0..n {
            // (e1, e2, a) is right-handed, so (j, j+1, next ring) turns outward.
            tri.push([at(r, j), at(r, j + 1), at(r + 1, j)]);
            tri.push([at(r, j + 1), at(r + 1, j + 1), at(r + 1, j)]);
        }
    }
    let pole = (x.len() - 1) as u32;
    for j in 0..n {
        tri.push([at(rings - 1, j), at(rings - 1, j + 1), pole]);
    }
    (x, tri, tube_rings)
}

/// On the tongue, the suction's axial total is ΔP0 times the area of the cap's base polygon
/// (the tube's area vectors are radial), its radial total vanishes, and the tube carries the
/// linear profile from the suction front s_f = −(Rp + rim) (a ring of the tube, which starts
/// in front of it): Σ |f| over the tube triangles = ΔP0 · perimeter · (L − s_f − Rp)/2,
/// exactly, since the centroids of each band's two triangle halves average to its mid-height
/// and the bands in front of s_f feel nothing.
#[test]
fn suction_totals_on_a_tongue_are_analytic() {
    let p = Pipette::new(Vec3::new(0.5, -0.3, 0.2), Vec3::new(1.0, 1.0, 0.5), RP, RIM).unwrap();
    let (n, length, h, dp0) = (24, RP + 2.5, 0.1, 0.7);
    let front = -(RP + RIM);
    assert!(((front / h).round() * h - front).abs() < 1e-12, "the front must be a ring");
    let (x, tri, tube_rings) = tongue(&p, n, length, h);
    let outward: f64 = tri.iter().map(|t| {
        let c = (x[t[0] as usize] + x[t[1] as usize] + x[t[2] as usize]) / 3.0;
        let radial = (c - p.mouth()) - p.axis() * p.axial(&c);
        (x[t[1] as usize] - x[t[0] as usize]).cross(&(x[t[2] as usize] - x[t[0] as usize])).dot(&radial).signum()
    }).sum();
    assert_eq!(outward, tri.len() as f64, "the test tongue's triangles must face outward");
    assert!((pipette::aspiration_length(&p, &tri, &x) - length).abs() < 1e-12);

    let mut f = vec![Vec3::zeros(); x.len()];
    let t = pipette::accumulate_suction(&p, dp0, length, &tri, &x, &mut f).unwrap();
    assert_eq!(t.energy, 0.0, "the suction has no energy");
    let total: Vec3 = f.iter().sum();
    let polygon = 0.5 * n as f64 * TUBE * TUBE * (2.0 * PI / n as f64).sin();
    let axial = total.dot(&p.axis());
    assert!((axial - dp0 * polygon).abs() <= 1e-12 * dp0 * polygon, "axial total {axial} vs ΔP0 × base area {}", dp0 * polygon);
    assert!((total - p.axis() * axial).norm() <= 1e-12 * axial, "radial total {}", (total - p.axis() * axial).norm());

    // Tube triangles: those of the bands between tube rings, inside (s > 0).
    let tube_triangles = 2 * n * (tube_rings - 1);
    let mut pressed = 0.0;
    for tr in &tri[..tube_triangles] {
        let mut ft = vec![Vec3::zeros(); x.len()];
        pipette::accumulate_suction(&p, dp0, length, std::slice::from_ref(tr), &x, &mut ft).unwrap();
        pressed += ft.iter().map(|v| v.norm()).sum::<f64>();
    }
    let perimeter = 2.0 * n as f64 * TUBE * (PI / n as f64).sin();
    let want = dp0 * perimeter * (length - front - RP) / 2.0;
    assert!((pressed - want).abs() <= 1e-12 * want, "tube load {pressed} vs ΔP0 · perimeter · (L − s_f − Rp)/2 = {want}");
}

/// A cap that has not reached the mouth plane (L < 0, so ℓ = L + Rp + rim ≤ Rp): uniform ΔP0
/// on the triangles whose centroids are inside the opening's cylinder and behind the suction
/// front, weighed down to zero across the seal band at r = Rp; on an unstructured sphere of
/// radius 3 facing the mouth the total is near ΔP0 π Rp² (the sphere crosses the cylinder
/// r = Rp at s ≈ −0.85, well behind the front at −1.7, so the loaded part is the whole cap over
/// the opening).
#[test]
fn a_cap_facing_the_mouth_feels_the_uniform_pressure() {
    let p = Pipette::new(Vec3::new(0.0, 0.0, 3.6), Vec3::z(), RP, RIM).unwrap();
    let sphere = rbc::mesh::generate::sphere(2000, 3.0).unwrap();
    let (x, tri) = (sphere.vertices, sphere.triangles);
    let length = pipette::aspiration_length(&p, &tri, &x);
    assert!((length + 0.6).abs() < 1e-2 && length + RP + RIM <= RP);
    let dp0 = 2.0;
    let mut f = vec![Vec3::zeros(); x.len()];
    pipette::accumulate_suction(&p, dp0, length, &tri, &x, &mut f).unwrap();
    let total: Vec3 = f.iter().sum();

    // The triangles with centroids inside radius `edge` (and behind the front) have a vector
    // area equal to their boundary loop's, ½ Σ x_i × x_j over its unpaired edges (Stokes). The
    // seal band weighs the triangles between Rp − h and Rp + h by less than one, so the total
    // lies between the loop areas of the fully loaded set (r < Rp − h) and of every loaded
    // triangle (r < Rp + h).
    let loop_area = |edge: f64| -> Vec3 {
        let loaded = |c: &Vec3| {
            let d = c - p.mouth();
            d.xy().norm() < edge && d.z > -(RP + RIM)
        };
        let inside: Vec<&[u32; 3]> = tri.iter().filter(|t| loaded(&((x[t[0] as usize] + x[t[1] as usize] + x[t[2] as usize]) / 3.0))).collect();
        let edges: std::collections::HashSet<(u32, u32)> = inside.iter().flat_map(|t| (0..3).map(|k| (t[k], t[(k + 1) % 3]))).collect();
        edges.iter().filter(|(i, j)| !edges.contains(&(*j, *i))).map(|&(i, j)| x[i as usize].cross(&x[j as usize]) * 0.5).sum()
    };
    let (full, any) = (loop_area(RP - SEAL).z * dp0, loop_area(RP + SEAL).z * dp0);
    assert!(full < total.z && total.z < any, "{} not between ΔP0 × the loop areas {full} and {any}", total.z);
    assert!(total.xy().norm() <= 1e-3 * total.z, "the sphere's cap is symmetric about the axis: {total}");
    let circle = PI * RP * RP;
    assert!(total.z > 0.0 && (total.z / (dp0 * circle) - 1.0).abs() < 0.05, "{} vs ΔP0 π Rp² = {}", total.z, dp0 * circle);
}

#[test]
fn suction_profile_is_the_papers() {
    let p = Pipette::new(Vec3::zeros(), Vec3::x(), RP, RIM).unwrap();
    let front = -(RP + RIM);
    assert_eq!(p.suction_front(), front);
    // L = 2: loaded length ℓ = L − s_f = 3.7, linear over ℓ − Rp = 2.5 from the front.
    let (dp0, length, r) = (3.0, 2.0, 0.5);
    let at = |s: f64, r: f64| pipette::suction_pressure(&p, dp0, length, s, r);
    assert_eq!(at(front - 0.1, r), 0.0, "in front of the front");
    assert!((at(0.0, r) - dp0 * 1.7 / 2.5).abs() < 1e-15, "at the mouth plane: ΔP0 (Rp + rim)/(L + rim)");
    assert!((at(-1.2, r) - dp0 * 0.5 / 2.5).abs() < 1e-15);
    assert_eq!(at(length - RP, r), dp0, "the cap");
    assert_eq!(at(length, r), dp0);
    // Across the seal band r = Rp ± h the pressure falls smoothly (a smoothstep) to zero.
    assert_eq!(at(0.5, RP - SEAL), at(0.5, 0.0), "full inside the band");
    assert!((at(0.5, RP) - 0.5 * at(0.5, 0.0)).abs() < 1e-12, "half at the bore radius");
    assert_eq!(at(0.5, RP + SEAL), 0.0, "outside the band");
    assert_eq!(at(0.5, RP + 1.0), 0.0);
    let band: Vec<f64> = (0..=100).map(|k| at(0.5, RP - SEAL + 2.0 * SEAL * k as f64 / 100.0)).collect();
    assert!(band.windows(2).all(|w| w[1] <= w[0] && w[0] - w[1] < 0.02 * at(0.5, 0.0)), "monotonic and continuous: {band:?}");
    // A cap short of the length Rp + rim is all cap, wherever it is behind the front.
    assert_eq!(pipette::suction_pressure(&p, dp0, -RIM - 0.1, -1.5, r), dp0, "a short cap is uniform");
    // Continuous as ℓ passes Rp: just past it, every loaded point still sees ~ΔP0.
    let just = pipette::suction_pressure(&p, dp0, -RIM + 1e-9, front + 0.01, r);
    assert!((just - dp0).abs() < 1e-12, "{just}");
}

/// The patch: total F, energy -F·X̄, forces the negative gradient; the selection is the
/// vertices within the radius of the farthest one along the direction.
#[test]
fn patch_force_totals_energy_and_selection() {
    let (mesh, _) = common::deformed_cell(500, 11, 0.15);
    let x = mesh.vertices;
    let all: Vec<u32> = (0..x.len() as u32).collect();
    for dir in [Vec3::x(), -Vec3::x()] {
        let sel = patch::select(&x, &all, &dir, 1.0).unwrap();
        let tip = all.iter().copied().max_by(|&a, &b| x[a as usize].dot(&dir).total_cmp(&x[b as usize].dot(&dir))).unwrap();
        for &v in &all {
            assert_eq!(sel.contains(&v), (x[v as usize] - x[tip as usize]).norm() <= 1.0, "vertex {v}");
        }
        assert!(sel.len() >= 5 && sel.len() <= 40, "a 2-across bead patch has {} vertices", sel.len());
        let force = PatchForce::new(dir * 25.0).unwrap();
        let mut f = vec![Vec3::zeros(); x.len()];
        let t = patch::accumulate(&force, &sel, &x, &mut f).unwrap();
        let total: Vec3 = f.iter().sum();
        assert!((total - dir * 25.0).norm() <= 1e-13 * 25.0);
        let mean: Vec3 = sel.iter().map(|&v| x[v as usize]).sum::<Vec3>() / sel.len() as f64;
        assert!((t.energy + 25.0 * dir.dot(&mean)).abs() <= 1e-12 * t.energy.abs());
        let energy = |y: &[Vec3]| patch::accumulate(&force, &sel, y, &mut vec![Vec3::zeros(); y.len()]).unwrap().energy;
        common::assert_forces_match_fd(&x, &f, energy, 1e-5, 1e-8);
    }
    assert!(patch::select(&x, &[], &Vec3::x(), 1.0).is_err());
    assert!(patch::accumulate(&PatchForce::new(Vec3::x()).unwrap(), &[], &x, &mut vec![Vec3::zeros(); x.len()]).is_err());
    assert!(PatchForce::new(Vec3::new(f64::NAN, 0.0, 0.0)).is_err());
}

/// Springs `½ k |x_id − anchor|²` from particles (by id) to fixed points.
struct Anchors(Vec<(u32, Vec3, f64)>);

impl Contribution for Anchors {
    fn name(&self) -> &str {
        "anchors"
    }

    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        let index = ctx.state.index_of_ids();
        let mut tally = Tally::default();
        for &(id, anchor, k) in &self.0 {
            let i = index[id as usize] as usize;
            let d = ctx.state.x[i] - anchor;
            f[i] -= d * k;
            tally.energy += 0.5 * k * d.norm_squared();
        }
        Ok(tally)
    }
}

/// Particles at `x` with ids `offset + k` (no DPD interaction) around the box centre, shuffled so
/// that engine order differs from id order.
fn simulation(x: &[Vec3], offset: u32) -> Simulation {
    let mut state = State::new(vec![1.0]);
    state.push(Particle { x: Vec3::new(1.0, 1.0, 1.0), v: Vec3::zeros(), kind: 0, id: 0, molecule: 0, frozen: true });
    for (k, p) in x.iter().enumerate().rev() {
        state.push(Particle { x: p + Vec3::repeat(CENTRE), v: Vec3::zeros(), kind: 0, id: offset + k as u32, molecule: 1, frozen: false });
    }
    let off = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 1.0 };
    let dpd = Dpd::new(1.0, 1, &[(0, 0, off)]).unwrap();
    Simulation::new(state, SimBox::cube(2.0 * CENTRE).unwrap(), dpd, Settings::default()).unwrap()
}

fn forces_by_id(sim: &Simulation, offset: u32, n: usize) -> Vec<Vec3> {
    let s = sim.state();
    let index = s.index_of_ids();
    (0..n).map(|k| s.f[index[offset as usize + k] as usize]).collect()
}

/// The engine term gives the kernels' forces by id, its energy is the contact's, and its report
/// the aspiration length and totals.
#[test]
fn pipette_load_in_the_engine_is_the_kernel() {
    let (x, tri, p) = aspirated_cell(21);
    let c = Contact::new(K, DELTA, &p).unwrap();
    let dp0 = 0.4;
    let shift = Vec3::repeat(CENTRE);
    let p_sim = Pipette::new(p.mouth() + shift, p.axis(), RP, RIM).unwrap();
    let offset = 3;
    let mut sim = simulation(&x, offset);
    let load = PipetteLoad::new(p_sim, c, dp0, (0..x.len() as u32).collect(), tri.clone(), offset).unwrap();
    let handle = load.handle();
    sim.add_contribution(Box::new(load)).unwrap();

    let mut want = vec![Vec3::zeros(); x.len()];
    let all: Vec<u32> = (0..x.len() as u32).collect();
    let ct = pipette::accumulate_contact(&p, &c, &all, &x, &mut want).unwrap();
    let length = pipette::aspiration_length(&p, &tri, &x);
    pipette::accumulate_suction(&p, dp0, length, &tri, &x, &mut want).unwrap();
    let got = forces_by_id(&sim, offset, x.len());
    let scale = want.iter().map(|v| v.amax()).fold(0.0, f64::max);
    let worst = got.iter().zip(&want).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "engine vs kernel forces differ by {worst:e} of {scale}");
    assert!((sim.tally().energy - ct.energy).abs() <= 1e-12 * ct.energy);
    let r = handle.report();
    assert!((r.aspiration_length - length).abs() < 1e-12 && r.aspiration_length > RP, "L = {}", r.aspiration_length);
    assert!(r.suction_force.dot(&p.axis()) > 0.0 && (r.contact_energy - ct.energy).abs() <= 1e-12 * ct.energy);
    assert!(handle.set_pressure(f64::INFINITY).is_err());
}

/// FIRE with the pipette and with patches reaches analytic equilibria: a particle pulled by a
/// spring toward the inner glass stops where spring and contact balance; a flat triangle facing
/// into the pipette, anchored by springs, is sucked in by ΔP0 A/(3 k) per vertex (stopping on
/// forces only, the suction having no energy); a patch on anchored particles moves each by F/(n k).
#[test]
fn fire_reaches_the_equilibria_of_the_loads() {
    let p = Pipette::new(Vec3::repeat(CENTRE), Vec3::x(), RP, RIM).unwrap();
    let c = Contact::new(K, DELTA, &p).unwrap();
    let ks = 10.0;
    // Particle 0 (radial, toward the wall at r = Rp + 0.1); particles 1-3 a small triangle.
    let tri_x = [Vec3::new(0.4, 0.0, 0.0), Vec3::new(0.4, 0.3, 0.0), Vec3::new(0.4, 0.0, 0.3)];
    let mut x = vec![Vec3::new(1.0, 0.0, RP - DELTA - 0.05)];
    x.extend(tri_x);
    let mut sim = simulation(&x.iter().map(|q| q - Vec3::repeat(CENTRE) + p.mouth()).collect::<Vec<_>>(), 1);
    let anchor_r = RP + 0.1;
    let mut anchors = vec![(1, p.mouth() + Vec3::new(1.0, 0.0, anchor_r), ks)];
    anchors.extend((0..3).map(|k| (2 + k as u32, p.mouth() + tri_x[k], ks)));
    sim.add_contribution(Box::new(Anchors(anchors))).unwrap();
    // Suction on the triangle (outward normal +x, into the pipette), contact on all four.
    let load = PipetteLoad::new(p, c, 0.0, vec![0, 1, 2, 3], vec![[1, 2, 3]], 1).unwrap();
    let dp0 = 6.0;
    load.handle().set_pressure(dp0).unwrap();
    let handle = load.handle();
    sim.add_contribution(Box::new(load)).unwrap();
    let ftol = 1e-9;
    let report = minimize_fire2(&mut sim, &Fire2::lammps(), 0.005, &StopCriteria { etol: 0.0, ftol, max_iterations: 200_000 }, |_| {}).unwrap();
    assert_eq!(report.reason, StopReason::ForceTolerance, "{report:?}");
    let s = sim.state();
    let index = s.index_of_ids();
    let at = |id: u32| s.x[index[id as usize] as usize] - p.mouth();
    // Spring ks (anchor_r - r) outward = contact K (r - (Rp - δ)).
    let r = (ks * anchor_r + K * (RP - DELTA)) / (ks + K);
    assert!((at(1).z - r).abs() <= 1e-9, "contact equilibrium r = {} vs {r}", at(1).z);
    let area = 0.5 * 0.3 * 0.3;
    let shift = dp0 * area / (3.0 * ks);
    for k in 0..3 {
        let d = at(2 + k as u32) - tri_x[k];
        assert!((d - Vec3::new(shift, 0.0, 0.0)).norm() <= 1e-9, "vertex {k} moved {d}, want {shift} along the axis");
    }
    assert!(handle.report().aspiration_length > 0.4);

    // Patch: F over 3 anchored particles.
    let y = [Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.5, 2.0, 3.0), Vec3::new(1.0, 2.5, 3.0)];
    let mut sim = simulation(&y, 5);
    sim.add_contribution(Box::new(Anchors((0..3).map(|k| (5 + k as u32, y[k] + Vec3::repeat(CENTRE), ks)).collect()))).unwrap();
    let patch = PatchLoad::new(Vec3::zeros(), vec![0, 1, 2], 5).unwrap();
    let force = Vec3::new(3.0, -1.5, 0.6);
    patch.handle().set_force(force).unwrap();
    sim.add_contribution(Box::new(patch)).unwrap();
    let report = minimize_fire2(&mut sim, &Fire2::lammps(), 0.01, &StopCriteria { etol: 0.0, ftol, max_iterations: 100_000 }, |_| {}).unwrap();
    assert_eq!(report.reason, StopReason::ForceTolerance);
    let s = sim.state();
    let index = s.index_of_ids();
    for k in 0..3 {
        let d = s.x[index[5 + k] as usize] - (y[k] + Vec3::repeat(CENTRE));
        assert!((d - force / (3.0 * ks)).norm() <= 1e-9, "patch vertex {k} moved {d}");
    }
    // Energy at the minimum: springs ½ k |F/3k|² × 3 minus F·(x0 + F/3k) summed.
    let x_mean: Vec3 = y.iter().map(|q| q + Vec3::repeat(CENTRE)).sum::<Vec3>() / 3.0;
    let e = 1.5 * ks * (force / (3.0 * ks)).norm_squared() - force.dot(&(x_mean + force / (3.0 * ks)));
    assert!((report.energy - e).abs() <= 1e-9 * e.abs(), "energy {} vs {e}", report.energy);
    assert!(PatchLoad::new(Vec3::x(), vec![1, 1], 0).is_err());
}
