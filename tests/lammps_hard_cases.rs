//! The plugin side of the hard cases (issue 14, feature `lammps`): a data file without its
//! `rbc_link` section is a LAMMPS ERROR naming the section (it ran with E_coupling = 0), a
//! plugin the loader cannot open shows the loader's own reason (it showed only "Unrecognized
//! bond style"), and a plugin built from other sources than `rbc` is refused, naming both
//! build identifiers.

mod lammps_common;

use lammps_common::{lmp_binary, plugin_path, scratch};
use rbc::lammps::check::{compare_terms, run_deck};
use rbc::lammps::deck::{Deck, DeckOptions};
use rbc::lammps::driver::check_plugin;
use rbc::scene::{Model, SourcedScene, BUILTIN};
use std::path::Path;

const SUITE: &str = "lammps_hard_cases";

#[test]
fn a_data_file_without_rbc_link_is_an_error_naming_the_section() {
    let text = BUILTIN.iter().find(|(n, _)| *n == "stretching").unwrap().1.replacen("nv = 500", "nv = 100", 1);
    let model = Model::build(&SourcedScene::parse(&text, "hard.toml", Path::new(".")).unwrap()).unwrap();
    let mut deck = Deck::build(&model, &DeckOptions { setup_only: true, ..DeckOptions::default() }).unwrap();
    // It is the data file's last section.
    let start = deck.data.find("\nrbc_link\n").expect("the deck's data file has an rbc_link section");
    deck.data.truncate(start + 1);
    assert!(!deck.data.contains("rbc_link"));
    let err = match run_deck(&deck, &scratch(SUITE, "no_link"), &plugin_path(), &[]) {
        Ok(_) => panic!("LAMMPS ran a two-component cell without its coupling partners"),
        Err(e) => format!("{e:#}"),
    };
    assert!(err.contains("rbc_link") && err.contains("no atom of group"), "{err}");
}

#[test]
fn a_plugin_the_loader_cannot_open_shows_the_loaders_reason() {
    let dir = scratch(SUITE, "bad_plugin");
    let not_elf = dir.join("notaplugin.so");
    std::fs::write(&not_elf, "not an ELF file").unwrap();
    let err = check_plugin(&not_elf).unwrap_err().to_string();
    assert!(err.contains("Open of file") && err.contains("notaplugin.so") && (err.contains("ELF") || err.contains("too short")), "{err}");
}

#[test]
fn a_plugin_from_other_sources_is_refused_naming_both_builds() {
    check_plugin(&plugin_path()).unwrap_or_else(|e| panic!("{e}"));
    // The same plugin with one digit of its build identifier changed.
    let mut bytes = std::fs::read(plugin_path()).unwrap();
    let id = rbc::BUILD_ID.as_bytes();
    let at = bytes.windows(id.len()).position(|w| w == id).expect("the plugin holds its build identifier");
    let last = at + id.len() - 1;
    bytes[last] = if bytes[last] == b'0' { b'1' } else { b'0' };
    let other = scratch(SUITE, "other_build").join("librbc_lammps_plugin.so");
    std::fs::write(&other, bytes).unwrap();
    let err = check_plugin(&other).unwrap_err().to_string();
    assert!(err.contains("built from other sources") && err.contains(rbc::BUILD_ID) && err.contains("plugin 0.1.0-"), "{err}");
}

/// `rbc check` of a coarse Nv = 12 cell: in its randomly deformed bending case neighbouring
/// normals are about 127° apart, which the plugin refused at the fixed 120° limit. The refusal
/// now names the scene field; with `cell.fold_limit_deg = 150` the plugin gets that limit
/// through the deck and both engines agree on every term.
#[test]
fn a_coarse_cell_passes_the_term_check_with_a_larger_fold_limit() {
    let model = |extra: &str| {
        let text = BUILTIN.iter().find(|(n, _)| *n == "stretching").unwrap().1.replacen("nv = 500", &format!("nv = 12{extra}"), 1);
        Model::build(&SourcedScene::parse(&text, "hard.toml", Path::new(".")).unwrap()).unwrap()
    };
    let err = format!("{:#}", compare_terms(&model(""), &plugin_path()).err().expect("the 120° limit refuses the deformed Nv = 12 cell"));
    assert!(err.contains("beyond the fold limit of 120") && err.contains("cell.fold_limit_deg"), "{err}");
    let reports = compare_terms(&model("\nfold_limit_deg = 150"), &plugin_path()).unwrap_or_else(|e| panic!("{e:#}"));
    assert!(reports.iter().any(|r| r.term == "bending"));
    for r in &reports {
        assert!(r.max_rel_force_error < 1e-10, "{}: {:e}", r.term, r.max_rel_force_error);
    }
}

