//! `fix rbc/volume`: the global area `ka (A - A0)² / (2 A0)` and volume `kv (V - V0)² / (2 V0)`
//! terms of each cell (S9; [`crate::kernels::area`], [`crate::kernels::volume`]), and their C ABI
//! for `lammps-plugin/fix_rbc_volume.cpp`.
//!
//! A cell is a molecule ID; its triangles are the LAMMPS angles of one angle type (outward
//! order `(i1, i2, i3)`), read from the angle list that LAMMPS already distributes over the
//! ranks. The kernels' two-phase scheme runs as four calls:
//!
//! 1. at the start of a run, [`rbc_fix_volume_mark_cells`] marks the molecules that have
//!    triangles (the C++ side reduces the marks over ranks and numbers the cells), and
//!    [`rbc_fix_volume_sums`] over the reference positions gives each cell's `A0` and `V0`;
//! 2. every force evaluation, [`rbc_fix_volume_sums`] gives this rank's share of each cell's
//!    area and volume, which the C++ side sums over ranks with one `MPI_Allreduce`;
//! 3. [`rbc_fix_volume_cells`] turns the reduced totals into each cell's energy and slopes
//!    `dU/dA`, `dU/dV` (identical on every rank, so its errors are `error->all`);
//! 4. [`rbc_fix_volume_forces`] adds the forces and this rank's share of the virial.
//!
//! Each triangle enters the sums exactly once over all ranks: with `newton_bond` on LAMMPS lists
//! an angle only on the rank that owns its atom i2; with it off, on every rank that owns one of
//! its atoms, and the sums take it only where i2 is owned. The volume of a closed surface needs
//! all its triangles in one frame, so positions are unwrapped with the image flags of an owned
//! atom of each triangle (`shift`, from the C++ side; the triangle's other atoms are LAMMPS's
//! closest images of it). Forces on ghost atoms (newton_bond on) are summed into their owners
//! by LAMMPS's reverse communication, which is why the fix runs in `pre_reverse`.

use super::abi::{outer, slice, slice_mut, vec3s, write_message, PerAtom, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::{signed_volume, triangle_area, Vec3};
use crate::kernels::area::{area_and_gradient, penalty};
use crate::kernels::volume::volume_gradient;
use std::ffi::c_char;

const STYLE: &str = "Fix rbc/volume";

/// The coefficients of the fix, `fix ID group rbc/volume N ka KA kv KV vratio R`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeCoeff {
    /// Global area stiffness ka (energy / area), `>= 0`.
    pub ka: f64,
    /// Volume stiffness kv (energy / volume), `>= 0`.
    pub kv: f64,
    /// Target volume as a multiple of the reference V0 (`> 0`; 1 for the stress-free volume):
    /// the volume term is `kv (V - R V0)² / (2 R V0)`, as if the reference shape had volume
    /// `R V0`. Swelling stages (hypotonic cells, micropipette aspiration) redefine the fix with
    /// a new `R`.
    pub vratio: f64,
}

impl VolumeCoeff {
    pub fn validate(&self) -> Result<(), String> {
        for (name, k) in [("ka", self.ka), ("kv", self.kv)] {
            if !(k.is_finite() && k >= 0.0) {
                return Err(format!("{name} = {k} must be finite and >= 0"));
            }
        }
        if !(self.vratio.is_finite() && self.vratio > 0.0) {
            return Err(format!("vratio = {} must be finite and > 0 (the target volume over V0)", self.vratio));
        }
        Ok(())
    }
}

/// The arrays one call works on, as LAMMPS holds them.
#[repr(C)]
pub struct RbcFixVolumeArgs {
    /// Positions of owned then ghost atoms (`nall` rows): `atom->x`, or the reference positions
    /// `rbc_xref` (then `shift` is null).
    pub x: *const [f64; 3],
    /// Per owned atom (`nlocal` rows) the lattice vector from `x` to its unwrapped position
    /// (image flags times the box), or null when `x` is already in one frame.
    pub shift: *const [f64; 3],
    /// Forces, `nall` rows (only [`rbc_fix_volume_forces`] writes them).
    pub f: *mut [f64; 3],
    /// `atom->molecule` and `atom->mask`, `nall` entries each.
    pub molecule: *const i32,
    pub mask: *const i32,
    pub groupbit: i32,
    pub nlocal: i32,
    pub nall: i32,
    pub newton_bond: i32,
    /// `neighbor->anglelist`: `nanglelist` rows of `[i1, i2, i3, type]`.
    pub anglelist: *const [i32; 4],
    pub nanglelist: i32,
    /// The angle type of the triangles.
    pub angle_type: i32,
    /// The cell number of each molecule ID `0..nmolecule`, -1 where a molecule has no triangles.
    pub cell_of_molecule: *const i32,
    pub nmolecule: i32,
    pub ncells: i32,
}

