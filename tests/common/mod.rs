//! Shared test support: deformed cell meshes, force checks against finite differences of the
//! energy, conservation checks, and a small velocity-Verlet loop with block-averaged
//! statistics for equipartition tests, and the radial distribution function of a fluid with the
//! checks of standard DPD water's structure. Each integration test includes it with `mod common;`
//! and uses only what it needs.
#![allow(dead_code)]

use rand::{rngs::StdRng, Rng, SeedableRng};
use rbc::engine::{SimBox, State};
use rbc::mesh::{generate, Mesh, Topology};
use rbc::Vec3;

/// The biconcave cell with `nv` vertices and its topology.
pub fn cell(nv: usize) -> (Mesh, Topology) {
    let mesh = generate::biconcave(nv).expect("biconcave mesh");
    let topo = mesh.validate().expect("valid mesh");
    (mesh, topo)
}

/// Mean edge length of a mesh.
pub fn mean_edge(mesh: &Mesh, topo: &Topology) -> f64 {
    topo.edges
        .iter()
        .map(|e| (mesh.vertices[e[1] as usize] - mesh.vertices[e[0] as usize]).norm())
        .sum::<f64>()
        / topo.edges.len() as f64
}

/// A uniformly random point in the ball of radius `r`.
pub fn random_in_ball(rng: &mut StdRng, r: f64) -> Vec3 {
    loop {
        let p = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        if p.norm_squared() <= 1.0 {
            return p * r;
        }
    }
}

/// The biconcave cell with every vertex displaced uniformly within a ball of radius
/// `amplitude × mean edge length` (seeded). Returns the deformed mesh (same triangles) and the
/// topology of the undeformed one.
pub fn deformed_cell(nv: usize, seed: u64, amplitude: f64) -> (Mesh, Topology) {
    let (mut mesh, topo) = cell(nv);
    let r = amplitude * mean_edge(&mesh, &topo);
    let mut rng = StdRng::seed_from_u64(seed);
    for p in &mut mesh.vertices {
        *p += random_in_ball(&mut rng, r);
    }
    (mesh, topo)
}

/// Checks `forces` against the central finite difference `-(E(x + h e_k) - E(x - h e_k)) / 2h`
/// of `energy` on every coordinate. The error is measured relative to the largest force
/// component; panics with the worst component if it exceeds `tol`. Returns the error.
pub fn assert_forces_match_fd(
    x: &[Vec3],
    forces: &[Vec3],
    mut energy: impl FnMut(&[Vec3]) -> f64,
    h: f64,
    tol: f64,
) -> f64 {
    let scale = forces.iter().flat_map(|f| f.iter()).fold(0.0f64, |m, c| m.max(c.abs()));
    assert!(scale > 0.0, "all forces are zero: the check would be vacuous");
    let mut y = x.to_vec();
    let (mut worst, mut at) = (0.0f64, (0, 0, 0.0, 0.0));
    for i in 0..x.len() {
        for k in 0..3 {
            y[i][k] = x[i][k] + h;
            let ep = energy(&y);
            y[i][k] = x[i][k] - h;
            let em = energy(&y);
            y[i][k] = x[i][k];
            let fd = -(ep - em) / (2.0 * h);
            let err = (fd - forces[i][k]).abs() / scale;
            if err > worst {
                (worst, at) = (err, (i, k, forces[i][k], fd));
            }
        }
    }
    assert!(
        worst <= tol,
        "force on vertex {} component {} is {:.12e}, finite difference {:.12e}: relative error {worst:.3e} > {tol:.1e}",
        at.0, at.1, at.2, at.3
    );
    worst
}

/// Total force and torque about the origin, each divided by its natural scale
/// (`Σ|f|` and `Σ|x||f|`), so round-off gives ~1e-15.
pub fn relative_net_force_and_torque(x: &[Vec3], f: &[Vec3]) -> (f64, f64) {
    let net: Vec3 = f.iter().sum();
    let torque: Vec3 = x.iter().zip(f).map(|(r, f)| r.cross(f)).sum();
    let fscale: f64 = f.iter().map(|f| f.norm()).sum();
    let tscale: f64 = x.iter().zip(f).map(|(r, f)| r.norm() * f.norm()).sum();
    (net.norm() / fscale, torque.norm() / tscale)
}

