//! The `rbc` command-line tool. Each subcommand lives in its own file with its arguments and
//! its `run` function; this file only dispatches.

pub mod bench;
pub mod bench_fluid;
pub mod bench_membrane;
pub mod check;
pub mod mesh;
pub mod params;
pub mod run;
pub mod units;
pub mod viscosity;
pub mod gen;
pub mod sweep;

use clap::{Parser, Subcommand};

/// The help of every `--set`: what a key and a value are.
pub const SET_HELP: &str = "Change a field of the scene's TOML before it is validated: KEY is dotted \
(cell.nv, experiment.forces, run.minimize.ftol), VALUE is TOML (3000, [0,50,100], \"one-component\"; \
nothing after = removes the key); repeatable, applied in order";

/// `--set KEY=VALUE` as clap parses it.
pub fn parse_set(text: &str) -> Result<crate::scene::Override, String> {
    crate::scene::Override::parse(text).map_err(|e| e.to_string())
}

/// Two-component red blood cell model: meshes, units, parameters, force kernels.
///
/// Physical inputs are SI-prefixed units named in each option (µm, µN/m, mPa·s, J, K);
/// everything computed inside is in model (DPD) units, and every report says which it prints.
#[derive(Debug, Parser)]
#[command(name = "rbc", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Memory budget of any scene this command builds (e.g. 8G, 512M; default: the machine's
    /// available memory). A scene estimated above it is refused before anything is allocated.
    #[arg(long, global = true, value_parser = crate::scene::budget::parse_size)]
    pub max_memory: Option<u64>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scene (built-in or a file) and write its observables, thermo, trajectory and plot.
    Run(run::RunArgs),
    /// Generate or convert a cell mesh and report its quality.
    Mesh(mesh::MeshArgs),
    /// Convert physical to model units from three matched quantities (eqs. S19-S27).
    Units(units::UnitsArgs),
    /// Derive the model parameters of a cell (springs, bending, viscosity, coupling).
    Params(params::ParamsArgs),
    /// Measure the throughput of every force kernel.
    Bench(bench::BenchArgs),
    /// Measure the native engine on DPD water, against LAMMPS when it is installed.
    BenchFluid(bench_fluid::BenchFluidArgs),
    /// Measure a whole membrane step (every term) natively and in LAMMPS with the plugin.
    BenchMembrane(bench_membrane::BenchMembraneArgs),
    /// Measure a DPD fluid's viscosity by reverse Poiseuille flow (and in LAMMPS).
    Viscosity(viscosity::ViscosityArgs),
    /// Cross-check a scene: LAMMPS with the plugin against the native engine (needs feature `lammps`).
    Check(check::CheckArgs),
    /// Write the LAMMPS deck of a scene (data file, input deck, parameter report).
    Gen(gen::GenArgs),
    /// Speed against error: a scene at several Nv and Δt, each against the finest (docs/sweep.md).
    Sweep(sweep::SweepArgs),
}

pub fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    if let Some(bytes) = cli.max_memory {
        crate::scene::budget::set_max_memory(bytes);
    }
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Units(a) => units::run(a),
        Command::Params(a) => params::run(a),
        Command::Bench(a) => bench::run(a),
        Command::BenchFluid(a) => bench_fluid::run(a),
        Command::BenchMembrane(a) => bench_membrane::run(a),
        Command::Viscosity(a) => viscosity::run(a),
        Command::Check(a) => check::run(a),
        Command::Gen(a) => gen::run(a),
        Command::Sweep(a) => sweep::run(a),
    }
}
