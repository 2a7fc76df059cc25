//! Membrane terms, fluid filling, side tests and bounce-back in the native engine.
//!
//! Lengths: the paper's tank-treading units (1 model length = 1 µm), so the generated meshes
//! are already in model units.

mod common;

use rand::{rngs::StdRng, seq::SliceRandom, Rng, SeedableRng};
use rbc::engine::bounce::{crossing, LeakPolicy, MembraneBounceBack};
use rbc::engine::fill::{winding_number, CellSurface};
use rbc::engine::membrane::{MembraneForces, MembraneTerms};
use rbc::engine::{Boundary, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::coupling::{dissipative, elastic, Coupling, CouplingMap, Reaction};
use rbc::kernels::dpd::{Dpd, DpdCoeffs};
use rbc::kernels::{area, bending, spring, viscosity, volume};
use rbc::mesh::{generate, Topology};
use rbc::model::cell::{CellKind, Membrane, Placement, ReferenceShape};
use rbc::model::params::{Geometry, TwoComponent, TwoComponentInputs};
use rbc::model::units::{UnitMatch, Units};
use rbc::scene::model::types;
use rbc::scene::native::{self, Event};
use rbc::scene::{Model, SourcedScene, BUILTIN};
use rbc::Vec3;

const SIDE: f64 = 14.0;

fn params(shape: &ReferenceShape) -> TwoComponent {
    let units = Units::new(UnitMatch::paper_tank_treading()).unwrap();
    let mean_l0 = shape.edge_length.iter().sum::<f64>() / shape.edge_length.len() as f64;
    TwoComponent::derive(&TwoComponentInputs::default(), &units, Geometry { mean_l0, nv: Some(shape.nv()) }).unwrap()
}

/// A two-component biconcave cell at the box centre, cytoskeleton displaced by `jitter`
/// (mean-edge fraction) so that every term has a non-zero force.
fn cell(nv: usize, jitter: f64, seed: u64) -> (ReferenceShape, Membrane) {
    let shape = ReferenceShape::new(generate::biconcave(nv).unwrap()).unwrap();
    let mut m = Membrane::new();
    m.add_cell(&shape, CellKind::TwoComponent, Placement::at(Vec3::repeat(SIDE / 2.0))).unwrap();
    let r = jitter * 0.5;
    let mut rng = StdRng::seed_from_u64(seed);
    for p in m.positions.iter_mut() {
        *p += common::random_in_ball(&mut rng, r);
    }
    (shape, m)
}

/// DPD types: 0 membrane, 1 inner fluid, 2 outer fluid. Membrane–membrane pairs interact not
/// at all (their terms are bonded); fluid–membrane pairs only through friction.
fn dpd_table(kbt: f64) -> Dpd {
    let c = |a, gamma| DpdCoeffs { a, gamma, rc: 1.0, s: 0.25 };
    Dpd::new(kbt, 3, &[(0, 0, c(0.0, 0.0)), (0, 1, c(0.0, 4.5)), (0, 2, c(0.0, 4.5)), (1, 1, c(25.0, 4.5)), (1, 2, c(25.0, 4.5)), (2, 2, c(25.0, 4.5))]).unwrap()
}

fn membrane_particles(m: &Membrane, kbt: f64, seed: u64) -> Vec<Particle> {
    let mut rng = StdRng::seed_from_u64(seed);
    m.positions
        .iter()
        .enumerate()
        .map(|(k, &x)| {
            let v = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)) * (3.0 * kbt).sqrt();
            Particle { x, v, kind: 0, id: k as u32, molecule: 1, frozen: false }
        })
        .collect()
}

fn state_of(particles: &[Particle], shuffle: Option<u64>) -> State {
    let mut order: Vec<usize> = (0..particles.len()).collect();
    if let Some(seed) = shuffle {
        order.shuffle(&mut StdRng::seed_from_u64(seed));
    }
    let mut s = State::new(vec![1.0, 1.0, 1.0]);
    for k in order {
        s.push(particles[k]);
    }
    s
}

