//! The micropipette scene aspirates (experiments.md §1, docs/scenes.md): built, the cell is
//! already swollen to the scene's V/V0 and the pipette's rounded mouth seals on its rim without
//! touching it; under suction the aspiration length grows with ΔP well past the pipette
//! radius, while the bilayer keeps its local area along the aspirated tongue.

use rbc::kernels::pipette::Pipette;
use rbc::observe::Observer;
use rbc::scene::model::FIRST_ID;
use rbc::scene::native::{self, Event};
use rbc::scene::{Load, Model, SourcedScene, BUILTIN};
use rbc::Vec3;

/// The built-in micropipette scene (Nv = 500) with fewer pressures, built.
fn model() -> Model {
    let text = BUILTIN.iter().find(|(n, _)| *n == "micropipette").unwrap().1;
    let scene = "pressures = [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]";
    assert!(text.contains(scene));
    let text = text.replace(scene, "pressures = [0.0, 20.0, 50.0, 100.0]");
    Model::build(&SourcedScene::parse(&text, "test:micropipette", std::path::Path::new(".")).unwrap()).unwrap()
}

#[test]
fn the_swollen_cell_is_aspirated_further_with_more_suction() {
    let m = model();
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

    let mut observer = Observer::new(&m).unwrap();
    let mut run = native::simulation(&m, 1).unwrap();
    run.drive(&m, None, 1, |e| {
        if let Event::Sample(s) = e {
            observer.record(&m, s);
        }
    })
    .unwrap();
    let t = observer.table();
    let (pressure, length, volume) = (t.column("pressure_Pa").unwrap(), t.column("length_over_radius").unwrap(), t.column("volume_ratio").unwrap());
    println!("ΔP (Pa) {pressure:?}\nL/Rp {length:?}\nV/V0 {volume:?}");
    assert_eq!(pressure, [0.0, 20.0, 50.0, 100.0]);
    assert!(length.windows(2).all(|w| w[1] > w[0]), "L must grow with ΔP: {length:?}");
    assert!(length[0] < 0.0, "unloaded, the cell stays outside the mouth plane: L/Rp = {}", length[0]);
    assert!(*length.last().unwrap() > 2.0, "at 100 Pa the tongue must exceed 2 Rp: L/Rp = {length:?}");
    assert!(volume.iter().all(|v| (v / 1.2 - 1.0).abs() < 0.01), "V/V0 per stage {volume:?}");

    // Along the aspirated part (bins past the mouth plane) the bilayer's area ratio stays
    // within ±10 % (experiments.md: the bilayer is nearly incompressible).
    let profiles = observer.profiles().unwrap();
    let inside: Vec<&Vec<f64>> = profiles.rows.iter().filter(|r| r[2] > 0.0 && r[4].is_finite()).collect();
    assert!(inside.len() >= 3, "too few aspirated bins: {inside:?}");
    for r in inside {
        assert!((r[4] - 1.0).abs() < 0.1, "bilayer A/A0 at ΔP = {} Pa, s = {} µm: {}", r[1], r[2], r[4]);
    }
}
