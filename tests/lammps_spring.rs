//! `bond_style rbc/wlcpow` inside LAMMPS (feature `lammps`; `bash scripts/test.sh` builds the
//! plugin first). On a randomly deformed biconcave cell whose springs have their own stress-free
//! lengths, the plugin must give the native kernel's forces, per-atom energies and virial, and
//! the forces of LAMMPS's own `bond_style lepton` with the WLC+POW energy written out; with
//! newton_bond on and off; through write_data and write_restart; in `single()` and `minimize`.
//! A spring beyond full extension must stop LAMMPS with an error naming its atoms.
//!
//! These tests fail, never skip, when LAMMPS or the plugin is missing.
#![cfg(feature = "lammps")]

mod common;
mod lammps_common;

use lammps_common::{max_relative as force_error, relative, run, scratch};

use rbc::kernels::spring::{self, SpringRest, WlcPow};
use rbc::lammps::bond_wlcpow::WlcPowCoeff;
use rbc::lammps::driver::Lammps;
use rbc::Vec3;
use std::fmt::Write as _;
use std::path::Path;

const LAW: WlcPow = WlcPow { kbt: 0.0945, p: 0.0235, n: 2 };
const X0: f64 = 1.0 / 2.2;
const COEFF: WlcPowCoeff = WlcPowCoeff { kbt: LAW.kbt, p: LAW.p, x0: X0, n: LAW.n as f64 };
/// Periodic box edge (µm, as the mesh); the cell is centred on a box corner, so that most
/// springs cross a periodic boundary and LAMMPS computes them with ghost atoms.
const BOX: f64 = 30.0;
const SUITE: &str = "lammps_spring";

/// A quiet LAMMPS with the plugin loaded.
fn lammps() -> Lammps {
    let mut lmp = Lammps::open(&["-screen", "none", "-log", "none", "-nocite"])
        .unwrap_or_else(|e| panic!("LAMMPS did not start: {e}"));
    lmp.load_plugin(&lammps_common::plugin_path(), &[("bond", "rbc/wlcpow")]).unwrap_or_else(|e| panic!("{e}"));
    lmp
}

/// A spring network: current and reference positions, and its springs.
struct Network {
    x: Vec<Vec3>,
    reference: Vec<Vec3>,
    springs: Vec<[u32; 2]>,
}

impl Network {
    /// The 500-vertex biconcave cell, every vertex displaced by up to 0.15 edge lengths.
    fn deformed_cell(seed: u64) -> Network {
        let (reference, topo) = common::cell(500);
        let (deformed, _) = common::deformed_cell(500, seed, 0.15);
        Network { x: deformed.vertices, reference: reference.vertices, springs: topo.edges }
    }

    fn rest(&self) -> Vec<SpringRest> {
        self.springs
            .iter()
            .map(|s| SpringRest::stress_free(&LAW, (self.reference[s[1] as usize] - self.reference[s[0] as usize]).norm(), X0))
            .collect()
    }

    /// Native forces, total energy, per-atom energies (half of each spring to each end, as
    /// LAMMPS's ev_tally does) and virial.
    fn native(&self, x: &[Vec3]) -> (Vec<Vec3>, f64, Vec<f64>, [f64; 6]) {
        let rest = self.rest();
        let mut f = vec![Vec3::zeros(); x.len()];
        let tally = spring::accumulate(&LAW, &self.springs, &rest, x, &mut f).expect("native kernel");
        let mut e_atom = vec![0.0; x.len()];
        for (s, r) in self.springs.iter().zip(&rest) {
            let (e, _) = spring::wlc_pow(&LAW, r, &(x[s[1] as usize] - x[s[0] as usize])).unwrap();
            e_atom[s[0] as usize] += 0.5 * e;
            e_atom[s[1] as usize] += 0.5 * e;
        }
        (f, tally.energy, e_atom, tally.virial)
    }

