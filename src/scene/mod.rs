//! Scenes: an experiment described in physical units (a TOML file, docs/scenes.md), checked,
//! and turned into the [`Model`] that the deck writer and the native engine both read.
//!
//! - [`spec`]: the file format, one serde struct per table, unknown fields rejected;
//! - [`validate`]: the rules serde cannot express (which fields an experiment allows, ranges);
//! - [`model`]: model units, the terms of Table S1, box, fluid, walls, loads, initial particles.
//!
//! The five built-in scenes are the files in `scenes/`, compiled in, so `rbc gen stretching`
//! needs no file and `scenes/stretching.toml` is a starting point for one's own.

pub mod budget;
pub mod check;
pub mod held;
pub mod hints;
pub mod model;
pub mod spec;
pub mod thermal;
pub mod validate;
pub mod native;
pub mod regime;
pub mod stability;
pub mod overrides;

pub use model::{CellParams, Fluid, Load, Model, Protocol, Stage, Walls};
pub use overrides::Override;
pub use spec::Scene;

use std::path::{Path, PathBuf};
use thiserror::Error;

/// The built-in scenes: name and file text.
pub const BUILTIN: [(&str, &str); 5] = [
    ("micropipette", include_str!("../../scenes/micropipette.toml")),
    ("fluctuations", include_str!("../../scenes/fluctuations.toml")),
    ("tank-treading", include_str!("../../scenes/tank-treading.toml")),
    ("channel-flow", include_str!("../../scenes/channel-flow.toml")),
    ("stretching", include_str!("../../scenes/stretching.toml")),
];

#[derive(Debug, Error)]
pub enum SceneError {
    #[error("{source_name}: {message}")]
    Parse { source_name: String, message: String },
    /// A field with a value the model cannot use.
    #[error("{source_name}{}: {field}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid { source_name: String, line: Option<usize>, field: String, message: String },
    #[error("{0}")]
    Io(String),
    #[error("building the scene: {0}")]
    Engine(String),
    /// A `--set KEY=VALUE` that cannot be applied, or whose value the scene refuses.
    #[error("--set {text}: {message}")]
    Override { text: String, message: String },
    /// A failure while the protocol runs, the message leading with the phase (stage, step).
    #[error("{0}")]
    Run(String),
}

impl SceneError {
    pub(crate) fn engine(e: crate::engine::EngineError) -> SceneError {
        SceneError::Engine(e.to_string())
    }
}

/// A parsed scene with where it came from (a built-in name or a file), for messages and for
/// paths relative to the file.
#[derive(Debug, Clone)]
pub struct SourcedScene {
    pub scene: Scene,
    /// `builtin:<name>` or the file path.
    pub source: String,
    /// The TOML text, to find a field's line for an error.
    pub text: String,
    /// The `--set` overrides applied to the text (their fields have no line in it).
    pub overrides: Vec<Override>,
    /// Folder that relative paths in the scene are relative to.
    pub dir: PathBuf,
}

