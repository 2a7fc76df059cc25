//! What each experiment reports (docs/run.md lists the columns), from the membrane snapshots
//! of a run, in physical units:
//!
//! - stretching: axial (along the force, x) and transverse (largest extent across it)
//!   diameters, µm, against the force on each bead, pN;
//! - micropipette: aspiration length `L` (µm: the bilayer's farthest point into the pipette,
//!   from the mouth along the axis) against the suction ΔP (Pa), and per stage the binned
//!   cytoskeleton and bilayer area ratios `A/A0` along the axis ([`Observer::profiles`]);
//! - fluctuations: the mean height of the top surface within `sample_radius` of the cell's
//!   axis (nm, from the first sample) over time, and the RMS of each sampled vertex's height about
//!   its own mean;
//! - tank-treading: the mean rotation angle of the bilayer's material points about the cell
//!   centre in the shear plane (x–z), the inclination of the cell's long axis to the flow
//!   and the cell's three axes; the tank-treading frequency is the angle's slope over 2π;
//! - channel-flow: the cell's length along the flow and its elongation, the max and mean
//!   bilayer–cytoskeleton connection force (pN) and the broken connections.

use super::measure::{self, RotationTracker};
use super::micropipette::{self, Aspiration, PipetteFrame};
use super::Table;
use crate::kernels::coupling::{project, CouplingMap};
use crate::mesh::Topology;
use crate::model::cell::CellKind;
use crate::model::units::Quantity;
use crate::scene::native::Snapshot;
use crate::scene::spec::{CellModel, Experiment};
use crate::scene::{Load, Model, SceneError};
use crate::Vec3;

/// Fraction of the samples at the start of a dynamic run left out of its summary (the cell and
/// the fluid settle from the initial state).
pub const BURN_IN: f64 = 0.2;

/// The bilayer–cytoskeleton connections of a two-component cell, followed sample to sample
/// (the search centres move with the cytoskeleton as the coupling kernel's do).
struct Connections {
    map: CouplingMap,
    centres: Vec<u32>,
    kbs: f64,
    strength: f64,
}

enum Kind {
    Stretching,
    /// The pipette and the mean bilayer edge of the start (model lengths), and each stage's
    /// result (µm).
    Micropipette { frame: PipetteFrame, mean_edge: f64, stages: Vec<Aspiration> },
    Fluctuations { top: Vec<usize>, start_height: f64, heights: Vec<Vec<f64>> },
    TankTreading { rotation: RotationTracker },
    ChannelFlow { start_length: f64, connections: Option<Connections> },
}

/// The observables of one run: a table with one row per sample (per stage when
/// quasi-static), a summary, and the plot of the main observable.
pub struct Observer {
    kind: Kind,
    table: Table,
    profiles: Option<Table>,
    /// Vertices per network: the first `nv` membrane ids are the bilayer (or single network).
    nv: usize,
    per_um: f64,
}

/// The micropipette's per-stage observables beyond L, as observables.csv columns and
/// summary.json fields: how far the cytoskeleton follows the bilayer in, and the cap and
/// entrance area ratios of both networks (empty or null before a tongue longer than Rp forms).
pub const PIPETTE_FIELDS: [&str; 6] = [
    "cytoskeleton_length_um",
    "cytoskeleton_reach",
    "cap_cytoskeleton_area_ratio",
    "cap_bilayer_area_ratio",
    "entrance_cytoskeleton_area_ratio",
    "entrance_bilayer_area_ratio",
];