fn by_id<T: Copy>(state: &State, a: &[T]) -> Vec<T> {
    let mut out: Vec<(u32, T)> = state.ids.iter().copied().zip(a.iter().copied()).collect();
    out.sort_by_key(|p| p.0);
    out.into_iter().map(|p| p.1).collect()
}

/// The forces of `MembraneForces` are the sum of the kernel drivers, each called here on the
/// membrane in id order with its own parameters.
#[test]
fn membrane_forces_are_the_sum_of_the_kernel_drivers() {
    let (shape, m) = cell(500, 0.15, 1);
    let p = params(&shape);
    let parts = membrane_particles(&m, p.kbt, 2);
    let sim_box = SimBox::cube(SIDE).unwrap();
    let settings = Settings { dt: 1e-3, seed: 7, ..Settings::default() };
    let mut sim = Simulation::new(state_of(&parts, Some(3)), sim_box, dpd_table(p.kbt), settings).unwrap();
    let term = MembraneForces::new(&m, Some(&p), None, MembraneTerms::default(), 0).unwrap();
    let report = term.report();
    sim.add_contribution(Box::new(term)).unwrap();
    let f = by_id(sim.state(), &sim.state().f);

    let x = &m.positions;
    let v: Vec<Vec3> = parts.iter().map(|q| q.v).collect();
    let ids: Vec<u32> = (0..x.len() as u32).collect();
    let mut g = vec![Vec3::zeros(); x.len()];
    let cyto = &m.cytoskeleton;
    let rest: Vec<_> = cyto.edge_l0.iter().map(|&l| p.cytoskeleton.spring_rest(l)).collect();
    let e_spring = spring::accumulate(&p.cytoskeleton.law, &cyto.edges, &rest, x, &mut g).unwrap().energy;
    let bl = &m.bilayer;
    let topo = &shape.topology;
    let faces: Vec<[u32; 2]> = topo.edge_triangles.clone();
    // The cell's dihedrals are the topology's in order, one per edge, faces as edge_triangles.
    let b = bending::Bending::new(p.kb, 0.0, bending::Bending::DEFAULT_FOLD_LIMIT).unwrap();
    let e_bend = bending::accumulate(&b, &bl.dihedrals, &faces, x, &mut g).unwrap().energy;
    let e_local = area::accumulate_local(&area::LocalArea::new(p.kl).unwrap(), &bl.triangles, &bl.triangle_a0, x, &mut g).unwrap().energy;
    let mut vol = [0.0];
    volume::totals(&bl.triangles, &bl.triangle_cell, x, &mut vol).unwrap();
    let mut ce = [0.0];
    volume::accumulate(&volume::Volume::new(p.kv).unwrap(), &bl.triangles, &bl.triangle_cell, &vol, &[shape.volume], x, &mut g, &mut ce).unwrap();
    let kernel = Coupling { kbs: p.coupling.kbs, d0: 0.0, sigma_bs: Some(p.coupling.sigma_bs), reaction: Reaction::Exact };
    let nv = shape.nv() as u32;
    let map = CouplingMap::for_cell(&shape.mesh.triangles, &Topology::build(shape.nv(), &shape.mesh.triangles).unwrap(), 0, nv).unwrap();
    let mut broken = vec![false; shape.nv()];
    let mut centres = map.initial_centres();
    let e_couple = elastic::accumulate(&kernel, &map, x, &mut broken, &mut centres, &mut g).unwrap().tally.energy;
    let th = dissipative::Thermostat { cbs: p.coupling.cbs, fbs: p.coupling.fbs, kbt: p.kbt, dt: settings.dt, seed: settings.seed };
    dissipative::accumulate(&kernel, &th, &map, x, &v, &ids, 0, &broken, &mut centres, &mut g).unwrap();
    for (visc, edges) in [(&p.cytoskeleton_viscosity, &cyto.edges), (&p.bilayer_viscosity, &bl.edges)] {
        viscosity::accumulate(&visc.kernel(p.kbt).unwrap(), edges, x, &v, &ids, settings.seed, 0, settings.dt, &mut g).unwrap();
    }

    let scale = g.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let worst = f.iter().zip(&g).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(scale > 0.0 && worst <= 1e-12 * scale, "engine vs drivers: worst {worst:e}, scale {scale:e}");
    let r = report.lock().unwrap().clone();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    assert!(close(r.springs, e_spring) && close(r.bending, e_bend) && close(r.local_area, e_local), "{r:?}");
    assert!(close(r.volume, ce[0]) && close(r.coupling, e_couple) && close(r.cell_volume[0], vol[0]), "{r:?}");
    assert!(close(sim.tally().energy, r.total_energy()));
    assert!(e_couple > 0.0 && e_local > 0.0 && ce[0] > 0.0);
}

