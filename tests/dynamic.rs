//! The dynamic scenes' setup and observers (docs/regime.md, docs/scenes.md): the channel-flow
//! attachment, the tank-treading observer against a rigid rotation of known rate, the
//! coarse-graining of the coupling constants, and the last step of a run always sampled.

use rbc::engine::membrane::MembraneReport;
use rbc::engine::Thermo;
use rbc::model::cell::Role;
use rbc::model::units::Quantity;
use rbc::observe::Observer;
use rbc::scene::native::{self, Event, Snapshot};
use rbc::scene::{Model, SourcedScene, BUILTIN};
use rbc::Vec3;
use std::path::Path;
use std::process::Command;

fn builtin(name: &str) -> String {
    BUILTIN.iter().find(|(n, _)| *n == name).unwrap().1.to_string()
}

fn build(text: &str) -> Result<Model, String> {
    SourcedScene::parse(text, "test.toml", Path::new(".")).and_then(|s| Model::build(&s)).map_err(|e| e.to_string())
}

fn edited(name: &str, from: &str, to: &str) -> String {
    let text = builtin(name);
    assert!(text.contains(from), "{name}: no {from:?}");
    text.replace(from, to)
}

/// experiments.md §4: the substrate binds the bilayer; the cytoskeleton above a held vertex is
/// free to be pulled away from it.
#[test]
fn channel_flow_attachment_holds_bilayer_vertices_only() {
    let line = build(&builtin("channel-flow")).unwrap();
    let nv = line.shape.nv();
    assert_eq!(line.fixed.len(), 2, "a line attachment holds its two end points");
    for &k in &line.fixed {
        assert_eq!(line.membrane.role[k as usize], Role::Bilayer, "held membrane id {k} is not a bilayer vertex");
        assert!(line.initial.frozen[k as usize]);
        assert!(!line.initial.frozen[k as usize + nv], "the cytoskeleton partner of held vertex {k} is held too");
    }
    let ends = line.membrane.positions[line.fixed[1] as usize] - line.membrane.positions[line.fixed[0] as usize];
    assert!((ends.norm() / line.per_um() - 2.5).abs() < 0.6, "the ends are {} µm apart, the line 2.5 µm", ends.norm() / line.per_um());

    // The paper's 0.15 µm disc is below the vertex spacing at Nv = 500: refused, naming the
    // resolution it needs, instead of holding one vertex.
    let tiny = edited("channel-flow", r#"attachment = { kind = "line", length = 2.5 }"#, r#"attachment = { kind = "disc", diameter = 0.15 }"#);
    let e = build(&tiny).unwrap_err();
    assert!(e.contains("experiment.attachment") && e.contains("raise cell.nv") && e.contains("0.15 µm"), "{e}");
    // A disc that the mesh resolves holds several bilayer vertices, all within it.
    let disc = build(&edited("channel-flow", r#"attachment = { kind = "line", length = 2.5 }"#, r#"attachment = { kind = "disc", diameter = 2.0 }"#)).unwrap();
    assert!(disc.fixed.len() >= 3, "{:?}", disc.fixed);
    assert!(disc.fixed.iter().all(|&k| disc.membrane.role[k as usize] == Role::Bilayer));
    let x = &disc.membrane.positions;
    for &a in &disc.fixed {
        for &b in &disc.fixed {
            assert!((x[a as usize] - x[b as usize]).norm() <= 2.0 * disc.per_um() + 1e-9, "held vertices {a} and {b} are farther apart than the disc");
        }
    }
}

/// A snapshot of the membrane at `x` and model time `time`.
fn snapshot(step: u64, time: f64, x: Vec<Vec3>) -> Snapshot {
    let thermo = Thermo {
        step,
        time,
        temperature: 0.0,
        kinetic_energy: 0.0,
        potential_energy: 0.0,
        pressure: 0.0,
        pressure_tensor: [0.0; 6],
        momentum: Vec3::zeros(),
    };
    Snapshot { thermo, membrane_temperature: 0.0, fluid_temperature: f64::NAN, membrane: MembraneReport::default(), bounce: None, x, stage: None }
}

/// The number after `key` in the summary lines.
fn number_after(lines: &[String], key: &str) -> f64 {
    let line = lines.iter().find(|l| l.contains(key)).unwrap_or_else(|| panic!("no {key:?} in {lines:?}"));
    let rest = &line[line.find(key).unwrap() + key.len()..];
    rest.split_whitespace().next().unwrap().parse().unwrap_or_else(|e| panic!("{line}: {e}"))
}

/// The tank-treading observer fed a rigid rotation of the start shape at a known frequency (in
/// the shear's sense, +x toward −z, about a drifting centre) reports that frequency.
#[test]
fn tank_treading_observer_measures_a_rigid_rotation_at_its_rate() {
    let model = build(&builtin("tank-treading")).unwrap();
    let mut observer = Observer::new(&model).unwrap();
    let f_hz = 2.5;
    let tau = model.units.scale(Quantity::Time);
    let omega = std::f64::consts::TAU * f_hz * tau; // rad per model time unit
    let x0 = &model.membrane.positions;
    let c0 = x0.iter().sum::<Vec3>() / x0.len() as f64;
    let (periods, per_period) = (3.5, 40);
    let samples = (periods * per_period as f64) as u64;
    let dt = 1.0 / (f_hz * tau) / per_period as f64;
    for k in 0..=samples {
        let t = k as f64 * dt;
        let (s, c) = (-omega * t).sin_cos();
        let centre = c0 + Vec3::new(0.01 * t, 0.0, 0.002 * t);
        // Rotation by −ωt in the x–z plane (from +x toward +z, as the observer measures).
        let x: Vec<Vec3> = x0.iter().map(|p| {
            let d = p - c0;
            centre + Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
        }).collect();
        observer.record(&model, &snapshot(k * 10, t, x));
    }
    let summary = observer.summary(&model);
    let f = number_after(&summary, "frequency f = ");
    let turns = summary.iter().find(|l| l.contains("turns fitted")).unwrap();
    println!("{summary:#?}");
    assert!((f - f_hz).abs() < 1e-6 * f_hz, "measured f = {f} Hz for a rotation at {f_hz} Hz");
    // After the 20 % burn-in, 80 % of 3.5 periods are fitted.
    assert!(turns.contains("2.80 turns"), "{turns}");
}

/// Table S1's kbs, cbs = fbs and σbs are per connection, the same physical value at every Nv
/// (the paper's choice; `CouplingScaling::PerConnection`): at Nv = 500 one connection stands
/// for 23,867/500 ≈ 48 junctional complexes, so the areal friction is 1/48 of the full
/// resolution's. Hand conversion: one model friction unit is µ' τ' (N·s/m).
#[test]
fn coupling_constants_are_per_connection_at_any_resolution() {
    for nv in [500, 2000] {
        let m = build(&edited("tank-treading", "nv = 500", &format!("nv = {nv}"))).unwrap();
        let c = m.params.two().unwrap().coupling;
        let mu_unit = 4.725e-6 / 12.125; // N/m
        let tau = 1e-6 * (6e-3 / 1.8) / mu_unit; // S27, s
        let friction_unit = mu_unit * tau;
        assert_eq!(c.factor, 1.0, "Nv = {nv}");
        assert!((c.fbs - 0.194e-6 / friction_unit).abs() < 1e-9 * c.fbs, "Nv = {nv}: fbs = {}", c.fbs);
        assert!((c.cbs - c.fbs).abs() < 1e-12 * c.fbs, "cbs = fbs (Table S1)");
        assert!((c.kbs - 46e-6 / mu_unit).abs() < 1e-9 * c.kbs, "Nv = {nv}: kbs = {}", c.kbs);
    }
}

/// The last step of a dynamic run is sampled even when it is no multiple of the sample
/// interval, in the driver and in `rbc run`'s files.
#[test]
fn the_last_step_is_always_sampled() {
    let model = build(&builtin("fluctuations")).unwrap();
    let mut steps = Vec::new();
    native::simulation(&model, 1)
        .unwrap()
        .drive(&model, Some(30), 20, |e| {
            if let Event::Sample(s) = e {
                steps.push(s.thermo.step)
            }
        })
        .unwrap();
    assert_eq!(steps, [0, 20, 30]);

    let dir = std::env::temp_dir().join(format!("rbc-last-step-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_rbc"))
        .args(["run", "fluctuations", "--steps", "250", "-o"])
        .arg(&dir)
        .output()
        .expect("run rbc");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let last_row_step = |file: &str| -> f64 {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        text.lines().last().unwrap().split(',').next().unwrap().parse().unwrap()
    };
    // thermo every 200: samples at 0, 200 and the last step 250.
    assert_eq!(last_row_step("observables.csv"), 250.0);
    assert_eq!(last_row_step("thermo.csv"), 250.0);
    let traj = std::fs::read_to_string(dir.join("traj.lammpstrj")).unwrap();
    let timesteps: Vec<u64> = traj
        .lines()
        .zip(traj.lines().skip(1))
        .filter(|(a, _)| *a == "ITEM: TIMESTEP")
        .map(|(_, b)| b.trim().parse().unwrap())
        .collect();
    assert_eq!(timesteps, [0, 250], "frames (dump every 2000)");
    std::fs::remove_dir_all(&dir).ok();
}

/// The relaxation stage (`run.equilibrate`) runs unobserved in both engines' protocol: the
/// first sample is at its end, the observables start there, the deck runs it first.
#[test]
fn the_relaxation_stage_runs_before_the_first_sample() {
    let text = edited("fluctuations", "dump_every = 2500", "dump_every = 20\nequilibrate = 40").replace("thermo_every = 25", "thermo_every = 20");
    let model = build(&text).unwrap();
    let mut observer = Observer::new(&model).unwrap();
    let mut steps = Vec::new();
    native::simulation(&model, 1)
        .unwrap()
        .drive(&model, Some(40), 20, |e| {
            if let Event::Sample(s) = e {
                steps.push(s.thermo.step);
                observer.record(&model, s);
            }
        })
        .unwrap();
    assert_eq!(steps, [40, 60, 80]);
    assert_eq!(observer.table().rows[0][2], 0.0, "the top height is measured from the first sample's");
    let deck = rbc::lammps::deck::Deck::build(&model, &Default::default()).unwrap();
    let relax = deck.input.find("run             ${equilibrate}").expect("the deck relaxes");
    assert!(relax < deck.input.find("run             ${steps}").unwrap());
    let e = build(&edited("fluctuations", "dump_every = 2500", "dump_every = 2500\nequilibrate = 310")).unwrap_err();
    assert!(e.contains("run.equilibrate") && e.contains("multiple of thermo_every (25)"), "{e}");
}

/// After the relaxation stage the mean top height of the fluctuations scene does not drift.
/// Without it the height sinks by about 20 nm over the first 0.05 s (docs/fluctuations.md).
/// 10 τ' of relaxation and 15 τ' sampled: 2,500 + 3,750 steps of the scene's Δt = 4e-3, about
/// 20 s (it was 35 min at the old Δt = 2.5e-4, docs/timestep.md).
#[test]
fn the_mean_top_height_does_not_drift_after_the_relaxation_stage() {
    let text = edited("fluctuations", "dump_every = 2500", "dump_every = 2500\nequilibrate = 2500");
    let model = build(&text).unwrap();
    let mut observer = Observer::new(&model).unwrap();
    native::simulation(&model, 1)
        .unwrap()
        .drive(&model, Some(3750), 25, |e| {
            if let Event::Sample(s) = e {
                observer.record(&model, s);
            }
        })
        .unwrap();
    let h = observer.table().column("top_height_nm").unwrap();
    // Five blocks of 0.026 s: the first and last block means differ by no more than three
    // standard errors of a block mean (from the spread of the five) and by under 5 nm, a
    // quarter of the unrelaxed drift.
    let blocks: Vec<f64> = h.chunks(h.len() / 5).take(5).map(|b| b.iter().sum::<f64>() / b.len() as f64).collect();
    let (_, error) = rbc::engine::flow::mean_and_error(&blocks);
    let spread = error * (blocks.len() as f64).sqrt();
    let drift = blocks[4] - blocks[0];
    println!("block means {blocks:?} nm, drift {drift} nm, block spread {spread} nm");
    assert!(drift.abs() < 3.0 * spread * 2f64.sqrt() && drift.abs() < 5.0, "drift {drift} nm over blocks {blocks:?}");
}
