//! `rbc sweep SCENE`: speed against error (docs/sweep.md). The scene
//! runs on the native engine at every pair of a list of resolutions Nv and of timesteps Δt
//! (for a quasi-static scene, of minimisation tolerances ftol), every run over the same
//! simulated physical time; each run's main observable is measured, with a block-average error
//! where it is noisy, and compared with that of the finest setup (largest Nv, smallest Δt or
//! ftol). Output: a table on stdout, sweep.csv and sweep.png (docs/sweep.md).

use super::run::ProgressLine;
use crate::engine::flow::mean_and_error;
use crate::mesh::generate;
use crate::model::units::{Quantity, Units};
use crate::observe::experiment::BURN_IN;
use crate::observe::plot::{self, LabelledPoint};
use crate::observe::{measure, Observer, Table};
use crate::scene::native::{self, Event};
use crate::scene::spec::Experiment;
use crate::scene::{validate, Model, Protocol, SourcedScene};
use anyhow::{bail, Context};
use std::fmt::Display;
use std::io::Write;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Instant;

/// Samples per dynamic run unless `--samples` says otherwise.
pub const DEFAULT_SAMPLES: u64 = 50;
/// Blocks of the block-average errors: the settled samples are cut into this many runs of
/// consecutive samples, and the spread of the blocks' estimates gives the standard error.
pub const BLOCKS: usize = 5;

/// The long help of `rbc sweep --help`: what runs, what is measured, the units.
const LONG_HELP: &str = "\
Every setup of the grid --nv × --dt (or × --ftol for a quasi-static scene) is built from
SCENE with those values put in its file (cell.nv, run.dt, run.minimize.ftol: the scene's
validation checks them), run on the native engine for the same simulated physical time, and
measured. The reference is the finest setup: the largest Nv with the smallest Δt (or
ftol); every setup's deviation is its observable minus the reference's, with the errors of
both combined. A setup listed twice runs twice: with the same seed its deviation from its
first run is exactly zero (the engine is deterministic).

Observables: fluctuations, height RMS of the top surface (nm); tank-treading, frequency f
(Hz); channel-flow, elongation (length / initial length); all over the samples after a 20 %
burn-in, with a standard error from 5 block averages. Stretching, the axial and transverse
diameters at every force (µm); micropipette, the aspiration length at every pressure (µm):
the deviation is the largest over the stages (and both diameters); a minimisation has no
statistical error.

Units. --dt is in model time units τ' (the unit of the scene file's run.dt; `rbc units`
prints τ' in seconds), --dt-factor in multiples of the scene's run.dt, --time in seconds of
physical time, --ftol in model force units (as run.minimize.ftol). The table, sweep.csv
(columns name their units) and sweep.png are physical: Δt also in s, wall times in s, cost
in wall seconds per simulated second.";

/// `rbc sweep` (the long help is [`LONG_HELP`]).
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct SweepArgs {
    /// Built-in scene name or path to a scene file.
    pub scene: String,
    /// Vertices per network of the generated biconcave cell, comma-separated (default: the
    /// scene's cell).
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub nv: Option<List<usize>>,
    /// Timesteps in model time units τ' (as run.dt), comma-separated; dynamic scenes
    /// (default: the scene's run.dt).
    #[arg(long, value_name = "LIST", allow_hyphen_values = true, conflicts_with = "dt_factor")]
    pub dt: Option<List<f64>>,
    /// Timesteps as multiples of the scene's run.dt, comma-separated (e.g. 1,0.5,0.25);
    /// dynamic scenes.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub dt_factor: Option<List<f64>>,
    /// Force tolerances of each minimisation in model force units (as run.minimize.ftol),
    /// comma-separated; quasi-static scenes (default: the scene's).
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub ftol: Option<List<f64>>,
    /// Simulated physical time of every setup in seconds; dynamic scenes (default: the scene's
    /// run.steps × run.dt). Each setup runs the nearest whole number of its own Δt.
    #[arg(long, value_name = "SECONDS", conflicts_with = "steps", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// Dynamic scenes: the simulated time as N steps of the scene's run.dt (a setup with half
    /// the Δt runs 2N). Quasi-static scenes: the iteration limit of each minimisation.
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// Samples per dynamic run, evenly spaced in time (default 50).
    #[arg(long, value_name = "N")]
    pub samples: Option<u64>,
    /// Worker threads of every run (the results do not depend on them, the wall times do).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Output folder (created; default out/sweep-<scene name>).
    #[arg(short, long)]
    pub output: Option<PathBuf>,    /// Change a scene field (KEY=VALUE, TOML value; repeatable): e.g. --set cell.nv=3000.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = super::parse_set, long_help = super::SET_HELP)]
    pub set: Vec<crate::scene::Override>,
}

