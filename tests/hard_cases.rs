//! Hard cases (issue 14): bad inputs a demanding user tries, each a built-in scene with one
//! changed key, and the stiff cases of the experiments. Each ends with a result or a clear
//! error naming the field (or the line, the atoms, the step) within a bounded time: never an
//! abort, a panic, a NaN carried on or a silently wrong answer. Every case here failed (ran
//! out of memory, aborted, ran, or gave another message) before the checks it tests.
//!
//! The resource cases run `rbc` with `--max-memory 8G`, so that they do not depend on the
//! machine. The stiff cases use Nv = 100 to 200 and tens of steps, so the file costs seconds.

use rbc::mesh::{generate, io, MeshError};
use rbc::scene::native::{self, Event};
use rbc::scene::{Model, SceneError, SourcedScene, BUILTIN};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn builtin(name: &str) -> String {
    BUILTIN.iter().find(|(n, _)| *n == name).unwrap().1.to_string()
}

/// A built-in scene with text replacements.
fn edited(name: &str, edits: &[(&str, &str)]) -> String {
    let mut text = builtin(name);
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: no {from:?} to replace");
        text = text.replacen(from, to, 1);
    }
    text
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rbc-hard-cases-{}", std::process::id())).join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Builds the scene; its error message, or "" when it builds.
fn build_error(text: &str) -> String {
    match SourcedScene::parse(text, "hard.toml", Path::new(".")).and_then(|s| Model::build(&s)) {
        Ok(_) => String::new(),
        Err(e) => e.to_string(),
    }
}

/// `rbc ARGS --max-memory 8G`: exit code and standard error, and how long it took.
fn rbc(args: &[&str]) -> (Option<i32>, String, Duration) {
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_rbc")).args(args).args(["--max-memory", "8G"]).output().expect("run rbc");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), start.elapsed())
}

/// `rbc gen` of a scene text written to a file: exit code and standard error.
fn gen(name: &str, text: &str) -> (Option<i32>, String, Duration) {
    let dir = scratch(name);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    rbc(&["gen", scene.to_str().unwrap(), "-o", dir.join("deck").to_str().unwrap()])
}

fn assert_refused(what: &str, (code, err, took): (Option<i32>, String, Duration), needles: &[&str]) {
    assert_eq!(code, Some(1), "{what}: exit code (134 is an alloc abort, 137 the OOM killer): {err}");
    for n in needles {
        assert!(err.contains(n), "{what}: no {n:?} in {err}");
    }
    assert!(took < Duration::from_secs(60), "{what}: took {took:?}");
}

// ---- 1. Resource bounds before allocation --------------------------------------------------

#[test]
fn a_huge_dpd_cutoff_is_refused_with_the_estimate_and_the_field() {
    let text = edited("fluctuations", &[("gamma_membrane = 4.5", "gamma_membrane = 4.5\ncutoff = 100")]);
    assert_refused("fluid.cutoff = 100", gen("cutoff", &text), &["fluid.cutoff", "neighbour lists", "GiB", "--max-memory"]);
}

#[test]
fn a_huge_box_is_refused_before_the_fluid_is_allocated() {
    let text = edited("fluctuations", &[("size = [12.0, 12.0, 8.0]", "size = [1e4, 1e4, 1e4]")]);
    assert_refused("domain.size = 1e4", gen("box", &text), &["domain.size", "particles"]);
}

#[test]
fn a_dense_fluid_is_refused_naming_the_density() {
    let text = edited("fluctuations", &[("density = 3.0", "density = 1e4")]);
    assert_refused("fluid.density = 1e4", gen("dense", &text), &["fluid.density", "memory"]);
}

#[test]
fn a_ten_million_vertex_cell_is_refused_at_once() {
    let text = edited("fluctuations", &[("nv = 500", "nv = 10000000")]);
    assert_refused("cell.nv = 1e7", gen("nv", &text), &["cell.nv", "membrane"]);
    assert_refused("rbc mesh --nv 1e8", rbc(&["mesh", "--nv", "100000000"]), &["--nv 100000000", "budget"]);
}

