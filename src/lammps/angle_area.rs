//! `angle_style rbc/area`: one LAMMPS "angle" per triangle `(i1, i2, i3)` (outward order) with
//! the local area term `kl (A - A0)² / (2 A0)` of the bilayer ([`crate::kernels::area`], S9) and
//! the `C/A` repulsion of the prestressed cytoskeleton ([`crate::kernels::repulsion`], S7), and
//! its C ABI for `lammps-plugin/angle_rbc_area.cpp`.
//!
//! Each triangle's rest area `A0` is the area of its reference triangle, from the per-atom
//! reference positions `rbc_xref` of its three atoms (as `l0` for `bond_style rbc/wlcpow`).
//! A type uses either term or both: bilayer triangles `kl > 0, C = 0`, cytoskeleton triangles of
//! the prestressed variant `kl = 0` with `C > 0`, either one C for the whole type
//! (`angle_coeff N kl C`) or, as the model has it, one per triangle from its reference shape and
//! the prestress (`angle_coeff N kl prestress f T`, [`triangle_repulsion_constant`], the function
//! the native engine's `SpringNetwork::repulsion_constant` uses).

use super::abi::{slice, slice_mut, typed_row, vec3s, vec3s_mut, write_message, Masked, PerElement, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::{triangle_area, Vec3};
use crate::kernels::bonded::{drive, Bonded};
use crate::kernels::area::{local_triangle, LocalArea};
use crate::kernels::repulsion;
use crate::model::params::triangle_repulsion_constant;
use std::ffi::c_char;

const STYLE: &str = "Angle style rbc/area";

/// The coefficients of one angle type, in `angle_coeff` order: `angle_coeff N kl C` or
/// `angle_coeff N kl prestress f T`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaCoeff {
    /// Local area stiffness kl (energy / area), `>= 0`.
    pub kl: f64,
    /// Repulsion coefficient C of `C/A` (energy × area), `>= 0`, the same for every triangle of
    /// the type; 0 in the prestress form.
    pub c: f64,
    /// 1 in the prestress form (C per triangle from `f` and `tension`), 0 in the `kl C` form;
    /// a double so that all coefficients travel as one array of doubles (restart files, MPI).
    pub prestress: f64,
    /// Prestress form: the tension f of every WLC spring at its stress-free length (force), > 0.
    pub f: f64,
    /// Prestress form: the mean isotropic tension T̄ of each triangle at its reference shape
    /// (force / distance; negative is compressive).
    pub tension: f64,
}

// Mirrors the static_assert in lammps-plugin/rbc_kernels.h.
const _: () = assert!(std::mem::size_of::<AreaCoeff>() == 40);

impl AreaCoeff {
    /// The `angle_coeff N kl C` form.
    pub fn uniform(kl: f64, c: f64) -> AreaCoeff {
        AreaCoeff { kl, c, prestress: 0.0, f: 0.0, tension: 0.0 }
    }

    /// The `angle_coeff N kl prestress f T` form.
    pub fn prestressed(kl: f64, f: f64, tension: f64) -> AreaCoeff {
        AreaCoeff { kl, c: 0.0, prestress: 1.0, f, tension }
    }

    fn is_prestressed(&self) -> bool {
        self.prestress == 1.0
    }

    /// Checks the coefficients a user gave with `angle_coeff` (or a data or restart file).
    pub fn validate(&self) -> Result<LocalArea, String> {
        let AreaCoeff { c, prestress, f, tension, .. } = *self;
        if prestress == 1.0 {
            if !(f.is_finite() && f > 0.0) {
                return Err(format!("prestress form: the springs' rest tension f = {f} must be a positive force"));
            }
            if !tension.is_finite() {
                return Err(format!("prestress form: the prestress T = {tension} must be finite"));
            }
            if c != 0.0 {
                return Err(format!("prestress form with C = {c}: C comes from f and T (internal error)"));
            }
        } else if prestress == 0.0 {
            if !(c.is_finite() && c >= 0.0) {
                return Err(format!("C = {c} must be finite and >= 0"));
            }
            if f != 0.0 || tension != 0.0 {
                return Err(format!("f = {f} and T = {tension} belong to the prestress form (internal error)"));
            }
        } else {
            return Err(format!("form flag {prestress} is neither 0 (kl C) nor 1 (kl prestress f T) (internal error)"));
        }
        LocalArea::new(self.kl).map_err(|e| e.to_string())
    }

