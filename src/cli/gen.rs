//! `rbc gen`: the LAMMPS deck of a scene (data file, input deck, parameter report), written by
//! [`crate::lammps::deck`].

use crate::lammps::deck::{Deck, DeckOptions};
use crate::model::units::Quantity;
use crate::scene::{Model, Protocol, SourcedScene};
use anyhow::Context;
use std::path::PathBuf;

/// Write the LAMMPS deck of a scene: `<name>.data`, `in.<name>` and `params.md`.
///
/// SCENE is a built-in scene (micropipette, fluctuations, tank-treading, channel-flow,
/// stretching) or a scene file (TOML, docs/scenes.md).
///
/// Units: the scene is written in physical units (µm, pN, Pa, J, Pa·s, s⁻¹) and converted to
/// model (DPD) units by its `[units]` match of the cell diameter, the shear modulus and a
/// viscosity (eqs. S19-S27; `rbc units` prints the scales). Everything in the deck and the data
/// file is in model units (LAMMPS `units lj`, kB = 1, mass 1 per particle); params.md lists each
/// parameter's physical value, model value and the formula between them.
///
/// Run the deck from the output folder with the rbc plugin:
/// `lmp -var plugin /path/to/librbc_lammps_plugin.so -in in.<name>`.
#[derive(Debug, clap::Args)]
pub struct GenArgs {
    /// A built-in scene name or a scene file.
    pub scene: String,
    /// Output folder (created).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Steps to run instead of the scene's (dynamic scenes), or the largest number of
    /// iterations of each minimisation (quasi-static scenes).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Write a deck that only evaluates the initial state (`run 0`), without the protocol.
    #[arg(long)]
    pub setup_only: bool,    /// Change a scene field (KEY=VALUE, TOML value; repeatable): e.g. --set cell.nv=3000.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = super::parse_set, long_help = super::SET_HELP)]
    pub set: Vec<crate::scene::Override>,
}

pub fn run(args: GenArgs) -> anyhow::Result<()> {
    let sourced = SourcedScene::load_with(&args.scene, &args.set)?;
    // The data file is built in memory and written at once: its size is checked first.
    let estimate = crate::scene::budget::check(&sourced)?;
    let cause = if sourced.scene.fluid.is_some() { "fluid.density × domain.size" } else { "cell.nv" };
    crate::scene::budget::check_output(estimate.data_file_bytes, &args.output, "the data file", cause).map_err(anyhow::Error::msg)?;
    // The deck's dump goes into the same folder when LAMMPS runs it there.
    let lammps_line = crate::scene::budget::LAMMPS_FRAME_LINE;
    crate::scene::budget::check_trajectory(&sourced, &estimate, args.steps, lammps_line, &args.output, estimate.data_file_bytes)?;
    let model = Model::build(&sourced)?;
    let deck = Deck::build(&model, &DeckOptions { steps: args.steps, setup_only: args.setup_only, setup_stage: None })?;
    let written = deck.write(&args.output).with_context(|| format!("writing the deck of {}", args.scene))?;
    println!("scene {} ({}): {} particles, {} of them membrane", model.scene.name, sourced.source, model.initial.len(), model.nmembrane());
    match &model.protocol {
        Protocol::Dynamics { dt, steps } => {
            let steps = args.steps.unwrap_or(*steps);
            let time = model.units.to_si(Quantity::Time, dt * steps as f64);
            println!("  dynamics: {steps} steps of dt = {dt} ({:.4} s of physical time)", time);
        }
        Protocol::QuasiStatic { stages, minimize } => {
            println!("  quasi-static: {} stages, at most {} iterations each", stages.len(), args.steps.map_or(minimize.maxiter, |s| s.min(minimize.maxiter)));
        }
    }
    let energies: Vec<&str> = deck.energies.iter().map(|e| e.column()).collect();
    println!("  energies by term in the thermo output: {}", energies.join(", "));
    for path in written {
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!("  wrote {} ({} kB)", path.display(), size.div_ceil(1024));
    }
    println!("run it there with: lmp -var plugin /path/to/librbc_lammps_plugin.so -in {}", deck.input_file());
    Ok(())
}