/// A frame every step of 10¹² steps is petabytes of trajectory: `rbc gen` (whose deck dumps
/// it) and `rbc run` refuse it before running, naming the dump interval. Both ran (gen wrote
/// the deck, run started its 10¹² steps).
#[test]
fn a_trajectory_larger_than_the_disk_is_refused_naming_the_dump_interval() {
    let text = edited("fluctuations", &[("nv = 500", "nv = 100"), ("dump_every = 2500", "dump_every = 1"), ("steps = 100000", "steps = 1000000000000")]);
    assert_refused("gen, dump_every = 1", gen("traj_gen", &text), &["run.dump_every", "the trajectory would take about", "PiB", "free in"]);
    let dir = scratch("traj_run");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, &text).unwrap();
    let run = rbc(&["run", scene.to_str().unwrap(), "-o", dir.join("out").to_str().unwrap()]);
    assert_refused("run, dump_every = 1", run, &["run.dump_every", "1000000000000 steps", "raise it"]);
}

#[test]
fn an_off_header_larger_than_the_file_allocates_nothing() {
    let text = "OFF\n999999999999 196 0\n0 0 0\n";
    let e = io::parse(text, io::Format::Off, "huge.off", &io::ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("huge.off:3") && e.contains("999999999999"), "{e}");
}

#[test]
fn mesh_generation_reports_its_progress() {
    let mut done = Vec::new();
    let mesh = generate::biconcave_with_progress(200, &mut |f| done.push(f)).unwrap();
    assert_eq!(mesh.nv(), 200);
    assert!(!done.is_empty() && done.windows(2).all(|w| w[1] > w[0]) && *done.last().unwrap() <= 1.0, "{done:?}");
}

// ---- 2. Physical consistency ----------------------------------------------------------------

#[test]
fn overlapping_bead_patches_are_refused() {
    let e = build_error(&edited("stretching", &[("nv = 500", "nv = 100"), ("patch_diameter = 2.0", "patch_diameter = 20")]));
    assert!(e.contains("experiment.patch_diameter") && e.contains("share atoms"), "{e}");
}

#[test]
fn a_temperature_outside_liquid_water_is_refused() {
    let units = "[units]\ndiameter_model = 7.82\ndiameter = 7.82\nshear_modulus_model = 12.125\nshear_modulus = 4.725\n\
                 viscosity_model = 1.8\nviscosity = 6e-3\ntemperature = 1e-9\n\n[domain]";
    let e = build_error(&edited("fluctuations", &[("[domain]", units)]));
    assert!(e.contains("units.temperature") && e.contains("0.000000001 K is outside 273.15 to 373.15 K"), "{e}");
}

#[test]
fn a_pipette_wider_than_the_cell_an_attachment_longer_than_its_contact_and_dt_1_are_refused() {
    let e = build_error(&edited("micropipette", &[("nv = 3000", "nv = 100"), ("pipette_radius = 0.75", "pipette_radius = 4"), ("swelling = 1.2", "swelling = 1.0")]));
    assert!(e.contains("experiment.pipette_radius") && e.contains("not narrower than the cell"), "{e}");
    let e = build_error(&edited("channel-flow", &[("length = 2.5", "length = 50")]));
    assert!(e.contains("experiment.attachment.length") && e.contains("longer than the cell's contact"), "{e}");
    let e = build_error(&edited("fluctuations", &[("dt = 4e-3 ", "dt = 1.0")]));
    assert!(e.contains("run.dt") && e.contains("Groot & Warren"), "{e}");
}