fn run_membrane(threads: usize, shuffle: u64, steps: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let (shape, m) = cell(500, 0.05, 1);
    let p = params(&shape);
    let parts = membrane_particles(&m, p.kbt, 2);
    let settings = Settings { dt: 1e-3, seed: 7, threads, ..Settings::default() };
    let mut sim = Simulation::new(state_of(&parts, Some(shuffle)), SimBox::cube(SIDE).unwrap(), dpd_table(p.kbt), settings).unwrap();
    sim.add_contribution(Box::new(MembraneForces::new(&m, Some(&p), None, MembraneTerms::default(), 0).unwrap())).unwrap();
    sim.run(steps, 0, |_, _| {}).unwrap();
    println!("membrane only, {threads} threads: {:?} per step", sim.timings().other_forces / steps as u32);
    let s = sim.state();
    let x: Vec<Vec3> = (0..s.len()).map(|i| s.unwrapped(sim.sim_box(), i)).collect();
    (by_id(s, &x), by_id(s, &s.v))
}

#[test]
fn membrane_trajectory_is_independent_of_threads_and_particle_order() {
    let reference = run_membrane(1, 11, 30);
    assert_eq!(reference, run_membrane(2, 11, 30), "1 vs 2 threads");
    assert_eq!(reference, run_membrane(1, 12, 30), "another initial order");
}

#[test]
fn terms_switch_off_one_by_one() {
    let (shape, m) = cell(200, 0.15, 4);
    let p = params(&shape);
    let parts = membrane_particles(&m, p.kbt, 2);
    let forces = |terms: MembraneTerms| {
        let mut sim = Simulation::new(state_of(&parts, None), SimBox::cube(SIDE).unwrap(), dpd_table(p.kbt), Settings::default()).unwrap();
        sim.add_contribution(Box::new(MembraneForces::new(&m, Some(&p), None, terms, 0).unwrap())).unwrap();
        by_id(sim.state(), &sim.state().f)
    };
    assert!(forces(MembraneTerms::none()).iter().all(|f| *f == Vec3::zeros()));
    let all = forces(MembraneTerms::default());
    let switches: [fn(&mut MembraneTerms); 6] = [
        |t| t.springs = false,
        |t| t.bending = false,
        |t| t.local_area = false,
        |t| t.volume = false,
        |t| t.coupling_elastic = false,
        |t| t.viscosity = false,
    ];
    for (k, off) in switches.iter().enumerate() {
        let mut t = MembraneTerms::default();
        off(&mut t);
        assert_ne!(forces(t), all, "switch {k} changed nothing");
    }
}

