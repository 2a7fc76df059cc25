//! The runs behind `rbc check` (see `scene::check` for what is compared and why): a scene's
//! deck in LAMMPS through the in-process driver, and the same model on the native engine.

use super::deck::{Deck, DeckOptions};
use super::driver::Lammps;
use crate::scene::check::{self as plan, CheckReport, TermReport, TrajectoryReport};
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
    let scratch = Scratch::new(term)?;
    let options = DeckOptions { setup_only: true, setup_stage: stage, ..DeckOptions::default() };
    let deck = Deck::build(lammps, &options).with_context(|| format!("deck of the {term} term"))?;
    let mut lmp = run_deck(&deck, scratch.path(), plugin, &[])?;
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

/// Membrane positions (unwrapped, by id) of each frame of a LAMMPS text dump with columns
/// `id mol type x y z ix iy iz ...`.
fn read_dump(path: &Path, nmembrane: usize) -> Result<Vec<Vec<Vec3>>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut frames = Vec::new();
    let mut lines = text.lines();
    let bad = |what: &str| anyhow!("{}: malformed dump ({what})", path.display());
    while let Some(line) = lines.next() {
        if line != "ITEM: TIMESTEP" {
            continue;
        }
        lines.next();
        lines.next();
        let n: usize = lines.next().and_then(|l| l.trim().parse().ok()).ok_or_else(|| bad("atom count"))?;
        lines.next();
        let mut lengths = [0.0; 3];
        for l in lengths.iter_mut() {
            let bounds: Vec<f64> = lines.next().ok_or_else(|| bad("box"))?.split_whitespace().filter_map(|w| w.parse().ok()).collect();
            *l = bounds.get(1).zip(bounds.first()).map(|(hi, lo)| hi - lo).ok_or_else(|| bad("box bounds"))?;
        }
        lines.next();
        let mut x = vec![Vec3::zeros(); nmembrane];
        for _ in 0..n {
            let w: Vec<f64> = lines.next().ok_or_else(|| bad("atoms"))?.split_whitespace().filter_map(|w| w.parse().ok()).collect();
            if w.len() < 9 {
                return Err(bad("columns"));
            }
            let id = w[0] as usize - 1;
            if id < nmembrane {
                x[id] = Vec3::new(w[3] + w[6] * lengths[0], w[4] + w[7] * lengths[1], w[5] + w[8] * lengths[2]);
            }
        }
        frames.push(x);
    }
    Ok(frames)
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
    let scratch = Scratch::new("trajectory")?;
    let deck = Deck::build(&model, &DeckOptions { steps, ..DeckOptions::default() })?;
    let vars = if dynamic { vec![("dump_every", "1".to_string())] } else { Vec::new() };
    drop(run_deck(&deck, scratch.path(), plugin, &vars)?);
    let frames = read_dump(&scratch.path().join(format!("{}.lammpstrj", model.scene.name)), model.nmembrane())?;

    let mut run = native::simulation(&native_model, 1)?;
    let mut native_frames = Vec::new();
    run.drive(&native_model, steps, 1, |event| {
        if let Event::Sample(s) = event {
            if dynamic || s.stage.is_some() {
                native_frames.push(s.x.clone());
            }
        }
    })?;
    // The dynamic dump starts with step 0, as does the engine's first sample.
    if frames.len() != native_frames.len() {
        bail!("LAMMPS wrote {} frames, the engine {}", frames.len(), native_frames.len());
    }
    let compared: Vec<(f64, usize)> =
        frames.iter().zip(&native_frames).skip(usize::from(dynamic)).map(|(a, b)| largest_deviation(a, b)).collect();
    let max_deviation: Vec<f64> = compared.iter().map(|d| d.0).collect();
    let first_divergence = compared
        .iter()
        .enumerate()
        .find(|(_, d)| d.0 > plan::DIVERGENCE)
        .map(|(k, &(deviation, id))| plan::Divergence { frame: k as u64 + 1, atom: id as u64 + FIRST_ID as u64, deviation });
    Ok(TrajectoryReport {
        kind: if dynamic { "dynamics" } else { "minimisation" }.to_string(),
        steps: steps.unwrap_or(max_deviation.len() as u64),
        max_deviation,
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
