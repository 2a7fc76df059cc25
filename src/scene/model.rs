//! A validated scene turned into model units: the one description that both the LAMMPS deck
//! writer and the native engine read (scenes are data: one description, two back ends).
//!
//! [`Model::build`] derives everything a run needs and nothing the experiment does not: the
//! membrane terms of Table S1 (a term the paper calls "independent" is not in [`Model::terms`]
//! at all), the box and walls, the fluid, the held vertices, the loads and the stages, and the
//! initial particles, fluid included, drawn from the scene's seed. Both back ends start from
//! [`Model::initial`], so their trajectories can be compared step by step.

use super::spec::*;
use super::{SceneError, SourcedScene};
use super::stability::{check_timestep, ViscousNetwork};
use crate::engine::fill::{fill, FluidFill};
use crate::engine::membrane::{MembraneForces, MembraneTerms};
use crate::engine::fire2::minimize_fire2;
use crate::engine::minimize::StopCriteria;
use crate::engine::walls::{freeze_wall_layers, Channel, LayerFluid, Wall, WallLayers};
use crate::engine::{Particle, Settings, SimBox, Simulation, State};
use crate::kernels::dpd::{Dpd, DpdCoeffs};
use crate::mesh::{generate, io as mesh_io, Mesh};
use crate::model::cell::{CellKind, Membrane, Placement, ReferenceShape, Role};
use crate::model::params::{
    Geometry, OneComponent, OneComponentInputs, ShearModulusPreset, TwoComponent, TwoComponentInputs,
};
use crate::model::units::{paper_membrane_viscosity, Quantity, Units, PN_PER_UM, PN_S_PER_UM};
use crate::Vec3;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// Engine particle types (LAMMPS atom types are these plus one).
pub mod types {
    /// Bilayer vertices of two-component cells, or the single network of one-component cells.
    pub const BILAYER: u32 = 0;
    pub const CYTOSKELETON: u32 = 1;
    /// Cytosol, enclosed by the cell.
    pub const INNER: u32 = 2;
    /// Plasma, outside.
    pub const OUTER: u32 = 3;
    /// Frozen fluid beyond a wall.
    pub const WALL: u32 = 4;
    pub const COUNT: u32 = 5;
    pub const NAMES: [&str; 5] = ["bilayer", "cytoskeleton", "inner fluid", "outer fluid", "wall"];
}

/// The derived cell parameters of either model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CellParams {
    Two(TwoComponent),
    One(OneComponent),
}

impl CellParams {
    pub fn two(&self) -> Option<&TwoComponent> {
        match self {
            CellParams::Two(p) => Some(p),
            CellParams::One(_) => None,
        }
    }
    pub fn one(&self) -> Option<&OneComponent> {
        match self {
            CellParams::One(p) => Some(p),
            CellParams::Two(_) => None,
        }
    }
    pub fn kbt(&self) -> f64 {
        match self {
            CellParams::Two(p) => p.kbt,
            CellParams::One(p) => p.kbt,
        }
    }
}

/// The DPD solvent in model units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fluid {
    pub density: f64,
    pub repulsion: f64,
    pub gamma_outer: f64,
    pub gamma_inner: f64,
    pub gamma_membrane: f64,
    pub s: f64,
    pub cutoff: f64,
}

/// Two no-slip walls normal to z at `z = 0` and `z = height`, each with its x velocity, and a
/// body force along x on every fluid particle (pressure-driven flow).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walls {
    pub height: f64,
    pub velocity_lo: f64,
    pub velocity_hi: f64,
    pub body_force: f64,
    /// Depth of the frozen layers beyond each wall.
    pub layer: f64,
}

impl Walls {
    pub fn channel(&self, sim_box: &SimBox) -> Result<Channel, SceneError> {
        let wall = |position, vx| Wall { position, velocity: Vec3::new(vx, 0.0, 0.0) };
        Channel::new(sim_box, 2, wall(0.0, self.velocity_lo), wall(self.height, self.velocity_hi)).map_err(SceneError::engine)
    }
}

