//! The prestressed (WLC + C/A) cytoskeleton in LAMMPS (feature `lammps`; `bash scripts/test.sh`
//! builds the plugin first): `bond_style rbc/wlcpow` with `n = none` (WLC springs only) and
//! `angle_style rbc/area` in its `prestress f T` form (one C per triangle from its reference
//! shape). On a randomly deformed biconcave cell across a corner of the periodic box both must
//! give the native engine's forces and per-atom energies; the springs must equal LAMMPS's own
//! `bond_style lepton` with the WLC energy alone, and each triangle's C the formula
//! `C = A0 (f P0/4 - T A0)` evaluated here; both survive write_data and write_restart; a
//! prestressed micropipette scene passes the step-0 per-term comparison of `rbc check` and
//! `rbc gen` writes its deck; bad coefficients and a triangle without a positive C are errors.
//!
//! These tests fail, never skip, when LAMMPS or the plugin is missing.
#![cfg(feature = "lammps")]

mod common;
mod lammps_common;

use lammps_common::{lammps, max_relative as force_error, plugin_path, relative, run, scratch};
use rbc::kernels::{repulsion, spring};
use rbc::lammps::check;
use rbc::lammps::deck::{Deck, DeckOptions, EnergyTerm};
use rbc::lammps::driver::Lammps;
use rbc::model::params::SpringNetwork;
use rbc::scene::check::FORCE_TOLERANCE;
use rbc::scene::{Model, SourcedScene};
use rbc::Vec3;
use std::fmt::Write as _;
use std::path::Path;

const SUITE: &str = "lammps_prestressed";
/// Periodic box edge (µm, as the mesh); the cell is centred on a box corner, so that most
/// springs and triangles are computed with ghost atoms.
const BOX: f64 = 30.0;
const KBT: f64 = 0.0945;
const MU0: f64 = 0.8;
/// Compressive, as the paper's prestressed micropipette case.
const TENSION: f64 = -0.3;
const X0: f64 = 1.0 / 2.2;
const STYLES: [(&str, &str); 2] = [("bond", "rbc/wlcpow"), ("angle", "rbc/area")];

/// The biconcave cell: reference and deformed positions, springs and triangles, and the
/// prestressed network the native engine would use on it.
struct Cell {
    reference: Vec<Vec3>,
    x: Vec<Vec3>,
    springs: Vec<[u32; 2]>,
    triangles: Vec<[u32; 3]>,
    network: SpringNetwork,
}

impl Cell {
    /// The 500-vertex cell, every vertex displaced by up to 0.15 edge lengths.
    fn deformed(seed: u64) -> Cell {
        let (mesh, topo) = common::cell(500);
        let (deformed, _) = common::deformed_cell(500, seed, 0.15);
        let network = SpringNetwork::prestressed(KBT, MU0, TENSION, common::mean_edge(&mesh, &topo), X0, 2).unwrap();
        Cell { reference: mesh.vertices, x: deformed.vertices, springs: topo.edges, triangles: mesh.triangles, network }
    }

    fn l0(&self, s: &[u32; 2]) -> f64 {
        (self.reference[s[1] as usize] - self.reference[s[0] as usize]).norm()
    }

    /// Each triangle's reference perimeter (its edges' l0 in the order 01, 12, 20) and area.
    fn reference_shape(&self, t: &[u32; 3]) -> (f64, f64) {
        let r = t.map(|i| self.reference[i as usize]);
        let perimeter = (0..3).map(|k| (r[(k + 1) % 3] - r[k]).norm()).fold(0.0, |a, l| a + l);
        (perimeter, 0.5 * (r[1] - r[0]).cross(&(r[2] - r[0])).norm())
    }

    /// `bond_coeff` and `angle_coeff` arguments after the type.
    fn bond_coeff(&self) -> String {
        format!("{} {} {} none", self.network.law.kbt, self.network.law.p, self.network.x0)
    }

    fn angle_coeff(&self, tension: f64) -> String {
        format!("0 prestress {} {tension}", self.network.rest_wlc_tension())
    }

