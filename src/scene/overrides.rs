//! `--set KEY=VALUE`: changes to a scene's TOML made on the command line (`rbc run|gen|check|
//! sweep SCENE --set cell.nv=3000 --set experiment.forces=[0,50,100]`). Each is applied to the
//! scene's TOML table before the scene is parsed and validated, so an override is checked
//! exactly as the same value in the file would be, and an error names the override.

use super::SceneError;
use toml::{Table, Value};

/// One `--set KEY=VALUE`: a dotted key of the scene file and its new value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted path of tables and the key, e.g. `run.minimize.ftol`.
    pub key: String,
    /// `None` removes the key (`--set cell.coupling_stiffness=`: the default applies).
    pub value: Option<Value>,
    /// As given, for messages.
    pub text: String,
}

impl Override {
    /// Parses `KEY=VALUE`. VALUE is TOML (`3000`, `1e-5`, `[0, 50, 100]`, `"one-component"`,
    /// `{ ftol = 1e-5, maxiter = 20000 }`); a bare word that is not TOML (`one-component`)
    /// is taken as a string; nothing after `=` removes the key.
    pub fn parse(text: &str) -> Result<Override, SceneError> {
        let bad = |message: String| SceneError::Override { text: text.to_string(), message };
        let (key, raw) = text.split_once('=').ok_or_else(|| bad("expected KEY=VALUE, e.g. cell.nv=3000".into()))?;
        let key = key.trim();
        let segments: Vec<&str> = key.split('.').collect();
        if segments.iter().any(|s| s.is_empty() || !s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')) {
            return Err(bad(format!("`{key}` is not a dotted key of the scene file (e.g. cell.nv, run.minimize.ftol)")));
        }
        let raw = raw.trim();
        let value = match toml::from_str::<Table>(&format!("value = {raw}")) {
            _ if raw.is_empty() => None,
            Ok(mut t) => t.remove("value"),
            Err(_) if raw.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)) => Some(Value::String(raw.to_string())),
            Err(e) => return Err(bad(format!("`{raw}` is not a TOML value: {}", e.message()))),
        };
        Ok(Override { key: key.to_string(), value, text: text.to_string() })
    }

    /// Whether this override sets `field` (dotted) or a table that holds it, or a key inside
    /// `field` (a validation message about `run.minimize` concerns `run.minimize.ftol`).
    pub fn touches(&self, field: &str) -> bool {
        let within = |outer: &str, inner: &str| inner == outer || inner.strip_prefix(outer).is_some_and(|rest| rest.starts_with('.'));
        within(&self.key, field) || within(field, &self.key)
    }

    /// Sets (or removes) the value in `table`, creating the tables on the way that the file
    /// leaves out.
    fn apply(&self, table: &mut Table) -> Result<(), SceneError> {
        let bad = |message: String| SceneError::Override { text: self.text.clone(), message };
        let segments: Vec<&str> = self.key.split('.').collect();
        let (last, path) = segments.split_last().expect("a key has a segment");
        let mut current = table;
        for (depth, segment) in path.iter().enumerate() {
            let entry = current.entry(segment.to_string()).or_insert_with(|| Value::Table(Table::new()));
            current = match entry {
                Value::Table(t) => t,
                other => return Err(bad(format!("`{}` is a value ({}), not a table", segments[..=depth].join("."), other.type_str()))),
            };
        }
        match &self.value {
            Some(v) => current.insert(last.to_string(), v.clone()),
            None => current.remove(*last),
        };
        Ok(())
    }
}

/// `text` (a scene's TOML) with `overrides` applied in order, as TOML text.
pub fn apply(text: &str, source: &str, overrides: &[Override]) -> Result<String, SceneError> {
    let mut table: Table = toml::from_str(text).map_err(|e| SceneError::Parse { source_name: source.to_string(), message: e.to_string() })?;
    for o in overrides {
        o.apply(&mut table)?;
    }
    toml::to_string(&table).map_err(|e| SceneError::Parse { source_name: source.to_string(), message: format!("writing the overridden scene: {e}") })
}
