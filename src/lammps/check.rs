//! The runs behind `rbc check` (see `scene::check` for what is compared and why): a scene's
//! deck in LAMMPS through the in-process driver, and the same model on the native engine.

use super::deck::{Deck, DeckOptions};
use super::driver::Lammps;
use crate::scene::check::{self as plan, CheckReport, TermReport, TrajectoryReport};
use crate::engine::minimize::StopReason;
use crate::scene::native::{self, Event};
use crate::scene::model::FIRST_ID;
use crate::scene::{Model, Protocol};
use crate::Vec3;
use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};

/// A scratch folder for the decks of one check, removed when dropped.
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> Result<Scratch> {
        let dir = std::env::temp_dir().join(format!("rbc-check-{}-{tag}-{}", std::process::id(), unique()));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(Scratch(dir))
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Scratch {
    /// Keeps the folder (a failed LAMMPS run's deck, data file and log) and says where it is.
    pub fn keep(self, e: anyhow::Error) -> anyhow::Error {
        let dir = self.0.clone();
        std::mem::forget(self);
        e.context(format!("the deck, data file and LAMMPS log of this run are kept in {}", dir.display()))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Writes `deck` into `dir` and runs it in a fresh in-process LAMMPS with the plugin at
/// `plugin`, the `-var` overrides `vars` applied. Returns LAMMPS for reading results.
pub fn run_deck(deck: &Deck, dir: &Path, plugin: &Path, vars: &[(&str, String)]) -> Result<Lammps> {
    super::driver::check_plugin(plugin)?;
    deck.write(dir)?;
    let plugin = plugin.to_str().ok_or_else(|| anyhow!("plugin path {} is not UTF-8", plugin.display()))?;
    let dir_text = dir.to_str().ok_or_else(|| anyhow!("scratch path {} is not UTF-8", dir.display()))?;
    let mut args: Vec<String> = ["-screen", "none", "-log", "none", "-nocite", "-var", "plugin", plugin, "-var", "dir", dir_text]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for (name, value) in vars {
        args.extend(["-var".to_string(), name.to_string(), value.clone()]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut lmp = Lammps::open(&refs)?;
    let input = dir.join(deck.input_file());
    lmp.command(&format!("include {}", input.display())).with_context(|| format!("LAMMPS running {}", input.display()))?;
    Ok(lmp)
}

/// Forces ordered by atom id (index = atom id − 1 = engine id) and the potential energy of
/// LAMMPS now (the decks print thermo with `norm no`).
fn lammps_forces(lmp: &mut Lammps) -> Result<(Vec<Vec3>, f64)> {
    Ok((lmp.gather_vec3("f")?, lmp.thermo("pe")?))
}

/// Forces by engine id and the potential energy of the native engine at step 0 (with the
/// stage's load and volume target applied, if any).
fn native_forces(model: &Model, stage: Option<usize>) -> Result<(Vec<Vec3>, f64)> {
    let mut run = native::simulation(model, 1)?;
    if let (Some(k), Protocol::QuasiStatic { stages, .. }) = (stage, &model.protocol) {
        run.set_stage(&stages[k])?;
    }
    let tally = run.sim.evaluate_forces()?;
    let s = run.sim.state();
    let mut by_id = vec![Vec3::zeros(); s.len()];
    for i in 0..s.len() {
        by_id[(s.ids[i] - FIRST_ID) as usize] = s.f[i];
    }
    Ok((by_id, tally.energy))
}

/// Step-0 forces of one term: the deck of `lammps` in LAMMPS against `native` on the engine
/// (the same model, except in tests that prove the comparison can fail).
pub fn term_report(term: &str, lammps: &Model, native: &Model, plugin: &Path, stage: Option<usize>) -> Result<TermReport> {
    // A plugin that cannot load fails here, before there is a run whose files to keep.
    super::driver::check_plugin(plugin)?;
    let scratch = Scratch::new(term)?;
    let options = DeckOptions { setup_only: true, setup_stage: stage, ..DeckOptions::default() };
    let deck = Deck::build(lammps, &options).with_context(|| format!("deck of the {term} term"))?;
    let mut lmp = match run_deck(&deck, scratch.path(), plugin, &[]) {
        Ok(lmp) => lmp,
        Err(e) => return Err(scratch.keep(e)),
    };
    let (f_lammps, e_lammps) = lammps_forces(&mut lmp)?;
    drop(lmp);
    let (f_native, e_native) = native_forces(native, stage).with_context(|| format!("native {term} term"))?;
    if f_lammps.len() != f_native.len() {
        bail!("{term}: LAMMPS has {} atoms, the engine {}", f_lammps.len(), f_native.len());
    }
    Ok(TermReport {
        term: term.to_string(),
        max_rel_force_error: plan::relative_force_error(&f_lammps, &f_native),
        max_force: f_native.iter().map(|f| f.norm()).fold(0.0, f64::max),
        energy_native: e_native,
        energy_lammps: e_lammps,
        rel_energy_error: plan::relative_error(e_lammps, e_native),
    })
}

/// Step-0 forces of each term alone, LAMMPS against native.
pub fn compare_terms(model: &Model, plugin: &Path) -> Result<Vec<TermReport>> {
    let stage = plan::check_stage(model);
    plan::term_cases(model).iter().map(|case| term_report(case.term, &case.model, &case.model, plugin, stage)).collect()
}

/// The largest position deviation and the membrane id where it is.
fn largest_deviation(a: &[Vec3], b: &[Vec3]) -> (f64, usize) {
    a.iter().zip(b).enumerate().map(|(k, (p, q))| ((p - q).norm(), k)).fold((0.0, 0), |m, d| if d.0 > m.0 { d } else { m })
}

/// The short trajectory: dynamic scenes step by step, quasi-static ones stage by stage (the
/// first two stages).
pub fn compare_trajectory(model: &Model, plugin: &Path) -> Result<TrajectoryReport> {
    compare_trajectories(model, model, plugin)
}

/// [`compare_trajectory`] of the deck of `lammps` against `native` on the engine.
pub fn compare_trajectories(lammps: &Model, native: &Model, plugin: &Path) -> Result<TrajectoryReport> {
    let truncated = |m: &Model| {
        let mut m = m.clone();
        if let Protocol::QuasiStatic { stages, .. } = &mut m.protocol {
            stages.truncate(2);
        }
        m
    };
    let (model, native_model) = (truncated(lammps), truncated(native));
    let dynamic = matches!(model.protocol, Protocol::Dynamics { .. });
    let steps = dynamic.then_some(plan::TRAJECTORY_STEPS);
    // Each sample: membrane positions and, for a stage, whether its minimisation converged.
    let keep = |samples: &mut Vec<(Vec<Vec3>, bool)>, event: Event| {
        if let Event::Sample(s) = event {
            match &s.stage {
                Some(o) => samples.push((s.x.clone(), o.minimize.reason == StopReason::ForceTolerance)),
                None if dynamic => samples.push((s.x.clone(), true)),
                None => {}
            }
        }
    };
    super::driver::check_plugin(plugin)?;
    let scratch = Scratch::new("trajectory")?;
    let mut in_lammps = Vec::new();
    if let Err(e) = super::run::drive(&model, scratch.path(), plugin, steps, 1, |e| keep(&mut in_lammps, e)) {
        return Err(scratch.keep(e));
    }
    let mut in_engine = Vec::new();
    native::simulation(&native_model, 1)?.drive(&native_model, steps, 1, |e| keep(&mut in_engine, e))?;
    if in_lammps.len() != in_engine.len() {
        bail!("LAMMPS gave {} samples, the engine {}", in_lammps.len(), in_engine.len());
    }
    // Dynamics: after every step (the first sample is the common start). Stages: judged only
    // where both minimisations reached ftol; unconverged FIRE runs of the two codes take
    // different paths, so their end shapes say nothing about the forces.
    let compared: Vec<((f64, usize), bool)> = in_lammps
        .iter()
        .zip(&in_engine)
        .skip(usize::from(dynamic))
        .map(|(a, b)| (largest_deviation(&a.0, &b.0), a.1 && b.1))
        .collect();
    let max_deviation: Vec<f64> = compared.iter().map(|c| c.0 .0).collect();
    let judged: Vec<bool> = compared.iter().map(|c| c.1).collect();
    let first_divergence = compared
        .iter()
        .enumerate()
        .find(|(_, c)| c.1 && c.0 .0 > plan::DIVERGENCE)
        .map(|(k, &((deviation, id), _))| plan::Divergence { frame: k as u64 + 1, atom: id as u64 + FIRST_ID as u64, deviation });
    Ok(TrajectoryReport {
        kind: if dynamic { "dynamics" } else { "minimisation" }.to_string(),
        steps: steps.unwrap_or(max_deviation.len() as u64),
        max_deviation,
        judged,
        first_divergence,
        tolerance: if dynamic { plan::TRAJECTORY_TOLERANCE } else { plan::MINIMUM_TOLERANCE },
    })
}

/// The whole check of one scene.
pub fn check(model: &Model, plugin: &Path) -> Result<CheckReport> {
    let terms = compare_terms(model, plugin)?;
    let trajectory = compare_trajectory(model, plugin)?;
    Ok(CheckReport::new(&model.scene.name, terms, Some(trajectory)))
}
