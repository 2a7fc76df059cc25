//! `fix rbc/pipette`: the micropipette of the aspiration scene ([`crate::kernels::pipette`]:
//! hard contact on the group's atoms, suction on the bilayer triangles inside) and its C ABI for
//! `lammps-plugin/fix_rbc_pipette.cpp`.
//!
//! The triangles are the LAMMPS angles of one angle type (outward order `(i1, i2, i3)`, as
//! `angle_style rbc/area` and `fix rbc/volume` read them), taken from the angle list LAMMPS
//! already distributes over the ranks. One force evaluation is two calls:
//!
//! 1. [`rbc_fix_pipette_length`]: this rank's largest axial coordinate of a triangle vertex;
//!    the C++ side takes the maximum over ranks (`MPI_Allreduce`), the aspiration length `L`;
//! 2. [`rbc_fix_pipette_forces`]: the contact on the owned atoms of the group and the suction
//!    on this rank's triangles, with this rank's energy, virial and force totals.
//!
//! With `newton_bond` on each angle is listed once, on the rank owning atom i2, and its forces on
//! ghost atoms reach their owners through LAMMPS's reverse communication (so the fix runs in
//! `pre_reverse`); with it off an angle is listed on every rank owning one of its atoms, and each
//! rank gives forces to its own atoms only. Positions are unwrapped with the image flags of an
//! owned atom (`shift`, from the C++ side): the pipette stands in the frame of unwrapped
//! coordinates.

use super::abi::{outer, slice, vec3s, vec3s_mut, write_message, PerAtom, RbcReport, RBC_ERROR, RBC_OK};
use crate::geom::Vec3;
use crate::kernels::pipette::{self, Contact, ContactFault, Pipette};
use std::ffi::c_char;

const STYLE: &str = "Fix rbc/pipette";

/// The fix's parameters, `fix ID group rbc/pipette N mouth .. axis .. radius .. rim .. k .. delta .. dp ..`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipetteCoeff {
    pub mouth: [f64; 3],
    pub axis: [f64; 3],
    pub radius: f64,
    pub rim: f64,
    pub k: f64,
    pub delta: f64,
    pub dp: f64,
}

impl PipetteCoeff {
    /// The kernel's pipette and contact, or why the parameters are refused.
    pub fn kernel(&self) -> Result<(Pipette, Contact), String> {
        let pipette = Pipette::new(Vec3::from(self.mouth), Vec3::from(self.axis), self.radius, self.rim).map_err(|e| e.to_string())?;
        let contact = Contact::new(self.k, self.delta, &pipette).map_err(|e| e.to_string())?;
        if !self.dp.is_finite() {
            return Err(format!("suction pressure dp = {} is not finite", self.dp));
        }
        Ok((pipette, contact))
    }
}

/// The arrays one call works on, as LAMMPS holds them.
#[repr(C)]
pub struct RbcFixPipetteArgs {
    /// Positions of owned then ghost atoms (`nall` rows).
    pub x: *const [f64; 3],
    /// Per owned atom (`nlocal` rows) the lattice vector from `x` to its unwrapped position.
    pub shift: *const [f64; 3],
    /// Forces, `nall` rows (only [`rbc_fix_pipette_forces`] writes them).
    pub f: *mut [f64; 3],
    /// `atom->mask`, `nall` entries.
    pub mask: *const i32,
    pub groupbit: i32,
    pub nlocal: i32,
    pub nall: i32,
    pub newton_bond: i32,
    /// `neighbor->anglelist`: `nanglelist` rows of `[i1, i2, i3, type]`.
    pub anglelist: *const [i32; 4],
    pub nanglelist: i32,
    /// The angle type of the bilayer triangles.
    pub angle_type: i32,
    /// Per-atom energy (`nall`) and virial (`nall` rows of xx yy zz xy xz yz) accumulated
    /// into, or null: each atom gets the contact energy of its own contact and the virial
    /// `(x - mouth) ⊗ f` of each force the fix puts on it (with `newton_bond` on, ghost rows too,
    /// for the C++ side to send to their owners).
    pub eatom: *mut f64,
    pub vatom: *mut [f64; 6],
}

