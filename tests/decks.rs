//! The committed decks in inputs/ are exactly what `rbc gen` writes for the built-in scenes
//! (so they never drift from the code), the deck writer is deterministic, and every deck holds
//! the styles of its scene's terms and no others.

use rbc::lammps::deck::{num, Deck, DeckOptions, EnergyTerm};
use rbc::scene::{Model, SourcedScene, BUILTIN};
use std::path::Path;

fn deck(name: &str, options: &DeckOptions) -> Deck {
    let model = Model::build(&SourcedScene::load(name).unwrap()).unwrap();
    Deck::build(&model, options).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Regenerate with: `for s in stretching micropipette fluctuations tank-treading channel-flow; do
/// cargo run -- gen $s -o inputs/$s; done`.
#[test]
fn committed_decks_equal_freshly_generated_ones() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("inputs");
    for (name, _) in BUILTIN {
        let d = deck(name, &DeckOptions::default());
        for (file, text) in [(d.data_file(), &d.data), (d.input_file(), &d.input), (Deck::PARAMS_FILE.to_string(), &d.params)] {
            let path = root.join(name).join(&file);
            let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(committed == *text, "{} differs from what rbc gen writes now: regenerate the decks (see this test's doc)", path.display());
        }
    }
}

#[test]
fn the_writer_is_deterministic() {
    let a = deck("fluctuations", &DeckOptions::default());
    let b = deck("fluctuations", &DeckOptions::default());
    assert_eq!(a, b);
}

/// Each data-file number parses back to the model's own bits: positions, velocities and
/// reference positions reach LAMMPS exactly.
#[test]
fn positions_and_velocities_round_trip_exactly() {
    let model = Model::build(&SourcedScene::load("tank-treading").unwrap()).unwrap();
    let d = Deck::build(&model, &DeckOptions::default()).unwrap();
    let section = |title: &str| -> Vec<Vec<String>> {
        let start = d.data.find(&format!("\n{title}")).unwrap_or_else(|| panic!("no {title} section"));
        d.data[start..].lines().skip(3).take_while(|l| !l.is_empty()).map(|l| l.split_whitespace().map(str::to_string).collect()).collect()
    };
    let atoms = section("Atoms");
    let velocities = section("Velocities");
    let s = &model.initial;
    assert_eq!(atoms.len(), s.len());
    for i in 0..s.len() {
        // Engine ids are the LAMMPS atom ids (from FIRST_ID = 1); the sections are in id order.
        let id = s.ids[i] as usize;
        let (a, v) = (&atoms[id - 1], &velocities[id - 1]);
        assert_eq!(a[0].parse::<usize>().unwrap(), id);
        assert_eq!(a[2].parse::<u32>().unwrap(), s.types[i] + 1);
        for k in 0..3 {
            assert_eq!(a[3 + k].parse::<f64>().unwrap().to_bits(), s.x[i][k].to_bits(), "atom {id} x[{k}]");
            assert_eq!(v[1 + k].parse::<f64>().unwrap().to_bits(), s.v[i][k].to_bits(), "atom {id} v[{k}]");
        }
    }
    // The reference positions are the stress-free mesh: each edge's length from them is l0.
    let xref = section("rbc_xref");
    let x = |id: u32| -> [f64; 3] { std::array::from_fn(|k| xref[id as usize][1 + k].parse().unwrap()) };
    for (e, &l0) in model.membrane.cytoskeleton.edges.iter().zip(&model.membrane.cytoskeleton.edge_l0) {
        let (a, b) = (x(e[0]), x(e[1]));
        let l = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        assert!((l - l0).abs() <= 1e-15 * l0, "edge {e:?}: {l} vs l0 {l0}");
    }
}

/// Table S1 in the decks: no fluid or pair style in the quasi-static scenes, membrane viscosity
/// only in tank-treading, coupling friction in tank-treading and channel flow, breaking only in
/// channel flow.
#[test]
fn decks_hold_only_their_scenes_terms() {
    let has = |d: &Deck, text: &str| d.input.lines().any(|l| !l.starts_with('#') && l.contains(text));
    for name in ["stretching", "micropipette"] {
        let d = deck(name, &DeckOptions::default());
        assert!(!has(&d, "pair_style") && !has(&d, "rbc/visc") && !has(&d, "thermostat"), "{name}");
        assert!(has(&d, "minimize") && has(&d, "min_style       fire"), "{name}");
    }
    let tank = deck("tank-treading", &DeckOptions::default());
    assert!(has(&tank, "bond_style      hybrid rbc/wlcpow rbc/visc") && has(&tank, "thermostat ${kBT} ${cbs} ${fbs}"));
    assert!(has(&tank, "pair_style      rbc/dpd") && !has(&tank, "sigma_bs"));
    let channel = deck("channel-flow", &DeckOptions::default());
    assert!(has(&channel, "sigma_bs ${sigma_bs}") && !has(&channel, "rbc/visc") && has(&channel, "thermostat ${kBT} ${cbs} ${fbs}"));
    let fluct = deck("fluctuations", &DeckOptions::default());
    assert!(!has(&fluct, "rbc/visc") && !has(&fluct, "thermostat") && has(&fluct, "group           held id"));
    for d in [&tank, &channel, &fluct] {
        assert!(has(d, "fix             integrate mobile nve") && has(d, "run             ${steps}"));
        assert_eq!(d.energies, [EnergyTerm::Springs, EnergyTerm::Bending, EnergyTerm::LocalArea, EnergyTerm::Volume, EnergyTerm::Coupling]);
    }
}

#[test]
fn options_override_steps_and_cut_the_protocol() {
    let value = |d: &Deck, name: &str| -> String {
        let line = d.input.lines().find(|l| l.split_whitespace().take(2).eq(["variable", name])).unwrap();
        line.split_whitespace().nth(3).unwrap().to_string()
    };
    let short = deck("fluctuations", &DeckOptions { steps: Some(300), setup_only: false, setup_stage: None });
    assert_eq!(value(&short, "steps"), "300");
    assert_eq!(value(&deck("fluctuations", &DeckOptions::default()), "steps"), "100000");
    let quasi = deck("stretching", &DeckOptions { steps: Some(40), setup_only: false, setup_stage: None });
    assert_eq!(value(&quasi, "maxiter"), "40");
    let setup = deck("stretching", &DeckOptions { steps: None, setup_only: true, setup_stage: None });
    assert!(!setup.input.contains("\nminimize ") && setup.input.trim_end().ends_with("run             0"));
    assert_eq!(setup.data, deck("stretching", &DeckOptions::default()).data);
    // The last stage's loads before the setup's run 0.
    let loaded = deck("stretching", &DeckOptions { steps: None, setup_only: true, setup_stage: Some(5) });
    let before_run = &loaded.input[..loaded.input.rfind("run             0").unwrap()];
    assert!(before_run.contains("addforce $(v_F6/count(patch_plus))") && !loaded.input.contains("\nminimize "));
}

#[test]
fn numbers_are_shortest_round_trip() {
    assert_eq!(num(2.5e-4), "2.5e-4");
    assert_eq!(num(0.25), "0.25");
    assert_eq!(num(1.0 / 3.0).parse::<f64>().unwrap(), 1.0 / 3.0);
}
