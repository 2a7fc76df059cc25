//! What every style's C ABI shares: viewing LAMMPS's arrays as slices, and reporting a failure
//! as a message that names atom ids and the step, for the C++ class to pass to `error->one`.
//!
//! Each style has one `extern "C"` compute function that takes LAMMPS's whole arrays once per
//! compute (a per-element FFI call would cost more than a spring's arithmetic). The
//! `#[repr(C)]` structs are mirrored field by field in `lammps-plugin/rbc_kernels.h`. The bonded
//! styles run their lists through [`crate::kernels::bonded::drive`] into [`Masked`].

use crate::geom::Vec3;
use crate::kernels::bonded::Sink;
use std::ffi::c_char;

// LAMMPS's `double **x` rows are three contiguous doubles; the slices below rely on `Vec3`
// having exactly that layout.
const _: () = assert!(std::mem::size_of::<Vec3>() == 24 && std::mem::align_of::<Vec3>() == 8);

/// How a failure inside a compute is reported back: LAMMPS's atom ids (`atom->tag`, owned and
/// ghost atoms), the current step, and a buffer for the message.
#[repr(C)]
pub struct RbcReport {
    pub tag: *const i32,
    pub nall: i32,
    pub step: i64,
    pub message: *mut c_char,
    pub capacity: usize,
}

/// Return value of every compute function: 0 on success.
pub const RBC_OK: i32 = 0;
/// Return value when the message buffer holds an error for `error->one`.
pub const RBC_ERROR: i32 = 1;

impl RbcReport {
    /// The atom id of local (owned or ghost) atom `i`, or -1 if `i` is outside the arrays.
    ///
    /// # Safety
    /// `tag` must hold `nall` ids (it may be null when `nall` is 0).
    pub unsafe fn atom_id(&self, i: usize) -> i64 {
        let tags = slice(self.tag, self.nall.max(0) as usize);
        tags.get(i).map_or(-1, |&t| t as i64)
    }

    /// Writes `message` into the buffer and returns [`RBC_ERROR`].
    ///
    /// # Safety
    /// `message` must point to `capacity` writable bytes (or be null with capacity 0).
    pub unsafe fn fail(&self, message: &str) -> i32 {
        write_message(self.message, self.capacity, message);
        RBC_ERROR
    }
}

/// Copies `message` into the C buffer `buf` of `capacity` bytes, truncated and NUL-terminated.
///
/// # Safety
/// `buf` must point to `capacity` writable bytes (or be null with capacity 0).
pub unsafe fn write_message(buf: *mut c_char, capacity: usize, message: &str) {
    if buf.is_null() || capacity == 0 {
        return;
    }
    let bytes = message.as_bytes();
    let n = bytes.len().min(capacity - 1);
    std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf as *mut u8, n);
    *buf.add(n) = 0;
}

/// A slice over `n` elements at `p`; empty when `n` is 0 (then `p` may be null).
///
/// # Safety
/// For `n > 0`, `p` must point to `n` initialised elements that outlive `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if n == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(p, n)
    }
}

/// Mutable version of [`slice`].
///
/// # Safety
/// As [`slice`], and nothing else may access the elements during `'a`.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> &'a mut [T] {
    if n == 0 {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(p, n)
    }
}

/// LAMMPS's `n x 3` per-atom array (`x[0]` of a `double **`) as positions.
///
/// # Safety
/// As [`slice`] for `3 n` doubles.
pub unsafe fn vec3s<'a>(p: *const [f64; 3], n: usize) -> &'a [Vec3] {
    slice(p as *const Vec3, n)
}

/// Mutable version of [`vec3s`], for forces.
///
/// # Safety
/// As [`slice_mut`] for `3 n` doubles.
pub unsafe fn vec3s_mut<'a>(p: *mut [f64; 3], n: usize) -> &'a mut [Vec3] {
    slice_mut(p as *mut Vec3, n)
}