// Mirrors the static_asserts in lammps-plugin/rbc_kernels.h.
const _: () = assert!(std::mem::size_of::<RbcFixPipetteArgs>() == 80);
const _: () = assert!(std::mem::size_of::<PipetteCoeff>() == 88);

/// What [`rbc_fix_pipette_forces`] writes, as consecutive doubles.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PipetteTotals {
    /// Contact energy of this rank's owned atoms.
    pub energy: f64,
    /// `Σ (X - m)_a f_b` of the forces this rank added (LAMMPS's order xx yy zz xy xz yz).
    pub virial: [f64; 6],
    pub suction_force: [f64; 3],
    pub contact_force: [f64; 3],
}

const _: () = assert!(std::mem::size_of::<PipetteTotals>() == 13 * 8);

/// One selected triangle: its local atoms and unwrapped positions.
struct Triangle {
    atoms: [usize; 3],
    x: [Vec3; 3],
}

struct View<'a> {
    x: &'a [Vec3],
    shift: &'a [Vec3],
    mask: &'a [i32],
    groupbit: i32,
    nlocal: usize,
    newton_bond: bool,
    angles: &'a [[i32; 4]],
    angle_type: i32,
}

impl<'a> View<'a> {
    /// # Safety
    /// As [`RbcFixPipetteArgs`] states.
    unsafe fn new(a: &'a RbcFixPipetteArgs) -> View<'a> {
        let (nall, nlocal) = (a.nall.max(0) as usize, a.nlocal.max(0) as usize);
        View {
            x: vec3s(a.x, nall),
            shift: vec3s(a.shift, nlocal),
            mask: slice(a.mask, nall),
            groupbit: a.groupbit,
            nlocal: nlocal.min(nall),
            newton_bond: a.newton_bond != 0,
            angles: slice(a.anglelist, a.nanglelist.max(0) as usize),
            angle_type: a.angle_type,
        }
    }

    fn in_group(&self, i: usize) -> bool {
        self.mask[i] & self.groupbit != 0
    }

    /// The unwrapped position of owned atom `i`.
    fn owned(&self, i: usize) -> Vec3 {
        self.x[i] + self.shift.get(i).copied().unwrap_or_else(Vec3::zeros)
    }

    /// Calls `visit` with each triangle of the fix's angle type whose atoms are all in the group.
    fn each(&self, mut visit: impl FnMut(&Triangle)) -> Result<(), String> {
        let nall = self.x.len().min(self.mask.len());
        for (n, entry) in self.angles.iter().enumerate() {
            if entry[3] != self.angle_type {
                continue;
            }
            let atoms = [entry[0], entry[1], entry[2]].map(|v| v as usize);
            let bad = || format!("{STYLE}: angle list entry {n} {entry:?} points outside the atom arrays or has no owned atom (internal error)");
            if entry[..3].iter().any(|&i| i < 0) || atoms.iter().any(|&i| i >= nall) {
                return Err(bad());
            }
            if !atoms.iter().all(|&i| self.in_group(i)) {
                continue;
            }
            let anchor = [atoms[1], atoms[0], atoms[2]].into_iter().find(|&i| i < self.nlocal).ok_or_else(bad)?;
            let shift = self.shift.get(anchor).copied().unwrap_or_else(Vec3::zeros);
            visit(&Triangle { atoms, x: atoms.map(|i| self.x[i] + shift) });
        }
        Ok(())
    }
}

fn add_virial(w: &mut [f64; 6], r: &Vec3, f: &Vec3) {
    w.iter_mut().zip(outer(r, f)).for_each(|(wv, v)| *wv += v);
}

/// This rank's part of the aspiration length: the largest axial coordinate of a vertex of its
/// triangles, `-∞` when it has none.
pub fn local_length(coeff: &PipetteCoeff, a: &RbcFixPipetteArgs) -> Result<f64, String> {
    let (pipette, _) = coeff.kernel().map_err(|e| format!("{STYLE}: {e}"))?;
    let view = unsafe { View::new(a) };
    let mut length = f64::NEG_INFINITY;
    view.each(|tri| {
        for p in &tri.x {
            length = length.max(pipette.axial(p));
        }
    })?;
    Ok(length)
}

/// Adds the contact forces on the owned group atoms and the suction forces of this rank's
/// triangles for the aspiration length `length` (reduced over ranks).
///
/// # Safety
/// As [`RbcFixPipetteArgs`] states, with `f` non-null.
pub unsafe fn forces(coeff: &PipetteCoeff, a: &RbcFixPipetteArgs, length: f64, atom_id: impl Fn(usize) -> i64, step: i64) -> Result<PipetteTotals, String> {
    let (pipette, contact) = coeff.kernel().map_err(|e| format!("{STYLE}: {e}"))?;
    let view = View::new(a);
    let f = vec3s_mut(a.f, a.nall.max(0) as usize);
    let mut per_atom = PerAtom::new(a.eatom, a.vatom, a.nall.max(0) as usize);
    let mut out = PipetteTotals::default();
    let (mut fc, mut fs) = (Vec3::zeros(), Vec3::zeros());
    let m = pipette.mouth();
    for i in 0..view.nlocal {
        if !view.in_group(i) {
            continue;
        }
        let xi = view.owned(i);
        let (e, fi) = pipette::contact(&pipette, &contact, &xi).map_err(|fault| match fault {
            ContactFault::NonFinite => format!("{STYLE}: on step {step} atom {} has a non-finite position", atom_id(i)),
            ContactFault::ThroughWall { axial, distance } => format!(
                "{STYLE}: on step {step} atom {} is {:.4} deep in the pipette's glass at axial position {axial:.4}, more \
                 than halfway through the wall: it went through it. Raise k or lower the load step.",
                atom_id(i),
                -distance
            ),
        })?;
        if e > 0.0 {
            f[i] += fi;
            out.energy += e;
            fc += fi;
            add_virial(&mut out.virial, &(xi - m), &fi);
            per_atom.add_energy(i, e);
            per_atom.add_virial(i, &outer(&(xi - m), &fi));
        }
    }
    let mut non_finite = None;
    view.each(|tri| {
        if !tri.x.iter().all(|p| p.iter().all(|c| c.is_finite())) {
            non_finite.get_or_insert(tri.atoms);
            return;
        }
        let ft = pipette::suction(&pipette, coeff.dp, length, &tri.x);
        for k in 0..3 {
            let i = tri.atoms[k];
            if ft[k] != Vec3::zeros() && (view.newton_bond || i < view.nlocal) {
                f[i] += ft[k];
                fs += ft[k];
                add_virial(&mut out.virial, &(tri.x[k] - m), &ft[k]);
                per_atom.add_virial(i, &outer(&(tri.x[k] - m), &ft[k]));
            }
        }
    })?;
    if let Some(atoms) = non_finite {
        return Err(format!("{STYLE}: on step {step} the triangle of atoms {} has a non-finite position", atoms.map(|i| atom_id(i).to_string()).join(" ")));
    }
    out.suction_force = fs.into();
    out.contact_force = fc.into();
    Ok(out)
}

/// Phase 1, the C entry of [`local_length`].
///
/// # Safety
/// As [`RbcFixPipetteArgs`] states; `length` one writable double.
#[no_mangle]
pub unsafe extern "C" fn rbc_fix_pipette_length(coeff: *const PipetteCoeff, args: *const RbcFixPipetteArgs, length: *mut f64, report: *const RbcReport) -> i32 {
    match local_length(&*coeff, &*args) {
        Ok(l) => {
            *length = l;
            RBC_OK
        }
        Err(why) => (*report).fail(&why),
    }
}

/// Phase 2, the C entry of [`forces`]: writes this rank's [`PipetteTotals`] (13 doubles) to `out`.
///
/// # Safety
/// As [`RbcFixPipetteArgs`] states (`f` non-null); `out` holds 13 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn rbc_fix_pipette_forces(
    coeff: *const PipetteCoeff,
    args: *const RbcFixPipetteArgs,
    length: f64,
    out: *mut f64,
    report: *const RbcReport,
) -> i32 {
    let report = &*report;
    match forces(&*coeff, &*args, length, |i| report.atom_id(i), report.step) {
        Ok(totals) => {
            *(out as *mut PipetteTotals) = totals;
            RBC_OK
        }
        Err(why) => report.fail(&why),
    }
}

