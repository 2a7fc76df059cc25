//! `pair_style rbc/dpd` inside LAMMPS (feature `lammps`; `bash scripts/test.sh` builds the
//! plugin first). On a random periodic two-type DPD box the plugin must give the native kernel's
//! forces, energy and virial (noise included: the same counter-based numbers), with newton_pair
//! on and off; its deterministic part must equal LAMMPS's own `pair_style dpd` and `dpd/ext`; it
//! must thermostat a fluid to kBT as `pair_style dpd` does; two MPI ranks must give the one-rank
//! energy and trajectory; coefficients and seed must survive restart and data files.
//!
//! These tests fail, never skip, when LAMMPS or the plugin is missing.
#![cfg(feature = "lammps")]

mod common;
mod lammps_common;

use common::{assert_dpd_water_structure, radial_distribution};
use lammps_common::{assert_virial, read_dump, relative, lammps, max_relative, mpirun_lmp, printed, run, scratch};
use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::StandardNormal;
use rbc::engine::{Integrator, Particle, Settings, SimBox, Simulation, State};
use rbc::kernels::dpd::{self, Dpd, DpdCoeffs};
use rbc::kernels::Tally;
use rbc::lammps::driver::Lammps;
use rbc::Vec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const STYLES: &[(&str, &str)] = &[("pair", "rbc/dpd")];
const SUITE: &str = "lammps_pair";
const SEED: u32 = 2024;
const DT: f64 = 0.01;

/// Coefficients of the type pairs (1,1), (2,2), (1,2): different a, γ, cutoffs and weight
/// exponents, so that a mix-up of any of them shows.
const C11: DpdCoeffs = DpdCoeffs { a: 25.0, gamma: 4.5, rc: 1.0, s: 1.0 };
const C22: DpdCoeffs = DpdCoeffs { a: 30.0, gamma: 6.0, rc: 1.0, s: 0.5 };
const C12: DpdCoeffs = DpdCoeffs { a: 35.0, gamma: 3.0, rc: 0.9, s: 0.25 };

/// A periodic cubic box of DPD particles of two types.
struct Fluid {
    side: f64,
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    /// LAMMPS types, 1 or 2.
    types: Vec<u32>,
}

impl Fluid {
    /// ρ = 3 in a box of edge `side`, uniformly random positions, types and Gaussian velocities.
    fn random(side: f64, seed: u64) -> Fluid {
        let mut rng = StdRng::seed_from_u64(seed);
        let n = (3.0 * side.powi(3)).round() as usize;
        let mut draw = |scale: f64| Vec3::from_fn(|_, _| scale * rng.gen::<f64>());
        let x: Vec<Vec3> = (0..n).map(|_| draw(side)).collect();
        let mut rng = StdRng::seed_from_u64(seed + 1);
        let v = (0..n).map(|_| Vec3::from_fn(|_, _| rng.sample(StandardNormal))).collect();
        let types = (0..n).map(|_| rng.gen_range(1..=2)).collect();
        Fluid { side, x, v, types }
    }

    fn write_data(&self, path: &Path) {
        let mut s = format!("rbc/dpd test fluid\n\n{} atoms\n2 atom types\n\n", self.x.len());
        for axis in ["x", "y", "z"] {
            writeln!(s, "0 {} {axis}lo {axis}hi", self.side).unwrap();
        }
        s += "\nMasses\n\n1 1.0\n2 1.0\n\nAtoms # atomic\n\n";
        for (i, (p, t)) in self.x.iter().zip(&self.types).enumerate() {
            writeln!(s, "{} {t} {} {} {}", i + 1, p.x, p.y, p.z).unwrap();
        }
        s += "\nVelocities\n\n";
        for (i, u) in self.v.iter().enumerate() {
            writeln!(s, "{} {} {} {}", i + 1, u.x, u.y, u.z).unwrap();
        }
        std::fs::write(path, s).unwrap();
    }

    /// Every pair within `rc` under the minimum image, with its displacement `x_j - x_i`.
    fn pairs(&self, rc: f64) -> (Vec<[u32; 2]>, Vec<Vec3>) {
        let (mut pairs, mut d) = (Vec::new(), Vec::new());
        for i in 0..self.x.len() {
            for j in i + 1..self.x.len() {
                let r = (self.x[j] - self.x[i]).map(|c| c - self.side * (c / self.side).round());
                if r.norm_squared() < rc * rc {
                    pairs.push([i as u32, j as u32]);
                    d.push(r);
                }
            }
        }
        (pairs, d)
    }

    /// The native kernel's forces and tally at `step`, ids = LAMMPS atom ids (1-based).
    fn native(&self, table: &Dpd, seed: u32, step: u64) -> (Vec<Vec3>, Tally) {
        let (pairs, d) = self.pairs(1.0);
        let types: Vec<u32> = self.types.iter().map(|t| t - 1).collect();
        let ids: Vec<u32> = (1..=self.x.len() as u32).collect();
        let mut f = vec![Vec3::zeros(); self.x.len()];
        let tally = dpd::accumulate_displaced(table, &pairs, &d, &self.v, &types, &ids, seed, step, DT, &mut f)
            .expect("native kernel");
        (f, tally)
    }
}