#[test]
fn winding_number_separates_inside_from_outside() {
    let mut rng = StdRng::seed_from_u64(5);
    let sphere = generate::sphere(500, 3.0).unwrap();
    for _ in 0..300 {
        let dir = common::random_in_ball(&mut rng, 1.0).normalize();
        let w_in = winding_number(&(dir * rng.gen_range(0.0..2.7)), &sphere.vertices, &sphere.triangles);
        let w_out = winding_number(&(dir * rng.gen_range(3.3..30.0)), &sphere.vertices, &sphere.triangles);
        assert!((w_in - 1.0).abs() < 1e-9 && w_out.abs() < 1e-9, "{w_in} {w_out}");
    }
    // Biconcave (axis z): |z| below the half-thickness z(r) of the Evans–Fung shape is inside.
    let mesh = generate::biconcave(2000).unwrap();
    let shape = generate::EvansFung::default();
    let z_max = mesh.vertices.iter().map(|v| v.z.abs()).fold(0.0, f64::max);
    assert!((z_max - (0..400).map(|k| shape.height(k as f64 * 0.01)).fold(0.0, f64::max)).abs() < 0.1, "axis is z");
    let mut tested = 0;
    for _ in 0..400 {
        let r = rng.gen_range(0.0..0.9 * shape.d0 / 2.0);
        let phi = rng.gen_range(0.0..std::f64::consts::TAU);
        let h = shape.height(r);
        let z_in = rng.gen_range(-0.7..0.7) * h;
        let z_out = h * rng.gen_range(1.3..3.0) * if rng.gen() { 1.0 } else { -1.0 };
        let at = |z: f64| Vec3::new(r * phi.cos(), r * phi.sin(), z);
        assert!(winding_number(&at(z_in), &mesh.vertices, &mesh.triangles) > 0.5, "r {r} z {z_in} h {h}");
        assert!(winding_number(&at(z_out), &mesh.vertices, &mesh.triangles) < 0.5, "r {r} z {z_out} h {h}");
        tested += 1;
    }
    let beyond = Vec3::new(0.55 * shape.d0, 0.0, 0.0);
    assert!(winding_number(&beyond, &mesh.vertices, &mesh.triangles) < 0.5 && tested == 400);
}

#[test]
fn a_particle_aimed_at_a_moving_triangle_is_reflected() {
    // Triangle in z = 0 moving up at 0.5 while the particle comes down at 2 from z = 0.1.
    let old = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
    let dt = 0.1;
    let up = Vec3::new(0.0, 0.0, 0.5);
    let new = old.map(|p| p + up * dt);
    let p0 = Vec3::new(0.1, 0.0, 0.1);
    let v = Vec3::new(0.0, 0.0, -2.0);
    let p1 = p0 + v * dt;
    // Meet when 0.1 - 2t·dt = 0.5 t·dt: t = 0.1/(2.5 dt) = 0.4.
    let (t, w) = crossing(&p0, &p1, &old, &new).expect("crosses");
    assert!((t - 0.4).abs() < 1e-12 && w.iter().all(|&x| x > 0.0), "{t} {w:?}");
    assert!(crossing(&p0, &(p0 + Vec3::new(3.0, 0.0, -0.1)), &old, &new).is_none(), "passes beside");

    // The same through the Boundary, one particle and one triangle as a tiny membrane.
    let shape = ReferenceShape::new(generate::sphere(12, 1.0).unwrap()).unwrap();
    let mut m = Membrane::new();
    m.add_cell(&shape, CellKind::OneComponent, Placement::at(Vec3::repeat(5.0))).unwrap();
    let sim_box = SimBox::cube(10.0).unwrap();
    let mut state = State::new(vec![1.0, 1.0, 1.0]);
    let centre = Vec3::repeat(5.0);
    // Frozen (held) vertices take no reaction, so the bounce is the plain v' = 2u − v
    // (tests/bounce_momentum.rs has free ones); the test moves them itself.
    for (k, &x) in m.positions.iter().enumerate() {
        state.push(Particle { x, v: up, kind: 0, id: k as u32, molecule: 1, frozen: true });
    }
    // An outer particle just above the top of the sphere, falling in.
    let top = m.positions.iter().copied().fold(centre, |a, b| if b.z > a.z { b } else { a });
    let start = top + Vec3::new(0.0, 0.0, 0.05);
    state.push(Particle { x: start, v, kind: 2, id: 99, molecule: 0, frozen: false });
    let mut bb = MembraneBounceBack::new(&m, 0, 1, 2, 1, LeakPolicy::Error).unwrap();
    bb.reordered(&state);
    bb.before_drift(&state, &sim_box, 1, dt).unwrap();
    for i in 0..state.len() {
        let vi = state.v[i];
        state.x[i] += vi * dt;
    }
    bb.after_drift(&mut state, &sim_box, 1, dt).unwrap();
    let fluid = state.len() - 1;
    let surf = &CellSurface::of_membrane(&m)[0];
    let xm: Vec<Vec3> = state.x[..fluid].to_vec();
    assert!(!surf.contains(&xm, &surf.frame(&xm), &state.x[fluid]), "the particle got inside");
    // Reflected: v' = 2u − v has +z component 2·0.5 + 2 = 3 (u near the pole is `up`).
    assert!((state.v[fluid].z - 3.0).abs() < 1e-9, "{:?}", state.v[fluid]);
    assert_eq!(bb.report().lock().unwrap().reflections, 1);
}

