//! `dihedral_style rbc/bending`: bilayer bending `kb [1 - cos(θ - θ0)]` ([`crate::kernels::bending`])
//! over LAMMPS's dihedral list, and its C ABI for `lammps-plugin/dihedral_rbc_bending.cpp`.
//!
//! A LAMMPS dihedral `(i1, i2, i3, i4)` is the kernel's `[a, b, c, d]`: shared edge `i2-i3`,
//! faces `(i1, i2, i3)` and `(i4, i3, i2)`, both outward. LAMMPS's dihedral angle of the same
//! atoms is `φ = θ + π`, so `θ0` here is `dihedral_style fourier`'s shift (docs/kernels/bending.md).

use super::abi::{slice, slice_mut, typed_row, vec3s, vec3s_mut, write_message, Masked, PerElement, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::{triangle_area, Vec3};
use crate::kernels::bonded::{drive, Bonded};
use crate::kernels::bending::{hinge, Bending, HingeFault};
use std::ffi::c_char;

const STYLE: &str = "Dihedral style rbc/bending";

/// The coefficients of one dihedral type, in `dihedral_coeff` order: `dihedral_coeff N kb theta0`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BendingCoeff {
    /// Bending coefficient kb (energy), `kb = 2 kc/√3`.
    pub kb: f64,
    /// Spontaneous angle θ0 in degrees (LAMMPS's idiom), `|θ0| <= 180`.
    pub theta0: f64,
}

impl BendingCoeff {
    /// The kernel's parameters with the fold limit `fold_limit_deg` (degrees); the error says
    /// which value is out of range, in the user's degrees.
    pub fn law(&self, fold_limit_deg: f64) -> Result<Bending, String> {
        let BendingCoeff { kb, theta0 } = *self;
        if !(kb.is_finite() && kb >= 0.0) {
            return Err(format!("kb = {kb} must be finite and >= 0"));
        }
        if !(theta0.abs() <= 180.0) {
            return Err(format!("theta0 = {theta0} must be an angle in degrees from -180 to 180"));
        }
        check_fold_limit(fold_limit_deg)?;
        Bending::new(kb, theta0.to_radians(), fold_limit_deg.to_radians()).map_err(|e| e.to_string())
    }
}

/// The fold limit (degrees) of `dihedral_style rbc/bending fold_limit X`: in (0, 180].
pub fn check_fold_limit(deg: f64) -> Result<(), String> {
    if deg > 0.0 && deg <= 180.0 {
        Ok(())
    } else {
        Err(format!("fold_limit = {deg} must be an angle in degrees in (0, 180] (180 turns the check off)"))
    }
}

/// Why a dihedral list could not be computed; indices are local atom indices.
#[derive(Debug, Clone, PartialEq)]
pub enum DihedralFault {
    /// A face `(p, q, r)` of the dihedral `atoms` has collapsed (or has a non-finite vertex).
    Collapsed { atoms: [usize; 4], face: [usize; 3], area: f64 },
    /// The face normals are `angle_deg` apart, beyond the fold limit.
    Folded { atoms: [usize; 4], angle_deg: f64, limit_deg: f64 },
    /// A coefficient the kernel refused (checked in `dihedral_coeff` already, so a bug).
    BadCoeff { dihedral_type: usize, why: String },
    /// A dihedral-list entry that points outside the atom arrays or the dihedral types (a bug).
    BadEntry { dihedral: usize, entry: [i32; 5] },
}

impl DihedralFault {
    /// The message for `error->one`, with atom ids from `atom_id` and the step.
    pub fn describe(&self, atom_id: impl Fn(usize) -> i64, step: i64) -> String {
        let ids = |atoms: &[usize]| atoms.iter().map(|&i| atom_id(i).to_string()).collect::<Vec<_>>().join(" ");
        match self {
            DihedralFault::Collapsed { atoms, face, area } if area.is_finite() => format!(
                "{STYLE}: on step {step} the face (atoms {}) of the dihedral of atoms {} has collapsed \
                 (area {area:.3e}): its normal, and so the bending angle, is undefined",
                ids(face),
                ids(atoms)
            ),
            DihedralFault::Collapsed { atoms, .. } => {
                format!("{STYLE}: on step {step} the dihedral of atoms {} has a non-finite atom position", ids(atoms))
            }
            DihedralFault::Folded { atoms, angle_deg, limit_deg } => format!(
                "{STYLE}: the membrane has folded at the dihedral of atoms {} on step {step}: the normals \
                 of its two faces are {angle_deg:.1} degrees apart, beyond the fold limit of {limit_deg} \
                 degrees (dihedral_style rbc/bending fold_limit; in a deck from rbc gen the variable \
                 fold_limit, from the scene's cell.fold_limit_deg: a valid coarse mesh may need a larger one)",
                ids(atoms)
            ),
            DihedralFault::BadCoeff { dihedral_type, why } => {
                format!("{STYLE}: dihedral type {dihedral_type}: {why}")
            }
            DihedralFault::BadEntry { dihedral, entry } => format!(
                "{STYLE}: dihedral list entry {dihedral} {entry:?} points outside the atom arrays or the \
                 dihedral types (internal error)"
            ),
        }
    }
}

