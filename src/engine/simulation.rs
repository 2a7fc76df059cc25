//! The driver: owns the state, the neighbour list, the DPD table, further force terms and the
//! integrator; runs steps and reports thermo quantities as LAMMPS computes them.

use super::boxes::SimBox;
use super::forces::{DpdForces, PairInput};
use super::integrate::{self, Integrator, Masses};
use super::neighbor::NeighborList;
use super::state::State;
use super::EngineError;
use crate::geom::Vec3;
use crate::kernels::dpd::Dpd;
use crate::kernels::Tally;
use rayon::prelude::*;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Run settings (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub dt: f64,
    /// Seed of the counter-based noise.
    pub seed: u32,
    /// Neighbour-list skin (LAMMPS `neighbor SKIN bin`).
    pub skin: f64,
    pub integrator: Integrator,
    /// Worker threads. The trajectory does not depend on it.
    pub threads: usize,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings { dt: 0.01, seed: 1, skin: 0.3, integrator: Integrator::VelocityVerlet, threads: 1 }
    }
}

/// What a further force term sees: the state (sorted by cell; use `state.ids` or
/// [`State::index_of_ids`] to find particles), the velocities the integrator evaluates
/// forces with (half-kicked, or Groot–Warren's prediction) and the noise counter.
#[derive(Debug, Clone, Copy)]
pub struct ForceContext<'a> {
    pub state: &'a State,
    pub v: &'a [Vec3],
    pub sim_box: &'a SimBox,
    pub step: u64,
    pub dt: f64,
    pub seed: u32,
}

/// A force term beyond the DPD fluid (membrane springs, bending, coupling, walls, ...). Terms
/// are evaluated after the pair forces, one after the other in the order they were added, so
/// the force sum stays independent of the thread count. A term typically holds its topology in
/// global ids and translates it to indices in [`Contribution::reordered`].
pub trait Contribution: Send {
    fn name(&self) -> &str;
    /// The particles were re-sorted: indices changed, ids did not.
    fn reordered(&mut self, state: &State) {
        let _ = state;
    }
    /// Adds this term's forces into `f`; returns its energy and virial.
    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError>;
}

/// A condition on particle motion applied around the drift of each step: walls that bounce
/// fluid particles back, membranes that fluid must not cross. It sees the state before the
/// drift (to remember what it needs, e.g. old positions of the particles it guards) and after
/// it, when it may move particles back and change their velocities. Boundaries run in the
/// order they were added, serially, so the trajectory stays independent of the thread count.
pub trait Boundary: Send {
    fn name(&self) -> &str;
    /// The particles were re-sorted: indices changed, ids did not.
    fn reordered(&mut self, state: &State) {
        let _ = state;
    }
    /// Called just before the drift `x += v Δt` of step `step`.
    fn before_drift(&mut self, state: &State, sim_box: &SimBox, step: u64, dt: f64) -> Result<(), EngineError>;
    /// Called just after it, before the neighbour list is checked.
    fn after_drift(&mut self, state: &mut State, sim_box: &SimBox, step: u64, dt: f64) -> Result<(), EngineError>;
}

/// Thermodynamic output of one step (model units, kB = 1), as LAMMPS's `thermo_style`
/// columns `temp`, `ke`, `pe`, `press` with `thermo_modify norm no`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thermo {
    pub step: u64,
    pub time: f64,
    /// `2 KE / dof` with `dof = 3 N − 3` over the mobile particles (LAMMPS `compute temp`).
    pub temperature: f64,
    pub kinetic_energy: f64,
    pub potential_energy: f64,
    /// `(2 KE + W_xx + W_yy + W_zz) / 3V`, the virial of all force terms included.
    pub pressure: f64,
    /// `(Σ m v_a v_b + W_ab) / V` in the order xx, yy, zz, xy, xz, yz.
    pub pressure_tensor: [f64; 6],
    pub momentum: Vec3,
}

/// Wall time spent per part of the step since the simulation was built.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    pub integrate: Duration,
    pub neighbor: Duration,
    pub pair: Duration,
    pub other_forces: Duration,
}

pub struct Simulation {
    state: State,
    sim_box: SimBox,
    settings: Settings,
    pair: DpdForces,
    neighbors: NeighborList,
    contributions: Vec<Box<dyn Contribution>>,
    boundaries: Vec<Box<dyn Boundary>>,
    pool: Arc<rayon::ThreadPool>,
    inverse_masses: Vec<f64>,
    predicted: Vec<Vec3>,
    step: u64,
    tally: Tally,
    timings: Timings,
}

