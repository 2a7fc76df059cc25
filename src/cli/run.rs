//! `rbc run SCENE`: a scene (built-in name or TOML file) on the native engine, with its
//! observables as CSV and PNG, the thermo columns, a LAMMPS-style trajectory and a progress
//! line (docs/run.md).

use crate::model::units::Quantity;
use crate::observe::summary::RunFacts;
use crate::observe::{dump, plot, thermo, Observer, Table};
use crate::scene::model::Protocol;
use crate::scene::native::{self, Event, Progress};
use crate::scene::{Model, SourcedScene};
use anyhow::Context;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scene `rbc run` runs when none is named, as shipped: optical-tweezers stretching, a
/// quasi-static result that converges in about a minute and has a measurement to compare with
/// (Mills et al. 2004; docs/quasistatic.md).
pub const DEFAULT_SCENE: &str = "stretching";

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Engine {
    /// The native Rust engine.
    Native,
    /// LAMMPS with the rbc plugin, in process (needs the `lammps` feature and the plugin).
    Lammps,
}

/// Run a scene and write its observables, thermo, trajectory and a plot.
///
/// SCENE is a built-in scene (stretching, micropipette, fluctuations, tank-treading,
/// channel-flow) or a scene file (TOML, docs/scenes.md). Without SCENE, the built-in
/// `stretching` scene runs as shipped: a two-component cell pulled by two bead patches at
/// 0-200 pN, one minimisation per force, compared with the optical-tweezers measurements of
/// Mills et al. (2004) (about a minute on two cores).
///
/// Units. Scene files are in physical units (µm, pN, Pa, Pa·s, J, K, 1/s); the engine works in
/// the model units the scene's [units] match derives (`rbc units` prints them). The outputs
/// are physical, each column naming its unit: observables.csv (µm, nm, pN, Pa, s, Hz, degrees),
/// thermo.csv (s, K, energies in kBT, A/A0, V/V0). The trajectory traj.lammpstrj is in model
/// lengths (µm × diameter_model / diameter; 1 µm in the default match), ids and types 1-based.
///
/// --steps overrides the scene's step count (dynamic scenes) or the iteration limit of each
/// minimisation (quasi-static scenes: stretching, micropipette).
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Built-in scene name or path to a scene file (default: stretching).
    pub scene: Option<String>,
    /// Which engine runs the scene.
    #[arg(long, value_enum, default_value_t = Engine::Native)]
    pub engine: Engine,
    /// Steps to run (dynamic scenes) or iterations per stage (quasi-static scenes).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Worker threads (the trajectory does not depend on it).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Output folder (created; default out/<scene name>).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The LAMMPS plugin for --engine lammps: default `$RBC_LAMMPS_PLUGIN`, else
    /// `librbc_lammps_plugin.so` next to this executable.
    #[arg(long)]
    pub plugin: Option<PathBuf>,    /// Change a scene field (KEY=VALUE, TOML value; repeatable): e.g. --set cell.nv=3000.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = super::parse_set, long_help = super::SET_HELP)]
    pub set: Vec<crate::scene::Override>,
}

fn create(path: &Path) -> anyhow::Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path).with_context(|| format!("creating {}", path.display()))?))
}

/// The progress line on stderr, at most a few times a second.
pub(super) struct ProgressLine {
    pub(super) started: Instant,
    pub(super) last: Option<Instant>,
}

impl ProgressLine {
    pub(super) fn show(&mut self, p: &Progress) {
        let now = Instant::now();
        let fraction = p.fraction();
        if fraction < 1.0 && self.last.is_some_and(|t| (now - t).as_secs_f64() < 0.25) {
            return;
        }
        self.last = Some(now);
        let elapsed = self.started.elapsed().as_secs_f64();
        let eta = if fraction > 0.0 { format!("{:.0} s", elapsed * (1.0 - fraction) / fraction) } else { "?".into() };
        let what = match *p {
            Progress::Step { step, steps } => format!("step {step}/{steps}"),
            Progress::Iteration { stage, stages, iteration, max_force, .. } => {
                format!("stage {}/{stages}, iteration {iteration}, max force {max_force:.2e}", (stage + 1).min(stages))
            }
        };
        eprint!("\r  {what}  {:5.1} %  elapsed {elapsed:.0} s  ETA {eta}      ", 100.0 * fraction);
    }
}

