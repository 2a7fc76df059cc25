//! `bond_style rbc/visc`: the membrane viscosity of S16–S17 ([`crate::kernels::viscosity`]),
//! dissipative plus random forces on bonds, and its C ABI for `lammps-plugin/bond_rbc_visc.cpp`.
//!
//! The random force of a bond is keyed on (seed, `update->ntimestep`, the two atom IDs), with
//! the kernel's own [`edge_normals`], so LAMMPS and the native engine draw the same numbers for
//! the same step whatever the MPI decomposition, and the force is exactly antisymmetric. The
//! term has no energy.

use super::abi::{slice, slice_mut, typed_row, vec3s, vec3s_mut, write_message, Masked, PerElement, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::Vec3;
use crate::kernels::bonded::{drive, Bonded, Motion};
use crate::kernels::viscosity::{edge_force, edge_normals, NoiseAmplitudes, Viscosity};
use std::ffi::c_char;

const STYLE: &str = "Bond style rbc/visc";

/// The coefficients of one bond type, in `bond_coeff` order: `bond_coeff N gammaT gammaC kBT`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViscCoeff {
    /// γT, friction on the whole relative velocity (mass / time), `>= 0`.
    pub gamma_t: f64,
    /// γC, the extra friction along the bond, `3γC > γT`.
    pub gamma_c: f64,
    /// kBT the term equilibrates to (energy), `>= 0`.
    pub kbt: f64,
}

impl ViscCoeff {
    pub fn law(&self) -> Result<Viscosity, String> {
        Viscosity::new(self.gamma_t, self.gamma_c, self.kbt).map_err(|e| e.to_string())
    }
}

/// Why a bond list could not be computed; indices are local atom indices.
#[derive(Debug, Clone, PartialEq)]
pub enum ViscFault {
    /// The two atoms of a bond coincide: the bond has no direction.
    ZeroLength { i: usize, j: usize },
    /// A non-finite position or velocity.
    NonFinite { i: usize, j: usize },
    /// A coefficient or the timestep that the kernel refused.
    BadParameter { why: String },
    /// A bond-list entry that points outside the atom arrays or the bond types (a bug).
    BadEntry { bond: usize, entry: [i32; 3] },
}

impl ViscFault {
    pub fn describe(&self, atom_id: impl Fn(usize) -> i64, step: i64) -> String {
        match self {
            ViscFault::ZeroLength { i, j } => format!(
                "{STYLE}: on step {step} the bond between atoms {} and {} has zero length; the direction \
                 of its viscous force is undefined",
                atom_id(*i),
                atom_id(*j)
            ),
            ViscFault::NonFinite { i, j } => format!(
                "{STYLE}: on step {step} the bond between atoms {} and {} has a non-finite position or velocity",
                atom_id(*i),
                atom_id(*j)
            ),
            ViscFault::BadParameter { why } => format!("{STYLE}: step {step}: {why}"),
            ViscFault::BadEntry { bond, entry } => format!(
                "{STYLE}: bond list entry {bond} {entry:?} points outside the atom arrays or the bond \
                 types (internal error)"
            ),
        }
    }
}

/// What keys and scales the random force of one compute.
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    pub seed: u32,
    pub step: u64,
    pub dt: f64,
}

/// Each bond's force on its atom i1, for `ev_tally_xyz`.
impl PerElement<2> for &mut [[f64; 3]] {
    #[inline]
    fn record(&mut self, b: usize, _: &[Vec3; 2], _: f64, f: &[Vec3; 2]) {
        self[b] = [f[0].x, f[0].y, f[0].z];
    }
}

/// LAMMPS's bond list as viscous edges in motion `m`: each type's law and noise amplitudes, or
/// why its coefficients (or the timestep) are invalid.
struct Edges<'a> {
    laws: &'a [Result<(Viscosity, NoiseAmplitudes), String>],
    m: Motion<'a>,
}

impl Bonded<2> for Edges<'_> {
    type Row = [i32; 3];
    type Fault = ViscFault;

    #[inline]
    fn vertices(&self, b: usize, entry: &[i32; 3], nall: usize) -> Result<[usize; 2], ViscFault> {
        let nall = nall.min(self.m.v.len()).min(self.m.ids.len());
        typed_row(entry, nall, self.laws.len()).ok_or(ViscFault::BadEntry { bond: b, entry: *entry })
    }

    #[inline]
    fn eval(&self, _: usize, entry: &[i32; 3], &[i, j]: &[usize; 2], x: &[Vec3; 2]) -> Result<(f64, [Vec3; 2]), ViscFault> {
        let t = entry[2] as usize;
        let (law, amp) = self.laws[t].as_ref().map_err(|why| ViscFault::BadParameter { why: format!("bond type {t}: {why}") })?;
        let [id_i, id_j] = self.m.ids(&[i, j]);
        let xi = edge_normals(self.m.seed, self.m.step, id_i, id_j);
        let ve = self.m.velocities(&[i, j]);
        let fj = edge_force(law, amp, &(x[1] - x[0]), &(ve[1] - ve[0]), &xi)
            .filter(|fj| fj.iter().all(|c| c.is_finite()))
            .ok_or_else(|| if x[1] == x[0] { ViscFault::ZeroLength { i, j } } else { ViscFault::NonFinite { i, j } })?;
        Ok((0.0, [-fj, fj]))
    }
}

