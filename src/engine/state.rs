//! Particle state in structure-of-arrays form.
//!
//! Arrays are indexed by the particle's current *index*, which the engine changes when it sorts
//! particles by cell for memory locality; the global *id* never changes and is what keys the
//! noise and names particles in errors and output. [`State::index_of_ids`] maps one to the other.

use super::boxes::SimBox;
use super::EngineError;
use crate::geom::Vec3;
use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::StandardNormal;
use rayon::prelude::*;

/// One particle, for building a [`State`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle {
    pub x: Vec3,
    pub v: Vec3,
    /// Particle type, an index into the per-type masses and the DPD table.
    pub kind: u32,
    /// Global id, unique.
    pub id: u32,
    /// Molecule (cell) id; 0 for solvent, as LAMMPS's convention.
    pub molecule: u32,
    /// A frozen particle keeps its position and velocity (walls, fixed anchors) but still exerts
    /// and feels forces.
    pub frozen: bool,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct State {
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    /// Forces of the latest evaluation.
    pub f: Vec<Vec3>,
    pub types: Vec<u32>,
    pub ids: Vec<u32>,
    pub molecules: Vec<u32>,
    pub frozen: Vec<bool>,
    /// How many box lengths each particle has been wrapped by, per dimension (LAMMPS image
    /// flags): the unwrapped position is `x + image · len`.
    pub images: Vec<[i32; 3]>,
    /// Mass of each particle type.
    pub masses: Vec<f64>,
}

impl State {
    /// An empty state whose types have the given masses.
    pub fn new(masses: Vec<f64>) -> State {
        State { masses, ..State::default() }
    }

    /// Sets the velocities of the mobile (not frozen) particles to zero.
    pub fn zero_mobile_velocities(&mut self) {
        for (v, &frozen) in self.v.iter_mut().zip(&self.frozen) {
            if !frozen {
                *v = Vec3::zeros();
            }
        }
    }

    pub fn push(&mut self, p: Particle) {
        self.x.push(p.x);
        self.v.push(p.v);
        self.f.push(Vec3::zeros());
        self.types.push(p.kind);
        self.ids.push(p.id);
        self.molecules.push(p.molecule);
        self.frozen.push(p.frozen);
        self.images.push([0; 3]);
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// `n` particles of type `kind` at uniformly random positions in `sim_box`, ids `0..n`,
    /// molecule 0, with Maxwell–Boltzmann velocities at `kbt` whose total momentum is removed
    /// and which are then scaled to give exactly `kbt` with 3n − 3 degrees of freedom (as
    /// LAMMPS `velocity create` with `mom yes`).
    pub fn random_fluid(sim_box: &SimBox, n: usize, kind: u32, masses: Vec<f64>, kbt: f64, seed: u64) -> Result<State, EngineError> {
        let mut state = State::new(masses);
        let mass = *state.masses.get(kind as usize).ok_or_else(|| {
            EngineError::BadState(format!("type {kind} has no mass ({} types)", state.masses.len()))
        })?;
        let mut rng = StdRng::seed_from_u64(seed);
        for id in 0..n as u32 {
            let u = Vec3::new(rng.gen(), rng.gen(), rng.gen());
            let x = sim_box.lo() + u.component_mul(&sim_box.len());
            let v = Vec3::new(rng.sample(StandardNormal), rng.sample(StandardNormal), rng.sample(StandardNormal))
                * (kbt / mass).sqrt();
            state.push(Particle { x, v, kind, id, molecule: 0, frozen: false });
        }
        let mean_v = state.v.iter().sum::<Vec3>() / n.max(1) as f64;
        state.v.iter_mut().for_each(|v| *v -= mean_v);
        let dof = 3.0 * n as f64 - 3.0;
        let twice_ke: f64 = state.v.iter().map(|v| mass * v.norm_squared()).sum();
        if dof > 0.0 && twice_ke > 0.0 {
            let scale = (kbt * dof / twice_ke).sqrt();
            state.v.iter_mut().for_each(|v| *v *= scale);
        }
        Ok(state)
    }

    /// Checks that every array has one entry per particle, every type has a positive finite
    /// mass, positions and velocities are finite and ids are unique.
    pub fn validate(&self) -> Result<(), EngineError> {
        let n = self.len();
        let lengths = [self.v.len(), self.f.len(), self.types.len(), self.ids.len(), self.molecules.len(), self.frozen.len(), self.images.len()];
        if lengths.iter().any(|&l| l != n) {
            return Err(EngineError::BadState(format!(
                "arrays differ in length: x {n}, v, f, types, ids, molecules, frozen, images {lengths:?}"
            )));
        }
        if let Some((t, m)) = self.masses.iter().enumerate().find(|(_, m)| !(m.is_finite() && **m > 0.0)) {
            return Err(EngineError::BadState(format!("type {t} has mass {m}; masses must be positive and finite")));
        }
        for i in 0..n {
            if self.types[i] as usize >= self.masses.len() {
                return Err(EngineError::BadState(format!(
                    "particle id {} has type {}, but only {} types have masses",
                    self.ids[i], self.types[i], self.masses.len()
                )));
            }
            if !(self.x[i].iter().chain(self.v[i].iter()).all(|c| c.is_finite())) {
                return Err(EngineError::NonFinite { id: self.ids[i], what: "position or velocity" });
            }
        }
        let mut sorted = self.ids.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(EngineError::BadState(format!("id {} is used twice; ids key the noise and must be unique", w[0])));
        }
        Ok(())
    }

