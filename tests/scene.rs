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
        // The micropipette resolves its pipette with 3000 vertices (docs/micropipette.md).
        let nv = if name == "micropipette" { 3000 } else { 500 };
        assert_eq!(m.nmembrane(), 2 * nv, "{name}: two networks of {nv} vertices");
        m.initial.validate().unwrap();
        eprintln!("{name}: {} particles, box {:?}, fixed {}, load {:?}", m.initial.len(), m.sim_box.len().as_slice(), m.fixed.len(), match &m.load { Load::None => "none".to_string(), Load::Patches { minus, plus } => format!("patches {} {}", minus.len(), plus.len()), Load::Pipette { radius, .. } => format!("pipette {radius}") });
    }
}

/// The terms of Table S1: "independent" parameters are absent, not zero.
#[test]
fn each_experiment_holds_only_the_terms_of_table_s1() {
    let terms = |name: &str| Model::build(&SourcedScene::load(name).unwrap()).unwrap().terms;
    let elastic = MembraneTerms {
        springs: true,
        area_repulsion: true,
        bending: true,
        local_area: true,
        volume: true,
        coupling_elastic: true,
        ..MembraneTerms::none()
    };
    assert_eq!(terms("stretching"), elastic);
    assert_eq!(terms("micropipette"), elastic);
    assert_eq!(terms("fluctuations"), elastic, "fluctuations: no viscosity, no friction (independent)");
    assert_eq!(terms("tank-treading"), MembraneTerms { coupling_dissipative: true, viscosity: true, ..elastic });
    assert_eq!(terms("channel-flow"), MembraneTerms { coupling_breaking: true, coupling_dissipative: true, ..elastic });
}

#[test]
fn quasi_static_scenes_have_no_fluid_and_dynamic_ones_do() {
    for (name, _) in BUILTIN {
        let m = Model::build(&SourcedScene::load(name).unwrap()).unwrap();
        let fluid_particles = (0..m.initial.len()).filter(|&i| m.initial.types[i] >= types::INNER).count();
        match m.protocol {
            Protocol::QuasiStatic { .. } => {
                assert!(m.fluid.is_none() && fluid_particles == 0, "{name}");
                assert!(m.initial.v.iter().all(|v| v.norm() == 0.0), "{name}: a minimisation starts at rest");
            }
            Protocol::Dynamics { .. } => assert!(m.fluid.is_some() && fluid_particles > 0, "{name}"),
        }
    }
}

/// The geometry in model units follows the unit match: 1 model length = D0^P / D0^M.
#[test]
fn lengths_and_loads_are_converted_from_physical_units() {
    let text = builtin("stretching").replace("[domain]", "[units]\ndiameter_model = 15.64\ndiameter = 7.82\nshear_modulus_model = 12.125\nshear_modulus = 4.725\nviscosity_model = 1.8\nviscosity = 6e-3\ntemperature = 310.15\n\n[domain]");
    let m = Model::build(&parse(&text).unwrap()).unwrap();
    let x = &m.membrane.positions[..500];
    let width = x.iter().map(|p| p.x).fold(f64::MIN, f64::max) - x.iter().map(|p| p.x).fold(f64::MAX, f64::min);
    // Evans–Fung D0 = 7.82 µm is 15.64 model lengths at 2 per µm (the mesh spans D0 within its resolution).
    assert!((width / 15.64 - 1.0).abs() < 0.02, "width {width}");
    assert!((m.sim_box.len().x - 60.0).abs() < 1e-12);
    let Protocol::QuasiStatic { stages, .. } = &m.protocol else { panic!() };
    // Force scale = energy / length; 200 pN in model units by hand from the scales.
    let force = m.units.scale(rbc::model::units::Quantity::Force);
    assert!((stages.last().unwrap().load * force / 200e-12 - 1.0).abs() < 1e-12);
}

