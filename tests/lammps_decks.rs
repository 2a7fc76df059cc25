//! The shipped decks inside LAMMPS (feature `lammps`; `bash scripts/test.sh` builds the plugin
//! first). Each built-in scene's deck, freshly generated with a short step count (the committed
//! ones in inputs/ are the same files with the full counts, tests/decks.rs), must run in `lmp`
//! without error, and its step-0 energies by term, the cell's area and its volume must be the
//! native engine's (`MembraneForces` on `Model::initial`). `fix rbc/volume vratio` must aim the
//! volume term at the stated multiple of V0.
//!
//! These tests fail, never skip, when LAMMPS or the plugin is missing.
#![cfg(feature = "lammps")]

mod lammps_common;

use lammps_common::{plugin_path, relative, scratch};
use rbc::engine::membrane::MembraneForces;
use rbc::engine::{Settings, Simulation, State};
use rbc::lammps::deck::{Deck, DeckOptions, AREA_COLUMN, VOLUME_COLUMN};
use rbc::scene::model::FIRST_ID;
use rbc::scene::{Model, Protocol, SourcedScene, BUILTIN};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const SUITE: &str = "lammps_decks";
/// Steps of the dynamic scenes, iterations per stage of the quasi-static ones.
const SHORT: u64 = 200;

fn lmp() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lmp = root.join(std::env::var_os("LAMMPS_PREFIX").unwrap_or_else(|| ".venv".into())).join("bin/lmp");
    assert!(lmp.is_file(), "{} is missing: run `bash scripts/setup-lammps.sh`", lmp.display());
    lmp
}

/// Runs `lmp -in in.<name>` in `dir` with the plugin; returns the screen output, or panics with it.
fn run_deck(dir: &Path, deck: &Deck) -> String {
    let out = Command::new(lmp())
        .args(["-var", "plugin"])
        .arg(plugin_path())
        .args(["-in", &deck.input_file(), "-log", "none", "-nocite"])
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot start lmp: {e}"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && !text.contains("ERROR"), "lmp -in {} in {} failed:\n{text}", deck.input_file(), dir.display());
    text
}

/// Every thermo block of the output: its column names and rows.
fn thermo_blocks(output: &str) -> Vec<Vec<HashMap<String, f64>>> {
    let mut blocks = Vec::new();
    let mut lines = output.lines().peekable();
    while let Some(line) = lines.next() {
        let header: Vec<&str> = line.split_whitespace().collect();
        if header.first() != Some(&"Step") {
            continue;
        }
        let mut rows = Vec::new();
        while let Some(row) = lines.peek() {
            let values: Vec<f64> = row.split_whitespace().map_while(|w| w.parse().ok()).collect();
            if values.len() != header.len() {
                break;
            }
            rows.push(header.iter().map(|h| h.to_string()).zip(values).collect());
            lines.next();
        }
        blocks.push(rows);
    }
    blocks
}

/// The native membrane report of the model's initial state: the scene's terms on its membrane
/// particles (the fluid does not enter the membrane terms).
fn native_report(model: &Model) -> rbc::engine::membrane::MembraneReport {
    let n = model.nmembrane();
    let s = &model.initial;
    let mut state = State::new(s.masses.clone());
    for i in (0..s.len()).filter(|&i| ((s.ids[i] - FIRST_ID) as usize) < n) {
        state.push(rbc::engine::Particle { x: s.x[i], v: s.v[i], kind: s.types[i], id: s.ids[i], molecule: s.molecules[i], frozen: s.frozen[i] });
    }
    let dt = match model.protocol {
        Protocol::Dynamics { dt, .. } => dt,
        Protocol::QuasiStatic { .. } => 1e-3,
    };
    let settings = Settings { dt, seed: model.scene.seed, ..Settings::default() };
    let mut sim = Simulation::new(state, model.sim_box, model.dpd.clone(), settings).unwrap();
    let term = MembraneForces::new(&model.membrane, model.params.two(), model.params.one(), model.terms, FIRST_ID).unwrap();
    let report = term.report();
    sim.add_contribution(Box::new(term)).unwrap();
    let r = report.lock().unwrap().clone();
    r
}