impl SourcedScene {
    /// Parses TOML text. Any input gives a scene or an error, never a panic.
    pub fn parse(text: &str, source: &str, dir: &Path) -> Result<SourcedScene, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse { source_name: source.to_string(), message: pinpoint(text, e) })?;
        let sourced = SourcedScene { scene, source: source.to_string(), text: text.to_string(), overrides: vec![], dir: dir.to_path_buf() };
        validate::check(&sourced)?;
        Ok(sourced)
    }

    /// [`SourcedScene::parse`] of `text` with `overrides` applied first (`--set`). An error
    /// caused by an override names it; errors elsewhere keep the file's lines.
    pub fn parse_with(text: &str, source: &str, dir: &Path, overrides: &[Override]) -> Result<SourcedScene, SceneError> {
        if overrides.is_empty() {
            return SourcedScene::parse(text, source, dir);
        }
        let merged = overrides::apply(text, source, overrides)?;
        let scene: Scene = match toml::from_str(&merged) {
            Ok(scene) => scene,
            Err(e) => {
                // The first override after which the scene no longer parses is the culprit.
                for k in 1..=overrides.len() {
                    let partial = overrides::apply(text, source, &overrides[..k])?;
                    if let Err(e) = toml::from_str::<Scene>(&partial) {
                        if toml::from_str::<Scene>(&overrides::apply(text, source, &overrides[..k - 1])?).is_ok() {
                            return Err(SceneError::Override { text: overrides[k - 1].text.clone(), message: e.message().to_string() });
                        }
                    }
                }
                return Err(SceneError::Parse { source_name: source.to_string(), message: pinpoint(text, e) });
            }
        };
        let sourced = SourcedScene { scene, source: source.to_string(), text: text.to_string(), overrides: overrides.to_vec(), dir: dir.to_path_buf() };
        validate::check(&sourced)?;
        Ok(sourced)
    }

    /// A built-in name (`stretching`, ...) or a path to a scene file.
    pub fn load(name_or_path: &str) -> Result<SourcedScene, SceneError> {
        SourcedScene::load_with(name_or_path, &[])
    }

    /// [`SourcedScene::load`] with `--set` overrides applied.
    pub fn load_with(name_or_path: &str, overrides: &[Override]) -> Result<SourcedScene, SceneError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return SourcedScene::parse_with(text, &format!("builtin:{name}"), Path::new("."), overrides);
        }
        let path = Path::new(name_or_path);
        let bytes = std::fs::read(path).map_err(|e| {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            SceneError::Io(format!(
                "{name_or_path}: not a built-in scene ({}) and not a readable file: {e}",
                names.join(", ")
            ))
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let before = &e.as_bytes()[..at];
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let column = at - before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1) + 1;
            SceneError::Parse {
                source_name: name_or_path.to_string(),
                message: format!("line {line}, column {column} (byte {at}, 0x{:02x}): the file is not UTF-8 text; save it as UTF-8", e.as_bytes()[at]),
            }
        })?;
        SourcedScene::parse_with(&text, name_or_path, path.parent().unwrap_or(Path::new(".")), overrides)
    }

    pub fn relative(&self, path: &Path) -> PathBuf {
        if path.is_absolute() {
            path.to_path_buf()
        } else {
            self.dir.join(path)
        }
    }

    /// An error about `field` (dotted, e.g. `experiment.forces`), with its line if it is in the text.
    pub fn invalid(&self, field: &str, message: impl Into<String>) -> SceneError {
        if let Some(o) = self.overrides.iter().rev().find(|o| o.touches(field)) {
            return SceneError::Override { text: o.text.clone(), message: format!("{field}: {}", message.into()) };
        }
        SceneError::Invalid { source_name: self.source.clone(), line: line_of(&self.text, field), field: field.to_string(), message: message.into() }
    }
}