/// The bonded styles' sink for [`crate::kernels::bonded::drive`]: each element's forces are added
/// to the atoms this rank computes them for (all of them with `newton_bond` on; with it off only
/// owned atoms, `< nlocal`, since the owner of each other atom computes the same element), and
/// its results go to `per` for LAMMPS's own `ev_tally` when LAMMPS asked for them.
pub struct Masked<'a, P> {
    pub f: &'a mut [Vec3],
    pub nlocal: usize,
    pub newton_bond: bool,
    pub per: Option<P>,
}

/// A style's per-element results for `ev_tally`: what it records of element `n`.
pub trait PerElement<const K: usize> {
    fn record(&mut self, n: usize, x: &[Vec3; K], energy: f64, f: &[Vec3; K]);
}

impl<const K: usize, P: PerElement<K>> Sink<K> for Masked<'_, P> {
    #[inline]
    fn atoms(&self) -> usize {
        self.f.len()
    }

    #[inline]
    fn add(&mut self, n: usize, v: &[usize; K], x: &[Vec3; K], energy: f64, f: &[Vec3; K]) {
        for (&i, fi) in v.iter().zip(f) {
            if self.newton_bond || i < self.nlocal {
                self.f[i] += fi;
            }
        }
        if let Some(out) = self.per.as_mut() {
            out.record(n, x, energy, f);
        }
    }
}

/// The `K` atoms of a LAMMPS bond, angle or dihedral list row (`K` local atom indices, then the
/// type), or `None` for a row with an atom at or beyond `nall` or a type outside `1..ntypes1`
/// (`ntypes1` is the length of the coefficient array, entry 0 unused): a bug, never user input.
#[inline]
pub fn typed_row<const K: usize>(row: &[i32], nall: usize, ntypes1: usize) -> Option<[usize; K]> {
    let atoms: [usize; K] = std::array::from_fn(|k| row[k] as usize);
    let t = row[K] as usize;
    (atoms.iter().all(|&i| i < nall) && t != 0 && t < ntypes1).then_some(atoms)
}

/// The virial of a force `f` acting at `r`, `r ⊗ f` in LAMMPS's order xx yy zz xy xz yz.
#[inline]
pub fn outer(r: &Vec3, f: &Vec3) -> [f64; 6] {
    [r.x * f.x, r.y * f.y, r.z * f.z, r.x * f.y, r.x * f.z, r.y * f.z]
}

/// A fix's per-atom energy and virial for `compute pe/atom` and `compute stress/atom`: arrays of
/// owned then ghost atoms that the C++ class zeroes, passes (or passes null when LAMMPS did not
/// ask for them on this step), sends back to the owners of ghost rows and adds to the fix's
/// `eatom`/`vatom`. Adding to a missing array does nothing.
pub struct PerAtom<'a> {
    energy: &'a mut [f64],
    virial: &'a mut [[f64; 6]],
}

impl<'a> PerAtom<'a> {
    /// Neither array.
    pub fn none() -> PerAtom<'a> {
        PerAtom { energy: &mut [], virial: &mut [] }
    }

    /// # Safety
    /// Each pointer is null or points to `n` writable elements that outlive `'a`.
    pub unsafe fn new(energy: *mut f64, virial: *mut [f64; 6], n: usize) -> PerAtom<'a> {
        PerAtom {
            energy: if energy.is_null() { &mut [] } else { slice_mut(energy, n) },
            virial: if virial.is_null() { &mut [] } else { slice_mut(virial, n) },
        }
    }

    /// Whether either array was asked for.
    pub fn wanted(&self) -> bool {
        !self.energy.is_empty() || !self.virial.is_empty()
    }

    #[inline]
    pub fn add_energy(&mut self, i: usize, e: f64) {
        if let Some(slot) = self.energy.get_mut(i) {
            *slot += e;
        }
    }

    #[inline]
    pub fn add_virial(&mut self, i: usize, w: &[f64; 6]) {
        if let Some(slot) = self.virial.get_mut(i) {
            slot.iter_mut().zip(w).for_each(|(s, v)| *s += v);
        }
    }
}