/// The load of the experiment: everything both back ends need to apply it, so that they apply
/// the same one.
#[derive(Debug, Clone, PartialEq)]
pub enum Load {
    None,
    /// Equal and opposite total forces along x on two patches, each spread evenly over its
    /// membrane ids, which are the particles the force acts on (on a two-component cell the
    /// cytoskeleton partners of the bead's bilayer vertices, see [`Model::build`]); the
    /// stage's load is the force on `plus` (model units), `minus` gets its negative.
    Patches { minus: Vec<u32>, plus: Vec<u32> },
    /// The micropipette of [`crate::kernels::pipette`] (model units): mouth centre, unit axis
    /// into the pipette, inner radius Rp, the mouth's rounding radius (half the glass wall) and
    /// the penalty contact's stiffness and range; the stage's load is the suction pressure.
    Pipette { mouth: Vec3, axis: Vector3<f64>, radius: f64, rim: f64, contact_stiffness: f64, contact_range: f64 },
}

/// One quasi-static stage: the target volume (a multiple of V0) and the load value. (The
/// micropipette's swelling is done when the model is built, so its stages are the suction
/// pressures at the swollen volume.)
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    pub label: String,
    pub volume_ratio: f64,
    /// Load in model units (force per patch, or pressure).
    pub load: f64,
    /// The same in the scene's physical unit (pN or Pa), for reports.
    pub load_physical: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Protocol {
    /// Velocity Verlet with the DPD thermostat.
    Dynamics { dt: f64, steps: u64 },
    /// One minimisation per stage.
    QuasiStatic { stages: Vec<Stage>, minimize: MinimizeSpec },
}

/// Everything a run needs, in model units (see the module docs).
#[derive(Debug, Clone)]
pub struct Model {
    pub scene: Scene,
    /// Where the scene came from: a built-in name or a file path (for messages).
    pub source: String,
    pub units: Units,
    /// The cell's stress-free shape (model lengths, centred at the origin).
    pub shape: ReferenceShape,
    pub kind: CellKind,
    /// The placed cell, its reference geometry and topology (membrane ids 0..).
    pub membrane: Membrane,
    pub params: CellParams,
    pub terms: MembraneTerms,
    pub sim_box: SimBox,
    pub fluid: Option<Fluid>,
    pub walls: Option<Walls>,
    /// The pair table of the engine and of `pair_style rbc/dpd` (all pairs inert without fluid).
    pub dpd: Dpd,
    /// Membrane ids held fixed (adhesion, attachment), sorted and distinct (looked up by binary search).
    pub fixed: Vec<u32>,
    pub load: Load,
    pub protocol: Protocol,
    /// All particles at the start: membrane first (engine id = membrane id + [`FIRST_ID`]), then
    /// fluid and walls.
    pub initial: State,
}

/// Engine id of membrane particle 0. Engine ids are the LAMMPS atom ids (membrane id k is atom
/// k + 1, the fluid follows), because both back ends key the counter-based noise on them.
pub const FIRST_ID: u32 = 1;

/// Mass of every particle (model units).
pub const MASS: f64 = 1.0;
/// No fluid particle starts closer than this to a bilayer triangle (model lengths).
const FLUID_SHELL: f64 = 0.3;
/// Gap between the bottom wall and the lowest vertex of a cell resting on it (µm).
const RESTING_GAP: f64 = 0.3;
/// FIRE's initial timestep (model time; Δt_max is ten times it), of the swelling at build and
/// of every quasi-static stage in both back ends. The stiff local-area and volume terms
/// (k = 5000) bound it as they bound the dynamics' Δt.
pub const FIRE_DT0: f64 = 5e-4;
/// The micropipette's glass, which the scene does not describe: the mouth's rounding radius
/// (half the wall thickness) and the contact range as fractions of the inner radius Rp, and
/// the contact stiffness (model units). `k δ` must exceed the suction force on a vertex, so
/// that the contact holds the membrane within its range.
const PIPETTE_RIM_PER_RADIUS: f64 = 0.25;
const PIPETTE_CONTACT_RANGE_PER_RADIUS: f64 = 0.1;
const PIPETTE_CONTACT_STIFFNESS: f64 = 5000.0;

impl Model {
    /// The model of a scene, its mesh generated (`cell.nv`) or read from `cell.mesh`.
    pub fn build(sourced: &SourcedScene) -> Result<Model, SceneError> {
        Model::build_on(sourced, None)
    }

