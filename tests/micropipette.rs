//! The micropipette scene aspirates the whole membrane (experiments.md §1, docs/micropipette.md):
//! built, the cell is already swollen to the scene's V/V0 and the pipette's rounded mouth seals on
//! its rim without touching it; under suction the aspiration length grows with ΔP, the bilayer
//! keeps its local area along the aspirated tongue, and the cytoskeleton enters the pipette with
//! the bilayer (at each loaded stage its farthest vertex reaches at least 70 % of L), dilated at
//! the cap against the entrance.
//!
//! CI runs a reduced scene (Nv = 1000, a wider pipette so that the mesh still resolves it with
//! six edges across its diameter); the built-in default is behind `#[ignore]`:
//! `cargo test --profile test --features lammps --test micropipette -- --ignored`.

use rbc::kernels::pipette::Pipette;
use rbc::observe::micropipette::{self, Aspiration};
use rbc::observe::Observer;
use rbc::scene::model::FIRST_ID;
use rbc::scene::native::{self, Event};
use rbc::scene::{Load, Model, SourcedScene, BUILTIN};
use rbc::Vec3;

/// The built-in micropipette scene with the lines starting with each key replaced, built.
fn scene_with(replacements: &[(&str, &str)]) -> Model {
    let text = BUILTIN.iter().find(|(n, _)| *n == "micropipette").unwrap().1;
    let mut out = String::new();
    for line in text.lines() {
        match replacements.iter().find(|(key, _)| line.split('=').next().unwrap().trim() == *key) {
            Some((_, new)) => out.push_str(new),
            None => out.push_str(line),
        }
        out.push('\n');
    }
    for (key, new) in replacements {
        assert!(out.contains(new), "scenes/micropipette.toml has no `{key} = ` line");
    }
    Model::build(&SourcedScene::parse(&out, "test:micropipette", std::path::Path::new(".")).unwrap()).unwrap()
}

/// The reduced scene of CI: 1000 vertices and Rp = 1.2 µm (a mean edge of about 0.4 µm, six
/// across 2Rp), three pressures.
fn reduced() -> Model {
    scene_with(&[("nv", "nv = 1000"), ("pipette_radius", "pipette_radius = 1.2"), ("pressures", "pressures = [0.0, 10.0, 20.0]")])
}

/// Runs every stage of `m`, one thread, the scene's own iteration limit.
fn aspirate(m: &Model) -> Observer {
    let mut observer = Observer::new(m).unwrap();
    let mut run = native::simulation(m, 1).unwrap();
    run.drive(m, None, 1, |e| {
        if let Event::Sample(s) = e {
            observer.record(m, s);
        }
    })
    .unwrap();
    observer
}

/// Mean bilayer edges across the pipette's diameter at the start.
fn edges_across(m: &Model) -> f64 {
    let Load::Pipette { radius, .. } = m.load else { panic!("no pipette: {:?}", m.load) };
    2.0 * radius / micropipette::mean_edge(&m.membrane.positions, &m.membrane.bilayer)
}

/// The whole-membrane checks on each loaded stage: the cytoskeleton reaches 70 % of L, the
/// bilayer is uniform within ±10 % at the cap and the entrance, and the cytoskeleton is more
/// dilated at the cap than at the entrance.
fn assert_whole_membrane_aspirated(stages: &[Aspiration], pressures: &[f64]) {
    for (a, p) in stages.iter().zip(pressures).filter(|(_, &p)| p > 0.0) {
        println!("ΔP = {p} Pa: {a:?}");
        assert!(a.cytoskeleton_reach >= 0.7, "ΔP = {p} Pa: the cytoskeleton reaches {:.3} µm of L = {:.3} µm", a.cytoskeleton_length, a.length);
        for (region, r) in [("cap", a.cap), ("entrance", a.entrance)] {
            assert!((r.bilayer - 1.0).abs() < 0.1, "ΔP = {p} Pa: bilayer A/A0 at the {region} {}", r.bilayer);
        }
        assert!(a.cap.cytoskeleton > a.entrance.cytoskeleton, "ΔP = {p} Pa: cytoskeleton A/A0 at the cap {} not above the entrance's {}", a.cap.cytoskeleton, a.entrance.cytoskeleton);
    }
}