    /// A LAMMPS data file (atom_style bond) with positions wrapped into the periodic box
    /// `[0, BOX)^3`, bond types from `bond_type(spring)`, and the `rbc_xref` section if asked.
    fn write_data(&self, path: &Path, bond_types: usize, bond_type: impl Fn(usize) -> usize, with_xref: bool) {
        let mut s = String::from("rbc/wlcpow test network\n\n");
        writeln!(s, "{} atoms\n{} bonds\n1 atom types\n{bond_types} bond types\n", self.x.len(), self.springs.len()).unwrap();
        for axis in ["x", "y", "z"] {
            writeln!(s, "0 {BOX} {axis}lo {axis}hi").unwrap();
        }
        s += "\nMasses\n\n1 1.0\n\nAtoms # bond\n\n";
        for (i, p) in self.x.iter().enumerate() {
            let w = p.map(|c| c.rem_euclid(BOX));
            writeln!(s, "{} 1 1 {} {} {}", i + 1, w.x, w.y, w.z).unwrap();
        }
        s += "\nBonds\n\n";
        for (k, b) in self.springs.iter().enumerate() {
            writeln!(s, "{} {} {} {}", k + 1, bond_type(k), b[0] + 1, b[1] + 1).unwrap();
        }
        if with_xref {
            s += "\nrbc_xref\n\n";
            for (i, p) in self.reference.iter().enumerate() {
                writeln!(s, "{} {} {} {}", i + 1, p.x, p.y, p.z).unwrap();
            }
        }
        std::fs::write(path, s).unwrap();
    }
}

/// Commands that set up the plugin style on `data` (one bond type), with `newton_bond`.
fn plugin_deck(data: &Path, newton_bond: &str) -> String {
    format!(
        "units lj\natom_style bond\natom_modify map array\nboundary p p p\nnewton on {newton_bond}\n\
         fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\n\
         read_data {} fix rbc_xref NULL rbc_xref\n\
         bond_style rbc/wlcpow\nbond_coeff 1 {} {} {} {}\n",
        data.display(),
        COEFF.kbt,
        COEFF.p,
        COEFF.x0,
        COEFF.n
    )
}

/// Per-atom energy, virial and thermo output, then one force evaluation.
const MEASURE: &str = "compute pea all pe/atom\ncompute pesum all reduce sum c_pea\n\
    compute w all pressure NULL virial\nthermo_style custom step pe c_pesum c_w[1]\n\
    thermo_modify norm no\nrun 0\n";

/// What LAMMPS computed: forces by atom id, thermo pe, per-atom energies, virial W_ab.
struct Measured {
    f: Vec<Vec3>,
    pe: f64,
    e_atom: Vec<f64>,
    virial: [f64; 6],
}

fn measure(lmp: &mut Lammps) -> Measured {
    let f = lmp.gather_vec3("f").unwrap();
    let pe = lmp.thermo("pe").unwrap();
    let e_atom = lmp.gather_f64("c_pea", 1).unwrap();
    // compute pressure ... virial gives W_ab / V in LJ units.
    let p = lmp.compute_vector("w", 6).unwrap();
    let virial = std::array::from_fn(|k| p[k] * BOX.powi(3));
    Measured { f, pe, e_atom, virial }
}

/// Largest difference between two force sets relative to the largest force component.
/// Runs the plugin deck on `net` and returns what LAMMPS measured.
fn plugin_run(net: &Network, name: &str, newton_bond: &str) -> Measured {
    let data = scratch(SUITE, name).join("cell.data");
    net.write_data(&data, 1, |_| 1, true);
    let mut lmp = lammps();
    run(&mut lmp, &plugin_deck(&data, newton_bond));
    run(&mut lmp, MEASURE);
    assert_eq!(lmp.setting("newton_bond"), (newton_bond == "on") as i32);
    let nghost = lmp.setting("nghost");
    assert!(nghost > 0, "the cell must straddle the periodic boundary so that ghosts take part");
    measure(&mut lmp)
}