fn table(kbt: f64, c11: DpdCoeffs, c22: DpdCoeffs, c12: DpdCoeffs) -> Dpd {
    Dpd::new(kbt, 2, &[(0, 0, c11), (1, 1, c22), (0, 1, c12)]).unwrap()
}

fn coeff_line(i: u32, j: u32, c: &DpdCoeffs) -> String {
    format!("pair_coeff {i} {j} {} {} {} {}\n", c.a, c.gamma, c.rc, c.s)
}

/// The deck up to the pair style: the data file, ghost velocities, `newton_pair`, timestep.
fn setup(data: &Path, newton_pair: &str) -> String {
    format!(
        "units lj\natom_style atomic\natom_modify map array\nboundary p p p\nnewton {newton_pair}\n\
         comm_modify vel yes\nread_data {}\ntimestep {DT}\nneighbor 0.3 bin\n",
        data.display()
    )
}

fn rbc_dpd(kbt: f64, seed: u32, c11: &DpdCoeffs, c22: &DpdCoeffs, c12: &DpdCoeffs) -> String {
    format!("pair_style rbc/dpd {kbt} 1.0 {seed}\n{}{}{}", coeff_line(1, 1, c11), coeff_line(2, 2, c22), coeff_line(1, 2, c12))
}

const MEASURE: &str = "compute w all pressure NULL virial\ncompute pea all pe/atom\n\
    thermo_style custom step pe c_w[1]\nthermo_modify norm no\nrun 0\n";

struct Measured {
    f: Vec<Vec3>,
    pe: f64,
    e_atom: Vec<f64>,
    virial: [f64; 6],
}

fn measure(lmp: &mut Lammps, side: f64) -> Measured {
    let f = lmp.gather_vec3("f").unwrap();
    let pe = lmp.thermo("pe").unwrap();
    let e_atom = lmp.gather_f64("c_pea", 1).unwrap();
    let p = lmp.compute_vector("w", 6).unwrap();
    Measured { f, pe, e_atom, virial: std::array::from_fn(|k| p[k] * side.powi(3)) }
}

/// Writes `fluid` to a data file and runs `pair` (the pair style lines) on it.
fn lammps_forces(fluid: &Fluid, name: &str, newton_pair: &str, pair: &str, extra: &str) -> Measured {
    let data = scratch(SUITE, name).join("fluid.data");
    fluid.write_data(&data);
    let mut lmp = lammps(STYLES);
    run(&mut lmp, &setup(&data, newton_pair));
    run(&mut lmp, pair);
    run(&mut lmp, extra);
    run(&mut lmp, MEASURE);
    assert_eq!(lmp.setting("newton_pair"), (newton_pair == "on") as i32);
    measure(&mut lmp, fluid.side)
}

/// Step 0 of a 3000-particle two-type box: forces (conservative, dissipative and random), energy,
/// per-atom energies (half of each pair's to each atom) and virial equal the native kernel's,
/// with newton_pair on and off.
#[test]
fn forces_energy_and_virial_match_the_native_kernel() {
    let fluid = Fluid::random(10.0, 1);
    let kernel = table(1.0, C11, C22, C12);
    let (f, tally) = fluid.native(&kernel, SEED, 0);
    let mut e_atom = vec![0.0; fluid.x.len()];
    let (pairs, d) = fluid.pairs(1.0);
    for (p, r) in pairs.iter().zip(&d) {
        let pair = kernel.pair(fluid.types[p[0] as usize] as usize - 1, fluid.types[p[1] as usize] as usize - 1);
        let (e, _) = dpd::dpd_pair(pair, r, &Vec3::zeros(), 0.0, 1.0).unwrap();
        e_atom[p[0] as usize] += 0.5 * e;
        e_atom[p[1] as usize] += 0.5 * e;
    }
    let escale = e_atom.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let pair = rbc_dpd(1.0, SEED, &C11, &C22, &C12);
    for newton in ["on", "off"] {
        let got = lammps_forces(&fluid, &format!("native_{newton}"), newton, &pair, "");
        let ferr = max_relative(&got.f, &f);
        assert!(ferr <= 1e-10, "newton {newton}: forces differ from the native kernel by {ferr:e} (relative)");
        assert!(relative(got.pe, tally.energy) <= 1e-10, "newton {newton}: pe {} vs native {}", got.pe, tally.energy);
        let eerr = got.e_atom.iter().zip(&e_atom).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / escale;
        assert!(eerr <= 1e-10, "newton {newton}: per-atom energies differ by {eerr:e}");
        assert_virial(&got.virial, &tally.virial, 1e-10, &format!("newton {newton}"));
    }
}

