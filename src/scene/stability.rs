//! The timestep limit of the membrane viscosity's explicit update (docs/timestep.md).
//!
//! Both engines integrate the pair friction `F_D = −γT v_ij − γC (v_ij·e) e` of every membrane
//! edge explicitly, with the velocity Verlet of LAMMPS's `fix nve`: the force of step n is
//! computed from the half-step velocity, so a damped mode `dv/dt = −λ v` is multiplied by
//! `1 − λΔt` per step and grows, alternating in sign, once `λΔt > 2`. The damping rates of the
//! membrane are the eigenvalues of the edge-weighted graph Laplacian of `Γ = γT 1 + γC e e`
//! over the vertex mass; the largest is at most that of the isotropic Laplacian with weight
//! `(γT + γC)/m` on each edge (`e e ≤ 1`), about 9 (γT + γC)/m on a mesh of six edges per vertex
//! (the triangular lattice's largest Laplacian eigenvalue is 9 per unit weight). Measured on the
//! tank-treading scene (γT + γC = 85.9 per cytoskeleton edge, mass 1): stable at Δt = 2e-3
//! (λΔt ≈ 1.6 by this bound), a spring past full extension within 34 steps at 3e-3 (2.4) and
//! within 11 at 4e-3 (3.2); with the cytoskeleton viscosity a hundred times lower it runs at 4e-3.
//!
//! The rate is found by power iteration on the actual edges. The iteration approaches the
//! largest eigenvalue from below; [`ITERATIONS`] steps put it within about 2 % on the scenes'
//! meshes (the upper bound of the isotropic weight more than covers that).

use super::model::CellParams;
use crate::model::cell::Membrane;
use crate::model::params::MembraneViscosity;

/// Power iterations for the largest damping rate. Each costs one pass over the edges.
pub const ITERATIONS: usize = 200;

/// The explicit update is unstable at `λΔt > 2`.
pub const STABILITY_LIMIT: f64 = 2.0;

/// The largest eigenvalue of the Laplacian `L v_i = Σ_j w (v_i − v_j)` of `edges` over `n`
/// vertices with the same weight `w` on every edge (a rate: `w = (γT + γC)/m`); 0 without edges.
pub fn largest_damping_rate(n: usize, edges: &[[u32; 2]], weight: f64) -> f64 {
    if edges.is_empty() || n == 0 {
        return 0.0;
    }
    // A deterministic start with components along every mode: alternating signs excite the
    // fast (short-wavelength) end of the spectrum, the index-dependent magnitudes break symmetry.
    let mut v: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 } * (1.0 + (i % 7) as f64 / 7.0)).collect();
    let mut lv = vec![0.0; n];
    let mut rate = 0.0;
    for _ in 0..ITERATIONS {
        lv.iter_mut().for_each(|x| *x = 0.0);
        for &[i, j] in edges {
            let d = weight * (v[i as usize] - v[j as usize]);
            lv[i as usize] += d;
            lv[j as usize] -= d;
        }
        let vv: f64 = v.iter().map(|x| x * x).sum();
        let norm = lv.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm > 0.0) {
            return 0.0;
        }
        // The Rayleigh quotient of the current vector: a lower bound that rises to λ_max.
        rate = v.iter().zip(&lv).map(|(a, b)| a * b).sum::<f64>() / vv;
        v.iter_mut().zip(&lv).for_each(|(a, b)| *a = b / norm);
    }
    rate
}

/// One network's membrane viscosity: its name, edges and friction coefficients.
pub struct ViscousNetwork<'a> {
    pub name: &'static str,
    pub edges: &'a [[u32; 2]],
    pub gamma_t: f64,
    pub gamma_c: f64,
}

impl<'a> ViscousNetwork<'a> {
    pub fn of(name: &'static str, edges: &'a [[u32; 2]], v: &MembraneViscosity) -> ViscousNetwork<'a> {
        ViscousNetwork { name, edges, gamma_t: v.gamma_t, gamma_c: v.gamma_c }
    }

    /// The networks of a cell that carry membrane viscosity, with their parameters.
    pub fn of_cell(params: &'a CellParams, membrane: &'a Membrane) -> Vec<ViscousNetwork<'a>> {
        match params {
            CellParams::Two(p) => vec![
                ViscousNetwork::of("cytoskeleton", &membrane.cytoskeleton.edges, &p.cytoskeleton_viscosity),
                ViscousNetwork::of("bilayer", &membrane.bilayer.edges, &p.bilayer_viscosity),
            ],
            CellParams::One(p) => vec![ViscousNetwork::of("membrane", &membrane.combined.edges, &p.viscosity)],
        }
    }

    /// The network's fastest damping rate λ on vertices of mass `mass` (`n` membrane vertices).
    pub fn rate(&self, n: usize, mass: f64) -> f64 {
        largest_damping_rate(n, self.edges, (self.gamma_t + self.gamma_c) / mass)
    }
}

