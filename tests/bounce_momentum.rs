//! The membrane bounce-back's momentum exchange (src/kernels/bounce.rs, src/engine/bounce.rs):
//!
//! - one particle against one triangle of three free vertices of unequal masses, at rest and
//!   moving: velocities of the particle and the corners equal the hand computation from momentum
//!   conservation and the reversal of the relative velocity at the contact point; kinetic energy
//!   is conserved; against held corners it is the plain bounce-back `v' = 2u − v`;
//! - one particle falling onto a free cell through `MembraneBounceBack`: momentum and kinetic
//!   energy of the whole system conserved, the particle stays outside;
//! - fluid inside and around a free-floating cell in a periodic box with no forces at all (every
//!   DPD pair inert, no membrane terms), so that bounces are the only interaction: total linear
//!   momentum conserved to round-off over 300 steps and hundreds of bounces. (With the old rule,
//!   no reaction on the membrane, the same run's momentum drifts by O(1).)

use rbc::engine::bounce::{LeakPolicy, MembraneBounceBack};
use rbc::engine::fill::{fill, CellSurface, FluidFill};
use rbc::engine::{Boundary, Integrator, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::bounce::bounce_off_surface;
use rbc::kernels::dpd::{Dpd, DpdCoeffs};
use rbc::mesh::generate;
use rbc::model::cell::{CellKind, Membrane, Placement, ReferenceShape};
use rbc::Vec3;

/// A particle of mass 1 hits the triangle (0,0,0), (1,0,0), (0,1,0) (masses 1, 2, 4) translating
/// with velocity `u` over the step; returns (its velocity after, the corners' velocity changes,
/// the barycentric weights of the hit).
fn single_hit(u: Vec3, inverse_masses: [f64; 3]) -> (Vec3, [Vec3; 3], [f64; 3], Vec3) {
    let dt = 0.1;
    let old = [Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
    let new = old.map(|p| p + u * dt);
    let (p0, v) = (Vec3::new(0.25, 0.25, 0.1), Vec3::new(0.3, 0.0, -2.0));
    let p1 = p0 + v * dt;
    let b = bounce_off_surface(&p0, &p1, &v, 1.0, dt, &[[0, 1, 2]], &old, &new, &inverse_masses, |visit| visit(0)).expect("hits");
    let dv = [0, 1, 2].map(|k| b.reactions()[k] * inverse_masses[k]);
    (b.bounced.v, dv, b.weights, b.bounced.x)
}

#[test]
fn a_hit_on_three_free_vertices_gives_the_hand_computed_velocities() {
    let masses = [1.0, 2.0, 4.0];
    let inverse = masses.map(|m| 1.0 / m);
    for u in [Vec3::zeros(), Vec3::new(0.1, -0.2, 0.5)] {
        let (v_after, dv, w, x_after) = single_hit(u, inverse);
        // The particle comes down at 2 from z = 0.1 and the plane rises at u.z: they meet at
        // t = 0.1 / ((2 + u.z) Δt), Δt = 0.1; relative to the triangle the particle has moved
        // (0.3 − u.x, −u.y) t Δt in the plane from (0.25, 0.25), which gives the weights
        // (w_b, w_c) = (x, y), w_a = 1 − x − y.
        let t = 0.1 / ((2.0 + u.z) * 0.1);
        let (x, y) = (0.25 + (0.3 - u.x) * t * 0.1, 0.25 - u.y * t * 0.1);
        let w_hand = [1.0 - x - y, x, y];
        for k in 0..3 {
            assert!((w[k] - w_hand[k]).abs() < 1e-12, "weights {w:?}, by hand {w_hand:?}");
        }
        // Unknowns: the impulse J on the particle (mass 1). Momentum: the corners get −w_k J, so
        // Δv_k = −w_k J / m_k. Reversal at the contact point, whose velocity is u before and
        // u − J Σ w_k²/m_k after: (v + J) − (u − J Σ w_k²/m_k) = −(v − u), so
        // J = 2 (u − v) / (1 + Σ w_k²/m_k).
        let v = Vec3::new(0.3, 0.0, -2.0);
        let s: f64 = (0..3).map(|k| w_hand[k] * w_hand[k] / masses[k]).sum();
        let j = (u - v) * (2.0 / (1.0 + s));
        assert!((v_after - (v + j)).amax() < 1e-12, "particle {v_after:?}, by hand {:?}", v + j);
        for k in 0..3 {
            let by_hand = -j * (w_hand[k] / masses[k]);
            assert!((dv[k] - by_hand).amax() < 1e-12, "corner {k}: {:?}, by hand {by_hand:?}", dv[k]);
        }
        // Conservation: momentum exactly, kinetic energy too (corners moving at u before).
        let momentum = v_after + (0..3).map(|k| (u + dv[k]) * masses[k]).sum::<Vec3>();
        let momentum_before = v + u * masses.iter().sum::<f64>();
        assert!((momentum - momentum_before).amax() < 1e-14, "{momentum:?} vs {momentum_before:?}");
        let ke = |p: &Vec3, c: [Vec3; 3]| 0.5 * p.norm_squared() + (0..3).map(|k| 0.5 * masses[k] * c[k].norm_squared()).sum::<f64>();
        let (before, after) = (ke(&v, [u; 3]), ke(&v_after, dv.map(|d| u + d)));
        assert!((after - before).abs() < 1e-13 * before, "kinetic energy {before} -> {after}");
        // The rest of the step from the hit point with the new velocity: still above the plane.
        let hit = Vec3::new(0.25, 0.25, 0.1) + v * (t * 0.1);
        assert!((x_after - (hit + v_after * ((1.0 - t) * 0.1))).amax() < 1e-12);
        assert!(x_after.z > u.z * 0.1, "{x_after:?} is behind the triangle");
    }
    // Held corners (inverse mass 0) take nothing; the particle gets v' = 2u − v.
    let u = Vec3::new(0.1, -0.2, 0.5);
    let (v_after, dv, _, _) = single_hit(u, [0.0; 3]);
    assert!((v_after - (u * 2.0 - Vec3::new(0.3, 0.0, -2.0))).amax() < 1e-14, "{v_after:?}");
    assert!(dv.iter().all(|d| *d == Vec3::zeros()));
}

fn momentum(s: &State) -> Vec3 {
    (0..s.len()).map(|i| s.v[i] * s.masses[s.types[i] as usize]).sum()
}

fn kinetic_energy(s: &State) -> f64 {
    (0..s.len()).map(|i| 0.5 * s.masses[s.types[i] as usize] * s.v[i].norm_squared()).sum()
}

#[test]
fn a_particle_falling_onto_a_free_cell_conserves_momentum_and_energy() {
    // A small spherical cell (membrane mass 3) rising at 0.5; an outer particle (mass 1) falls
    // onto its top at 2.
    let shape = ReferenceShape::new(generate::sphere(12, 1.0).unwrap()).unwrap();
    let mut m = Membrane::new();
    let centre = Vec3::repeat(5.0);
    m.add_cell(&shape, CellKind::OneComponent, Placement::at(centre)).unwrap();
    let sim_box = SimBox::cube(10.0).unwrap();
    let (dt, up, fall) = (0.1, Vec3::new(0.0, 0.0, 0.5), Vec3::new(0.2, 0.0, -2.0));
    let mut state = State::new(vec![3.0, 1.0, 1.0]);
    for (k, &x) in m.positions.iter().enumerate() {
        state.push(Particle { x, v: up, kind: 0, id: k as u32, molecule: 1, frozen: false });
    }
    let top = m.positions.iter().copied().fold(centre, |a, b| if b.z > a.z { b } else { a });
    state.push(Particle { x: top + Vec3::new(0.0, 0.0, 0.05), v: fall, kind: 2, id: 99, molecule: 0, frozen: false });
    let (p_before, ke_before) = (momentum(&state), kinetic_energy(&state));
    let mut bb = MembraneBounceBack::new(&m, 0, 1, 2, 1, LeakPolicy::Error).unwrap();
    bb.reordered(&state);
    bb.before_drift(&state, &sim_box, 1, dt).unwrap();
    for i in 0..state.len() {
        let vi = state.v[i];
        state.x[i] += vi * dt;
    }
    bb.after_drift(&mut state, &sim_box, 1, dt).unwrap();
    assert_eq!(bb.report().lock().unwrap().reflections, 1);
    let fluid = state.len() - 1;
    let (p_after, ke_after) = (momentum(&state), kinetic_energy(&state));
    assert!((p_after - p_before).amax() < 1e-13, "momentum {p_before:?} -> {p_after:?}");
    assert!((ke_after - ke_before).abs() < 1e-12 * ke_before, "kinetic energy {ke_before} -> {ke_after}");
    // The particle went back up relative to the cell, the cell's top got pushed down.
    assert!(state.v[fluid].z > up.z, "{:?}", state.v[fluid]);
    assert!(state.v[..fluid].iter().any(|v| v.z < up.z));
    let surf = &CellSurface::of_membrane(&m)[0];
    let xm: Vec<Vec3> = state.x[..fluid].to_vec();
    assert!(!surf.contains(&xm, &surf.frame(&xm), &state.x[fluid]), "the particle got inside");
}

/// A free Nv = 500 two-component cell drifting and swelling in ρ = 3 fluid (inner and outer),
/// membrane mass 2, fluid masses 1 (inner) and 1.5 (outer), no forces of any kind.
/// Returns the total momentum before and after, the sum of `m |v|` before (the scale of the
/// momentum sum's round-off), the kinetic energy before and after, bounces and leaked particles.
fn free_cell_in_inert_fluid(steps: u64) -> (Vec3, Vec3, f64, f64, f64, u64, u64) {
    let side = 12.0;
    let nv = 500;
    let shape = ReferenceShape::new(generate::biconcave(nv).unwrap()).unwrap();
    let centre = Vec3::repeat(side / 2.0);
    let mut m = Membrane::new();
    m.add_cell(&shape, CellKind::TwoComponent, Placement::at(centre)).unwrap();
    let sim_box = SimBox::cube(side).unwrap();
    let masses = vec![2.0, 2.0, 1.0, 1.5];
    let spec = FluidFill { density: 3.0, shell: 0.1, inner_type: 2, outer_type: 3, kbt: 1.0, first_id: 2 * nv as u32, seed: 8 };
    let fluid = fill(&sim_box, &m, &m.positions, &masses, &spec).unwrap();
    let mut state = State::new(masses);
    for (k, &x) in m.positions.iter().enumerate() {
        // Drift and swelling; the reactions deform the cell, but (no forces) nothing restores
        // it. A random jitter of the vertices on top folds the free membrane over itself within
        // a time unit, and a particle bounced off one sheet of a fold can cross the other in the
        // same step (a particle is bounced once per surface per step).
        let v = Vec3::new(0.6, 0.2, 0.0) + (x - centre) * 0.1;
        state.push(Particle { x, v, kind: (k >= nv) as u32, id: k as u32, molecule: 1, frozen: false });
    }
    for p in fluid {
        state.push(p);
    }
    let inert = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 1.0 };
    let entries: Vec<_> = (0..4).flat_map(|i| (i..4).map(move |j| (i, j, inert))).collect();
    let dpd = Dpd::new(1.0, 4, &entries).unwrap();
    let (p0, ke0) = (momentum(&state), kinetic_energy(&state));
    let scale: f64 = (0..state.len()).map(|i| state.masses[state.types[i] as usize] * state.v[i].norm()).sum();
    let settings = Settings { dt: 0.005, seed: 1, skin: 0.3, integrator: Integrator::VelocityVerlet, threads: 1 };
    let mut sim = Simulation::new(state, sim_box, dpd, settings).unwrap();
    let bb = MembraneBounceBack::new(&m, 0, 2, 3, 50, LeakPolicy::Count).unwrap();
    let report = bb.report();
    sim.add_boundary(Box::new(bb));
    sim.run(steps, 0, |_, _| {}).unwrap();
    let r = *report.lock().unwrap();
    let s = sim.state();
    (p0, momentum(s), scale, ke0, kinetic_energy(s), r.reflections, r.leaked)
}

#[test]
fn fluid_and_a_free_cell_without_forces_conserve_linear_momentum() {
    let (p0, p1, scale, ke0, ke1, reflections, leaked) = free_cell_in_inert_fluid(300);
    let drift = (p1 - p0).amax();
    eprintln!(
        "300 steps: {reflections} bounces, momentum {p0:?} -> {p1:?} (drift {drift:e}, sum of m|v| {scale:.0}), \
         KE {ke0} -> {ke1}, leaked {leaked}"
    );
    assert!(reflections > 300, "only {reflections} bounces: the test would be weak");
    assert!(p0.amax() > 1.0, "the cell's drift gives the system momentum {p0:?}");
    // Round-off: each step's momentum is a sum of ~10^4 terms; the old rule (no reaction)
    // drifts by ~10^3 here.
    assert!(drift < 1e-13 * scale, "total momentum drifted by {drift:e} over {reflections} bounces");
}