    /// The model of a scene whose `cell.mesh` is already in memory (µm, outward-oriented; for
    /// example read and checked by `rbc mesh`), instead of read from its path.
    pub fn build_with_mesh(sourced: &SourcedScene, mesh: Mesh) -> Result<Model, SceneError> {
        Model::build_on(sourced, Some(mesh))
    }

    fn build_on(sourced: &SourcedScene, given: Option<Mesh>) -> Result<Model, SceneError> {
        let scene = &sourced.scene;
        let invalid = |field: &str, message: String| sourced.invalid(field, message);
        super::validate::check(sourced)?;
        super::budget::check(sourced)?;

        let units = Units::new(scene.units.unit_match()).map_err(|e| invalid("units", e.to_string()))?;
        let per_um = 1e-6 / units.scale(Quantity::Length);
        let um = |x: f64| x * per_um;

        // The cell: mesh in µm, scaled to model lengths and centred.
        let c = &scene.cell;
        let mut mesh: Mesh = match (&c.nv, &c.mesh, given) {
            (None, Some(_), Some(mesh)) => mesh,
            (Some(nv), None, None) => generate::biconcave_with_progress(*nv, &mut generate::stderr_progress(*nv)).map_err(|e| invalid("cell.nv", e.to_string()))?,
            (None, Some(path), None) => {
                let path = sourced.relative(path);
                // Inward meshes are refused as by `rbc mesh`, which can reverse them.
                mesh_io::read(&path, &mesh_io::ReadOptions { flip_inward: false }).map_err(|e| {
                    let hint = match &e {
                        crate::mesh::MeshError::InFile { error, .. } if matches!(**error, crate::mesh::MeshError::InwardOrientation { .. }) => {
                            format!(" (`rbc mesh --input {} --flip-inward -o outward.off` writes them reversed)", path.display())
                        }
                        _ => String::new(),
                    };
                    invalid("cell.mesh", format!("{e}{hint}"))
                })?
            }
            (Some(_), _, Some(_)) => return Err(invalid("cell.nv", "a mesh given in memory replaces cell.mesh; cell.nv must be unset".into())),
            _ => unreachable!("validate::check requires exactly one of cell.nv and cell.mesh"),
        };
        let centroid = mesh.vertices.iter().sum::<Vec3>() / mesh.vertices.len() as f64;
        for v in mesh.vertices.iter_mut() {
            *v = (*v - centroid) * per_um;
        }
        let shape = ReferenceShape::new(mesh).map_err(|e| invalid("cell.mesh", e.to_string()))?;
        let mean_l0 = shape.edge_length.iter().sum::<f64>() / shape.edge_length.len() as f64;

        let kind = match c.model {
            CellModel::TwoComponent => CellKind::TwoComponent,
            CellModel::OneComponent => CellKind::OneComponent,
        };
        let shear_modulus = match &c.shear_modulus {
            None => ShearModulusPreset::Default.value(),
            Some(ShearModulus::Value(v)) => v * PN_PER_UM,
            Some(ShearModulus::Preset(name)) => ShearModulusPreset::from_name(name)
                .ok_or_else(|| {
                    let names: Vec<&str> = ShearModulusPreset::ALL.iter().map(|p| p.name()).collect();
                    invalid("cell.shear_modulus", format!("unknown preset {name:?}; allowed: a value in pN/µm or one of {}", names.join(", ")))
                })?
                .value(),
        };
        let params = match kind {
            CellKind::TwoComponent => {
                let d = TwoComponentInputs::default();
                let friction = c.coupling_friction.map(|f| f * PN_S_PER_UM);
                let inputs = TwoComponentInputs {
                    shear_modulus,
                    bending_modulus: c.bending_modulus.unwrap_or(d.bending_modulus),
                    cytoskeleton_viscosity: c.cytoskeleton_viscosity.map(paper_membrane_viscosity).unwrap_or(d.cytoskeleton_viscosity),
                    bilayer_viscosity: c.bilayer_viscosity.map(paper_membrane_viscosity).unwrap_or(d.bilayer_viscosity),
                    coupling_stiffness: c.coupling_stiffness.map(|k| k * PN_PER_UM).unwrap_or(d.coupling_stiffness),
                    coupling_damping: friction.unwrap_or(d.coupling_damping),
                    coupling_friction: friction.unwrap_or(d.coupling_friction),
                    coupling_strength: c.coupling_strength.map(|s| s * 1e-12).unwrap_or(d.coupling_strength),
                    kl: c.kl.unwrap_or(d.kl),
                    kv: c.kv.unwrap_or(d.kv),
                    prestress: match c.cytoskeleton {
                        CytoskeletonLaw::StressFree => None,
                        CytoskeletonLaw::Prestressed => Some(c.prestress.unwrap_or(-30.0) * PN_PER_UM),
                    },
                    ..d
                };
                CellParams::Two(
                    TwoComponent::derive(&inputs, &units, Geometry { mean_l0, nv: Some(shape.nv()) })
                        .map_err(|e| invalid("cell", e.to_string()))?,
                )
            }
            CellKind::OneComponent => {
                let d = OneComponentInputs::default();
                let eta = match (c.cytoskeleton_viscosity, c.bilayer_viscosity) {
                    (None, None) => d.membrane_viscosity,
                    (s, b) => paper_membrane_viscosity(s.unwrap_or(0.0) + b.unwrap_or(0.0)),
                };
                let inputs = OneComponentInputs {
                    shear_modulus,
                    bending_modulus: c.bending_modulus.unwrap_or(d.bending_modulus),
                    membrane_viscosity: eta,
                    kv: c.kv.unwrap_or(d.kv),
                    ..d
                };
                CellParams::One(OneComponent::derive(&inputs, &units, mean_l0).map_err(|e| invalid("cell", e.to_string()))?)
            }
        };
        let kbt = params.kbt();
        let terms = MembraneTerms { fold_limit: scene.cell.fold_limit_deg.to_radians(), ..terms_of(&scene.experiment, kind) };

        // Box and walls.
        let size = Vec3::from(scene.domain.size.map(um));
        let fluid = scene.fluid.map(|f| Fluid {
            density: f.density,
            repulsion: f.repulsion.unwrap_or(75.0 * kbt / f.density),
            gamma_outer: f.gamma_outer,
            gamma_inner: f.gamma_inner,
            gamma_membrane: f.gamma_membrane,
            s: f.s,
            cutoff: f.cutoff,
        });
        let walls = match &scene.experiment {
            Experiment::TankTreading { shear_rate } => {
                let rate = shear_rate * units.scale(Quantity::Time);
                let u_wall = rate * size.z / 2.0;
                Some(Walls { height: size.z, velocity_lo: -u_wall, velocity_hi: u_wall, body_force: 0.0, layer: 0.0 })
            }
            Experiment::ChannelFlow { wall_shear_stress, .. } => {
                let tau = units.to_model(Quantity::Pressure, *wall_shear_stress);
                let density = fluid.map_or(1.0, |f| f.density);
                // Plane Poiseuille flow: τw = n g H / 2 for a force g on each of n particles per volume.
                Some(Walls { height: size.z, velocity_lo: 0.0, velocity_hi: 0.0, body_force: 2.0 * tau / (density * size.z), layer: 0.0 })
            }
            _ => None,
        }
        .map(|w| Walls { layer: fluid.map_or(1.0, |f| f.cutoff.max(1.0)), ..w });
        let sim_box = match &walls {
            Some(w) => SimBox::new(Vec3::new(0.0, 0.0, -w.layer), Vec3::new(size.x, size.y, size.z + w.layer), [true, true, false]),
            None => SimBox::new(Vec3::zeros(), size, [true; 3]),
        }
        .map_err(|e| invalid("domain.size", e.to_string()))?;

        // Placement: tilted about x, centred in the box or resting on the bottom wall.
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), c.tilt.to_radians());
        let rotated: Vec<Vec3> = shape.mesh.vertices.iter().map(|v| rotation * v).collect();
        let lowest = rotated.iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
        let centre = match (c.centre, &scene.experiment) {
            (Some(p), _) => Vec3::from(p.map(um)),
            (None, Experiment::ChannelFlow { .. }) => Vec3::new(size.x / 2.0, size.y / 2.0, um(RESTING_GAP) - lowest),
            (None, _) => size / 2.0,
        };
        let placement = Placement { rotation, translation: centre };
        let mut membrane = Membrane::new();
        membrane.add_cell(&shape, kind, placement).map_err(|e| invalid("cell", e.to_string()))?;
        let dpd = pair_table(fluid, kbt).map_err(|e| invalid("fluid", e.to_string()))?;
        // An unswollen micropipette scene (V/V0 = 1) starts from the stress-free shape itself.
        if let Experiment::Micropipette { swelling, swelling_stages, .. } = &scene.experiment {
            if *swelling != 1.0 {
                let spec = scene.run.minimize.expect("validated");
                membrane.positions = swell(&membrane, &params, terms, &sim_box, &dpd, *swelling, *swelling_stages, &spec)?;
            }
        }
        let inside = |p: &Vec3| {
            (0..3).all(|a| p[a] > sim_box.lo()[a] && p[a] < sim_box.hi()[a])
                && walls.map_or(true, |w| p.z > 0.0 && p.z < w.height)
        };
        if let Some(v) = membrane.positions.iter().position(|p| !inside(p)) {
            return Err(invalid(
                "domain.size",
                format!("the cell does not fit: vertex {v} at {:?} µm lies outside the box or beyond a wall", (membrane.positions[v] / per_um).as_slice()),
            ));
        }

        let fixed = super::held::held_vertices(&scene.experiment, &membrane, kind, per_um, shape.area).map_err(|(field, m)| invalid(field, m))?;
        let (load, protocol) = load_and_protocol(sourced, &membrane, kind, &units, per_um)?;
        let r = &scene.run;
        if r.equilibrate > 0 {
            if !matches!(protocol, Protocol::Dynamics { .. }) {
                return Err(invalid("run.equilibrate", "only dynamic scenes have a relaxation stage".into()));
            }
            if r.equilibrate % r.thermo_every != 0 || r.equilibrate % r.dump_every != 0 {
                return Err(invalid(
                    "run.equilibrate",
                    format!("{} steps: a multiple of thermo_every ({}) and dump_every ({}), so that the samples after it fall where they would without it", r.equilibrate, r.thermo_every, r.dump_every),
                ));
            }
        }

        if let (Protocol::Dynamics { dt, .. }, true) = (&protocol, terms.viscosity) {
            let networks = ViscousNetwork::of_cell(&params, &membrane);
            check_timestep(*dt, MASS, membrane.positions.len(), &networks).map_err(|m| invalid("run.dt", m))?;
        }

        // Particles: membrane (thermal velocities in dynamic scenes), then fluid and walls.
        let masses = vec![MASS; types::COUNT as usize];
        let mut initial = State::new(masses.clone());
        let dynamic = matches!(protocol, Protocol::Dynamics { .. });
        let mut rng = StdRng::seed_from_u64(scene.seed as u64);
        let thermal = Normal::new(0.0, (kbt / MASS).sqrt()).expect("kBT is positive");
        let nmembrane = membrane.positions.len();
        let mut velocities: Vec<Vec3> = (0..nmembrane)
            .map(|_| if dynamic { Vec3::from_fn(|_, _| thermal.sample(&mut rng)) } else { Vec3::zeros() })
            .collect();
        let mobile: Vec<usize> = (0..nmembrane).filter(|k| fixed.binary_search(&(*k as u32)).is_err()).collect();
        if dynamic && !mobile.is_empty() {
            let mean = mobile.iter().map(|&k| velocities[k]).sum::<Vec3>() / mobile.len() as f64;
            mobile.iter().for_each(|&k| velocities[k] -= mean);
        }
        for (k, &x) in membrane.positions.iter().enumerate() {
            let kind = match membrane.role[k] {
                Role::Cytoskeleton => types::CYTOSKELETON,
                Role::Bilayer | Role::Combined => types::BILAYER,
            };
            let frozen = fixed.binary_search(&(k as u32)).is_ok();
            let v = if frozen { Vec3::zeros() } else { velocities[k] };
            initial.push(Particle { x, v, kind, id: k as u32 + FIRST_ID, molecule: 1, frozen });
        }
        if let Some(f) = fluid {
            let spec = FluidFill {
                density: f.density,
                shell: FLUID_SHELL,
                inner_type: types::INNER,
                outer_type: types::OUTER,
                kbt,
                first_id: nmembrane as u32 + FIRST_ID,
                seed: scene.seed as u64 + 1,
            };
            let particles = fill(&sim_box, &membrane, &membrane.positions, &masses, &spec).map_err(SceneError::engine)?;
            particles.into_iter().for_each(|p| initial.push(Particle { molecule: 0, ..p }));
        }
        // Without a fluid there is nothing to freeze beyond the walls.
        if let (Some(w), Some(f)) = (&walls, fluid) {
            let channel = w.channel(&sim_box)?;
            let layers = WallLayers {
                thickness: w.layer,
                rc: f.cutoff,
                density: f.density,
                kind: types::WALL,
                seed: scene.seed as u64 + 2,
                // The fill is random: give the layers the fluid's structure.
                equilibrate: Some(LayerFluid { repulsion: f.repulsion, s: f.s, kbt }),
            };
            freeze_wall_layers(&mut initial, &sim_box, &channel, &layers).map_err(SceneError::engine)?;
            // Layers lose and gain particles: fluid and wall ids follow the membrane's again.
            for (i, id) in initial.ids.iter_mut().enumerate().skip(nmembrane) {
                *id = i as u32 + FIRST_ID;
            }
        }
        Ok(Model {
            scene: scene.clone(),
            source: sourced.source.clone(),
            units,
            shape,
            kind,
            membrane,
            params,
            terms,
            sim_box,
            fluid,
            walls,
            dpd,
            fixed,
            load,
            protocol,
            initial,
        })
    }

    /// Membrane particles (ids `0..n`).
    pub fn nmembrane(&self) -> usize {
        self.membrane.positions.len()
    }

    /// Model length per µm.
    pub fn per_um(&self) -> f64 {
        1e-6 / self.units.scale(Quantity::Length)
    }
}

