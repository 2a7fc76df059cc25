//! The generic columns of every run (`thermo.csv`): time, temperatures, the membrane energy
//! by term, the cell's area and volume against their reference values, broken connections,
//! bounce-backs and leaks.

use super::Table;
use crate::model::units::Quantity;
use crate::scene::native::Snapshot;
use crate::scene::Model;

pub const COLUMNS: [&str; 20] = [
    "step",
    "stage",
    "time_s",
    "temperature_K",
    "fluid_temperature_peculiar_K",
    "membrane_temperature_K",
    "potential_energy_kBT",
    "e_springs_kBT",
    "e_area_repulsion_kBT",
    "e_bending_kBT",
    "e_local_area_kBT",
    "e_global_area_kBT",
    "e_volume_kBT",
    "e_coupling_kBT",
    "area_ratio",
    "volume_ratio",
    "broken_connections",
    "reflections",
    "leaked",
    "max_force_model",
];

pub fn table() -> Table {
    Table::new(&COLUMNS)
}

/// Header comments: what the columns mean and their units.
pub fn comments(model: &Model) -> Vec<String> {
    vec![
        format!("rbc run {} (native engine): thermo", model.scene.name),
        format!(
            "temperatures in K (kB T = {} K is the scene's); energies in units of kBT; area_ratio = A/A0 and volume_ratio = V/V0 of the bilayer (or single network) against the reference shape",
            model.scene.units.temperature
        ),
        "temperature_K: all mobile particles' kinetic temperature, 2 KE / (3N - 3), the imposed flow included (LAMMPS's temp); fluid_temperature_peculiar_K: the fluid's thermal temperature, the mean x velocity of each 0.25-wide slab along z removed (the flow profile; LAMMPS compute temp/profile 1 0 0 z, the deck's T_fluid_peculiar), empty without fluid".to_string(),
        "stage: 1-based quasi-static stage (0 in dynamics); max_force_model: largest force on a mobile particle at the end of the stage (model units; the minimiser's criterion), 0 in dynamics".to_string(),
        "reflections: fluid bounces off membranes so far; leaked: fluid particles on the wrong side at the latest check".to_string(),
    ]
}

pub fn row(model: &Model, s: &Snapshot) -> Vec<f64> {
    let kbt = model.params.kbt();
    let kelvin = |t: f64| t / kbt * model.scene.units.temperature;
    let m = &s.membrane;
    let (stage, max_force) = s.stage.as_ref().map_or((0.0, 0.0), |o| ((o.index + 1) as f64, o.minimize.max_force));
    let (reflections, leaked) = s.bounce.map_or((0.0, 0.0), |b| (b.reflections as f64, b.leaked as f64));
    vec![
        s.thermo.step as f64,
        stage,
        model.units.to_si(Quantity::Time, s.thermo.time),
        kelvin(s.thermo.temperature),
        kelvin(s.fluid_temperature),
        kelvin(s.membrane_temperature),
        s.thermo.potential_energy / kbt,
        m.springs / kbt,
        m.area_repulsion / kbt,
        m.bending / kbt,
        m.local_area / kbt,
        m.global_area / kbt,
        m.volume / kbt,
        m.coupling / kbt,
        m.cell_area.first().map_or(f64::NAN, |a| a / model.shape.area),
        m.cell_volume.first().map_or(f64::NAN, |v| v / model.shape.volume),
        m.broken_connections as f64,
        reflections,
        leaked,
        max_force,
    ]
}
