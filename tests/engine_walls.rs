//! Walls and body forces in the native engine: bounce-back kinematics against the exact
//! reflection, parameter errors, Couette flow between sliding walls (linear profile of slope
//! 2U/H, no slip, flat density, no particle escaping), body forces, and the reverse-Poiseuille
//! viscosity (profile a parabola, two estimates of η that agree).

use rbc::engine::flow::{polyfit, Profile, ReversePoiseuille};
use rbc::engine::walls::{freeze_wall_layers, BodyForce, Channel, LayerFluid, Slab, Wall, WallBounceBack, WallLayers};
use rbc::engine::{Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::dpd::{Dpd, DpdCoeffs};
use rbc::Vec3;

const WATER: DpdCoeffs = DpdCoeffs { a: 25.0, gamma: 4.5, rc: 1.0, s: 1.0 };

fn water() -> Dpd {
    Dpd::new(1.0, 1, &[(0, 0, WATER)]).unwrap()
}

fn wall(position: f64, ux: f64) -> Wall {
    Wall { position, velocity: Vec3::new(ux, 0.0, 0.0) }
}

fn closed_z(lx: f64, ly: f64, lz: f64) -> SimBox {
    SimBox::new(Vec3::zeros(), Vec3::new(lx, ly, lz), [true, true, false]).unwrap()
}

#[test]
fn bad_walls_and_forces_are_rejected() {
    let b = closed_z(4.0, 4.0, 8.0);
    let err = |r: Result<Channel, rbc::engine::EngineError>| r.unwrap_err().to_string();
    assert!(err(Channel::new(&b, 0, wall(1.0, 0.0), wall(7.0, 0.0))).contains("periodic along x"));
    assert!(err(Channel::new(&b, 3, wall(1.0, 0.0), wall(7.0, 0.0))).contains("axis 3"));
    assert!(err(Channel::new(&b, 2, wall(-0.5, 0.0), wall(7.0, 0.0))).contains("lower wall at z = -0.5 is outside the box"));
    assert!(err(Channel::new(&b, 2, wall(1.0, 0.0), wall(8.5, 0.0))).contains("upper wall at z = 8.5 is outside"));
    assert!(err(Channel::new(&b, 2, wall(5.0, 0.0), wall(3.0, 0.0))).contains("not below"));
    let pushing = Wall { position: 1.0, velocity: Vec3::new(0.0, 0.0, 0.1) };
    assert!(err(Channel::new(&b, 2, pushing, wall(7.0, 0.0))).contains("normal component"));
    let nan = Wall { position: 1.0, velocity: Vec3::new(f64::NAN, 0.0, 0.0) };
    assert!(err(Channel::new(&b, 2, nan, wall(7.0, 0.0))).contains("not finite"));

    let ch = Channel::new(&b, 2, wall(1.0, 0.0), wall(7.5, 0.0)).unwrap();
    let mut s = State::random_fluid(&b, 100, 0, vec![1.0], 1.0, 1).unwrap();
    let layers = |thickness, density, kind| WallLayers { thickness, rc: 1.0, density, kind, seed: 1, equilibrate: None };
    let mut e = |l: WallLayers| freeze_wall_layers(&mut s, &b, &ch, &l).unwrap_err().to_string();
    assert!(e(layers(0.8, 3.0, 0)).contains("thickness 0.8 must be at least the cutoff rc = 1"));
    assert!(e(layers(1.0, 3.0, 0)).contains("only 0.5 between the upper wall"));
    assert!(e(layers(1.0, 0.0, 0)).contains("density 0 must be positive"));
    assert!(e(layers(1.0, 3.0, 1)).contains("type 1 has no mass"));

    assert!(BodyForce::new(Vec3::new(f64::INFINITY, 0.0, 0.0), vec![0], None).is_err());
    assert!(BodyForce::new(Vec3::x(), vec![], None).unwrap_err().to_string().contains("no particle type"));
    let empty = Slab { axis: 2, lo: 3.0, hi: 3.0 };
    assert!(BodyForce::new(Vec3::x(), vec![0], Some(empty)).unwrap_err().to_string().contains("empty"));
    assert!(BodyForce::reverse_poiseuille(&b, 2, 2, 0.1, vec![0]).is_err());
}

/// One particle, no neighbours, no force: it crosses the sliding upper wall during a step and
/// must come back as the exact bounce-back off the wall prescribes.
#[test]
fn a_crossing_particle_is_bounced_back_relative_to_the_sliding_wall() {
    let b = closed_z(10.0, 10.0, 10.0);
    let (u, dt) = (0.7, 0.1);
    let ch = Channel::new(&b, 2, wall(2.0, -u), wall(8.0, u)).unwrap();
    let (x0, v0) = (Vec3::new(5.0, 5.0, 7.95), Vec3::new(0.2, -0.3, 1.5));
    let mut state = State::new(vec![1.0]);
    state.push(Particle { x: x0, v: v0, kind: 0, id: 0, molecule: 0, frozen: false });
    let settings = Settings { dt, ..Settings::default() };
    let mut sim = Simulation::new(state, b, water(), settings).unwrap();
    sim.add_boundary(Box::new(WallBounceBack::new(ch)));
    sim.proceed(1, 0, |_, _| {}).unwrap();
    // By hand: it reaches z = 8 after t* = 0.05/1.5, then moves with 2U − v for Δt − t*.
    let t_star = 0.05 / 1.5;
    let v_back = Vec3::new(2.0 * u - 0.2, 0.3, -1.5);
    let expected = x0 + v0 * t_star + v_back * (dt - t_star);
    let s = sim.state();
    assert!((s.x[0] - expected).norm() < 1e-12, "{:?} vs {expected:?}", s.x[0]);
    assert!((s.v[0] - v_back).norm() < 1e-12, "{:?} vs {v_back:?}", s.v[0]);
    assert!(s.x[0].z < 8.0);
}

/// A mobile particle outside the channel is a state error, not silently moved.
#[test]
fn a_mobile_particle_outside_the_channel_is_an_error() {
    let b = closed_z(10.0, 10.0, 10.0);
    let ch = Channel::new(&b, 2, wall(2.0, 0.0), wall(8.0, 0.0)).unwrap();
    let mut state = State::new(vec![1.0]);
    state.push(Particle { x: Vec3::new(5.0, 5.0, 9.0), v: Vec3::zeros(), kind: 0, id: 42, molecule: 0, frozen: false });
    let mut sim = Simulation::new(state, b, water(), Settings::default()).unwrap();
    sim.add_boundary(Box::new(WallBounceBack::new(ch)));
    let e = sim.proceed(1, 0, |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("particle id 42 was already outside the channel"), "{e}");
}

#[test]
fn body_force_pushes_only_the_chosen_types_inside_its_slab() {
    let b = SimBox::cube(6.0).unwrap();
    let mut state = State::new(vec![1.0, 2.0]);
    let spots = [(1.0, 0, false), (2.0, 1, false), (4.0, 0, false), (1.5, 0, true)];
    for (id, &(z, kind, frozen)) in spots.iter().enumerate() {
        let x = Vec3::new(1.0 + 1.5 * id as f64, 3.0, z);
        state.push(Particle { x, v: Vec3::zeros(), kind, id: id as u32, molecule: 0, frozen });
    }
    let free = Dpd::new(1.0, 2, &[(0, 0, WATER), (1, 1, WATER), (0, 1, DpdCoeffs { a: 0.0, gamma: 0.0, ..WATER })]).unwrap();
    let mut sim = Simulation::new(state, b, Dpd::clone(&free), Settings { dt: 0.01, ..Settings::default() }).unwrap();
    let g = Vec3::new(0.3, 0.0, -0.1);
    sim.add_contribution(Box::new(BodyForce::new(g, vec![0], Some(Slab { axis: 2, lo: 0.0, hi: 3.0 })).unwrap())).unwrap();
    // Only id 0 (type 0, mobile, z = 1 in the slab) feels it.
    let s = sim.state();
    let map = s.index_of_ids();
    let f = |id: usize| s.f[map[id] as usize];
    assert!((f(0) - g).norm() < 1e-12, "{:?}", f(0));
    assert!(f(1).norm() == 0.0 && f(2).norm() == 0.0, "{:?} {:?}", f(1), f(2));
}

/// Water between walls at z = 1.5 and 7.5 (H = 6) sliding at ∓U along x, 1 rc of frozen
/// water beyond each. The profile starts linear and, if the walls did not impose exactly that
/// profile, would relax within H²/(π²ν) ≈ 12 time units (ν ≈ 0.3); 10 time units are run
/// first, 20 measured. Checks: fitted slope 2U/H within 5 %, the line's value at each
/// wall its velocity within 3σ plus 3 % of U (no slip; the long run resolves a slip length of
/// about 0.07, docs/engine.md), the density of every 0.5-wide bin within 10 % of the mean, and
/// no mobile particle outside the walls after any step.
#[test]
fn couette_flow_is_linear_with_no_slip_and_a_flat_density() {
    couette(5.0, 1000, 2000, 9, 0.10)
}

/// Same, bigger and longer, and the density flat within 3 % (a wall layer only as dense as
/// one random sample of the fluid left the bin at the upper wall 9.8 % low here):
/// `cargo test --release --test engine_walls -- --ignored --nocapture long_couette`.
#[test]
#[ignore]
fn long_couette() {
    couette(8.0, 3000, 20_000, 21, 0.03)
}

/// `flat`: the largest relative deviation of a bin's density from the mean.
fn couette(side: f64, equilibration: u64, steps: u64, seed: u64, flat: f64) {
    let (lo, hi, u, layer) = (1.5, 7.5, 1.0, 1.0);
    let periodic = SimBox::new(Vec3::zeros(), Vec3::new(side, side, hi + lo), [true; 3]).unwrap();
    let n = (3.0 * periodic.volume()).round() as usize;
    // Equilibrate the filling in a periodic box so the wall layers carry the fluid's structure.
    let state = State::random_fluid(&periodic, n, 0, vec![1.0], 1.0, seed).unwrap();
    let settings = Settings { dt: 0.01, seed: seed as u32, threads: 2, ..Settings::default() };
    let mut sim = Simulation::new(state, periodic, water(), settings).unwrap();
    sim.proceed(300, 0, |_, _| {}).unwrap();
    let mut state = sim.state().clone();

    let b = closed_z(side, side, hi + lo);
    let ch = Channel::new(&b, 2, wall(lo, -u), wall(hi, u)).unwrap();
    let layers = WallLayers { thickness: layer, rc: 1.0, density: 3.0, kind: 0, seed, equilibrate: None };
    let frozen = freeze_wall_layers(&mut state, &b, &ch, &layers).unwrap();
    // Both layers at exactly the fluid's density: 1.5 deep, 15 slabs of rc/10 each.
    assert_eq!(frozen, 2 * 15 * (3.0 * side * side * 0.1f64).round() as usize);
    let shear = 2.0 * u / (hi - lo);
    for i in 0..state.len() {
        if !state.frozen[i] {
            state.v[i].x += -u + shear * (state.x[i].z - lo);
        }
    }
    let mut sim = Simulation::new(state, b, water(), settings).unwrap();
    sim.add_boundary(Box::new(WallBounceBack::new(ch)));
    let mut escaped = None;
    let mut check = |s: &State| {
        for i in 0..s.len() {
            if !s.frozen[i] && !(lo..=hi).contains(&s.x[i].z) && escaped.is_none() {
                escaped = Some((s.ids[i], s.x[i]));
            }
        }
    };
    sim.proceed(equilibration, 1, |_, s| check(s)).unwrap();
    let bins = 12;
    let mut profile = Profile::new(&b, 2, lo, hi, bins, 0).unwrap();
    // Four blocks, each fitted on its own, for honest error bars.
    let mut slopes = vec![];
    let mut at_lo = vec![];
    let mut at_hi = vec![];
    for _ in 0..4 {
        let mut block = Profile::new(&b, 2, lo, hi, bins, 0).unwrap();
        for step in 0..steps / 4 {
            sim.proceed(1, 0, |_, _| {}).unwrap();
            check(sim.state());
            if step % 10 == 0 {
                block.sample(sim.state(), &b);
                profile.sample(sim.state(), &b);
            }
        }
        let c = polyfit(&block.centers(), &block.velocity(), 1).unwrap();
        slopes.push(c[1]);
        at_lo.push(c[0] + c[1] * lo);
        at_hi.push(c[0] + c[1] * hi);
    }
    assert_eq!(escaped, None, "a mobile particle left the channel");
    let (slope, slope_err) = rbc::engine::flow::mean_and_error(&slopes);
    let (v_lo, v_lo_err) = rbc::engine::flow::mean_and_error(&at_lo);
    let (v_hi, v_hi_err) = rbc::engine::flow::mean_and_error(&at_hi);
    let density = profile.density();
    let mean_density = density.iter().sum::<f64>() / bins as f64;
    println!("slope {slope:.4} ± {slope_err:.4} (2U/H = {shear:.4}); v(lo) = {v_lo:.4} ± {v_lo_err:.4}, v(hi) = {v_hi:.4} ± {v_hi_err:.4}");
    println!("v(z) = {:?}", profile.velocity().iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>());
    println!("ρ(z) = {:?}", density.iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>());
    assert!((slope - shear).abs() < 0.05 * shear, "slope {slope} ± {slope_err}, 2U/H = {shear}");
    assert!((v_lo + u).abs() < 3.0 * v_lo_err + 0.03 * u, "slip at the lower wall: {v_lo} ± {v_lo_err} vs {}", -u);
    assert!((v_hi - u).abs() < 3.0 * v_hi_err + 0.03 * u, "slip at the upper wall: {v_hi} ± {v_hi_err} vs {u}");
    for (z, r) in profile.centers().iter().zip(&density) {
        assert!((r / mean_density - 1.0).abs() < flat, "density {r} at z = {z}, mean {mean_density}");
    }
}

/// Reverse Poiseuille in a 5 × 5 × 10 box of water: the folded profile is a parabola (a
/// quartic fit adds nothing significant) and the two estimates of η (curvature and v_max)
/// agree within their errors. The production measurement is `rbc viscosity` (docs/viscosity.md).
#[test]
fn reverse_poiseuille_profile_is_a_parabola() {
    let m = ReversePoiseuille {
        coeffs: WATER,
        density: 3.0,
        kbt: 1.0,
        edges: [5.0, 5.0, 10.0],
        g: 0.1,
        dt: 0.01,
        equilibration: 1500,
        blocks: 4,
        block_steps: 750,
        sample_every: 10,
        bins_per_half: 10,
        seed: 3,
        threads: 2,
    }
    .run()
    .unwrap();
    println!("η = {:.4} ± {:.4}, from v_max {:.4} ± {:.4}, v_max {:.3}, T {:.4}", m.eta, m.eta_error, m.eta_from_vmax, m.eta_from_vmax_error, m.v_max, m.temperature);
    let (diff, err) = (m.eta - m.eta_from_vmax, (m.eta_error.powi(2) + m.eta_from_vmax_error.powi(2)).sqrt());
    assert!(diff.abs() < 3.0 * err + 0.02 * m.eta, "curvature and v_max estimates differ: {diff} ± {err}");
    // The parabola explains the profile: the residual is at the noise level.
    let c = polyfit(&m.z, &m.v, 2).unwrap();
    let rms = (m.z.iter().zip(&m.v).map(|(z, v)| (v - (c[0] + c[1] * z + c[2] * z * z)).powi(2)).sum::<f64>() / m.z.len() as f64).sqrt();
    println!("parabola rms residual {rms:.4}, v_max {:.3}", m.v_max);
    assert!(rms < 0.05 * m.v_max, "profile is not a parabola: rms residual {rms}");
    assert!(m.eta > 0.0 && m.eta_error < 0.1 * m.eta);
}

/// A random (ideal-gas) filling frozen as wall layers lets the fluid press against the wall:
/// about 1.5 times the bulk density within 0.1 rc of it. Layers made of an equilibrated tile
/// (`LayerFluid`) carry the fluid's structure and leave about 1.03 there.
#[test]
fn equilibrated_wall_layers_keep_the_fluid_from_piling_up_at_the_walls() {
    let contact = |equilibrate: Option<LayerFluid>| {
        let (side, lo, hi) = (6.0, 1.0, 7.0);
        let b = closed_z(side, side, hi + lo);
        let n = (3.0 * b.volume()).round() as usize;
        let mut state = State::random_fluid(&b, n, 0, vec![1.0], 1.0, 4).unwrap();
        let ch = Channel::new(&b, 2, wall(lo, 0.0), wall(hi, 0.0)).unwrap();
        let layers = WallLayers { thickness: 1.0, rc: 1.0, density: 3.0, kind: 0, seed: 4, equilibrate };
        freeze_wall_layers(&mut state, &b, &ch, &layers).unwrap();
        let settings = Settings { dt: 0.01, seed: 4, threads: 2, ..Settings::default() };
        let mut sim = Simulation::new(state, b, water(), settings).unwrap();
        sim.add_boundary(Box::new(WallBounceBack::new(ch)));
        sim.proceed(1000, 0, |_, _| {}).unwrap();
        let (mut count, samples) = (0usize, 400);
        for _ in 0..samples {
            sim.proceed(5, 0, |_, _| {}).unwrap();
            let s = sim.state();
            count += (0..s.len()).filter(|&i| !s.frozen[i] && (s.x[i].z - lo < 0.1 || hi - s.x[i].z < 0.1)).count();
        }
        count as f64 / (samples as f64 * 2.0 * side * side * 0.1) / 3.0
    };
    let random = contact(None);
    let equilibrated = contact(Some(LayerFluid { repulsion: 25.0, s: 1.0, kbt: 1.0 }));
    println!("contact density / bulk: random layers {random:.3}, equilibrated {equilibrated:.3}");
    assert!(random > 1.35, "random layers: {random}");
    assert!(equilibrated > 0.95 && equilibrated < 1.15, "equilibrated layers: {equilibrated}");
}
