//! `fix rbc/wall` and `fix rbc/bounce` inside LAMMPS (feature `lammps`; `bash scripts/test.sh`
//! builds the plugin first), against the native engine's `WallBounceBack` and
//! `MembraneBounceBack`, which run the same Rust rules:
//!
//! - Couette flow: DPD fluid between a resting and a sliding wall, frozen wall layers moved by
//!   `fix nve/noforce`; LAMMPS and the engine run the same trajectory (same particles, seed and
//!   integration order) with the same number of bounces, many of them;
//! - fluid inside and around a 500-vertex two-component cell that moves and swells: the same
//!   trajectory and reflection count as the engine, no leak, and on two MPI ranks (the cell
//!   straddling the two subdomains) the one-rank reflections and positions;
//! - the same cell free in fluid with no forces at all (every pair inert), unequal masses, so
//!   that the bounces and their reactions on the bilayer are the only interaction: total linear
//!   momentum conserved to round-off, engine = LAMMPS on 1 rank = LAMMPS on 2 ranks, positions
//!   and velocities; with the bilayer held (`held`, frozen in the engine) the same again;
//! - a run continued from `write_restart` equals the uninterrupted one, bit for bit, and
//!   fix rbc/bounce's counters (reflections, leaked) go on from the restart file's;
//! - bad arguments and decks are refused with messages that say what is wrong.
//!
//! These tests fail, never skip, when LAMMPS or the plugin is missing.
#![cfg(feature = "lammps")]

mod lammps_common;

use lammps_common::{lammps, mpirun_lmp, printed, read_dump, scratch};
use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::StandardNormal;
use rbc::engine::bounce::{LeakPolicy, MembraneBounceBack};
use rbc::engine::fill::{fill, FluidFill};
use rbc::engine::walls::{Channel, Wall, WallBounceBack};
use rbc::engine::{Boundary, EngineError, Integrator, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::dpd::{Dpd, DpdCoeffs};
use rbc::mesh::generate;
use rbc::model::cell::{CellKind, Membrane, Placement, ReferenceShape};
use rbc::Vec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

const STYLES: &[(&str, &str)] = &[("pair", "rbc/dpd"), ("fix", "rbc/wall"), ("fix", "rbc/bounce")];
const SUITE: &str = "lammps_bounce";
const SEED: u32 = 4711;
const WATER: DpdCoeffs = DpdCoeffs { a: 25.0, gamma: 4.5, rc: 1.0, s: 1.0 };
/// No interaction: the kernels skip a pair with a = γ = 0.
const NONE: DpdCoeffs = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 1.0 };

/// Particles as both codes get them: LAMMPS atom IDs (1-based) are the engine's ids, LAMMPS
/// types are the engine's plus one.
struct Scene {
    lo: Vec3,
    hi: Vec3,
    particles: Vec<Particle>,
    ntypes: usize,
    /// Mass of each type.
    masses: Vec<f64>,
    /// Triangles of the data file's Angles section by atom ID, with their angle type.
    angles: Vec<(u32, [u32; 3])>,
}

impl Scene {
    fn write_data(&self, path: &Path) {
        let n = self.particles.len();
        let mut s = format!("rbc/bounce test scene\n\n{n} atoms\n{} atom types\n", self.ntypes);
        if !self.angles.is_empty() {
            let ntypes = self.angles.iter().map(|a| a.0).max().unwrap();
            write!(s, "{} angles\n{ntypes} angle types\n", self.angles.len()).unwrap();
        }
        s += "\n";
        for (d, axis) in ["x", "y", "z"].iter().enumerate() {
            writeln!(s, "{} {} {axis}lo {axis}hi", self.lo[d], self.hi[d]).unwrap();
        }
        s += "\nMasses\n\n";
        for (t, m) in self.masses.iter().enumerate() {
            writeln!(s, "{} {m:.17e}", t + 1).unwrap();
        }
        s += "\nAtoms # angle\n\n";
        for p in &self.particles {
            writeln!(s, "{} {} {} {:.17e} {:.17e} {:.17e}", p.id, p.molecule, p.kind + 1, p.x.x, p.x.y, p.x.z).unwrap();
        }
        s += "\nVelocities\n\n";
        for p in &self.particles {
            writeln!(s, "{} {:.17e} {:.17e} {:.17e}", p.id, p.v.x, p.v.y, p.v.z).unwrap();
        }
        if !self.angles.is_empty() {
            s += "\nAngles\n\n";
            for (k, (t, a)) in self.angles.iter().enumerate() {
                writeln!(s, "{} {t} {} {} {}", k + 1, a[0], a[1], a[2]).unwrap();
            }
        }
        std::fs::write(path, s).unwrap();
    }

    fn state(&self) -> State {
        let mut s = State::new(self.masses.clone());
        for p in &self.particles {
            s.push(*p);
        }
        s
    }