impl Observer {
    pub fn new(model: &Model) -> Result<Observer, SceneError> {
        let nv = model.shape.nv();
        let per_um = model.per_um();
        let x0 = &model.membrane.positions[..nv];
        let (kind, columns, profiles): (Kind, Vec<&str>, Option<Table>) = match (&model.scene.experiment, &model.load) {
            (Experiment::Stretching { .. }, _) => (
                Kind::Stretching,
                vec!["stage", "force_pN", "axial_diameter_um", "transverse_diameter_um", "volume_ratio", "iterations", "residual_force_model", "converged"],
                None,
            ),
            (Experiment::Micropipette { .. }, Load::Pipette { mouth, axis, radius, .. }) => (
                Kind::Micropipette {
                    frame: PipetteFrame { mouth: *mouth, axis: axis.normalize(), radius: *radius },
                    mean_edge: micropipette::mean_edge(&model.membrane.positions, surface(model).1),
                    stages: Vec::new(),
                },
                [
                    &[
                        "stage",
                        "pressure_Pa",
                        "target_volume_ratio",
                        "aspiration_length_um",
                        "length_over_radius",
                        "volume_ratio",
                        "iterations",
                        "residual_force_model",
                        "converged",
                    ][..],
                    &PIPETTE_FIELDS,
                ]
                .concat(),
                Some(Table::new(&["stage", "pressure_Pa", "axial_position_um", "cytoskeleton_area_ratio", "bilayer_area_ratio"])),
            ),
            (Experiment::Micropipette { .. }, _) => {
                return Err(SceneError::Engine(format!("{}: a micropipette scene without a pipette load", model.source)))
            }
            (Experiment::Fluctuations { sample_radius, .. }, _) => {
                let c = measure::centroid(x0);
                let r = sample_radius * per_um;
                let top: Vec<usize> = (0..nv).filter(|&k| x0[k].z > c.z && (x0[k] - c).xy().norm() <= r).collect();
                if top.is_empty() {
                    return Err(SceneError::Engine(format!("{}: no top-surface vertex within {sample_radius} µm of the axis", model.source)));
                }
                (
                    // The reference height is the first sample's, after the relaxation stage.
                    Kind::Fluctuations { top, start_height: f64::NAN, heights: Vec::new() },
                    vec!["step", "time_s", "top_height_nm", "height_rms_nm", "membrane_temperature_over_kBT"],
                    None,
                )
            }
            (Experiment::TankTreading { .. }, _) => (
                Kind::TankTreading { rotation: RotationTracker::new(0, 2) },
                vec!["step", "time_s", "rotation_angle_rad", "inclination_deg", "axis_1_um", "axis_2_um", "axis_3_um"],
                None,
            ),
            (Experiment::ChannelFlow { .. }, _) => (
                Kind::ChannelFlow { start_length: measure::extent(x0, &Vec3::x()), connections: connections(model)? },
                vec!["step", "time_s", "length_um", "elongation", "max_connection_force_pN", "mean_connection_force_pN", "connections_over_strength", "broken_connections"],
                None,
            ),
        };
        Ok(Observer { kind, table: Table::new(&columns), profiles, nv, per_um })
    }

    /// One row per sample (per stage when quasi-static).
    pub fn table(&self) -> &Table {
        &self.table
    }

    /// The micropipette's area-ratio profiles along the axis, one block of rows per stage.
    pub fn profiles(&self) -> Option<&Table> {
        self.profiles.as_ref()
    }

    /// Micropipette: each finished stage's aspiration (lengths in µm), for the
    /// run's machine-readable summary.
    pub fn aspirations(&self) -> Option<&[Aspiration]> {
        match &self.kind {
            Kind::Micropipette { stages, .. } => Some(stages),
            _ => None,
        }
    }

    /// Fluctuations: per sample, the heights (model lengths) of the sampled top-surface
    /// vertices, for statistics over the samples (`rbc sweep`'s block errors).
    pub fn top_heights(&self) -> Option<&[Vec<f64>]> {
        match &self.kind {
            Kind::Fluctuations { heights, .. } => Some(heights),
            _ => None,
        }
    }

    /// Further tables of the run with their plots, as `(file stem, header comment, table,
    /// plot)`: for fluctuations the RMS against the averaging window and the height
    /// distribution ([`super::fluctuations`]).
    pub fn extra_outputs(&self, model: &Model) -> Vec<(&'static str, String, Table, PlotData)> {
        let Kind::Fluctuations { heights, .. } = &self.kind else { return Vec::new() };
        let times = self.table.column("time_s").unwrap_or_default();
        let sample_s = if times.len() > 1 { times[1] - times[0] } else { f64::NAN };
        let nm = 1e3 / self.per_um;
        let window = super::fluctuations::rms_against_window(heights, nm, sample_s);
        let distribution = super::fluctuations::height_distribution(heights, nm);
        let [pw, pd] = super::fluctuations::plots(&model.scene.name, &window, &distribution);
        let after = format!("over the samples after the {:.0} % burn-in", BURN_IN * 100.0);
        vec![
            ("rms_window", format!("height RMS (nm) against the averaging window (s): mean and standard error over the blocks of that length, {after}"), window, pw),
            ("height_distribution", format!("probability density (1/nm) of each top vertex's height about its own mean, {after}, with the Gaussian of the same variance"), distribution, pd),
        ]
    }

