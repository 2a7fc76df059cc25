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

/// With `--json`, a failure is printed as one JSON object `{"scene", "error"}` on standard
/// output (and the message on standard error, with exit code 1).
pub fn run(args: CheckArgs) -> anyhow::Result<()> {
    let (scene, json) = (args.scene.clone(), args.json);
    let result = checked(args);
    // A report that was printed (and failed its thresholds) is the JSON output already.
    let reported = result.as_ref().err().is_some_and(|e| e.downcast_ref::<Disagree>().is_some());
    if let (Err(e), true, false) = (&result, json, reported) {
        println!("{}", serde_json::json!({ "scene": scene, "passed": false, "error": format!("{e:#}") }));
    }
    result
}

#[cfg(feature = "lammps")]
fn checked(args: CheckArgs) -> anyhow::Result<()> {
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
        return Err(Disagree(args.scene).into());
    }
    Ok(())
}

/// A check that ran and printed its report, which exceeds the thresholds.
#[derive(Debug)]
#[cfg_attr(not(feature = "lammps"), allow(dead_code))]
struct Disagree(String);

impl std::fmt::Display for Disagree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: LAMMPS and the native engine disagree beyond the thresholds (docs/check.md)", self.0)
    }
}

impl std::error::Error for Disagree {}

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
    // Absolute: `plugin load` (dlopen) looks a bare file name up on the library path, not here.
    Ok(std::path::absolute(&path)?)
}

#[cfg(not(feature = "lammps"))]
fn checked(_: CheckArgs) -> anyhow::Result<()> {
    plugin_path(None).map(|_| ())
}

#[cfg(not(feature = "lammps"))]
pub fn plugin_path(_: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    anyhow::bail!(
        "this rbc was built without LAMMPS: rebuild with `cargo build --release --features lammps` after `bash scripts/setup-lammps.sh` (docs/lammps.md)"
    )
}