#[test]
fn forces_energies_and_virial_match_the_native_kernel() {
    let net = Network::deformed_cell(11);
    let (f, energy, e_atom, virial) = net.native(&net.x);
    let got = plugin_run(&net, "native", "on");

    let ferr = force_error(&got.f, &f);
    assert!(ferr <= 1e-10, "forces differ from the native kernel by {ferr:e} (relative)");
    assert!(relative(got.pe, energy) <= 1e-10, "pe {} vs native {energy}", got.pe);
    let escale = e_atom.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let eerr = got.e_atom.iter().zip(&e_atom).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / escale;
    assert!(eerr <= 1e-10, "per-atom energies differ by {eerr:e}");
    let wscale = virial.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    for k in 0..6 {
        assert!((got.virial[k] - virial[k]).abs() <= 1e-10 * wscale, "virial[{k}] {} vs native {}", got.virial[k], virial[k]);
    }
}

#[test]
fn newton_bond_off_gives_the_same_forces() {
    let net = Network::deformed_cell(12);
    let on = plugin_run(&net, "newton_on", "on");
    let off = plugin_run(&net, "newton_off", "off");
    let ferr = force_error(&off.f, &on.f);
    assert!(ferr <= 1e-12, "newton_bond off changes the forces by {ferr:e}");
    assert!(relative(off.pe, on.pe) <= 1e-12, "pe {} (off) vs {} (on)", off.pe, on.pe);
    for k in 0..6 {
        assert!((off.virial[k] - on.virial[k]).abs() <= 1e-12 * on.virial[0].abs().max(on.virial[1].abs()), "virial[{k}]");
    }
}

/// LAMMPS's own evaluation of the same energy: one bond type per spring with its lm and kp
/// written into a Lepton expression; Lepton differentiates it symbolically. Its r0 = 0 would
/// make LAMMPS's bond-length estimate of the ghost cutoff 0 and pair springs that cross the
/// periodic boundary with the far image of an atom, so the deck sets the cutoff itself.
#[test]
fn matches_lammps_bond_style_lepton() {
    let net = Network::deformed_cell(13);
    let data = scratch(SUITE, "lepton").join("cell.data");
    let n = net.springs.len();
    net.write_data(&data, n, |k| k + 1, false);
    let mut deck = format!(
        "units lj\natom_style bond\natom_modify map array\nboundary p p p\n\
         read_data {}\nbond_style lepton no_offset\n\
         comm_modify cutoff 3.0\n",
        data.display()
    );
    for (k, rest) in net.rest().iter().enumerate() {
        let (lm, kp, kbt, p, nexp) = (rest.l_max, rest.kp, LAW.kbt, LAW.p, LAW.n);
        writeln!(
            deck,
            "bond_coeff {} 0.0 \"{kbt}*{lm}*(3*(r/{lm})^2-2*(r/{lm})^3)/(4*{p}*(1-r/{lm}))+{kp}/(({nexp}-1)*r^({nexp}-1))\"",
            k + 1
        )
        .unwrap();
    }
    let mut lmp = lammps();
    run(&mut lmp, &deck);
    run(&mut lmp, "thermo_style custom step pe\nthermo_modify norm no\nrun 0\n");
    let f_lepton = lmp.gather_vec3("f").unwrap();
    let pe_lepton = lmp.thermo("pe").unwrap();
    drop(lmp);

    let got = plugin_run(&net, "lepton_plugin", "on");
    let ferr = force_error(&got.f, &f_lepton);
    assert!(ferr <= 1e-8, "forces differ from bond_style lepton by {ferr:e} (relative)");
    assert!(relative(got.pe, pe_lepton) <= 1e-8, "pe {} vs lepton {pe_lepton}", got.pe);
}

