//! `bond_style rbc/wlcpow`: the WLC+POW cytoskeleton spring ([`crate::kernels::spring`]) over
//! LAMMPS's bond list, and its C ABI for `lammps-plugin/bond_rbc_wlcpow.cpp`.
//!
//! Each spring's stress-free length is `l0 = |X_j - X_i|`, the distance of its two atoms'
//! reference positions `X` (the per-atom custom array `rbc_xref`, see docs/lammps.md); its
//! contour length is `lm = l0 / x0` and its repulsion `kp` makes it force-free at `l0`. A type
//! may leave the repulsion out (`n = none`): WLC springs only, as in the prestressed network,
//! whose `C/A` term (`angle_style rbc/area`) takes the repulsion's place.

use super::abi::{slice, slice_mut, typed_row, vec3s, vec3s_mut, write_message, Masked, PerElement, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::Vec3;
use crate::kernels::bonded::{drive, Bonded};
use crate::kernels::spring::{spring_error, wlc_pow, SpringRest, WlcPow};
use crate::kernels::KernelError;
use std::ffi::c_char;

/// The largest repulsion exponent accepted; far beyond any use (the paper's is 2), it keeps
/// `n as i32` exact and `l^n` finite for lengths of order one.
const MAX_EXPONENT: f64 = 64.0;

/// `n` of a type without the POW term (`bond_coeff N kBT p x0 none`).
pub const NO_POW: f64 = 0.0;

/// The coefficients of one bond type, in `bond_coeff` order: `bond_coeff N kBT p x0 n`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WlcPowCoeff {
    /// Thermal energy kBT (energy).
    pub kbt: f64,
    /// Persistence length p (distance).
    pub p: f64,
    /// Stress-free length over contour length, `x0 = l0 / lm`, in (0, 1).
    pub x0: f64,
    /// Exponent n of the repulsion: an integer >= 2 (the kernel's `WlcPow::n`), or [`NO_POW`]
    /// for WLC springs only; held as a double so that all coefficients travel as one array of
    /// doubles (restart files, MPI).
    pub n: f64,
}

impl WlcPowCoeff {
    /// Whether the springs of this type carry the POW repulsion.
    pub fn has_pow(&self) -> bool {
        self.n != NO_POW
    }

    pub fn law(&self) -> WlcPow {
        // Without the POW term kp = 0 and the exponent adds exactly nothing; 2 keeps the law valid.
        let n = if self.has_pow() { self.n as i32 } else { 2 };
        WlcPow { kbt: self.kbt, p: self.p, n }
    }

    /// The spring of stress-free length `l0`: force-free there with the POW term; without it,
    /// the same contour length `lm = l0/x0` and `kp = 0` (pulling with the WLC tension at `l0`).
    pub fn rest(&self, l0: f64) -> SpringRest {
        if self.has_pow() {
            SpringRest::stress_free(&self.law(), l0, self.x0)
        } else {
            SpringRest { l_max: l0 / self.x0, kp: 0.0 }
        }
    }

    /// Checks the coefficients a user gave with `bond_coeff` (or a data or restart file).
    pub fn validate(&self) -> Result<(), String> {
        let WlcPowCoeff { kbt, p, x0, n } = *self;
        if !(kbt.is_finite() && kbt > 0.0) {
            return Err(format!("kBT = {kbt} must be a positive energy"));
        }
        if !(p.is_finite() && p > 0.0) {
            return Err(format!("persistence length p = {p} must be positive"));
        }
        if !(x0 > 0.0 && x0 < 1.0) {
            return Err(format!("x0 = l0/lm = {x0} must lie strictly between 0 and 1"));
        }
        if n != NO_POW && !(n.fract() == 0.0 && (2.0..=MAX_EXPONENT).contains(&n)) {
            return Err(format!("repulsion exponent n = {n} must be an integer from 2 to {MAX_EXPONENT}, or none"));
        }
        Ok(())
    }
}

/// Why a bond list could not be computed; indices are local atom indices and bond-list entries.
#[derive(Debug, Clone, PartialEq)]
pub enum BondFault {
    /// The kernel refused the spring's geometry (full extension, zero length, non-finite).
    Kernel(KernelError),
    /// The spring's reference positions give no usable stress-free length.
    BadReference { bond: usize, i: usize, j: usize, l0: f64 },
    /// A bond-list entry that points outside the atom arrays or the bond types (a bug).
    BadEntry { bond: usize, entry: [i32; 3] },
}