    /// Header comments of the table: what is measured, in which units.
    pub fn comments(&self, model: &Model) -> Vec<String> {
        let head = format!("rbc run {} (native engine): {}", model.scene.name, model.scene.description);
        let what = match &self.kind {
            Kind::Stretching => "per stage: total force on each bead patch (pN); axial diameter = extent along x (µm); transverse diameter = largest extent across x (µm); V/V0; minimiser iterations (run.minimize.method); residual = largest force on a mobile vertex at the end (model force units); converged = 1 if it reached run.minimize.ftol",
            Kind::Micropipette { .. } => "per stage: suction ΔP (Pa); aspiration length L = farthest bilayer point inside the pipette from the mouth along its axis (µm, negative: outside) and L/Rp; minimiser iterations (run.minimize.method); residual = largest force on a mobile vertex at the end (model force units); converged = 1 if it reached run.minimize.ftol; the cytoskeleton's farthest vertex (µm) and its reach (over L); A/A0 of each network at the cap (last Rp/2 of the tongue) and the entrance (|s| <= Rp/2, r < 2Rp), empty until L > Rp; profiles.csv: A/A0 of the cytoskeleton and bilayer triangles binned by centroid along the axis (µm from the mouth)",
            Kind::Fluctuations { .. } => "top_height_nm: mean height of the top-surface bilayer vertices within sample_radius of the axis, from the first sample's (nm; after run.equilibrate); height_rms_nm: RMS of each such vertex's height about its own mean, over the samples so far (nm)",
            Kind::TankTreading { .. } => "rotation_angle_rad: mean angle turned by the bilayer's material points about the cell centre in the x-z plane (from +x toward +z; negative for this shear); inclination_deg: long axis against the flow (x) in the x-z plane; axes: extents along the principal axes (µm)",
            Kind::ChannelFlow { .. } => "length_um: extent along the flow (x); elongation: length / initial length; connection forces kbs·d (pN) over the connections at or below the strength σbs; connections_over_strength: kbs·d > σbs; broken_connections: as the engine counts them",
        };
        vec![head, what.to_string()]
    }

    /// Records a sample; returns the new row, if the sample makes one (quasi-static scenes
    /// record only the samples that close a stage).
    pub fn record(&mut self, model: &Model, s: &Snapshot) -> Option<&[f64]> {
        let x = &s.x[..self.nv];
        let um = |l: f64| l / self.per_um;
        let seconds = model.units.to_si(Quantity::Time, s.thermo.time);
        let volume_ratio = s.membrane.cell_volume.first().map_or(f64::NAN, |v| v / model.shape.volume);
        let row = match &mut self.kind {
            Kind::Stretching => {
                let o = s.stage.as_ref()?;
                vec![
                    (o.index + 1) as f64,
                    o.stage.load_physical,
                    um(measure::extent(x, &Vec3::x())),
                    um(measure::transverse_diameter(x, 0)),
                    volume_ratio,
                    o.minimize.iterations as f64,
                    o.minimize.max_force,
                    f64::from(u8::from(o.converged())),
                ]
            }
            Kind::Micropipette { frame, stages, .. } => {
                let o = s.stage.as_ref()?;
                let axial = |p: &Vec3| frame.axial(p);
                let (cyto, bilayer) = surface(model);
                let a = micropipette::measure(frame, &s.x, cyto, bilayer).scaled(self.per_um);
                stages.push(a);
                if let Some(profiles) = &mut self.profiles {
                    let lo = x.iter().map(axial).fold(f64::INFINITY, f64::min);
                    let width = 0.5 * frame.radius;
                    let bins = ((((a.length * self.per_um) - lo) / width).ceil() as usize).max(1);
                    let ratio = |n: &crate::model::cell::Network| measure::area_ratio_profile(&s.x, &n.triangles, &n.triangle_a0, axial, lo, width, bins);
                    let (rc, rb) = (ratio(cyto), ratio(bilayer));
                    for k in 0..bins {
                        if rc[k].is_finite() || rb[k].is_finite() {
                            profiles.rows.push(vec![(o.index + 1) as f64, o.stage.load_physical, um(lo + (k as f64 + 0.5) * width), rc[k], rb[k]]);
                        }
                    }
                }
                vec![
                    (o.index + 1) as f64,
                    o.stage.load_physical,
                    o.stage.volume_ratio,
                    a.length,
                    a.length_over_radius,
                    volume_ratio,
                    o.minimize.iterations as f64,
                    o.minimize.max_force,
                    f64::from(u8::from(o.converged())),
                    a.cytoskeleton_length,
                    a.cytoskeleton_reach,
                    a.cap.cytoskeleton,
                    a.cap.bilayer,
                    a.entrance.cytoskeleton,
                    a.entrance.bilayer,
                ]
            }
            Kind::Fluctuations { top, start_height, heights } => {
                let h: Vec<f64> = top.iter().map(|&k| x[k].z).collect();
                let mean = h.iter().sum::<f64>() / h.len() as f64;
                if heights.is_empty() {
                    *start_height = mean;
                }
                heights.push(h);
                let nm = |l: f64| um(l) * 1e3;
                vec![
                    s.thermo.step as f64,
                    seconds,
                    nm(mean - *start_height),
                    nm(height_rms(heights)),
                    s.membrane_temperature / model.params.kbt(),
                ]
            }
            Kind::TankTreading { rotation } => {
                let angle = rotation.sample(x);
                let axes = measure::principal_axes(x);
                vec![
                    s.thermo.step as f64,
                    seconds,
                    angle,
                    measure::inclination(x, 0, 2),
                    um(axes.extents[0]),
                    um(axes.extents[1]),
                    um(axes.extents[2]),
                ]
            }
            Kind::ChannelFlow { start_length, connections } => {
                let length = measure::extent(x, &Vec3::x());
                let (max, mean, over) = match connections {
                    Some(c) => connection_forces(c, &s.x).unwrap_or((f64::NAN, f64::NAN, f64::NAN)),
                    None => (0.0, 0.0, 0.0),
                };
                let pn = |f: f64| model.units.to_si(Quantity::Force, f) * 1e12;
                vec![
                    s.thermo.step as f64,
                    seconds,
                    um(length),
                    length / *start_length,
                    pn(max),
                    pn(mean),
                    over,
                    s.membrane.broken_connections as f64,
                ]
            }
        };
        self.table.rows.push(row);
        self.table.rows.last().map(|r| r.as_slice())
    }