/// Per-dihedral results for LAMMPS's own tallying (`Dihedral::ev_tally`): the energy and the
/// forces on atoms i1, i3 and i4 (the force on i2 is minus their sum).
pub struct PerDihedral<'a> {
    pub energy: &'a mut [f64],
    pub forces: &'a mut [[f64; 9]],
}

impl PerElement<4> for PerDihedral<'_> {
    #[inline]
    fn record(&mut self, n: usize, _: &[Vec3; 4], energy: f64, f: &[Vec3; 4]) {
        self.energy[n] = energy;
        let forces = &mut self.forces[n];
        for (k, fk) in [f[0], f[2], f[3]].iter().enumerate() {
            forces[3 * k..3 * k + 3].copy_from_slice(fk.as_slice());
        }
    }
}

/// LAMMPS's dihedral list as hinges, with each type's law or why its coefficients are invalid.
struct Hinges<'a> {
    laws: &'a [Result<Bending, String>],
}

impl Bonded<4> for Hinges<'_> {
    type Row = [i32; 5];
    type Fault = DihedralFault;

    #[inline]
    fn vertices(&self, n: usize, entry: &[i32; 5], nall: usize) -> Result<[usize; 4], DihedralFault> {
        typed_row(entry, nall, self.laws.len()).ok_or(DihedralFault::BadEntry { dihedral: n, entry: *entry })
    }

    #[inline]
    fn eval(&self, _: usize, entry: &[i32; 5], atoms: &[usize; 4], x: &[Vec3; 4]) -> Result<(f64, [Vec3; 4]), DihedralFault> {
        let t = entry[4] as usize;
        let law = self.laws[t].as_ref().map_err(|why| DihedralFault::BadCoeff { dihedral_type: t, why: why.clone() })?;
        hinge(law, x).map_err(|fault| fault_of(fault, atoms, x, law))
    }
}

/// Adds the bending forces of LAMMPS's dihedral list `dihedrals` (`[i1, i2, i3, i4, type]`, local
/// indices into `x` and `f`, owned then ghost atoms). `laws[type]` are the parameters (entry 0
/// unused), or why a type's coefficients are invalid: that is an error only for a type that has
/// dihedrals here (under dihedral_style hybrid the other types belong to other styles and are
/// unset). With `newton_bond` off only owned atoms (`< nlocal`) get forces, since every rank
/// that owns one of the four atoms computes the dihedral.
pub fn compute(
    dihedrals: &[[i32; 5]],
    laws: &[Result<Bending, String>],
    x: &[Vec3],
    f: &mut [Vec3],
    nlocal: usize,
    newton_bond: bool,
    per: Option<PerDihedral>,
) -> Result<(), DihedralFault> {
    drive(&Hinges { laws }, dihedrals, x, &mut Masked { f, nlocal, newton_bond, per })
}

fn fault_of(fault: HingeFault, atoms: &[usize; 4], x: &[Vec3; 4], law: &Bending) -> DihedralFault {
    let [a, b, c, d] = *atoms;
    match fault {
        HingeFault::CollapsedFace(k) => {
            let (face, area) = if k == 0 {
                ([a, b, c], triangle_area(&x[0], &x[1], &x[2]))
            } else {
                ([d, c, b], triangle_area(&x[3], &x[2], &x[1]))
            };
            DihedralFault::Collapsed { atoms: *atoms, face, area }
        }
        HingeFault::Folded { angle } => DihedralFault::Folded {
            atoms: *atoms,
            angle_deg: angle.to_degrees(),
            // Back in the user's degrees, without the round-off of the radian round trip.
            limit_deg: (law.fold_limit().to_degrees() * 1e9).round() / 1e9,
        },
    }
}

