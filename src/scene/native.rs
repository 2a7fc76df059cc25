//! A [`Model`] run on the native engine: the one place where a scene becomes an engine
//! [`Simulation`] (terms, boundaries, loads) and where its protocol is driven.
//!
//! [`simulation`] assembles, from the model alone:
//! - the membrane with exactly `model.terms` ([`MembraneForces`]);
//! - with fluid, the bounce-back of fluid on the bilayers ([`MembraneBounceBack`]; leaks are
//!   counted, and reported, at every thermo sample);
//! - with walls, their bounce-back ([`WallBounceBack`]; the frozen layers beyond them are
//!   already in `model.initial`) and, for channel flow, the [`BodyForce`] on the fluid;
//! - the loads, changed per stage, exactly as `model.load` states them: the tweezers' patch
//!   forces on the patches' ids and the micropipette (contact and suction on the bilayer).
//!
//! Held vertices are `frozen` in `model.initial` and need nothing here.
//!
//! [`NativeRun::drive`] then runs the protocol: velocity Verlet for `Dynamics`, one FIRE
//! minimisation per stage (load and target volume set first, FIRE starting at the model's
//! [`FIRE_DT0`]) for `QuasiStatic`, and hands
//! [`Snapshot`]s of the membrane (and [`Progress`]) to the caller, which computes the
//! observables ([`crate::observe`]) and writes the files.

use super::model::{types, Load, Model, Protocol, Stage, FIRE_DT0, FIRST_ID};
use super::spec::MinimizeMethod;
use super::thermal::PeculiarBins;
use super::{hints, SceneError};
use crate::engine::bounce::{BounceReport, LeakPolicy, MembraneBounceBack};
use crate::engine::loads::{PatchHandle, PatchLoad, PipetteHandle, PipetteLoad};
use crate::engine::membrane::{MembraneForces, MembraneReport};
use crate::engine::fire2::minimize_fire2;
use crate::engine::lbfgs::minimize_lbfgs;
use crate::engine::minimize::{MinimizeReport, MinimizeStep, StopCriteria, StopReason};
use crate::engine::walls::{BodyForce, WallBounceBack};
use crate::engine::{Contribution, EngineError, ForceContext, Settings, Simulation, State, Thermo};
use crate::kernels::pipette::{Contact, Pipette};
use crate::kernels::Tally;
use crate::Vec3;
use std::sync::{Arc, Mutex};

/// A force term the simulation owns but the scene still reaches between stages (to change the
/// target volume): the simulation holds the term through this, the scene keeps the `Arc`.
struct Shared<T>(Arc<Mutex<T>>);

impl<T: Contribution> Contribution for Shared<T> {
    fn name(&self) -> &str {
        "shared term"
    }
    fn reordered(&mut self, state: &State) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).reordered(state)
    }
    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).add_forces(ctx, f)
    }
}

/// The handles through which the stages set the load.
enum LoadHandles {
    None,
    /// Force `+F x̂` on `plus`, `−F x̂` on `minus`.
    Patches { minus: PatchHandle, plus: PatchHandle },
    Pipette(PipetteHandle),
}

/// A scene's engine simulation with the handles its protocol and its observers need.
pub struct NativeRun {
    pub sim: Simulation,
    membrane: Arc<Mutex<MembraneForces>>,
    report: Arc<Mutex<MembraneReport>>,
    bounce: Option<Arc<Mutex<BounceReport>>>,
    load: LoadHandles,
    nmembrane: usize,
    thermal: Option<PeculiarBins>,
}

/// The outcome of one quasi-static stage.
#[derive(Debug, Clone, PartialEq)]
pub struct StageOutcome {
    pub index: usize,
    pub stage: Stage,
    pub minimize: MinimizeReport,
}

impl StageOutcome {
    /// The minimisation stopped at a tolerance (force, or energy where the scene sets etol),
    /// not at the iteration or uphill-restart limit.
    pub fn converged(&self) -> bool {
        matches!(self.minimize.reason, StopReason::ForceTolerance | StopReason::EnergyTolerance)
    }
}

