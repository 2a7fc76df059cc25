//! Scene files: the built-ins parse and build, each experiment holds only the terms of Table S1,
//! bad scenes get errors that name the field and its line, and no input panics the parser.

use rbc::engine::membrane::MembraneTerms;
use rbc::scene::model::types;
use rbc::scene::{Load, Model, Protocol, SceneError, SourcedScene, BUILTIN};
use rand::{rngs::StdRng, Rng, SeedableRng};
use std::path::Path;

fn parse(text: &str) -> Result<SourcedScene, SceneError> {
    SourcedScene::parse(text, "test.toml", Path::new("."))
}

fn builtin(name: &str) -> &'static str {
    BUILTIN.iter().find(|(n, _)| *n == name).unwrap().1
}

fn error_of(text: &str) -> String {
    match parse(text).and_then(|s| Model::build(&s).map(|_| ())) {
        Ok(()) => panic!("scene was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_builtin_scene_builds() {
    for (name, _) in BUILTIN {
        let s = SourcedScene::load(name).unwrap();
        let m = Model::build(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.scene.name, name);
        assert_eq!(m.nmembrane(), 1000, "{name}: two networks of 500 vertices");
        m.initial.validate().unwrap();
        eprintln!("{name}: {} particles, box {:?}, fixed {}, load {:?}", m.initial.len(), m.sim_box.len().as_slice(), m.fixed.len(), match &m.load { Load::None => "none".to_string(), Load::Patches { minus, plus } => format!("patches {} {}", minus.len(), plus.len()), Load::Pipette { radius, .. } => format!("pipette {radius}") });
    }
}