    /// The native engine's forces and per-atom energies (each element's energy split equally
    /// over its atoms, as LAMMPS's ev_tally does) of the springs (`springs`) or of the C/A term.
    fn native(&self, springs: bool) -> (Vec<Vec3>, f64, Vec<f64>) {
        let n = self.x.len();
        let (mut f, mut e_atom) = (vec![Vec3::zeros(); n], vec![0.0; n]);
        let tally = if springs {
            let rest: Vec<_> = self.springs.iter().map(|s| self.network.spring_rest(self.l0(s))).collect();
            for (s, r) in self.springs.iter().zip(&rest) {
                let (e, _) = spring::wlc_pow(&self.network.law, r, &(self.x[s[1] as usize] - self.x[s[0] as usize])).unwrap();
                s.iter().for_each(|&i| e_atom[i as usize] += e / 2.0);
            }
            spring::accumulate(&self.network.law, &self.springs, &rest, &self.x, &mut f).unwrap()
        } else {
            let c: Vec<f64> = self
                .triangles
                .iter()
                .map(|t| {
                    let (p0, a0) = self.reference_shape(t);
                    self.network.repulsion_constant(p0, a0).unwrap()
                })
                .collect();
            for (t, &ct) in self.triangles.iter().zip(&c) {
                let (e, _) = repulsion::triangle(ct, &t.map(|i| self.x[i as usize])).unwrap();
                t.iter().for_each(|&i| e_atom[i as usize] += e / 3.0);
            }
            repulsion::accumulate(&repulsion::Strength::PerTriangle(&c), &self.triangles, &self.x, &mut f).unwrap()
        };
        (f, tally.energy, e_atom)
    }

    /// A data file (atom_style angle) with positions wrapped into `[0, BOX)^3`: the springs as
    /// bonds of `bond_type(spring)` (`bond_types` types, none if 0), the triangles as angles of
    /// type 1 if `angles`, and the `rbc_xref` section.
    fn write_data(&self, path: &Path, bond_types: usize, bond_type: impl Fn(usize) -> usize, angles: bool) {
        let mut s = String::from("prestressed cytoskeleton test cell\n\n");
        writeln!(s, "{} atoms\n1 atom types", self.x.len()).unwrap();
        if bond_types > 0 {
            writeln!(s, "{} bonds\n{bond_types} bond types", self.springs.len()).unwrap();
        }
        if angles {
            writeln!(s, "{} angles\n1 angle types", self.triangles.len()).unwrap();
        }
        for axis in ["x", "y", "z"] {
            writeln!(s, "\n0 {BOX} {axis}lo {axis}hi").unwrap();
        }
        s += "\nMasses\n\n1 1.0\n\nAtoms # angle\n\n";
        for (i, p) in self.x.iter().enumerate() {
            let w = p.map(|c| c.rem_euclid(BOX));
            writeln!(s, "{} 1 1 {} {} {}", i + 1, w.x, w.y, w.z).unwrap();
        }
        if bond_types > 0 {
            s += "\nBonds\n\n";
            for (k, b) in self.springs.iter().enumerate() {
                writeln!(s, "{} {} {} {}", k + 1, bond_type(k), b[0] + 1, b[1] + 1).unwrap();
            }
        }
        if angles {
            s += "\nAngles\n\n";
            for (k, t) in self.triangles.iter().enumerate() {
                writeln!(s, "{} 1 {} {} {}", k + 1, t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
            }
        }
        s += "\nrbc_xref\n\n";
        for (i, p) in self.reference.iter().enumerate() {
            writeln!(s, "{} {} {} {}", i + 1, p.x, p.y, p.z).unwrap();
        }
        std::fs::write(path, s).unwrap();
    }
}

/// Which of the two styles a deck defines.
#[derive(Clone, Copy, PartialEq)]
enum Styles {
    Springs,
    Repulsion,
    Both,
}

/// Commands that read `data` and define the styles, with `newton_bond`.
fn deck(cell: &Cell, data: &Path, styles: Styles, newton_bond: &str) -> String {
    let mut s = format!(
        "units lj\natom_style angle\natom_modify map array\nboundary p p p\nnewton on {newton_bond}\n\
         fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\nread_data {} fix rbc_xref NULL rbc_xref\n\
         comm_modify cutoff 3.0\n",
        data.display()
    );
    if styles != Styles::Repulsion {
        writeln!(s, "bond_style rbc/wlcpow\nbond_coeff 1 {}", cell.bond_coeff()).unwrap();
    }
    if styles != Styles::Springs {
        writeln!(s, "angle_style rbc/area\nangle_coeff 1 {}", cell.angle_coeff(TENSION)).unwrap();
    }
    s
}

/// The data file of `styles` for `cell` in a fresh scratch folder `name`.
fn data_for(cell: &Cell, name: &str, styles: Styles) -> std::path::PathBuf {
    let data = scratch(SUITE, name).join("cell.data");
    let bond_types = usize::from(styles != Styles::Repulsion);
    cell.write_data(&data, bond_types, |_| 1, styles != Styles::Springs);
    data
}

/// Forces by atom id, thermo pe and per-atom energies after `run 0`.
fn measure(lmp: &mut Lammps) -> (Vec<Vec3>, f64, Vec<f64>) {
    run(lmp, "compute pea all pe/atom\nthermo_style custom step pe\nthermo_modify norm no\nrun 0\n");
    (lmp.gather_vec3("f").unwrap(), lmp.thermo("pe").unwrap(), lmp.gather_f64("c_pea", 1).unwrap())
}

fn lammps_run(cell: &Cell, name: &str, styles: Styles, newton_bond: &str) -> (Vec<Vec3>, f64, Vec<f64>) {
    let data = data_for(cell, name, styles);
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &deck(cell, &data, styles, newton_bond));
    let measured = measure(&mut lmp);
    assert!(lmp.setting("nghost") > 0, "the cell must straddle the periodic boundary so that ghosts take part");
    measured
}