    /// C of the `C/A` term of one triangle with reference triangle `xref`: the type's C, or in
    /// the prestress form `C = A0 (f P0/4 - T A0)` with `P0`, `A0` the reference perimeter and
    /// area (`0 + |X1-X0| + |X2-X1| + |X0-X2|`, the order in which the native engine adds the
    /// edges' l0).
    pub fn repulsion_constant(&self, xref: &[Vec3; 3], atoms: &[usize; 3]) -> Result<f64, AngleFault> {
        if !self.is_prestressed() {
            return Ok(self.c);
        }
        let area0 = triangle_area(&xref[0], &xref[1], &xref[2]);
        if !(area0.is_finite() && area0 > 0.0) {
            return Err(AngleFault::BadReference { atoms: *atoms, area0 });
        }
        let perimeter0 = (0..3).fold(0.0, |sum, k| sum + (xref[(k + 1) % 3] - xref[k]).norm());
        triangle_repulsion_constant(self.f, self.tension, perimeter0, area0)
            .map_err(|e| AngleFault::RepulsionNotPositive { atoms: *atoms, why: e.to_string() })
    }
}

/// Why an angle list could not be computed; indices are local atom indices.
#[derive(Debug, Clone, PartialEq)]
pub enum AngleFault {
    /// The triangle has collapsed (or has a non-finite vertex).
    Collapsed { atoms: [usize; 3], area: f64, area0: f64 },
    /// The reference positions give the triangle no usable rest area.
    BadReference { atoms: [usize; 3], area0: f64 },
    /// A coefficient the kernel refused (checked in `angle_coeff` already, so a bug).
    BadCoeff { angle_type: usize, why: String },
    /// The prestress form gives the triangle no positive C: its reference shape and the
    /// prestress would make C/A attractive.
    RepulsionNotPositive { atoms: [usize; 3], why: String },
    /// An angle-list entry that points outside the atom arrays or the angle types (a bug).
    BadEntry { angle: usize, entry: [i32; 4] },
}

impl AngleFault {
    /// The message for `error->one`, with atom ids from `atom_id` and the step.
    pub fn describe(&self, atom_id: impl Fn(usize) -> i64, step: i64) -> String {
        let ids = |atoms: &[usize; 3]| atoms.map(|i| atom_id(i).to_string()).join(" ");
        match self {
            AngleFault::Collapsed { atoms, area, area0 } if area.is_finite() => format!(
                "{STYLE}: on step {step} the triangle of atoms {} has collapsed (area {area:.3e}, \
                 reference area {area0:.3e})",
                ids(atoms)
            ),
            AngleFault::Collapsed { atoms, .. } => {
                format!("{STYLE}: on step {step} the triangle of atoms {} has a non-finite atom position", ids(atoms))
            }
            AngleFault::BadReference { atoms, area0 } => format!(
                "{STYLE}: the reference positions (per-atom array rbc_xref) of atoms {} give their \
                 triangle a rest area of {area0}; set rbc_xref to the stress-free shape \
                 (fix property/atom d2_rbc_xref 3 ghost yes, read from the data file)",
                ids(atoms)
            ),
            AngleFault::BadCoeff { angle_type, why } => format!("{STYLE}: angle type {angle_type}: {why}"),
            AngleFault::RepulsionNotPositive { atoms, why } => format!(
                "{STYLE}: on step {step} the triangle of atoms {} gets no positive C from its \
                 reference shape (angle_coeff ... prestress f T): {why}; lower the prestress T",
                ids(atoms)
            ),
            AngleFault::BadEntry { angle, entry } => format!(
                "{STYLE}: angle list entry {angle} {entry:?} points outside the atom arrays or the \
                 angle types (internal error)"
            ),
        }
    }
}

