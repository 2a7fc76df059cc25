//! The quasi-static loads inside LAMMPS (feature `lammps`; `bash scripts/test.sh` builds the
//! plugin first): `fix rbc/pipette` gives the native kernels' forces, contact energy, virial
//! and aspiration length on a deformed cell partly aspirated, with newton_bond on and off and on
//! one and two MPI ranks; LAMMPS's own `fix addforce` on a patch gives the native patch force
//! and energy; `minimize` runs with the pipette; bad arguments are clear errors.
#![cfg(feature = "lammps")]

mod common;
mod lammps_common;

use lammps_common::{evaluate, lammps, max_relative, relative, run, scratch};
use rbc::kernels::patch::{self, PatchForce};
use rbc::kernels::pipette::{self, Contact, Pipette};
use rbc::kernels::Tally;
use rbc::Vec3;
use std::fmt::Write as _;
use std::path::Path;

const SUITE: &str = "lammps_loads";
const STYLES: [(&str, &str); 1] = [("fix", "rbc/pipette")];
/// The periodic box is [-BOX/2, BOX/2)³; the cell sits in its middle.
const BOX: f64 = 20.0;
const RP: f64 = 1.2;
const RIM: f64 = 0.5;
const DELTA: f64 = 0.2;
const K: f64 = 400.0;
const DP: f64 = 0.8;

/// The deformed 500-vertex cell with its end sucked into a pipette along (1, 0.02, -0.01): the
/// vertices within `RIM` of the mouth plane or inside are squeezed radially (one factor) so that
/// the outermost sits `DELTA/2` inside the glass.
struct Scene {
    x: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    pipette: Pipette,
}

fn scene(seed: u64) -> Scene {
    let (mesh, _) = common::deformed_cell(500, seed, 0.15);
    let x_max = mesh.vertices.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    let pipette = Pipette::new(Vec3::new(x_max - 1.8, 0.1, -0.05), Vec3::new(1.0, 0.02, -0.01), RP, RIM).unwrap();
    let (m, a) = (pipette.mouth(), pipette.axis());
    let radial = |x: &Vec3| (x - m) - a * (x - m).dot(&a);
    let near: Vec<usize> = (0..mesh.vertices.len()).filter(|&i| pipette.axial(&mesh.vertices[i]) > -RIM).collect();
    let widest = near.iter().map(|&i| radial(&mesh.vertices[i]).norm()).fold(0.0, f64::max);
    let squeeze = (RP + 0.5 * DELTA) / widest;
    let mut x = mesh.vertices.clone();
    for &i in &near {
        let inward = radial(&x[i]) * (1.0 - squeeze);
        x[i] -= inward;
    }
    Scene { x, triangles: mesh.triangles, pipette }
}