    /// The run's result in a few lines (`name = value unit`): per stage for quasi-static
    /// scenes, the [`Observer::headline`] values of dynamic ones.
    pub fn summary(&self, model: &Model) -> Vec<String> {
        let t = &self.table;
        let col = |name: &str| t.column(name).unwrap_or_default();
        let verdict = |k: usize| {
            let (converged, residual) = (col("converged"), col("residual_force_model"));
            if converged.get(k) == Some(&1.0) {
                String::new()
            } else {
                format!(" (NOT CONVERGED: residual force {:.2e} model units)", residual.get(k).copied().unwrap_or(f64::NAN))
            }
        };
        let value = |key: &str| self.headline(model).into_iter().find(|(k, _)| *k == key).map_or(f64::NAN, |(_, v)| v);
        match &self.kind {
            Kind::Stretching => {
                let (force, axial, transverse) = (col("force_pN"), col("axial_diameter_um"), col("transverse_diameter_um"));
                let mut lines: Vec<String> = (0..force.len())
                    .map(|k| format!("F = {} pN: axial diameter = {:.4} µm, transverse diameter = {:.4} µm{}", force[k], axial[k], transverse[k], verdict(k)))
                    .collect();
                let converged = col("converged").iter().filter(|&&c| c == 1.0).count();
                if let crate::scene::Protocol::QuasiStatic { stages, minimize } = &model.protocol {
                    let how_many = if converged == stages.len() { format!("all {converged}") } else { format!("{converged} of {}", stages.len()) };
                    let ftol_pn = model.units.to_si(Quantity::Force, minimize.ftol) * 1e12;
                    lines.push(format!("{how_many} stages converged to ftol = {:e} model force units ({ftol_pn:.1e} pN)", minimize.ftol));
                }
                let patch_diameter = match &model.scene.experiment {
                    Experiment::Stretching { patch_diameter, .. } => *patch_diameter,
                    _ => f64::NAN,
                };
                let edge = micropipette::mean_edge(&model.membrane.positions, surface(model).1) / self.per_um;
                lines.push(format!(
                    "Nv = {}: mean edge {edge:.3} µm, {:.1} edges across the {patch_diameter} µm bead patch (Nv = 1000 moves the diameters by up to 0.2 µm: docs/quasistatic.md)",
                    self.nv,
                    patch_diameter / edge
                ));
                lines.extend(mills_comparison(&force, &axial, &transverse));
                lines
            }
            Kind::Micropipette { frame, mean_edge, stages } => {
                let rp = frame.radius / self.per_um;
                let mut lines = vec![format!(
                    "pipette radius Rp = {rp:.3} µm; mean bilayer edge {:.3} µm: {:.1} edges across the diameter 2Rp",
                    mean_edge / self.per_um,
                    2.0 * frame.radius / mean_edge
                )];
                for (k, (row, a)) in t.rows.iter().zip(stages).enumerate() {
                    lines.push(format!(
                        "ΔP = {} Pa: L = {:.4} µm (L/Rp = {:.3}), cytoskeleton to {:.0} % of L; A/A0 cap {:.3} (cytoskeleton) {:.3} (bilayer), entrance {:.3} {:.3}{}",
                        row[1],
                        row[3],
                        row[4],
                        100.0 * a.cytoskeleton_reach,
                        a.cap.cytoskeleton,
                        a.cap.bilayer,
                        a.entrance.cytoskeleton,
                        a.entrance.bilayer,
                        verdict(k)
                    ));
                }
                lines
            }
            Kind::Fluctuations { heights, top, .. } => {
                let skip = (heights.len() as f64 * BURN_IN).floor() as usize;
                vec![
                    format!("height RMS = {:.3} nm over {} top vertices and {} samples (after a {:.0} % burn-in)", value("height_rms_nm"), top.len(), heights.len() - skip, BURN_IN * 100.0),
                    format!("membrane temperature = {:.3} kBT (mean after the burn-in)", value("membrane_temperature_over_kBT")),
                ]
            }
            Kind::TankTreading { .. } => {
                let mut lines = if value("frequency_Hz").is_finite() {
                    vec![format!(
                        "tank-treading frequency f = {:.4} ± {:.4} Hz ({:.2} turns fitted; f = −slope/2π of the rotation angle)",
                        value("frequency_Hz"),
                        value("frequency_error_Hz"),
                        value("turns_fitted")
                    )]
                } else {
                    vec!["tank-treading frequency: too few samples to fit".to_string()]
                };
                lines.push(format!("inclination = {:.2}° (mean after the burn-in)", value("inclination_deg")));
                lines.push(format!("cell axes = {:.3}, {:.3}, {:.3} µm (mean after the burn-in)", value("axis_1_um"), value("axis_2_um"), value("axis_3_um")));
                lines.extend(crate::scene::regime::report(&model.scene, &model.units));
                lines
            }
            Kind::ChannelFlow { .. } => {
                let mut lines = vec![];
                if t.rows.last().is_some_and(|r| r.len() == 8) {
                    lines.push(format!("final elongation = {:.4} (length {:.3} µm)", value("final_elongation"), value("final_length_um")));
                    lines.push(format!(
                        "final connection force: max {:.3} pN, mean {:.3} pN; broken connections {}",
                        value("final_max_connection_force_pN"),
                        value("final_mean_connection_force_pN"),
                        value("final_broken_connections")
                    ));
                }
                if value("connection_strength_pN").is_finite() {
                    lines.push(format!("connection strength σbs = {:.3} pN", value("connection_strength_pN")));
                }
                lines.extend(crate::scene::regime::report(&model.scene, &model.units));
                lines
            }
        }
    }