/// The reference positions and coefficients survive write_data/read_data and
/// write_restart/read_restart: the forces after reading back are the same.
#[test]
fn survives_write_data_and_restart() {
    let net = Network::deformed_cell(14);
    let dir = scratch(SUITE, "roundtrip");
    let data = dir.join("cell.data");
    net.write_data(&data, 1, |_| 1, true);
    let (written, restart) = (dir.join("written.data"), dir.join("cell.restart"));

    let mut lmp = lammps();
    run(&mut lmp, &plugin_deck(&data, "on"));
    run(&mut lmp, MEASURE);
    let before = measure(&mut lmp);
    run(&mut lmp, &format!("write_data {}\nwrite_restart {}\n", written.display(), restart.display()));
    drop(lmp);

    // write_data: the section is named after the fix ID; Bond Coeffs come from the file.
    let mut lmp = lammps();
    run(
        &mut lmp,
        &format!(
            "units lj\natom_style bond\natom_modify map array\nboundary p p p\n\
             fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\nbond_style rbc/wlcpow\n\
             read_data {} fix rbc_xref NULL rbc_xref\n",
            written.display()
        ),
    );
    run(&mut lmp, MEASURE);
    let from_data = measure(&mut lmp);
    drop(lmp);

    // read_restart: bond style and coefficients come from the file; the fix picks up its
    // per-atom values when it is defined again with the same ID.
    let mut lmp = lammps();
    run(
        &mut lmp,
        &format!(
            "read_restart {}\nfix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\n",
            restart.display()
        ),
    );
    run(&mut lmp, MEASURE);
    let from_restart = measure(&mut lmp);

    for (what, m) in [("write_data", &from_data), ("write_restart", &from_restart)] {
        let ferr = force_error(&m.f, &before.f);
        assert!(ferr <= 1e-14, "forces after {what} differ by {ferr:e}");
        assert!(relative(m.pe, before.pe) <= 1e-14, "pe after {what}: {} vs {}", m.pe, before.pe);
    }
}

/// `single()` (used by compute bond/local) gives each spring's energy and force.
#[test]
fn single_matches_compute() {
    let net = Network::deformed_cell(15);
    let data = scratch(SUITE, "single").join("cell.data");
    net.write_data(&data, 1, |_| 1, true);
    let mut lmp = lammps();
    run(&mut lmp, &plugin_deck(&data, "on"));
    run(
        &mut lmp,
        "compute bl all bond/local engpot force\n\
         compute esum all reduce sum c_bl[1] inputs local\n\
         compute fmax all reduce max c_bl[2] inputs local\n\
         compute fmin all reduce min c_bl[2] inputs local\n\
         thermo_style custom step pe c_esum c_fmax c_fmin\nthermo_modify norm no\nrun 0\n",
    );
    let esum = lmp.compute_scalar("esum").unwrap();
    let (fmax, fmin) = (lmp.compute_scalar("fmax").unwrap(), lmp.compute_scalar("fmin").unwrap());

    let (_, energy, _, _) = net.native(&net.x);
    // compute bond/local's `force` is fforce * r: the force along the spring, positive when it
    // pushes the two ends apart.
    let tensions: Vec<f64> = net
        .springs
        .iter()
        .zip(net.rest())
        .map(|(s, r)| {
            let d = net.x[s[1] as usize] - net.x[s[0] as usize];
            let (_, fj) = spring::wlc_pow(&LAW, &r, &d).unwrap();
            fj.dot(&d) / d.norm()
        })
        .collect();
    let tmax = tensions.iter().cloned().fold(f64::MIN, f64::max);
    let tmin = tensions.iter().cloned().fold(f64::MAX, f64::min);
    assert!(relative(esum, energy) <= 1e-10, "sum of single() energies {esum} vs native {energy}");
    let scale = tmax.abs().max(tmin.abs());
    assert!((fmax - tmax).abs() <= 1e-10 * scale && (fmin - tmin).abs() <= 1e-10 * scale, "single() forces [{fmin}, {fmax}] vs native [{tmin}, {tmax}]");
}