/// Adds the viscous and random forces of LAMMPS's bond list `bonds` (`[i1, i2, type]`, local
/// indices into `x`, `v`, `tag` and `f`). `coeff[type]` are the coefficients (entry 0 unused);
/// `tag` are the global atom IDs that key the noise. With `newton_bond` off only owned atoms
/// (`< nlocal`) get forces. `fbond`, if given, receives each bond's force on its atom i1.
#[allow(clippy::too_many_arguments)]
pub fn compute(
    bonds: &[[i32; 3]],
    coeff: &[ViscCoeff],
    x: &[Vec3],
    v: &[Vec3],
    tag: &[i32],
    f: &mut [Vec3],
    nlocal: usize,
    newton_bond: bool,
    noise: Noise,
    fbond: Option<&mut [[f64; 3]]>,
) -> Result<(), ViscFault> {
    // The kernel keys the noise on u32 ids: LAMMPS's positive tags, bit for bit (`tag as u32`).
    // SAFETY: i32 and u32 have the same size and alignment, and every bit pattern is valid for both.
    let ids = unsafe { std::slice::from_raw_parts(tag.as_ptr() as *const u32, tag.len()) };
    let m = Motion { v, ids, seed: noise.seed, step: noise.step, dt: noise.dt };
    // Checked per type, but an error only counts for a type that has bonds here: under
    // bond_style hybrid the other types' coefficients belong to other styles and are unset.
    let laws: Vec<Result<(Viscosity, NoiseAmplitudes), String>> = coeff
        .iter()
        .map(|c| {
            let law = c.law()?;
            let amp = law.noise_amplitudes(m.dt).map_err(|e| e.to_string())?;
            Ok((law, amp))
        })
        .collect();
    drive(&Edges { laws: &laws, m }, bonds, x, &mut Masked { f, nlocal, newton_bond, per: fbond })
}

/// The arrays of one compute, as LAMMPS holds them.
#[repr(C)]
pub struct RbcBondViscArgs {
    /// Positions and velocities of owned then ghost atoms, `nall` rows each.
    pub x: *const [f64; 3],
    pub v: *const [f64; 3],
    /// `atom->tag`, `nall` entries.
    pub tag: *const i32,
    /// Forces, `nall` rows, accumulated into.
    pub f: *mut [f64; 3],
    pub nlocal: i32,
    pub nall: i32,
    pub newton_bond: i32,
    /// `neighbor->bondlist`: `nbondlist` rows of `[i1, i2, type]`.
    pub bondlist: *const [i32; 3],
    pub nbondlist: i32,
    /// Coefficients indexed by bond type, `ntypes + 1` entries (entry 0 unused).
    pub coeff: *const ViscCoeff,
    pub ntypes: i32,
    /// The style's seed, `update->ntimestep` and `update->dt`.
    pub seed: u32,
    pub step: i64,
    pub dt: f64,
    /// Per-bond force on atom i1 (`nbondlist` rows) for `ev_tally_xyz`, or null.
    pub fbond: *mut [f64; 3],
}

// Mirrors the static_assert in lammps-plugin/rbc_kernels.h.
const _: () = assert!(std::mem::size_of::<RbcBondViscArgs>() == 104);

/// One compute of `bond_style rbc/visc`. Returns [`RBC_OK`], or [`RBC_ERROR`] with the message in
/// `report` (the forces are then incomplete).
///
/// # Safety
/// The pointers must describe LAMMPS's arrays with the sizes stated in [`RbcBondViscArgs`].
#[no_mangle]
pub unsafe extern "C" fn rbc_bond_visc_compute(args: *const RbcBondViscArgs, report: *const RbcReport) -> i32 {
    let (a, report) = (&*args, &*report);
    let n = a.nbondlist.max(0) as usize;
    if n == 0 {
        return RBC_OK;
    }
    let nall = a.nall.max(0) as usize;
    let fbond = (!a.fbond.is_null()).then(|| slice_mut(a.fbond, n));
    let result = compute(
        slice(a.bondlist, n),
        slice(a.coeff, a.ntypes.max(0) as usize + 1),
        vec3s(a.x, nall),
        vec3s(a.v, nall),
        slice(a.tag, nall),
        vec3s_mut(a.f, nall),
        a.nlocal.max(0) as usize,
        a.newton_bond != 0,
        Noise { seed: a.seed, step: a.step.max(0) as u64, dt: a.dt },
        fbond,
    );
    match result {
        Ok(()) => RBC_OK,
        Err(fault) => report.fail(&fault.describe(|i| report.atom_id(i), report.step)),
    }
}

