//! `summary.json`: the machine-readable result of one `rbc run` (docs/run.md lists every
//! field). Physical units, each named in the field: per stage for the quasi-static scenes
//! (the load, the shape observables, the iterations, the residual force and whether the
//! stage converged), the headline numbers of the dynamic ones, and for every run the scene,
//! engine, resolution and wall time.

use super::experiment::{MILLS_2004, MILLS_2004_SOURCE, PIPETTE_FIELDS};
use super::Observer;
use crate::model::units::Quantity;
use crate::scene::native::StageOutcome;
use crate::scene::spec::Experiment;
use crate::scene::{Model, Protocol};
use serde_json::{json, Map, Value};

/// The version of the field layout; raised when a field changes meaning or goes away.
pub const SCHEMA: u32 = 1;

/// What `rbc run` knows about the run besides the observer's table.
pub struct RunFacts<'a> {
    pub engine: &'a str,
    pub wall_s: f64,
    /// The stages that finished, in order (quasi-static scenes).
    pub stages: &'a [StageOutcome],
    /// Seconds from the start of the run to the end of each of them.
    pub stage_ends: &'a [f64],
    /// The error that ended the run early, if one did.
    pub error: Option<String>,
}

/// A finite number, or null (JSON has no NaN).
fn number(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The measurement a stretching run is compared with ([`MILLS_2004`]), so that tools reading
/// the summary (scripts/stage-table.py) need no copy of it.
fn mills_2004() -> Value {
    json!({
        "source": MILLS_2004_SOURCE,
        "columns": ["force_pN", "axial_mean_um", "axial_lower_um", "axial_upper_um", "transverse_mean_um", "transverse_lower_um", "transverse_upper_um"],
        "rows": MILLS_2004,
    })
}

/// The summary of a run of `model` observed by `observer`.
pub fn summary(model: &Model, observer: &Observer, facts: &RunFacts) -> Value {
    let pn = |f: f64| model.units.to_si(Quantity::Force, f) * 1e12;
    let mut top = Map::new();
    top.insert("schema".into(), json!(SCHEMA));
    top.insert("scene".into(), json!(model.scene.name));
    top.insert("source".into(), json!(model.source));
    top.insert("engine".into(), json!(facts.engine));
    top.insert("cell_model".into(), json!(model.scene.cell.model));
    top.insert("nv".into(), json!(model.shape.nv()));
    top.insert("wall_s".into(), number(facts.wall_s));
    top.insert("error".into(), facts.error.as_ref().map_or(Value::Null, |e| json!(e)));
    match &model.protocol {
        Protocol::QuasiStatic { stages, minimize } => {
            let table = observer.table();
            let col = |name: &str| table.column(name).unwrap_or_default();
            let mut rows = Vec::new();
            for (k, outcome) in facts.stages.iter().enumerate() {
                let at = |name: &str| col(name).get(k).copied().unwrap_or(f64::NAN);
                let mut row = Map::new();
                row.insert("stage".into(), json!(outcome.index + 1));
                row.insert("label".into(), json!(outcome.stage.label));
                match &model.scene.experiment {
                    Experiment::Micropipette { .. } => {
                        row.insert("pressure_Pa".into(), number(outcome.stage.load_physical));
                        row.insert("target_volume_ratio".into(), number(outcome.stage.volume_ratio));
                        row.insert("aspiration_length_um".into(), number(at("aspiration_length_um")));
                        row.insert("length_over_radius".into(), number(at("length_over_radius")));
                        for field in PIPETTE_FIELDS {
                            row.insert(field.into(), number(at(field)));
                        }
                    }
                    _ => {
                        row.insert("force_pN".into(), number(outcome.stage.load_physical));
                        row.insert("axial_diameter_um".into(), number(at("axial_diameter_um")));
                        row.insert("transverse_diameter_um".into(), number(at("transverse_diameter_um")));
                    }
                }
                row.insert("volume_ratio".into(), number(at("volume_ratio")));
                row.insert("iterations".into(), json!(outcome.minimize.iterations));
                row.insert("residual_force_model".into(), number(outcome.minimize.max_force));
                row.insert("residual_force_pN".into(), number(pn(outcome.minimize.max_force)));
                row.insert("converged".into(), json!(outcome.converged()));
                row.insert("stop".into(), json!(outcome.minimize.reason.describe()));
                let end = facts.stage_ends.get(k).copied().unwrap_or(f64::NAN);
                let start = if k == 0 { 0.0 } else { facts.stage_ends.get(k - 1).copied().unwrap_or(f64::NAN) };
                row.insert("wall_s".into(), number(end - start));
                rows.push(Value::Object(row));
            }
            let all = facts.stages.len() == stages.len() && facts.stages.iter().all(StageOutcome::converged);
            top.insert("ftol_model".into(), number(minimize.ftol));
            top.insert("ftol_pN".into(), number(pn(minimize.ftol)));
            top.insert("stages_planned".into(), json!(stages.len()));
            top.insert("converged".into(), json!(all && facts.error.is_none()));
            top.insert("stages".into(), Value::Array(rows));
            top.insert("minimizer".into(), json!(minimize.method.name()));
            if matches!(model.scene.experiment, Experiment::Stretching { .. }) {
                top.insert("measurement".into(), mills_2004());
            }
        }
        Protocol::Dynamics { .. } => {
            let headline: Map<String, Value> = observer.headline(model).into_iter().map(|(k, v)| (k.to_string(), number(v))).collect();
            top.insert("headline".into(), Value::Object(headline));
        }
    }
    Value::Object(top)
}