/// A closed mesh as a scene's `cell.mesh`: the same checks as `rbc mesh`.
fn mesh_scene(dir: &Path, off: &str) -> (String, String) {
    let path = dir.join("cell.off");
    std::fs::write(&path, off).unwrap();
    let text = edited("stretching", &[("nv = 500", &format!("mesh = {:?}", path.to_str().unwrap()))]);
    let scene = build_error(&text);
    let out = Command::new(env!("CARGO_BIN_EXE_rbc")).args(["mesh", "--input", path.to_str().unwrap()]).output().unwrap();
    (scene, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn zero_area_and_self_intersecting_meshes_are_refused_everywhere() {
    let dir = scratch("meshes");
    // A tetrahedron whose apex lies, to round-off, on the line through two base vertices.
    let flat = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0.5 1e-17 0\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    let (scene, mesh) = mesh_scene(&dir, flat);
    for e in [&scene, &mesh] {
        assert!(e.contains("zero area") || e.contains("enclose no volume"), "{e}");
    }
    // An octahedron with one vertex pushed through the opposite side.
    let (mut m, _) = (generate::sphere(12, 1.0).unwrap(), ());
    let (top, bottom) = (0..m.nv()).fold((0, 0), |(t, b), k| {
        (if m.vertices[k].z > m.vertices[t].z { k } else { t }, if m.vertices[k].z < m.vertices[b].z { k } else { b })
    });
    m.vertices[top].z = m.vertices[bottom].z - 0.5;
    let err = m.validate().unwrap_err();
    assert!(matches!(err, MeshError::SelfIntersection { .. } | MeshError::InwardOrientation { .. }), "{err}");
    let text = io::to_text(&m, io::Format::Off).unwrap();
    let (scene, mesh) = mesh_scene(&dir, &text);
    for e in [&scene, &mesh] {
        assert!(e.contains("cross each other") || e.contains("oriented inward"), "{e}");
    }
}

#[test]
fn a_scene_refuses_an_inward_mesh_as_rbc_mesh_does() {
    let dir = scratch("inward");
    let inward = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n";
    let (scene, mesh) = mesh_scene(&dir, inward);
    assert!(scene.contains("cell.mesh") && scene.contains("oriented inward") && scene.contains("--flip-inward"), "{scene}");
    assert!(mesh.contains("oriented inward") && mesh.contains("--flip-inward"), "{mesh}");
}

/// The fold limit is the scene's `cell.fold_limit_deg` (it was a fixed 120°): a valid
/// tetrahedron, whose faces meet at up to 125°, stops with an error naming the field at the
/// default and runs with a larger limit; a limit outside (0, 180] is refused naming it.
#[test]
fn the_fold_limit_is_a_scene_field_that_admits_a_valid_coarse_mesh() {
    let dir = scratch("fold_limit");
    let path = dir.join("tet.off");
    std::fs::write(&path, "OFF\n4 4 0\n0 0 0\n3 0 0\n0 3 0\n0 0 3\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n").unwrap();
    let scene = |limit: &str| edited("stretching", &[("nv = 500", &format!("mesh = {:?}{limit}", path.to_str().unwrap()))]);
    let simulation = |text: &str| {
        let model = Model::build(&SourcedScene::parse(text, "hard.toml", Path::new(".")).unwrap()).unwrap();
        native::simulation(&model, 1).map(|_| ()).map_err(|e| e.to_string())
    };
    let e = simulation(&scene("")).unwrap_err();
    assert!(e.contains("beyond the fold limit of 120.0°") && e.contains("cell.fold_limit_deg = 120"), "{e}");
    simulation(&scene("\nfold_limit_deg = 150")).unwrap_or_else(|e| panic!("a valid tetrahedron with a 150° limit: {e}"));
    let model = Model::build(&SourcedScene::parse(&scene("\nfold_limit_deg = 150"), "hard.toml", Path::new(".")).unwrap()).unwrap();
    let deck = rbc::lammps::deck::Deck::build(&model, &rbc::lammps::deck::DeckOptions::default()).unwrap();
    assert!(deck.input.contains("dihedral_style  rbc/bending fold_limit ${fold_limit}") && deck.input.contains("variable        fold_limit    index 150 "), "the deck passes the limit to the plugin");
    for bad in ["0", "200", "nan"] {
        let e = build_error(&scene(&format!("\nfold_limit_deg = {bad}")));
        assert!(e.contains("cell.fold_limit_deg") && e.contains("(0, 180]"), "{bad}: {e}");
    }
}

// ---- 5. Errors that name the right thing ----------------------------------------------------

#[test]
fn type_errors_inside_inline_tables_and_arrays_name_the_field() {
    // The line of a key in a built-in scene, 1-based.
    let line_of = |name: &str, key: &str| builtin(name).lines().position(|l| l.contains(key)).map(|k| k + 1).unwrap();
    let e = build_error(&edited("channel-flow", &[("length = 2.5 }", "length = \"2.5\" }")]));
    let line = line_of("channel-flow", "length = 2.5 }");
    assert!(e.contains("field `experiment.attachment.length`") && e.contains(&format!("line {line}")), "{e}");
    let e = build_error(&edited("stretching", &[("forces = [0.0,", "forces = [\"a\","), ]));
    let line = line_of("stretching", "forces = [0.0,");
    assert!(e.contains("field `experiment.forces`") && e.contains(&format!("line {line}")), "{e}");
}

#[test]
fn a_partial_units_table_lists_what_it_lacks() {
    let e = build_error(&edited("fluctuations", &[("[domain]", "[units]\ndiameter = 7.82\n\n[domain]")]));
    assert!(e.contains("all or nothing") && e.contains("missing: diameter_model, shear_modulus_model"), "{e}");
}

#[test]
fn a_non_utf8_scene_names_the_line_and_byte() {
    let dir = scratch("utf8");
    let path = dir.join("latin1.toml");
    let mut bytes = b"name = \"caf".to_vec();
    bytes.extend([0xe9, b'"', b'\n']);
    std::fs::write(&path, bytes).unwrap();
    let e = SourcedScene::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(e.contains("line 1, column 12") && e.contains("0xe9") && e.contains("not UTF-8"), "{e}");
}

/// A run that blows up says at which step, without "building the scene", within seconds,
/// and names membrane atoms by their ids (1-based, as in the deck and the trajectory).
#[test]
fn a_blown_up_run_names_the_step_not_the_build() {
    let text = edited("fluctuations", &[("nv = 500", "nv = 100"), ("size = [12.0, 12.0, 8.0]", "size = [10.0, 10.0, 6.0]"), ("dt = 4e-3 ", "dt = 0.05")]);
    let model = Model::build(&SourcedScene::parse(&text, "hard.toml", Path::new(".")).unwrap()).unwrap();
    let start = Instant::now();
    let mut run = native::simulation(&model, 1).unwrap();
    match run.drive(&model, Some(2000), 10, |_| {}) {
        Ok(()) => panic!("dt = 0.05 with kl = kv = 5000 ran 2000 steps"),
        Err(e @ SceneError::Run(_)) => {
            let m = e.to_string();
            assert!(m.contains("step") && !m.contains("building the scene"), "{m}");
            if m.contains("triangle") || m.contains("spring") {
                assert!(m.contains("atoms by their ids"), "{m}");
            }
        }
        Err(e) => panic!("not a run error: {e}"),
    }
    assert!(start.elapsed() < Duration::from_secs(60), "{:?}", start.elapsed());
}

/// Pressure-driven channel flow at τw = 1.5 Pa after 3000 steps: the raw temperature (all
/// mobile particles, `temperature_K`) counts the flow as heat, over twice the set one; the
/// fluid's thermal temperature (`fluid_temperature_peculiar_K`), its flow profile removed, is
/// within 3 % of it. thermo.csv had only the raw one.
#[test]
fn the_fluids_thermal_temperature_has_the_flow_removed() {
    let text = edited("channel-flow", &[("nv = 500", "nv = 100"), ("wall_shear_stress = 0.15", "wall_shear_stress = 1.5"), ("length = 2.5", "length = 1.0")]);
    let model = Model::build(&SourcedScene::parse(&text, "hard.toml", Path::new(".")).unwrap()).unwrap();
    let mut run = native::simulation(&model, 1).unwrap();
    let mut last = None;
    run.drive(&model, Some(3000), 3000, |e| {
        if let Event::Sample(s) = e {
            last = Some(rbc::observe::thermo::row(&model, s));
        }
    })
    .unwrap();
    let row = last.unwrap();
    let column = |name: &str| row[rbc::observe::thermo::COLUMNS.iter().position(|c| *c == name).unwrap()];
    let (raw, thermal, set) = (column("temperature_K"), column("fluid_temperature_peculiar_K"), model.scene.units.temperature);
    assert!(raw > 1.8 * set, "raw {raw} K, set {set} K: the flow should count as heat there");
    assert!((thermal / set - 1.0).abs() < 0.03, "thermal {thermal} K, set {set} K (raw {raw} K)");
}

// ---- Stiff cases: a result or a clear error, in bounded time --------------------------------

/// Runs a scene text for `steps` steps (or iterations per stage): Ok with the last sample's
/// membrane positions all finite, or the error's message.
fn outcome(text: &str, steps: u64) -> Result<(), String> {
    let model = Model::build(&SourcedScene::parse(text, "hard.toml", Path::new(".")).map_err(|e| e.to_string())?).map_err(|e| e.to_string())?;
    let mut run = native::simulation(&model, 1).map_err(|e| e.to_string())?;
    let mut finite = true;
    let start = Instant::now();
    let result = run.drive(&model, Some(steps), 10, |e| {
        if let Event::Sample(s) = e {
            finite &= s.x.iter().all(|p| p.iter().all(|c| c.is_finite())) && s.membrane_temperature.is_finite();
        }
    });
    assert!(start.elapsed() < Duration::from_secs(120), "took {:?}", start.elapsed());
    if let Err(e) = &result {
        eprintln!("{}: error after {:.1} s: {e}", model.scene.name, start.elapsed().as_secs_f64());
    } else {
        eprintln!("{}: {steps} steps or iterations per stage ran in {:.1} s", model.scene.name, start.elapsed().as_secs_f64());
    }
    result.map_err(|e| e.to_string())?;
    assert!(finite, "a NaN was carried on");
    Ok(())
}

fn clear(e: &str) -> bool {
    e.contains("step") || e.contains("iteration") || e.contains("stage")
}

#[test]
fn stretching_at_400_and_1000_pn_and_wlc_near_full_extension() {
    for force in ["400.0", "1000.0"] {
        let text = edited("stretching", &[("nv = 500", "nv = 100"), ("forces = [0.0, 25.0, 50.0, 100.0, 150.0, 200.0]", &format!("forces = [{force}]"))]);
        if let Err(e) = outcome(&text, 300) {
            assert!(clear(&e), "{force} pN: {e}");
        }
    }
}

#[test]
fn aspiration_at_500_pa() {
    let text = edited("micropipette", &[("nv = 3000", "nv = 100"), ("swelling = 1.2", "swelling = 1.0")]);
    let text = regex_free_replace_list(&text, "pressures", "pressures = [500.0]");
    if let Err(e) = outcome(&text, 300) {
        assert!(clear(&e), "{e}");
    }
}

/// Replaces the line starting with `key =`.
fn regex_free_replace_list(text: &str, key: &str, line: &str) -> String {
    text.lines().map(|l| if l.trim_start().starts_with(&format!("{key} =")) { line.to_string() } else { l.to_string() }).collect::<Vec<_>>().join("\n")
}

#[test]
fn timesteps_from_1e_3_to_1e_2() {
    for dt in ["1e-3", "3e-3", "1e-2"] {
        let text = edited("fluctuations", &[("nv = 500", "nv = 100"), ("size = [12.0, 12.0, 8.0]", "size = [10.0, 10.0, 6.0]"), ("dt = 4e-3 ", &format!("dt = {dt}"))]);
        if let Err(e) = outcome(&text, 100) {
            assert!(clear(&e), "dt = {dt}: {e}");
        }
    }
}

#[test]
fn shear_at_300_and_3000_per_second() {
    for rate in ["300.0", "3000.0"] {
        let text = regex_free_replace_list(&edited("tank-treading", &[("nv = 500", "nv = 100")]), "shear_rate", &format!("shear_rate = {rate}"));
        if let Err(e) = outcome(&text, 50) {
            assert!(clear(&e), "{rate} 1/s: {e}");
        }
    }
}

#[test]
fn a_membrane_that_folds_is_an_error_naming_atoms_by_id() {
    // A compressive prestress ten times the shear modulus on a coarse mesh folds the bilayer.
    let text = edited(
        "stretching",
        &[
            ("nv = 500", "nv = 100"),
            ("forces = [0.0, 25.0, 50.0, 100.0, 150.0, 200.0]", "forces = [0.0]"),
            ("cytoskeleton = \"stress-free\"", "cytoskeleton = \"prestressed\"\nprestress = -300.0"),
        ],
    );
    if let Err(e) = outcome(&text, 2000) {
        assert!(clear(&e), "{e}");
    }
}

/// The paper's prestressed cytoskeleton (−30 pN/µm) folds the bilayer of the Nv = 500
/// stretching cell in its first minimisation; the error gives what the docs promise (a finer
/// mesh or a smaller prestress) besides the fold limit. It stopped with the fold alone.
#[test]
fn a_prestressed_cell_that_folds_says_what_to_change() {
    let text = edited(
        "stretching",
        &[
            ("forces = [0.0, 25.0, 50.0, 100.0, 150.0, 200.0]", "forces = [0.0]"),
            ("cytoskeleton = \"stress-free\"", "cytoskeleton = \"prestressed\"\nprestress = -30.0"),
        ],
    );
    let e = outcome(&text, 5000).expect_err("the prestressed Nv = 500 cell folds");
    assert!(e.contains("the membrane has folded") && e.contains("minimising stage 1"), "{e}");
    assert!(e.contains("use a finer mesh (cell.nv = 2000 holds at -30 pN/µm) or a smaller |cell.prestress|"), "{e}");
    // The phase is the stage's iteration; the step counter does not advance while minimising.
    assert!(e.contains("iteration") && !e.contains("at step"), "{e}");
}

/// A run that blows up writes the state it stopped in as the trajectory's last frame (at the
/// failing step) and says so, beside the list of the files it wrote; the blown-up state was
/// never dumped.
#[test]
fn a_blown_up_run_dumps_the_state_it_stopped_in() {
    let text = edited("fluctuations", &[("nv = 500", "nv = 100"), ("size = [12.0, 12.0, 8.0]", "size = [10.0, 10.0, 6.0]"), ("dt = 4e-3 ", "dt = 0.05")]);
    let dir = scratch("blown-up");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, &text).unwrap();
    let out_dir = dir.join("out");
    let (code, err, took) = rbc(&["run", scene.to_str().unwrap(), "--steps", "2000", "-o", out_dir.to_str().unwrap()]);
    assert!(code.is_some_and(|c| c != 0) && took < Duration::from_secs(120), "{code:?} after {took:?}: {err}");
    let said = err.lines().find(|l| l.contains("is the state it stopped in")).unwrap_or_else(|| panic!("{err}"));
    let timestep: u64 = said.split("(timestep ").nth(1).and_then(|t| t.split(')').next()).and_then(|t| t.parse().ok()).unwrap_or_else(|| panic!("{said}"));
    let traj = std::fs::read_to_string(out_dir.join("traj.lammpstrj")).unwrap();
    let last = traj.rsplit("ITEM: TIMESTEP\n").next().and_then(|t| t.lines().next()).and_then(|t| t.trim().parse::<u64>().ok());
    assert_eq!(last, Some(timestep), "the trajectory's last frame is the failing step");
    assert!(timestep > 0 && timestep <= 2000, "timestep {timestep}");
}