/// The membrane terms of Table S1 for the experiment (a term it calls independent is off).
pub fn terms_of(experiment: &Experiment, kind: CellKind) -> MembraneTerms {
    let two = kind == CellKind::TwoComponent;
    let elastic = MembraneTerms {
        springs: true,
        area_repulsion: true,
        bending: true,
        local_area: true,
        global_area: !two,
        volume: true,
        coupling_elastic: two,
        ..MembraneTerms::none()
    };
    match experiment {
        Experiment::Stretching { .. } | Experiment::Micropipette { .. } | Experiment::Fluctuations { .. } => elastic,
        Experiment::TankTreading { .. } => MembraneTerms { coupling_dissipative: two, viscosity: true, ..elastic },
        Experiment::ChannelFlow { .. } => MembraneTerms { coupling_breaking: two, coupling_dissipative: two, ..elastic },
    }
}

/// The DPD table: fluid–fluid repulsion and friction, friction between fluid and membrane,
/// wall particles as plasma; membrane–membrane pairs inert (the bonded terms hold the cell).
fn pair_table(fluid: Option<Fluid>, kbt: f64) -> Result<Dpd, crate::kernels::KernelError> {
    use types::*;
    let inert = DpdCoeffs { a: 0.0, gamma: 0.0, rc: 1.0, s: 0.25 };
    let Some(f) = fluid else {
        let pairs: Vec<(usize, usize, DpdCoeffs)> =
            (0..COUNT as usize).flat_map(|i| (i..COUNT as usize).map(move |j| (i, j, inert))).collect();
        return Dpd::new(kbt, COUNT as usize, &pairs);
    };
    let c = |a, gamma| DpdCoeffs { a, gamma, rc: f.cutoff, s: f.s };
    let fluid_gamma = |i: u32, j: u32| match (i.min(j), i.max(j)) {
        (INNER, INNER) => f.gamma_inner,
        (INNER, _) => 0.5 * (f.gamma_inner + f.gamma_outer),
        _ => f.gamma_outer,
    };
    let mut pairs = Vec::new();
    for i in 0..COUNT {
        for j in i..COUNT {
            let membrane = |t: u32| t == BILAYER || t == CYTOSKELETON;
            let coeffs = match (membrane(i), membrane(j), i == WALL && j == WALL) {
                (true, true, _) | (_, _, true) => inert,
                (true, false, _) | (false, true, _) => {
                    if i == WALL || j == WALL {
                        inert
                    } else {
                        c(0.0, f.gamma_membrane)
                    }
                }
                (false, false, _) => c(f.repulsion, fluid_gamma(i, j)),
            };
            pairs.push((i as usize, j as usize, coeffs));
        }
    }
    Dpd::new(kbt, COUNT as usize, &pairs)
}