impl BondFault {
    /// The message for `error->one`, with atom ids from `atom_id` and the step.
    pub fn describe(&self, atom_id: impl Fn(usize) -> i64, step: i64) -> String {
        let style = "Bond style rbc/wlcpow";
        match self {
            BondFault::Kernel(KernelError::SpringAtFullExtension { i, j, length, max_length, x, .. }) => format!(
                "{style}: the spring between atoms {} and {} is at or beyond full extension on step \
                 {step}: length {length:.6} >= contour length lm = {max_length:.6} (l/lm = {x:.4}); \
                 the WLC force diverges there. Reduce the timestep or the load.",
                atom_id(*i),
                atom_id(*j)
            ),
            BondFault::Kernel(KernelError::SpringCollapsed { i, j, .. }) => format!(
                "{style}: the spring between atoms {} and {} has zero length on step {step}; its \
                 repulsive force diverges",
                atom_id(*i),
                atom_id(*j)
            ),
            BondFault::Kernel(KernelError::NonFinite { element, .. }) => {
                format!("{style}: bond {element} has a non-finite atom position on step {step}")
            }
            BondFault::Kernel(other) => format!("{style}: step {step}: {other}"),
            BondFault::BadReference { i, j, l0, .. } => format!(
                "{style}: the reference positions (per-atom array rbc_xref) of atoms {} and {} give \
                 their spring a stress-free length of {l0}; set rbc_xref to the stress-free shape \
                 (fix property/atom d2_rbc_xref 3 ghost yes, read from the data file)",
                atom_id(*i),
                atom_id(*j)
            ),
            BondFault::BadEntry { bond, entry } => format!(
                "{style}: bond list entry {bond} {entry:?} points outside the atom arrays or the \
                 bond types (internal error)"
            ),
        }
    }
}

/// Per-bond results for LAMMPS's own tallying (`ev_tally`): the energy, and `fbond`, the force
/// on the bond's first atom divided by `x_i1 - x_i2`.
pub struct PerBond<'a> {
    pub energy: &'a mut [f64],
    pub fbond: &'a mut [f64],
}

impl PerElement<2> for PerBond<'_> {
    #[inline]
    fn record(&mut self, b: usize, x: &[Vec3; 2], energy: f64, f: &[Vec3; 2]) {
        self.energy[b] = energy;
        // f[1] = d * fbond exactly (the force is along the spring); d = -(x_i1 - x_i2).
        let d = x[1] - x[0];
        self.fbond[b] = f[1].dot(&d) / d.norm_squared();
    }
}

/// LAMMPS's bond list as the kernel's springs: the coefficients of each type, the rest length
/// of each spring from the reference positions of its atoms.
struct Springs<'a> {
    coeff: &'a [WlcPowCoeff],
    xref: &'a [Vec3],
}

impl Bonded<2> for Springs<'_> {
    type Row = [i32; 3];
    type Fault = BondFault;

    #[inline]
    fn vertices(&self, b: usize, entry: &[i32; 3], nall: usize) -> Result<[usize; 2], BondFault> {
        typed_row(entry, nall.min(self.xref.len()), self.coeff.len()).ok_or(BondFault::BadEntry { bond: b, entry: *entry })
    }

    #[inline]
    fn eval(&self, b: usize, entry: &[i32; 3], &[i, j]: &[usize; 2], x: &[Vec3; 2]) -> Result<(f64, [Vec3; 2]), BondFault> {
        let c = &self.coeff[entry[2] as usize];
        let l0 = (self.xref[j] - self.xref[i]).norm();
        if !(l0.is_finite() && l0 > 0.0) {
            return Err(BondFault::BadReference { bond: b, i, j, l0 });
        }
        let rest = c.rest(l0);
        let d = x[1] - x[0];
        let (energy, fj) = wlc_pow(&c.law(), &rest, &d)
            .map_err(|xr| BondFault::Kernel(spring_error(b, &[i as u32, j as u32], &d, &rest, xr)))?;
        Ok((energy, [-fj, fj]))
    }
}

/// Adds the spring forces of LAMMPS's bond list `bonds` (`[i1, i2, type]`, local indices into
/// `x`, `xref` and `f`, which hold owned then ghost atoms). `coeff[type]` are the coefficients
/// (entry 0 unused). As LAMMPS does, with `newton_bond` off only owned atoms (`< nlocal`) get
/// forces, since the owner of the other atom computes the same bond.
#[allow(clippy::too_many_arguments)]
pub fn compute(
    bonds: &[[i32; 3]],
    coeff: &[WlcPowCoeff],
    x: &[Vec3],
    xref: &[Vec3],
    f: &mut [Vec3],
    nlocal: usize,
    newton_bond: bool,
    per_bond: Option<PerBond>,
) -> Result<(), BondFault> {
    drive(&Springs { coeff, xref }, bonds, x, &mut Masked { f, nlocal, newton_bond, per: per_bond })
}