/// With a = 0 and all velocities zero only the random force is left: LAMMPS draws the native
/// kernel's numbers for the same seed and step (here step 7), and other steps or seeds differ.
#[test]
fn random_forces_are_the_native_noise() {
    let mut fluid = Fluid::random(8.0, 2);
    fluid.v.iter_mut().for_each(|v| *v = Vec3::zeros());
    let noise_only = |c: DpdCoeffs| DpdCoeffs { a: 0.0, ..c };
    let (c11, c22, c12) = (noise_only(C11), noise_only(C22), noise_only(C12));
    let kernel = table(1.0, c11, c22, c12);
    let got = lammps_forces(&fluid, "noise", "on", &rbc_dpd(1.0, SEED, &c11, &c22, &c12), "reset_timestep 7\n");
    let (f7, _) = fluid.native(&kernel, SEED, 7);
    let err = max_relative(&got.f, &f7);
    assert!(err <= 1e-12, "random forces differ from the native noise by {err:e}");
    let (f8, _) = fluid.native(&kernel, SEED, 8);
    let (g7, _) = fluid.native(&kernel, SEED + 1, 7);
    assert!(max_relative(&got.f, &f8) > 0.1 && max_relative(&got.f, &g7) > 0.1, "the noise must change with step and seed");
}

/// An independent check of the deterministic part: at T = 0 (no noise) the conservative and
/// dissipative forces, energy and virial equal LAMMPS's `pair_style dpd` (weight exponent 1)
/// and `pair_style dpd/ext` with no perpendicular friction (exponent s ≠ 1).
#[test]
fn deterministic_part_matches_lammps_pair_dpd_and_dpd_ext() {
    let fluid = Fluid::random(8.0, 3);
    let unit = |c: DpdCoeffs| DpdCoeffs { s: 1.0, ..c };
    let cases = [
        (
            "dpd",
            [unit(C11), unit(C22), unit(C12)],
            format!(
                "pair_style dpd 0.0 1.0 4321\npair_coeff 1 1 {} {} {}\npair_coeff 2 2 {} {} {}\npair_coeff 1 2 {} {} {}\n",
                C11.a, C11.gamma, C11.rc, C22.a, C22.gamma, C22.rc, C12.a, C12.gamma, C12.rc
            ),
        ),
        ("dpd_ext", [C11, C22, C12], {
            let mut s = String::from("pair_style dpd/ext 0.0 1.0 4321\n");
            for (i, j, c) in [(1, 1, C11), (2, 2, C22), (1, 2, C12)] {
                writeln!(s, "pair_coeff {i} {j} {} {} 0.0 {} 1.0 {}", c.a, c.gamma, c.s, c.rc).unwrap();
            }
            s
        }),
    ];
    for (name, [c11, c22, c12], builtin) in cases {
        let want = lammps_forces(&fluid, &format!("{name}_builtin"), "on", &builtin, "");
        let got = lammps_forces(&fluid, &format!("{name}_rbc"), "on", &rbc_dpd(0.0, SEED, &c11, &c22, &c12), "");
        let ferr = max_relative(&got.f, &want.f);
        assert!(ferr <= 1e-10, "T = 0: forces differ from pair_style {name} by {ferr:e}");
        assert!(relative(got.pe, want.pe) <= 1e-10, "pe {} vs pair_style {name} {}", got.pe, want.pe);
        assert_virial(&got.virial, &want.virial, 1e-10, name);
        // The native kernel at kBT = 0 too, so that the comparison above is not vacuous.
        let (f, _) = fluid.native(&table(0.0, c11, c22, c12), SEED, 0);
        assert!(max_relative(&got.f, &f) <= 1e-10);
    }
}