    fn sim_box(&self, periodic: [bool; 3]) -> SimBox {
        SimBox::new(self.lo, self.hi, periodic).unwrap()
    }
}

/// One DPD table for both codes, all type pairs given; `pairs` lists `(i, j, coeffs)` by engine
/// type, the others do not interact.
fn table(ntypes: usize, pairs: &[(usize, usize, DpdCoeffs)]) -> Dpd {
    let mut entries = Vec::new();
    for i in 0..ntypes {
        for j in i..ntypes {
            let c = pairs.iter().find(|p| (p.0, p.1) == (i, j) || (p.1, p.0) == (i, j)).map_or(NONE, |p| p.2);
            entries.push((i, j, c));
        }
    }
    Dpd::new(1.0, ntypes, &entries).unwrap()
}

/// The pair style lines of the same table.
fn pair_lines(table: &Dpd, ntypes: usize) -> String {
    let mut s = format!("pair_style rbc/dpd 1.0 1.0 {SEED}\n");
    for i in 0..ntypes {
        for j in i..ntypes {
            let c = table.pair(i, j).coeffs();
            writeln!(s, "pair_coeff {} {} {} {} {} {}", i + 1, j + 1, c.a, c.gamma, c.rc, c.s).unwrap();
        }
    }
    s
}

/// The final unwrapped positions of the engine, by id (1-based).
fn engine_positions(sim: &Simulation) -> Vec<Vec3> {
    let (s, b) = (sim.state(), sim.sim_box());
    let mut x = vec![Vec3::zeros(); s.len()];
    for k in 0..s.len() {
        x[s.ids[k] as usize - 1] = s.unwrapped(b, k);
    }
    x
}