    /// The headline numbers of a dynamic run, `(name, value)` with the unit in the name
    /// (summary.json's `headline`, docs/run.md); empty for quasi-static scenes, whose
    /// results are per stage. NaN where a value cannot be measured (too few samples).
    pub fn headline(&self, model: &Model) -> Vec<(&'static str, f64)> {
        let t = &self.table;
        let col = |name: &str| t.column(name).unwrap_or_default();
        let settled = |v: Vec<f64>| -> Vec<f64> {
            let skip = (v.len() as f64 * BURN_IN).floor() as usize;
            v[skip..].to_vec()
        };
        match &self.kind {
            Kind::Stretching | Kind::Micropipette { .. } => vec![],
            Kind::Fluctuations { heights, .. } => {
                let skip = (heights.len() as f64 * BURN_IN).floor() as usize;
                vec![
                    ("height_rms_nm", um(self.per_um, height_rms(&heights[skip..])) * 1e3),
                    ("membrane_temperature_over_kBT", mean(&settled(col("membrane_temperature_over_kBT")))),
                ]
            }
            Kind::TankTreading { .. } => {
                let (time, angle) = (settled(col("time_s")), settled(col("rotation_angle_rad")));
                let (f, error, turns) = match measure::line_fit(&time, &angle) {
                    Some(fit) => (
                        -fit.slope / std::f64::consts::TAU,
                        fit.slope_error / std::f64::consts::TAU,
                        (angle.last().unwrap_or(&0.0) - angle.first().unwrap_or(&0.0)).abs() / std::f64::consts::TAU,
                    ),
                    None => (f64::NAN, f64::NAN, f64::NAN),
                };
                vec![
                    ("frequency_Hz", f),
                    ("frequency_error_Hz", error),
                    ("turns_fitted", turns),
                    ("inclination_deg", mean(&settled(col("inclination_deg")))),
                    ("axis_1_um", mean(&settled(col("axis_1_um")))),
                    ("axis_2_um", mean(&settled(col("axis_2_um")))),
                    ("axis_3_um", mean(&settled(col("axis_3_um")))),
                ]
            }
            Kind::ChannelFlow { .. } => {
                let last = t.rows.last().filter(|r| r.len() == 8).cloned().unwrap_or_else(|| vec![f64::NAN; 8]);
                let strength = model.params.two().map_or(f64::NAN, |p| model.units.to_si(Quantity::Force, p.coupling.sigma_bs) * 1e12);
                vec![
                    ("final_length_um", last[2]),
                    ("final_elongation", last[3]),
                    ("final_max_connection_force_pN", last[4]),
                    ("final_mean_connection_force_pN", last[5]),
                    ("final_broken_connections", last[7]),
                    ("connection_strength_pN", strength),
                ]
            }
        }
    }