/// The files a run writes, and the first write error (reported at the end).
struct Outputs {
    observables: BufWriter<File>,
    thermo: BufWriter<File>,
    trajectory: BufWriter<File>,
    error: Option<std::io::Error>,
    /// The timestep of the frame holding the state a failed run stopped in.
    failed_frame: Option<u64>,
}

impl Outputs {
    fn keep(&mut self, result: std::io::Result<()>) {
        if let Err(e) = result {
            self.error.get_or_insert(e);
        }
    }
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let name = args.scene.as_deref().unwrap_or(DEFAULT_SCENE);
    let plugin = match args.engine {
        Engine::Lammps => Some(super::check::plugin_path(args.plugin.clone())?),
        Engine::Native => None,
    };
    let steps = args.steps;
    let sourced = SourcedScene::load_with(name, &args.set)?;
    let dir = args.output.clone().unwrap_or_else(|| PathBuf::from("out").join(&sourced.scene.name));
    // The trajectory grows with the steps: refuse one the folder cannot hold before the run
    // (LAMMPS writes its own dump beside rbc's).
    let line = crate::scene::budget::NATIVE_FRAME_LINE + if plugin.is_some() { crate::scene::budget::LAMMPS_FRAME_LINE } else { 0 };
    crate::scene::budget::check_trajectory(&sourced, &crate::scene::budget::check(&sourced)?, steps, line, &dir, 0.0)?;
    let model = Model::build(&sourced)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    remove_stale_outputs(&dir)?;

    let mut observer = Observer::new(&model)?;
    let nmembrane = model.nmembrane();
    let types: Vec<u32> = model.initial.types[..nmembrane].to_vec();
    let fluid = model.initial.len() - nmembrane;
    let run_spec = &model.scene.run;
    let (thermo_every, dump_every) = (run_spec.thermo_every.max(1), run_spec.dump_every.max(1));
    match &model.protocol {
        Protocol::Dynamics { dt, steps: scene_steps } => eprintln!(
            "{}: {nmembrane} membrane and {fluid} fluid/wall particles, {} steps of Δt = {dt} (= {:.3e} s), thermo every {thermo_every}, frame every {dump_every}",
            model.scene.name,
            steps.unwrap_or(*scene_steps),
            model.units.to_si(Quantity::Time, *dt),
        ),
        Protocol::QuasiStatic { stages, minimize } => eprintln!(
            "{}: {nmembrane} membrane particles, {} stages of {} minimisation (ftol {}, at most {} iterations each)",
            model.scene.name,
            stages.len(),
            minimize.method.name(),
            minimize.ftol,
            steps.unwrap_or(minimize.maxiter)
        ),
    }

    let observables_path = dir.join("observables.csv");
    let thermo_path = dir.join("thermo.csv");
    let trajectory_path = dir.join("traj.lammpstrj");
    let mut out = Outputs { observables: create(&observables_path)?, thermo: create(&thermo_path)?, trajectory: create(&trajectory_path)?, error: None, failed_frame: None };
    let thermo_table = thermo::table();
    let header = observer.table().write_header(&mut out.observables, &observer.comments(&model));
    out.keep(header);
    let header = thermo_table.write_header(&mut out.thermo, &thermo::comments(&model));
    out.keep(header);
    let quasi_static = matches!(model.protocol, Protocol::QuasiStatic { .. });
    if quasi_static {
        let frame = dump::write_frame(&mut out.trajectory, 0, &model.sim_box, &model.membrane.positions, &types);
        out.keep(frame);
    }

