//! The native engine on a DPD fluid: neighbour lists against brute force (small periodic boxes
//! included), pair forces against the kernel's own array driver, momentum conservation,
//! bitwise reproducibility across thread counts, the integrators, and the fluid's
//! temperature, structure and pressure against theory and published equations of state.

mod common;

use common::{assert_dpd_water_structure, block_mean, radial_distribution};
use rand::{rngs::StdRng, Rng, SeedableRng};
use rbc::engine::forces::{DpdForces, PairInput};
use rbc::engine::neighbor::NeighborList;
use rbc::engine::{Contribution, EngineError, ForceContext, Integrator, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::dpd::{self, Dpd, DpdCoeffs};
use rbc::kernels::Tally;
use rbc::Vec3;
use std::collections::BTreeMap;

const WATER: DpdCoeffs = DpdCoeffs { a: 25.0, gamma: 4.5, rc: 1.0, s: 1.0 };

fn water() -> Dpd {
    Dpd::new(1.0, 1, &[(0, 0, WATER)]).unwrap()
}

fn fluid(sim_box: &SimBox, density: f64, seed: u64) -> State {
    let n = (density * sim_box.volume()).round() as usize;
    State::random_fluid(sim_box, n, 0, vec![1.0], 1.0, seed).unwrap()
}

/// Water at ρ = 3 in a periodic cube from a random start, Δt = 0.01.
fn water_box(side: f64, seed: u64, threads: usize, integrator: Integrator) -> Simulation {
    let sim_box = SimBox::cube(side).unwrap();
    let settings = Settings { dt: 0.01, seed: seed as u32, skin: 0.3, integrator, threads };
    Simulation::new(fluid(&sim_box, 3.0, seed), sim_box, water(), settings).unwrap()
}

// ---------------------------------------------------------------------------------------------
// Brute force references

/// One interaction: the unordered pair of ids and the image of the second relative to the
/// first, in box lengths, oriented from the lower id (for a particle and its own image: the
/// lexicographically positive image).
type Key = (u32, u32, [i64; 3]);

fn key(id_i: u32, id_j: u32, image: [i64; 3]) -> Key {
    let neg = image.map(|k| -k);
    if id_i < id_j || (id_i == id_j && image > neg) {
        (id_i, id_j, image)
    } else {
        (id_j, id_i, neg)
    }
}

/// Every interaction within `cutoff` by trying all pairs and all images that can reach.
fn brute_force(state: &State, sim_box: &SimBox, cutoff: f64) -> BTreeMap<Key, Vec3> {
    let len = sim_box.len();
    let reach: Vec<i64> =
        (0..3).map(|d| if sim_box.periodic()[d] { (cutoff / len[d]).ceil() as i64 + 1 } else { 0 }).collect();
    let mut out = BTreeMap::new();
    for i in 0..state.len() {
        for j in i..state.len() {
            for kx in -reach[0]..=reach[0] {
                for ky in -reach[1]..=reach[1] {
                    for kz in -reach[2]..=reach[2] {
                        let image = [kx, ky, kz];
                        if i == j && image == [0; 3] {
                            continue;
                        }
                        let shift = Vec3::new(kx as f64 * len.x, ky as f64 * len.y, kz as f64 * len.z);
                        let d = state.x[j] + shift - state.x[i];
                        if d.norm() < cutoff {
                            let k = key(state.ids[i], state.ids[j], image);
                            let d = if k.0 == state.ids[i] && k.2 == image { d } else { -d };
                            out.insert(k, d);
                        }
                    }
                }
            }
        }
    }
    out
}

fn list_keys(list: &NeighborList, state: &State, sim_box: &SimBox) -> Vec<Key> {
    let len = sim_box.len();
    let mut keys = Vec::new();
    list.for_each_entry(|i, j, shift| {
        let image = [0, 1, 2].map(|d| (shift[d] / len[d]).round() as i64);
        keys.push(key(state.ids[i], state.ids[j], image));
    });
    keys
}

/// Boxes that exercise every branch of the cell search: many cells, two cells (both
/// neighbours are the same cell through two images), one cell, a box shorter than the
/// cutoff (a particle meets its own images), and non-periodic dimensions with particles
/// beyond the faces.
fn test_boxes() -> Vec<(&'static str, SimBox)> {
    let b = |hi: [f64; 3], periodic| SimBox::new(Vec3::new(-1.0, 0.5, 2.0), Vec3::new(-1.0, 0.5, 2.0) + Vec3::from(hi), periodic).unwrap();
    vec![
        ("6.6³ periodic", b([6.6, 6.6, 6.6], [true; 3])),
        ("3 × 2.7 × 4 periodic (2 cells)", b([3.0, 2.7, 4.0], [true; 3])),
        ("1.5 × 4 × 2.6 periodic (1 cell)", b([1.5, 4.0, 2.6], [true; 3])),
        ("0.9 × 3 × 1.2 periodic (box < cutoff)", b([0.9, 3.0, 1.2], [true; 3])),
        ("4 × 3 × 5, y and z closed", b([4.0, 3.0, 5.0], [true, false, false])),
        ("2 × 3 × 0.7, z closed", b([2.0, 3.0, 0.7], [true, true, false])),
    ]
}

/// Random particles, some beyond the non-periodic faces (walls will keep them in; the list
/// must not lose them meanwhile).
fn scattered(sim_box: &SimBox, n: usize, seed: u64) -> State {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut state = State::new(vec![1.0, 2.0]);
    for id in 0..n as u32 {
        let u = Vec3::new(rng.gen_range(-0.2..1.2), rng.gen_range(-0.2..1.2), rng.gen_range(-0.2..1.2));
        let x = sim_box.lo() + u.component_mul(&sim_box.len());
        let v = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        state.push(Particle { x, v, kind: rng.gen_range(0..2), id: 1000 + 7 * id, molecule: 0, frozen: false });
    }
    state
}

// ---------------------------------------------------------------------------------------------
// Neighbour lists

#[test]
fn neighbour_list_equals_brute_force_in_every_kind_of_box() {
    let (cutoff, skin) = (1.0, 0.3);
    for (seed, (name, sim_box)) in test_boxes().into_iter().enumerate() {
        let mut state = scattered(&sim_box, (2.5 * sim_box.volume()).ceil() as usize + 5, seed as u64);
        let mut list = NeighborList::new(&sim_box, cutoff, skin).unwrap();
        list.rebuild(&mut state, &sim_box).unwrap();
        let mut keys = list_keys(&list, &state, &sim_box);
        let listed = keys.len();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), listed, "{name}: an interaction is listed twice");
        let reference: Vec<Key> = brute_force(&state, &sim_box, cutoff + skin).into_keys().collect();
        assert!(reference.len() > state.len(), "{name}: too few pairs for a meaningful test");
        assert_eq!(keys, reference, "{name}: list differs from brute force");

        // The Verlet guarantee: after moves below skin/2 every pair within the cutoff is listed.
        let mut rng = StdRng::seed_from_u64(99);
        for x in &mut state.x {
            *x += common::random_in_ball(&mut rng, 0.499 * skin);
        }
        assert!(!list.needs_rebuild(&state.x), "{name}: moves below skin/2 must not trigger a rebuild");
        let within: Vec<Key> = brute_force(&state, &sim_box, cutoff).into_keys().collect();
        assert!(within.iter().all(|k| keys.binary_search(k).is_ok()), "{name}: a pair within the cutoff is missing");
        state.x[3] += Vec3::new(0.51 * skin, 0.0, 0.0);
        assert!(list.needs_rebuild(&state.x), "{name}: a move beyond skin/2 must trigger a rebuild");
    }
}