/// What the observers see at a sample: thermo, the membrane's energies and (unwrapped)
/// positions in membrane-id order, all in model units.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub thermo: Thermo,
    /// `Σ m v² / 3n` over the mobile membrane particles (kB = 1).
    pub membrane_temperature: f64,
    /// The fluid's thermal temperature, its flow removed ([`super::thermal`]; kB = 1); NaN
    /// without fluid.
    pub fluid_temperature: f64,
    pub membrane: MembraneReport,
    pub bounce: Option<BounceReport>,
    /// Membrane positions, unwrapped, index = membrane id.
    pub x: Vec<Vec3>,
    /// Set for the sample that closes a quasi-static stage.
    pub stage: Option<StageOutcome>,
}

/// How far a run is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    Step { step: u64, steps: u64 },
    Iteration { stage: usize, stages: usize, iteration: u64, max_iterations: u64, max_force: f64 },
}

impl Progress {
    /// Fraction done, 0..1 (a stage counts as done at its iteration limit).
    pub fn fraction(&self) -> f64 {
        match *self {
            Progress::Step { step, steps } => step as f64 / steps.max(1) as f64,
            Progress::Iteration { stage, stages, iteration, max_iterations, .. } => {
                (stage as f64 + (iteration as f64 / max_iterations.max(1) as f64).min(1.0)) / stages.max(1) as f64
            }
        }
    }
}