    let mut progress = ProgressLine { started: Instant::now(), last: None };
    let every = gcd(thermo_every, dump_every);
    // The drivers sample the last step of a dynamic run too: it is recorded whatever its remainder.
    let last_step = match &model.protocol {
        Protocol::Dynamics { steps: scene_steps, .. } => model.scene.run.equilibrate + steps.unwrap_or(*scene_steps),
        Protocol::QuasiStatic { .. } => u64::MAX,
    };
    let (mut stages, mut stage_ends) = (Vec::new(), Vec::new());
    let handle = |event: Event| match event {
        Event::Sample(s) => {
            let step = s.thermo.step;
            if let Some(o) = &s.stage {
                stages.push(o.clone());
                stage_ends.push(progress.started.elapsed().as_secs_f64());
            }
            let (is_thermo, is_frame) = match &s.stage {
                Some(_) => (true, true),
                None => (step % thermo_every == 0 || step == last_step, step % dump_every == 0 || step == last_step),
            };
            if is_thermo {
                if let Some(row) = observer.record(&model, s) {
                    let written = Table::write_row(&mut out.observables, row).and_then(|_| out.observables.flush());
                    out.keep(written);
                }
                let written = Table::write_row(&mut out.thermo, &thermo::row(&model, s)).and_then(|_| out.thermo.flush());
                out.keep(written);
            }
            if is_frame {
                let timestep = s.stage.as_ref().map_or(step, |o| o.index as u64 + 1);
                let frame = dump::write_frame(&mut out.trajectory, timestep, &model.sim_box, &s.x, &types);
                out.keep(frame);
            }
        }
        Event::Progress(p) => progress.show(&p),
        Event::Failed(s) => {
            // The state the run stopped in, as the trajectory's last frame (timestep: the
            // failing step, or the failing stage's number).
            let timestep = if matches!(model.protocol, Protocol::QuasiStatic { .. }) { stages.len() as u64 + 1 } else { s.thermo.step };
            let frame = dump::write_frame(&mut out.trajectory, timestep, &model.sim_box, &s.x, &types);
            out.keep(frame);
            out.failed_frame = Some(timestep);
        }
    };
    // A run that fails part-way still writes what it finished (the rows so far, the plot, the
    // summaries) before it reports the failure.
    let driven = match &plugin {
        None => native::simulation(&model, args.threads).map_err(anyhow::Error::from).and_then(|mut run| Ok(run.drive(&model, steps, every, handle)?)),
        Some(plugin) => run_in_lammps(&model, &dir, plugin, steps, every, handle),
    };
    eprintln!();
    let wall_s = progress.started.elapsed().as_secs_f64();
    out.trajectory.flush()?;
    if let Some(e) = out.error {
        return Err(e).context(format!("writing the output in {}", dir.display()));
    }