#[test]
fn the_swollen_cell_is_aspirated_whole_further_with_more_suction() {
    let m = reduced();
    assert!(edges_across(&m) >= 6.0, "{} mean edges across 2Rp", edges_across(&m));
    let nv = m.shape.nv();
    let x = &m.membrane.positions[..nv];
    let Load::Pipette { mouth, axis, radius, rim, contact_range, .. } = m.load.clone() else { panic!("no pipette: {:?}", m.load) };

    // The start is swollen: V/V0 = swelling within 1 %, and the model's initial state is it.
    let v = m.membrane.cell_volumes(&m.membrane.positions)[0] / m.shape.volume;
    assert!((v / 1.2 - 1.0).abs() < 0.01, "swollen start V/V0 = {v}");
    let by_id: Vec<Vec3> = {
        let s = &m.initial;
        let n = m.nmembrane();
        let mut x = vec![Vec3::zeros(); n];
        let membrane_id = |i: usize| (s.ids[i] - FIRST_ID) as usize;
        (0..s.len()).filter(|&i| membrane_id(i) < n).for_each(|i| x[membrane_id(i)] = s.x[i]);
        x
    };
    assert_eq!(by_id, m.membrane.positions);

    // The seal: no vertex inside the glass, the closest exactly at the contact range (the mouth
    // touches the membrane without force), and bilayer inside the opening's cylinder in front
    // of the mouth (the cap the suction acts on).
    let p = Pipette::new(mouth, axis, radius, rim).unwrap();
    let closest = x.iter().map(|q| p.place(q).unwrap().distance).fold(f64::INFINITY, f64::min);
    assert!((closest - contact_range).abs() < 1e-9 * radius, "closest vertex {closest} from the glass, contact range {contact_range}");
    let cap = x.iter().filter(|q| p.radial(q) < radius && p.axial(q) > -radius).count();
    assert!(cap >= 3, "{cap} bilayer vertices face the opening");

    let observer = aspirate(&m);
    let t = observer.table();
    let (pressure, length, volume) = (t.column("pressure_Pa").unwrap(), t.column("length_over_radius").unwrap(), t.column("volume_ratio").unwrap());
    println!("ΔP (Pa) {pressure:?}\nL/Rp {length:?}\nV/V0 {volume:?}");
    assert_eq!(pressure, [0.0, 10.0, 20.0]);
    assert!(length.windows(2).all(|w| w[1] > w[0]), "L must grow with ΔP: {length:?}");
    assert!(length[0] < 0.0, "unloaded, the cell stays outside the mouth plane: L/Rp = {}", length[0]);
    assert!(*length.last().unwrap() > 1.0, "at 20 Pa the tongue must exceed Rp: L/Rp = {length:?}");
    assert!(volume.iter().all(|v| (v / 1.2 - 1.0).abs() < 0.01), "V/V0 per stage {volume:?}");

    // Along the aspirated part (bins past the mouth plane) the bilayer's area ratio stays
    // within ±10 % (experiments.md: the bilayer is nearly incompressible).
    let profiles = observer.profiles().unwrap();
    let inside: Vec<&Vec<f64>> = profiles.rows.iter().filter(|r| r[2] > 0.0 && r[4].is_finite()).collect();
    assert!(inside.len() >= 3, "too few aspirated bins: {inside:?}");
    for r in inside {
        assert!((r[4] - 1.0).abs() < 0.1, "bilayer A/A0 at ΔP = {} Pa, s = {} µm: {}", r[1], r[2], r[4]);
    }
    assert_whole_membrane_aspirated(observer.aspirations().unwrap(), &pressure);
}

/// The built-in scene at its default resolution: at least six mean edges across 2Rp, and at
/// every loaded stage the whole membrane aspirated; the cytoskeleton's cap-to-entrance
/// gradient steepens with L/Rp.
#[test]
#[ignore = "the default resolution: minutes on 2 cores (docs/micropipette.md)"]
fn at_the_default_resolution_the_cytoskeleton_follows_at_every_pressure() {
    let m = scene_with(&[]);
    assert!(edges_across(&m) >= 6.0, "{} mean edges across 2Rp", edges_across(&m));
    let observer = aspirate(&m);
    let pressure = observer.table().column("pressure_Pa").unwrap();
    let stages = observer.aspirations().unwrap();
    assert_whole_membrane_aspirated(stages, &pressure);
    let gradient: Vec<f64> = stages.iter().skip(1).map(|a| a.cap.cytoskeleton / a.entrance.cytoskeleton).collect();
    assert!(gradient.windows(2).all(|w| w[1] >= w[0]), "cap over entrance A/A0 of the cytoskeleton per stage: {gradient:?}");
}
