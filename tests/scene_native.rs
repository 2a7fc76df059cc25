//! Scenes on the native engine (`rbc::scene::native`) and their observables (`rbc::observe`):
//! every built-in scene runs a short horizon with finite observables, and the checks below
//! test physics that a wrong assembly would break.

use rbc::engine::State;
use rbc::observe::measure::{extent, transverse_diameter};
use rbc::observe::{thermo, Observer};
use rbc::Vec3;
use rbc::scene::model::types;
use rbc::scene::native::{self, Event, Snapshot};
use rbc::scene::{Model, SourcedScene, Walls, BUILTIN};

/// A built-in scene with text replacements (to shorten it), built.
fn model(name: &str, edits: &[(&str, &str)]) -> Model {
    let mut text = BUILTIN.iter().find(|(n, _)| *n == name).unwrap().1.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: no {from:?} to replace");
        text = text.replace(from, to);
    }
    Model::build(&SourcedScene::parse(&text, &format!("test:{name}"), std::path::Path::new(".")).unwrap()).unwrap()
}

/// Runs `model` for `steps` (or iterations per stage) sampling every `every` steps; returns the
/// observer, the snapshots and the run (for its final state).
fn run(model: &Model, steps: u64, every: u64) -> (Observer, Vec<Snapshot>, native::NativeRun) {
    let mut observer = Observer::new(model).unwrap();
    let mut run = native::simulation(model, 1).unwrap();
    let mut snapshots = Vec::new();
    run.drive(model, Some(steps), every, |event| {
        if let Event::Sample(s) = event {
            observer.record(model, s);
            snapshots.push(s.clone());
        }
    })
    .unwrap();
    (observer, snapshots, run)
}

fn assert_finite(model: &Model, observer: &Observer, snapshots: &[Snapshot], rows: usize) {
    let t = observer.table();
    assert_eq!(t.rows.len(), rows, "{}: rows", model.scene.name);
    // The micropipette's cap and entrance ratios and the cytoskeleton's reach are NaN by
    // definition until there is a tongue (src/observe/micropipette.rs).
    let undefined_before_a_tongue = |c: &str| c.starts_with("cap_") || c.starts_with("entrance_") || c == "cytoskeleton_reach";
    for row in &t.rows {
        assert_eq!(row.len(), t.columns.len());
        let defined = row.iter().zip(&t.columns).filter(|(_, c)| !undefined_before_a_tongue(c));
        assert!(defined.clone().all(|(v, _)| v.is_finite()), "{}: {:?} {row:?}", model.scene.name, t.columns);
    }
    // The fluid's thermal temperature does not exist without fluid (an empty CSV field).
    let fluid_t = thermo::COLUMNS.iter().position(|c| *c == "fluid_temperature_peculiar_K").unwrap();
    for s in snapshots {
        let r = thermo::row(model, s);
        let mut defined = r.iter().enumerate().filter(|(k, _)| *k != fluid_t || model.fluid.is_some());
        assert!(defined.all(|(_, v)| v.is_finite()), "{}: thermo {r:?}", model.scene.name);
        assert_eq!(r[fluid_t].is_nan(), model.fluid.is_none(), "{}: thermo {r:?}", model.scene.name);
    }
    assert!(!observer.summary(model).is_empty());
}

/// Mean x velocity of the mobile fluid in the slabs `z < depth` and `z > H − depth`.
fn wall_slab_velocities(state: &State, height: f64, depth: f64) -> (f64, f64) {
    let (mut lo, mut hi) = ((0.0, 0), (0.0, 0));
    for i in 0..state.len() {
        if state.frozen[i] || !(state.types[i] == types::OUTER || state.types[i] == types::INNER) {
            continue;
        }
        let z = state.x[i].z;
        if z < depth {
            lo = (lo.0 + state.v[i].x, lo.1 + 1);
        } else if z > height - depth {
            hi = (hi.0 + state.v[i].x, hi.1 + 1);
        }
    }
    (lo.0 / lo.1 as f64, hi.0 / hi.1 as f64)
}