/// The largest Δt that keeps every network's explicit update stable, `2/λ` of the fastest, and
/// that network's name; `None` without viscous edges.
pub fn largest_stable_timestep(mass: f64, n: usize, networks: &[ViscousNetwork]) -> Option<(&'static str, f64)> {
    networks
        .iter()
        .map(|net| (net.name, net.rate(n, mass)))
        .filter(|(_, rate)| *rate > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(name, rate)| (name, STABILITY_LIMIT / rate))
}

/// Checks that `dt` keeps the explicit update of every network's viscosity stable (vertices of
/// mass `mass`, `n` membrane vertices); the error says which network, its rate and the largest Δt.
pub fn check_timestep(dt: f64, mass: f64, n: usize, networks: &[ViscousNetwork]) -> Result<(), String> {
    for net in networks {
        let rate = net.rate(n, mass);
        if rate * dt > STABILITY_LIMIT {
            return Err(format!(
                "Δt = {dt:e} τ' makes the explicit update of the {} viscosity unstable: its fastest \
                 damping rate is λ = {rate:.1} per τ' (γT + γC = {:.3} per edge, vertex mass {mass}), so \
                 λΔt = {:.2} > {STABILITY_LIMIT} and the fastest edge modes grow every step. Use \
                 run.dt ≤ {:.3e} (docs/timestep.md)",
                net.name,
                net.gamma_t + net.gamma_c,
                rate * dt,
                STABILITY_LIMIT / rate
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring of N (even) vertices: the Laplacian's eigenvalues are `2w (1 − cos 2πk/N)`, the
    /// largest `4w` at the alternating mode. The next is `4w cos²(π/N)`, so close that 200
    /// iterations leave the quotient about 2e-7 below.
    #[test]
    fn a_ring_has_the_analytic_largest_rate() {
        let n = 40;
        let edges: Vec<[u32; 2]> = (0..n).map(|i| [i as u32, ((i + 1) % n) as u32]).collect();
        let rate = largest_damping_rate(n, &edges, 3.0);
        assert!(rate <= 12.0 && rate > 12.0 * (1.0 - 1e-6), "rate {rate}");
    }

    /// A periodic triangular lattice (six neighbours): the largest eigenvalue is 9w, at the
    /// corner of the Brillouin zone (a 3-sublattice mode: 6 − 2(cos k1 + cos k2 + cos(k1+k2))
    /// with k1 = k2 = 2π/3).
    #[test]
    fn a_triangular_lattice_has_the_analytic_largest_rate() {
        let m = 12; // a multiple of 3 holds the zone-corner mode
        let id = |a: usize, b: usize| ((a % m) * m + (b % m)) as u32;
        let mut edges = Vec::new();
        for a in 0..m {
            for b in 0..m {
                edges.push([id(a, b), id(a + 1, b)]);
                edges.push([id(a, b), id(a, b + 1)]);
                edges.push([id(a, b), id(a + 1, b + 1)]);
            }
        }
        let rate = largest_damping_rate(m * m, &edges, 1.0);
        assert!((rate - 9.0).abs() < 0.05, "rate {rate}");
    }

    #[test]
    fn the_limit_names_the_network_and_the_largest_timestep() {
        let edges = [[0u32, 1u32]];
        // Two vertices: the relative mode decays at 2(γT + γC)/m = 2 · 30 = 60.
        let net = ViscousNetwork { name: "cytoskeleton", edges: &edges, gamma_t: 20.0, gamma_c: 10.0 };
        assert!(check_timestep(0.033, 1.0, 2, std::slice::from_ref(&net)).is_ok());
        let e = check_timestep(0.034, 1.0, 2, &[net]).unwrap_err();
        assert!(e.contains("cytoskeleton viscosity") && e.contains("λ = 60.0") && e.contains("3.333e-2"), "{e}");
        let slow = ViscousNetwork { name: "bilayer", edges: &edges, gamma_t: 1.0, gamma_c: 1.0 };
        let fast = ViscousNetwork { name: "cytoskeleton", edges: &edges, gamma_t: 20.0, gamma_c: 10.0 };
        let (name, dt) = largest_stable_timestep(1.0, 2, &[slow, fast]).unwrap();
        assert_eq!(name, "cytoskeleton");
        assert!((dt - 2.0 / 60.0).abs() < 1e-12, "{dt}");
    }
}