impl Simulation {
    /// Checks the state against the box and the DPD table, sorts the particles and evaluates
    /// the forces at step 0.
    pub fn new(state: State, sim_box: SimBox, dpd: Dpd, settings: Settings) -> Result<Simulation, EngineError> {
        state.validate()?;
        settings.integrator.validate()?;
        if !(settings.dt.is_finite() && settings.dt > 0.0) {
            return Err(EngineError::BadParameter(format!("timestep Δt = {} must be positive and finite", settings.dt)));
        }
        if dpd.ntypes() < state.masses.len() {
            return Err(EngineError::BadParameter(format!(
                "the DPD table has {} types, the state {}",
                dpd.ntypes(),
                state.masses.len()
            )));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(settings.threads.max(1))
            .build()
            .map_err(|e| EngineError::BadParameter(format!("cannot start {} threads: {e}", settings.threads)))?;
        let pool = Arc::new(pool);
        let pair = DpdForces::new(dpd);
        let mut neighbors = NeighborList::new(&sim_box, pair.max_cutoff(), settings.skin)?;
        // Only the type pairs that interact are listed (LAMMPS lists a pair of zero cut-off
        // only within the skin; the engine not at all).
        let nt = pair.dpd().ntypes();
        let listed = (0..nt * nt).map(|k| pair.dpd().pair(k / nt, k % nt).range_squared() > 0.0).collect();
        neighbors.restrict_to(listed, nt)?;
        let inverse_masses = state.inverse_masses();
        let mut sim = Simulation {
            state,
            sim_box,
            settings,
            pair,
            neighbors,
            contributions: Vec::new(),
            boundaries: Vec::new(),
            pool,
            inverse_masses,
            predicted: Vec::new(),
            step: 0,
            tally: Tally::default(),
            timings: Timings::default(),
        };
        sim.setup()?;
        Ok(sim)
    }

    /// Adds a force term and re-evaluates the forces with it.
    pub fn add_contribution(&mut self, mut term: Box<dyn Contribution>) -> Result<(), EngineError> {
        term.reordered(&self.state);
        self.contributions.push(term);
        self.setup()
    }

    /// Adds a boundary condition; it acts from the next step on.
    pub fn add_boundary(&mut self, mut boundary: Box<dyn Boundary>) {
        boundary.reordered(&self.state);
        self.boundaries.push(boundary);
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn sim_box(&self) -> &SimBox {
        &self.sim_box
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn neighbors(&self) -> &NeighborList {
        &self.neighbors
    }

    pub fn step(&self) -> u64 {
        self.step
    }

    pub fn timings(&self) -> Timings {
        self.timings
    }

    /// Energy and virial of the latest force evaluation, all terms.
    pub fn tally(&self) -> Tally {
        self.tally
    }

    /// What LAMMPS does at the start of each `run`: rebuild the lists and evaluate the forces
    /// at the current step with the current (full-step) velocities.
    pub fn setup(&mut self) -> Result<(), EngineError> {
        let pool = Arc::clone(&self.pool);
        pool.install(|| {
            self.rebuild()?;
            self.compute_forces(false)
        })
    }

    /// Runs `steps` steps after a [`Self::setup`], calling `progress` with the thermo output
    /// and the state every `every` steps (never if `every` is 0), as LAMMPS's `thermo N`
    /// output, but not at the start. Returns the thermo output of the last step.
    pub fn run(&mut self, steps: u64, every: u64, progress: impl FnMut(&Thermo, &State)) -> Result<Thermo, EngineError> {
        self.setup()?;
        self.proceed(steps, every, progress)
    }

    /// As [`Self::run`] without the setup: continues from the forces of the last step
    /// (LAMMPS `run N pre no`), so that consecutive calls make one trajectory.
    pub fn proceed(&mut self, steps: u64, every: u64, mut progress: impl FnMut(&Thermo, &State)) -> Result<Thermo, EngineError> {
        for _ in 0..steps {
            let pool = Arc::clone(&self.pool);
            pool.install(|| self.advance())?;
            if every > 0 && self.step % every == 0 {
                progress(&self.thermo(), &self.state);
            }
        }
        Ok(self.thermo())
    }

    /// One step (module docs of [`integrate`]).
    fn advance(&mut self) -> Result<(), EngineError> {
        let dt = self.settings.dt;
        self.step += 1;
        let t0 = Instant::now();
        for b in &mut self.boundaries {
            b.before_drift(&self.state, &self.sim_box, self.step, dt)?;
        }
        let s = &mut self.state;
        let masses = Masses { types: &s.types, inverse: &self.inverse_masses, frozen: &s.frozen };
        integrate::kick_drift(&mut s.x, &mut s.v, &s.f, masses, dt);
        for b in &mut self.boundaries {
            b.after_drift(&mut self.state, &self.sim_box, self.step, dt)?;
        }
        let t1 = Instant::now();
        self.timings.integrate += t1 - t0;
        if self.neighbors.needs_rebuild(&self.state.x) {
            self.rebuild()?;
        }
        self.timings.neighbor += t1.elapsed();
        self.compute_forces(true)?;
        let t2 = Instant::now();
        let s = &mut self.state;
        let masses = Masses { types: &s.types, inverse: &self.inverse_masses, frozen: &s.frozen };
        integrate::kick(&mut s.v, &s.f, masses, dt);
        self.timings.integrate += t2.elapsed();
        Ok(())
    }

    /// Positions and velocities for in-crate drivers that move particles outside a step (the
    /// minimiser). After moving them, call [`Self::evaluate_forces`].
    pub(crate) fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }

    /// Evaluates the forces at the current positions and velocities without advancing the
    /// step, rebuilding the lists first if a particle moved beyond half the skin; returns the
    /// tally of all terms.
    pub fn evaluate_forces(&mut self) -> Result<Tally, EngineError> {
        let pool = Arc::clone(&self.pool);
        pool.install(|| {
            if self.neighbors.needs_rebuild(&self.state.x) {
                self.rebuild()?;
            }
            self.compute_forces(false)
        })?;
        Ok(self.tally)
    }

    fn rebuild(&mut self) -> Result<(), EngineError> {
        self.neighbors.rebuild(&mut self.state, &self.sim_box)?;
        for term in &mut self.contributions {
            term.reordered(&self.state);
        }
        for b in &mut self.boundaries {
            b.reordered(&self.state);
        }
        Ok(())
    }

    /// Forces at the current step into `state.f`. `in_step` selects the velocities of the
    /// integrator's force evaluation; at setup the forces see the current velocities.
    fn compute_forces(&mut self, in_step: bool) -> Result<(), EngineError> {
        let t0 = Instant::now();
        let s = &mut self.state;
        let v: &[Vec3] = match self.settings.integrator {
            Integrator::GrootWarren { lambda } if in_step => {
                let masses = Masses { types: &s.types, inverse: &self.inverse_masses, frozen: &s.frozen };
                integrate::predict(&mut self.predicted, &s.v, &s.f, masses, self.settings.dt, lambda);
                &self.predicted
            }
            _ => &s.v,
        };
        s.f.par_iter_mut().with_min_len(4096).for_each(|f| *f = Vec3::zeros());
        let input = PairInput {
            x: &s.x,
            v,
            types: &s.types,
            ids: &s.ids,
            seed: self.settings.seed,
            step: self.step,
            dt: self.settings.dt,
        };
        let mut tally = self.pair.accumulate(&self.neighbors, &input, &mut s.f)?;
        let t1 = Instant::now();
        self.timings.pair += t1 - t0;
        if !self.contributions.is_empty() {
            let mut f = std::mem::take(&mut s.f);
            let ctx = ForceContext {
                state: s,
                v,
                sim_box: &self.sim_box,
                step: self.step,
                dt: self.settings.dt,
                seed: self.settings.seed,
            };
            let result = self.contributions.iter_mut().try_for_each(|term| {
                tally += term.add_forces(&ctx, &mut f)?;
                Ok(())
            });
            s.f = f;
            result?;
            self.timings.other_forces += t1.elapsed();
        }
        self.tally = tally;
        Ok(())
    }

    /// Thermo quantities of the current step.
    pub fn thermo(&self) -> Thermo {
        let s = &self.state;
        let (mut twice_ke, mut kinetic, mut momentum, mut mobile) = (0.0, [0.0; 6], Vec3::zeros(), 0usize);
        for i in 0..s.len() {
            let m = s.masses[s.types[i] as usize];
            let v = s.v[i];
            momentum += v * m;
            if s.frozen[i] {
                continue;
            }
            mobile += 1;
            twice_ke += m * v.norm_squared();
            let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
            for (k, (a, b)) in pairs.into_iter().enumerate() {
                kinetic[k] += m * v[a] * v[b];
            }
        }
        let dof = 3.0 * mobile as f64 - 3.0;
        let volume = self.sim_box.volume();
        let w = self.tally.virial;
        let pressure_tensor = std::array::from_fn(|k| (kinetic[k] + w[k]) / volume);
        Thermo {
            step: self.step,
            time: self.step as f64 * self.settings.dt,
            temperature: if dof > 0.0 { twice_ke / dof } else { 0.0 },
            kinetic_energy: 0.5 * twice_ke,
            potential_energy: self.tally.energy,
            pressure: (twice_ke + w[0] + w[1] + w[2]) / (3.0 * volume),
            pressure_tensor,
            momentum,
        }
    }
}