    /// Keeps the particles with `keep[index]` and drops the others, preserving the order.
    pub fn retain(&mut self, keep: &[bool]) {
        fn filter<T>(a: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            a.retain(|_| *k.next().unwrap_or(&true));
        }
        filter(&mut self.x, keep);
        filter(&mut self.v, keep);
        filter(&mut self.f, keep);
        filter(&mut self.types, keep);
        filter(&mut self.ids, keep);
        filter(&mut self.molecules, keep);
        filter(&mut self.frozen, keep);
        filter(&mut self.images, keep);
    }

    /// Reorders every per-particle array so that new index `k` holds the particle that was at
    /// `order[k]` (a permutation).
    pub fn permute(&mut self, order: &[u32]) {
        fn gather<T: Copy + Send + Sync>(a: &mut Vec<T>, order: &[u32]) {
            let g: Vec<T> = order.par_iter().with_min_len(4096).map(|&k| a[k as usize]).collect();
            *a = g;
        }
        gather(&mut self.x, order);
        gather(&mut self.v, order);
        gather(&mut self.f, order);
        gather(&mut self.types, order);
        gather(&mut self.ids, order);
        gather(&mut self.molecules, order);
        gather(&mut self.frozen, order);
        gather(&mut self.images, order);
    }

    /// `map[id] = index` for every particle (`u32::MAX` for unused ids).
    pub fn index_of_ids(&self) -> Vec<u32> {
        let len = self.ids.iter().max().map_or(0, |&m| m as usize + 1);
        let mut map = vec![u32::MAX; len];
        for (k, &id) in self.ids.iter().enumerate() {
            map[id as usize] = k as u32;
        }
        map
    }

    /// Inverse masses per particle type.
    pub fn inverse_masses(&self) -> Vec<f64> {
        self.masses.iter().map(|m| 1.0 / m).collect()
    }

    /// Total momentum `Σ m v`.
    pub fn momentum(&self) -> Vec3 {
        self.v.iter().zip(&self.types).map(|(v, &t)| v * self.masses[t as usize]).sum()
    }

    /// The unwrapped position of particle `index`.
    pub fn unwrapped(&self, sim_box: &SimBox, index: usize) -> Vec3 {
        sim_box.unwrap(&self.x[index], &self.images[index])
    }
}