fn list_error(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "all zero: the comparison would be vacuous");
    a.iter().zip(b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max) / scale
}

/// (a) Both styles against the native engine's kernels with the native network's rest
/// parameters and C, with newton_bond on and off.
#[test]
fn forces_and_per_atom_energies_match_the_native_engine() {
    let cell = Cell::deformed(31);
    for (styles, springs, what) in [(Styles::Springs, true, "WLC springs"), (Styles::Repulsion, false, "C/A")] {
        let (f, energy, e_atom) = cell.native(springs);
        for newton in ["on", "off"] {
            let name = format!("native-{}-{newton}", if springs { "springs" } else { "repulsion" });
            let (got_f, got_pe, got_e) = lammps_run(&cell, &name, styles, newton);
            let ferr = force_error(&got_f, &f);
            assert!(ferr <= 1e-10, "{what}, newton_bond {newton}: forces differ from the native engine by {ferr:e}");
            assert!(relative(got_pe, energy) <= 1e-10, "{what}, newton_bond {newton}: pe {got_pe} vs native {energy}");
            let eerr = list_error(&got_e, &e_atom);
            assert!(eerr <= 1e-10, "{what}, newton_bond {newton}: per-atom energies differ by {eerr:e}");
        }
    }
}

/// (b) The WLC-only spring against LAMMPS's own `bond_style lepton`: one bond type per spring
/// with its lm written into the WLC energy (no power term); Lepton differentiates it. The
/// deck sets the ghost cutoff itself (see tests/lammps_spring.rs on Lepton's r0 = 0).
#[test]
fn wlc_springs_match_bond_style_lepton() {
    let cell = Cell::deformed(32);
    let data = scratch(SUITE, "lepton").join("cell.data");
    cell.write_data(&data, cell.springs.len(), |k| k + 1, false);
    let (kbt, p) = (cell.network.law.kbt, cell.network.law.p);
    let mut lepton = format!(
        "units lj\natom_style angle\natom_modify map array\nboundary p p p\n\
         fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\nread_data {} fix rbc_xref NULL rbc_xref\n\
         bond_style lepton no_offset\ncomm_modify cutoff 3.0\n",
        data.display()
    );
    for (k, s) in cell.springs.iter().enumerate() {
        let lm = cell.l0(s) / X0;
        writeln!(lepton, "bond_coeff {} 0.0 \"{kbt}*{lm}*(3*(r/{lm})^2-2*(r/{lm})^3)/(4*{p}*(1-r/{lm}))\"", k + 1).unwrap();
    }
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &lepton);
    run(&mut lmp, "thermo_style custom step pe\nthermo_modify norm no\nrun 0\n");
    let (f_lepton, pe_lepton) = (lmp.gather_vec3("f").unwrap(), lmp.thermo("pe").unwrap());
    drop(lmp);

    let (f, pe, _) = lammps_run(&cell, "lepton-plugin", Styles::Springs, "on");
    let ferr = force_error(&f, &f_lepton);
    assert!(ferr <= 1e-8, "forces differ from bond_style lepton by {ferr:e}");
    assert!(relative(pe, pe_lepton) <= 1e-8, "pe {pe} vs lepton {pe_lepton}");
}