fn gap(a: &[Vec3], b: &[Vec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

fn deck(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

const DUMP: &str = "write_dump all custom final.dump id xu yu zu modify sort id format float %.17g\n";

// ---- Couette flow between walls ----

const CH_SIDE: f64 = 6.0;
const CH_HEIGHT: f64 = 8.0;
const WALL_LO: f64 = 1.0;
const WALL_HI: f64 = 7.0;
/// Velocity of the upper wall along x.
const U: f64 = 1.0;
const CH_DT: f64 = 0.01;
const CH_STEPS: u64 = 300;

/// ρ = 3 water in a 6 x 6 x 8 box closed along z, walls at z = 1 (resting) and 7 (sliding at U
/// along x); the particles beyond them are the frozen wall layers (type 2) moving with their
/// wall, the others (type 1) thermal.
fn channel_scene() -> Scene {
    let mut rng = StdRng::seed_from_u64(21);
    let n = (3.0 * CH_SIDE * CH_SIDE * CH_HEIGHT) as usize;
    let particles = (0..n)
        .map(|k| {
            let x = Vec3::new(rng.gen::<f64>() * CH_SIDE, rng.gen::<f64>() * CH_SIDE, rng.gen::<f64>() * CH_HEIGHT);
            let frozen = x.z < WALL_LO || x.z > WALL_HI;
            let v = if frozen {
                Vec3::new(if x.z > WALL_HI { U } else { 0.0 }, 0.0, 0.0)
            } else {
                Vec3::from_fn(|_, _| rng.sample(StandardNormal))
            };
            Particle { x, v, kind: frozen as u32, id: k as u32 + 1, molecule: 0, frozen }
        })
        .collect();
    Scene { lo: Vec3::zeros(), hi: Vec3::new(CH_SIDE, CH_SIDE, CH_HEIGHT), particles, ntypes: 2, masses: vec![1.0; 2], angles: Vec::new() }
}

fn channel_table() -> Dpd {
    table(2, &[(0, 0, WATER), (0, 1, WATER), (1, 1, WATER)])
}

/// A boundary that counts the bounces of the engine's wall bounce-back (which lives inside the
/// simulation once added).
struct Counted {
    walls: WallBounceBack,
    bounces: Arc<Mutex<u64>>,
}

impl Boundary for Counted {
    fn name(&self) -> &str {
        self.walls.name()
    }
    fn before_drift(&mut self, s: &State, b: &SimBox, step: u64, dt: f64) -> Result<(), EngineError> {
        self.walls.before_drift(s, b, step, dt)
    }
    fn after_drift(&mut self, s: &mut State, b: &SimBox, step: u64, dt: f64) -> Result<(), EngineError> {
        let result = self.walls.after_drift(s, b, step, dt);
        *self.bounces.lock().unwrap() = self.walls.bounces();
        result
    }
}

/// The engine's Couette run: (final positions by id, bounces).
fn channel_engine(scene: &Scene) -> (Vec<Vec3>, u64) {
    let sim_box = scene.sim_box([true, true, false]);
    let settings = Settings { dt: CH_DT, seed: SEED, skin: 0.3, integrator: Integrator::VelocityVerlet, threads: 1 };
    let mut sim = Simulation::new(scene.state(), sim_box, channel_table(), settings).unwrap();
    let lo = Wall { position: WALL_LO, velocity: Vec3::zeros() };
    let hi = Wall { position: WALL_HI, velocity: Vec3::new(U, 0.0, 0.0) };
    let channel = Channel::new(&sim_box, 2, lo, hi).unwrap();
    let bounces = Arc::new(Mutex::new(0));
    sim.add_boundary(Box::new(Counted { walls: WallBounceBack::new(channel), bounces: Arc::clone(&bounces) }));
    sim.run(CH_STEPS, 0, |_, _| {}).unwrap();
    let n = *bounces.lock().unwrap();
    (engine_positions(&sim), n)
}

/// The deck up to the run: fluid integrated by nve, the walls' atoms by nve/noforce (a frozen
/// layer moves with its wall's velocity and feels no force), the fluid bounced by rbc/wall.
fn channel_deck(data: &Path, table: &Dpd) -> String {
    format!(
        "units lj\natom_style angle\natom_modify map array\nboundary p p f\ncomm_modify vel yes\n\
         read_data {}\n{}neighbor 0.3 bin\ntimestep {CH_DT}\n\
         group fluid type 1\ngroup walls type 2\n\
         fix nve fluid nve\nfix layers walls nve/noforce\n\
         fix w fluid rbc/wall axis z lo {WALL_LO} 0 0 0 hi {WALL_HI} {U} 0 0\n",
        data.display(),
        pair_lines(table, 2)
    )
}

/// LAMMPS and the engine run the same Couette trajectory and bounce the same particles.
#[test]
fn couette_flow_runs_the_native_trajectory() {
    let scene = channel_scene();
    let dir = scratch(SUITE, "couette");
    let data = dir.join("channel.data");
    scene.write_data(&data);
    let text = format!(
        "{}thermo_style custom step f_w\nrun {CH_STEPS}\nprint \"BOUNCES $(f_w)\"\n{DUMP}",
        channel_deck(&data, &channel_table())
    );
    let out = mpirun_lmp(1, &deck(&dir, "in.couette", &text));
    let lammps_x = read_dump(&dir.join("final.dump"));
    let lammps_bounces = printed(&out, "BOUNCES");
    let (engine_x, engine_bounces) = channel_engine(&scene);
    let deviation = gap(&lammps_x, &engine_x);
    eprintln!("Couette, {CH_STEPS} steps: {engine_bounces} bounces (LAMMPS {lammps_bounces}); max position deviation {deviation:e}");
    assert!(engine_bounces > 100, "only {engine_bounces} bounces: the test would be weak");
    assert_eq!(lammps_bounces, engine_bounces as f64, "bounce counts");
    assert!(deviation <= 1e-7, "LAMMPS and the engine part by {deviation:e} after {CH_STEPS} steps");
    // Every fluid atom is still between the walls.
    for (p, x) in scene.particles.iter().zip(&lammps_x) {
        if !p.frozen {
            assert!(x.z > WALL_LO && x.z < WALL_HI, "atom {} at z = {} left the channel", p.id, x.z);
        }
    }
}

// ---- Fluid around a moving cell ----

const SIDE: f64 = 14.0;
const NV: usize = 500;
const DT: f64 = 0.005;
const STEPS: u64 = 200;
const CHECK: u64 = 20;
/// The cell drifts at this velocity and swells at this rate (velocity ε (x − centre)).
const DRIFT: Vec3 = Vec3::new(0.6, 0.2, 0.0);
const SWELL: f64 = 0.1;

/// A two-component cell (bilayer type 1, cytoskeleton type 2, atom IDs 1..=1000; bilayer
/// triangles angle type 1, cytoskeleton triangles angle type 2) at the box centre, moving as a
/// whole and swelling, in ρ = 3 fluid (inner type 3, outer type 4, typed by the winding
/// number). The membrane interacts with nothing but the bounce-back, whose reactions are all
/// that changes the bilayer's motion; with nothing to restore its shape, a light bilayer in
/// the fluid's pressure would soon fold over itself (and then leak), so it has mass 10 here and
/// the other types 1.
fn cell_scene() -> (Scene, Membrane) {
    cell_scene_with([10.0, 1.0, 1.0, 1.0], false)
}

/// [`cell_scene`] with the types' masses `masses`, the bilayer frozen (at rest) if `held`.
fn cell_scene_with(masses: [f64; 4], held: bool) -> (Scene, Membrane) {
    let shape = ReferenceShape::new(generate::biconcave(NV).unwrap()).unwrap();
    let centre = Vec3::repeat(SIDE / 2.0);
    let mut m = Membrane::new();
    m.add_cell(&shape, CellKind::TwoComponent, Placement::at(centre)).unwrap();
    let sim_box = SimBox::cube(SIDE).unwrap();
    let spec = FluidFill { density: 3.0, shell: 0.1, inner_type: 2, outer_type: 3, kbt: 1.0, first_id: 2 * NV as u32 + 1, seed: 5 };
    let fluid = fill(&sim_box, &m, &m.positions, &masses, &spec).unwrap();
    let mut particles: Vec<Particle> = m
        .positions
        .iter()
        .enumerate()
        .map(|(k, &x)| {
            let frozen = held && k < NV;
            let v = if frozen { Vec3::zeros() } else { DRIFT + (x - centre) * SWELL };
            Particle { x, v, kind: (k >= NV) as u32, id: k as u32 + 1, molecule: 1, frozen }
        })
        .collect();
    particles.extend(fluid);
    let tri = |t: &[u32; 3]| t.map(|k| k + 1);
    let angles = m.bilayer.triangles.iter().map(|t| (1, tri(t))).chain(m.cytoskeleton.triangles.iter().map(|t| (2, tri(t)))).collect();
    (Scene { lo: Vec3::zeros(), hi: Vec3::repeat(SIDE), particles, ntypes: 4, masses: masses.to_vec(), angles }, m)
}

fn cell_table() -> Dpd {
    table(4, &[(2, 2, WATER), (2, 3, WATER), (3, 3, WATER)])
}

/// The engine's run: (final positions by id, reflections, leaked at the last check, checks).
fn cell_engine(scene: &Scene, m: &Membrane) -> (Vec<Vec3>, u64, u64, u64) {
    let (x, _, reflections, leaked, checks) = cell_engine_with(scene, m, cell_table(), LeakPolicy::Error);
    (x, reflections, leaked, checks)
}

/// The engine's run with the DPD table `table`: (final positions and velocities by id,
/// reflections, leaked at the last check, checks).
fn cell_engine_with(scene: &Scene, m: &Membrane, table: Dpd, policy: LeakPolicy) -> (Vec<Vec3>, Vec<Vec3>, u64, u64, u64) {
    let settings = Settings { dt: DT, seed: SEED, skin: 0.3, integrator: Integrator::VelocityVerlet, threads: 1 };
    let mut sim = Simulation::new(scene.state(), scene.sim_box([true; 3]), table, settings).unwrap();
    let bb = MembraneBounceBack::new(m, 1, 2, 3, CHECK, policy).unwrap();
    let report = bb.report();
    sim.add_boundary(Box::new(bb));
    sim.run(STEPS, 0, |_, _| {}).unwrap();
    let r = *report.lock().unwrap();
    let s = sim.state();
    let mut v = vec![Vec3::zeros(); s.len()];
    for k in 0..s.len() {
        v[s.ids[k] as usize - 1] = s.v[k];
    }
    (engine_positions(&sim), v, r.reflections, r.leaked, r.checks)
}

/// The membrane atoms are left out of LAMMPS's pair lists (bilayer and cytoskeleton start
/// coincident, a zero separation the pair style refuses); the engine skips them as a = γ = 0.
const MEMBRANE_APART: &str =
    "neigh_modify exclude type 1 1 exclude type 1 2 exclude type 2 2 exclude type 1 3 exclude type 1 4 exclude type 2 3 exclude type 2 4\n";

fn cell_deck(data: &Path) -> String {
    cell_deck_with(data, &cell_table(), "leak error")
}

/// The cell deck with the DPD table `table` and further `fix rbc/bounce` keywords `keywords`;
/// dumps the final velocities too.
fn cell_deck_with(data: &Path, table: &Dpd, keywords: &str) -> String {
    format!(
        "processors * 1 1\nunits lj\natom_style angle\natom_modify map array\nboundary p p p\ncomm_modify vel yes\n\
         read_data {}\nangle_style zero\nangle_coeff *\n{}neighbor 0.3 bin\n{MEMBRANE_APART}timestep {DT}\n\
         group fluid type 3 4\ngroup bilayer type 1\n\
         fix b fluid rbc/bounce angle_type 1 inner 3 outer 4 check {CHECK} {keywords}\nfix nve all nve\n\
         thermo_style custom step f_b[1] f_b[2]\nthermo 50\nrun {STEPS}\n\
         print \"REFLECTIONS $(f_b[1])\"\nprint \"LEAKED $(f_b[2])\"\n{DUMP}{VELOCITIES}",
        data.display(),
        pair_lines(table, 4)
    )
}

const VELOCITIES: &str = "write_dump all custom final_v.dump id vx vy vz modify sort id format float %.17g\n";

/// The engine, LAMMPS on one rank and LAMMPS on two ranks bounce the same fluid atoms off the
/// moving cell: equal reflection counts, the same trajectory, no leak.
#[test]
fn fluid_around_a_moving_cell_runs_the_native_trajectory_on_one_and_two_ranks() {
    let (scene, m) = cell_scene();
    let dir = scratch(SUITE, "cell");
    let data = dir.join("cell.data");
    scene.write_data(&data);
    let mut lammps = Vec::new();
    for ranks in [1, 2] {
        let rank_dir = dir.join(format!("np{ranks}"));
        std::fs::create_dir_all(&rank_dir).unwrap();
        let out = mpirun_lmp(ranks, &deck(&rank_dir, "in.cell", &cell_deck(&data)));
        assert!(out.contains(&format!("{ranks} by 1 by 1 MPI processor grid")), "{out}");
        lammps.push((printed(&out, "REFLECTIONS"), printed(&out, "LEAKED"), read_dump(&rank_dir.join("final.dump"))));
    }
    let (engine_x, reflections, leaked, checks) = cell_engine(&scene, &m);
    let (one, two) = (&lammps[0], &lammps[1]);
    let deviation = gap(&one.2, &engine_x);
    let ranks_gap = gap(&two.2, &one.2);
    let travel = gap(&one.2, &scene.particles.iter().map(|p| p.x).collect::<Vec<_>>());
    eprintln!(
        "cell, {STEPS} steps: engine {reflections} reflections, LAMMPS {} (1 rank) {} (2 ranks); \
         engine vs LAMMPS {deviation:e}, 1 vs 2 ranks {ranks_gap:e}; largest travel {travel:.3}",
        one.0, two.0
    );
    assert!(reflections > 50, "only {reflections} reflections: the test would be weak");
    assert_eq!(checks, STEPS / CHECK);
    assert_eq!((leaked, one.1, two.1), (0, 0.0, 0.0), "leaks");
    assert_eq!(one.0, reflections as f64, "reflections, LAMMPS 1 rank vs engine");
    assert_eq!(two.0, one.0, "reflections, 2 ranks vs 1 rank");
    assert!(deviation <= 1e-7, "LAMMPS and the engine part by {deviation:e}");
    assert!(ranks_gap <= 1e-7, "1 and 2 ranks part by {ranks_gap:e}");
}

/// Total linear momentum of velocities `v` by id (1-based) of the scene's particles.
fn momentum(scene: &Scene, v: &[Vec3]) -> Vec3 {
    scene.particles.iter().map(|p| v[p.id as usize - 1] * scene.masses[p.kind as usize]).sum()
}

/// The cell free in fluid with every pair inert, bilayer mass 2, fluid masses 1 (inner) and 1.5
/// (outer), so that the bounces and their reactions are the only interaction; the bilayer free
/// or `held`. The engine and LAMMPS on 1 and 2 ranks run the same trajectory (positions and
/// velocities), with the same reflections, and conserve total linear momentum when free.
fn free_cell_in_inert_fluid(held: bool) {
    let (scene, m) = cell_scene_with([2.0, 2.0, 1.0, 1.5], held);
    let inert = table(4, &[]);
    let dir = scratch(SUITE, if held { "held_cell" } else { "free_cell" });
    let data = dir.join("cell.data");
    scene.write_data(&data);
    let keywords = if held { "leak count held bilayer" } else { "leak count" };
    let mut lammps = Vec::new();
    for ranks in [1, 2] {
        let rank_dir = dir.join(format!("np{ranks}"));
        std::fs::create_dir_all(&rank_dir).unwrap();
        let text = cell_deck_with(&data, &inert, keywords);
        // Held by nothing, the free membrane stretches its edges (to ~1.9): the fix needs the
        // ghost cutoff to cover the longest bilayer edge plus the motion since the neighbour build.
        let text = if held { text } else { text.replace("comm_modify vel yes\n", "comm_modify vel yes cutoff 2.5\n") };
        let out = mpirun_lmp(ranks, &deck(&rank_dir, "in.cell", &text));
        assert!(out.contains(&format!("{ranks} by 1 by 1 MPI processor grid")), "{out}");
        let (x, v) = (read_dump(&rank_dir.join("final.dump")), read_dump(&rank_dir.join("final_v.dump")));
        lammps.push((printed(&out, "REFLECTIONS"), printed(&out, "LEAKED"), x, v));
    }
    let (engine_x, engine_v, reflections, leaked, _) = cell_engine_with(&scene, &m, inert, LeakPolicy::Count);
    let (one, two) = (&lammps[0], &lammps[1]);
    let initial: Vec<Vec3> = scene.particles.iter().map(|p| p.v).collect();
    let p0 = momentum(&scene, &initial);
    let scale: f64 = scene.particles.iter().map(|p| scene.masses[p.kind as usize] * p.v.norm()).sum();
    let drifts = [&engine_v, &one.3, &two.3].map(|v| (momentum(&scene, v) - p0).amax());
    let (dx, dv) = (gap(&one.2, &engine_x), gap(&one.3, &engine_v));
    let (rx, rv) = (gap(&two.2, &one.2), gap(&two.3, &one.3));
    let membrane_dv = (0..NV).map(|k| (engine_v[k] - initial[k]).amax()).fold(0.0, f64::max);
    eprintln!(
        "{} cell, no forces, {STEPS} steps: {reflections} reflections (LAMMPS {} / {}), leaked {leaked}; momentum {p0:?}, \
         drift engine / 1 rank / 2 ranks {drifts:?} (sum m|v| {scale:.0}); engine vs LAMMPS x {dx:e} v {dv:e}, \
         1 vs 2 ranks x {rx:e} v {rv:e}; largest bilayer velocity change {membrane_dv:.3}",
        if held { "held" } else { "free" },
        one.0,
        two.0
    );
    assert!(reflections > 200, "only {reflections} reflections: the test would be weak");
    assert_eq!((one.0, two.0), (reflections as f64, reflections as f64), "reflections, LAMMPS 1 and 2 ranks vs engine");
    assert_eq!((one.1, two.1), (leaked as f64, leaked as f64), "leaked, LAMMPS 1 and 2 ranks vs engine");
    for (what, d) in [("x, LAMMPS vs engine", dx), ("v, LAMMPS vs engine", dv), ("x, 2 vs 1 ranks", rx), ("v, 2 vs 1 ranks", rv)] {
        assert!(d <= 1e-9, "{what}: part by {d:e}");
    }
    if held {
        assert_eq!(membrane_dv, 0.0, "held bilayer atoms got a reaction");
    } else {
        assert!(membrane_dv > 0.1, "the bilayer got no reaction ({membrane_dv})");
        // Round-off of sums of ~10^4 terms; the old rule (no reaction) drifts by ~10^3 here.
        for d in drifts {
            assert!(d < 1e-13 * scale, "total momentum drifted by {d:e}");
        }
    }
}

#[test]
fn a_free_cell_in_inert_fluid_conserves_momentum_alike_in_the_engine_and_on_one_and_two_ranks() {
    free_cell_in_inert_fluid(false);
}

#[test]
fn a_held_bilayer_takes_no_reaction_alike_in_the_engine_and_on_one_and_two_ranks() {
    free_cell_in_inert_fluid(true);
}

// ---- Errors ----

/// `script` after the Couette setup must fail with a message containing `expected`.
fn refused(data: &Path, script: &str, expected: &str) {
    let mut lmp = lammps(STYLES);
    lmp.commands(&channel_deck(data, &channel_table()).replace("fix w fluid rbc/wall", "#")).unwrap();
    let e = lmp.commands(script).expect_err(script);
    let e = e.to_string();
    assert!(e.contains(expected), "{script:?}: {e:?} does not say {expected:?}");
}

#[test]
fn bad_arguments_are_refused_with_clear_messages() {
    let scene = channel_scene();
    let dir = scratch(SUITE, "errors");
    let data = dir.join("channel.data");
    scene.write_data(&data);
    let wall = |args: &str| format!("fix w fluid rbc/wall {args}\n");
    refused(&data, &wall("axis x lo 1 0 0 0 hi 7 0 0 0"), "periodic along x");
    refused(&data, &wall("axis q lo 1 0 0 0 hi 7 0 0 0"), "axis must be x, y or z");
    refused(&data, &wall("axis z lo 1 0 0 0"), "needs axis, lo and hi");
    refused(&data, &wall("axis z lo 1 0 0 0 hi 7 0 0"), "keyword hi needs 4 value(s)");
    refused(&data, &wall("axis z lo 5 0 0 0 hi 3 0 0 0"), "not below the upper one");
    refused(&data, &wall("axis z lo 1 0 0 0 hi 9 0 0 0"), "outside the box");
    refused(&data, &wall("axis z lo 1 0 0 0.5 hi 7 0 0 0"), "normal component");
    refused(&data, &wall("axis z lo 1 0 0 0 hi 7 0 0 0 speed 3"), "unknown keyword speed");
    // Wall atoms in the group are outside the channel before the first drift.
    refused(&data, &format!("fix w all rbc/wall axis z lo {WALL_LO} 0 0 0 hi {WALL_HI} 0 0 0\nrun 1\n"), "was already outside the channel");

    let bounce = |args: &str| format!("fix b fluid rbc/bounce {args}\n");
    refused(&data, &bounce("angle_type 1 inner 1"), "needs angle_type, inner and outer");
    refused(&data, &bounce("angle_type 1 inner 1 outer 1"), "must be different atom types");
    refused(&data, &bounce("angle_type 1 inner 1 outer 2 leak maybe"), "leak must be count or error");
    refused(&data, &bounce("angle_type 1 inner 1 outer 2 check 0 leak error"), "needs check N > 0");
    refused(&data, &bounce("angle_type 1 inner 1 outer 2 held nobody"), "held group nobody does not exist");
    refused(&data, &format!("{}run 0\n", bounce("angle_type 1 inner 1 outer 2")), "angle_type 1 does not exist");

    // On the cell: after fix nve, a membrane atom in the group, a wrong type.
    let (scene, _) = cell_scene();
    let data = scratch(SUITE, "errors_cell").join("cell.data");
    scene.write_data(&data);
    let setup = cell_deck(&data);
    let setup = &setup[..setup.find("fix b ").unwrap()];
    let cell_refused = |script: &str, expected: &str| {
        let mut lmp = lammps(STYLES);
        lmp.commands(&setup.replace("processors * 1 1\n", "")).unwrap();
        let e = lmp.commands(script).expect_err(script).to_string();
        assert!(e.contains(expected), "{script:?}: {e:?} does not say {expected:?}");
    };
    cell_refused("fix nve all nve\nfix b fluid rbc/bounce angle_type 1 inner 3 outer 4\nrun 0\n", "must be defined before fix nve");
    cell_refused("fix b all rbc/bounce angle_type 1 inner 3 outer 4\nrun 0\n", "is a bilayer vertex and in the fix group");
    cell_refused("group some type 2 3 4\nfix b some rbc/bounce angle_type 1 inner 3 outer 4\nrun 0\n", "has type 2, neither the inner");
    cell_refused("fix b fluid rbc/bounce angle_type 1 inner 4 outer 3 check 1 leak error\nrun 1\n", "fluid atoms are on the wrong side of a membrane");
}

// ---- Rank-local bounce on four ranks ----

/// The owning rank of every atom, by id, from a `write_dump ... id c_owner` file.
fn owners(path: &Path) -> Vec<u32> {
    let text = std::fs::read_to_string(path).unwrap();
    let rows = text.lines().skip_while(|l| !l.starts_with("ITEM: ATOMS")).skip(1);
    rows.map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap()).collect()
}

/// The moving, swelling cell of [`fluid_around_a_moving_cell_runs_the_native_trajectory_on_one_and_two_ranks`]
/// on a 2 x 2 x 1 grid of ranks: the bilayer spans all four subdomains, so its triangles are
/// built from ghost atoms of up to three other ranks (and their periodic images), new positions
/// are forwarded and reactions sent back every step. The reflections, positions and velocities
/// are those of one rank, and atoms do change ranks during the run (else the rebuilds after
/// migration would go untested).
#[test]
fn a_cell_spanning_four_ranks_bounces_as_on_one_rank() {
    let (scene, _) = cell_scene();
    let dir = scratch(SUITE, "four_ranks");
    let data = dir.join("cell.data");
    scene.write_data(&data);
    let owner_dump = |name: &str| format!("write_dump all custom {name} id c_owner modify sort id\n");
    let mut runs = Vec::new();
    for ranks in [1, 4] {
        let rank_dir = dir.join(format!("np{ranks}"));
        std::fs::create_dir_all(&rank_dir).unwrap();
        let text = cell_deck(&data).replace("processors * 1 1\n", "processors 2 2 1\n");
        let text = if ranks == 1 { text.replace("processors 2 2 1\n", "") } else { text };
        let text = text.replace("run ", &format!("compute owner all property/atom proc\nrun 0\n{}run ", owner_dump("first.dump")));
        let text = format!("{text}{}", owner_dump("last.dump"));
        let out = mpirun_lmp(ranks, &deck(&rank_dir, "in.cell", &text));
        if ranks == 4 {
            assert!(out.contains("2 by 2 by 1 MPI processor grid"), "{out}");
        }
        let (first, last) = (owners(&rank_dir.join("first.dump")), owners(&rank_dir.join("last.dump")));
        let migrated = first.iter().zip(&last).filter(|(a, b)| a != b).count();
        let (x, v) = (read_dump(&rank_dir.join("final.dump")), read_dump(&rank_dir.join("final_v.dump")));
        runs.push((printed(&out, "REFLECTIONS"), printed(&out, "LEAKED"), x, v, migrated));
    }
    let (one, four) = (&runs[0], &runs[1]);
    let (dx, dv) = (gap(&four.2, &one.2), gap(&four.3, &one.3));
    let bilayer_dv = (0..NV).map(|k| (one.3[k] - scene.particles[k].v).amax()).fold(0.0, f64::max);
    eprintln!(
        "cell on 4 ranks, {STEPS} steps: {} reflections (1 rank {}), leaked {}; {} atoms changed rank; \
         4 vs 1 ranks x {dx:e} v {dv:e}; largest bilayer velocity change {bilayer_dv:.3}",
        four.0, one.0, four.1, four.4
    );
    assert!(one.0 > 50.0, "only {} reflections: the test would be weak", one.0);
    assert!(bilayer_dv > 0.01, "the bilayer got no reaction ({bilayer_dv}): the reverse communication goes untested");
    assert_eq!(one.4, 0, "one rank owns everything");
    assert!(four.4 > 100, "only {} atoms changed rank: migration goes untested", four.4);
    assert_eq!((one.1, four.1), (0.0, 0.0), "leaks");
    assert_eq!(four.0, one.0, "reflections, 4 ranks vs 1 rank");
    assert!(dx <= 1e-7 && dv <= 1e-7, "1 and 4 ranks part by x {dx:e} v {dv:e}");
}

// ---- Restart ----

/// The steps before and after the restart file.
const BEFORE: u64 = 100;
const AFTER: u64 = 100;
/// Outer fluid atoms typed as inner, so that every check counts them as leaked.
const MISTYPED: usize = 5;

/// fix rbc/bounce keeps its counters through a restart file: the fluid around the moving cell
/// (with `MISTYPED` outer atoms typed inner, so the leak count is not zero), `write_restart`
/// after `BEFORE` steps, then `AFTER` more; read back in another process with a fix of the same
/// ID and style, it reports the counts of the restart step before running, and after `AFTER`
/// steps the same counts, positions and velocities as the uninterrupted run, bit for bit, on one
/// and two ranks.
#[test]
fn bounce_counters_survive_a_restart() {
    let (mut scene, _) = cell_scene();
    let centre = Vec3::repeat(SIDE / 2.0);
    let mut outer: Vec<usize> = (0..scene.particles.len()).filter(|&k| scene.particles[k].kind == 3).collect();
    outer.sort_by(|&a, &b| (scene.particles[b].x - centre).norm().total_cmp(&(scene.particles[a].x - centre).norm()));
    for &k in &outer[..MISTYPED] {
        scene.particles[k].kind = 2;
    }
    let dir = scratch(SUITE, "restart");
    let data = dir.join("cell.data");
    scene.write_data(&data);
    let whole = cell_deck_with(&data, &cell_table(), "leak count");
    let setup = &whole[..whole.find("fix b ").unwrap()];
    // What a restart file does not hold: communication of velocities is kept, but the pair,
    // angle and neighbour settings are given again, as are the fixes.
    let again = format!(
        "processors * 1 1\nread_restart state.{BEFORE}\ncomm_modify vel yes\nangle_style zero\nangle_coeff *\n{}neighbor 0.3 bin\n{MEMBRANE_APART}",
        pair_lines(&cell_table(), 4)
    );
    let fixes = format!("fix b fluid rbc/bounce angle_type 1 inner 3 outer 4 check {CHECK} leak count\nfix nve all nve\nthermo_style custom step f_b[1] f_b[2]\nthermo 50\n");
    let counts = |tag: &str| format!("print \"{tag}REFLECTIONS $(f_b[1])\"\nprint \"{tag}LEAKED $(f_b[2])\"\n");
    let finish = format!("{}{DUMP}{VELOCITIES}", counts(""));
    let unbroken = format!("{setup}{fixes}run {BEFORE}\n{}write_restart state.{BEFORE}\nrun {AFTER}\n{finish}", counts("AT_RESTART_"));
    let continued = format!("{again}{fixes}{}run {AFTER}\n{finish}", counts("AT_RESTART_"));
    for ranks in [1, 2] {
        let rank_dir = dir.join(format!("np{ranks}"));
        std::fs::create_dir_all(&rank_dir).unwrap();
        let mut results = Vec::new();
        for (name, text) in [("in.unbroken", &unbroken), ("in.continued", &continued)] {
            let out = mpirun_lmp(ranks, &deck(&rank_dir, name, text));
            assert!(out.contains(&format!("{ranks} by 1 by 1 MPI processor grid")), "{out}");
            let keys = ["AT_RESTART_REFLECTIONS", "AT_RESTART_LEAKED", "REFLECTIONS", "LEAKED"];
            let counters: Vec<f64> = keys.iter().map(|k| printed(&out, k)).collect();
            let (x, v) = (read_dump(&rank_dir.join("final.dump")), read_dump(&rank_dir.join("final_v.dump")));
            results.push((counters, x, v));
        }
        let (unbroken, continued) = (&results[0], &results[1]);
        eprintln!(
            "bounce restart, {ranks} rank(s): reflections {} at step {BEFORE}, {} at {}; leaked {} / {}; continued {:?}",
            unbroken.0[0],
            unbroken.0[2],
            BEFORE + AFTER,
            unbroken.0[1],
            unbroken.0[3],
            continued.0
        );
        assert!(unbroken.0[0] > 20.0 && unbroken.0[2] > unbroken.0[0], "reflections {:?}: the test would be weak", unbroken.0);
        assert_eq!(unbroken.0[1], MISTYPED as f64, "leaked at the restart step: the mistyped atoms");
        assert_eq!(continued.0, unbroken.0, "{ranks} rank(s): counters at and after the restart");
        assert!(continued.1 == unbroken.1, "{ranks} rank(s): positions differ, by up to {:e}", gap(&continued.1, &unbroken.1));
        assert!(continued.2 == unbroken.2, "{ranks} rank(s): velocities differ, by up to {:e}", gap(&continued.2, &unbroken.2));
    }
}