/// A comma-separated list on the command line (`500,1000,2000`).
#[derive(Debug, Clone, PartialEq)]
pub struct List<T>(pub Vec<T>);

impl<T: FromStr> FromStr for List<T>
where
    T::Err: Display,
{
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim().is_empty() {
            return Err("an empty list: give comma-separated values, e.g. 500,1000".into());
        }
        s.split(',').map(|item| item.trim().parse::<T>().map_err(|e| format!("{:?} in the list {s:?}: {e}", item.trim()))).collect::<Result<_, _>>().map(List)
    }
}

/// The knob beside Nv: the timestep of a dynamic scene, the tolerance of a quasi-static one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Knob {
    Dt(f64),
    Ftol(f64),
}

impl Knob {
    fn value(self) -> f64 {
        match self {
            Knob::Dt(v) | Knob::Ftol(v) => v,
        }
    }
}

/// One setup of the grid: `nv` `None` keeps the scene's mesh file.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Setup {
    nv: Option<usize>,
    knob: Knob,
}

/// How every setup of a scene is run.
#[derive(Debug, Clone, Copy)]
enum Plan {
    /// The same simulated time (model units) for all, sampled `samples` times.
    Dynamics { time: f64, samples: u64 },
    /// Every stage minimised, with this iteration limit (default the scene's).
    QuasiStatic { maxiter: Option<u64> },
}

/// What a sweep measures in a scene: a name for the columns, its unit and what it is.
struct Observable {
    /// Column stem, e.g. `height_rms`.
    key: &'static str,
    /// Unit suffix of the columns (`nm`, `um`), empty for a ratio.
    suffix: &'static str,
    /// The unit as printed (`nm`, `µm`), empty for a ratio.
    unit: &'static str,
    /// Short name, for the plot's title.
    name: &'static str,
    /// For the report, e.g. `height RMS of the top surface`.
    what: &'static str,
}

fn observable(experiment: &Experiment) -> Observable {
    let (key, suffix, unit, name, what) = match experiment {
        Experiment::Fluctuations { .. } => ("height_rms", "nm", "nm", "height RMS", "height RMS of the top surface"),
        Experiment::TankTreading { .. } => ("frequency", "Hz", "Hz", "tank-treading frequency", "tank-treading frequency"),
        Experiment::ChannelFlow { .. } => ("elongation", "", "", "elongation", "elongation (length / initial length)"),
        Experiment::Stretching { .. } => ("axial_diameter", "um", "µm", "diameters", "axial diameter at the largest force (deviation: largest over the forces and both diameters)"),
        Experiment::Micropipette { .. } => ("aspiration_length", "um", "µm", "aspiration length", "aspiration length at the largest pressure (deviation: largest over the pressures)"),
    };
    Observable { key, suffix, unit, name, what }
}

impl Observable {
    /// `stem` with the unit suffix: `deviation_nm`.
    fn column(&self, stem: &str) -> String {
        if self.suffix.is_empty() {
            stem.to_string()
        } else {
            format!("{stem}_{}", self.suffix)
        }
    }
    /// `text (unit)`, or `text` for a ratio.
    fn with_unit(&self, text: &str) -> String {
        if self.unit.is_empty() {
            text.to_string()
        } else {
            format!("{text} ({})", self.unit)
        }
    }
}