// Mirrors the static_assert in lammps-plugin/rbc_kernels.h.
const _: () = assert!(std::mem::size_of::<RbcFixVolumeArgs>() == 88);

/// Why a call failed; indices are local atom indices.
#[derive(Debug, Clone, PartialEq)]
pub enum FixFault {
    /// The three atoms of a triangle belong to different molecules.
    MixedMolecules { atoms: [usize; 3], molecules: [i32; 3] },
    /// A triangle's molecule has no cell number (molecule IDs changed during the run) or is out of range.
    UnknownMolecule { atoms: [usize; 3], molecule: i32 },
    /// A triangle has a non-finite position.
    NonFinite { atoms: [usize; 3] },
    /// A triangle has collapsed, so its area gradient is undefined (ka > 0).
    Collapsed { atoms: [usize; 3], area: f64 },
    /// An angle-list entry outside the atom arrays, or with no owned atom (a bug).
    BadEntry { angle: usize, entry: [i32; 4] },
}

impl FixFault {
    pub fn describe(&self, atom_id: impl Fn(usize) -> i64, step: i64) -> String {
        let ids = |atoms: &[usize; 3]| atoms.map(|i| atom_id(i).to_string()).join(" ");
        match self {
            FixFault::MixedMolecules { atoms, molecules } => format!(
                "{STYLE}: the triangle (angle) of atoms {} joins molecules {molecules:?}; a cell is one \
                 molecule ID, so all atoms of its triangles must carry it",
                ids(atoms)
            ),
            FixFault::UnknownMolecule { atoms, molecule } => format!(
                "{STYLE}: on step {step} the triangle of atoms {} belongs to molecule {molecule}, which \
                 was not a cell at the start of the run (molecule IDs must not change during a run)",
                ids(atoms)
            ),
            FixFault::NonFinite { atoms } => {
                format!("{STYLE}: on step {step} the triangle of atoms {} has a non-finite atom position", ids(atoms))
            }
            FixFault::Collapsed { atoms, area } => format!(
                "{STYLE}: on step {step} the triangle of atoms {} has collapsed (area {area:.3e}); the \
                 gradient of its area is undefined",
                ids(atoms)
            ),
            FixFault::BadEntry { angle, entry } => format!(
                "{STYLE}: angle list entry {angle} {entry:?} points outside the atom arrays or has no \
                 owned atom (internal error)"
            ),
        }
    }
}

/// One selected triangle: its atoms, its positions in the cell's frame and its molecule ID.
struct Triangle {
    atoms: [usize; 3],
    x: [Vec3; 3],
    molecule: i32,
}

/// The triangles of the fix on this rank, in one borrowed view of the call's arrays.
struct View<'a> {
    x: &'a [Vec3],
    shift: Option<&'a [Vec3]>,
    molecule: &'a [i32],
    mask: &'a [i32],
    groupbit: i32,
    nlocal: usize,
    newton_bond: bool,
    angles: &'a [[i32; 4]],
    angle_type: i32,
}

