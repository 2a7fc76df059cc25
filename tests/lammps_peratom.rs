//! LAMMPS's per-atom and restart contracts for every style of the plugin (feature `lammps`;
//! `bash scripts/test.sh` builds the plugin first).
//!
//! Per atom: for each style, `compute pe/atom <style>` summed over the atoms (`compute reduce`)
//! must equal the style's global energy (`compute pe <style>`, or the fix's own), and `compute
//! stress/atom NULL <style>` summed must equal `-V` times the style's part of the pressure
//! (`compute pressure NULL <style>`): LAMMPS's convention `Σ_i S_i = -V P_virial`. Each check runs
//! with `newton on` and `off` and on one and two MPI ranks, on a deformed two-component cell across
//! a corner of the periodic box (so that many elements are computed through ghost atoms and, on two
//! ranks, split between them). `fix rbc/volume` is checked the same way and, atom by atom,
//! against the native kernels (`Σ_t r ⊗ f` per atom, the energy split by triangle area).
//!
//! Restart: a run continued from `write_restart`/`read_restart` equals the uninterrupted one,
//! the fixes' counters included.
//!
//! These tests fail, never skip, when LAMMPS or the plugin is missing.
#![cfg(feature = "lammps")]

mod common;
mod lammps_common;

use lammps_common::{mpirun_lmp, scratch};
use rand::{rngs::StdRng, Rng, SeedableRng};
use rbc::Vec3;
use std::fmt::Write as _;
use std::path::Path;

const SUITE: &str = "lammps_peratom";
const NV: usize = 500;
const BOX: f64 = 30.0;
/// Sums must match to this, relative to the largest magnitude compared.
const TOL: f64 = 1e-9;

/// The two-component cell: bilayer atoms 1..=NV (type 1), cytoskeleton atoms NV+1..=2 NV (type
/// 2), each a little above or below a point inside a triangle around its partner (bilayer atom
/// j + 1 for cytoskeleton atom NV + j + 1). Bilayer triangles are angles of type 1, bilayer
/// hinges dihedrals of type 1, cytoskeleton edges bonds of type 1; both layers' reference
/// positions (`rbc_xref`) are the undeformed cell.
struct Cell {
    reference: Vec<Vec3>,
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    edges: Vec<[u32; 2]>,
    dihedrals: Vec<[u32; 4]>,
}

impl Cell {
    fn new(seed: u64) -> Cell {
        let (mesh, topo) = common::cell(NV);
        let (deformed, _) = common::deformed_cell(NV, seed, 0.1);
        let edge = common::mean_edge(&mesh, &topo);
        let mut rng = StdRng::seed_from_u64(seed + 7);
        let mut x = deformed.vertices.clone();
        for j in 0..NV {
            let fan = topo.triangles_of(j);
            let [a, b, c] = mesh.triangles[fan[rng.gen_range(0..fan.len())] as usize].map(|k| deformed.vertices[k as usize]);
            let u: [f64; 3] = std::array::from_fn(|_| rng.gen_range(0.0..1.0));
            let w = u.map(|ui| 0.2 + 0.4 * ui / (u[0] + u[1] + u[2]));
            let normal = (b - a).cross(&(c - a)).normalize();
            let height = rng.gen_range(0.02..0.2) * edge * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            x.push(a * w[0] + b * w[1] + c * w[2] + normal * height);
        }
        let v = (0..2 * NV).map(|_| common::random_in_ball(&mut rng, 0.3)).collect();
        let reference = mesh.vertices.iter().chain(&mesh.vertices).copied().collect();
        let n = NV as u32;
        Cell {
            reference,
            x,
            v,
            triangles: mesh.triangles.clone(),
            edges: topo.edges.iter().map(|e| e.map(|i| i + n)).collect(),
            dihedrals: topo.dihedrals.clone(),
        }
    }