/// Checks the fix's parameters; on failure writes why into `message`.
///
/// # Safety
/// `coeff` must be valid and `message` point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_fix_pipette_check_coeff(coeff: *const PipetteCoeff, message: *mut c_char, capacity: usize) -> i32 {
    match (*coeff).kernel() {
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

    /// With newton_bond off, two "ranks" that each own half of the atoms and list every triangle
    /// touching them add up to the kernels on the whole.
    #[test]
    fn newton_off_split_matches_the_kernels() {
        let coeff = PipetteCoeff { mouth: [0.0; 3], axis: [0.0, 0.0, 1.0], radius: 1.0, rim: 0.3, k: 50.0, delta: 0.2, dp: 2.0 };
        // A square pyramid poking into the pipette, two vertices near the inner wall.
        let x = vec![
            Vec3::new(0.85, 0.0, -0.2),
            Vec3::new(0.0, 0.9, 0.4),
            Vec3::new(-0.5, 0.0, 0.3),
            Vec3::new(0.0, -0.5, -0.4),
            Vec3::new(0.0, 0.0, 1.4),
        ];
        let tris: Vec<[u32; 3]> = vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]];
        let (p, c) = coeff.kernel().unwrap();
        let mut want = vec![Vec3::zeros(); 5];
        let ct = pipette::accumulate_contact(&p, &c, &[0, 1, 2, 3, 4], &x, &mut want).unwrap();
        let length = pipette::aspiration_length(&p, &tris, &x);
        let st = pipette::accumulate_suction(&p, coeff.dp, length, &tris, &x, &mut want).unwrap();
        assert!(ct.energy > 0.0 && want[4].z > 0.0);

        let mut got = vec![Vec3::zeros(); 5];
        let (mut energy, mut virial) = (0.0, [0.0; 6]);
        for owned in [vec![0usize, 1], vec![2, 3, 4]] {
            let order: Vec<usize> = owned.iter().copied().chain((0..5).filter(|i| !owned.contains(i))).collect();
            let local = |g: usize| order.iter().position(|&o| o == g).unwrap() as i32;
            let angles: Vec<[i32; 4]> = tris
                .iter()
                .filter(|t| t.iter().any(|&v| owned.contains(&(v as usize))))
                .map(|t| [local(t[0] as usize), local(t[1] as usize), local(t[2] as usize), 1])
                .collect();
            let xl: Vec<Vec3> = order.iter().map(|&g| x[g]).collect();
            let shift = vec![Vec3::zeros(); owned.len()];
            let mut fl = vec![Vec3::zeros(); 5];
            let mask = vec![1; 5];
            let args = RbcFixPipetteArgs {
                x: xl.as_ptr() as *const [f64; 3],
                shift: shift.as_ptr() as *const [f64; 3],
                f: fl.as_mut_ptr() as *mut [f64; 3],
                mask: mask.as_ptr(),
                groupbit: 1,
                nlocal: owned.len() as i32,
                nall: 5,
                newton_bond: 0,
                anglelist: angles.as_ptr(),
                nanglelist: angles.len() as i32,
                angle_type: 1,
                eatom: std::ptr::null_mut(),
                vatom: std::ptr::null_mut(),
            };
            assert_eq!(local_length(&coeff, &args).unwrap(), length);
            let out = unsafe { forces(&coeff, &args, length, |i| i as i64, 0) }.unwrap();
            for (k, &g) in order.iter().enumerate() {
                got[g] += fl[k];
            }
            energy += out.energy;
            virial.iter_mut().zip(out.virial).for_each(|(a, b)| *a += b);
        }
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).norm() <= 1e-14 * b.norm().max(1.0), "{a} vs {b}");
        }
        assert!((energy - ct.energy).abs() <= 1e-14 * ct.energy);
        for k in 0..6 {
            assert!((virial[k] - ct.virial[k] - st.virial[k]).abs() <= 1e-13, "virial {k}");
        }
    }
}