/// A two-component Nv = 500 cell at rest in DPD fluid, assembled by the scene layer: the
/// built-in fluctuations scene with one vertex held and every membrane term of the paper on
/// (the membrane viscosity and the connections' friction thermostat the membrane too).
fn cell_in_fluid(steps: u64) {
    // Every term on, the membrane viscosity included, so Δt must stay below its explicit limit
    // (2.49e-3, docs/timestep.md), not at the fluctuations scene's 4e-3.
    let text = BUILTIN.iter().find(|(n, _)| *n == "fluctuations").unwrap().1.replace("fixed_fraction = 0.13", "fixed_fraction = 0.002");
    assert!(text.contains("dt = 4e-3 "), "the fluctuations scene's timestep changed");
    let text = text.replace("dt = 4e-3 ", "dt = 2.5e-4 ");
    let sourced = SourcedScene::parse(&text, "test:cell-at-rest", std::path::Path::new(".")).unwrap();
    let mut model = Model::build(&sourced).unwrap();
    model.terms = MembraneTerms::default();
    model.scene.run.thermo_every = 50;
    let (shape, kbt, nm) = (model.shape.clone(), model.params.kbt(), model.nmembrane());
    // Bilayer and cytoskeleton start coincident; their DPD pair (a = γ = 0) is never evaluated.
    let inner = model.initial.types.iter().filter(|&&t| t == types::INNER).count() as f64;
    let density = model.fluid.unwrap().density;
    // Inside the shell the inner fluid fills about V0 less the shell.
    assert!(inner > 0.5 * density * shape.volume && inner < density * shape.volume, "inner {inner}, V0 {}", shape.volume);
    assert_eq!(model.initial.frozen[..nm].iter().filter(|&&f| f).count(), 2, "one vertex of each network held");
    let mut run = native::simulation(&model, 1).unwrap();
    let (mut temps, mut worst_area, mut worst_volume, mut last_bounce) = (Vec::new(), 0.0f64, 0.0f64, None);
    run.drive(&model, Some(steps), 10, |event| {
        if let Event::Sample(s) = event {
            worst_area = worst_area.max((s.membrane.cell_area[0] / shape.area - 1.0).abs());
            worst_volume = worst_volume.max((s.membrane.cell_volume[0] / shape.volume - 1.0).abs());
            temps.push(s.membrane_temperature);
            last_bounce = s.bounce;
        }
    })
    .unwrap();
    let tm = run.sim.timings();
    println!("per step: total {:?}, pair {:?}, membrane {:?}, integrate+bounce {:?}, neighbour {:?}",
        (tm.pair + tm.other_forces + tm.integrate + tm.neighbor) / steps as u32, tm.pair / steps as u32,
        tm.other_forces / steps as u32, tm.integrate / steps as u32, tm.neighbor / steps as u32);
    let l = last_bounce.expect("a scene with fluid has bounce-back");
    assert!(l.checks >= steps / 50 && l.leaked == 0, "{l:?}");
    let burn = temps.len() / 4;
    let (mean, err) = common::block_mean(&temps[burn..], 5);
    println!("membrane T = {mean} ± {err} (kBT {kbt}), area {worst_area:e}, volume {worst_volume:e}, {l:?}");
    assert!(worst_area < 0.02 && worst_volume < 0.02, "area {worst_area}, volume {worst_volume}");
    // 3 % allowance for the timestep error (at Δt = 1e-3 the membrane runs 8 % hot).
    assert!((mean - kbt).abs() < 4.0 * err + 0.03 * kbt, "membrane T {mean} ± {err}, kBT {kbt}");
}

#[test]
fn cell_at_rest_in_fluid_keeps_its_fluid_area_volume_and_temperature() {
    cell_in_fluid(600);
}

/// `cargo test --test engine_membrane -- --ignored long_cell_at_rest`
#[test]
#[ignore]
fn long_cell_at_rest_in_fluid() {
    cell_in_fluid(10_000);
}