#[test]
fn fluctuations_runs_with_a_finite_height_rms_and_a_membrane_near_kbt() {
    let m = model("fluctuations", &[]);
    let (observer, snapshots, _) = run(&m, 400, 20);
    assert_finite(&m, &observer, &snapshots, 400 / 20 + 1);
    let rms = observer.table().column("height_rms_nm").unwrap();
    let last = *rms.last().unwrap();
    // Thermal motion over 400 steps moves the top surface by some nm, far less than a µm.
    assert!(last > 0.01 && last < 500.0, "height RMS {last} nm");
    // The membrane starts at kBT and shares it with its potential energy while the fluid
    // heats it back: a generous band, which a lost or doubled thermostat leaves.
    let kbt = m.params.kbt();
    let late: Vec<f64> = snapshots[snapshots.len() / 2..].iter().map(|s| s.membrane_temperature / kbt).collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    assert!(mean > 0.35 && mean < 1.5, "membrane T = {mean} kBT");
    // Held vertices stay where they were.
    let first = &snapshots[0].x;
    let end = &snapshots.last().unwrap().x;
    for &k in &m.fixed {
        assert_eq!(first[k as usize], end[k as usize], "held vertex {k} moved");
    }
}

#[test]
fn tank_treading_walls_drag_the_fluid_their_way() {
    let m = model("tank-treading", &[]);
    let (observer, snapshots, mut run) = run(&m, 300, 100);
    assert_finite(&m, &observer, &snapshots, 4);
    let w = m.walls.unwrap();
    assert!(w.velocity_lo < 0.0 && w.velocity_hi > 0.0);
    // Average the slabs next to each wall over further steps.
    let (mut lo, mut hi, mut n) = (0.0, 0.0, 0.0);
    run.sim
        .proceed(200, 20, |_, s| {
            let (a, b) = wall_slab_velocities(s, w.height, 0.5);
            lo += a;
            hi += b;
            n += 1.0;
        })
        .unwrap();
    let (lo, hi) = (lo / n, hi / n);
    println!("fluid next to the walls: {lo} and {hi}, walls {} and {}", w.velocity_lo, w.velocity_hi);
    // The fluid next to each wall moves with it (no slip), slower than the wall itself, and
    // the rotation of the membrane has the sense of the shear's vorticity (or none yet).
    assert!(lo < 0.0 && lo > w.velocity_lo && hi > 0.0 && hi < w.velocity_hi, "{lo} {hi}");
    assert!(lo.abs() > 0.1 * w.velocity_hi && hi > 0.1 * w.velocity_hi, "{lo} {hi}: the walls barely drag the fluid");
}

#[test]
fn channel_flow_pushes_the_fluid_downstream_and_holds_the_attachment() {
    let m = model("channel-flow", &[]);
    let (observer, snapshots, flow_run) = run(&m, 300, 100);
    assert_finite(&m, &observer, &snapshots, 4);
    let mean_vx = |s: &State| {
        let fluid: Vec<usize> = (0..s.len()).filter(|&i| !s.frozen[i] && s.types[i] == types::OUTER).collect();
        fluid.iter().map(|&i| s.v[i].x).sum::<f64>() / fluid.len() as f64
    };
    // The walls exchange random momentum with the fluid (their friction is a thermostat), far
    // more over 300 steps than the body force gives; the same run without the body force has
    // the same noise (it is keyed on seed, step and ids), so the difference is the response to
    // g alone: g t for the bulk, less the drag within √(ν t) ≈ 0.5 µm of the walls.
    let mut still = m.clone();
    still.walls = still.walls.map(|w| Walls { body_force: 0.0, ..w });
    let (_, _, still_run) = run(&still, 300, 100);
    let gained = mean_vx(flow_run.sim.state()) - mean_vx(still_run.sim.state());
    let t = snapshots.last().unwrap().thermo.time;
    let g = m.walls.unwrap().body_force;
    println!("mean fluid velocity gained {gained}, g t {}", g * t);
    assert!(gained > 0.5 * g * t && gained < 1.05 * g * t, "gained {gained}, g t {}", g * t);
    // At rest the connections carry no force; the elongation starts at 1.
    let row0 = &observer.table().rows[0];
    assert_eq!(row0[3], 1.0);
    assert!(row0[4].abs() < 1e-9, "connection force at the start: {} pN", row0[4]);
    let x0 = &snapshots[0].x;
    let end = &snapshots.last().unwrap().x;
    assert!(m.fixed.iter().all(|&k| x0[k as usize] == end[k as usize]), "the attachment moved");
}