    /// The main observable as `(x, y)` series for [`super::plot::line_chart`]: title, axis
    /// labels and the named series.
    pub fn plot_data(&self, model: &Model) -> PlotData {
        let t = &self.table;
        let col = |name: &str| t.column(name).unwrap_or_default();
        let series = |label: &str, x: Vec<f64>, y: Vec<f64>| (label.to_string(), x.into_iter().zip(y).collect::<Vec<_>>());
        let name = &model.scene.name;
        let not_converged = |x: &str, ys: &[&str]| -> Vec<Markers> {
            let (converged, xs) = (col("converged"), col(x));
            let mut points = Vec::new();
            for y in ys {
                let ys = col(y);
                points.extend((0..xs.len()).filter(|&k| converged.get(k) != Some(&1.0)).map(|k| (xs[k], ys[k], f64::NAN)));
            }
            if points.is_empty() {
                vec![]
            } else {
                vec![Markers { label: "NOT CONVERGED (residual > ftol)".into(), points, warning: true }]
            }
        };
        match &self.kind {
            Kind::Stretching => PlotData {
                title: {
                    let converged = col("converged").iter().filter(|&&c| c == 1.0).count();
                    let cell = match model.scene.cell.model {
                        CellModel::TwoComponent => "two-component",
                        CellModel::OneComponent => "one-component",
                    };
                    format!("{name}: diameters against force ({cell}, Nv = {}, {converged} of {} stages converged)", self.nv, t.rows.len())
                },
                x_label: "force on each bead F (pN)".into(),
                y_label: "diameter (µm)".into(),
                series: vec![series("axial D_A", col("force_pN"), col("axial_diameter_um")), series("transverse D_T", col("force_pN"), col("transverse_diameter_um"))],
                markers: [stretching_measurement(), not_converged("force_pN", &["axial_diameter_um", "transverse_diameter_um"])].concat(),
            },
            Kind::Micropipette { frame, .. } => {
                let pressure = col("pressure_Pa");
                let (rp, mu) = (frame.radius / self.per_um, shear_modulus_pn_per_um(model));
                // From the unloaded stage's L (the swollen cap bulges into the mouth already; none: no line).
                let start = pressure.iter().zip(col("aspiration_length_um")).find(|(p, _)| **p == 0.0).map_or(f64::NAN, |(_, l)| l);
                let theory = pressure.iter().map(|&p| start + micropipette::half_space_length(p, rp, mu)).collect();
                PlotData {
                    title: format!("{name}: aspiration length against suction"),
                    x_label: "suction pressure ΔP (Pa)".into(),
                    y_label: "aspiration length L (µm)".into(),
                    series: vec![
                        series("L", pressure.clone(), col("aspiration_length_um")),
                        series(&format!("L(0) + Theret et al. 1988 (Φ = {}, µs = {mu:.2} pN/µm)", micropipette::WALL_FUNCTION), pressure, theory),
                    ],
                    markers: not_converged("pressure_Pa", &["aspiration_length_um"]),
                }
            }
            Kind::Fluctuations { .. } => PlotData {
                title: format!("{name}: top-surface height"),
                x_label: "time (s)".into(),
                y_label: "height from start (nm)".into(),
                series: vec![series("mean top height", col("time_s"), col("top_height_nm")), series("RMS so far", col("time_s"), col("height_rms_nm"))],
                markers: vec![],
            },
            Kind::TankTreading { .. } => PlotData {
                title: format!("{name}: membrane rotation"),
                x_label: "time (s)".into(),
                y_label: "rotation angle (rad)".into(),
                series: vec![series("material points", col("time_s"), col("rotation_angle_rad"))],
                markers: vec![],
            },
            Kind::ChannelFlow { .. } => PlotData {
                title: format!("{name}: elongation"),
                x_label: "time (s)".into(),
                y_label: "length / initial length".into(),
                series: vec![series("elongation", col("time_s"), col("elongation"))],
                markers: vec![],
            },
        }
    }
}