impl Scene {
    /// atom_style molecular data file, triangles as angles of type 1.
    fn write_data(&self, path: &Path) {
        let mut s = String::from("rbc pipette test cell\n\n");
        writeln!(s, "{} atoms\n1 atom types\n{} angles\n1 angle types\n", self.x.len(), self.triangles.len()).unwrap();
        for axis in ["x", "y", "z"] {
            writeln!(s, "{} {} {axis}lo {axis}hi", -BOX / 2.0, BOX / 2.0).unwrap();
        }
        s += "\nMasses\n\n1 1.0\n\nAtoms # molecular\n\n";
        for (i, p) in self.x.iter().enumerate() {
            writeln!(s, "{} 1 1 {:.17e} {:.17e} {:.17e}", i + 1, p.x, p.y, p.z).unwrap();
        }
        s += "\nAngles\n\n";
        for (k, t) in self.triangles.iter().enumerate() {
            writeln!(s, "{} 1 {} {} {}", k + 1, t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
        }
        std::fs::write(path, s).unwrap();
    }

    fn fix(&self) -> String {
        let (m, a) = (self.pipette.mouth(), self.pipette.axis());
        format!(
            "fix pip all rbc/pipette 1 mouth {:.17e} {:.17e} {:.17e} axis {:.17e} {:.17e} {:.17e} radius {RP} rim {RIM} k {K} delta {DELTA} dp {DP}\n",
            m.x, m.y, m.z, a.x, a.y, a.z
        )
    }

    /// The kernels: forces, contact + suction tally, aspiration length.
    fn native(&self) -> (Vec<Vec3>, Tally, f64) {
        let c = Contact::new(K, DELTA, &self.pipette).unwrap();
        let mut f = vec![Vec3::zeros(); self.x.len()];
        let all: Vec<u32> = (0..self.x.len() as u32).collect();
        let mut t = pipette::accumulate_contact(&self.pipette, &c, &all, &self.x, &mut f).unwrap();
        let length = pipette::aspiration_length(&self.pipette, &self.triangles, &self.x);
        t += pipette::accumulate_suction(&self.pipette, DP, length, &self.triangles, &self.x, &mut f).unwrap();
        (f, t, length)
    }
}

fn header(data: &Path, newton_bond: &str) -> String {
    format!(
        "units lj\natom_style molecular\natom_modify map array\nboundary p p p\nnewton on {newton_bond}\n\
         comm_modify cutoff 3.0\nread_data {}\nangle_style zero\nangle_coeff *\n",
        data.display()
    )
}

/// With newton_bond on and off, in-process: forces, pe (the contact energy, with `fix_modify
/// energy yes`), the fix's virial and L equal the native kernels to 1e-10.
#[test]
fn fix_pipette_matches_the_native_kernels() {
    let sc = scene(5);
    let (f_native, tally, length) = sc.native();
    assert!(tally.energy > 0.0 && length > RP, "the test needs contact (E = {}) and a tongue longer than Rp (L = {length})", tally.energy);
    let data = scratch(SUITE, "match").join("cell.data");
    sc.write_data(&data);
    for newton in ["on", "off"] {
        let mut lmp = lammps(&STYLES);
        run(&mut lmp, &header(&data, newton));
        run(&mut lmp, &sc.fix());
        run(&mut lmp, "fix_modify pip energy yes virial yes\ncompute w all pressure NULL fix\nthermo_style custom step pe c_w[1]\nthermo_modify norm no\nrun 0\n");
        let f = lmp.gather_vec3("f").unwrap();
        let ferr = max_relative(&f, &f_native);
        assert!(ferr <= 1e-10, "newton_bond {newton}: forces differ from the kernels by {ferr:e}");
        let pe = lmp.thermo("pe").unwrap();
        assert!(relative(pe, tally.energy) <= 1e-10, "newton_bond {newton}: pe {pe} vs contact energy {}", tally.energy);
        let w: Vec<f64> = lmp.compute_vector("w", 6).unwrap().iter().map(|p| p * BOX.powi(3)).collect();
        lammps_common::assert_virial(&w.try_into().unwrap(), &tally.virial, 1e-10, &format!("newton_bond {newton}"));
        let l = evaluate(&mut lmp, "f_pip[1]");
        assert!(relative(l, length) <= 1e-12, "L = {l} vs {length}");
        let suction_x = evaluate(&mut lmp, "f_pip[2]");
        assert!(suction_x > 0.0, "the suction pulls into the pipette (+x): {suction_x}");

        // fix_modify dp changes the pressure: zero leaves the contact alone.
        run(&mut lmp, "fix_modify pip dp 0\nrun 0\n");
        assert_eq!(evaluate(&mut lmp, "f_pip[2]"), 0.0);
    }
}

/// On one and two MPI ranks (the `lmp` of the wheel under its `mpirun`) the forces, energy and
/// L equal the native kernels to 1e-10; on two ranks the cell is split between them.
#[test]
fn two_mpi_ranks_match_the_native_kernels() {
    let sc = scene(9);
    let (f_native, tally, length) = sc.native();
    let data = scratch(SUITE, "mpi").join("cell.data");
    sc.write_data(&data);
    for ranks in [1, 2] {
        let dir = scratch(SUITE, &format!("mpi_np{ranks}"));
        let deck = dir.join("in.pipette");
        let script = format!(
            "{}{}fix_modify pip energy yes\nthermo_style custom step pe\nthermo_modify norm no\nrun 0\n\
             print \"$(pe:%.17g) $(f_pip[1]:%.17g)\" file {d}/out.txt screen no\n\
             write_dump all custom {d}/f.dump id fx fy fz proc modify sort id format float %.17g\n",
            header(&data, "on"),
            sc.fix(),
            d = dir.display()
        );
        std::fs::write(&deck, script).unwrap();
        lammps_common::mpirun_lmp(ranks, &deck);
        let out: Vec<f64> = std::fs::read_to_string(dir.join("out.txt")).unwrap().split_whitespace().map(|w| w.parse().unwrap()).collect();
        assert!(relative(out[0], tally.energy) <= 1e-10, "{ranks} ranks: pe {} vs {}", out[0], tally.energy);
        assert!(relative(out[1], length) <= 1e-12, "{ranks} ranks: L {} vs {length}", out[1]);
        let text = std::fs::read_to_string(dir.join("f.dump")).unwrap();
        let rows: Vec<Vec<f64>> = text.lines().skip(9).map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect()).collect();
        let f: Vec<Vec3> = rows.iter().map(|r| Vec3::new(r[1], r[2], r[3])).collect();
        let ferr = max_relative(&f, &f_native);
        assert!(ferr <= 1e-10, "{ranks} ranks: forces differ from the kernels by {ferr:e}");
        if ranks == 2 {
            // Triangles inside the pipette on both ranks' atoms, so ghosts carry suction forces.
            let owner = |i: usize| rows[i][4];
            let inside = sc.triangles.iter().filter(|t| t.iter().any(|&v| sc.pipette.axial(&sc.x[v as usize]) > 0.0));
            assert!(inside.clone().any(|t| owner(t[0] as usize) != owner(t[1] as usize)), "no aspirated triangle spans the two ranks");
            assert!(rows.iter().any(|r| r[4] == 0.0) && rows.iter().any(|r| r[4] == 1.0));
        }
    }
}