fn load_and_protocol(
    sourced: &SourcedScene,
    membrane: &Membrane,
    kind: CellKind,
    units: &Units,
    per_um: f64,
) -> Result<(Load, Protocol), SceneError> {
    let nv = match kind {
        CellKind::TwoComponent => membrane.positions.len() / 2,
        CellKind::OneComponent => membrane.positions.len(),
    };
    // The surface the loads act on: the bilayer (or the single network).
    let x = &membrane.positions[..nv];
    let scene = &sourced.scene;
    let run = &scene.run;
    let dynamics = || Protocol::Dynamics { dt: run.dt.unwrap_or_default(), steps: run.steps.unwrap_or_default() };
    let quasi = |stages| Protocol::QuasiStatic { stages, minimize: run.minimize.expect("validated") };
    Ok(match &scene.experiment {
        Experiment::Stretching { forces, patch_diameter } => {
            let extreme = |sign: f64| (0..nv).max_by(|&a, &b| (sign * x[a].x).total_cmp(&(sign * x[b].x)).then(b.cmp(&a))).unwrap();
            // The bead covers the bilayer vertices within its radius of the tip. On a
            // two-component cell it pulls their cytoskeleton partners: the bilayer's edges carry
            // no springs, so a force on bilayer vertices shears its mesh until triangles fold (at
            // 25 pN, also with the force split between the networks), while the beads bind the
            // cytoskeleton through transmembrane proteins.
            let partner = match kind {
                CellKind::TwoComponent => nv,
                CellKind::OneComponent => 0,
            };
            let patch = |sign: f64| -> Vec<u32> {
                let tip = x[extreme(sign)];
                (0..nv).filter(|&k| (x[k] - tip).norm() <= patch_diameter * per_um / 2.0).map(|k| (k + partner) as u32).collect()
            };
            let (minus, plus) = (patch(-1.0), patch(1.0));
            // Beads that share vertices pull them both ways: the forces cancel there and the
            // cell is stretched by less than the scene says.
            if let Some(shared) = minus.iter().find(|k| plus.contains(k)) {
                let length = (x[extreme(1.0)].x - x[extreme(-1.0)].x) / per_um;
                return Err(sourced.invalid(
                    "experiment.patch_diameter",
                    format!(
                        "{patch_diameter} µm: the two bead patches share atoms (atom {} among them) on a cell {length:.3} µm long; their forces would cancel there. Use a diameter well below the cell's length",
                        shared + FIRST_ID
                    ),
                ));
            }
            let stages = forces
                .iter()
                .map(|&f| Stage {
                    label: format!("F = {f} pN"),
                    volume_ratio: 1.0,
                    load: units.to_model(Quantity::Force, f * 1e-12),
                    load_physical: f,
                })
                .collect();
            (Load::Patches { minus, plus }, quasi(stages))
        }
        Experiment::Micropipette { pipette_radius, pressures, swelling, .. } => {
            let radius = pipette_radius * per_um;
            let (rim, contact_range) = (PIPETTE_RIM_PER_RADIUS * radius, PIPETTE_CONTACT_RANGE_PER_RADIUS * radius);
            let centre = x.iter().sum::<Vec3>() / nv as f64;
            // The pipette along +x holds a part of the rim; one as wide as the cell across
            // (y, z) would swallow it whole.
            let across = |a: usize| x.iter().map(|p| p[a]).fold(f64::NEG_INFINITY, f64::max) - x.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min);
            let half_width = across(1).max(across(2)) / 2.0;
            if radius >= half_width {
                return Err(sourced.invalid(
                    "experiment.pipette_radius",
                    format!("{pipette_radius} µm is not narrower than the cell, whose half-width across the pipette's axis is {:.3} µm", half_width / per_um),
                ));
            }
            let mouth_x = sealing_mouth(x, &centre, radius, rim, contact_range).ok_or_else(|| {
                SceneError::Engine(format!("micropipette: no bilayer vertex lies near the glass of a pipette of radius {pipette_radius} µm on the cell's axis"))
            })?;
            let stages = pressures
                .iter()
                .map(|&p| Stage {
                    label: format!("ΔP = {p} Pa"),
                    volume_ratio: *swelling,
                    load: units.to_model(Quantity::Pressure, p),
                    load_physical: p,
                })
                .collect();
            let load = Load::Pipette {
                mouth: Vec3::new(mouth_x, centre.y, centre.z),
                axis: Vector3::x(),
                radius,
                rim,
                contact_stiffness: PIPETTE_CONTACT_STIFFNESS,
                contact_range,
            };
            (load, quasi(stages))
        }
        Experiment::Fluctuations { .. } | Experiment::TankTreading { .. } | Experiment::ChannelFlow { .. } => (Load::None, dynamics()),
    })
}