/// A run's observable: the components compared with the reference's, each `(value, standard
/// error)`, the first being the headline value (NaN error where none can be estimated, 0 where
/// the run is deterministic).
#[derive(Debug, Clone, PartialEq)]
struct Measured {
    components: Vec<(f64, f64)>,
}

/// One setup's run: what it cost and what it measured, or why it failed (a coarse setup may
/// fold its membrane; the sweep reports it and goes on).
struct Outcome {
    setup: Setup,
    /// Vertices per network of the run's cell (known once the cell is built).
    nv: Option<usize>,
    /// Steps of a dynamic run, FIRE iterations (all stages) of a quasi-static one.
    steps: u64,
    /// Simulated physical time (s), dynamic runs.
    simulated_s: f64,
    build_s: f64,
    run_s: f64,
    measured: Result<Measured, String>,
}

pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let sourced = SourcedScene::load_with(&args.scene, &args.set)?;
    let scene = &sourced.scene;
    let dynamic = validate::is_dynamic(&scene.experiment);
    let nvs: Vec<Option<usize>> = match &args.nv {
        Some(List(list)) => list.iter().map(|&n| Some(n)).collect(),
        None => vec![scene.cell.nv],
    };
    let (knobs, plan) = plan(&args, &sourced)?;
    let setups: Vec<Setup> = nvs.iter().flat_map(|&nv| knobs.iter().map(move |&knob| Setup { nv, knob })).collect();

    // Every override is checked before anything runs: the scene's validation, then the mesh
    // generator for each Nv.
    let mut scenes = Vec::with_capacity(setups.len());
    for setup in &setups {
        scenes.push(overridden(&sourced, setup, plan).map_err(|e| anyhow::anyhow!("{}: {e}", describe(setup)))?);
    }
    let mut checked = Vec::new();
    for nv in nvs.iter().flatten() {
        if !checked.contains(nv) {
            generate::biconcave(*nv).map_err(|e| anyhow::anyhow!("--nv {nv}: the mesh generator refuses it: {e}"))?;
            checked.push(*nv);
        }
    }

    let reference = reference_index(&setups);
    let dir = args.output.clone().unwrap_or_else(|| PathBuf::from("out").join(format!("sweep-{}", scene.name)));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let obs = observable(&scene.experiment);
    eprintln!("rbc sweep {}: {} setups, observable: {}; reference: {}", scene.name, setups.len(), obs.what, describe(&setups[reference]));

    let outcomes: Vec<Outcome> = setups.iter().zip(&scenes).enumerate().map(|(k, (setup, s))| run_setup(k, setups.len(), *setup, s, args.threads)).collect();
    let rows = compare(&outcomes, reference);
    let csv = dir.join("sweep.csv");
    let mut comments = vec![
        format!("rbc sweep {} (native engine, {} thread(s)): {}", scene.name, args.threads.max(1), scene.description),
        format!("observable: {}; reference (reference = 1): {}", obs.what, describe(&setups[reference])),
        format!("errors: standard errors from {BLOCKS} block averages after a {:.0} % burn-in (dynamic scenes); deviation = observable - reference, its error both errors in quadrature", BURN_IN * 100.0),
    ];
    comments.extend(outcomes.iter().filter_map(|o| o.measured.as_ref().err().map(|e| format!("failed (NaN row): {}: {e}", describe(&o.setup)))));
    let table = csv_table(&obs, dynamic, &outcomes, &rows, reference);
    let mut f = std::io::BufWriter::new(std::fs::File::create(&csv).with_context(|| format!("creating {}", csv.display()))?);
    table.write_header(&mut f, &comments)?;
    for row in &table.rows {
        Table::write_row(&mut f, row)?;
    }
    f.flush().with_context(|| format!("writing {}", csv.display()))?;

    print_table(&obs, dynamic, &outcomes, &rows, reference);
    let png = dir.join("sweep.png");
    let mut written = vec![csv.display().to_string()];
    match draw(&png, &scene.name, &obs, dynamic, &outcomes, &rows, reference) {
        Ok(()) => written.push(png.display().to_string()),
        Err(e) => eprintln!("no plot: {e}"),
    }
    println!("wrote {} ({:.1} s)", written.join(", "), started.elapsed().as_secs_f64());
    let failed = outcomes.iter().filter(|o| o.measured.is_err()).count();
    if let Err(e) = &outcomes[reference].measured {
        bail!("the reference setup ({}) failed, so there are no deviations: {e}", describe(&setups[reference]));
    }
    if failed > 0 {
        println!("{failed} of {} setups failed (NaN rows; the reasons are in the CSV header)", setups.len());
    }
    Ok(())
}