/// LAMMPS's `fix addforce F/n` on a patch's atoms, with `fix_modify energy yes`, gives the
/// native patch force and its energy `-F·X̄`: an independent implementation of the same load.
#[test]
fn fix_addforce_is_the_native_patch_force() {
    let sc = scene(13);
    let all: Vec<u32> = (0..sc.x.len() as u32).collect();
    let sel = patch::select(&sc.x, &all, &-Vec3::x(), 1.0).unwrap();
    let total = Vec3::new(-12.0, 0.5, 0.25);
    let mut f_native = vec![Vec3::zeros(); sc.x.len()];
    let t = patch::accumulate(&PatchForce::new(total).unwrap(), &sel, &sc.x, &mut f_native).unwrap();
    let data = scratch(SUITE, "addforce").join("cell.data");
    sc.write_data(&data);
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &header(&data, "on"));
    let ids: Vec<String> = sel.iter().map(|v| (v + 1).to_string()).collect();
    let per = total / sel.len() as f64;
    run(
        &mut lmp,
        &format!(
            "group bead id {}\nfix pull bead addforce {:.17e} {:.17e} {:.17e}\nfix_modify pull energy yes\n\
             thermo_style custom step pe\nthermo_modify norm no\nrun 0\n",
            ids.join(" "),
            per.x,
            per.y,
            per.z
        ),
    );
    let f = lmp.gather_vec3("f").unwrap();
    assert!(max_relative(&f, &f_native) <= 1e-14, "forces differ by {:e}", max_relative(&f, &f_native));
    let pe = lmp.thermo("pe").unwrap();
    assert!(relative(pe, t.energy) <= 1e-12, "fix addforce energy {pe} vs native {}", t.energy);
}