#[test]
fn the_held_vertices_are_the_lowest_and_both_networks_are_held() {
    let m = Model::build(&SourcedScene::load("fluctuations").unwrap()).unwrap();
    assert_eq!(m.fixed.len(), 2 * 65, "13 % of 500 vertices, on both networks");
    let x = &m.membrane.positions;
    let highest_fixed = m.fixed.iter().filter(|&&k| k < 500).map(|&k| x[k as usize].z).fold(f64::MIN, f64::max);
    let free_below = (0..500u32).filter(|k| !m.fixed.contains(k) && x[*k as usize].z < highest_fixed).count();
    assert_eq!(free_below, 0);
    assert!(m.fixed.iter().all(|&k| m.initial.frozen[k as usize]));
    let c = Model::build(&SourcedScene::load("channel-flow").unwrap()).unwrap();
    assert_eq!(c.fixed.len(), 2, "two attachment points, on the bilayer only (tests/dynamic.rs)");
    let (a, b) = (x.len(), c.membrane.positions[c.fixed[1] as usize] - c.membrane.positions[c.fixed[0] as usize]);
    assert!(a > 0 && (b.norm() - 2.5).abs() < 0.6, "attachment points {} µm apart", b.norm());
}

#[test]
fn bad_scenes_name_the_field_and_its_line() {
    let s = builtin("stretching");
    let e = error_of(&s.replace("patch_diameter = 2.0", "patch_diameter = 2.0\npatch_radius = 1.0"));
    assert!(e.contains("line 23: unknown field `patch_radius`, expected `forces` or `patch_diameter`"), "{e}");
    let e = error_of(&s.replace("nv = 500 ", "nv = 5 "));
    assert!(e.contains("test.toml:9: cell.nv") && e.contains("at least 12"), "{e}");
    let e = error_of(&s.replace("shear_modulus = 6.0", "shear_modulus = -6.0"));
    assert!(e.contains(":12: cell.shear_modulus") && e.contains("positive"), "{e}");
    let e = error_of(&s.replace("coupling_stiffness = 46.0", "coupling_stiffness = 46.0\nbilayer_viscosity = 0.008"));
    assert!(e.contains("cell.bilayer_viscosity") && e.contains("independent of stretching"), "{e}");
    let e = error_of(&s.replace("[experiment]", "[fluid]\ngamma_outer = 1.0\ngamma_inner = 1.0\n\n[experiment]"));
    assert!(e.contains("quasi-static and has no fluid"), "{e}");
    let e = error_of(&s.replace("kind = \"stretching\"", "kind = \"stretch\""));
    assert!(e.contains("unknown variant `stretch`") && e.contains("tank-treading"), "{e}");
    let e = error_of(&s.replace("shear_modulus = 6.0", "shear_modulus = \"sick\""));
    assert!(e.contains("unknown preset \"sick\"") && e.contains("healthy-37"), "{e}");
    let e = error_of(&builtin("tank-treading").replace("dt = 2e-3 ", "dt = 0.0 "));
    assert!(e.contains("run.dt") && e.contains("positive"), "{e}");
    let e = error_of(&builtin("fluctuations").replace("[fluid]", "[other]"));
    assert!(e.contains("unknown field `other`"), "{e}");
    let e = error_of(&builtin("fluctuations").replace("size = [12.0, 12.0, 8.0]", "size = [6.0, 12.0, 8.0]"));
    assert!(e.contains("domain.size") && e.contains("does not fit"), "{e}");
    let e = error_of(&builtin("channel-flow").replace("coupling_strength = 10.0", "coupling_strength = 10.0\nmodel = \"one-component\""));
    assert!(e.contains("duplicate key `model`"), "{e}");
    let e = SourcedScene::load("no-such-scene").unwrap_err().to_string();
    assert!(e.contains("not a built-in scene") && e.contains("micropipette"), "{e}");
}