/// LAMMPS's minimiser, driven by the plugin's energies and forces, brings the deformed cell
/// back to a stress-free shape: every spring at its own l0, so the energy falls to Σ U(l0). The
/// nearly flat dimples give the network soft out-of-plane modes, so the forces decay slowly;
/// the energy, which is what an inconsistent force would spoil, converges fast.
#[test]
fn minimize_returns_to_the_stress_free_energy() {
    let net = Network::deformed_cell(16);
    let data = scratch(SUITE, "minimize").join("cell.data");
    net.write_data(&data, 1, |_| 1, true);
    let (_, e_reference, _, _) = net.native(&net.reference);
    let (_, e_deformed, _, _) = net.native(&net.x);
    assert!(e_deformed > e_reference * (1.0 + 1e-3), "the deformation must cost energy");

    let mut lmp = lammps();
    run(&mut lmp, &plugin_deck(&data, "on"));
    run(&mut lmp, "thermo_style custom step pe fnorm\nthermo_modify norm no\nminimize 0.0 1.0e-12 1000 100000\n");
    let pe = lmp.thermo("pe").unwrap();
    let excess = (pe - e_reference) / (e_deformed - e_reference);
    assert!((-1e-12..=1e-6).contains(&excess), "after minimize, {excess:e} of the deformation energy is left (pe {pe}, Σ U(l0) = {e_reference})");
}

/// A spring stretched past lm = l0/x0 stops LAMMPS with an error naming its atoms and step.
#[test]
fn full_extension_is_a_lammps_error_naming_the_atoms() {
    let net = Network {
        x: vec![Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0 + 2.3, 1.0, 1.0), Vec3::new(1.0, 2.0, 1.0)],
        reference: vec![Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)],
        springs: vec![[0, 2], [0, 1]],
    };
    let data = scratch(SUITE, "extension").join("cell.data");
    net.write_data(&data, 1, |_| 1, true);
    let mut lmp = lammps();
    run(&mut lmp, &plugin_deck(&data, "on"));
    let err = lmp.commands("run 0").expect_err("a spring at 2.3 l0 > lm = 2.2 l0 must fail").to_string();
    assert!(err.contains("atoms 1 and 2") && err.contains("full extension") && err.contains("step 0"), "{err}");
}

/// Without reference positions the style refuses to run and says what to define.
#[test]
fn missing_reference_positions_are_an_error() {
    let net = Network::deformed_cell(17);
    let data = scratch(SUITE, "noxref").join("cell.data");
    net.write_data(&data, 1, |_| 1, false);
    let mut lmp = lammps();
    run(
        &mut lmp,
        &format!(
            "units lj\natom_style bond\nboundary p p p\nread_data {}\nbond_style rbc/wlcpow\nbond_coeff 1 {} {} {} {}\n",
            data.display(),
            COEFF.kbt,
            COEFF.p,
            COEFF.x0,
            COEFF.n
        ),
    );
    let err = lmp.commands("run 0").expect_err("no rbc_xref defined").to_string();
    assert!(err.contains("property/atom d2_rbc_xref 3 ghost yes"), "{err}");

    // Defined but never read: all zeros, so every stress-free length is zero.
    run(&mut lmp, "fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes");
    let err = lmp.commands("run 0").expect_err("rbc_xref all zero").to_string();
    assert!(err.contains("stress-free length of 0"), "{err}");
}

/// The driver reads atoms both ways: gathered by id, and LAMMPS's local arrays with their ids.
#[test]
fn driver_gathers_and_extracts_atoms() {
    let net = Network::deformed_cell(18);
    let data = scratch(SUITE, "driver").join("cell.data");
    net.write_data(&data, 1, |_| 1, true);
    let mut lmp = lammps();
    run(&mut lmp, &plugin_deck(&data, "on"));
    run(&mut lmp, "atom_modify sort 0 0.0\nrun 0");
    assert_eq!(lmp.natoms(), 500);
    assert_eq!(lmp.gather_i32("id", 1).unwrap(), (1..=500).collect::<Vec<i32>>());
    assert!(lmp.gather_i32("type", 1).unwrap().iter().all(|&t| t == 1));
    let (x, f) = (lmp.gather_vec3("x").unwrap(), lmp.gather_vec3("f").unwrap());
    let ids = lmp.local_i32("id").unwrap();
    let (x_local, f_local) = (lmp.local_vec3("x").unwrap(), lmp.local_vec3("f").unwrap());
    assert_eq!(ids.len(), 500);
    for (k, &id) in ids.iter().enumerate() {
        let i = id as usize - 1;
        assert_eq!((x_local[k], f_local[k]), (x[i], f[i]), "atom {id}");
        let wrapped = net.x[i].map(|c| c.rem_euclid(BOX));
        assert!((x[i] - wrapped).amax() < 1e-12, "position of atom {id}");
    }
    assert!(lmp.commands("bond_coeff 1 1.0 0.1 0.5 2.5").unwrap_err().to_string().contains("integer"));
}

