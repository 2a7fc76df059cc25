//! `rbc run SCENE --engine lammps`: the scene's own deck, executed command by command in the
//! in-process LAMMPS, with the same samples the native runner gives its observers.
//!
//! The deck (what a user would run with `lmp -in`) is the single description of the protocol:
//! its commands are passed to LAMMPS one by one, except that `run ${steps}` is split into
//! chunks between samples (so the observers and the progress line see the run as it goes), and
//! after each `minimize` (one per quasi-static stage) a sample closes the stage. A sample reads
//! the membrane's unwrapped positions and velocities and the thermo values the deck defines.

use super::deck::{Deck, DeckOptions, EnergyTerm, AREA_KEYWORD, BROKEN_KEYWORD, PECULIAR_KEYWORD, VOLUME_KEYWORD};
use super::driver::Lammps;
use crate::engine::membrane::MembraneReport;
use crate::engine::minimize::{MinimizeReport, StopReason};
use crate::engine::Thermo;
use crate::scene::model::FIRST_ID;
use crate::scene::native::{Event, Progress, Snapshot, StageOutcome};
use crate::scene::{Model, Protocol};
use crate::Vec3;
use anyhow::{anyhow, Result};
use std::path::Path;

/// The deck's commands, `&`-continued lines joined, comments and blank lines dropped.
fn commands(input: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut pending = String::new();
    for raw in input.lines() {
        let line = raw.split('#').next().unwrap_or("").trim_end();
        if let Some(head) = line.strip_suffix('&') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(line);
        let command = pending.trim().to_string();
        pending.clear();
        if !command.is_empty() {
            out.push(command);
        }
    }
    out
}

/// Unpacks LAMMPS's image flags (`imageint` = int with 10 bits per axis, `LAMMPS_SMALLBIG`).
fn image_of(packed: i32) -> [i32; 3] {
    const MASK: i32 = 1023;
    const MAX: i32 = 512;
    [(packed & MASK) - MAX, ((packed >> 10) & MASK) - MAX, (packed >> 20) - MAX]
}

struct Sampler<'a> {
    model: &'a Model,
    energies: Vec<EnergyTerm>,
    coupling: bool,
}

impl Sampler<'_> {
    fn snapshot(&self, lmp: &mut Lammps) -> Result<Snapshot> {
        let model = self.model;
        let n = model.nmembrane();
        let x = lmp.gather_vec3("x")?;
        let v = lmp.gather_vec3("v")?;
        let images = lmp.gather_i32("image", 1)?;
        let lengths = model.sim_box.len();
        let (mut twice_ke, mut mobile) = (0.0, 0usize);
        let mut membrane_x = vec![Vec3::zeros(); n];
        for (k, slot) in membrane_x.iter_mut().enumerate() {
            // Gathered arrays are in atom-id order from atom 1; membrane id k is atom k + FIRST_ID.
            let i = k + FIRST_ID as usize - 1;
            let image = image_of(images[i]);
            *slot = x[i] + Vec3::new(image[0] as f64 * lengths.x, image[1] as f64 * lengths.y, image[2] as f64 * lengths.z);
            if model.fixed.binary_search(&(k as u32)).is_err() {
                twice_ke += crate::scene::model::MASS * v[i].norm_squared();
                mobile += 1;
            }
        }
        let mut report = MembraneReport { step: lmp.thermo("step")? as u64, ..MembraneReport::default() };
        for e in &self.energies {
            let value = lmp.evaluate(e.keyword())?;
            match e {
                EnergyTerm::Springs => report.springs = value,
                EnergyTerm::Bending => report.bending = value,
                EnergyTerm::LocalArea | EnergyTerm::BilayerLocalArea => report.local_area = value,
                EnergyTerm::GlobalArea => report.global_area = value,
                EnergyTerm::Volume => report.volume = value,
                EnergyTerm::Coupling => report.coupling = value,
                EnergyTerm::AreaRepulsion => report.area_repulsion = value,
            }
        }
        report.cell_area = vec![lmp.evaluate(AREA_KEYWORD)?];
        report.cell_volume = vec![lmp.evaluate(VOLUME_KEYWORD)?];
        if self.coupling {
            report.broken_connections = lmp.evaluate(BROKEN_KEYWORD)? as usize;
        }
        let thermo = Thermo {
            step: report.step,
            time: lmp.thermo("time")?,
            temperature: lmp.thermo("temp")?,
            kinetic_energy: lmp.thermo("ke")?,
            potential_energy: lmp.thermo("pe")?,
            // Not in the decks' thermo output (no observable needs them).
            pressure: f64::NAN,
            pressure_tensor: [f64::NAN; 6],
            momentum: Vec3::from_element(f64::NAN),
        };
        Ok(Snapshot {
            thermo,
            membrane_temperature: if mobile > 0 { twice_ke / (3.0 * mobile as f64) } else { 0.0 },
            fluid_temperature: if model.fluid.is_some() { lmp.evaluate(PECULIAR_KEYWORD)? } else { f64::NAN },
            membrane: report,
            bounce: None,
            x: membrane_x,
            stage: None,
        })
    }
}