/// A timestep past the explicit stability limit of the membrane viscosity (docs/timestep.md:
/// the tank-treading membrane's springs pass full extension within 34 steps at Δt = 3e-3) is
/// refused before anything runs, naming the network, its damping rate and the largest Δt; the
/// one-component membrane the same. Fluctuations, without membrane viscosity, is not limited by it.
#[test]
fn a_timestep_past_the_viscosity_stability_limit_is_refused() {
    let tank = builtin("tank-treading");
    let dt = tank.lines().find(|l| l.starts_with("dt = ")).expect("the scene sets dt").to_string();
    let e = error_of(&tank.replace(&dt, "dt = 3e-3"));
    assert!(e.contains("run.dt") && e.contains("cytoskeleton viscosity") && e.contains("λΔt = 2.4") && e.contains("run.dt ≤ 2.4"), "{e}");
    let two_component_only = ["coupling_", "cytoskeleton_viscosity", "bilayer_viscosity"];
    let one: String = tank
        .replace("model = \"two-component\"", "model = \"one-component\"")
        .lines()
        .filter(|l| !two_component_only.iter().any(|f| l.starts_with(f)))
        .map(|l| format!("{l}\n"))
        .collect();
    let e = error_of(&one.replace(&dt, "dt = 1e-2"));
    assert!(e.contains("run.dt") && e.contains("membrane viscosity"), "{e}");
    let fl = builtin("fluctuations");
    let fdt = fl.lines().find(|l| l.starts_with("dt = ")).expect("the scene sets dt").to_string();
    assert!(Model::build(&parse(&fl.replace(&fdt, "dt = 3e-3")).unwrap()).is_ok());
}

/// Any bytes give a scene or an error, never a panic: random mutations of the built-ins
/// (bytes flipped, deleted, duplicated; lines swapped) and random text.
#[test]
fn scene_parsing_never_panics() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut accepted = 0;
    for round in 0..3000 {
        // Unswollen: the micropipette's swelling minimises when its model is built (seconds).
        let base = BUILTIN[round % BUILTIN.len()].1.replace("swelling = 1.2", "swelling = 1.0").into_bytes();
        let mut bytes = base.clone();
        for _ in 0..rng.gen_range(1..6) {
            if bytes.is_empty() {
                break;
            }
            let at = rng.gen_range(0..bytes.len());
            match rng.gen_range(0..4) {
                0 => bytes[at] = rng.gen(),
                1 => {
                    bytes.remove(at);
                }
                2 => {
                    let end = (at + rng.gen_range(1..40)).min(bytes.len());
                    let chunk = bytes[at..end].to_vec();
                    let to = rng.gen_range(0..bytes.len());
                    bytes.splice(to..to, chunk);
                }
                _ => bytes[at] = b"0123456789.-e[]{}=\"#\n"[rng.gen_range(0..21)],
            }
        }
        let text = String::from_utf8_lossy(&bytes);
        let outcome = std::panic::catch_unwind(|| parse(&text).and_then(|s| Model::build(&s).map(|m| m.initial.len())));
        match outcome {
            Ok(Ok(_)) => accepted += 1,
            Ok(Err(e)) => assert!(!e.to_string().is_empty()),
            Err(_) => panic!("panicked on:\n{text}"),
        }
    }
    eprintln!("{accepted} of 3000 mutated scenes were valid");
    assert!(accepted > 0 && accepted < 3000);
}

/// The paper's prestressed micropipette case (−30 pN/µm, compressive, five times µs) folds the
/// bilayer of the Nv = 500 mesh while the cell swells (the same cell holds at Nv = 2000, and at
/// −15 pN/µm on 500): an error naming the folded triangle and what to change.
#[test]
fn a_compressive_prestress_that_folds_a_coarse_mesh_says_what_to_change() {
    let coarse = builtin("micropipette").replace("nv = 3000", "nv = 500");
    assert!(coarse.contains("nv = 500"), "scenes/micropipette.toml changed its nv line");
    let prestressed = coarse.replace("cytoskeleton = \"stress-free\"", "prestress = -30.0\ncytoskeleton = \"prestressed\"");
    let e = Model::build(&parse(&prestressed).unwrap()).err().expect("the Nv = 500 cell folds").to_string();
    assert!(e.contains("swelling to V/V0") && e.contains("is inverted"), "{e}");
    assert!(e.contains("use a finer mesh (cell.nv = 2000 holds at -30 pN/µm)"), "{e}");
    let milder = prestressed.replace("prestress = -30.0", "prestress = -15.0").replace("swelling = 1.2", "swelling = 1.001").replace("swelling_stages = 4", "swelling_stages = 1");
    Model::build(&parse(&milder).unwrap()).unwrap();
}