impl<'a> View<'a> {
    /// # Safety
    /// As [`RbcFixVolumeArgs`] states.
    unsafe fn new(a: &'a RbcFixVolumeArgs) -> View<'a> {
        let (nall, nlocal) = (a.nall.max(0) as usize, a.nlocal.max(0) as usize);
        View {
            x: vec3s(a.x, nall),
            shift: (!a.shift.is_null()).then(|| vec3s(a.shift, nlocal)),
            molecule: slice(a.molecule, nall),
            mask: slice(a.mask, nall),
            groupbit: a.groupbit,
            nlocal,
            newton_bond: a.newton_bond != 0,
            angles: slice(a.anglelist, a.nanglelist.max(0) as usize),
            angle_type: a.angle_type,
        }
    }

    /// Calls `visit` with each triangle of the fix's angle type and group on this rank; with
    /// `sums_only`, only those this rank adds to the per-cell sums (each triangle on one rank).
    fn each(&self, sums_only: bool, mut visit: impl FnMut(&Triangle) -> Result<(), FixFault>) -> Result<(), FixFault> {
        let nall = self.x.len().min(self.molecule.len()).min(self.mask.len());
        for (n, entry) in self.angles.iter().enumerate() {
            if entry[3] != self.angle_type {
                continue;
            }
            let [i1, i2, i3, _] = entry.map(|v| v as usize);
            let atoms = [i1, i2, i3];
            if atoms.iter().any(|&i| i >= nall) {
                return Err(FixFault::BadEntry { angle: n, entry: *entry });
            }
            if atoms.iter().any(|&i| self.mask[i] & self.groupbit == 0) {
                continue;
            }
            if sums_only && !self.newton_bond && i2 >= self.nlocal {
                continue;
            }
            // The owned atom whose image flags unwrap the triangle.
            let anchor = [i2, i1, i3].into_iter().find(|&i| i < self.nlocal).ok_or(FixFault::BadEntry { angle: n, entry: *entry })?;
            let shift = self.shift.map_or(Vec3::zeros(), |s| s[anchor]);
            let molecules = atoms.map(|i| self.molecule[i]);
            if molecules[1] != molecules[0] || molecules[2] != molecules[0] {
                return Err(FixFault::MixedMolecules { atoms, molecules });
            }
            let tri = Triangle { atoms, x: atoms.map(|i| self.x[i] + shift), molecule: molecules[0] };
            if !tri.x.iter().all(|p| p.iter().all(|c| c.is_finite())) {
                return Err(FixFault::NonFinite { atoms });
            }
            visit(&tri)?;
        }
        Ok(())
    }
}

/// The cell number of `tri` from `cell_of_molecule`.
fn cell_of(cell_of_molecule: &[i32], tri: &Triangle) -> Result<usize, FixFault> {
    usize::try_from(tri.molecule)
        .ok()
        .and_then(|m| cell_of_molecule.get(m))
        .and_then(|&c| usize::try_from(c).ok())
        .ok_or(FixFault::UnknownMolecule { atoms: tri.atoms, molecule: tri.molecule })
}

/// Sets `marks[m] = 1` for each molecule ID `m` (`< marks.len()`) that has a triangle of the fix
/// on this rank.
///
/// # Safety
/// As [`RbcFixVolumeArgs`] states (`cell_of_molecule` is not read); `marks` holds `nmolecule`
/// entries.
#[no_mangle]
pub unsafe extern "C" fn rbc_fix_volume_mark_cells(args: *const RbcFixVolumeArgs, marks: *mut i32, report: *const RbcReport) -> i32 {
    let (a, report) = (&*args, &*report);
    let marks = slice_mut(marks, a.nmolecule.max(0) as usize);
    let result = View::new(a).each(true, |tri| {
        let m = usize::try_from(tri.molecule).ok().filter(|&m| m < marks.len());
        let m = m.ok_or(FixFault::UnknownMolecule { atoms: tri.atoms, molecule: tri.molecule })?;
        marks[m] = 1;
        Ok(())
    });
    match result {
        Ok(()) => RBC_OK,
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// Phase 1: this rank's share of each cell's area and volume, written to `sums` as `ncells`
/// pairs `[A_c, V_c]` (overwritten, not accumulated).
///
/// # Safety
/// As [`RbcFixVolumeArgs`] states; `sums` holds `2 ncells` doubles.
#[no_mangle]
pub unsafe extern "C" fn rbc_fix_volume_sums(args: *const RbcFixVolumeArgs, sums: *mut f64, report: *const RbcReport) -> i32 {
    let (a, report) = (&*args, &*report);
    let sums = slice_mut(sums as *mut [f64; 2], a.ncells.max(0) as usize);
    sums.fill([0.0; 2]);
    let cell_of_molecule = slice(a.cell_of_molecule, a.nmolecule.max(0) as usize);
    let result = View::new(a).each(true, |tri| {
        let c = cell_of(cell_of_molecule, tri)?;
        let cell = sums.get_mut(c).ok_or(FixFault::UnknownMolecule { atoms: tri.atoms, molecule: tri.molecule })?;
        let [p, q, r] = &tri.x;
        cell[0] += triangle_area(p, q, r);
        cell[1] += signed_volume(p, q, r);
        Ok(())
    });
    match result {
        Ok(()) => RBC_OK,
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// The energies `[U_area, U_volume]` and slopes `[dU/dA, dU/dV]` of every cell from its reduced
/// totals `[A, V]` and reference `[A0, V0]` (the volume term aims at `vratio V0`); the error
/// names the cell by its molecule ID.
pub fn cells(coeff: &VolumeCoeff, totals: &[[f64; 2]], reference: &[[f64; 2]], molecule_of_cell: &[i32], energy: &mut [[f64; 2]], slope: &mut [[f64; 2]]) -> Result<(), String> {
    coeff.validate()?;
    for c in 0..totals.len() {
        let ([area, volume], [area0, volume0], mol) = (totals[c], reference[c], molecule_of_cell[c]);
        if !(area0.is_finite() && area0 > 0.0 && volume0.is_finite() && volume0 > 0.0) {
            return Err(format!(
                "{STYLE}: the reference positions (rbc_xref) of molecule {mol} give it area {area0} and \
                 volume {volume0}; both must be positive: rbc_xref must hold the stress-free shape and \
                 every triangle (angle) must list its atoms counter-clockwise seen from outside"
            ));
        }
        if !(volume > 0.0 && volume.is_finite() && area.is_finite()) {
            return Err(format!(
                "{STYLE}: molecule {mol} encloses volume {volume:.6e} with area {area:.6e} (reference \
                 {volume0:.6e}, {area0:.6e}); a cell with non-positive volume has leaked or turned inside out"
            ));
        }
        let (ea, sa) = penalty(coeff.ka, area, area0);
        let (ev, sv) = penalty(coeff.kv, volume, coeff.vratio * volume0);
        energy[c] = [ea, ev];
        slope[c] = [sa, sv];
    }
    Ok(())
}

/// Phase 2a, the C entry of [`cells`]: `totals`, `reference`, `energy` and `slope` hold `ncells`
/// pairs; `molecule_of_cell` `ncells` IDs.
///
/// # Safety
/// The pointers must hold the stated sizes; `message` `capacity` writable bytes.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rbc_fix_volume_cells(
    coeff: *const VolumeCoeff,
    ncells: i32,
    totals: *const f64,
    reference: *const f64,
    molecule_of_cell: *const i32,
    energy: *mut f64,
    slope: *mut f64,
    message: *mut c_char,
    capacity: usize,
) -> i32 {
    let n = ncells.max(0) as usize;
    let result = cells(
        &*coeff,
        slice(totals as *const [f64; 2], n),
        slice(reference as *const [f64; 2], n),
        slice(molecule_of_cell, n),
        slice_mut(energy as *mut [f64; 2], n),
        slice_mut(slope as *mut [f64; 2], n),
    );
    match result {
        Ok(()) => RBC_OK,
        Err(why) => {
            write_message(message, capacity, &why);
            RBC_ERROR
        }
    }
}

/// The part of its cell's energy that one vertex of a triangle carries in `compute pe/atom`: the
/// cell's energy (both terms, `cell_energy = [U_area, U_volume]`) in proportion to the
/// triangle's share `area / cell_area` of the cell's area, a third of that per vertex. Summed
/// over a cell's triangles and their vertices it is the cell's energy. The volume term is split
/// by area too, not by the triangles' signed volumes `X1·(X2 × X3)/6`: those depend on the
/// origin and can be negative, the area shares are positive and the same in every frame (a
/// uniform pressure `dU/dV` acting on the surface). `cell_area > 0` for every cell that passed
/// [`cells`] (a positive volume needs a positive area).
#[inline]
pub fn vertex_energy(cell_energy: [f64; 2], cell_area: f64, area: f64) -> f64 {
    (cell_energy[0] + cell_energy[1]) * (area / cell_area) / 3.0
}

/// Phase 2b: adds the forces `-dU/dA ∇A - dU/dV ∇V` of every triangle on this rank and writes
/// this rank's virial `Σ X_k f_k` (unwrapped positions, LAMMPS's order xx yy zz xy xz yz; the
/// volume forces of one triangle do not sum to zero, so the virial is taken about the frame's
/// origin, which over a closed cell gives exactly `-(dU/dV) V` on the diagonal). With
/// `newton_bond` off only owned atoms get forces, and only their terms enter the virial.
///
/// Per atom (for `compute pe/atom` and `compute stress/atom`; `eatom`, `vatom` null when not
/// asked for, else `nall` rows): each atom that gets a triangle's force `f_k` gets that
/// triangle's `X_k ⊗ f_k` (so the rows sum to `virial`) and its [`vertex_energy`]. With
/// `newton_bond` on ghost rows get shares too, which the C++ side sends to their owners.
///
/// # Safety
/// As [`RbcFixVolumeArgs`] states (`f` non-null); `totals`, `energy` and `slope` hold `ncells`
/// pairs (the reduced `[A, V]`, the energies and slopes of [`cells`]); `virial` 6 doubles;
/// `eatom` and `vatom` null or `nall` rows.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rbc_fix_volume_forces(
    args: *const RbcFixVolumeArgs,
    totals: *const f64,
    energy: *const f64,
    slope: *const f64,
    eatom: *mut f64,
    vatom: *mut [f64; 6],
    virial: *mut f64,
    report: *const RbcReport,
) -> i32 {
    let (a, report) = (&*args, &*report);
    let ncells = a.ncells.max(0) as usize;
    let totals = slice(totals as *const [f64; 2], ncells);
    let energy = slice(energy as *const [f64; 2], ncells);
    let slope = slice(slope as *const [f64; 2], ncells);
    let cell_of_molecule = slice(a.cell_of_molecule, a.nmolecule.max(0) as usize);
    let nall = a.nall.max(0) as usize;
    let f = super::abi::vec3s_mut(a.f, nall);
    let mut per_atom = PerAtom::new(eatom, vatom, nall);
    let view = View::new(a);
    let mut w = [0.0; 6];
    let result = view.each(false, |tri| {
        let c = cell_of(cell_of_molecule, tri)?;
        let unknown = || FixFault::UnknownMolecule { atoms: tri.atoms, molecule: tri.molecule };
        let [s_area, s_volume] = *slope.get(c).ok_or_else(unknown)?;
        let mut fe = volume_gradient(&tri.x).map(|g| g * -s_volume);
        if s_area != 0.0 {
            let (_, grad) = area_and_gradient(&tri.x)
                .ok_or(FixFault::Collapsed { atoms: tri.atoms, area: triangle_area(&tri.x[0], &tri.x[1], &tri.x[2]) })?;
            for (fk, g) in fe.iter_mut().zip(grad) {
                *fk -= g * s_area;
            }
        }
        let e_vertex = if per_atom.wanted() {
            let (cell_energy, cell_area) = (*energy.get(c).ok_or_else(unknown)?, totals.get(c).ok_or_else(unknown)?[0]);
            vertex_energy(cell_energy, cell_area, triangle_area(&tri.x[0], &tri.x[1], &tri.x[2]))
        } else {
            0.0
        };
        for k in 0..3 {
            let i = tri.atoms[k];
            if view.newton_bond || i < view.nlocal {
                f[i] += fe[k];
                let wk = outer(&tri.x[k], &fe[k]);
                w.iter_mut().zip(wk).for_each(|(wv, v)| *wv += v);
                per_atom.add_virial(i, &wk);
                per_atom.add_energy(i, e_vertex);
            }
        }
        Ok(())
    });
    slice_mut(virial, 6).copy_from_slice(&w);
    match result {
        Ok(()) => RBC_OK,
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// Checks the stiffnesses of the fix; on failure writes why into `message`.
///
/// # Safety
/// `coeff` must be valid and `message` point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_fix_volume_check_coeff(coeff: *const VolumeCoeff, message: *mut c_char, capacity: usize) -> i32 {
    match (*coeff).validate() {
        Ok(()) => RBC_OK,
        Err(why) => {
            write_message(message, capacity, &format!("{STYLE}: {why}"));
            RBC_ERROR
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::{area, volume};

    /// An octahedron (outward triangles) as molecule 1 and a larger one as molecule 3, with the
    /// triangles as a LAMMPS angle list of type 2; the reference is each shape scaled by 0.9.
    struct Scene {
        x: Vec<Vec3>,
        xref: Vec<Vec3>,
        molecule: Vec<i32>,
        angles: Vec<[i32; 4]>,
    }

    const OCTAHEDRON: [[i32; 3]; 8] = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];

    fn scene() -> Scene {
        let unit = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, -1.0),
        ];
        let mut s = Scene { x: vec![], xref: vec![], molecule: vec![], angles: vec![] };
        for (cell, (mol, scale, centre)) in [(1, 1.0, Vec3::new(0.3, 0.1, 0.0)), (3, 1.7, Vec3::new(5.0, 0.0, 1.0))].into_iter().enumerate() {
            for (k, p) in unit.iter().enumerate() {
                let wobble = Vec3::new(0.05 * k as f64, -0.03 * (k % 3) as f64, 0.02 * (k % 2) as f64);
                s.x.push(centre + p * scale + wobble);
                s.xref.push(p * (0.9 * scale));
                s.molecule.push(mol);
            }
            let base = 6 * cell as i32;
            s.angles.extend(OCTAHEDRON.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base, 2]));
        }
        // An angle of another type, which the fix must ignore.
        s.angles.push([0, 1, 2, 1]);
        s
    }

    fn args(s: &Scene, x: &[Vec3], f: &mut [Vec3], cell_of_molecule: &[i32], ncells: i32, mask: &[i32], nlocal: usize, newton: bool) -> RbcFixVolumeArgs {
        RbcFixVolumeArgs {
            x: x.as_ptr() as *const [f64; 3],
            shift: std::ptr::null(),
            f: f.as_mut_ptr() as *mut [f64; 3],
            molecule: s.molecule.as_ptr(),
            mask: mask.as_ptr(),
            groupbit: 1,
            nlocal: nlocal as i32,
            nall: x.len() as i32,
            newton_bond: newton as i32,
            anglelist: s.angles.as_ptr(),
            nanglelist: s.angles.len() as i32,
            angle_type: 2,
            cell_of_molecule: cell_of_molecule.as_ptr(),
            nmolecule: cell_of_molecule.len() as i32,
            ncells,
        }
    }

    fn report(buf: &mut [c_char]) -> RbcReport {
        RbcReport { tag: std::ptr::null(), nall: 0, step: 0, message: buf.as_mut_ptr(), capacity: buf.len() }
    }

    /// The four calls of a step, on one rank, give the kernels' per-cell energies, forces and
    /// virial (two cells, numbered by their molecule IDs 1 and 3).
    #[test]
    fn the_four_phases_match_the_kernels() {
        let s = scene();
        let mask = vec![1; s.x.len()];
        let mut buf = [0 as c_char; 256];
        let rep = report(&mut buf);
        let mut f = vec![Vec3::zeros(); s.x.len()];

        let mut marks = vec![0; 5];
        let a = args(&s, &s.x, &mut f, &[], 0, &mask, s.x.len(), true);
        let a = RbcFixVolumeArgs { nmolecule: 5, ..a };
        assert_eq!(unsafe { rbc_fix_volume_mark_cells(&a, marks.as_mut_ptr(), &rep) }, RBC_OK);
        assert_eq!(marks, [0, 1, 0, 1, 0]);
        let cell_of_molecule = [-1, 0, -1, 1, -1];

        let mut reference = [0.0; 4];
        let a = args(&s, &s.xref, &mut f, &cell_of_molecule, 2, &mask, s.x.len(), true);
        assert_eq!(unsafe { rbc_fix_volume_sums(&a, reference.as_mut_ptr(), &rep) }, RBC_OK);
        let mut totals = [0.0; 4];
        let a = args(&s, &s.x, &mut f, &cell_of_molecule, 2, &mask, s.x.len(), true);
        assert_eq!(unsafe { rbc_fix_volume_sums(&a, totals.as_mut_ptr(), &rep) }, RBC_OK);
        let coeff = VolumeCoeff { ka: 30.0, kv: 70.0, vratio: 1.0 };
        let (mut energy, mut slope) = ([0.0; 4], [0.0; 4]);
        let rc = unsafe {
            rbc_fix_volume_cells(&coeff, 2, totals.as_ptr(), reference.as_ptr(), [1, 3].as_ptr(), energy.as_mut_ptr(), slope.as_mut_ptr(), buf.as_mut_ptr(), buf.len())
        };
        assert_eq!(rc, RBC_OK);
        let mut virial = [0.0; 6];
        let (mut eatom, mut vatom) = (vec![0.0; s.x.len()], vec![[0.0; 6]; s.x.len()]);
        let a = args(&s, &s.x, &mut f, &cell_of_molecule, 2, &mask, s.x.len(), true);
        let rc = unsafe {
            rbc_fix_volume_forces(&a, totals.as_ptr(), energy.as_ptr(), slope.as_ptr(), eatom.as_mut_ptr(), vatom.as_mut_ptr(), virial.as_mut_ptr(), &rep)
        };
        assert_eq!(rc, RBC_OK);

        // The kernels on the same triangles.
        let tris: Vec<[u32; 3]> = s.angles[..16].iter().map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect();
        let cell: Vec<u32> = (0..16).map(|t| (t / 8) as u32).collect();
        let (mut a_tot, mut a0, mut v_tot, mut v0) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        area::totals(&tris, &cell, &s.x, &mut a_tot).unwrap();
        area::totals(&tris, &cell, &s.xref, &mut a0).unwrap();
        volume::totals(&tris, &cell, &s.x, &mut v_tot).unwrap();
        volume::totals(&tris, &cell, &s.xref, &mut v0).unwrap();
        let mut f_native = vec![Vec3::zeros(); s.x.len()];
        let (mut ea, mut ev) = ([0.0; 2], [0.0; 2]);
        let ta = area::accumulate_global(&area::GlobalArea::new(30.0).unwrap(), &tris, &cell, &a_tot, &a0, &s.x, &mut f_native, &mut ea).unwrap();
        let tv = volume::accumulate(&volume::Volume::new(70.0).unwrap(), &tris, &cell, &v_tot, &v0, &s.x, &mut f_native, &mut ev).unwrap();
        for c in 0..2 {
            assert_eq!([reference[2 * c], reference[2 * c + 1]], [a0[c], v0[c]]);
            assert!((energy[2 * c] - ea[c]).abs() <= 1e-14 * ea[c] && (energy[2 * c + 1] - ev[c]).abs() <= 1e-14 * ev[c]);
        }
        for (p, q) in f.iter().zip(&f_native) {
            assert!((p - q).norm() <= 1e-13 * q.norm(), "{p} vs {q}");
        }
        let scale = ta.virial[0].abs().max(tv.virial[0].abs());
        for k in 0..6 {
            let w = ta.virial[k] + tv.virial[k];
            assert!((virial[k] - w).abs() <= 1e-12 * scale, "virial[{k}] {} vs {w}", virial[k]);
        }

        // Per atom: one frame here, so each atom's rows are x_i ⊗ F_i of the kernels' total force
        // on it, and its energy a third of the area share of each of its triangles.
        let mut e_expected = vec![0.0; s.x.len()];
        for (tri, &c) in tris.iter().zip(&cell) {
            let [p, q, r] = tri.map(|i| s.x[i as usize]);
            let share = (ea[c as usize] + ev[c as usize]) * triangle_area(&p, &q, &r) / a_tot[c as usize];
            tri.iter().for_each(|&i| e_expected[i as usize] += share / 3.0);
        }
        for i in 0..s.x.len() {
            let want = outer(&s.x[i], &f_native[i]);
            for k in 0..6 {
                assert!((vatom[i][k] - want[k]).abs() <= 1e-12 * scale, "atom {i} virial[{k}] {} vs {}", vatom[i][k], want[k]);
            }
            assert!((eatom[i] - e_expected[i]).abs() <= 1e-14 * e_expected[i], "atom {i} energy {} vs {}", eatom[i], e_expected[i]);
        }
        let e_sum: f64 = eatom.iter().sum();
        let e_cells: f64 = ea.iter().chain(&ev).sum();
        assert!((e_sum - e_cells).abs() <= 1e-13 * e_cells, "Σ eatom {e_sum} vs {e_cells}");
    }

    /// One "rank" of `s` with newton_bond off: its owned atoms first, then the others as ghosts,
    /// and only the triangles that touch an owned atom (as LAMMPS lists them). Returns the scene
    /// and each original atom's index in it.
    fn rank_view(s: &Scene, owned: std::ops::Range<usize>) -> (Scene, Vec<usize>) {
        let order: Vec<usize> = owned.clone().chain((0..s.x.len()).filter(|i| !owned.contains(i))).collect();
        let mut index = vec![0; s.x.len()];
        for (new, &old) in order.iter().enumerate() {
            index[old] = new;
        }
        let angles = s
            .angles
            .iter()
            .filter(|t| t[..3].iter().any(|&i| owned.contains(&(i as usize))))
            .map(|t| [index[t[0] as usize] as i32, index[t[1] as usize] as i32, index[t[2] as usize] as i32, t[3]])
            .collect();
        let pick = |v: &[Vec3]| order.iter().map(|&i| v[i]).collect();
        (Scene { x: pick(&s.x), xref: pick(&s.xref), molecule: order.iter().map(|&i| s.molecule[i]).collect(), angles }, index)
    }

    /// With newton_bond off a rank sees every triangle touching its atoms but sums only those
    /// whose atom i2 it owns, and gives forces only to its own atoms: two "ranks" splitting the
    /// atoms add up to one.
    #[test]
    fn newton_off_splits_exactly() {
        let s = scene();
        let n = s.x.len();
        let mask = vec![1; n];
        let cell_of_molecule = [-1, 0, -1, 1];
        let mut buf = [0 as c_char; 256];
        let rep = report(&mut buf);
        let (slope, energy) = ([0.3, -1.1, 2.0, 0.7], [0.5, 0.25, 1.5, 2.0]);
        let mut whole = [0.0; 4];
        let mut w_whole = [0.0; 6];
        let mut f_whole = vec![Vec3::zeros(); n];
        let (mut e_whole, mut v_whole) = (vec![0.0; n], vec![[0.0; 6]; n]);
        unsafe {
            rbc_fix_volume_sums(&args(&s, &s.x, &mut f_whole, &cell_of_molecule, 2, &mask, n, true), whole.as_mut_ptr(), &rep);
            let a = args(&s, &s.x, &mut f_whole, &cell_of_molecule, 2, &mask, n, true);
            rbc_fix_volume_forces(&a, whole.as_ptr(), energy.as_ptr(), slope.as_ptr(), e_whole.as_mut_ptr(), v_whole.as_mut_ptr(), w_whole.as_mut_ptr(), &rep);
        }

        let (mut sums, mut w) = ([0.0; 4], [0.0; 6]);
        let mut f = vec![Vec3::zeros(); n];
        let (mut e, mut v) = (vec![0.0; n], vec![[0.0; 6]; n]);
        for owned in [0..7, 7..n] {
            let nlocal = owned.len();
            let (r, index) = rank_view(&s, owned.clone());
            let (mut part, mut w_part) = ([0.0; 4], [0.0; 6]);
            let mut f_part = vec![Vec3::zeros(); n];
            let (mut e_part, mut v_part) = (vec![0.0; n], vec![[0.0; 6]; n]);
            unsafe {
                assert_eq!(rbc_fix_volume_sums(&args(&r, &r.x, &mut f_part, &cell_of_molecule, 2, &mask, nlocal, false), part.as_mut_ptr(), &rep), RBC_OK);
                let a = args(&r, &r.x, &mut f_part, &cell_of_molecule, 2, &mask, nlocal, false);
                let rc = rbc_fix_volume_forces(&a, whole.as_ptr(), energy.as_ptr(), slope.as_ptr(), e_part.as_mut_ptr(), v_part.as_mut_ptr(), w_part.as_mut_ptr(), &rep);
                assert_eq!(rc, RBC_OK);
            }
            assert!(f_part[nlocal..].iter().all(|p| *p == Vec3::zeros()), "ghosts get no force");
            assert!(e_part[nlocal..].iter().all(|&x| x == 0.0) && v_part[nlocal..].iter().all(|x| *x == [0.0; 6]), "ghosts get no per-atom share");
            for i in owned {
                f[i] = f_part[index[i]];
                (e[i], v[i]) = (e_part[index[i]], v_part[index[i]]);
            }
            sums.iter_mut().zip(part).for_each(|(a, b)| *a += b);
            w.iter_mut().zip(w_part).for_each(|(a, b)| *a += b);
        }
        for k in 0..4 {
            assert!((sums[k] - whole[k]).abs() <= 1e-14 * whole[k].abs(), "sum {k}: {} vs {}", sums[k], whole[k]);
        }
        for i in 0..n {
            assert!((f[i] - f_whole[i]).norm() <= 1e-14 * f_whole[i].norm(), "atom {i}: {} vs {}", f[i], f_whole[i]);
        }
        for k in 0..6 {
            assert!((w[k] - w_whole[k]).abs() <= 1e-13 * w_whole[0].abs(), "virial {k}");
        }
        for i in 0..n {
            assert!((e[i] - e_whole[i]).abs() <= 1e-14 * e_whole[i], "atom {i}: energy {} vs {}", e[i], e_whole[i]);
            for k in 0..6 {
                assert!((v[i][k] - v_whole[i][k]).abs() <= 1e-13 * w_whole[0].abs(), "atom {i}: virial {k}");
            }
        }
    }

    #[test]
    fn bad_cells_and_triangles_are_errors() {
        let coeff = VolumeCoeff { ka: 1.0, kv: 1.0, vratio: 1.0 };
        let (mut e, mut s) = ([[0.0; 2]; 1], [[0.0; 2]; 1]);
        let err = cells(&coeff, &[[1.0, -0.5]], &[[1.0, 1.0]], &[4], &mut e, &mut s).unwrap_err();
        assert!(err.contains("molecule 4") && err.contains("turned inside out"), "{err}");
        let err = cells(&coeff, &[[1.0, 1.0]], &[[1.0, -1.0]], &[4], &mut e, &mut s).unwrap_err();
        assert!(err.contains("reference positions") && err.contains("counter-clockwise"), "{err}");
        assert!(cells(&VolumeCoeff { ka: -1.0, kv: 0.0, vratio: 1.0 }, &[], &[], &[], &mut [], &mut []).is_err());

        let mut sc = scene();
        sc.molecule[2] = 3;
        let mask = vec![1; sc.x.len()];
        let mut buf = [0 as c_char; 256];
        let tags: Vec<i32> = (1..=sc.x.len() as i32).collect();
        let rep = RbcReport { tag: tags.as_ptr(), nall: tags.len() as i32, step: 5, message: buf.as_mut_ptr(), capacity: buf.len() };
        let mut f = vec![Vec3::zeros(); sc.x.len()];
        let mut sums = [0.0; 4];
        let rc = unsafe { rbc_fix_volume_sums(&args(&sc, &sc.x, &mut f, &[-1, 0, -1, 1], 2, &mask, sc.x.len(), true), sums.as_mut_ptr(), &rep) };
        assert_eq!(rc, RBC_ERROR);
        let msg = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_string_lossy().into_owned();
        assert!(msg.contains("atoms 1 3 5") && msg.contains("joins molecules [1, 3, 1]"), "{msg}");
    }

    /// `vratio` moves the volume term's minimum to `vratio V0` and leaves the area term alone:
    /// `U = kv (V - R V0)² / (2 R V0)`, `dU/dV = kv (V - R V0) / (R V0)` from the formula.
    #[test]
    fn vratio_scales_the_target_volume() {
        let (a, a0, v, v0, r) = (11.0, 10.0, 5.5, 5.0, 1.2);
        let coeff = VolumeCoeff { ka: 3.0, kv: 7.0, vratio: r };
        let (mut e, mut s) = ([[0.0; 2]; 1], [[0.0; 2]; 1]);
        cells(&coeff, &[[a, v]], &[[a0, v0]], &[1], &mut e, &mut s).unwrap();
        let target = r * v0;
        assert!((e[0][1] - 7.0 * (v - target).powi(2) / (2.0 * target)).abs() <= 1e-15);
        assert!((s[0][1] - 7.0 * (v - target) / target).abs() <= 1e-15);
        assert!((e[0][0] - 3.0 * (a - a0).powi(2) / (2.0 * a0)).abs() <= 1e-15, "the area term keeps A0");
        // At V = R V0 the volume term vanishes with its force.
        cells(&coeff, &[[a, target]], &[[a0, v0]], &[1], &mut e, &mut s).unwrap();
        assert_eq!((e[0][1], s[0][1]), (0.0, 0.0));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = VolumeCoeff { vratio: bad, ..coeff }.validate().unwrap_err();
            assert!(err.contains("vratio"), "{err}");
        }
    }
}
