//! The one list loop of the bonded membrane terms (springs, triangles, dihedrals, viscous
//! edges), for both platforms.
//!
//! A term is a [`Bonded`] over elements of `K` vertices: it turns a row of its element list into
//! vertex indices, looks up the element's parameters and calls the kernel's element function.
//! [`drive`] gathers each element's positions, evaluates it and hands the result to a [`Sink`]:
//! [`Scatter`] for the native engine (forces added into `f`, energy and virial into a
//! [`Tally`]), and the LAMMPS layer's sink (`crate::lammps::abi::Masked`: forces masked by
//! `newton_bond`/`nlocal`, per-element energies and forces for `ev_tally`). A dissipative term
//! carries its [`Motion`] (velocities, the ids that key the noise, seed, step, timestep).
//!
//! A native term implements only [`NativeBonded::eval`] (its rows are vertex indices, its faults
//! kernel errors) and runs through [`accumulate`].
//!
//! Each platform has its own small term per style, since the parameters come from different
//! places (per-element arrays natively; per-type coefficients and the reference positions
//! `rbc_xref` in LAMMPS), and its own faults; the physics is the element function they share.

use super::{KernelError, Tally};
use crate::geom::Vec3;

/// One kind of bonded element of `K` vertices with its parameters.
pub trait Bonded<const K: usize> {
    /// A row of the element list: `[u32; K]` natively, LAMMPS's `[i32; K + 1]` (type last).
    type Row;
    /// Why an element could not be evaluated.
    type Fault;
    /// The vertices of row `n`, indices below `nall` into the positions and the sink's forces;
    /// a row that points outside them or names an unknown type is a fault.
    fn vertices(&self, n: usize, row: &Self::Row, nall: usize) -> Result<[usize; K], Self::Fault>;
    /// Energy and forces of element `n` (row `row`, vertices `v` at positions `x`).
    fn eval(&self, n: usize, row: &Self::Row, v: &[usize; K], x: &[Vec3; K]) -> Result<(f64, [Vec3; K]), Self::Fault>;
}

/// Where [`drive`] puts each element's result.
pub trait Sink<const K: usize> {
    /// How many atoms the sink holds forces for.
    fn atoms(&self) -> usize;
    /// Element `n` on vertices `v` at positions `x` has `energy` and forces `f`.
    fn add(&mut self, n: usize, v: &[usize; K], x: &[Vec3; K], energy: f64, f: &[Vec3; K]);
}

/// Evaluates every row of `rows` of `term` on positions `x` into `sink`, stopping at the first
/// fault (the forces added so far stay).
#[inline]
pub fn drive<const K: usize, T: Bonded<K>, S: Sink<K>>(term: &T, rows: &[T::Row], x: &[Vec3], sink: &mut S) -> Result<(), T::Fault> {
    let nall = x.len().min(sink.atoms());
    for (n, row) in rows.iter().enumerate() {
        let v = term.vertices(n, row, nall)?;
        let xe = v.map(|i| x[i]);
        let (energy, fe) = term.eval(n, row, &v, &xe)?;
        sink.add(n, &v, &xe, energy, &fe);
    }
    Ok(())
}

/// The native engine's sink: forces added into `f`, energy and virial into `tally`.
pub struct Scatter<'a> {
    pub f: &'a mut [Vec3],
    pub tally: Tally,
}

impl<const K: usize> Sink<K> for Scatter<'_> {
    #[inline]
    fn atoms(&self) -> usize {
        self.f.len()
    }

    #[inline]
    fn add(&mut self, _: usize, v: &[usize; K], x: &[Vec3; K], energy: f64, f: &[Vec3; K]) {
        self.tally.add(energy, x, f);
        for k in 0..K {
            self.f[v[k]] += f[k];
        }
    }
}

/// A native engine term: its rows are the vertex indices of its elements (checked when the
/// lists are built) and its faults kernel errors, so only the evaluation is its own.
pub trait NativeBonded<const K: usize> {
    /// Energy and forces of element `n` (row `row`, vertices `v` at positions `x`).
    fn eval(&self, n: usize, row: &[u32; K], v: &[usize; K], x: &[Vec3; K]) -> Result<(f64, [Vec3; K]), KernelError>;
}

/// A [`NativeBonded`] term as the driver sees it.
struct Native<'a, T>(&'a T);

impl<const K: usize, T: NativeBonded<K>> Bonded<K> for Native<'_, T> {
    type Row = [u32; K];
    type Fault = KernelError;

    #[inline]
    fn vertices(&self, _: usize, row: &[u32; K], _: usize) -> Result<[usize; K], KernelError> {
        Ok(row.map(|i| i as usize))
    }

    #[inline]
    fn eval(&self, n: usize, row: &[u32; K], v: &[usize; K], x: &[Vec3; K]) -> Result<(f64, [Vec3; K]), KernelError> {
        self.0.eval(n, row, v, x)
    }
}

/// [`drive`] a native term into `f`: the tally of the elements' energy and virial.
#[inline]
pub fn accumulate<const K: usize, T: NativeBonded<K>>(term: &T, rows: &[[u32; K]], x: &[Vec3], f: &mut [Vec3]) -> Result<Tally, KernelError> {
    let mut sink = Scatter { f, tally: Tally::default() };
    drive(&Native(term), rows, x, &mut sink)?;
    Ok(sink.tally)
}

/// What a dissipative term needs beyond positions: velocities, the global ids that key its
/// noise (one per position), and the noise's seed and step and the timestep.
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    pub v: &'a [Vec3],
    pub ids: &'a [u32],
    pub seed: u32,
    pub step: u64,
    pub dt: f64,
}

impl Motion<'_> {
    /// The velocities of vertices `v`.
    #[inline]
    pub fn velocities<const K: usize>(&self, v: &[usize; K]) -> [Vec3; K] {
        v.map(|i| self.v[i])
    }

    /// The noise ids of vertices `v`.
    #[inline]
    pub fn ids<const K: usize>(&self, v: &[usize; K]) -> [u32; K] {
        v.map(|i| self.ids[i])
    }
}