/// The arrays of one compute, as LAMMPS holds them.
#[repr(C)]
pub struct RbcDihedralBendingArgs {
    /// Positions of owned then ghost atoms, `nall` rows.
    pub x: *const [f64; 3],
    /// Forces, `nall` rows, accumulated into.
    pub f: *mut [f64; 3],
    pub nlocal: i32,
    pub nall: i32,
    pub newton_bond: i32,
    /// `neighbor->dihedrallist`: `ndihedrallist` rows of `[i1, i2, i3, i4, type]`.
    pub dihedrallist: *const [i32; 5],
    pub ndihedrallist: i32,
    /// Coefficients indexed by dihedral type, `ntypes + 1` entries (entry 0 unused).
    pub coeff: *const BendingCoeff,
    pub ntypes: i32,
    /// The style's fold limit in degrees.
    pub fold_limit: f64,
    /// Per-dihedral energy (`ndihedrallist`) and forces on i1, i3, i4 (`ndihedrallist` rows of
    /// 9) for `ev_tally`, or both null.
    pub edihedral: *mut f64,
    pub fdihedral: *mut [f64; 9],
}

// Mirrors the static_assert in lammps-plugin/rbc_kernels.h.
const _: () = assert!(std::mem::size_of::<RbcDihedralBendingArgs>() == 88);