/// (b) Each triangle's C, from LAMMPS's per-triangle energy `C/A` (compute angle/local through
/// `single()`) times its current area, against `C = A0 (f P0/4 - T A0)` with
/// `f = (kBT/p) [1/(4(1-x0)²) - 1/4 + x0]` written out here.
#[test]
fn each_triangle_gets_the_c_of_its_reference_shape() {
    let cell = Cell::deformed(33);
    let dir = scratch(SUITE, "per-triangle-c");
    let data = data_for(&cell, "per-triangle-c", Styles::Repulsion);
    let dump = dir.join("angles.txt");
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &deck(&cell, &data, Styles::Repulsion, "on"));
    run(
        &mut lmp,
        &format!(
            "compute atoms all property/local aatom1 aatom2 aatom3\ncompute energy all angle/local eng\n\
             dump angles all local 1 {} c_atoms[1] c_atoms[2] c_atoms[3] c_energy\n\
             dump_modify angles format float %.17g\nrun 0\nundump angles\n",
            dump.display()
        ),
    );
    drop(lmp);

    let (kbt, p) = (cell.network.law.kbt, cell.network.law.p);
    let f = kbt / p * (1.0 / (4.0 * (1.0 - X0) * (1.0 - X0)) - 0.25 + X0);
    let text = std::fs::read_to_string(&dump).unwrap();
    let rows: Vec<Vec<f64>> = text.lines().skip(9).map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), cell.triangles.len(), "one row per triangle");
    let mut cs = Vec::new();
    for row in &rows {
        let t = [row[0], row[1], row[2]].map(|id| id as u32 - 1);
        let [a, b, c] = t.map(|i| cell.x[i as usize]);
        let area = 0.5 * (b - a).cross(&(c - a)).norm();
        let [ra, rb, rc] = t.map(|i| cell.reference[i as usize]);
        let (p0, a0) = ((rb - ra).norm() + (rc - rb).norm() + (ra - rc).norm(), 0.5 * (rb - ra).cross(&(rc - ra)).norm());
        let want = a0 * (f * p0 / 4.0 - TENSION * a0);
        let got = row[3] * area;
        assert!(relative(got, want) <= 1e-12, "triangle {t:?}: C = {got} from LAMMPS, {want} from the formula");
        cs.push(want);
    }
    let (lo, hi) = cs.iter().fold((f64::MAX, f64::MIN), |(l, h), &c| (l.min(c), h.max(c)));
    assert!(hi > 1.5 * lo, "the triangles' C must differ ({lo}..{hi}), or one C per type would pass too");
}

/// Both styles, new forms included, through write_data/read_data and write_restart/read_restart:
/// the coefficients come back exactly, so the forces do too.
#[test]
fn coefficients_survive_write_data_and_restart() {
    let cell = Cell::deformed(34);
    let dir = scratch(SUITE, "roundtrip");
    let data = data_for(&cell, "roundtrip", Styles::Both);
    let (written, restart) = (dir.join("written.data"), dir.join("cell.restart"));
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &deck(&cell, &data, Styles::Both, "on"));
    let before = measure(&mut lmp);
    run(&mut lmp, &format!("write_data {}\nwrite_restart {}\n", written.display(), restart.display()));
    drop(lmp);
    let text = std::fs::read_to_string(&written).unwrap();
    assert!(text.contains(&format!("\n1 {}\n", cell.bond_coeff())), "Bond Coeffs:\n{text}");
    assert!(text.contains(&format!("\n1 {}\n", cell.angle_coeff(TENSION))), "Angle Coeffs:\n{text}");

    let mut lmp = lammps(&STYLES);
    run(
        &mut lmp,
        &format!(
            "units lj\natom_style angle\natom_modify map array\nboundary p p p\n\
             fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\nbond_style rbc/wlcpow\nangle_style rbc/area\n\
             read_data {} fix rbc_xref NULL rbc_xref\n",
            written.display()
        ),
    );
    let from_data = measure(&mut lmp);
    drop(lmp);
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &format!("read_restart {}\nfix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\n", restart.display()));
    let from_restart = measure(&mut lmp);
    for (what, m) in [("write_data", &from_data), ("write_restart", &from_restart)] {
        let ferr = force_error(&m.0, &before.0);
        assert!(ferr <= 1e-14, "forces after {what} differ by {ferr:e}");
        assert!(relative(m.1, before.1) <= 1e-14, "pe after {what}: {} vs {}", m.1, before.1);
    }
}