/// What [`NativeRun::drive`] reports to its caller.
#[derive(Debug)]
pub enum Event<'a> {
    Sample(&'a Snapshot),
    Progress(Progress),
    /// The state in which the run stopped with an error (dynamics: at the failing step;
    /// quasi-static: where the failing minimisation left it), sent once before the error
    /// returns, so that it can be written as the trajectory's last frame. Not a sample: its
    /// numbers may be the blown-up ones.
    Failed(&'a Snapshot),
}

fn engine(e: EngineError) -> SceneError {
    SceneError::Engine(e.to_string())
}

/// The engine error with the scene's hint for it ([`hints::after`]).
fn hinted(model: &Model, e: EngineError) -> String {
    format!("{e}{}", hints::after(&e, &model.terms, &model.params))
}

/// The engine simulation of `model` on `threads` worker threads (see the module docs).
pub fn simulation(model: &Model, threads: usize) -> Result<NativeRun, SceneError> {
    let dt = match model.protocol {
        Protocol::Dynamics { dt, .. } => dt,
        Protocol::QuasiStatic { .. } => FIRE_DT0,
    };
    let settings = Settings { dt, seed: model.scene.seed, threads: threads.max(1), ..Settings::default() };
    let mut sim = Simulation::new(model.initial.clone(), model.sim_box, model.dpd.clone(), settings).map_err(engine)?;
    let p = &model.params;
    let forces = MembraneForces::new(&model.membrane, p.two(), p.one(), model.terms, FIRST_ID).map_err(engine)?;
    let report = forces.report();
    let membrane = Arc::new(Mutex::new(forces));
    // Adding the term evaluates it: a mesh that folds at rest stops here.
    sim.add_contribution(Box::new(Shared(Arc::clone(&membrane)))).map_err(|e| SceneError::Engine(hinted(model, e)))?;
    let bounce = match model.fluid {
        Some(_) => {
            let check_every = model.scene.run.thermo_every.max(1);
            let b = MembraneBounceBack::new(&model.membrane, FIRST_ID, types::INNER, types::OUTER, check_every, LeakPolicy::Count)
                .map_err(engine)?;
            let r = b.report();
            sim.add_boundary(Box::new(b));
            Some(r)
        }
        None => None,
    };
    if let Some(w) = &model.walls {
        sim.add_boundary(Box::new(WallBounceBack::new(w.channel(&model.sim_box)?)));
        if w.body_force != 0.0 {
            let g = BodyForce::new(Vec3::new(w.body_force, 0.0, 0.0), vec![types::INNER, types::OUTER], None).map_err(engine)?;
            sim.add_contribution(Box::new(g)).map_err(engine)?;
        }
    }
    let load = match &model.load {
        Load::None => LoadHandles::None,
        Load::Patches { minus, plus } => {
            let patch = |ids: &[u32]| PatchLoad::new(Vec3::zeros(), ids.to_vec(), FIRST_ID).map_err(engine);
            let (minus, plus) = (patch(minus)?, patch(plus)?);
            let handles = LoadHandles::Patches { minus: minus.handle(), plus: plus.handle() };
            sim.add_contribution(Box::new(minus)).map_err(engine)?;
            sim.add_contribution(Box::new(plus)).map_err(engine)?;
            handles
        }
        Load::Pipette { mouth, axis, radius, rim, contact_stiffness, contact_range } => {
            let pipette = Pipette::new(*mouth, *axis, *radius, *rim).map_err(|e| SceneError::Engine(format!("pipette: {e}")))?;
            let contact = Contact::new(*contact_stiffness, *contact_range, &pipette).map_err(|e| SceneError::Engine(format!("pipette: {e}")))?;
            let term = PipetteLoad::for_membrane(&model.membrane, FIRST_ID, pipette, contact, 0.0).map_err(engine)?;
            let handle = term.handle();
            sim.add_contribution(Box::new(term)).map_err(engine)?;
            LoadHandles::Pipette(handle)
        }
    };
    Ok(NativeRun { sim, membrane, report, bounce, load, nmembrane: model.nmembrane(), thermal: PeculiarBins::of(model) })
}

impl NativeRun {
    /// The membrane's state now.
    pub fn snapshot(&self) -> Snapshot {
        let s = self.sim.state();
        let mut x = vec![Vec3::zeros(); self.nmembrane];
        let (mut twice_ke, mut mobile) = (0.0, 0usize);
        for i in 0..s.len() {
            let id = (s.ids[i] - FIRST_ID) as usize;
            if id < self.nmembrane {
                x[id] = s.unwrapped(self.sim.sim_box(), i);
                if !s.frozen[i] {
                    twice_ke += s.masses[s.types[i] as usize] * s.v[i].norm_squared();
                    mobile += 1;
                }
            }
        }
        Snapshot {
            thermo: self.sim.thermo(),
            membrane_temperature: if mobile > 0 { twice_ke / (3.0 * mobile as f64) } else { 0.0 },
            fluid_temperature: self.thermal.map_or(f64::NAN, |t| t.temperature(s)),
            membrane: self.report.lock().unwrap_or_else(|e| e.into_inner()).clone(),
            bounce: self.bounce.as_ref().map(|b| *b.lock().unwrap_or_else(|e| e.into_inner())),
            x,
            stage: None,
        }
    }

    /// Sets the target volume (a multiple of V0) and the load of a quasi-static stage.
    pub fn set_stage(&mut self, stage: &Stage) -> Result<(), SceneError> {
        self.membrane.lock().unwrap_or_else(|e| e.into_inner()).set_volume_ratio(stage.volume_ratio).map_err(engine)?;
        match &self.load {
            LoadHandles::None => {}
            LoadHandles::Patches { minus, plus } => {
                plus.set_force(Vec3::new(stage.load, 0.0, 0.0)).map_err(engine)?;
                minus.set_force(Vec3::new(-stage.load, 0.0, 0.0)).map_err(engine)?;
            }
            LoadHandles::Pipette(p) => p.set_pressure(stage.load).map_err(engine)?,
        }
        Ok(())
    }

    /// Runs `model`'s protocol: the scene's `equilibrate` steps unobserved, then `steps`
    /// (default the scene's) with a sample at their start, every `every` steps and at the last
    /// step, or each stage (`steps` then overrides the iteration limit of
    /// its minimisation) with a sample at its end.
    pub fn drive(&mut self, model: &Model, steps: Option<u64>, every: u64, mut on: impl FnMut(Event)) -> Result<(), SceneError> {
        match &model.protocol {
            Protocol::Dynamics { steps: scene_steps, .. } => {
                let relax = model.scene.run.equilibrate;
                let total = relax + steps.unwrap_or(*scene_steps);
                let every = every.max(1);
                let report_every = (total / 200).max(1);
                self.sim.setup().map_err(|e| SceneError::Run(format!("setting up the run: {}", hinted(model, e))))?;
                // The relaxation stage: steps without samples.
                let mut step = 0;
                while step < relax {
                    let to = ((step / report_every + 1) * report_every).min(relax);
                    if let Err(e) = self.sim.proceed(to - step, 0, |_, _| {}) {
                        on(Event::Failed(&self.snapshot()));
                        return Err(SceneError::Run(format!("relaxing, steps {} to {to}: {}", step + 1, hinted(model, e))));
                    }
                    step = to;
                    on(Event::Progress(Progress::Step { step, steps: total }));
                }
                on(Event::Sample(&self.snapshot()));
                while step < total {
                    let next_sample = (step / every + 1) * every;
                    let next_report = (step / report_every + 1) * report_every;
                    let to = next_sample.min(next_report).min(total);
                    if let Err(e) = self.sim.proceed(to - step, 0, |_, _| {}) {
                        on(Event::Failed(&self.snapshot()));
                        return Err(SceneError::Run(format!("running steps {} to {to}: {}", step + 1, hinted(model, e))));
                    }
                    step = to;
                    // The last step is always sampled, whatever its remainder.
                    if step % every == 0 || step == total {
                        on(Event::Sample(&self.snapshot()));
                    }
                    on(Event::Progress(Progress::Step { step, steps: total }));
                }
            }
            Protocol::QuasiStatic { stages, minimize: spec } => {
                let max_iterations = steps.unwrap_or(spec.maxiter);
                let stop = StopCriteria { etol: spec.etol, ftol: spec.ftol, max_iterations };
                let fire = spec.fire();
                for (index, stage) in stages.iter().enumerate() {
                    // Each stage starts from the previous stage's shape (a continuation in the
                    // load); one that stops short of the tolerance is reported and the next runs.
                    let phase = |e: EngineError| {
                        let at = format!("minimising stage {} of {} ({})", index + 1, stages.len(), stage.label);
                        let hint = hints::after(&e, &model.terms, &model.params);
                        match e {
                            EngineError::Minimize { iteration, problem } => SceneError::Run(format!("{at}, iteration {iteration}: {problem}{hint}")),
                            EngineError::MinimizeForces { iteration, source } => SceneError::Run(format!("{at}, iteration {iteration}: {}{hint}", source.without_step())),
                            e => SceneError::Run(format!("{at}: {e}{hint}")),
                        }
                    };
                    self.set_stage(stage).map_err(|e| SceneError::Run(format!("setting the load of stage {} ({}): {e}", index + 1, stage.label)))?;
                    let progress = |it: &MinimizeStep| {
                        if it.iteration % 50 == 0 {
                            on(Event::Progress(Progress::Iteration {
                                stage: index,
                                stages: stages.len(),
                                iteration: it.iteration,
                                max_iterations,
                                max_force: it.max_force,
                            }));
                        }
                    };
                    let minimized = match spec.method {
                        MinimizeMethod::Fire => minimize_fire2(&mut self.sim, &fire, FIRE_DT0, &stop, progress),
                        MinimizeMethod::Lbfgs => minimize_lbfgs(&mut self.sim, &spec.lbfgs(), &stop, progress),
                    };
                    let minimized = match minimized {
                        Ok(m) => m,
                        Err(e) => {
                            on(Event::Failed(&self.snapshot()));
                            return Err(phase(e));
                        }
                    };
                    let mut snapshot = self.snapshot();
                    snapshot.stage = Some(StageOutcome { index, stage: stage.clone(), minimize: minimized });
                    on(Event::Sample(&snapshot));
                    let done = Progress::Iteration { stage: index + 1, stages: stages.len(), iteration: 0, max_iterations, max_force: minimized.max_force };
                    on(Event::Progress(done));
                }
            }
        }
        Ok(())
    }
}