#[test]
fn rebuild_sorts_by_cell_and_keeps_every_particle() {
    let sim_box = SimBox::new(Vec3::zeros(), Vec3::new(6.0, 5.0, 4.0), [true; 3]).unwrap();
    let mut state = scattered(&sim_box, 300, 5);
    let unwrapped_before: BTreeMap<u32, Vec3> = (0..state.len()).map(|i| (state.ids[i], state.unwrapped(&sim_box, i))).collect();
    let mut list = NeighborList::new(&sim_box, 1.0, 0.3).unwrap();
    list.rebuild(&mut state, &sim_box).unwrap();
    for i in 0..state.len() {
        let x = state.x[i];
        assert!((0..3).all(|d| x[d] >= 0.0 && x[d] < sim_box.len()[d]), "particle {i} not wrapped: {x:?}");
        let before = unwrapped_before[&state.ids[i]];
        assert!((state.unwrapped(&sim_box, i) - before).norm() < 1e-12, "image flags lost the unwrapped position");
    }
    let cells: Vec<usize> = state.x.iter().map(|x| list.grid().cell_of(x)).collect();
    assert!(cells.windows(2).all(|w| w[0] <= w[1]), "particles are not sorted by cell");
    let layers = list.layers();
    assert_eq!(layers.len(), list.grid().cells()[2]);
    assert_eq!((layers[0].start, layers.last().unwrap().end), (0, state.len()));
    assert!(layers.windows(2).all(|w| w[0].end == w[1].start), "layers must tile the particles");
}