/// Energy and forces of one triangle `x` with reference triangle `xref` under `coeff`
/// (`law` is `coeff.validate()`), from the kernels' element functions.
#[inline]
pub fn triangle(coeff: &AreaCoeff, law: &LocalArea, x: &[Vec3; 3], xref: &[Vec3; 3], atoms: &[usize; 3]) -> Result<(f64, [Vec3; 3]), AngleFault> {
    let mut energy = 0.0;
    let mut forces = [Vec3::zeros(); 3];
    let collapsed = |area0: f64| AngleFault::Collapsed { atoms: *atoms, area: triangle_area(&x[0], &x[1], &x[2]), area0 };
    if coeff.kl > 0.0 {
        let area0 = triangle_area(&xref[0], &xref[1], &xref[2]);
        if !(area0.is_finite() && area0 > 0.0) {
            return Err(AngleFault::BadReference { atoms: *atoms, area0 });
        }
        let (e, fe) = local_triangle(law, area0, x).ok_or_else(|| collapsed(area0))?;
        energy += e;
        forces = fe;
    }
    let c = coeff.repulsion_constant(xref, atoms)?;
    if c > 0.0 {
        let (e, fe) = repulsion::triangle(c, x).ok_or_else(|| collapsed(triangle_area(&xref[0], &xref[1], &xref[2])))?;
        energy += e;
        for (f, g) in forces.iter_mut().zip(fe) {
            *f += g;
        }
    }
    Ok((energy, forces))
}

/// Per-angle results for LAMMPS's own tallying (`Angle::ev_tally`): the energy and the forces on
/// atoms i1 and i3 (the force on i2 is minus their sum).
pub struct PerAngle<'a> {
    pub energy: &'a mut [f64],
    pub forces: &'a mut [[f64; 6]],
}

impl PerElement<3> for PerAngle<'_> {
    #[inline]
    fn record(&mut self, n: usize, _: &[Vec3; 3], energy: f64, f: &[Vec3; 3]) {
        self.energy[n] = energy;
        self.forces[n][..3].copy_from_slice(f[0].as_slice());
        self.forces[n][3..].copy_from_slice(f[2].as_slice());
    }
}

/// LAMMPS's angle list as triangles: each type's coefficients and checked law, the reference
/// positions for each triangle's A0 (and C in the prestress form).
struct Triangles<'a> {
    coeff: &'a [AreaCoeff],
    laws: &'a [Result<LocalArea, String>],
    xref: &'a [Vec3],
}

impl Bonded<3> for Triangles<'_> {
    type Row = [i32; 4];
    type Fault = AngleFault;

    #[inline]
    fn vertices(&self, n: usize, entry: &[i32; 4], nall: usize) -> Result<[usize; 3], AngleFault> {
        typed_row(entry, nall.min(self.xref.len()), self.coeff.len()).ok_or(AngleFault::BadEntry { angle: n, entry: *entry })
    }

    #[inline]
    fn eval(&self, _: usize, entry: &[i32; 4], atoms: &[usize; 3], x: &[Vec3; 3]) -> Result<(f64, [Vec3; 3]), AngleFault> {
        let t = entry[3] as usize;
        let law = self.laws[t].as_ref().map_err(|why| AngleFault::BadCoeff { angle_type: t, why: why.clone() })?;
        triangle(&self.coeff[t], law, x, &atoms.map(|i| self.xref[i]), atoms)
    }
}

/// Adds the area forces of LAMMPS's angle list `angles` (`[i1, i2, i3, type]`, local indices into
/// `x`, `xref` and `f`, owned then ghost atoms). `coeff[type]` are the coefficients (entry 0
/// unused). With `newton_bond` off only owned atoms (`< nlocal`) get forces.
#[allow(clippy::too_many_arguments)]
pub fn compute(
    angles: &[[i32; 4]],
    coeff: &[AreaCoeff],
    x: &[Vec3],
    xref: &[Vec3],
    f: &mut [Vec3],
    nlocal: usize,
    newton_bond: bool,
    per: Option<PerAngle>,
) -> Result<(), AngleFault> {
    // Checked per type, but an error only counts for a type that has angles here: under
    // angle_style hybrid the other types' coefficients belong to other styles and are unset.
    let laws: Vec<Result<LocalArea, String>> = coeff.iter().map(AreaCoeff::validate).collect();
    drive(&Triangles { coeff, laws: &laws, xref }, angles, x, &mut Masked { f, nlocal, newton_bond, per })
}