/// The knobs beside Nv and how every setup is run, from the flags and the scene's protocol.
fn plan(args: &SweepArgs, sourced: &SourcedScene) -> anyhow::Result<(Vec<Knob>, Plan)> {
    let scene = &sourced.scene;
    let kind = validate::kind_name(&scene.experiment);
    if !validate::is_dynamic(&scene.experiment) {
        for (flag, given) in [("--dt", args.dt.is_some()), ("--dt-factor", args.dt_factor.is_some()), ("--time", args.time.is_some()), ("--samples", args.samples.is_some())] {
            if given {
                bail!("{flag}: {kind} is quasi-static (one energy minimisation per stage, no timestep); sweep its tolerance with --ftol");
            }
        }
        let spec = scene.run.minimize.context("a quasi-static scene has run.minimize")?;
        let ftols = match &args.ftol {
            Some(List(list)) => positive("--ftol", "force tolerance (model force units)", list)?,
            None => vec![spec.ftol],
        };
        if args.steps == Some(0) {
            bail!("--steps: a minimisation needs at least one iteration");
        }
        return Ok((ftols.into_iter().map(Knob::Ftol).collect(), Plan::QuasiStatic { maxiter: args.steps }));
    }
    if args.ftol.is_some() {
        bail!("--ftol: {kind} is dynamic; sweep its timestep with --dt or --dt-factor");
    }
    let scene_dt = scene.run.dt.context("a dynamic scene has run.dt")?;
    let dts = match (&args.dt, &args.dt_factor) {
        (Some(List(dts)), _) => positive("--dt", "timestep (model time units τ')", dts)?,
        (None, Some(List(factors))) => positive("--dt-factor", "multiple of the scene's run.dt", factors)?.iter().map(|f| f * scene_dt).collect(),
        (None, None) => vec![scene_dt],
    };
    let time = match (args.time, args.steps) {
        (Some(t), _) => {
            if !(t.is_finite() && t > 0.0) {
                bail!("--time: {t} s is not a positive simulated time");
            }
            let units = Units::new(scene.units.unit_match()).map_err(|e| anyhow::anyhow!("{}: units: {e}", sourced.source))?;
            units.to_model(Quantity::Time, t)
        }
        (None, Some(0)) => bail!("--steps: 0 steps simulate nothing"),
        (None, Some(n)) => n as f64 * scene_dt,
        (None, None) => scene.run.steps.context("a dynamic scene has run.steps")? as f64 * scene_dt,
    };
    let samples = args.samples.unwrap_or(DEFAULT_SAMPLES);
    if samples == 0 {
        bail!("--samples: at least one sample is needed");
    }
    Ok((dts.into_iter().map(Knob::Dt).collect(), Plan::Dynamics { time, samples }))
}

/// Each value must be a positive finite number.
fn positive(flag: &str, what: &str, values: &[f64]) -> anyhow::Result<Vec<f64>> {
    match values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        Some(v) => bail!("{flag}: {v} is not a positive {what}"),
        None => Ok(values.to_vec()),
    }
}