/// (d) Coefficients out of range stop LAMMPS with a message saying what is wrong.
#[test]
fn bad_coefficients_are_errors() {
    let cell = Cell::deformed(35);
    let data = data_for(&cell, "bad-coeff", Styles::Both);
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &deck(&cell, &data, Styles::Both, "on"));
    let (kbt, p, x0) = (cell.network.law.kbt, cell.network.law.p, cell.network.x0);
    let f = cell.network.rest_wlc_tension();
    for (command, expected) in [
        (format!("bond_coeff 1 {kbt} {p} {x0} nothing"), "must be an integer or 'none'"),
        (format!("bond_coeff 1 {kbt} {p} {x0} 0"), "write 'none'"),
        (format!("bond_coeff 1 {kbt} {p} {x0} 1"), "from 2 to 64, or none"),
        (format!("bond_coeff 1 {kbt} {p} 1.0 none"), "x0 = l0/lm = 1"),
        (format!("bond_coeff 1 {kbt} {p} {x0}"), "needs 5 arguments"),
        ("angle_coeff 1 0 prestress 0 -1".to_string(), "rest tension f = 0 must be a positive force"),
        ("angle_coeff 1 0 prestress -2 -1".to_string(), "rest tension f = -2"),
        (format!("angle_coeff 1 -1 prestress {f} -1"), "kl"),
        (format!("angle_coeff 1 0 prestress {f}"), "'type kl prestress f T'"),
        (format!("angle_coeff 1 0 {f} -1"), "'type kl C'"),
    ] {
        let err = lmp.commands(&command).expect_err(&command).to_string();
        assert!(err.contains(expected), "{command}: {err}");
    }
}

/// (d) A prestress above a triangle's WLC tension f P0/(4 A0) would make its C/A attractive:
/// LAMMPS stops, naming the triangle's atoms.
#[test]
fn a_triangle_without_a_positive_c_is_an_error_naming_its_atoms() {
    let cell = Cell::deformed(36);
    let data = data_for(&cell, "c-not-positive", Styles::Repulsion);
    // Above f P0/(4 A0) of the triangle that has the smallest, below that of the largest.
    let wlc: Vec<f64> = cell
        .triangles
        .iter()
        .map(|t| {
            let (p0, a0) = cell.reference_shape(t);
            cell.network.rest_wlc_tension() * p0 / (4.0 * a0)
        })
        .collect();
    let (lo, hi) = wlc.iter().fold((f64::MAX, f64::MIN), |(l, h), &w| (l.min(w), h.max(w)));
    assert!(lo < hi);
    let tension = 0.5 * (lo + hi);
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &deck(&cell, &data, Styles::Repulsion, "on"));
    run(&mut lmp, &format!("angle_coeff 1 {}", cell.angle_coeff(tension)));
    let err = lmp.commands("run 0").expect_err("a triangle with C < 0").to_string();
    assert!(err.contains("no positive C") && err.contains("step 0"), "{err}");
    let ids: Vec<u32> = err
        .split("the triangle of atoms ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .take(3)
        .map(|w| w.parse().unwrap_or_else(|_| panic!("atom ids in {err}")))
        .collect();
    let named = cell.triangles.iter().position(|t| {
        let mut a = t.map(|i| i + 1).to_vec();
        let mut b = ids.clone();
        a.sort_unstable();
        b.sort_unstable();
        a == b
    });
    let k = named.unwrap_or_else(|| panic!("atoms {ids:?} are no triangle of the cell: {err}"));
    assert!(wlc[k] <= tension, "the named triangle has a positive C: f P0/(4 A0) = {} > T = {tension}", wlc[k]);
}

/// The prestressed micropipette scene: scenes/micropipette.toml with 200 vertices and the
/// prestressed network at T̄ = -5 pN/µm (at the -30 pN/µm its comment names, the native
/// engine's swelling folds the membrane). Built once for all tests (its swelling is the slow
/// part): the scene text and the model.
fn prestressed_scene() -> &'static (String, Model) {
    static SCENE: std::sync::OnceLock<(String, Model)> = std::sync::OnceLock::new();
    SCENE.get_or_init(build_prestressed_scene)
}

fn build_prestressed_scene() -> (String, Model) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenes/micropipette.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap().trim();
        match key {
            "name" => out.push_str("name = \"micropipette-prestressed\"\n"),
            "nv" => out.push_str("nv = 200\n"),
            "cytoskeleton" => out.push_str("cytoskeleton = \"prestressed\"\nprestress = -5.0\n"),
            _ => writeln!(out, "{line}").unwrap(),
        }
    }
    assert!(out.contains("\"prestressed\"") && out.contains("nv = 200"), "scenes/micropipette.toml changed shape:\n{out}");
    let sourced = SourcedScene::parse(&out, "micropipette-prestressed.toml", root).unwrap();
    (out, Model::build(&sourced).unwrap())
}