/// A failed `plugin load` is only a LAMMPS log line; the driver turns it into an error. (The
/// style asked for is one no plugin has: LAMMPS keeps plugin styles registered for the whole
/// process, so rbc/wlcpow may be there already from another test.)
#[test]
fn a_failed_plugin_load_is_an_error() {
    let not_a_plugin = scratch(SUITE, "bad_plugin").join("notaplugin.so");
    std::fs::write(&not_a_plugin, "not an ELF file").unwrap();
    let mut lmp = Lammps::open(&["-screen", "none", "-log", "none"]).unwrap();
    // The loader's own reason, as `plugin load` would write it to the log.
    let err = lmp.load_plugin(&not_a_plugin, &[("bond", "rbc/none")]).unwrap_err().to_string();
    assert!(err.contains("Open of file") && err.contains("notaplugin.so"), "{err}");
    let err = lmp.load_plugin(&scratch(SUITE, "bad_plugin").join("absent.so"), &[]).unwrap_err().to_string();
    assert!(err.contains("does not exist"), "{err}");
}

/// The example deck that docs/lammps.md runs relaxes to the energy its comment states,
/// 6 U(l0) from the closed form of the WLC+POW energy.
#[test]
fn shipped_example_relaxes_to_the_stated_energy() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/bond_rbc_wlcpow");
    let deck = std::fs::read_to_string(dir.join("in.tetrahedron")).unwrap();
    let data = dir.join("data.tetrahedron");
    let deck = deck.replace(" data.tetrahedron ", &format!(" {} ", data.display()));
    let mut lmp = lammps();
    run(&mut lmp, &deck);
    let (kbt, p, x0, l0) = (1.0, 0.1, 0.45454545, 1.0);
    let lm = l0 / x0;
    let kp = l0 * l0 * kbt / p * (1.0 / (4.0 * (1.0 - x0) * (1.0 - x0)) - 0.25 + x0);
    let u0 = kbt * lm * (3.0 * x0 * x0 - 2.0 * x0 * x0 * x0) / (4.0 * p * (1.0 - x0)) + kp / l0;
    let pe = lmp.thermo("pe").unwrap();
    assert!(relative(pe, 6.0 * u0) <= 1e-12, "pe {pe} vs 6 U(l0) = {}", 6.0 * u0);
    assert!(lmp.thermo("fnorm").unwrap() < 1e-10);
}

/// `finalize()` ends MPI once; LAMMPS cannot be opened afterwards. It runs in a child process
/// (this test binary again, only the ignored test below), since it would end MPI for the
/// other tests.
#[test]
fn finalize_ends_lammps_for_the_process() {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "finalize_child", "--ignored", "--test-threads=1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && stdout.contains("1 passed"), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
#[ignore = "run by finalize_ends_lammps_for_the_process in a process of its own"]
fn finalize_child() {
    let lmp = Lammps::open(&["-screen", "none", "-log", "none"]).unwrap();
    assert!(rbc::lammps::driver::finalize().is_err(), "finalize with an open instance must refuse");
    drop(lmp);
    rbc::lammps::driver::finalize().unwrap();
    rbc::lammps::driver::finalize().unwrap();
    let err = Lammps::open(&["-screen", "none", "-log", "none"]).err().expect("open after finalize must fail").to_string();
    assert!(err.contains("after finalize"), "{err}");
}