/// The arrays of one compute, as LAMMPS holds them (`x[0]`, `f[0]`, `bondlist[0]`, ...).
#[repr(C)]
pub struct RbcBondWlcPowArgs {
    /// Positions of owned then ghost atoms, `nall` rows.
    pub x: *const [f64; 3],
    /// Reference (stress-free) positions, `nall` rows (`atom->darray` of `rbc_xref`).
    pub xref: *const [f64; 3],
    /// Forces, `nall` rows, accumulated into.
    pub f: *mut [f64; 3],
    pub nlocal: i32,
    pub nall: i32,
    pub newton_bond: i32,
    /// `neighbor->bondlist`: `nbondlist` rows of `[i1, i2, type]`.
    pub bondlist: *const [i32; 3],
    pub nbondlist: i32,
    /// Coefficients indexed by bond type, `ntypes + 1` entries (entry 0 unused).
    pub coeff: *const WlcPowCoeff,
    pub ntypes: i32,
    /// Per-bond energy and `fbond` (`nbondlist` each) for `ev_tally`, or both null.
    pub ebond: *mut f64,
    pub fbond: *mut f64,
}

/// One compute of `bond_style rbc/wlcpow`: adds the forces of the whole bond list and, when
/// `ebond`/`fbond` are given, fills them for `ev_tally`. Returns [`RBC_OK`], or [`RBC_ERROR`]
/// with the message in `report` (the forces are then incomplete).
///
/// # Safety
/// The pointers must describe LAMMPS's arrays with the sizes stated in [`RbcBondWlcPowArgs`].
#[no_mangle]
pub unsafe extern "C" fn rbc_bond_wlcpow_compute(args: *const RbcBondWlcPowArgs, report: *const RbcReport) -> i32 {
    let (a, report) = (&*args, &*report);
    let nbond = a.nbondlist.max(0) as usize;
    if nbond == 0 {
        return RBC_OK;
    }
    let nall = a.nall.max(0) as usize;
    let per_bond = (!a.ebond.is_null() && !a.fbond.is_null())
        .then(|| PerBond { energy: slice_mut(a.ebond, nbond), fbond: slice_mut(a.fbond, nbond) });
    let result = compute(
        slice(a.bondlist, nbond),
        slice(a.coeff, a.ntypes.max(0) as usize + 1),
        vec3s(a.x, nall),
        vec3s(a.xref, nall),
        vec3s_mut(a.f, nall),
        a.nlocal.max(0) as usize,
        a.newton_bond != 0,
        per_bond,
    );
    match result {
        Ok(()) => RBC_OK,
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// `Bond::single` of one spring of type coefficients `coeff` between local atoms `i` and `j` at
/// squared distance `rsq`: writes the energy and `fforce` (force on `i` over `x_i - x_j`).
///
/// # Safety
/// `coeff`, `xref_i`, `xref_j`, `energy`, `fforce` and `report` must be valid.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rbc_bond_wlcpow_single(
    coeff: *const WlcPowCoeff,
    xref_i: *const [f64; 3],
    xref_j: *const [f64; 3],
    rsq: f64,
    i: i32,
    j: i32,
    energy: *mut f64,
    fforce: *mut f64,
    report: *const RbcReport,
) -> i32 {
    let coeff = [*coeff, *coeff];
    let x = [Vec3::zeros(), Vec3::new(rsq.sqrt(), 0.0, 0.0)];
    let xref = [Vec3::from(*xref_i), Vec3::from(*xref_j)];
    let mut f = [Vec3::zeros(); 2];
    let (mut e, mut fb) = ([0.0], [0.0]);
    let result = compute(&[[0, 1, 1]], &coeff, &x, &xref, &mut f, 2, true, Some(PerBond { energy: &mut e, fbond: &mut fb }));
    let report = &*report;
    match result {
        Ok(()) => {
            *energy = e[0];
            *fforce = fb[0];
            RBC_OK
        }
        Err(fault) => {
            let local = [i.max(0) as usize, j.max(0) as usize];
            report.fail(&fault.describe(|k| report.atom_id(local[k]), report.step))
        }
    }
}

/// Checks one type's coefficients; on failure writes why into `message` and returns [`RBC_ERROR`].
///
/// # Safety
/// `coeff` must be valid and `message` point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_bond_wlcpow_check_coeff(coeff: *const WlcPowCoeff, message: *mut c_char, capacity: usize) -> i32 {
    match (*coeff).validate() {
        Ok(()) => RBC_OK,
        Err(why) => {
            write_message(message, capacity, &format!("Bond style rbc/wlcpow: {why}"));
            RBC_ERROR
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::spring;

    fn coeff() -> WlcPowCoeff {
        WlcPowCoeff { kbt: 0.8, p: 0.3, x0: 1.0 / 2.2, n: 2.0 }
    }

    /// A ring of 6 atoms with reference positions on a circle and current positions stretched.
    fn ring() -> (Vec<[i32; 3]>, Vec<Vec3>, Vec<Vec3>) {
        let n = 6;
        let xref: Vec<Vec3> = (0..n)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / n as f64;
                Vec3::new(a.cos(), a.sin(), 0.1 * k as f64)
            })
            .collect();
        let x = xref.iter().enumerate().map(|(k, p)| p * 1.2 + Vec3::new(0.0, 0.0, 0.03 * (k % 2) as f64)).collect();
        let bonds = (0..n).map(|k| [k, (k + 1) % n, 1]).collect();
        (bonds, x, xref)
    }

    /// With newton_bond on, the bond-list driver adds exactly what the kernel's own array
    /// driver adds for the same springs and rest lengths; ev_tally's fbond reproduces the force.
    #[test]
    fn matches_the_kernel_array_driver() {
        let (bonds, x, xref) = ring();
        let c = coeff();
        let coeffs = [c, c];
        let mut f = vec![Vec3::zeros(); x.len()];
        let (mut e, mut fb) = (vec![0.0; bonds.len()], vec![0.0; bonds.len()]);
        compute(&bonds, &coeffs, &x, &xref, &mut f, x.len(), true, Some(PerBond { energy: &mut e, fbond: &mut fb })).unwrap();

        let springs: Vec<[u32; 2]> = bonds.iter().map(|b| [b[0] as u32, b[1] as u32]).collect();
        let rest: Vec<SpringRest> = springs.iter().map(|s| c.rest((xref[s[1] as usize] - xref[s[0] as usize]).norm())).collect();
        let mut f_native = vec![Vec3::zeros(); x.len()];
        let tally = spring::accumulate(&c.law(), &springs, &rest, &x, &mut f_native).unwrap();

        for (a, b) in f.iter().zip(&f_native) {
            assert!((a - b).norm() <= 1e-14 * b.norm().max(1.0), "{a} vs {b}");
        }
        let e_sum: f64 = e.iter().sum();
        assert!((e_sum - tally.energy).abs() <= 1e-14 * tally.energy.abs());
        for (k, b) in bonds.iter().enumerate() {
            let del = x[b[0] as usize] - x[b[1] as usize];
            let (_, fj) = wlc_pow(&c.law(), &rest[k], &(-del)).unwrap();
            assert!((del * fb[k] + fj).norm() <= 1e-14 * fj.norm(), "fbond of bond {k}");
        }
    }

    /// With newton_bond off, atoms at or past nlocal (ghosts) get no force.
    #[test]
    fn newton_off_leaves_ghosts_alone() {
        let (bonds, x, xref) = ring();
        let coeffs = [coeff(), coeff()];
        let nlocal = 4;
        let mut f_on = vec![Vec3::zeros(); x.len()];
        let mut f_off = vec![Vec3::zeros(); x.len()];
        compute(&bonds, &coeffs, &x, &xref, &mut f_on, nlocal, true, None).unwrap();
        compute(&bonds, &coeffs, &x, &xref, &mut f_off, nlocal, false, None).unwrap();
        assert_eq!(&f_on[..nlocal], &f_off[..nlocal]);
        assert!(f_off[nlocal..].iter().all(|v| *v == Vec3::zeros()));
        assert!(f_on[nlocal..].iter().all(|v| *v != Vec3::zeros()));
    }

    /// A spring at its reference length is force-free, whatever its orientation in space.
    #[test]
    fn reference_shape_is_force_free() {
        let (bonds, _, xref) = ring();
        let rotated: Vec<Vec3> = xref.iter().map(|p| Vec3::new(-p.y, p.x, p.z) + Vec3::new(3.0, 0.0, 0.0)).collect();
        let mut f = vec![Vec3::zeros(); xref.len()];
        compute(&bonds, &[coeff(), coeff()], &rotated, &xref, &mut f, xref.len(), true, None).unwrap();
        assert!(f.iter().all(|v| v.norm() < 1e-12), "{f:?}");
    }

    #[test]
    fn full_extension_names_the_atoms() {
        let xref = vec![Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0)];
        let x = vec![Vec3::zeros(), Vec3::new(2.5, 0.0, 0.0)]; // lm = 2.2
        let mut f = vec![Vec3::zeros(); 2];
        let fault = compute(&[[0, 1, 1]], &[coeff(), coeff()], &x, &xref, &mut f, 2, true, None).unwrap_err();
        let msg = fault.describe(|i| [17, 42][i], 300);
        assert!(msg.contains("atoms 17 and 42") && msg.contains("step 300") && msg.contains("full extension"), "{msg}");
    }

    #[test]
    fn unset_reference_is_an_error() {
        let xref = vec![Vec3::zeros(); 2];
        let x = vec![Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0)];
        let mut f = vec![Vec3::zeros(); 2];
        let fault = compute(&[[0, 1, 1]], &[coeff(), coeff()], &x, &xref, &mut f, 2, true, None).unwrap_err();
        assert!(matches!(fault, BondFault::BadReference { l0, .. } if l0 == 0.0));
        let bad_type = compute(&[[0, 1, 2]], &[coeff(), coeff()], &x, &x, &mut f, 2, true, None).unwrap_err();
        assert!(matches!(bad_type, BondFault::BadEntry { .. }));
    }

    /// Without the POW term a spring pulls with the WLC tension alone: the kernel's force with
    /// kp = 0, and at its l0 exactly (kBT/p) W(x0).
    #[test]
    fn no_pow_is_the_wlc_spring_alone() {
        let c = WlcPowCoeff { n: NO_POW, ..coeff() };
        c.validate().unwrap();
        assert_eq!(c.rest(1.3), SpringRest { l_max: 1.3 / c.x0, kp: 0.0 });
        let xref = vec![Vec3::zeros(), Vec3::new(1.3, 0.0, 0.0)];
        let mut f = vec![Vec3::zeros(); 2];
        compute(&[[0, 1, 1]], &[c, c], &xref, &xref, &mut f, 2, true, None).unwrap();
        let f0 = c.law().wlc_tension(c.x0);
        assert!(f0 > 0.0 && (f[0].x - f0).abs() <= 1e-14 * f0 && f[1].x == -f[0].x, "{f:?} vs tension {f0}");
    }

    #[test]
    fn coefficients_are_checked() {
        assert!(coeff().validate().is_ok());
        for bad in [
            WlcPowCoeff { kbt: 0.0, ..coeff() },
            WlcPowCoeff { p: -1.0, ..coeff() },
            WlcPowCoeff { x0: 1.0, ..coeff() },
            WlcPowCoeff { x0: f64::NAN, ..coeff() },
            WlcPowCoeff { n: 1.0, ..coeff() },
            WlcPowCoeff { n: 2.5, ..coeff() },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    /// The C entry points: a message that names atom ids lands in the caller's buffer.
    #[test]
    fn c_abi_reports_into_the_buffer() {
        let x = [[0.0; 3], [3.0, 0.0, 0.0]];
        let xref = [[0.0; 3], [1.0, 0.0, 0.0]];
        let mut f = [[0.0; 3]; 2];
        let tags = [5, 9];
        let bonds = [[0, 1, 1]];
        let coeffs = [coeff(), coeff()];
        let mut buf = [0 as c_char; 64];
        let args = RbcBondWlcPowArgs {
            x: x.as_ptr(),
            xref: xref.as_ptr(),
            f: f.as_mut_ptr(),
            nlocal: 2,
            nall: 2,
            newton_bond: 1,
            bondlist: bonds.as_ptr(),
            nbondlist: 1,
            coeff: coeffs.as_ptr(),
            ntypes: 1,
            ebond: std::ptr::null_mut(),
            fbond: std::ptr::null_mut(),
        };
        let report = RbcReport { tag: tags.as_ptr(), nall: 2, step: 7, message: buf.as_mut_ptr(), capacity: buf.len() };
        let rc = unsafe { rbc_bond_wlcpow_compute(&args, &report) };
        assert_eq!(rc, RBC_ERROR);
        let msg = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap();
        assert_eq!(msg.len(), buf.len() - 1, "truncated to the buffer");
        assert!(msg.contains("atoms 5 and 9"), "{msg}");
    }
}