/// (c) `rbc check`'s step-0 comparison on the prestressed scene: every term alone, the springs
/// (WLC only) and the C/A term included, in LAMMPS against the native engine.
#[test]
fn prestressed_micropipette_passes_the_per_term_check() {
    let (_, model) = prestressed_scene();
    let reports = check::compare_terms(&model, &plugin_path()).unwrap();
    let names: Vec<&str> = reports.iter().map(|r| r.term.as_str()).collect();
    for term in ["springs", "area_repulsion", "local_area", "bending", "volume", "coupling_elastic", "load"] {
        assert!(names.contains(&term), "no {term} among {names:?}");
    }
    for r in &reports {
        assert!(r.max_force > 0.0, "{} exerts no force: the comparison proves nothing", r.term);
        assert!(r.max_rel_force_error <= FORCE_TOLERANCE, "{}: forces differ by {:e}", r.term, r.max_rel_force_error);
        assert!(r.rel_energy_error <= 1e-10, "{}: energy {} vs native {}", r.term, r.energy_lammps, r.energy_native);
    }
}

/// The deck of the whole scene reports the local area and the C/A energies apart, although one
/// angle style computes both: each column equals the pe of a deck with that term alone.
#[test]
fn prestressed_deck_reports_each_angle_energy_apart() {
    let (_, model) = prestressed_scene();
    let plugin = plugin_path();
    let setup = DeckOptions { setup_only: true, ..DeckOptions::default() };
    let full = Deck::build(&model, &setup).unwrap();
    assert!(full.energies.contains(&EnergyTerm::AreaRepulsion) && full.energies.contains(&EnergyTerm::BilayerLocalArea), "{:?}", full.energies);
    assert!(full.input.contains("${x0} none") && full.input.contains("angle_coeff     2 0 prestress ${f_wlc} ${T_prestress}"), "{}", full.input);
    let scratch_dir = scratch(SUITE, "deck-energies");
    let mut lmp = check::run_deck(&full, &scratch_dir.join("full"), &plugin, &[]).unwrap();
    let (local, ca, eangle) =
        (lmp.evaluate("c_E_local_area").unwrap(), lmp.evaluate("c_E_area_repulsion").unwrap(), lmp.evaluate("eangle").unwrap());
    drop(lmp);
    assert!(relative(local + ca, eangle) <= 1e-12, "{local} + {ca} vs eangle {eangle}");
    for (terms, value, what) in [
        (rbc::engine::membrane::MembraneTerms { local_area: true, ..rbc::engine::membrane::MembraneTerms::none() }, local, "local area"),
        (rbc::engine::membrane::MembraneTerms { area_repulsion: true, ..rbc::engine::membrane::MembraneTerms::none() }, ca, "C/A"),
    ] {
        let mut alone = model.clone();
        alone.terms = terms;
        // Without the pipette, whose glass contact energy is in pe too.
        alone.load = rbc::scene::Load::None;
        let mut lmp = check::run_deck(&Deck::build(&alone, &setup).unwrap(), &scratch_dir.join(what.replace(' ', "_").replace('/', "")), &plugin, &[]).unwrap();
        let pe = lmp.thermo("pe").unwrap();
        assert!(pe > 0.0 && relative(value, pe) <= 1e-12, "{what}: column {value} vs pe of the term alone {pe}");
    }
}

/// (c) `rbc gen` writes the prestressed scene's deck.
#[test]
fn rbc_gen_writes_the_prestressed_deck() {
    let (text, _) = prestressed_scene();
    let dir = scratch(SUITE, "gen");
    let scene = dir.join("micropipette-prestressed.toml");
    std::fs::write(&scene, text).unwrap();
    let out_dir = dir.join("deck");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rbc")).args(["gen", scene.to_str().unwrap(), "-o", out_dir.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "rbc gen failed: {}", String::from_utf8_lossy(&out.stderr));
    let input = std::fs::read_to_string(out_dir.join("in.micropipette-prestressed")).unwrap();
    assert!(input.contains("bond_coeff      1 ${kBT} ${p} ${x0} none"), "{input}");
    assert!(input.contains("angle_coeff     2 0 prestress ${f_wlc} ${T_prestress}"), "{input}");
    let params = std::fs::read_to_string(out_dir.join("params.md")).unwrap();
    assert!(params.contains("A0 (f P0/4 - T̄ A0)"), "{params}");
}