// ---------------------------------------------------------------------------------------------
// Forces

/// The engine's pair forces equal `kernels::dpd::accumulate_displaced` on the brute-force
/// pair list (every image of every pair within the cutoff), in every kind of box, with two
/// particle types of different coefficients.
#[test]
fn pair_forces_equal_the_kernel_driver_on_brute_force_pairs() {
    let c11 = DpdCoeffs { a: 40.0, gamma: 2.0, rc: 0.8, s: 0.5 };
    let table = Dpd::new(1.3, 2, &[(0, 0, WATER), (1, 1, c11), (0, 1, DpdCoeffs { a: 30.0, gamma: 6.0, rc: 1.1, s: 1.0 })]).unwrap();
    let (seed, step, dt) = (17, 42, 0.01);
    for (k, (name, sim_box)) in test_boxes().into_iter().enumerate() {
        let mut state = scattered(&sim_box, (3.0 * sim_box.volume()).ceil() as usize + 5, 30 + k as u64);
        let mut pair = DpdForces::new(table.clone());
        let mut list = NeighborList::new(&sim_box, pair.max_cutoff(), 0.3).unwrap();
        list.rebuild(&mut state, &sim_box).unwrap();
        let mut f = vec![Vec3::zeros(); state.len()];
        let input = PairInput { x: &state.x, v: &state.v, types: &state.types, ids: &state.ids, seed, step, dt };
        let tally = pair.accumulate(&list, &input, &mut f).unwrap();

        let index: BTreeMap<u32, u32> = state.ids.iter().enumerate().map(|(i, &id)| (id, i as u32)).collect();
        let (mut pairs, mut d) = (Vec::new(), Vec::new());
        for ((id_i, id_j, _), disp) in brute_force(&state, &sim_box, 1.1) {
            let (i, j) = (index[&id_i], index[&id_j]);
            let rc = table.pair(state.types[i as usize] as usize, state.types[j as usize] as usize).coeffs().rc;
            if disp.norm() < rc {
                pairs.push([i, j]);
                d.push(disp);
            }
        }
        let mut f_ref = vec![Vec3::zeros(); state.len()];
        let reference = dpd::accumulate_displaced(&table, &pairs, &d, &state.v, &state.types, &state.ids, seed, step, dt, &mut f_ref).unwrap();

        let scale = f_ref.iter().map(|f| f.norm()).fold(0.0, f64::max);
        assert!(scale > 1.0 && pairs.len() > state.len(), "{name}: vacuous");
        for i in 0..state.len() {
            assert!((f[i] - f_ref[i]).norm() <= 1e-12 * scale, "{name}: particle {i}: {:?} vs {:?}", f[i], f_ref[i]);
        }
        let close = |a: f64, b: f64, what: &str| assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{name}: {what} {a} vs {b}");
        close(tally.energy, reference.energy, "energy");
        for c in 0..6 {
            close(tally.virial[c], reference.virial[c], "virial");
        }
    }
}

#[test]
fn zero_separation_is_an_error_naming_the_pair() {
    let sim_box = SimBox::cube(4.0).unwrap();
    let mut state = fluid(&sim_box, 3.0, 1);
    state.x[10] = state.x[20];
    let (a, b) = (state.ids[10].min(state.ids[20]), state.ids[10].max(state.ids[20]));
    let err = Simulation::new(state, sim_box, water(), Settings::default()).err().expect("must fail");
    match err {
        EngineError::Pair { step: 0, id_i, id_j, problem } => {
            assert_eq!((id_i.min(id_j), id_i.max(id_j)), (a, b));
            assert!(problem.contains("zero separation"), "{problem}");
        }
        other => panic!("expected a pair error, got {other:?}"),
    }
}