/// The setup as the scene file would say it.
fn describe(setup: &Setup) -> String {
    let nv = setup.nv.map_or("the scene's mesh file".to_string(), |n| format!("Nv = {n}"));
    match setup.knob {
        Knob::Dt(dt) => format!("{nv}, Δt = {dt:e} τ'"),
        Knob::Ftol(f) => format!("{nv}, ftol = {f:e}"),
    }
}

/// The scene with the setup's values in place of the file's, checked by the scene's own
/// validation (`Model::build` checks again).
fn overridden(sourced: &SourcedScene, setup: &Setup, plan: Plan) -> anyhow::Result<SourcedScene> {
    let mut s = sourced.clone();
    let run = &mut s.scene.run;
    if let Some(nv) = setup.nv {
        s.scene.cell.nv = Some(nv);
        s.scene.cell.mesh = None;
    }
    match (setup.knob, plan) {
        (Knob::Dt(dt), Plan::Dynamics { time, samples }) => {
            let steps = (time / dt).round();
            if steps < 1.0 {
                bail!("Δt = {dt:e} τ' is longer than the simulated time ({time:e} τ')");
            }
            run.dt = Some(dt);
            run.steps = Some(steps as u64);
            run.thermo_every = (steps as u64 / samples).max(1);
        }
        (Knob::Ftol(ftol), Plan::QuasiStatic { maxiter }) => {
            let spec = run.minimize.as_mut().context("a quasi-static scene has run.minimize")?;
            spec.ftol = ftol;
            if let Some(n) = maxiter {
                spec.maxiter = n;
            }
        }
        _ => unreachable!("a timestep only for dynamic scenes, a tolerance only for quasi-static ones"),
    }
    validate::check(&s).map_err(|e| anyhow::anyhow!("the scene refuses the override: {e}"))?;
    Ok(s)
}

/// The finest setup: largest Nv (the scene's own cell only where no Nv is given), then the
/// smallest Δt or ftol; the first of equals.
fn reference_index(setups: &[Setup]) -> usize {
    let mut best = 0;
    for (k, s) in setups.iter().enumerate() {
        let b = &setups[best];
        if s.nv > b.nv || (s.nv == b.nv && s.knob.value() < b.knob.value()) {
            best = k;
        }
    }
    best
}

/// Builds and runs one setup, reporting its progress on stderr.
fn run_setup(k: usize, n: usize, setup: Setup, sourced: &SourcedScene, threads: usize) -> Outcome {
    let nan = f64::NAN;
    let mut outcome = Outcome { setup, nv: setup.nv, steps: 0, simulated_s: nan, build_s: nan, run_s: nan, measured: Err(String::new()) };
    eprintln!("[{}/{n}] {}", k + 1, describe(&setup));
    outcome.measured = attempt(sourced, threads, &mut outcome).map_err(|e| format!("{e:#}"));
    match &outcome.measured {
        Ok(m) => {
            let (value, error) = m.components[0];
            eprintln!("  build {:.2} s, run {:.2} s: {} = {value:.6} ± {error:.2e}", outcome.build_s, outcome.run_s, observable(&sourced.scene.experiment).key);
        }
        Err(e) => eprintln!("  failed: {e}"),
    }
    outcome
}