/// Optical-tweezers stretching of healthy human RBCs, Mills et al. 2004 (Mech. Chem. Biosyst.
/// 1:169, the figure of axial and transverse diameters against force, mean ± standard
/// deviation over the cells tested), as digitised in HemoCell's validation data
/// (github.com/UvaCsl/HemoCell, examples/stretchCell/validation/reference-bounds.dat, commit
/// fc7497d: the upper and lower ends of each error bar and the mean): the citation, as
/// summary.json carries it beside the rows.
pub const MILLS_2004_SOURCE: &str = "Mills et al. 2004, Mech. Chem. Biosyst. 1:169 (optical tweezers, healthy human RBCs, mean and ± SD bar ends; digitised in HemoCell's examples/stretchCell/validation/reference-bounds.dat, commit fc7497d)";

/// The rows of [`MILLS_2004_SOURCE`]: force (pN), then the axial and transverse diameters' mean,
/// lower and upper bar ends (µm).
pub const MILLS_2004: [[f64; 7]; 12] = [
    [15.9, 9.255, 8.352, 10.097, 6.197, 5.581, 6.813],
    [19.4, 9.584, 8.701, 10.446, 6.279, 5.643, 6.915],
    [30.4, 10.528, 9.625, 11.390, 5.725, 5.130, 6.320],
    [38.0, 11.144, 10.076, 12.293, 5.438, 4.822, 5.992],
    [46.6, 11.862, 10.815, 12.970, 5.068, 4.288, 5.828],
    [67.6, 12.868, 11.883, 13.874, 4.637, 3.939, 5.356],
    [87.6, 13.771, 12.580, 14.982, 4.637, 4.001, 5.273],
    [108.6, 14.346, 12.868, 15.823, 4.596, 3.980, 5.232],
    [130.1, 15.187, 13.894, 16.624, 4.534, 3.878, 5.191],
    [151.0, 15.598, 14.428, 16.870, 4.350, 3.775, 4.986],
    [172.8, 16.070, 14.264, 17.876, 4.596, 4.083, 5.048],
    [193.0, 16.296, 14.489, 18.020, 4.391, 3.755, 4.945],
];

/// The run against [`MILLS_2004`] at the measured forces within the run's range, the model
/// interpolated linearly between its stages: how many measured means it meets within one
/// standard deviation (half the error bar), and the values at the largest such force.
fn mills_comparison(force: &[f64], axial: &[f64], transverse: &[f64]) -> Vec<String> {
    let at = |f: f64, d: &[f64]| {
        let k = force.windows(2).position(|w| w[0] <= f && f <= w[1])?;
        let t = (f - force[k]) / (force[k + 1] - force[k]);
        Some(d[k] + t * (d[k + 1] - d[k]))
    };
    let (mut n, mut within_a, mut within_t, mut last) = (0, 0, 0, None);
    for r in &MILLS_2004 {
        let (Some(a), Some(t)) = (at(r[0], axial), at(r[0], transverse)) else { continue };
        n += 1;
        within_a += usize::from((a - r[1]).abs() <= 0.5 * (r[3] - r[2]));
        within_t += usize::from((t - r[4]).abs() <= 0.5 * (r[6] - r[5]));
        last = Some((r, a, t));
    }
    let Some((r, a, t)) = last else { return Vec::new() };
    vec![
        format!(
            "against Mills et al. 2004 (optical tweezers, mean ± SD, {n} forces from {} to {} pN): D_A within 1 SD at {within_a} of {n}, D_T at {within_t} of {n}",
            MILLS_2004[0][0],
            r[0]
        ),
        format!(
            "at {} pN: D_A = {a:.2} µm (measured {:.2} ± {:.2}), D_T = {t:.2} µm (measured {:.2} ± {:.2})",
            r[0],
            r[1],
            0.5 * (r[3] - r[2]),
            r[4],
            0.5 * (r[6] - r[5])
        ),
    ]
}