/// `min_style fire` with the pipette (suction on, so stopping on forces) and every atom tethered
/// to its start by `fix spring/self`: it converges, and the suction has pulled the tongue in.
#[test]
fn minimize_runs_with_the_pipette() {
    let sc = scene(17);
    let (_, _, length) = sc.native();
    let data = scratch(SUITE, "minimize").join("cell.data");
    sc.write_data(&data);
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &header(&data, "on"));
    run(&mut lmp, &sc.fix());
    run(
        &mut lmp,
        "fix_modify pip energy yes virial yes\nfix tether all spring/self 20.0\nfix_modify tether energy yes\n\
         thermo_style custom step pe fmax\nthermo_modify norm no\nmin_style fire\nminimize 0.0 1.0e-6 5000 50000\n",
    );
    let fmax = lmp.thermo("fmax").unwrap();
    assert!(fmax < 1e-6, "minimize stopped with fmax = {fmax}");
    let l = evaluate(&mut lmp, "f_pip[1]");
    assert!(l > length + 1e-3, "the tongue did not move in: L = {l} from {length}");
}

/// Missing or bad arguments and missing prerequisites are `error->all` messages saying what is wrong.
#[test]
fn bad_arguments_are_clear_errors() {
    let sc = scene(3);
    let data = scratch(SUITE, "errors").join("cell.data");
    sc.write_data(&data);
    let good = "mouth 0 0 0 axis 1 0 0 radius 1.2 rim 0.5 k 100 delta 0.2";
    let cases: &[(&str, &[&str])] = &[
        ("fix p all rbc/pipette 1 mouth 0 0 0 axis 1 0 0 radius 1.2 rim 0.5 k 100", &["keyword delta is missing", "usage"]),
        ("fix p all rbc/pipette 1 mouth 0 0 0 axis 1 0 0 radius -1 rim 0.5 k 100 delta 0.2", &["Rp = -1"]),
        ("fix p all rbc/pipette 1 mouth 0 0 0 axis 0 0 0 radius 1 rim 0.5 k 100 delta 0.2", &["axis", "non-zero"]),
        ("fix p all rbc/pipette 1 mouth 0 0 0 axis 1 0 0 radius 1.2 rim 0.5 k 100 delta 1.5", &["delta = 1.5", "inner radius"]),
        ("fix p all rbc/pipette 1 mouth 0 0 0 axis 1 0 0 radius 1.2 rim 0.5 k -3 delta 0.2", &["k = -3"]),
        ("fix p all rbc/pipette 1 mouth 0 0 axis 1 0 0 radius 1.2 rim 0.5 k 100 delta 0.2", &["Expected floating point"]),
        ("fix p all rbc/pipette 1 mouth 0 0 0 axis 1 0 0 radius 1.2 rim 0.5 k 100 delta 0.2 push 3", &["unknown keyword push"]),
        ("fix p all rbc/pipette 4 mouth 0 0 0 axis 1 0 0 radius 1.2 rim 0.5 k 100 delta 0.2", &["angle type 4"]),
    ];
    for (command, expect) in cases {
        let mut lmp = lammps(&STYLES);
        run(&mut lmp, &header(&data, "on"));
        let err = lmp.commands(command).expect_err(command).to_string();
        for e in *expect {
            assert!(err.contains(e), "`{command}` should fail saying {e:?}; LAMMPS said: {err}");
        }
    }
    // No angle style: the triangles cannot be read.
    let mut lmp = lammps(&STYLES);
    let text = header(&data, "on").replace("angle_style zero\nangle_coeff *\n", "");
    run(&mut lmp, &text);
    run(&mut lmp, &format!("fix p all rbc/pipette 1 {good}\n"));
    let err = lmp.commands("run 0").expect_err("no angle style").to_string();
    assert!(err.contains("define an angle style"), "{err}");
    drop(lmp);
    // A vertex through the glass names the atom.
    let mut lmp = lammps(&STYLES);
    run(&mut lmp, &header(&data, "on"));
    let (m, a) = (sc.pipette.mouth(), sc.pipette.axis());
    run(&mut lmp, &format!("fix p all rbc/pipette 1 mouth {} {} {} axis {} {} {} radius 0.9 rim 0.5 k 100 delta 0.2\n", m.x, m.y, m.z, a.x, a.y, a.z));
    let err = lmp.commands("run 0").expect_err("through the wall").to_string();
    assert!(err.contains("went through") && err.contains("atom "), "{err}");
}
