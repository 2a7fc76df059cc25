//! `rbc bench-membrane`: the cost of one whole two-component membrane step, every term of the
//! tank-treading scene (WLC+POW springs, bending, local area, volume, the coupling with its
//! damping, friction and noise, membrane viscosity on both networks; no fluid), on the native
//! engine and in LAMMPS with the plugin (the scene's own deck, in process), in the same run.
//!
//! Each figure is the median of `--repeats` timed runs of `--steps` velocity-Verlet steps after
//! the setup (LAMMPS: the first chunk includes its `run` setup, one force evaluation), in
//! membrane-particle-steps per second and in microseconds per step.

use crate::scene::check::without_fluid;
use crate::scene::{native, Model, SourcedScene};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct BenchMembraneArgs {
    /// Vertex counts per network (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "500,23867")]
    pub nv: Vec<usize>,
    /// Steps per timed run (Δt of the scene, 2.5e-4 τ').
    #[arg(long, default_value_t = 200)]
    pub steps: u64,
    /// Timed runs per code; the median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Thread counts of the native engine (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// The LAMMPS plugin (default `$RBC_LAMMPS_PLUGIN`, else next to this executable); LAMMPS
    /// is skipped with a note in a build without the `lammps` feature.
    #[arg(long)]
    pub plugin: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
pub struct MembraneBench {
    pub nv: usize,
    pub particles: usize,
    pub code: String,
    pub threads: usize,
    /// Median wall-clock time per step (µs).
    pub us_per_step: f64,
    /// Membrane particle-steps per second.
    pub rate: f64,
    /// Native engine: shares of the step in the membrane terms and in neighbour search
    /// (the DPD pair table, all inert without fluid, still has a list).
    pub membrane_fraction: Option<f64>,
    pub neighbor_fraction: Option<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The tank-treading membrane at `nv` vertices, without its fluid.
fn membrane_model(nv: usize) -> anyhow::Result<Model> {
    let mut sourced = SourcedScene::load("tank-treading")?;
    sourced.scene.cell.nv = Some(nv);
    Ok(without_fluid(&Model::build(&sourced)?))
}

pub fn run(args: BenchMembraneArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.steps > 0 && args.repeats > 0, "--steps and --repeats must be at least 1");
    let plugin = crate::cli::check::plugin_path(args.plugin.clone());
    let mut rows = Vec::new();
    for &nv in &args.nv {
        let model = membrane_model(nv)?;
        let n = model.nmembrane();
        eprintln!("Nv = {nv}: {n} membrane particles, terms {:?}", model.terms);
        for &threads in &args.threads {
            let (mut times, mut shares) = (Vec::new(), (0.0, 0.0));
            for _ in 0..args.repeats {
                let mut run = native::simulation(&model, threads)?;
                run.sim.setup()?;
                let before = run.sim.timings();
                let t0 = Instant::now();
                run.sim.proceed(args.steps, 0, |_, _| {})?;
                let seconds = t0.elapsed().as_secs_f64();
                let after = run.sim.timings();
                times.push(seconds);
                shares.0 += (after.other_forces - before.other_forces).as_secs_f64() / seconds / args.repeats as f64;
                shares.1 += (after.neighbor - before.neighbor).as_secs_f64() / seconds / args.repeats as f64;
            }
            let t = median(times) / args.steps as f64;
            rows.push(MembraneBench {
                nv,
                particles: n,
                code: "rbc engine".into(),
                threads,
                us_per_step: t * 1e6,
                rate: n as f64 / t,
                membrane_fraction: Some(shares.0),
                neighbor_fraction: Some(shares.1),
            });
        }
        match &plugin {
            Ok(plugin) => {
                let mut times = Vec::new();
                for _ in 0..args.repeats {
                    times.push(lammps_seconds(&model, plugin, args.steps)?);
                }
                let t = median(times) / args.steps as f64;
                rows.push(MembraneBench {
                    nv,
                    particles: n,
                    code: "LAMMPS + plugin".into(),
                    threads: 1,
                    us_per_step: t * 1e6,
                    rate: n as f64 / t,
                    membrane_fraction: None,
                    neighbor_fraction: None,
                });
            }
            Err(e) => eprintln!("LAMMPS skipped: {e}"),
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!("whole two-component membrane step (tank-treading terms, no fluid), medians of {} runs of {} steps", args.repeats, args.steps);
    println!("{:>6} {:>9}  {:<16} {:>7} {:>12} {:>16} {:>10} {:>9} {:>7}", "Nv", "particles", "code", "threads", "µs/step", "particle-steps/s", "vs LAMMPS", "membrane", "neigh");
    for r in &rows {
        let lammps = rows.iter().find(|l| l.nv == r.nv && l.code.starts_with("LAMMPS"));
        let ratio = lammps.map_or("-".to_string(), |l| format!("{:.2}x", r.rate / l.rate));
        let share = |f: Option<f64>| f.map_or("-".to_string(), |f| format!("{:.0}%", 100.0 * f));
        println!(
            "{:>6} {:>9}  {:<16} {:>7} {:>12.1} {:>16.3e} {:>10} {:>9} {:>7}",
            r.nv,
            r.particles,
            r.code,
            r.threads,
            r.us_per_step,
            r.rate,
            ratio,
            share(r.membrane_fraction),
            share(r.neighbor_fraction)
        );
    }
    Ok(())
}

/// Seconds of `steps` steps of the scene's deck in the in-process LAMMPS, from the first sample
/// (after the setup's `run 0`) to the last.
#[cfg(feature = "lammps")]
fn lammps_seconds(model: &Model, plugin: &std::path::Path, steps: u64) -> anyhow::Result<f64> {
    use crate::scene::native::Event;
    let scratch = crate::lammps::check::Scratch::new("bench")?;
    let mut marks = Vec::new();
    crate::lammps::run::drive(model, scratch.path(), plugin, Some(steps), steps, |e| {
        if let Event::Sample(_) = e {
            marks.push(Instant::now());
        }
    })?;
    match marks.as_slice() {
        [start, .., end] => Ok((*end - *start).as_secs_f64()),
        _ => anyhow::bail!("LAMMPS gave {} samples, expected a first and a last", marks.len()),
    }
}

#[cfg(not(feature = "lammps"))]
fn lammps_seconds(_: &Model, _: &std::path::Path, _: u64) -> anyhow::Result<f64> {
    unreachable!("plugin_path refuses LAMMPS in a build without the lammps feature")
}