/// A generated deck runs with `lmp -in` however it finds the plugin, and none of the ways
/// prints a failed `plugin load`: named with `-var plugin`, on LAMMPS_PLUGIN_PATH (where the
/// deck's unconditional `plugin load` of the default name printed "Open of file ... failed"),
/// or copied into the deck's folder (where the bare default name did not load).
#[test]
fn a_deck_finds_the_plugin_every_documented_way_without_a_failed_load() {
    let text = BUILTIN.iter().find(|(n, _)| *n == "stretching").unwrap().1.replacen("nv = 500", "nv = 100", 1);
    let model = Model::build(&SourcedScene::parse(&text, "hard.toml", Path::new(".")).unwrap()).unwrap();
    let deck = Deck::build(&model, &DeckOptions { setup_only: true, ..DeckOptions::default() }).unwrap();
    let plugin = plugin_path();
    let run = |case: &str, configure: &dyn Fn(&mut std::process::Command, &Path)| {
        let dir = scratch(SUITE, case);
        deck.write(&dir).unwrap();
        let mut lmp = std::process::Command::new(lmp_binary());
        lmp.args(["-in", &deck.input_file(), "-log", "none", "-nocite"]).current_dir(&dir).env_remove("LAMMPS_PLUGIN_PATH");
        configure(&mut lmp, &dir);
        let out = lmp.output().unwrap();
        let screen = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success() && !screen.contains("ERROR"), "{case}: lmp failed:\n{screen}");
        assert!(!screen.contains("Open of file"), "{case}: a failed plugin load is printed:\n{screen}");
        assert!(screen.contains("E_springs"), "{case}: no thermo output:\n{screen}");
    };
    run("var_plugin", &|lmp, _| {
        lmp.args(["-var", "plugin", plugin.to_str().unwrap()]);
    });
    run("plugin_path", &|lmp, _| {
        lmp.env("LAMMPS_PLUGIN_PATH", plugin.parent().unwrap());
    });
    run("plugin_here", &|_, dir| {
        let here = dir.join("librbc_lammps_plugin.so");
        let _ = std::fs::remove_file(&here);
        std::os::unix::fs::symlink(&plugin, &here).unwrap();
    });
}

/// The fluid's thermal temperature is one definition in both engines (the deck's
/// `compute temp/profile` against the engine's bins), as is the raw temperature of the mobile
/// atoms (LAMMPS's temp counted the resting wall layers too), so that the engines still
/// compare: 200 steps of a channel flow, sample by sample.
#[test]
fn both_engines_report_the_same_temperatures() {
    let text = BUILTIN.iter().find(|(n, _)| *n == "channel-flow").unwrap().1
        .replacen("nv = 500", "nv = 100", 1).replacen("wall_shear_stress = 0.15", "wall_shear_stress = 1.5", 1).replacen("length = 2.5", "length = 1.0", 1);
    let model = Model::build(&SourcedScene::parse(&text, "hard.toml", Path::new(".")).unwrap()).unwrap();
    let sample = |temperatures: &mut Vec<(f64, f64)>, e: rbc::scene::native::Event| {
        if let rbc::scene::native::Event::Sample(s) = e {
            temperatures.push((s.thermo.temperature, s.fluid_temperature));
        }
    };
    let mut native = Vec::new();
    let mut run = rbc::scene::native::simulation(&model, 1).unwrap();
    run.drive(&model, Some(200), 100, |e| sample(&mut native, e)).unwrap();
    let mut lammps = Vec::new();
    rbc::lammps::run::drive(&model, &scratch(SUITE, "temperatures"), &plugin_path(), Some(200), 100, |e| sample(&mut lammps, e)).unwrap_or_else(|e| panic!("{e:#}"));
    assert_eq!(native.len(), 3);
    assert_eq!(native.len(), lammps.len());
    for (k, (n, l)) in native.iter().zip(&lammps).enumerate() {
        assert!((n.0 - l.0).abs() <= 1e-9 * n.0 && (n.1 - l.1).abs() <= 1e-9 * n.1, "sample {k}: native (raw, thermal) {n:?}, LAMMPS {l:?}");
    }
}