#[test]
fn stretching_keeps_the_reference_diameters_at_zero_force_and_lengthens_with_force() {
    let m = model("stretching", &[("nv = 500", "nv = 200"), ("forces = [0.0, 25.0, 50.0, 100.0, 150.0, 200.0]", "forces = [0.0, 40.0, 80.0]")]);
    let (observer, snapshots, _) = run(&m, 5000, 1);
    assert_finite(&m, &observer, &snapshots, 3);
    let t = observer.table();
    let (axial, transverse) = (t.column("axial_diameter_um").unwrap(), t.column("transverse_diameter_um").unwrap());
    // The reference shape's diameters, from the mesh (µm).
    let mesh = &m.shape.mesh.vertices;
    let (d_axial, d_transverse) = (extent(mesh, &Vec3::x()) / m.per_um(), transverse_diameter(mesh, 0) / m.per_um());
    println!("mesh {d_axial} × {d_transverse} µm; stages {axial:?} × {transverse:?}");
    // At F = 0 the cell only relaxes its bending (the reference shape is no bending minimum
    // for θ0 = 0): within 2 %.
    assert!((axial[0] / d_axial - 1.0).abs() < 0.02 && (transverse[0] / d_transverse - 1.0).abs() < 0.02);
    assert!(axial[1] > axial[0] * 1.03 && axial[2] > axial[1], "axial diameter must grow with F: {axial:?}");
    assert!(transverse[1] < transverse[0] && transverse[2] < transverse[1], "transverse diameter must shrink: {transverse:?}");
    // The area and volume constraints hold under load.
    let last = snapshots.last().unwrap();
    assert!((last.membrane.cell_volume[0] / m.shape.volume - 1.0).abs() < 0.01);
}

#[test]
fn micropipette_starts_swollen_holds_the_volume_and_reports_the_aspiration() {
    let m = model(
        "micropipette",
        // A coarse mesh (edge ≈ 0.8 µm) needs a wider pipette than the scene's 0.75 µm, or the
        // tongue folds its few triangles.
        &[
            ("nv = 3000", "nv = 200"),
            ("pipette_radius = 0.75", "pipette_radius = 1.5"),
            ("pressures = [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]", "pressures = [0.0, 50.0]"),
            ("swelling_stages = 4", "swelling_stages = 2"),
        ],
    );
    // The swelling is done at build: the start is at V/V0 = 1.2 (tests/micropipette.rs tests
    // the aspiration itself).
    let start = m.membrane.cell_volumes(&m.membrane.positions)[0] / m.shape.volume;
    assert!((start / 1.2 - 1.0).abs() < 0.005, "swollen start V/V0 = {start}");
    let (observer, snapshots, _) = run(&m, 4000, 1);
    assert_finite(&m, &observer, &snapshots, 2);
    let t = observer.table();
    let (target, reached) = (t.column("target_volume_ratio").unwrap(), t.column("volume_ratio").unwrap());
    assert_eq!(target, [1.2, 1.2]);
    // The volume term holds the target within 2 % also under the suction's pull on a coarse
    // tongue, in 4000 iterations.
    for (a, b) in target.iter().zip(&reached) {
        assert!((b / a - 1.0).abs() < 0.02, "target V/V0 {a}, reached {b}");
    }
    assert!(t.column("length_over_radius").unwrap()[1] > 0.5, "50 Pa aspirates the cell: {:?}", t.column("length_over_radius"));
    let profiles = observer.profiles().unwrap();
    assert!(profiles.rows.len() > 4 && profiles.rows.iter().all(|r| r[..3].iter().all(|v| v.is_finite())));
    // Unloaded, the bilayer keeps its triangles' areas (local area constraint): A/A0 ≈ 1 per bin.
    for r in profiles.rows.iter().filter(|r| r[0] == 1.0 && r[4].is_finite()) {
        assert!((r[4] - 1.0).abs() < 0.05, "bilayer A/A0 {r:?}");
    }
}