#[test]
fn bad_inputs_are_rejected() {
    let sim_box = SimBox::cube(4.0).unwrap();
    assert!(SimBox::new(Vec3::zeros(), Vec3::new(1.0, 0.0, 1.0), [true; 3]).is_err());
    let mut state = fluid(&sim_box, 3.0, 1);
    state.ids[5] = state.ids[6];
    let msg = Simulation::new(state, sim_box, water(), Settings::default()).err().unwrap().to_string();
    assert!(msg.contains("used twice"), "{msg}");
    let mut state = fluid(&sim_box, 3.0, 1);
    state.v[7].y = f64::NAN;
    let msg = Simulation::new(state, sim_box, water(), Settings::default()).err().unwrap().to_string();
    assert!(msg.contains("non-finite"), "{msg}");
    let settings = Settings { dt: -0.01, ..Settings::default() };
    let msg = Simulation::new(fluid(&sim_box, 3.0, 1), sim_box, water(), settings).err().unwrap().to_string();
    assert!(msg.contains("Δt = -0.01"), "{msg}");
    let two_types = State::random_fluid(&sim_box, 10, 1, vec![1.0, 1.0], 1.0, 3).unwrap();
    let msg = Simulation::new(two_types, sim_box, water(), Settings::default()).err().unwrap().to_string();
    assert!(msg.contains("1 types") && msg.contains("2"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// Dynamics

/// Positions and velocities by id, as bit patterns.
fn snapshot(sim: &Simulation) -> BTreeMap<u32, [u64; 6]> {
    let s = sim.state();
    (0..s.len())
        .map(|i| {
            let (x, v) = (s.unwrapped(sim.sim_box(), i), s.v[i]);
            (s.ids[i], [x.x, x.y, x.z, v.x, v.y, v.z].map(f64::to_bits))
        })
        .collect()
}

#[test]
fn trajectory_is_bitwise_identical_on_one_and_two_threads() {
    for integrator in [Integrator::VelocityVerlet, Integrator::GrootWarren { lambda: 0.65 }] {
        let mut runs = Vec::new();
        for threads in [1, 2] {
            let mut sim = water_box(6.0, 11, threads, integrator);
            let mut energies = Vec::new();
            sim.run(300, 10, |t, _| energies.push(t.potential_energy.to_bits())).unwrap();
            assert!(sim.neighbors().builds() > 5 && sim.neighbors().layers().len() >= 3, "no rebuilds or one layer: vacuous");
            runs.push((snapshot(&sim), energies));
        }
        assert!(runs[0] == runs[1], "{integrator:?}: 1 and 2 threads differ");
    }
}

#[test]
fn momentum_is_conserved_to_round_off() {
    let mut sim = water_box(6.0, 3, 2, Integrator::VelocityVerlet);
    let p0 = sim.thermo().momentum;
    let end = sim.run(500, 0, |_, _| {}).unwrap();
    let scale: f64 = sim.state().v.iter().map(|v| v.norm()).sum();
    assert!(p0.norm() < 1e-12 * scale, "initial momentum {p0:?}");
    assert!((end.momentum - p0).norm() < 1e-12 * scale, "momentum drifted to {:?} (scale Σ|mv| = {scale})", end.momentum);
}

#[test]
fn groot_warren_with_one_half_is_velocity_verlet() {
    let mut vv = water_box(5.0, 8, 1, Integrator::VelocityVerlet);
    let mut gw = water_box(5.0, 8, 1, Integrator::GrootWarren { lambda: 0.5 });
    vv.run(100, 0, |_, _| {}).unwrap();
    gw.run(100, 0, |_, _| {}).unwrap();
    let (a, b) = (vv.state(), gw.state());
    assert!(a.ids == b.ids && a.x == b.x && a.v == b.v, "λ = 1/2 must reproduce velocity Verlet");
    let mut gw = water_box(5.0, 8, 1, Integrator::GrootWarren { lambda: 0.65 });
    gw.run(100, 0, |_, _| {}).unwrap();
    assert!(gw.state().v != vv.state().v, "λ = 0.65 must differ from velocity Verlet");
}

#[test]
fn frozen_particles_keep_position_and_velocity() {
    let sim_box = SimBox::cube(5.0).unwrap();
    let mut state = fluid(&sim_box, 3.0, 4);
    for i in (0..state.len()).step_by(9) {
        state.frozen[i] = true;
    }
    let frozen_before: BTreeMap<u32, (Vec3, Vec3)> =
        (0..state.len()).filter(|&i| state.frozen[i]).map(|i| (state.ids[i], (state.x[i], state.v[i]))).collect();
    let mut sim = Simulation::new(state, sim_box, water(), Settings::default()).unwrap();
    sim.run(200, 0, |_, _| {}).unwrap();
    let s = sim.state();
    let mut moved = 0;
    for i in 0..s.len() {
        match frozen_before.get(&s.ids[i]) {
            Some(&(x, v)) => {
                assert_eq!((s.unwrapped(sim.sim_box(), i), s.v[i]), (x, v), "frozen id {} moved", s.ids[i]);
                assert!(s.f[i].norm() > 0.0, "a frozen particle still feels forces");
            }
            None => moved += 1,
        }
    }
    assert!(frozen_before.len() > 10 && moved > 300);
}

/// A constant force on a few particles (given by id), as a further force term: it must act
/// on the same particles after every re-sort, so the momentum grows by exactly `n F t`.
struct Push {
    ids: Vec<u32>,
    force: Vec3,
    indices: Vec<usize>,
}

impl Contribution for Push {
    fn name(&self) -> &str {
        "push"
    }
    fn reordered(&mut self, state: &State) {
        let map = state.index_of_ids();
        self.indices = self.ids.iter().map(|&id| map[id as usize] as usize).collect();
    }
    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        for &i in &self.indices {
            assert!(self.ids.contains(&ctx.state.ids[i]));
            f[i] += self.force;
        }
        Ok(Tally::default())
    }
}

#[test]
fn further_force_terms_follow_their_particles_through_resorting() {
    let mut sim = water_box(5.0, 6, 2, Integrator::VelocityVerlet);
    let force = Vec3::new(0.5, -0.25, 1.0);
    let ids = vec![3, 50, 77, 200];
    sim.add_contribution(Box::new(Push { ids: ids.clone(), force, indices: Vec::new() })).unwrap();
    let p0 = sim.thermo().momentum;
    let steps = 300;
    let end = sim.run(steps, 0, |_, _| {}).unwrap();
    assert!(sim.neighbors().builds() > 5);
    let expected = p0 + force * (ids.len() as f64 * steps as f64 * sim.settings().dt);
    assert!((end.momentum - expected).norm() < 1e-10, "momentum {:?}, expected {expected:?}", end.momentum);
}

// ---------------------------------------------------------------------------------------------
// Physics of the fluid

/// kBT within 1 % at Δt = 0.01 (648 particles, 80 time units). Velocity Verlet's bias at this
/// Δt is +0.8 % (1.0082 ± 0.0021 over 100 time units of 1536 particles, `long_fluid_temperature`),
/// so a run this short resolves it only to its statistical error, which the bound allows for.
#[test]
fn fluid_temperature_is_kbt_within_one_percent() {
    let (series, se) = temperature_series(6.0, 0.01, Integrator::VelocityVerlet, 200, 8000);
    let (t, _) = block_mean(&series, 20);
    eprintln!("T = {t:.5} ± {se:.5} (20 blocks of {} steps)", series.len() / 20);
    assert!(se < 0.004, "standard error {se} too large for a 1 % test");
    assert!((t - 1.0).abs() < 0.01 + 2.0 * se, "T = {t} ± {se}");
}

fn temperature_series(side: f64, dt: f64, integrator: Integrator, equilibrate: u64, steps: u64) -> (Vec<f64>, f64) {
    let sim_box = SimBox::cube(side).unwrap();
    let settings = Settings { dt, seed: 21, skin: 0.3, integrator, threads: 2 };
    let mut sim = Simulation::new(fluid(&sim_box, 3.0, 21), sim_box, water(), settings).unwrap();
    sim.run(equilibrate, 0, |_, _| {}).unwrap();
    let mut series = Vec::new();
    sim.run(steps, 1, |t, _| series.push(t.temperature)).unwrap();
    let (_, se) = block_mean(&series, 20);
    (series, se)
}

struct FluidStatistics {
    r: Vec<f64>,
    g: Vec<f64>,
    pressure: (f64, f64),
    temperature: f64,
}

fn fluid_statistics(side: f64, equilibrate: u64, steps: u64, sample_every: u64) -> FluidStatistics {
    let (r_max, bins) = (2.5, 50);
    let mut sim = water_box(side, 5, 2, Integrator::VelocityVerlet);
    sim.run(equilibrate, 0, |_, _| {}).unwrap();
    let sim_box = *sim.sim_box();
    let (mut g, mut samples, mut pressures, mut temperatures) = (vec![0.0; bins], 0, Vec::new(), Vec::new());
    sim.run(steps, 1, |t, state| {
        pressures.push(t.pressure);
        temperatures.push(t.temperature);
        if t.step % sample_every == 0 {
            radial_distribution(state, &sim_box, r_max, bins, &mut g);
            samples += 1;
        }
    })
    .unwrap();
    g.iter_mut().for_each(|g| *g /= samples as f64);
    let r = (0..bins).map(|b| (b as f64 + 0.5) * r_max / bins as f64).collect();
    let temperature = temperatures.iter().sum::<f64>() / temperatures.len() as f64;
    FluidStatistics { r, g, pressure: block_mean(&pressures, 20), temperature }
}

/// Pressure by the virial route from g(r): `p = ρ kBT + (2π/3) ρ² ∫ r³ F_C(r) g(r) dr` with
/// the conservative force `F_C = a (1 − r)` (the dissipative and random virials average to
/// zero in equilibrium).
fn virial_pressure(stats: &FluidStatistics, density: f64) -> f64 {
    let dr = stats.r[1] - stats.r[0];
    let integral: f64 = stats.r.iter().zip(&stats.g).filter(|(r, _)| **r < 1.0).map(|(r, g)| r.powi(3) * WATER.a * (1.0 - r) * g * dr).sum();
    density * stats.temperature + 2.0 * std::f64::consts::PI / 3.0 * density * density * integral
}

/// The structure and pressure of water (a = 25, ρ = 3, kBT = 1): g(r) has the soft fluid's
/// single broad first peak inside the cutoff and tends to 1; the tallied pressure agrees with
/// the virial route from the measured g(r), with Liyana-Arachchi et al.'s equation of state
/// (J. Chem. Phys. 142, 044902 (2015), p = 23.59 here; equilibrium simulations give 23.64)
/// and, within its known ~10 % error at ρ = 3, with Groot–Warren's `ρkBT + 0.101 a ρ²` = 25.7.
#[test]
fn fluid_structure_and_pressure_match_the_equation_of_state() {
    check_structure_and_pressure(fluid_statistics(6.0, 200, 2000, 20));
}

/// The same, longer and larger: `cargo test --release --test engine_fluid -- --ignored --nocapture long_`
#[test]
#[ignore]
fn long_fluid_structure_and_pressure() {
    check_structure_and_pressure(fluid_statistics(10.0, 500, 20000, 20));
}

/// The temperature against Δt and λ over long runs:
/// `cargo test --release --test engine_fluid -- --ignored --nocapture long_`
#[test]
#[ignore]
fn long_fluid_temperature() {
    for integrator in [Integrator::VelocityVerlet, Integrator::GrootWarren { lambda: 0.65 }] {
        for dt in [0.0025, 0.005, 0.01, 0.02] {
            let (series, se) = temperature_series(8.0, dt, integrator, (2.0 / dt) as u64, (100.0 / dt) as u64);
            let (t, _) = block_mean(&series, 20);
            eprintln!("{integrator:?} dt {dt}: T = {t:.5} ± {se:.5} (1536 particles, {} time units)", 100);
        }
    }
}

fn check_structure_and_pressure(stats: FluidStatistics) {
    let (p, se) = stats.pressure;
    let tail: Vec<f64> = stats.r.iter().zip(&stats.g).filter(|(r, _)| **r > 1.5).map(|(_, g)| *g).collect();
    let tail_mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let p_virial = virial_pressure(&stats, 3.0);
    eprintln!("g(r):");
    for (r, g) in stats.r.iter().zip(&stats.g) {
        eprintln!("  {r:.3} {g:.4}");
    }
    let (r_peak, g_peak) = assert_dpd_water_structure(&stats.r, &stats.g, "engine");
    eprintln!(
        "p = {p:.4} ± {se:.4}, virial route {p_virial:.4}, T = {:.4}, peak g({r_peak:.3}) = {g_peak:.4}, g(r > 1.5) = {tail_mean:.4}",
        stats.temperature
    );
    assert!(se < 0.05, "pressure error {se} too large for the test");
    assert!(tail.iter().all(|g| (g - 1.0).abs() < 0.03), "g(r > 1.5) must be 1: {tail:?}");
    assert!((p - p_virial).abs() < 0.005 * p + 3.0 * se, "tallied p = {p} ± {se}, virial route {p_virial}");
    assert!((p - 23.59).abs() < 0.01 * 23.59 + 3.0 * se, "p = {p} ± {se}, Liyana-Arachchi EOS 23.59");
    assert!((p - 25.725).abs() < 0.1 * 25.725, "p = {p}, Groot–Warren EOS 25.7");
}