/// Runs `model`'s deck in LAMMPS with the plugin at `plugin`, writing the deck, its data file
/// and LAMMPS's log into `dir`; `steps` overrides the step count or the iterations per stage,
/// samples every `every` steps (dynamic scenes) or at the end of each stage.
pub fn drive(model: &Model, dir: &Path, plugin: &Path, steps: Option<u64>, every: u64, mut on: impl FnMut(Event)) -> Result<()> {
    super::driver::check_plugin(plugin)?;
    let deck = Deck::build(model, &DeckOptions { steps, ..DeckOptions::default() })?;
    deck.write(dir)?;
    let text = |p: &Path| p.to_str().map(str::to_string).ok_or_else(|| anyhow!("{} is not UTF-8", p.display()));
    let log = dir.join("log.lammps");
    let args = ["-screen".to_string(), "none".into(), "-log".into(), text(&log)?, "-nocite".into(), "-var".into(), "plugin".into(), text(plugin)?, "-var".into(), "dir".into(), text(dir)?];
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut lmp = Lammps::open(&refs)?;
    let sampler = Sampler { model, energies: deck.energies.clone(), coupling: model.params.two().is_some() && model.terms.coupling_elastic };
    // A fold of a prestressed cell gets the scene's hint after LAMMPS's message.
    let fail = |command: &str, e: super::driver::LammpsError| {
        let message = format!("{e:#}");
        let hint = crate::scene::hints::after_message(&message, &model.params);
        anyhow!("LAMMPS running `{command}` of {} (log: {}): {message}{hint}", deck.input_file(), log.display())
    };
    match &model.protocol {
        Protocol::Dynamics { steps: scene_steps, .. } => {
            let total = steps.unwrap_or(*scene_steps);
            let every = every.max(1);
            let mut setup_done = false;
            for command in commands(&deck.input) {
                if command.split_whitespace().collect::<Vec<_>>() != ["run", "${steps}"] {
                    lmp.command(&command).map_err(|e| fail(&command, e))?;
                    continue;
                }
                on(Event::Sample(&sampler.snapshot(&mut lmp)?));
                let mut step = 0;
                while step < total {
                    let chunk = (every - step % every).min(total - step);
                    let run = format!("run {chunk} pre {} post no", if setup_done { "no" } else { "yes" });
                    lmp.command(&run).map_err(|e| fail(&run, e))?;
                    setup_done = true;
                    step += chunk;
                    if step % every == 0 || step == total {
                        on(Event::Sample(&sampler.snapshot(&mut lmp)?));
                    }
                    on(Event::Progress(Progress::Step { step, steps: total }));
                }
            }
        }
        Protocol::QuasiStatic { stages, minimize } => {
            let max_iterations = steps.unwrap_or(minimize.maxiter);
            let mut index = 0;
            for command in commands(&deck.input) {
                let minimizing = command.starts_with("minimize");
                let before = if minimizing { lmp.thermo("step")? as u64 } else { 0 };
                lmp.command(&command).map_err(|e| fail(&command, e))?;
                if !minimizing {
                    continue;
                }
                let stage = stages.get(index).ok_or_else(|| anyhow!("the deck minimises more often than the scene has stages"))?;
                let mut snapshot = sampler.snapshot(&mut lmp)?;
                let iterations = snapshot.thermo.step - before;
                // LAMMPS's `min_modify norm max` criterion: the largest force norm on a mobile atom.
                let forces = lmp.gather_vec3("f")?;
                let max_force = (0..model.nmembrane())
                    .filter(|k| model.fixed.binary_search(&(*k as u32)).is_err())
                    .map(|k| forces[k + FIRST_ID as usize - 1].norm())
                    .fold(0.0, f64::max);
                // LAMMPS does not hand its stopping criterion out: infer it from what it stops on.
                let reason = if max_force < minimize.ftol {
                    StopReason::ForceTolerance
                } else if iterations >= max_iterations {
                    StopReason::MaxIterations
                } else if minimize.etol > 0.0 {
                    StopReason::EnergyTolerance
                } else {
                    StopReason::UphillLimit
                };
                let report = MinimizeReport { iterations, energy: snapshot.thermo.potential_energy, max_force, reason };
                snapshot.stage = Some(StageOutcome { index, stage: stage.clone(), minimize: report });
                on(Event::Sample(&snapshot));
                index += 1;
                on(Event::Progress(Progress::Iteration { stage: index, stages: stages.len(), iteration: 0, max_iterations, max_force }));
            }
        }
    }
    Ok(())
}