    /// atom_style molecular, one molecule, positions wrapped into `[0, BOX)³` with image flags
    /// (the cell centred on a box corner), velocities, the sections of `rbc_xref` and of the
    /// coupling state `rbc_link` (partner, centre 0 = the partner, broken 0).
    fn write_data(&self, path: &Path) {
        let mut s = format!(
            "rbc per-atom test cell\n\n{} atoms\n2 atom types\n{} bonds\n1 bond types\n{} angles\n1 angle types\n\
             {} dihedrals\n1 dihedral types\n\n",
            2 * NV,
            self.edges.len(),
            self.triangles.len(),
            self.dihedrals.len()
        );
        for axis in ["x", "y", "z"] {
            writeln!(s, "0 {BOX} {axis}lo {axis}hi").unwrap();
        }
        s += "\nMasses\n\n1 1.0\n2 1.0\n\nAtoms # molecular\n\n";
        for (i, p) in self.x.iter().enumerate() {
            let image = p.map(|c| (c / BOX).floor());
            let w = p - image * BOX;
            writeln!(s, "{} 1 {} {:.17e} {:.17e} {:.17e} {} {} {}", i + 1, 1 + i / NV, w.x, w.y, w.z, image.x, image.y, image.z).unwrap();
        }
        s += "\nVelocities\n\n";
        for (i, u) in self.v.iter().enumerate() {
            writeln!(s, "{} {:.17e} {:.17e} {:.17e}", i + 1, u.x, u.y, u.z).unwrap();
        }
        s += "\nBonds\n\n";
        for (k, e) in self.edges.iter().enumerate() {
            writeln!(s, "{} 1 {} {}", k + 1, e[0] + 1, e[1] + 1).unwrap();
        }
        s += "\nAngles\n\n";
        for (k, t) in self.triangles.iter().enumerate() {
            writeln!(s, "{} 1 {} {} {}", k + 1, t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
        }
        s += "\nDihedrals\n\n";
        for (k, d) in self.dihedrals.iter().enumerate() {
            writeln!(s, "{} 1 {} {} {} {}", k + 1, d[0] + 1, d[1] + 1, d[2] + 1, d[3] + 1).unwrap();
        }
        s += "\nrbc_xref\n\n";
        for (i, p) in self.reference.iter().enumerate() {
            writeln!(s, "{} {:.17e} {:.17e} {:.17e}", i + 1, p.x, p.y, p.z).unwrap();
        }
        s += "\nrbc_link\n\n";
        for i in 0..2 * NV {
            let partner = if i >= NV { i - NV + 1 } else { 0 };
            writeln!(s, "{} {partner} 0 0", i + 1).unwrap();
        }
        std::fs::write(path, s).unwrap();
    }
}

impl Cell {
    /// `fix rbc/pipette` on the bilayer with its mouth 1.0 inside the cell's +x end, along +x,
    /// its radius 0.05 less than the widest bilayer atom near the mouth: that atom is in contact
    /// (0.05 into the glass, less than `delta`) and the triangles inside are sucked in.
    fn pipette(&self) -> String {
        const RIM: f64 = 0.5;
        let bilayer = &self.x[..NV];
        let mouth = bilayer.iter().map(|p| p.x).fold(f64::MIN, f64::max) - 1.0;
        let widest = bilayer.iter().filter(|p| p.x > mouth - RIM).map(|p| p.y.hypot(p.z)).fold(0.0, f64::max);
        format!(
            "fix pip bilayer rbc/pipette 1 mouth {mouth:.17e} 0 0 axis 1 0 0 radius {:.17e} rim {RIM} k 400 delta 0.2 dp 0.8\n\
             fix_modify pip energy yes virial yes\n",
            widest - 0.05
        )
    }
}

/// The commands up to the data file and the groups.
fn header(newton: &str) -> String {
    format!(
        "units lj\natom_style molecular\natom_modify map array\nboundary p p p\nnewton {newton}\n\
         comm_modify cutoff 3.0 vel yes\ntimestep 0.002\n\
         fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\n\
         fix rbc_link all property/atom i_rbc_partner i_rbc_centre i_rbc_broken\n\
         read_data cell.data fix rbc_xref NULL rbc_xref fix rbc_link NULL rbc_link\n\
         group bilayer type 1\ngroup cyto type 2\n"
    )
}

/// Every force style of the plugin, each with coefficients that give it work to do.
const STYLES: &str = "pair_style rbc/dpd 0.1 0.8 11\npair_coeff * * 3.0 2.0 0.8 0.5\n\
                      bond_style rbc/wlcpow\nbond_coeff 1 0.0945 0.0235 0.3 2\n\
                      angle_style rbc/area\nangle_coeff 1 60.0 0.02\n\
                      dihedral_style rbc/bending\ndihedral_coeff 1 0.8 -7.0\n";

/// Computes of one style's per-atom energy and stress, summed, and its global energy and
/// pressure: `c_sum_<tag>[1]` the per-atom energy, `[2..7]` the per-atom stress; `c_pe_<tag>`,
/// `c_p_<tag>[1..6]` (with the keyword `fix`, the sums over the fixes whose energy and virial
/// are on: the decks define one such fix at a time).
fn measures(tag: &str, keyword: &str) -> String {
    let stress: Vec<String> = (1..=6).map(|k| format!("c_sa_{tag}[{k}]")).collect();
    format!(
        "compute pea_{tag} all pe/atom {keyword}\ncompute sa_{tag} all stress/atom NULL {keyword}\n\
         compute sum_{tag} all reduce sum c_pea_{tag} {}\ncompute pe_{tag} all pe {keyword}\n\
         compute p_{tag} all pressure NULL {keyword}\n",
        stress.join(" ")
    )
}

/// The thermo columns that make LAMMPS tally the computes of [`measures`] at the step.
fn columns(tag: &str) -> String {
    let mut c = format!("c_pe_{tag} c_sum_{tag}[1]");
    for k in 1..=6 {
        write!(c, " c_p_{tag}[{k}] c_sum_{tag}[{}]", k + 1).unwrap();
    }
    c
}

/// A line `SUMS <tag> E ΣE P1..P6 ΣS1..ΣS6 V` after a run, for [`check`].
fn report(tag: &str) -> String {
    let mut line = format!("print \"SUMS {tag} $(c_pe_{tag}:%.17g) $(c_sum_{tag}[1]:%.17g)");
    for k in 1..=6 {
        write!(line, " $(c_p_{tag}[{k}]:%.17g)").unwrap();
    }
    for k in 2..=7 {
        write!(line, " $(c_sum_{tag}[{k}]:%.17g)").unwrap();
    }
    line += " $(vol:%.17g)\"\n";
    line
}

/// Checks every `SUMS` line of `output`: ΣE = E and ΣS = -V P (component by component, relative to
/// the largest |V P_k|); returns the tags checked. A style that tallies nothing fails: the check
/// would be vacuous.
fn check(output: &str, what: &str) -> Vec<String> {
    let mut tags = vec![];
    for line in output.lines().filter(|l| l.starts_with("SUMS ")) {
        let words: Vec<&str> = line.split_whitespace().collect();
        let tag = words[1].to_string();
        let v: Vec<f64> = words[2..].iter().map(|w| w.parse().unwrap()).collect();
        let (energy, energy_sum, pressure, stress_sum, volume) = (v[0], v[1], &v[2..8], &v[8..14], v[14]);
        let scale = pressure.iter().fold(0.0f64, |m, p| m.max((p * volume).abs()));
        assert!(scale > 0.0, "{what}, {tag}: zero virial, the check would be vacuous");
        for k in 0..6 {
            let want = -pressure[k] * volume;
            assert!(
                (stress_sum[k] - want).abs() <= TOL * scale,
                "{what}, {tag}: Σ stress/atom[{}] = {} but -V P = {want} (scale {scale:e})",
                k + 1,
                stress_sum[k]
            );
        }
        assert!(
            (energy_sum - energy).abs() <= TOL * energy.abs().max(1e-300),
            "{what}, {tag}: Σ pe/atom = {energy_sum} but the energy is {energy}"
        );
        eprintln!("{what}, {tag}: E = {energy:.6e} (Σ pe/atom matches), |V P| up to {scale:.3e} (Σ stress/atom matches)");
        tags.push(tag);
    }
    tags
}

/// The deck of the per-atom checks with `newton`: each style of [`STYLES`] on its own keyword,
/// the viscous bond after it, then each fix alone with `fix_modify energy yes virial yes`.
fn peratom_deck(newton: &str, pipette: &str) -> String {
    let mut d = header(newton) + STYLES;
    let tags = [("pair", "pair"), ("bond", "bond"), ("angle", "angle"), ("dihedral", "dihedral")];
    for (tag, keyword) in tags {
        d += &measures(tag, keyword);
    }
    d += &measures("fix", "fix");
    let all: Vec<String> = tags.iter().map(|(t, _)| columns(t)).collect();
    writeln!(d, "thermo_style custom step {}\nthermo_modify norm no\nrun 0", all.join(" ")).unwrap();
    for (tag, _) in tags {
        d += &report(tag);
    }
    // The viscous bond: no energy, a virial from friction and noise.
    d += "bond_style rbc/visc 5\nbond_coeff 1 2.0 1.0 0.0945\n";
    writeln!(d, "thermo_style custom step {}\nrun 0", columns("bond")).unwrap();
    d += &report("bond").replace("SUMS bond", "SUMS bond_visc");
    // Each fix alone (only its energy and virial counted as the fix's).
    let fixes: [(&str, &str, &str); 2] = [
        ("coupling", "fix cpl cyto rbc/coupling angle_type 1 kbs 5.0 thermostat 0.1 2.0 1.5 99\nfix_modify cpl energy yes virial yes\n", "cpl"),
        ("pipette", pipette, "pip"),
    ];
    for (tag, fix, id) in fixes {
        d += fix;
        writeln!(d, "thermo_style custom step {}\nrun 0", columns("fix")).unwrap();
        d += &report("fix").replace("SUMS fix", &format!("SUMS fix_{tag}"));
        writeln!(d, "unfix {id}").unwrap();
    }
    d
}

/// Per-atom energy and stress sum to the global energy and virial of every style, with newton
/// on and off, on one and two MPI ranks.
#[test]
fn per_atom_energy_and_stress_sum_to_the_global_ones() {
    let cell = Cell::new(3);
    for newton in ["on", "off"] {
        for ranks in [1, 2] {
            let dir = scratch(SUITE, &format!("peratom-{newton}-{ranks}"));
            cell.write_data(&dir.join("cell.data"));
            let input = dir.join("in.peratom");
            std::fs::write(&input, peratom_deck(newton, &cell.pipette())).unwrap();
            let out = mpirun_lmp(ranks, &input);
            let tags = check(&out, &format!("newton {newton}, {ranks} rank(s)"));
            for want in ["pair", "bond", "angle", "dihedral", "bond_visc", "fix_coupling", "fix_pipette"] {
                assert!(tags.iter().any(|t| t == want), "no check of {want} in:\n{out}");
            }
        }
    }
}

/// The lines of a `write_dump ... custom id x y z vx vy vz` file after its header, sorted by id,
/// with `printed` counters: what two runs must share exactly.
fn final_state(dir: &Path, output: &str, counters: &[&str]) -> (Vec<String>, Vec<f64>) {
    let text = std::fs::read_to_string(dir.join("final.dump")).unwrap();
    let mut rows: Vec<String> = text.lines().skip(9).map(str::to_string).collect();
    rows.sort_by_key(|r| r.split_whitespace().next().unwrap().parse::<u64>().unwrap());
    (rows, counters.iter().map(|c| lammps_common::printed(output, c)).collect())
}

const FINAL_DUMP: &str =
    "write_dump all custom final.dump id x y z vx vy vz modify sort id format float %.17g\n";

/// Runs `setup` + `fixes`, `run 40`, `write_restart`, `run 40` in one process, and then
/// `read_restart` + `again` + `fixes`, `run 40` in another, on `ranks` ranks; both print
/// `counters` (e.g. `"WALL $(f_w)"`). Returns (uninterrupted, continued) final states.
fn restart_pair(name: &str, ranks: usize, write_data: impl Fn(&Path), setup: &str, again: &str, fixes: &str, counters: &[(&str, &str)]) -> [(Vec<String>, Vec<f64>); 2] {
    let dir = scratch(SUITE, name);
    write_data(&dir.join("cell.data"));
    let prints: String = counters.iter().map(|(key, expr)| format!("print \"{key} $({expr}:%.17g)\"\n")).collect();
    let keys: Vec<&str> = counters.iter().map(|(k, _)| *k).collect();
    let unbroken = format!("{setup}{fixes}run 40\nwrite_restart state.40\nrun 40\n{prints}{FINAL_DUMP}");
    std::fs::write(dir.join("in.unbroken"), unbroken).unwrap();
    let out = mpirun_lmp(ranks, &dir.join("in.unbroken"));
    let reference = final_state(&dir, &out, &keys);
    let continued = format!("read_restart state.40\n{again}{fixes}run 40\n{prints}{FINAL_DUMP}");
    std::fs::write(dir.join("in.continued"), continued).unwrap();
    let out = mpirun_lmp(ranks, &dir.join("in.continued"));
    [reference, final_state(&dir, &out, &keys)]
}

/// fix rbc/wall keeps its bounce count through a restart file: free fluid atoms between two
/// walls (one moving), continued from `write_restart`, end where the uninterrupted run does, and
/// f_ID counts on from the restart (on one and two ranks).
#[test]
fn wall_bounce_count_survives_a_restart() {
    let write_data = |path: &Path| {
        let mut rng = StdRng::seed_from_u64(17);
        let n = 400;
        let mut s = format!("rbc wall restart test\n\n{n} atoms\n1 atom types\n\n0 8 xlo xhi\n0 8 ylo yhi\n0 8 zlo zhi\n\nMasses\n\n1 1.0\n\nAtoms # atomic\n\n");
        for i in 0..n {
            let p: [f64; 3] = std::array::from_fn(|d| rng.gen_range(if d == 2 { 1.0..7.0 } else { 0.0..8.0 }));
            writeln!(s, "{} 1 {:.17e} {:.17e} {:.17e}", i + 1, p[0], p[1], p[2]).unwrap();
        }
        s += "\nVelocities\n\n";
        for i in 0..n {
            let u = common::random_in_ball(&mut rng, 6.0);
            writeln!(s, "{} {:.17e} {:.17e} {:.17e}", i + 1, u.x, u.y, u.z).unwrap();
        }
        std::fs::write(path, s).unwrap();
    };
    let setup = "units lj\natom_style atomic\natom_modify map array\nboundary p p f\ntimestep 0.01\nread_data cell.data\n";
    let again = "";
    let fixes = "fix nve all nve\nfix w all rbc/wall axis z lo 0.5 0 0 0 hi 7.5 0.7 0 0\nthermo_style custom step f_w\n";
    for ranks in [1, 2] {
        let [reference, continued] = restart_pair(&format!("wall-{ranks}"), ranks, write_data, setup, again, fixes, &[("WALL", "f_w")]);
        eprintln!("wall restart, {ranks} rank(s): {} bounces uninterrupted, {} continued", reference.1[0], continued.1[0]);
        assert!(reference.1[0] > 50.0, "only {} bounces: the test would be weak", reference.1[0]);
        assert_eq!(continued.1, reference.1, "{ranks} rank(s): bounce count after the restart");
        assert!(continued.0 == reference.0, "{ranks} rank(s): the continued run's atoms differ from the uninterrupted run's");
    }
}

/// fix rbc/coupling with breaking and the thermostat, next to every other style: a run continued
/// from `write_restart` equals the uninterrupted one bit for bit, broken connections and their
/// count included (the state travels in `fix property/atom`), on one and two ranks.
#[test]
fn coupling_state_survives_a_restart() {
    let cell = Cell::new(5);
    let setup = header("on") + STYLES + "fix nve all nve\n";
    let again = "comm_modify cutoff 3.0 vel yes\n\
                 fix rbc_xref all property/atom d2_rbc_xref 3 ghost yes\n\
                 fix rbc_link all property/atom i_rbc_partner i_rbc_centre i_rbc_broken\n\
                 fix nve all nve\n";
    let fixes = "fix cpl cyto rbc/coupling angle_type 1 kbs 5.0 sigma_bs 0.45 thermostat 0.1 2.0 1.5 99\n\
                 thermo_style custom step pe f_cpl[1]\n";
    for ranks in [1, 2] {
        let [reference, continued] =
            restart_pair(&format!("coupling-{ranks}"), ranks, |p| cell.write_data(p), &setup, again, fixes, &[("BROKEN", "f_cpl[1]"), ("PE", "pe")]);
        eprintln!("coupling restart, {ranks} rank(s): {} connections broken", reference.1[0]);
        assert!(reference.1[0] > 0.0 && reference.1[0] < NV as f64, "{} broken: the test needs some, not all", reference.1[0]);
        assert_eq!(continued.1, reference.1, "{ranks} rank(s): broken count and pe after the restart");
        assert!(continued.0 == reference.0, "{ranks} rank(s): the continued run's atoms differ from the uninterrupted run's");
    }
}

/// `fix rbc/volume` on the bilayer, with both terms working (the deformed cell is off its
/// reference area and volume): per atom and the global values, then the per-atom rows dumped.
fn volume_deck(newton: &str) -> String {
    let stress: Vec<String> = (1..=6).map(|k| format!("c_sa_fix[{k}]")).collect();
    let mut d = header(newton) + STYLES + &measures("fix", "fix");
    writeln!(d, "fix vol bilayer rbc/volume 1 ka {VOLUME_KA} kv {VOLUME_KV}\nthermo_style custom step f_vol {}\nrun 0", columns("fix")).unwrap();
    d += &report("fix").replace("SUMS fix", "SUMS fix_volume");
    writeln!(d, "print \"ENERGY $(f_vol:%.17g)\"").unwrap();
    writeln!(d, "write_dump all custom peratom.dump id c_pea_fix {} modify sort id format float %.17g", stress.join(" ")).unwrap();
    d
}

const VOLUME_KA: f64 = 50.0;
const VOLUME_KV: f64 = 80.0;

/// What fix rbc/volume's per-atom rows must be, from the native kernels on the bilayer of
/// `cell` (unwrapped positions): per atom the energy and virial `[xx yy zz xy xz yz]`, and the
/// total energy. The virial is Σ over each atom's triangles of `r ⊗ f` with that triangle's
/// forces alone (one triangle at a time through the kernels); the energy is the documented split,
/// a third of each triangle's area share `A_t / A` of the cell's energy per vertex.
fn volume_expected(cell: &Cell) -> (Vec<f64>, Vec<[f64; 6]>, f64) {
    use rbc::kernels::{area, volume};
    let (x, x0) = (&cell.x[..NV], &cell.reference[..NV]);
    let tris = &cell.triangles;
    let one_cell = vec![0u32; tris.len()];
    let (mut a, mut a0, mut v, mut v0) = ([0.0], [0.0], [0.0], [0.0]);
    area::totals(tris, &one_cell, x, &mut a).unwrap();
    area::totals(tris, &one_cell, x0, &mut a0).unwrap();
    volume::totals(tris, &one_cell, x, &mut v).unwrap();
    volume::totals(tris, &one_cell, x0, &mut v0).unwrap();
    let (ka, kv) = (area::GlobalArea::new(VOLUME_KA).unwrap(), volume::Volume::new(VOLUME_KV).unwrap());
    let (mut ea, mut ev) = ([0.0], [0.0]);
    let mut energy = vec![0.0; 2 * NV];
    let mut w = vec![[0.0; 6]; 2 * NV];
    let mut f = vec![Vec3::zeros(); NV];
    for tri in tris {
        let one = std::slice::from_ref(tri);
        area::accumulate_global(&ka, one, &[0], &a, &a0, x, &mut f, &mut ea).unwrap();
        volume::accumulate(&kv, one, &[0], &v, &v0, x, &mut f, &mut ev).unwrap();
        let [p, q, r] = tri.map(|i| x[i as usize]);
        let share = (ea[0] + ev[0]) * 0.5 * (q - p).cross(&(r - p)).norm() / a[0];
        for &i in tri {
            let (xi, fi) = (x[i as usize], std::mem::replace(&mut f[i as usize], Vec3::zeros()));
            let rf = [xi.x * fi.x, xi.y * fi.y, xi.z * fi.z, xi.x * fi.y, xi.x * fi.z, xi.y * fi.z];
            w[i as usize].iter_mut().zip(rf).for_each(|(s, c)| *s += c);
            energy[i as usize] += share / 3.0;
        }
    }
    (energy, w, ea[0] + ev[0])
}

/// fix rbc/volume tallies per-atom energy and virial: summed they are its energy and `-V` times
/// its pressure, and atom by atom they are what the native kernels give (the virial `Σ_t r ⊗ f`,
/// the energy split by triangle area), with newton on and off, on one and two MPI ranks.
#[test]
fn volume_fix_per_atom_energy_and_virial() {
    let cell = Cell::new(4);
    let (energy, virial, total) = volume_expected(&cell);
    let w_scale = virial.iter().flatten().fold(0.0f64, |m, c| m.max(c.abs()));
    let e_scale = energy.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(total > 0.0 && w_scale > 0.0, "the fix has no work to do: the test would be vacuous");
    for newton in ["on", "off"] {
        for ranks in [1, 2] {
            let what = format!("fix rbc/volume, newton {newton}, {ranks} rank(s)");
            let dir = scratch(SUITE, &format!("volume-{newton}-{ranks}"));
            cell.write_data(&dir.join("cell.data"));
            let input = dir.join("in.volume");
            std::fs::write(&input, volume_deck(newton)).unwrap();
            let out = mpirun_lmp(ranks, &input);
            assert_eq!(check(&out, &what), ["fix_volume"], "{out}");
            let e = lammps_common::printed(&out, "ENERGY");
            assert!((e - total).abs() <= TOL * total, "{what}: energy {e}, the kernels give {total}");

            let text = std::fs::read_to_string(dir.join("peratom.dump")).unwrap();
            let rows: Vec<Vec<f64>> = text.lines().skip(9).map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect()).collect();
            assert_eq!(rows.len(), 2 * NV, "{what}: dumped rows");
            let (mut de, mut dw) = (0.0f64, 0.0f64);
            for row in &rows {
                let i = row[0] as usize - 1;
                de = de.max((row[1] - energy[i]).abs());
                // stress/atom is minus the virial (lj units).
                for k in 0..6 {
                    dw = dw.max((row[2 + k] + virial[i][k]).abs());
                }
            }
            eprintln!("{what}: per-atom energy within {de:.2e} of the split (largest {e_scale:.3e}), virial within {dw:.2e} of Σ r⊗f (largest {w_scale:.3e})");
            assert!(de <= TOL * e_scale, "{what}: per-atom energy off by {de:e}");
            assert!(dw <= TOL * w_scale, "{what}: per-atom virial off by {dw:e}");
        }
    }
}