/// Mean and standard error of the mean of block averages.
fn mean_and_error(blocks: &[f64]) -> (f64, f64) {
    let n = blocks.len() as f64;
    let mean = blocks.iter().sum::<f64>() / n;
    let var = blocks.iter().map(|b| (b - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Temperature of a ρ = 3, a = 25, γ = 4.5, kBT = 1, Δt = 0.01 fluid thermostatted by `pair`
/// (velocity Verlet, `fix nve`): block averages of the kinetic temperature after equilibration,
/// written by `fix ave/time` to a file.
fn thermostat_blocks(name: &str, pair: &str, nblocks: usize, block_steps: usize) -> Vec<f64> {
    let file = scratch(SUITE, "thermostat").join(format!("{name}.txt"));
    let mut lmp = lammps(STYLES);
    run(
        &mut lmp,
        &format!(
            "units lj\natom_style atomic\nboundary p p p\ncomm_modify vel yes\n\
             region box block 0 5 0 5 0 5\ncreate_box 1 box\ncreate_atoms 1 random 375 8113 box\n\
             mass 1 1.0\nvelocity all create 1.0 5521 loop geom\n{pair}\n\
             neighbor 0.3 bin\nneigh_modify every 1 delay 0 check yes\ntimestep {DT}\n\
             fix nve all nve\nthermo 0\nrun 500\nreset_timestep 0\n\
             fix t all ave/time 10 {n} {block_steps} c_thermo_temp file {file}\nrun {total}\n",
            n = block_steps / 10,
            file = file.display(),
            total = nblocks * block_steps
        ),
    );
    drop(lmp);
    let blocks: Vec<f64> = std::fs::read_to_string(&file)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(blocks.len(), nblocks, "{}", file.display());
    blocks
}

/// rbc/dpd holds the fluid at kBT within the integrator's known bias at Δt = 0.01 (about +1 %,
/// docs/kernels/dpd.md), and agrees with LAMMPS's `pair_style dpd` (same integrator, its own
/// random numbers) within the statistical error of the two.
#[test]
fn thermostat_holds_kbt_like_pair_dpd() {
    let (nblocks, steps) = (12, 800);
    let ours = thermostat_blocks("rbc", "pair_style rbc/dpd 1.0 1.0 777\npair_coeff 1 1 25.0 4.5", nblocks, steps);
    let theirs = thermostat_blocks("dpd", "pair_style dpd 1.0 1.0 777\npair_coeff 1 1 25.0 4.5", nblocks, steps);
    let ((t, dt_), (t_ref, dt_ref)) = (mean_and_error(&ours), mean_and_error(&theirs));
    eprintln!("T rbc/dpd = {t:.4} ± {dt_:.4}, pair_style dpd = {t_ref:.4} ± {dt_ref:.4}");
    assert!(dt_ > 0.0 && dt_ < 0.01, "block error {dt_} out of the expected range");
    assert!((t - 1.0).abs() <= 4.0 * dt_ + 0.01, "T = {t} ± {dt_} is not kBT = 1 (allowing the +1 % Δt bias)");
    let joint = (dt_ * dt_ + dt_ref * dt_ref).sqrt();
    assert!((t - t_ref).abs() <= 4.0 * joint, "T = {t} ± {dt_} vs pair_style dpd {t_ref} ± {dt_ref}");
}

/// A deck for `lmp` under mpirun (which finds the plugin through LAMMPS_PLUGIN_PATH): the step-0 energy printed with all digits, then 100 steps of
/// `fix nve`, and the final unwrapped positions dumped sorted by id.
fn trajectory_deck(dir: &Path, data: &Path, seed: u32) -> PathBuf {
    let deck = format!(
        "processors * 1 1\n{}{}\
         thermo_style custom step pe\nthermo_modify norm no\nrun 0\n\
         print \"E0 $(pe:%.17g)\"\nfix nve all nve\nrun 100\n\
         write_dump all custom final.dump id xu yu zu modify sort id format float %.17g\n",
        setup(data, "on"),
        rbc_dpd(1.0, seed, &C11, &C22, &C12),
    );
    let path = dir.join(format!("in.traj{seed}"));
    std::fs::write(&path, deck).unwrap();
    path
}

/// Two MPI ranks give the one-rank step-0 energy and, since the noise is keyed on atom ids and
/// not on a per-rank stream, the one-rank trajectory over 100 steps up to round-off growth,
/// while atoms cross the boundary between the two subdomains.
#[test]
fn two_ranks_give_the_one_rank_energy_and_trajectory() {
    let fluid = Fluid::random(8.0, 4);
    let dir = scratch(SUITE, "mpi");
    let data = dir.join("fluid.data");
    fluid.write_data(&data);
    let mut result = Vec::new();
    for ranks in [1, 2] {
        let rank_dir = dir.join(format!("np{ranks}"));
        std::fs::create_dir_all(&rank_dir).unwrap();
        let out = mpirun_lmp(ranks, &trajectory_deck(&rank_dir, &data, SEED));
        assert!(out.contains(&format!("{ranks} by 1 by 1 MPI processor grid")), "{out}");
        result.push((printed(&out, "E0"), read_dump(&rank_dir.join("final.dump"))));
    }
    let ((e1, x1), (e2, x2)) = (&result[0], &result[1]);
    assert!(relative(*e2, *e1) <= 1e-10, "step-0 energy on 2 ranks {e2} vs 1 rank {e1}");

    let half = fluid.side / 2.0;
    let side_of = |p: &Vec3| (p.x.rem_euclid(fluid.side) / half).floor();
    let crossed = fluid.x.iter().zip(x1).filter(|(a, b)| side_of(a) != side_of(b)).count();
    assert!(crossed > 10, "only {crossed} atoms changed subdomain");

    let drift = x1.iter().zip(x2).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
    let other_seed = {
        let rank_dir = dir.join("np1_seed");
        std::fs::create_dir_all(&rank_dir).unwrap();
        mpirun_lmp(1, &trajectory_deck(&rank_dir, &data, SEED + 1));
        read_dump(&rank_dir.join("final.dump"))
    };
    let seed_change = x1.iter().zip(&other_seed).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
    eprintln!("{crossed} atoms changed subdomain; 1 vs 2 ranks after 100 steps: {drift:e}; another seed: {seed_change:e}");
    assert!(drift <= 1e-9, "trajectories on 1 and 2 ranks part by {drift:e} after 100 steps");
    assert!(seed_change > 1e-3, "another seed must give another trajectory ({seed_change:e})");
}

/// The native engine and LAMMPS run the same trajectory: same fluid, seed and integration
/// order (velocity Verlet, forces at step n keyed on step n), so after 100 steps the positions
/// agree up to the growth of round-off (the two sum the forces in different orders), while
/// another seed gives another trajectory.
#[test]
fn the_native_engine_runs_the_same_trajectory() {
    let fluid = Fluid::random(8.0, 8);
    let dir = scratch(SUITE, "engine");
    let deck = trajectory_deck(&dir, &{
        let data = dir.join("fluid.data");
        fluid.write_data(&data);
        data
    }, SEED);
    mpirun_lmp(1, &deck);
    let lammps = read_dump(&dir.join("final.dump"));

    let engine = |seed: u32| {
        let mut state = State::new(vec![1.0, 1.0]);
        for (k, (x, v)) in fluid.x.iter().zip(&fluid.v).enumerate() {
            // LAMMPS's atom IDs, so that the noise is keyed alike.
            state.push(Particle { x: *x, v: *v, kind: fluid.types[k] - 1, id: k as u32 + 1, molecule: 0, frozen: false });
        }
        let sim_box = SimBox::cube(fluid.side).unwrap();
        let settings = Settings { dt: DT, seed, skin: 0.3, integrator: Integrator::VelocityVerlet, threads: 1 };
        let mut sim = Simulation::new(state, sim_box, table(1.0, C11, C22, C12), settings).unwrap();
        sim.run(100, 0, |_, _| {}).unwrap();
        let (state, sim_box) = (sim.state(), sim.sim_box());
        let mut x = vec![Vec3::zeros(); state.len()];
        for k in 0..state.len() {
            x[state.ids[k] as usize - 1] = state.unwrapped(sim_box, k);
        }
        x
    };
    let gap = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max);
    let same = gap(&engine(SEED), &lammps);
    let other = gap(&engine(SEED + 1), &lammps);
    eprintln!("engine vs LAMMPS after 100 steps: {same:e}; with another seed: {other:e}");
    assert!(same <= 1e-8, "the engine and LAMMPS part by {same:e} after 100 steps");
    assert!(other > 1e-3, "another seed must give another trajectory ({other:e})");
}

/// Coefficients, temperature and seed survive write_restart/read_restart and
/// write_data (pair ij)/read_data: the forces, noise included, are the same afterwards.
#[test]
fn survives_restart_and_data_files() {
    let fluid = Fluid::random(6.0, 5);
    let dir = scratch(SUITE, "roundtrip");
    let data = dir.join("fluid.data");
    fluid.write_data(&data);
    let (written, restart) = (dir.join("written.data"), dir.join("fluid.restart"));
    let mut lmp = lammps(STYLES);
    run(&mut lmp, &setup(&data, "on"));
    run(&mut lmp, &rbc_dpd(1.0, SEED, &C11, &C22, &C12));
    run(&mut lmp, MEASURE);
    let before = measure(&mut lmp, fluid.side);
    run(&mut lmp, &format!("write_data {} pair ij\nwrite_restart {}\n", written.display(), restart.display()));
    drop(lmp);

    let mut lmp = lammps(STYLES);
    run(&mut lmp, &format!("read_restart {}\n", restart.display()));
    run(&mut lmp, MEASURE);
    let from_restart = measure(&mut lmp, fluid.side);
    drop(lmp);

    let mut lmp = lammps(STYLES);
    run(
        &mut lmp,
        &format!(
            "units lj\natom_style atomic\natom_modify map array\ncomm_modify vel yes\n\
             pair_style rbc/dpd 1.0 1.0 {SEED}\nread_data {}\ntimestep {DT}\n",
            written.display()
        ),
    );
    run(&mut lmp, MEASURE);
    let from_data = measure(&mut lmp, fluid.side);
    for (what, m) in [("read_restart", &from_restart), ("write_data", &from_data)] {
        let ferr = max_relative(&m.f, &before.f);
        assert!(ferr <= 1e-14, "forces after {what} differ by {ferr:e}");
        assert!(relative(m.pe, before.pe) <= 1e-14, "pe after {what}: {} vs {}", m.pe, before.pe);
    }
}

/// `single()` (through `compute pair/local`) gives each pair's conservative energy and force:
/// they sum to the style's energy and to the native kernel's conservative forces.
#[test]
fn single_gives_the_conservative_pair() {
    let fluid = Fluid::random(6.0, 6);
    let data = scratch(SUITE, "single").join("fluid.data");
    fluid.write_data(&data);
    let mut lmp = lammps(STYLES);
    run(&mut lmp, &setup(&data, "on"));
    run(&mut lmp, &rbc_dpd(1.0, SEED, &C11, &C22, &C12));
    run(
        &mut lmp,
        "compute pl all pair/local eng force\ncompute esum all reduce sum c_pl[1] inputs local\n\
         compute fsum all reduce sum c_pl[2] inputs local\nthermo_style custom step pe c_esum c_fsum\n\
         thermo_modify norm no\nrun 0\n",
    );
    let (pe, esum, fsum) = (lmp.thermo("pe").unwrap(), lmp.compute_scalar("esum").unwrap(), lmp.compute_scalar("fsum").unwrap());
    // Native: Σ a ω over pairs (the conservative force along the pair, positive = repulsive).
    let kernel = table(0.0, C11, C22, C12);
    let (pairs, d) = fluid.pairs(1.0);
    let (mut energy, mut force) = (0.0, 0.0);
    for (p, r) in pairs.iter().zip(&d) {
        let pair = kernel.pair(fluid.types[p[0] as usize] as usize - 1, fluid.types[p[1] as usize] as usize - 1);
        let (e, fj) = dpd::dpd_pair(pair, r, &Vec3::zeros(), 0.0, 1.0).unwrap();
        energy += e;
        force += fj.dot(r) / r.norm();
    }
    assert!(relative(esum, pe) <= 1e-12 && relative(esum, energy) <= 1e-10, "single() energies {esum}, pe {pe}, native {energy}");
    assert!(relative(fsum, force) <= 1e-10, "single() forces sum to {fsum}, native {force}");
}

/// What the style refuses, with messages that say what to do.
#[test]
fn refuses_missing_settings() {
    let fluid = Fluid::random(4.0, 7);
    let data = scratch(SUITE, "errors").join("fluid.data");
    fluid.write_data(&data);
    let base = |comm: &str| {
        format!("units lj\natom_style atomic\nboundary p p p\ncomm_modify vel {comm}\nread_data {}\n", data.display())
    };
    let failure = |deck: &str| {
        let mut lmp = lammps(STYLES);
        match lmp.commands(deck) {
            Ok(()) => lmp.commands("run 0").expect_err("the deck must fail").to_string(),
            Err(e) => e.to_string(),
        }
    };
    let pair = rbc_dpd(1.0, SEED, &C11, &C22, &C12);
    let err = failure(&(base("no") + &pair));
    assert!(err.contains("comm_modify vel yes"), "{err}");
    let err = failure(&(base("yes") + "pair_style rbc/dpd 1.0 1.0 1\n" + &coeff_line(1, 1, &C11) + &coeff_line(2, 2, &C22)));
    assert!(err.contains("no coefficients for atom types 1 and 2") && err.contains("does not mix"), "{err}");
    let err = failure(&(base("yes") + "pair_style rbc/dpd 1.0 1.0 1\npair_coeff 1 1 25 -1\n"));
    assert!(err.contains("friction γ = -1"), "{err}");
    let err = failure(&(base("yes") + "pair_style rbc/dpd 1.0 1.0 4294967296\n"));
    assert!(err.contains("seed 4294967296"), "{err}");
    let err = failure(
        "units lj\natom_style bond\ncomm_modify vel yes\nregion b block 0 4 0 4 0 4\ncreate_box 1 b bond/types 1 \
         extra/bond/per/atom 1\ncreate_atoms 1 random 20 1 b\nmass 1 1\nspecial_bonds lj 0 0.5 0\n\
         pair_style rbc/dpd 1.0 1.0 1\npair_coeff 1 1 25 4.5\nbond_style zero\nbond_coeff 1\n",
    );
    assert!(err.contains("special_bonds lj factor 0.5"), "{err}");
}

/// Timing against LAMMPS's `pair_style dpd` on the same 24,000-particle fluid (one rank; the
/// ratio, not the absolute times, is what to read):
/// `bash scripts/test.sh --test lammps_pair -- --ignored --nocapture timing`.
#[test]
#[ignore = "timing report, run by hand"]
fn timing_against_pair_dpd() {
    for pair in ["pair_style dpd 1.0 1.0 777\npair_coeff 1 1 25.0 4.5", "pair_style rbc/dpd 1.0 1.0 777\npair_coeff 1 1 25.0 4.5"] {
        let mut lmp = lammps(STYLES);
        run(
            &mut lmp,
            &format!(
                "units lj\natom_style atomic\ncomm_modify vel yes\nregion box block 0 20 0 20 0 20\n\
                 create_box 1 box\ncreate_atoms 1 random 24000 8113 box\nmass 1 1.0\n\
                 velocity all create 1.0 5521 loop geom\n{pair}\nneighbor 0.3 bin\n\
                 neigh_modify every 1 delay 0 check yes\ntimestep {DT}\nfix nve all nve\nthermo 0\nrun 100\n"
            ),
        );
        let start = std::time::Instant::now();
        run(&mut lmp, "run 500");
        let seconds = start.elapsed().as_secs_f64();
        eprintln!("{}: {:.2} M particle-steps/s", pair.lines().next().unwrap(), 24000.0 * 500.0 / seconds / 1e6);
    }
}

/// g(r) of the thermostat fluid (ρ = 3, a = 25, γ = 4.5, rc = 1, kBT = 1, Δt = 0.01, velocity
/// Verlet): `RDF_BINS` bins of [0, `RDF_RANGE`), sampled every `RDF_EVERY` steps after 500
/// steps of equilibration, `RDF_BLOCK` steps a block.
const RDF_RANGE: f64 = 2.0;
const RDF_BINS: usize = 40;
const RDF_EVERY: usize = 20;
const RDF_BLOCK: usize = 200;
const RDF_SIDE: f64 = 10.0;

/// Block averages of g(r) (`[block][bin]`) of `pair_style dpd` with conservative strength `a`
/// on 3000 particles at ρ = 3: `compute rdf` averaged by `fix ave/time` into a file, read back.
/// LAMMPS divides by `N (N − 1)` where the engine's `radial_distribution` divides by `N²`; the
/// blocks are returned in the engine's convention.
fn lammps_rdf_blocks(name: &str, a: f64, nblocks: usize) -> Vec<Vec<f64>> {
    let n = (3.0 * RDF_SIDE.powi(3)).round() as usize;
    let file = scratch(SUITE, "rdf").join(format!("{name}.txt"));
    let mut lmp = lammps(STYLES);
    run(
        &mut lmp,
        &format!(
            "units lj\natom_style atomic\nboundary p p p\ncomm_modify vel yes cutoff {comm}\n\
             region box block 0 {RDF_SIDE} 0 {RDF_SIDE} 0 {RDF_SIDE}\ncreate_box 1 box\n\
             create_atoms 1 random {n} 8113 box\nmass 1 1.0\nvelocity all create 1.0 5521 loop geom\n\
             pair_style dpd 1.0 1.0 777\npair_coeff 1 1 {a} 4.5\n\
             neighbor 0.3 bin\nneigh_modify every 1 delay 0 check yes\ntimestep {DT}\n\
             fix nve all nve\nthermo 0\nrun 500\nreset_timestep 0\n\
             compute rdf all rdf {RDF_BINS} cutoff {RDF_RANGE}\n\
             fix g all ave/time {RDF_EVERY} {repeat} {RDF_BLOCK} c_rdf[*] mode vector file {file}\n\
             run {total}\n",
            comm = RDF_RANGE + 0.5,
            repeat = RDF_BLOCK / RDF_EVERY,
            file = file.display(),
            total = nblocks * RDF_BLOCK
        ),
    );
    drop(lmp);
    // Per block: a line `step rows`, then one line `row r g(r) coordination` per bin.
    let text = std::fs::read_to_string(&file).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
        .collect();
    let to_engine = (n as f64 - 1.0) / n as f64;
    let blocks: Vec<Vec<f64>> =
        rows.chunks(RDF_BINS + 1).map(|b| b[1..].iter().map(|row| row[2] * to_engine).collect()).collect();
    assert!(blocks.len() == nblocks && blocks.iter().all(|b| b.len() == RDF_BINS), "{}", file.display());
    let r_first = rows[1][1];
    assert!((r_first - 0.5 * RDF_RANGE / RDF_BINS as f64).abs() < 1e-9, "LAMMPS bin centres start at {r_first}");
    blocks
}

/// The same in the native engine (its own random start and noise), sampled with
/// `common::radial_distribution`.
fn engine_rdf_blocks(nblocks: usize) -> Vec<Vec<f64>> {
    let sim_box = SimBox::cube(RDF_SIDE).unwrap();
    let n = (3.0 * sim_box.volume()).round() as usize;
    let state = State::random_fluid(&sim_box, n, 0, vec![1.0], 1.0, 31).unwrap();
    let water = Dpd::new(1.0, 1, &[(0, 0, DpdCoeffs { a: 25.0, gamma: 4.5, rc: 1.0, s: 1.0 })]).unwrap();
    let settings = Settings { dt: DT, seed: 31, skin: 0.3, integrator: Integrator::VelocityVerlet, threads: 2 };
    let mut sim = Simulation::new(state, sim_box, water, settings).unwrap();
    sim.run(500, 0, |_, _| {}).unwrap();
    let per_block = RDF_BLOCK / RDF_EVERY;
    let (mut blocks, mut g, mut samples) = (Vec::new(), vec![0.0; RDF_BINS], 0);
    sim.proceed((nblocks * RDF_BLOCK) as u64, RDF_EVERY as u64, |_, state| {
        radial_distribution(state, &sim_box, RDF_RANGE, RDF_BINS, &mut g);
        samples += 1;
        if samples == per_block {
            blocks.push(g.iter().map(|g| g / per_block as f64).collect());
            g.iter_mut().for_each(|g| *g = 0.0);
            samples = 0;
        }
    })
    .unwrap();
    blocks
}

/// Per bin: the mean of the blocks and its standard error.
fn bin_statistics(blocks: &[Vec<f64>]) -> Vec<(f64, f64)> {
    (0..RDF_BINS).map(|b| mean_and_error(&blocks.iter().map(|g| g[b]).collect::<Vec<_>>())).collect()
}

/// Per bin, `(g_1 − g_2) / sqrt(σ_1² + σ_2²)` from the block standard errors of the two.
fn normalised_differences(one: &[(f64, f64)], two: &[(f64, f64)]) -> Vec<f64> {
    one.iter()
        .zip(two)
        .map(|(&(g1, s1), &(g2, s2))| {
            let joint = (s1 * s1 + s2 * s2).sqrt();
            assert!(joint > 0.0, "a bin without fluctuations: too few samples");
            (g1 - g2) / joint
        })
        .collect()
}

/// g(r) of the native engine's water equals that of LAMMPS's own `pair_style dpd` on the same
/// system (3000 particles, 2-time-unit blocks, independent starts and noise): every bin of 0.05
/// on [0, 2) within 4 joint block standard errors, and the RMS of the 40 normalised differences
/// below 1.5 (≈ 1 for equal distributions). Both have the structure of standard DPD water
/// (`common::assert_dpd_water_structure`) and tend to 1 beyond the cutoff: the damped
/// oscillation left beyond r = 1.5 stays within 2 % of 1 and averages to 1 within 1 %.
/// Returns the engine's statistics, for a further comparison.
fn compare_rdf_with_pair_dpd(nblocks: usize) -> Vec<(f64, f64)> {
    let ours = bin_statistics(&engine_rdf_blocks(nblocks));
    let theirs = bin_statistics(&lammps_rdf_blocks("a25", 25.0, nblocks));
    let r: Vec<f64> = (0..RDF_BINS).map(|b| (b as f64 + 0.5) * RDF_RANGE / RDF_BINS as f64).collect();
    let z = normalised_differences(&ours, &theirs);
    eprintln!("{nblocks} blocks\n   r    engine g(r)       pair_style dpd g(r)     z");
    for b in 0..RDF_BINS {
        eprintln!("{:.3}  {:.4} ± {:.4}  {:.4} ± {:.4}  {:+.2}", r[b], ours[b].0, ours[b].1, theirs[b].0, theirs[b].1, z[b]);
    }
    let (worst, rms) = (max_abs(&z), rms(&z));
    eprintln!("max |z| = {worst:.2}, RMS z = {rms:.2}");
    for (what, stats) in [("engine", &ours), ("pair_style dpd", &theirs)] {
        let g: Vec<f64> = stats.iter().map(|s| s.0).collect();
        let (r_peak, g_peak) = assert_dpd_water_structure(&r, &g, what);
        let tail: Vec<f64> = r.iter().zip(&g).filter(|(r, _)| **r > 1.5).map(|(_, g)| *g - 1.0).collect();
        let tail_mean = tail.iter().sum::<f64>() / tail.len() as f64;
        eprintln!("{what}: first peak g({r_peak:.3}) = {g_peak:.4}, g(r > 1.5) − 1: mean {tail_mean:+.4}, largest {:.4}", max_abs(&tail));
        assert!(tail_mean.abs() < 0.01 && max_abs(&tail) < 0.02, "{what}: g(r > 1.5) does not tend to 1: {tail:?}");
    }
    assert!(worst <= 4.0, "a bin differs by {worst:.2} joint standard errors");
    assert!(rms < 1.5, "RMS of the normalised differences {rms:.2}");
    ours
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|x| x * x).sum::<f64>() / x.len() as f64).sqrt()
}

/// 20 blocks (40 time units) each, and LAMMPS with a = 15 instead of 25 (5 blocks) must fail the
/// same comparison, so that the criterion is sharp enough to see a wrong conservative force.
#[test]
fn radial_distribution_matches_pair_dpd() {
    let ours = compare_rdf_with_pair_dpd(20);
    let soft = normalised_differences(&ours, &bin_statistics(&lammps_rdf_blocks("a15", 15.0, 5)));
    eprintln!("against a = 15: max |z| = {:.1}, RMS z = {:.1}", max_abs(&soft), rms(&soft));
    assert!(max_abs(&soft) > 4.0 && rms(&soft) > 1.5, "a = 15 against a = 25 must fail the comparison");
}

/// The same over 100 blocks (200 time units each), errors √5 smaller:
/// `bash scripts/test.sh --test lammps_pair -- --ignored --nocapture long_radial`.
#[test]
#[ignore = "long validation, run by hand"]
fn long_radial_distribution_matches_pair_dpd() {
    compare_rdf_with_pair_dpd(100);
}