/// [`run_setup`]'s work, filling in `outcome` as far as it gets.
fn attempt(sourced: &SourcedScene, threads: usize, outcome: &mut Outcome) -> anyhow::Result<Measured> {
    let t0 = Instant::now();
    let model = Model::build(sourced)?;
    let mut native_run = native::simulation(&model, threads)?;
    let mut observer = Observer::new(&model)?;
    outcome.build_s = t0.elapsed().as_secs_f64();
    let nv = model.shape.nv();
    outcome.nv = Some(nv);
    let every = match &model.protocol {
        Protocol::Dynamics { dt, steps } => {
            let every = model.scene.run.thermo_every;
            let seconds = |t: f64| model.units.to_si(Quantity::Time, t);
            eprintln!("  Nv = {nv}, Δt = {:.3e} s: {steps} steps ({:.3e} s simulated), a sample every {every}", seconds(*dt), seconds(dt * *steps as f64));
            outcome.steps = *steps;
            outcome.simulated_s = seconds(dt * *steps as f64);
            every
        }
        Protocol::QuasiStatic { stages, minimize } => {
            eprintln!("  Nv = {nv}: {} stages, at most {} iterations each", stages.len(), minimize.maxiter);
            1
        }
    };
    let mut progress = ProgressLine { started: Instant::now(), last: None };
    let mut iterations = 0;
    let t1 = Instant::now();
    let driven = native_run.drive(&model, None, every, |event| match event {
        Event::Sample(s) => {
            if let Some(o) = &s.stage {
                iterations += o.minimize.iterations;
            }
            observer.record(&model, s);
        }
        Event::Progress(p) => progress.show(&p),
        // A sweep point that fails is reported by its error; its state is not kept.
        Event::Failed(_) => {}
    });
    outcome.run_s = t1.elapsed().as_secs_f64();
    eprintln!();
    if matches!(model.protocol, Protocol::QuasiStatic { .. }) {
        outcome.steps = iterations;
    }
    driven?;
    measure_run(&model, &observer)
}

/// The scene's observable from a finished run (see [`SweepArgs`]).
fn measure_run(model: &Model, observer: &Observer) -> anyhow::Result<Measured> {
    let t = observer.table();
    let col = |name: &str| t.column(name).with_context(|| format!("the observer has no column {name}"));
    let settled = |v: Vec<f64>| -> Vec<f64> { v[(v.len() as f64 * BURN_IN).floor() as usize..].to_vec() };
    let components = match &model.scene.experiment {
        Experiment::Fluctuations { .. } => {
            let heights = observer.top_heights().context("a fluctuations observer keeps the heights")?;
            let nm = 1e3 / model.per_um();
            let (rms, error) = height_rms(&heights[(heights.len() as f64 * BURN_IN).floor() as usize..]);
            vec![(rms * nm, error * nm)]
        }
        Experiment::TankTreading { .. } => {
            let (time, angle) = (settled(col("time_s")?), settled(col("rotation_angle_rad")?));
            let slope = measure::line_fit(&time, &angle).map_or(f64::NAN, |fit| fit.slope);
            let block_slopes: Vec<f64> = blocks(time.len()).map(|r| measure::line_fit(&time[r.clone()], &angle[r]).map_or(f64::NAN, |fit| fit.slope)).collect();
            let tau = std::f64::consts::TAU;
            vec![(-slope / tau, standard_error(&block_slopes) / tau)]
        }
        Experiment::ChannelFlow { .. } => {
            let elongation = settled(col("elongation")?);
            let block_means: Vec<f64> = blocks(elongation.len()).map(|r| mean(&elongation[r])).collect();
            vec![(mean(&elongation), standard_error(&block_means))]
        }
        Experiment::Stretching { .. } => {
            let (axial, transverse) = (col("axial_diameter_um")?, col("transverse_diameter_um")?);
            // The headline first: the axial diameter at the largest (last) force.
            axial.iter().rev().chain(transverse.iter()).map(|&d| (d, 0.0)).collect()
        }
        Experiment::Micropipette { .. } => col("aspiration_length_um")?.iter().rev().map(|&l| (l, 0.0)).collect(),
    };
    if components.is_empty() {
        bail!("the run recorded no sample of its observable");
    }
    Ok(Measured { components })
}