    let mut written = vec![observables_path, thermo_path, trajectory_path];
    if let Some(profiles) = observer.profiles() {
        let path = dir.join("profiles.csv");
        let mut f = create(&path)?;
        let comment = vec![format!("rbc run {}: area ratios A/A0 binned along the pipette axis (µm from the mouth), one block per stage; a field is empty where its bin holds no triangle", model.scene.name)];
        profiles.write_header(&mut f, &comment)?;
        for row in &profiles.rows {
            Table::write_row(&mut f, row)?;
        }
        f.flush()?;
        written.push(path);
        let png = dir.join("profiles.png");
        match plot::line_chart(&png, &crate::observe::micropipette::profile_plot(&model.scene.name, profiles), (1000, 650)) {
            Ok(()) => written.push(png),
            Err(e) => eprintln!("no profiles plot: {e}"),
        }
    }
    for (stem, comment, table, chart) in observer.extra_outputs(&model) {
        let path = dir.join(format!("{stem}.csv"));
        let mut f = create(&path)?;
        table.write_header(&mut f, &[format!("rbc run {}: {comment}", model.scene.name)])?;
        table.rows.iter().try_for_each(|row| Table::write_row(&mut f, row))?;
        f.flush()?;
        written.push(path);
        let png = dir.join(format!("{stem}.png"));
        plot::line_chart(&png, &chart, (1000, 650)).map_or_else(|e| eprintln!("no plot {stem}: {e}"), |()| written.push(png));
    }
    let png = dir.join(format!("{}.png", model.scene.name));
    match plot::line_chart(&png, &observer.plot_data(&model), (1000, 650)) {
        Ok(()) => written.push(png),
        Err(e) => eprintln!("no plot: {e}"),
    }
    let summary = observer.summary(&model);
    let summary_path = dir.join("summary.txt");
    std::fs::write(&summary_path, summary.join("\n") + "\n").with_context(|| format!("writing {}", summary_path.display()))?;
    written.push(summary_path);
    let engine = match args.engine {
        Engine::Native => "native",
        Engine::Lammps => "lammps",
    };
    let error = driven.as_ref().err().map(|e| format!("{e:#}"));
    let json = crate::observe::summary::summary(&model, &observer, &RunFacts { engine, wall_s, stages: &stages, stage_ends: &stage_ends, error });
    let json_path = dir.join("summary.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&json)? + "\n").with_context(|| format!("writing {}", json_path.display()))?;
    written.push(json_path);
    for line in &summary {
        println!("{line}");
    }
    if plugin.is_some() {
        // What the LAMMPS run leaves beside the outputs: its log, the deck, its data file and dump.
        let name = &model.scene.name;
        let files = ["log.lammps".to_string(), format!("in.{name}"), format!("{name}.data"), format!("{name}.lammpstrj"), "params.md".to_string()];
        written.extend(files.iter().map(|f| dir.join(f)).filter(|p| p.is_file()));
    }
    record_outputs(&dir, &written)?;
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    println!("wrote {} ({wall_s:.1} s)", names.join(", "));
    let failed_frame = out.failed_frame.map_or(String::new(), |t| format!(", and the last frame of traj.lammpstrj (timestep {t}) is the state it stopped in"));
    driven.with_context(|| format!("{}: the run stopped early; the outputs above hold what it finished{failed_frame}", model.scene.name))?;
    let unconverged: Vec<String> = stages
        .iter()
        .filter(|o| !o.converged())
        .map(|o| format!("stage {} ({}): {} after {} iterations, residual force {:.3e} > ftol", o.index + 1, o.stage.label, o.minimize.reason.describe(), o.minimize.iterations, o.minimize.max_force))
        .collect();
    if !unconverged.is_empty() {
        anyhow::bail!("{}: {} of {} stages did not converge (their rows are marked converged = 0):\n  {}", model.scene.name, unconverged.len(), stages.len(), unconverged.join("\n  "));
    }
    Ok(())
}

/// The list of files a run wrote, kept in its folder so that the next run there removes them
/// first (a run must not leave the outputs of an earlier one beside its own).
const MANIFEST: &str = ".rbc-run-outputs";

/// Removes the files the last `rbc run` into `dir` listed in its manifest, and the fixed
/// output names (a folder from before manifests).
fn remove_stale_outputs(dir: &Path) -> anyhow::Result<()> {
    let manifest = dir.join(MANIFEST);
    let mut stale: Vec<PathBuf> = ["observables.csv", "thermo.csv", "traj.lammpstrj", "profiles.csv", "summary.txt", "summary.json"].iter().map(|f| dir.join(f)).collect();
    if let Ok(text) = std::fs::read_to_string(&manifest) {
        // Only names inside `dir`: the manifest is ours, but a folder may have been copied.
        stale.extend(text.lines().filter(|l| !l.is_empty() && !l.contains('/')).map(|l| dir.join(l)));
    }
    for path in stale.iter().chain([&manifest]) {
        match std::fs::remove_file(path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e).with_context(|| format!("removing the stale output {}", path.display())),
        }
    }
    Ok(())
}

fn record_outputs(dir: &Path, written: &[PathBuf]) -> anyhow::Result<()> {
    let names: Vec<String> = written.iter().filter_map(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).collect();
    let path = dir.join(MANIFEST);
    std::fs::write(&path, names.join("\n") + "\n").with_context(|| format!("writing {}", path.display()))
}

#[cfg(feature = "lammps")]
fn run_in_lammps(model: &Model, dir: &Path, plugin: &Path, steps: Option<u64>, every: u64, on: impl FnMut(Event)) -> anyhow::Result<()> {
    crate::lammps::run::drive(model, dir, plugin, steps, every, on)
}

#[cfg(not(feature = "lammps"))]
fn run_in_lammps(_: &Model, _: &Path, _: &Path, _: Option<u64>, _: u64, _: impl FnMut(Event)) -> anyhow::Result<()> {
    unreachable!("plugin_path refuses --engine lammps without the lammps feature")
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}