/// Velocity Verlet in LAMMPS's order (half kick, drift, forces with the half-kicked
/// velocities, half kick), unit masses. `force(step, x, v, f)` fills `f` (zeroed before);
/// `observe(step, x, v)` sees the state after each full step.
pub fn velocity_verlet(
    x: &mut [Vec3],
    v: &mut [Vec3],
    dt: f64,
    steps: u64,
    mut force: impl FnMut(u64, &[Vec3], &[Vec3], &mut [Vec3]),
    mut observe: impl FnMut(u64, &[Vec3], &[Vec3]),
) {
    let mut f = vec![Vec3::zeros(); x.len()];
    force(0, x, v, &mut f);
    for step in 1..=steps {
        for ((xi, vi), fi) in x.iter_mut().zip(v.iter_mut()).zip(&f) {
            *vi += fi * (0.5 * dt);
            *xi += *vi * dt;
        }
        f.iter_mut().for_each(|fi| *fi = Vec3::zeros());
        force(step, x, v, &mut f);
        for (vi, fi) in v.iter_mut().zip(&f) {
            *vi += fi * (0.5 * dt);
        }
        observe(step, x, v);
    }
}

/// Mean of a correlated time series and its standard error from `blocks` block averages
/// (blocks must be longer than the correlation time for the error to be honest).
pub fn block_mean(samples: &[f64], blocks: usize) -> (f64, f64) {
    let n = samples.len() / blocks;
    assert!(n > 1, "too few samples for {blocks} blocks");
    let means: Vec<f64> = (0..blocks).map(|b| samples[b * n..(b + 1) * n].iter().sum::<f64>() / n as f64).collect();
    let mean = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    (mean, (var / blocks as f64).sqrt())
}

/// Adds one sample of g(r) on `bins` bins of [0, `r_max`) to `g`: brute force over all pairs
/// (minimum image; the box must be longer than twice `r_max`), each bin's pair count divided by
/// the ideal-gas count `N ρ V_shell / 2`.
pub fn radial_distribution(state: &State, sim_box: &SimBox, r_max: f64, bins: usize, g: &mut [f64]) {
    let n = state.len();
    let dr = r_max / bins as f64;
    let density = n as f64 / sim_box.volume();
    for i in 0..n {
        for j in i + 1..n {
            let r2 = sim_box.minimum_image(&(state.x[j] - state.x[i])).norm_squared();
            if r2 < r_max * r_max {
                let r = r2.sqrt();
                let b = (r / dr) as usize;
                let shell = 4.0 / 3.0 * std::f64::consts::PI * (((b + 1) as f64 * dr).powi(3) - (b as f64 * dr).powi(3));
                g[b] += 2.0 / (n as f64 * density * shell);
            }
        }
    }
}

/// The structure of standard DPD water (a = 25, ρ = 3, kBT = 1; Groot & Warren, J. Chem. Phys.
/// 107, 4423 (1997), Fig. 4): one broad first peak inside the cutoff (near r ≈ 0.85, height
/// ≈ 1.1–1.2) and a soft core through which particles overlap. `r` are the bin centres, from
/// 0 in equal steps. Returns the peak's position and height.
pub fn assert_dpd_water_structure(r: &[f64], g: &[f64], what: &str) -> (f64, f64) {
    let peak = (0..g.len()).max_by(|&a, &b| g[a].total_cmp(&g[b])).unwrap();
    assert!(r[peak] > 0.7 && r[peak] < 1.0, "{what}: first peak at r = {}", r[peak]);
    assert!(g[peak] > 1.02 && g[peak] < 1.3, "{what}: first peak height {}", g[peak]);
    let g_overlap = g[(0.375 / (r[1] - r[0])) as usize];
    assert!(g_overlap > 0.1 && g_overlap < 0.6, "{what}: soft core: particles overlap, g(0.375) = {g_overlap}");
    (r[peak], g[peak])
}