/// The arrays of one compute, as LAMMPS holds them.
#[repr(C)]
pub struct RbcAngleAreaArgs {
    /// Positions of owned then ghost atoms, `nall` rows.
    pub x: *const [f64; 3],
    /// Reference (stress-free) positions, `nall` rows (`atom->darray` of `rbc_xref`).
    pub xref: *const [f64; 3],
    /// Forces, `nall` rows, accumulated into.
    pub f: *mut [f64; 3],
    pub nlocal: i32,
    pub nall: i32,
    pub newton_bond: i32,
    /// `neighbor->anglelist`: `nanglelist` rows of `[i1, i2, i3, type]`.
    pub anglelist: *const [i32; 4],
    pub nanglelist: i32,
    /// Coefficients indexed by angle type, `ntypes + 1` entries (entry 0 unused).
    pub coeff: *const AreaCoeff,
    pub ntypes: i32,
    /// Per-angle energy (`nanglelist`) and forces on i1 and i3 (`nanglelist` rows of 6) for
    /// `ev_tally`, or both null.
    pub eangle: *mut f64,
    pub fangle: *mut [f64; 6],
}

// Mirrors the static_assert in lammps-plugin/rbc_kernels.h.
const _: () = assert!(std::mem::size_of::<RbcAngleAreaArgs>() == 88);