/// RMS over vertices and samples of each vertex's height about its own mean, and its standard
/// error: the RMS² is the mean over the samples of `q(t)`, the mean squared deviation of the
/// vertices at sample `t`, whose block means give its error (propagated through the root).
fn height_rms(heights: &[Vec<f64>]) -> (f64, f64) {
    let Some(first) = heights.first() else { return (f64::NAN, f64::NAN) };
    let n = heights.len() as f64;
    let means: Vec<f64> = (0..first.len()).map(|k| heights.iter().map(|h| h[k]).sum::<f64>() / n).collect();
    let q: Vec<f64> = heights.iter().map(|h| h.iter().zip(&means).map(|(x, m)| (x - m).powi(2)).sum::<f64>() / means.len() as f64).collect();
    let rms = mean(&q).sqrt();
    let block_means: Vec<f64> = blocks(q.len()).map(|r| mean(&q[r])).collect();
    (rms, standard_error(&block_means) / (2.0 * rms))
}

/// `BLOCKS` consecutive ranges covering `0..n` (none when `n < BLOCKS`).
fn blocks(n: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    let count = if n >= BLOCKS { BLOCKS } else { 0 };
    (0..count).map(move |b| b * n / BLOCKS..(b + 1) * n / BLOCKS)
}

/// Standard error of the mean of independent estimates (NaN for fewer than two).
fn standard_error(estimates: &[f64]) -> f64 {
    if estimates.len() < 2 {
        return f64::NAN;
    }
    mean_and_error(estimates).1
}

fn mean(v: &[f64]) -> f64 {
    mean_and_error(v).0
}

/// A setup against the reference: the deviation (largest over the components, signed), its
/// error and the deviation relative to the reference's headline value.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Deviation {
    deviation: f64,
    error: f64,
    relative: f64,
}

fn compare(outcomes: &[Outcome], reference: usize) -> Vec<Deviation> {
    let failed = Deviation { deviation: f64::NAN, error: f64::NAN, relative: f64::NAN };
    let Ok(r) = &outcomes[reference].measured else { return vec![failed; outcomes.len()] };
    outcomes
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let Ok(m) = &o.measured else { return failed };
            if k == reference {
                return Deviation { deviation: 0.0, error: 0.0, relative: 0.0 };
            }
            // The component farthest from the reference's (a NaN one wins: the comparison failed).
            let farthest = m.components.iter().zip(&r.components).map(|(&(v, e), &(v_ref, e_ref))| (v - v_ref, e.hypot(e_ref))).reduce(|a, b| {
                if a.0.is_nan() || !(b.0.is_nan() || b.0.abs() > a.0.abs()) {
                    a
                } else {
                    b
                }
            });
            let (deviation, error) = farthest.unwrap_or((f64::NAN, f64::NAN));
            Deviation { deviation, error, relative: deviation / r.components[0].0.abs() }
        })
        .collect()
}

/// The headline value and its error (NaN for a failed run).
fn headline(o: &Outcome) -> (f64, f64) {
    o.measured.as_ref().map_or((f64::NAN, f64::NAN), |m| m.components[0])
}

/// The cost on the plot's x axis: wall seconds per simulated second of a dynamic run, the
/// whole wall time (swelling included) of a quasi-static one.
fn cost(o: &Outcome, dynamic: bool) -> f64 {
    if dynamic {
        o.run_s / o.simulated_s
    } else {
        o.build_s + o.run_s
    }
}

fn csv_table(obs: &Observable, dynamic: bool, outcomes: &[Outcome], rows: &[Deviation], reference: usize) -> Table {
    let mut columns: Vec<String> = if dynamic {
        ["nv", "dt_model", "dt_s", "steps", "simulated_time_s", "build_wall_s", "run_wall_s", "wall_s_per_simulated_s"].map(String::from).to_vec()
    } else {
        ["nv", "ftol_model", "iterations", "build_wall_s", "run_wall_s", "wall_s"].map(String::from).to_vec()
    };
    columns.extend([obs.column(obs.key), obs.column(&format!("{}_error", obs.key)), obs.column("deviation"), obs.column("deviation_error")]);
    columns.extend(["relative_deviation", "reference"].map(String::from));
    let mut table = Table { columns, rows: Vec::new() };
    for (k, (o, d)) in outcomes.iter().zip(rows).enumerate() {
        let nv = o.nv.map_or(f64::NAN, |n| n as f64);
        let mut row = vec![nv, o.setup.knob.value()];
        if dynamic {
            row.extend([o.simulated_s / o.steps as f64, o.steps as f64, o.simulated_s]);
        } else {
            row.push(o.steps as f64);
        }
        let (value, error) = headline(o);
        row.extend([o.build_s, o.run_s, cost(o, dynamic), value, error, d.deviation, d.error, d.relative, if k == reference { 1.0 } else { 0.0 }]);
        table.rows.push(row);
    }
    table
}