/// [`MILLS_2004`] as markers with error bars (half the bar's length).
fn stretching_measurement() -> Vec<Markers> {
    let markers = |label: &str, mean: usize| Markers {
        label: label.into(),
        points: MILLS_2004.iter().map(|r| (r[0], r[mean], 0.5 * (r[mean + 2] - r[mean + 1]))).collect(),
        warning: false,
    };
    vec![markers("D_A, Mills et al. 2004", 1), markers("D_T, Mills et al. 2004", 4)]
}

/// A chart: title, axis labels, named series of points drawn as lines, and named sets of
/// separate markers (with vertical error bars where given).
#[derive(Debug, Clone, PartialEq)]
pub struct PlotData {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<(String, Vec<(f64, f64)>)>,
    pub markers: Vec<Markers>,
}

/// Points drawn as markers, not joined: a measurement with its error bars, or the stages of a
/// run that did not converge.
#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    pub label: String,
    /// `(x, y, y error)`, the error NaN where there is none.
    pub points: Vec<(f64, f64, f64)>,
    /// Hollow squares (a warning: not converged) rather than filled triangles (a measurement).
    pub warning: bool,
}

fn um(per_um: f64, l: f64) -> f64 {
    l / per_um
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// RMS over vertices and samples of each vertex's height about its own mean.
fn height_rms(heights: &[Vec<f64>]) -> f64 {
    let Some(first) = heights.first() else { return f64::NAN };
    let n = heights.len() as f64;
    let mut sum = 0.0;
    for k in 0..first.len() {
        let m = heights.iter().map(|h| h[k]).sum::<f64>() / n;
        sum += heights.iter().map(|h| (h[k] - m).powi(2)).sum::<f64>();
    }
    (sum / (n * first.len() as f64)).sqrt()
}

/// The shear modulus µs of the cell's spring network (pN/µm).
fn shear_modulus_pn_per_um(model: &Model) -> f64 {
    let mu = model.params.two().map(|p| p.cytoskeleton.shear_modulus).or(model.params.one().map(|p| p.network.shear_modulus));
    mu.map_or(f64::NAN, |m| model.units.to_si(Quantity::Tension, m) * 1e6)
}

/// The cytoskeleton and the bilayer of `model` (both the single network of a one-component cell).
fn surface(model: &Model) -> (&crate::model::cell::Network, &crate::model::cell::Network) {
    let m = &model.membrane;
    match model.kind {
        CellKind::TwoComponent => (&m.cytoskeleton, &m.bilayer),
        CellKind::OneComponent => (&m.combined, &m.combined),
    }
}

/// The connections of a one-cell two-component model, with the search the coupling kernel
/// uses (its map, built the same way); `None` for a one-component cell.
fn connections(model: &Model) -> Result<Option<Connections>, SceneError> {
    let (Some(p), Some(cell)) = (model.params.two(), model.membrane.cells.first()) else { return Ok(None) };
    if cell.kind != CellKind::TwoComponent {
        return Ok(None);
    }
    let bad = |e: String| SceneError::Engine(format!("connection forces: {e}"));
    let local: Vec<[u32; 3]> = model.membrane.bilayer.triangles[cell.triangles.clone()].iter().map(|t| t.map(|v| v - cell.first)).collect();
    let topo = Topology::build(cell.nv as usize, &local).map_err(|e| bad(e.to_string()))?;
    let map = CouplingMap::for_cell(&local, &topo, cell.first, cell.first + cell.nv).map_err(|e| bad(e.to_string()))?;
    let centres = map.initial_centres();
    Ok(Some(Connections { map, centres, kbs: p.coupling.kbs, strength: p.coupling.sigma_bs }))
}

/// Max and mean `kbs d` over the connections at or below the strength, and how many exceed it
/// (model force units).
fn connection_forces(c: &mut Connections, x: &[Vec3]) -> Option<(f64, f64, f64)> {
    let (mut max, mut sum, mut intact, mut over) = (0.0f64, 0.0, 0usize, 0usize);
    for j in 0..c.map.len() {
        let q = project(&c.map, x, j, &mut c.centres[j]).ok()?;
        let cyto = x[c.map.connections()[j][0] as usize];
        let f = c.kbs * (cyto - q.closest.point).norm();
        if f > c.strength {
            over += 1;
        } else {
            max = max.max(f);
            sum += f;
            intact += 1;
        }
    }
    Some((max, if intact > 0 { sum / intact as f64 } else { 0.0 }, over as f64))
}
