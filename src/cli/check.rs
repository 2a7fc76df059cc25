//! `rbc check SCENE`: LAMMPS with the plugin against the native engine on one scene (forces
//! per term at step 0, then a short trajectory); docs/check.md states what is compared and
//! the thresholds.

use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// A built-in scene (micropipette, fluctuations, tank-treading, channel-flow, stretching)
    /// or a scene file.
    pub scene: String,
    /// The plugin: default `$RBC_LAMMPS_PLUGIN`, else `librbc_lammps_plugin.so` next to this
    /// executable (`cargo build --release -p rbc-lammps-plugin` puts it there).
    #[arg(long)]
    pub plugin: Option<PathBuf>,
    /// Print the report as JSON (the worst term's deviation is `max_rel_force_error`).
    #[arg(long)]
    pub json: bool,    /// Change a scene field (KEY=VALUE, TOML value; repeatable): e.g. --set cell.nv=3000.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = super::parse_set, long_help = super::SET_HELP)]
    pub set: Vec<crate::scene::Override>,
}

#[cfg(feature = "lammps")]
pub fn run(args: CheckArgs) -> anyhow::Result<()> {
    use crate::scene::{Model, SourcedScene};
    let plugin = plugin_path(args.plugin)?;
    let model = Model::build(&SourcedScene::load_with(&args.scene, &args.set)?)?;
    let report = crate::lammps::check::check(&model, &plugin)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
    }
    if !report.passed {
        anyhow::bail!("{}: LAMMPS and the native engine disagree beyond the thresholds (docs/check.md)", args.scene);
    }
    Ok(())
}

/// The plugin `rbc check` and `rbc run --engine lammps` load: `given`, else
/// `$RBC_LAMMPS_PLUGIN`, else `librbc_lammps_plugin.so` next to this executable.
#[cfg(feature = "lammps")]
pub fn plugin_path(given: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    let path = match given.or_else(|| std::env::var_os("RBC_LAMMPS_PLUGIN").map(PathBuf::from)) {
        Some(p) => p,
        None => std::env::current_exe()?.with_file_name("librbc_lammps_plugin.so"),
    };
    if !path.is_file() {
        anyhow::bail!(
            "no LAMMPS plugin at {}: build it with `cargo build --release -p rbc-lammps-plugin` or pass --plugin",
            path.display()
        );
    }
    Ok(path)
}

#[cfg(not(feature = "lammps"))]
pub fn run(_: CheckArgs) -> anyhow::Result<()> {
    plugin_path(None).map(|_| ())
}

#[cfg(not(feature = "lammps"))]
pub fn plugin_path(_: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    anyhow::bail!(
        "this rbc was built without LAMMPS: rebuild with `cargo build --release --features lammps` after `bash scripts/setup-lammps.sh` (docs/lammps.md)"
    )
}