/// One compute of `dihedral_style rbc/bending`. Returns [`RBC_OK`], or [`RBC_ERROR`] with the
/// message in `report` (the forces are then incomplete).
///
/// # Safety
/// The pointers must describe LAMMPS's arrays with the sizes stated in [`RbcDihedralBendingArgs`].
#[no_mangle]
pub unsafe extern "C" fn rbc_dihedral_bending_compute(args: *const RbcDihedralBendingArgs, report: *const RbcReport) -> i32 {
    let (a, report) = (&*args, &*report);
    let n = a.ndihedrallist.max(0) as usize;
    if n == 0 {
        return RBC_OK;
    }
    let coeff = slice(a.coeff, a.ntypes.max(0) as usize + 1);
    let laws: Vec<Result<Bending, String>> = coeff.iter().map(|c| c.law(a.fold_limit)).collect();
    let nall = a.nall.max(0) as usize;
    let per = (!a.edihedral.is_null() && !a.fdihedral.is_null())
        .then(|| PerDihedral { energy: slice_mut(a.edihedral, n), forces: slice_mut(a.fdihedral, n) });
    let result = compute(
        slice(a.dihedrallist, n),
        &laws,
        vec3s(a.x, nall),
        vec3s_mut(a.f, nall),
        a.nlocal.max(0) as usize,
        a.newton_bond != 0,
        per,
    );
    match result {
        Ok(()) => RBC_OK,
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// Checks one type's coefficients with the style's fold limit (degrees); on failure writes why
/// into `message` and returns [`RBC_ERROR`].
///
/// # Safety
/// `coeff` must be valid and `message` point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_dihedral_bending_check_coeff(
    coeff: *const BendingCoeff,
    fold_limit: f64,
    message: *mut c_char,
    capacity: usize,
) -> i32 {
    match (*coeff).law(fold_limit) {
        Ok(_) => RBC_OK,
        Err(why) => {
            write_message(message, capacity, &format!("{STYLE}: {why}"));
            RBC_ERROR
        }
    }
}

/// Checks the fold limit of `dihedral_style rbc/bending fold_limit X` (degrees).
///
/// # Safety
/// `message` must point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_dihedral_bending_check_fold_limit(fold_limit: f64, message: *mut c_char, capacity: usize) -> i32 {
    match check_fold_limit(fold_limit) {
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
    use crate::kernels::bending;

    /// Two hinges sharing nothing, as a LAMMPS list: a gentle convex one and a concave one.
    fn hinges() -> (Vec<[i32; 5]>, Vec<Vec3>) {
        let x = vec![
            Vec3::new(0.0, 1.0, 0.1),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.9, -1.0, 0.2),
            Vec3::new(5.0, 1.0, -0.3),
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(6.0, 0.1, 0.0),
            Vec3::new(6.0, -1.0, -0.1),
        ];
        (vec![[0, 1, 2, 3, 1], [4, 5, 6, 7, 2]], x)
    }

    fn laws() -> Vec<Result<Bending, String>> {
        let c = [BendingCoeff { kb: 0.0, theta0: 0.0 }, BendingCoeff { kb: 2.5, theta0: 0.0 }, BendingCoeff { kb: 1.5, theta0: -12.0 }];
        c.iter().map(|c| c.law(120.0)).collect()
    }

    /// The list driver adds what the kernel's array driver adds, type by type; the per-dihedral
    /// forces for ev_tally are those of atoms i1, i3, i4.
    #[test]
    fn matches_the_kernel_array_driver() {
        let (list, x) = hinges();
        let laws = laws();
        let mut f = vec![Vec3::zeros(); x.len()];
        let (mut e, mut fd) = (vec![0.0; 2], vec![[0.0; 9]; 2]);
        compute(&list, &laws, &x, &mut f, x.len(), true, Some(PerDihedral { energy: &mut e, forces: &mut fd })).unwrap();
        let mut f_native = vec![Vec3::zeros(); x.len()];
        let mut energy = 0.0;
        for (n, d) in list.iter().enumerate() {
            let quad = [d[0] as u32, d[1] as u32, d[2] as u32, d[3] as u32];
            let law = laws[d[4] as usize].as_ref().unwrap();
            energy += bending::accumulate(law, &[quad], &[[0, 1]], &x, &mut f_native).unwrap().energy;
            let (en, fe) = hinge(law, &quad.map(|i| x[i as usize])).unwrap();
            assert_eq!(e[n], en);
            assert_eq!(fd[n][..3], fe[0].as_slice()[..]);
            assert_eq!(fd[n][6..], fe[3].as_slice()[..]);
        }
        assert_eq!(f, f_native);
        assert!((e.iter().sum::<f64>() - energy).abs() <= 1e-15 * energy.abs());
    }

    #[test]
    fn newton_off_leaves_ghosts_alone() {
        let (list, x) = hinges();
        let nlocal = 5;
        let mut f = vec![Vec3::zeros(); x.len()];
        compute(&list, &laws(), &x, &mut f, nlocal, false, None).unwrap();
        assert!(f[nlocal..].iter().all(|v| *v == Vec3::zeros()));
        assert!(f[..nlocal].iter().all(|v| *v != Vec3::zeros()));
    }

    /// A hinge closed to a 10° wedge (normals 170° apart) is a fold naming its four atoms.
    #[test]
    fn a_fold_names_the_four_atoms_and_the_step() {
        let a = 5f64.to_radians();
        let x = vec![
            Vec3::new(0.5, a.cos(), a.sin()),
            Vec3::zeros(),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.5, a.cos(), -a.sin()),
        ];
        let mut f = vec![Vec3::zeros(); 4];
        let fault = compute(&[[0, 1, 2, 3, 1]], &laws(), &x, &mut f, 4, true, None).unwrap_err();
        let msg = fault.describe(|i| [11, 12, 13, 14][i], 77);
        assert!(msg.contains("atoms 11 12 13 14") && msg.contains("step 77") && msg.contains("folded"), "{msg}");
        assert!(msg.contains("170.0 degrees"), "{msg}");
    }

    #[test]
    fn a_collapsed_face_is_an_error() {
        let x = vec![Vec3::new(2.0, 0.0, 0.0), Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.5, -1.0, 0.0)];
        let mut f = vec![Vec3::zeros(); 4];
        let fault = compute(&[[0, 1, 2, 3, 1]], &laws(), &x, &mut f, 4, true, None).unwrap_err();
        let msg = fault.describe(|i| i as i64 + 1, 3);
        assert!(msg.contains("face (atoms 1 2 3)") && msg.contains("collapsed"), "{msg}");
        let bad = compute(&[[0, 1, 2, 9, 1]], &laws(), &x, &mut f, 4, true, None).unwrap_err();
        assert!(matches!(bad, DihedralFault::BadEntry { .. }));
    }

    #[test]
    fn coefficients_are_checked() {
        assert!(BendingCoeff { kb: 1.0, theta0: 180.0 }.law(120.0).is_ok());
        for (c, fold) in [
            (BendingCoeff { kb: -1.0, theta0: 0.0 }, 120.0),
            (BendingCoeff { kb: f64::INFINITY, theta0: 0.0 }, 120.0),
            (BendingCoeff { kb: 1.0, theta0: 181.0 }, 120.0),
            (BendingCoeff { kb: 1.0, theta0: f64::NAN }, 120.0),
            (BendingCoeff { kb: 1.0, theta0: 0.0 }, 0.0),
            (BendingCoeff { kb: 1.0, theta0: 0.0 }, 190.0),
        ] {
            assert!(c.law(fold).is_err(), "{c:?} fold {fold}");
        }
    }
}