/// The hypotonic swelling of the micropipette scene (docs/scenes.md, micropipette: the cell is inflated
/// from the biconcave shape, V0 raised gradually): one FIRE 2.0 minimisation of the membrane alone
/// (no fluid, no pipette) per stage, its target volume raised in equal steps to
/// `swelling` V0, with the scene's stopping criteria. The reference geometry stays the
/// stress-free biconcave shape; returns the swollen positions (membrane ids), both networks
/// of a two-component cell where they settled.
#[allow(clippy::too_many_arguments)]
fn swell(
    membrane: &Membrane,
    params: &CellParams,
    terms: MembraneTerms,
    sim_box: &SimBox,
    dpd: &Dpd,
    swelling: f64,
    stages: u32,
    spec: &MinimizeSpec,
) -> Result<Vec<Vec3>, SceneError> {
    let mut x = membrane.positions.clone();
    let fire = spec.fire();
    let stop = StopCriteria { etol: spec.etol, ftol: spec.ftol, max_iterations: spec.maxiter };
    for k in 1..=stages {
        let ratio = 1.0 + (swelling - 1.0) * k as f64 / stages as f64;
        let mut state = State::new(vec![MASS; types::COUNT as usize]);
        for (id, &p) in x.iter().enumerate() {
            let kind = if membrane.role[id] == Role::Cytoskeleton { types::CYTOSKELETON } else { types::BILAYER };
            state.push(Particle { x: p, v: Vec3::zeros(), kind, id: id as u32, molecule: 1, frozen: false });
        }
        let settings = Settings { dt: FIRE_DT0, threads: 1, ..Settings::default() };
        let mut sim = Simulation::new(state, *sim_box, dpd.clone(), settings).map_err(SceneError::engine)?;
        let mut forces = MembraneForces::new(membrane, params.two(), params.one(), terms, 0).map_err(SceneError::engine)?;
        forces.set_volume_ratio(ratio).map_err(SceneError::engine)?;
        sim.add_contribution(Box::new(forces)).map_err(SceneError::engine)?;
        minimize_fire2(&mut sim, &fire, FIRE_DT0, &stop, |_| {})
            .map_err(|e| {
                // Any failure of a compressively prestressed swelling is its fold (tests/scene.rs).
                let hint = if e.is_fold() { super::hints::after(&e, &terms, params) } else { super::hints::prestress(params).to_string() };
                SceneError::Engine(format!("swelling to V/V0 = {ratio:.3} (stage {k} of {stages}): {e}{hint}"))
            })?;
        let s = sim.state();
        for i in 0..s.len() {
            x[s.ids[i] as usize] = s.unwrapped(sim.sim_box(), i);
        }
    }
    Ok(x)
}

/// The x of the mouth of a pipette along +x on the axis through `centre` whose glass seals on
/// the bilayer `x`: the nearest position to the cell at which no vertex is closer than the
/// contact range `δ` to the glass, so the rounded mouth just touches the membrane without
/// force and the cap within `r < Rp` bulges into the opening. A vertex at radial distance `r`
/// is within `rim + δ` of the mouth's skeleton circle (radius `Rc = Rp + rim` in the mouth
/// plane) only if `|r − Rc| < rim + δ`; it then keeps the distance `δ` from the glass while
/// the mouth is at least `√((rim + δ)² − (r − Rc)²)` beyond it. Vertices farther from the
/// circle pass into the opening or outside the wall and set no bound. `None` when no vertex
/// sets one.
fn sealing_mouth(x: &[Vec3], centre: &Vec3, radius: f64, rim: f64, range: f64) -> Option<f64> {
    let (skeleton, reach) = (radius + rim, rim + range);
    x.iter()
        .filter_map(|p| {
            let off = (p.y - centre.y).hypot(p.z - centre.z) - skeleton;
            (off.abs() < reach).then(|| p.x + (reach * reach - off * off).sqrt())
        })
        .reduce(f64::max)
}