/// Checks one type's coefficients; on failure writes why into `message` and returns [`RBC_ERROR`].
///
/// # Safety
/// `coeff` must be valid and `message` point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_bond_visc_check_coeff(coeff: *const ViscCoeff, message: *mut c_char, capacity: usize) -> i32 {
    match (*coeff).law() {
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
    use crate::kernels::viscosity;

    fn chain() -> (Vec<[i32; 3]>, Vec<Vec3>, Vec<Vec3>, Vec<i32>) {
        let x: Vec<Vec3> = (0..5).map(|k| Vec3::new(k as f64 * 0.5, (k % 2) as f64 * 0.3, 0.1 * k as f64)).collect();
        let v: Vec<Vec3> = (0..5).map(|k| Vec3::new(0.1 * k as f64, -0.2, 0.05 * (k * k) as f64)).collect();
        // LAMMPS may list a bond from either end.
        (vec![[0, 1, 1], [2, 1, 1], [2, 3, 1], [4, 3, 1]], x, v, vec![7, 3, 12, 5, 9])
    }

    const C: ViscCoeff = ViscCoeff { gamma_t: 2.0, gamma_c: 1.0, kbt: 0.5 };
    const NOISE: Noise = Noise { seed: 99, step: 1234, dt: 0.01 };

    /// The list driver adds exactly what the kernel's array driver adds with the atom IDs as ids,
    /// whichever end LAMMPS lists first.
    #[test]
    fn matches_the_kernel_array_driver() {
        let (bonds, x, v, tag) = chain();
        let mut f = vec![Vec3::zeros(); 5];
        let mut fb = vec![[0.0; 3]; bonds.len()];
        compute(&bonds, &[C, C], &x, &v, &tag, &mut f, 5, true, NOISE, Some(&mut fb)).unwrap();
        let edges: Vec<[u32; 2]> = bonds.iter().map(|b| [b[0] as u32, b[1] as u32]).collect();
        let ids: Vec<u32> = tag.iter().map(|&t| t as u32).collect();
        let mut f_native = vec![Vec3::zeros(); 5];
        viscosity::accumulate(&C.law().unwrap(), &edges, &x, &v, &ids, NOISE.seed, NOISE.step, NOISE.dt, &mut f_native).unwrap();
        assert_eq!(f, f_native);
        // Listing a bond from the other end changes nothing.
        let flipped: Vec<[i32; 3]> = bonds.iter().map(|b| [b[1], b[0], b[2]]).collect();
        let mut f_flipped = vec![Vec3::zeros(); 5];
        compute(&flipped, &[C, C], &x, &v, &tag, &mut f_flipped, 5, true, NOISE, None).unwrap();
        for (a, b) in f_flipped.iter().zip(&f) {
            assert!((a - b).norm() <= 1e-15 * b.norm(), "{a} vs {b}");
        }
        // Atom 0 is only in bond 0, so that bond's force on its i1 is atom 0's whole force.
        assert_eq!(fb[0], [f[0].x, f[0].y, f[0].z]);
    }

    #[test]
    fn newton_off_leaves_ghosts_alone_and_steps_differ() {
        let (bonds, x, v, tag) = chain();
        let mut f = vec![Vec3::zeros(); 5];
        compute(&bonds, &[C, C], &x, &v, &tag, &mut f, 3, false, NOISE, None).unwrap();
        assert!(f[3..].iter().all(|p| *p == Vec3::zeros()));
        let mut g = vec![Vec3::zeros(); 5];
        compute(&bonds, &[C, C], &x, &v, &tag, &mut g, 3, false, Noise { step: 1235, ..NOISE }, None).unwrap();
        assert_ne!(f[0], g[0], "the noise must change with the step");
    }

    #[test]
    fn errors_name_the_atoms() {
        let (_, mut x, v, tag) = chain();
        x[1] = x[0];
        let mut f = vec![Vec3::zeros(); 5];
        let fault = compute(&[[0, 1, 1]], &[C, C], &x, &v, &tag, &mut f, 5, true, NOISE, None).unwrap_err();
        let msg = fault.describe(|i| tag[i] as i64, 8);
        assert!(msg.contains("atoms 7 and 3") && msg.contains("zero length") && msg.contains("step 8"), "{msg}");
        let bad_dt = compute(&[[0, 2, 1]], &[C, C], &x, &v, &tag, &mut f, 5, true, Noise { dt: 0.0, ..NOISE }, None).unwrap_err();
        assert!(matches!(bad_dt, ViscFault::BadParameter { .. }));
        assert!(ViscCoeff { gamma_t: 3.0, gamma_c: 1.0, kbt: 1.0 }.law().is_err(), "3γC = γT is outside S17's domain");
        assert!(ViscCoeff { gamma_t: 1.0, gamma_c: 1.0, kbt: -1.0 }.law().is_err());
    }
}