/// The parser's message, led by the line of the offending key where the parser only names
/// its table (an unknown field inside `[experiment]`, say).
fn pinpoint(text: &str, e: toml::de::Error) -> String {
    let message = e.to_string();
    let unknown = e.message().strip_prefix("unknown field `").and_then(|m| m.split_once('`')).map(|(k, _)| k.to_string());
    let table_line = e.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
    let key_line = unknown.and_then(|key| {
        text.lines().enumerate().skip(table_line.unwrap_or(1).saturating_sub(1)).find_map(|(n, l)| {
            let k = l.split('#').next()?.split_once('=')?.0.trim();
            (k == key).then_some(n + 1)
        })
    });
    if let Some(n) = key_line {
        return format!("line {n}: {}\n{message}", e.message());
    }
    // The 1-based line where the span starts (the table header the parser names).
    let span_line = e.span().map(|s| text.as_bytes()[..s.start.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1);
    if let Some((n, field)) = span_line.and_then(|l| offending_value(text, l, e.message())) {
        return format!("line {n}: field `{field}`: {}\n{message}", e.message());
    }
    if let Some(note) = span_line.and_then(|l| partial_units(text, l, e.message())) {
        return format!("{note}\n{message}");
    }
    message
}

/// The line and dotted field of the value a type error quotes (`invalid type: string "2.5",
/// expected f64`) within the table starting at `table_line`, where the parser names only the
/// table (values inside an inline table or an array of a tagged table such as `[experiment]`).
fn offending_value(text: &str, table_line: usize, message: &str) -> Option<(usize, String)> {
    let rest = message.strip_prefix("invalid type: ")?;
    let literal = match rest.find(['"', '`']) {
        Some(i) if rest[i..].starts_with('"') => {
            let end = rest[i + 1..].find('"')?;
            format!("\"{}\"", &rest[i + 1..i + 1 + end])
        }
        Some(i) => {
            let end = rest[i + 1..].find('`')?;
            rest[i + 1..i + 1 + end].to_string()
        }
        None => return None,
    };
    let lines: Vec<&str> = text.lines().collect();
    let header = lines.get(table_line - 1)?.trim();
    let table = header.strip_prefix('[')?.strip_suffix(']')?.trim().to_string();
    for (n, raw) in lines.iter().enumerate().skip(table_line) {
        let line = raw.split('#').next().unwrap_or("");
        if line.trim_start().starts_with('[') {
            break;
        }
        let Some(at) = line.find(&literal) else { continue };
        // The key is the word before the last `=` ahead of the value.
        let before = &line[..at];
        let eq = before.rfind('=')?;
        let key = before[..eq].trim_end().rsplit(|c: char| c == '{' || c == ',' || c.is_whitespace()).next()?.trim();
        let outer = line.split_once('=').map(|(k, _)| k.trim()).filter(|k| *k != key);
        let field = match outer {
            Some(o) => format!("{table}.{o}.{key}"),
            None => format!("{table}.{key}"),
        };
        return Some((n + 1, field));
    }
    None
}

/// `[units]` is all or nothing: a missing field there is explained with the whole list.
fn partial_units(text: &str, table_line: usize, message: &str) -> Option<String> {
    message.strip_prefix("missing field `")?;
    let lines: Vec<&str> = text.lines().collect();
    if lines.get(table_line - 1)?.split('#').next()?.trim() != "[units]" {
        return None;
    }
    const FIELDS: [&str; 7] = ["diameter_model", "diameter", "shear_modulus_model", "shear_modulus", "viscosity_model", "viscosity", "temperature"];
    let given: Vec<&str> = lines[table_line..]
        .iter()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .take_while(|l| !l.starts_with('['))
        .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim()))
        .collect();
    let missing: Vec<&str> = FIELDS.iter().copied().filter(|f| !given.contains(f)).collect();
    Some(format!(
        "line {table_line}: [units] is all or nothing: it replaces the paper's match as a whole, so all 7 fields are needed (missing: {}); or remove [units] for the default match",
        missing.join(", ")
    ))
}

/// The 1-based line of a dotted key `table.key` (or of `[table]` for a bare table name) in
/// TOML text, following `[table]` headers and inline `key = { ... }` tables one level deep.
fn line_of(text: &str, field: &str) -> Option<usize> {
    let (table, key) = match field.rsplit_once('.') {
        Some((t, k)) => (t, k),
        None => ("", field),
    };
    let mut current = String::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if let Some(header) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            current = header.trim().to_string();
            if current == field {
                return Some(n + 1);
            }
            continue;
        }
        let Some((k, _)) = line.split_once('=') else { continue };
        let k = k.trim();
        if current == table && k == key {
            return Some(n + 1);
        }
        // `table = { key = ... }` or a key of the parent table naming the whole field.
        if (current.is_empty() && k == table) || (!table.is_empty() && table.rsplit_once('.').is_some_and(|(t, last)| t == current && last == k)) {
            return Some(n + 1);
        }
    }
    None
}