/// Each built-in deck runs (a short dynamics or short minimisations of every stage), and its
/// step-0 energies by term equal the native ones to 1e-10 relative (plus 1e-16 of the
/// membrane's total energy: terms that vanish at the stress-free start are zero only up to
/// round-off on both sides), area and volume to 1e-12.
#[test]
fn every_shipped_deck_runs_and_starts_with_the_native_energies() {
    for (name, _) in BUILTIN {
        let model = Model::build(&SourcedScene::load(name).unwrap()).unwrap();
        let deck = Deck::build(&model, &DeckOptions { steps: Some(SHORT), setup_only: false, setup_stage: None }).unwrap();
        let dir = scratch(SUITE, name);
        deck.write(&dir).unwrap();
        let output = run_deck(&dir, &deck);
        let blocks = thermo_blocks(&output);
        let start = blocks.first().and_then(|b| b.first()).unwrap_or_else(|| panic!("{name}: no thermo output:\n{output}"));
        assert_eq!(start["Step"], 0.0);
        let native = native_report(&model);
        let total = native.total_energy().abs();
        assert!(total > 0.0, "{name}: the native energy is zero, the comparison would be vacuous");
        for term in &deck.energies {
            let (got, want) = (start[term.column()], term.of(&native));
            let tol = 1e-10 * want.abs() + 1e-16 * total;
            assert!((got - want).abs() <= tol, "{name}: {} = {got} in LAMMPS, {want} native", term.column());
        }
        assert!(relative(start[AREA_COLUMN], native.cell_area[0]) <= 1e-12, "{name}: area {} vs {}", start[AREA_COLUMN], native.cell_area[0]);
        assert!(relative(start[VOLUME_COLUMN], native.cell_volume[0]) <= 1e-12, "{name}: volume {} vs {}", start[VOLUME_COLUMN], native.cell_volume[0]);
        // The protocol ran: the last thermo row is past the start.
        let last = blocks.last().and_then(|b| b.last()).unwrap();
        assert!(last["Step"] >= SHORT as f64, "{name}: the run stopped at step {}", last["Step"]);
        eprintln!("{name}: E_total {total:.6}, {} thermo blocks, last step {}", blocks.len(), last["Step"]);
    }
}

/// `vratio R` in the micropipette's initial state (already swollen, V = 1.2 V0) gives the volume
/// energy `kv (V - R V0)²/(2 R V0)` at once, and a minimisation brings V to about `R V0` (the
/// other terms resist a little).
#[test]
fn fix_volume_vratio_targets_the_swollen_volume() {
    let model = Model::build(&SourcedScene::load("micropipette").unwrap()).unwrap();
    let deck = Deck::build(&model, &DeckOptions { steps: None, setup_only: true, setup_stage: None }).unwrap();
    let dir = scratch(SUITE, "vratio");
    deck.write(&dir).unwrap();
    let ratio = 1.1;
    let extra = format!(
        "\nfix             shape bilayer rbc/volume 1 kv ${{kv}} vratio {ratio}\nrun             0\n\
         minimize        0 1e-6 3000 3000\n"
    );
    std::fs::write(dir.join(deck.input_file()), format!("{}{extra}", deck.input)).unwrap();
    let output = run_deck(&dir, &deck);
    let blocks = thermo_blocks(&output);
    assert_eq!(blocks.len(), 3, "setup, vratio, minimisation:\n{output}");
    let v0 = model.shape.volume;
    let kv = model.params.two().unwrap().kv;
    let swollen = &blocks[1][0];
    let target = ratio * v0;
    let v_start = model.membrane.cell_volumes(&model.membrane.positions)[0];
    assert!((v_start / v0 - 1.2).abs() < 0.01, "the deck starts swollen: V/V0 = {}", v_start / v0);
    let want = kv * (v_start - target).powi(2) / (2.0 * target);
    assert!(relative(swollen["E_volume"], want) <= 1e-9, "E_volume {} vs kv (V - R V0)²/(2 R V0) = {want}", swollen["E_volume"]);
    assert_eq!(blocks[0][0]["V_cell"], swollen["V_cell"], "redefining the fix moves nothing");
    let relaxed = blocks[2].last().unwrap();
    let v = relaxed["V_cell"];
    assert!((v / target - 1.0).abs() < 0.01, "relaxed V/V0 = {} for a target of {ratio}", v / v0);
}