/// One compute of `angle_style rbc/area`. Returns [`RBC_OK`], or [`RBC_ERROR`] with the message
/// in `report` (the forces are then incomplete).
///
/// # Safety
/// The pointers must describe LAMMPS's arrays with the sizes stated in [`RbcAngleAreaArgs`].
#[no_mangle]
pub unsafe extern "C" fn rbc_angle_area_compute(args: *const RbcAngleAreaArgs, report: *const RbcReport) -> i32 {
    let (a, report) = (&*args, &*report);
    let n = a.nanglelist.max(0) as usize;
    if n == 0 {
        return RBC_OK;
    }
    let nall = a.nall.max(0) as usize;
    let per = (!a.eangle.is_null() && !a.fangle.is_null())
        .then(|| PerAngle { energy: slice_mut(a.eangle, n), forces: slice_mut(a.fangle, n) });
    let result = compute(
        slice(a.anglelist, n),
        slice(a.coeff, a.ntypes.max(0) as usize + 1),
        vec3s(a.x, nall),
        vec3s(a.xref, nall),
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

/// `Angle::single`: the energy of one triangle `x` (three rows, already minimum-imaged) with
/// reference triangle `xref` (three rows) under `coeff`. `atoms` are the local indices, for the
/// message.
///
/// # Safety
/// `coeff`, `x`, `xref` (three rows each), `atoms` (three), `energy` and `report` must be valid.
#[no_mangle]
pub unsafe extern "C" fn rbc_angle_area_single(
    coeff: *const AreaCoeff,
    x: *const [f64; 3],
    xref: *const [f64; 3],
    atoms: *const i32,
    energy: *mut f64,
    report: *const RbcReport,
) -> i32 {
    let report = &*report;
    let atoms = std::array::from_fn(|k| (*atoms.add(k)).max(0) as usize);
    let (x, xref) = (vec3s(x, 3), vec3s(xref, 3));
    let result = (*coeff)
        .validate()
        .map_err(|why| AngleFault::BadCoeff { angle_type: 0, why })
        .and_then(|law| triangle(&*coeff, &law, &[x[0], x[1], x[2]], &[xref[0], xref[1], xref[2]], &atoms));
    match result {
        Ok((e, _)) => {
            *energy = e;
            RBC_OK
        }
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// Checks one type's coefficients; on failure writes why into `message` and returns [`RBC_ERROR`].
///
/// # Safety
/// `coeff` must be valid and `message` point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_angle_area_check_coeff(coeff: *const AreaCoeff, message: *mut c_char, capacity: usize) -> i32 {
    match (*coeff).validate() {
        Ok(_) => RBC_OK,
        Err(why) => {
            write_message(message, capacity, &format!("{STYLE}: {why}"));
            RBC_ERROR
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::area;

    /// Three triangles as a LAMMPS list; the reference is the same set scaled by 0.9.
    fn triangles() -> (Vec<[i32; 4]>, Vec<Vec3>, Vec<Vec3>) {
        let x = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(0.2, 1.0, 0.1),
            Vec3::new(1.1, 1.2, -0.2),
            Vec3::new(2.0, 0.3, 0.4),
        ];
        let xref = x.iter().map(|p| p * 0.9).collect();
        (vec![[0, 1, 2, 1], [1, 3, 2, 1], [1, 4, 3, 2]], x, xref)
    }

    fn coeffs() -> [AreaCoeff; 3] {
        [AreaCoeff::uniform(0.0, 0.0), AreaCoeff::uniform(50.0, 0.0), AreaCoeff::uniform(20.0, 0.7)]
    }

    /// The list driver adds what the kernels' array drivers add: the local term with A0 from the
    /// reference triangles, and the C/A term where C > 0.
    #[test]
    fn matches_the_kernel_array_drivers() {
        let (list, x, xref) = triangles();
        let c = coeffs();
        let mut f = vec![Vec3::zeros(); x.len()];
        let (mut e, mut fa) = (vec![0.0; 3], vec![[0.0; 6]; 3]);
        compute(&list, &c, &x, &xref, &mut f, x.len(), true, Some(PerAngle { energy: &mut e, forces: &mut fa })).unwrap();

        let mut f_native = vec![Vec3::zeros(); x.len()];
        let mut energy = 0.0;
        for entry in &list {
            let tri = [entry[0] as u32, entry[1] as u32, entry[2] as u32];
            let coeff = c[entry[3] as usize];
            let [a, b, r] = tri.map(|i| xref[i as usize]);
            let area0 = 0.5 * (b - a).cross(&(r - a)).norm();
            energy += area::accumulate_local(&LocalArea::new(coeff.kl).unwrap(), &[tri], &[area0], &x, &mut f_native).unwrap().energy;
            if coeff.c > 0.0 {
                energy += repulsion::accumulate(&repulsion::Strength::Uniform(coeff.c), &[tri], &x, &mut f_native).unwrap().energy;
            }
        }
        for (a, b) in f.iter().zip(&f_native) {
            assert!((a - b).norm() <= 1e-14 * b.norm().max(1.0), "{a} vs {b}");
        }
        assert!((e.iter().sum::<f64>() - energy).abs() <= 1e-14 * energy);
        // ev_tally's two forces and the third (minus their sum) are the triangle's forces.
        let (_, fe) = triangle(&c[2], &c[2].validate().unwrap(), &[x[1], x[4], x[3]], &[xref[1], xref[4], xref[3]], &[1, 4, 3]).unwrap();
        assert_eq!(fa[2][..3], fe[0].as_slice()[..]);
        assert_eq!(fa[2][3..], fe[2].as_slice()[..]);
    }

    #[test]
    fn newton_off_leaves_ghosts_alone() {
        let (list, x, xref) = triangles();
        let mut f = vec![Vec3::zeros(); x.len()];
        compute(&list, &coeffs(), &x, &xref, &mut f, 3, false, None).unwrap();
        assert!(f[3..].iter().all(|v| *v == Vec3::zeros()));
        assert!(f[..3].iter().all(|v| *v != Vec3::zeros()));
    }

    #[test]
    fn collapsed_triangles_and_missing_references_are_errors() {
        let (_, mut x, xref) = triangles();
        x[2] = Vec3::new(0.5, 0.05, 0.0); // on the segment 0-1
        let mut f = vec![Vec3::zeros(); x.len()];
        let fault = compute(&[[0, 1, 2, 1]], &coeffs(), &x, &xref, &mut f, 5, true, None).unwrap_err();
        let msg = fault.describe(|i| 10 + i as i64, 42);
        assert!(msg.contains("atoms 10 11 12") && msg.contains("step 42") && msg.contains("collapsed"), "{msg}");

        let zeros = vec![Vec3::zeros(); 5];
        let fault = compute(&[[0, 1, 3, 1]], &coeffs(), &x, &zeros, &mut f, 5, true, None).unwrap_err();
        assert!(matches!(fault, AngleFault::BadReference { area0, .. } if area0 == 0.0));
        // C/A alone needs no reference.
        let only_c = [coeffs()[0], AreaCoeff::uniform(0.0, 1.0)];
        compute(&[[0, 1, 3, 1]], &only_c, &x, &zeros, &mut f, 5, true, None).unwrap();
    }

    #[test]
    fn coefficients_are_checked() {
        assert!(AreaCoeff::uniform(5000.0, 0.0).validate().is_ok());
        for bad in [AreaCoeff::uniform(-1.0, 0.0), AreaCoeff::uniform(1.0, -0.5), AreaCoeff::uniform(f64::NAN, 0.0), AreaCoeff::uniform(1.0, f64::INFINITY)] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    /// The prestress form gives each triangle the C of the native engine's network law, from
    /// the triangle's own reference shape; equal-shaped triangles share it, others do not.
    #[test]
    fn prestress_form_takes_c_per_triangle_from_the_network_law() {
        use crate::model::params::SpringNetwork;
        let network = SpringNetwork::prestressed(0.1, 0.5, -0.2, 1.0, 1.0 / 2.2, 2).unwrap();
        let coeff = AreaCoeff::prestressed(0.0, network.rest_wlc_tension(), -0.2);
        coeff.validate().unwrap();
        let (list, _, xref) = triangles();
        for entry in &list {
            let atoms = [entry[0], entry[1], entry[2]].map(|i| i as usize);
            let r = atoms.map(|i| xref[i]);
            let p0 = (r[1] - r[0]).norm() + (r[2] - r[1]).norm() + (r[0] - r[2]).norm();
            let want = network.repulsion_constant(p0, triangle_area(&r[0], &r[1], &r[2])).unwrap();
            assert_eq!(coeff.repulsion_constant(&r, &atoms).unwrap(), want);
        }
        let cs: Vec<f64> = list.iter().map(|e| coeff.repulsion_constant(&[0, 1, 2].map(|k| xref[e[k] as usize]), &[0; 3]).unwrap()).collect();
        assert!(cs.windows(2).all(|w| w[0] != w[1]), "{cs:?}");
    }

    #[test]
    fn prestress_form_refuses_a_non_positive_c_and_bad_coefficients() {
        let (list, x, xref) = triangles();
        // T far above the WLC tension f P/(4 A): C < 0 for every triangle.
        let coeffs = [AreaCoeff::uniform(0.0, 0.0), AreaCoeff::prestressed(0.0, 1.0, 1e6)];
        let mut f = vec![Vec3::zeros(); x.len()];
        let fault = compute(&list[..1], &coeffs, &x, &xref, &mut f, x.len(), true, None).unwrap_err();
        let msg = fault.describe(|i| 100 + i as i64, 3);
        assert!(msg.contains("atoms 100 101 102") && msg.contains("no positive C"), "{msg}");
        for bad in [
            AreaCoeff::prestressed(0.0, 0.0, -1.0),
            AreaCoeff::prestressed(0.0, -1.0, -1.0),
            AreaCoeff::prestressed(0.0, 1.0, f64::NAN),
            AreaCoeff::prestressed(-1.0, 1.0, 0.0),
            AreaCoeff { c: 1.0, ..AreaCoeff::prestressed(0.0, 1.0, 0.0) },
            AreaCoeff { prestress: 0.5, ..AreaCoeff::prestressed(0.0, 1.0, 0.0) },
            AreaCoeff { f: 1.0, ..AreaCoeff::uniform(0.0, 1.0) },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