fn print_table(obs: &Observable, dynamic: bool, outcomes: &[Outcome], rows: &[Deviation], reference: usize) {
    let (value, deviation) = (obs.with_unit(obs.key), obs.with_unit("deviation"));
    if dynamic {
        println!("{:>6} {:>10} {:>10} {:>8} {:>10} {:>9} {:>14}  {:>24}  {:>24} {:>9}", "Nv", "Δt (τ')", "Δt (s)", "steps", "build (s)", "run (s)", "wall s/sim s", value, deviation, "relative");
    } else {
        println!("{:>6} {:>10} {:>10} {:>10} {:>9} {:>9}  {:>24}  {:>24} {:>9}", "Nv", "ftol", "iterations", "build (s)", "run (s)", "wall (s)", value, deviation, "relative");
    }
    let pm = |v: f64, e: f64| if e.is_nan() { format!("{v:.5} ± n/a") } else { format!("{v:.5} ± {e:.5}") };
    for (k, (o, d)) in outcomes.iter().zip(rows).enumerate() {
        let (v, e) = headline(o);
        let tail = match &o.measured {
            Ok(_) => format!("{:>24}  {:>24} {:>8.3}%{}", pm(v, e), pm(d.deviation, d.error), 100.0 * d.relative, if k == reference { "  reference" } else { "" }),
            Err(_) => format!("{:>24}{}", "failed (see above)", if k == reference { "  reference" } else { "" }),
        };
        let nv = o.nv.map_or("?".to_string(), |n| n.to_string());
        let knob = o.setup.knob.value();
        if dynamic {
            let dt_s = o.simulated_s / o.steps as f64;
            println!("{nv:>6} {knob:>10.3e} {dt_s:>10.3e} {:>8} {:>10.2} {:>9.2} {:>14.4e}  {tail}", o.steps, o.build_s, o.run_s, cost(o, true));
        } else {
            println!("{nv:>6} {knob:>10.3e} {:>10} {:>10.2} {:>9.2} {:>9.2}  {tail}", o.steps, o.build_s, o.run_s, cost(o, false));
        }
    }
}

/// Deviation against cost, one labelled point per setup that ran.
fn draw(png: &std::path::Path, name: &str, obs: &Observable, dynamic: bool, outcomes: &[Outcome], rows: &[Deviation], reference: usize) -> Result<(), String> {
    let points: Vec<LabelledPoint> = outcomes
        .iter()
        .zip(rows)
        .enumerate()
        .map(|(k, (o, d))| {
            let nv = o.nv.map_or("?".to_string(), |n| n.to_string());
            let label = match o.setup.knob {
                Knob::Dt(dt) => format!("Nv {nv}, Δt {dt:.2e}"),
                Knob::Ftol(f) => format!("Nv {nv}, ftol {f:.1e}"),
            } + if k == reference { " (reference)" } else { "" };
            LabelledPoint { label, x: cost(o, dynamic), y: d.deviation, y_error: d.error }
        })
        .collect();
    let x_label = if dynamic { "wall time per simulated second (s/s)" } else { "wall time (s)" };
    let title = format!("{name}: {} against cost", obs.name);
    plot::labelled_points(png, &title, x_label, &obs.with_unit("deviation from the reference"), &points, (1000, 650))
}
