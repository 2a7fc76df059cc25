//! The scene file: what a user writes, in physical units, field by field (docs/scenes.md).
//!
//! Every table rejects unknown fields, so a misspelt key is an error, not a silent default.
//! Units are those named in each field's comment; the model units they become are derived in
//! [`super::model`] from the `[units]` match.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name: the deck is `in.<name>`, the data file `<name>.data`.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Seed of every random number of the scene (fluid placement, velocities, noise).
    #[serde(default = "default_seed")]
    pub seed: u32,
    pub cell: CellSpec,
    #[serde(default)]
    pub units: UnitsSpec,
    pub domain: DomainSpec,
    /// DPD solvent; absent for the quasi-static scenes.
    #[serde(default)]
    pub fluid: Option<FluidSpec>,
    pub experiment: Experiment,
    pub run: RunSpec,
}

fn default_seed() -> u32 {
    1
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellModel {
    /// Bilayer plus cytoskeleton, coupled (the paper's model).
    TwoComponent,
    /// One network with all terms (Fedosov 2010), for comparison.
    OneComponent,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CytoskeletonLaw {
    /// WLC+POW springs, stress-free at the reference shape.
    StressFree,
    /// WLC springs plus C/A, under the mean tension `prestress`.
    Prestressed,
}

/// The cell: mesh and physical parameters (Table S1 defaults).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Vertices per network of the generated biconcave mesh (Evans–Fung, D0 = 7.82 µm).
    #[serde(default)]
    pub nv: Option<usize>,
    /// Or a user mesh (OFF or OBJ, lengths in µm), relative to the scene file.
    #[serde(default)]
    pub mesh: Option<PathBuf>,
    #[serde(default = "default_model")]
    pub model: CellModel,
    #[serde(default = "default_law")]
    pub cytoskeleton: CytoskeletonLaw,
    /// Mean isotropic tension of a prestressed cytoskeleton at rest (pN/µm; negative is
    /// compressive). Only with `cytoskeleton = "prestressed"`.
    #[serde(default)]
    pub prestress: Option<f64>,
    /// µs (pN/µm), or a Table S2 preset name: "default", "healthy-37", "healthy-41",
    /// "ring-37", "ring-41".
    #[serde(default)]
    pub shear_modulus: Option<ShearModulus>,
    /// kc (J).
    #[serde(default)]
    pub bending_modulus: Option<f64>,
    /// kbs per connection (pN/µm).
    #[serde(default)]
    pub coupling_stiffness: Option<f64>,
    /// σbs: a connection breaks when kbs·d exceeds it (pN). Only where connections break.
    #[serde(default)]
    pub coupling_strength: Option<f64>,
    /// fbs = cbs per connection (pN·s/µm). Only where Table S1 does not call it independent.
    #[serde(default)]
    pub coupling_friction: Option<f64>,
    /// ηs and ηb (Pa·s, the paper's 3-D-like values). Only where the physics is dynamic.
    #[serde(default)]
    pub cytoskeleton_viscosity: Option<f64>,
    #[serde(default)]
    pub bilayer_viscosity: Option<f64>,
    /// Local area and volume constraint constants kl, kv (model units, Table S1: 5000).
    #[serde(default)]
    pub kl: Option<f64>,
    #[serde(default)]
    pub kv: Option<f64>,
    /// Centre of the cell (µm); the default is the centre of the box, or of the fluid gap
    /// above the bottom wall for cells resting on it.
    #[serde(default)]
    pub centre: Option<[f64; 3]>,
    /// Rotation of the cell about the y axis (degrees); 0 keeps its axis of symmetry along z.
    #[serde(default)]
    pub tilt: f64,
    /// The largest angle between the normals of adjacent bilayer triangles (degrees, in
    /// (0, 180]; 180 turns the check off): beyond it the membrane has folded and the run stops.
    /// Coarse meshes have larger angles at rest (a tetrahedron 109.5° to 125°).
    #[serde(default = "default_fold_limit")]
    pub fold_limit_deg: f64,
}

/// The fold limit of `cell.fold_limit_deg` unless the scene sets one (degrees).
pub const DEFAULT_FOLD_LIMIT_DEG: f64 = 120.0;

fn default_fold_limit() -> f64 {
    DEFAULT_FOLD_LIMIT_DEG
}

fn default_model() -> CellModel {
    CellModel::TwoComponent
}
fn default_law() -> CytoskeletonLaw {
    CytoskeletonLaw::StressFree
}

/// A shear modulus, as a number (pN/µm) or a Table S2 preset name.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ShearModulus {
    Value(f64),
    Preset(String),
}

/// The matched quantities of the unit conversion (eqs. S19–S27). Default: the paper's
/// tank-treading match, D0 = 7.82 (7.82 µm), µ = 12.125 (4.725 pN/µm), η = 1.8 (6 mPa·s).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsSpec {
    /// Cell diameter in model units and in µm.
    pub diameter_model: f64,
    pub diameter: f64,
    /// Shear modulus in model units and in pN/µm.
    pub shear_modulus_model: f64,
    pub shear_modulus: f64,
    /// Viscosity in model units and in Pa·s.
    pub viscosity_model: f64,
    pub viscosity: f64,
    /// Temperature (K).
    pub temperature: f64,
}

impl Default for UnitsSpec {
    fn default() -> Self {
        let m = crate::model::units::UnitMatch::paper_tank_treading();
        UnitsSpec {
            diameter_model: m.diameter_model,
            diameter: m.diameter_si * 1e6,
            shear_modulus_model: m.shear_modulus_model,
            shear_modulus: m.shear_modulus_si * 1e6,
            viscosity_model: m.viscosity_model,
            viscosity: m.viscosity_si,
            temperature: m.temperature,
        }
    }
}

/// The simulation box.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Edge lengths (µm). Periodic in x and y; periodic in z unless the experiment has walls
    /// (tank-treading, channel-flow), which then sit at z = 0 and z = size[2].
    pub size: [f64; 3],
}

/// The DPD solvent, in model units (its viscosity in physical units follows from the
/// measurement of `rbc viscosity`; docs/viscosity.md).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Number density ρ.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Conservative repulsion a between fluid particles; default 75 kBT/ρ (Groot & Warren).
    #[serde(default)]
    pub repulsion: Option<f64>,
    /// Dissipative coefficients of the plasma (outside the cell) and the cytosol (inside).
    pub gamma_outer: f64,
    pub gamma_inner: f64,
    /// Friction between fluid and membrane particles.
    #[serde(default = "default_membrane_gamma")]
    pub gamma_membrane: f64,
    /// Exponent of the random weight, ω_R = (1 − r/rc)^s.
    #[serde(default = "default_s")]
    pub s: f64,
    /// Cut-off rc (model lengths).
    #[serde(default = "default_rc")]
    pub cutoff: f64,
    /// The measured shear viscosity of the outer fluid's set (model units, `rbc viscosity` at
    /// the scene's a, γ_outer, s, ρ and kBT); the fluid regime uses it (docs/regime.md).
    #[serde(default)]
    pub viscosity_outer: Option<f64>,
}

fn default_density() -> f64 {
    3.0
}
fn default_membrane_gamma() -> f64 {
    4.5
}
fn default_s() -> f64 {
    0.25
}
fn default_rc() -> f64 {
    1.0
}

/// The experiment: its load and what it measures.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Experiment {
    /// Optical tweezers: opposite forces on two vertex patches at the ends of the cell's x
    /// axis, quasi-static (one minimisation per force).
    Stretching {
        /// Total force on each patch (pN), one minimisation per value.
        forces: Vec<f64>,
        /// Diameter of each bead contact patch (µm).
        #[serde(default = "default_patch")]
        patch_diameter: f64,
    },
    /// Micropipette aspiration: a rigid pipette on the cell's rim along +x, suction
    /// pressure stepped, quasi-static.
    Micropipette {
        /// Inner radius Rp (µm).
        pipette_radius: f64,
        /// Suction pressures ΔP (Pa), one minimisation per value.
        pressures: Vec<f64>,
        /// Hypotonic swelling before aspiration: the target volume as a multiple of the
        /// biconcave V0, reached in `swelling_stages` minimisations.
        #[serde(default = "default_swelling")]
        swelling: f64,
        #[serde(default = "default_swelling_stages")]
        swelling_stages: u32,
    },
    /// Thermal fluctuations of a cell adhering to the substrate, in fluid.
    Fluctuations {
        /// Fraction of the vertices at the bottom that are held fixed (the paper: 13 %).
        #[serde(default = "default_fixed_fraction")]
        fixed_fraction: f64,
        /// Radius about the axis within which the top surface's height is sampled (µm).
        #[serde(default = "default_sample_radius")]
        sample_radius: f64,
    },
    /// Linear shear flow between two walls moving in opposite x directions.
    TankTreading {
        /// Shear rate γ̇ (1/s).
        shear_rate: f64,
    },
    /// Pressure-driven flow over a cell attached to the bottom wall.
    ChannelFlow {
        /// Wall shear stress τw (Pa; 0.15 Pa = 1.5 dyn/cm²).
        wall_shear_stress: f64,
        /// How the cell is attached to the bottom wall.
        attachment: Attachment,
    },
}

fn default_patch() -> f64 {
    2.0
}
fn default_swelling() -> f64 {
    1.2
}
fn default_swelling_stages() -> u32 {
    4
}
fn default_fixed_fraction() -> f64 {
    0.13
}
fn default_sample_radius() -> f64 {
    3.0
}

/// The attachment of the channel-flow cell: bilayer vertices held fixed.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Attachment {
    /// The two lowest vertices nearest the ends of a line along the flow (µm).
    Line { length: f64 },
    /// The lowest vertices within a disc of this diameter (µm).
    Disc { diameter: f64 },
}

/// How the scene is run.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Timestep (model time units τ'; `rbc units` prints τ' in seconds). Dynamic scenes.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Steps to run. Dynamic scenes.
    #[serde(default)]
    pub steps: Option<u64>,
    /// Minimisation of each stage. Quasi-static scenes.
    #[serde(default)]
    pub minimize: Option<MinimizeSpec>,
    /// Thermo (and observable) output every this many steps or iterations.
    #[serde(default = "default_thermo")]
    pub thermo_every: u64,
    /// Trajectory frame every this many steps (or one per stage when quasi-static).
    #[serde(default = "default_dump")]
    pub dump_every: u64,
    /// Runs a flow scene outside the fluid regime (Re, Ma or ηγ̇/K over 0.1): the reason,
    /// repeated in the summary and the deck header (docs/regime.md).
    #[serde(default)]
    pub allow_regime: Option<String>,
    /// Steps run before the first sample of a dynamic scene (the relaxation stage: the start
    /// shape and the fluid settle, unobserved); a multiple of `thermo_every` and `dump_every`.
    #[serde(default)]
    pub equilibrate: u64,
}

fn default_thermo() -> u64 {
    100
}
fn default_dump() -> u64 {
    1000
}

/// LAMMPS's `minimize etol ftol maxiter` (the engine's FIRE uses the same criteria), and the
/// FIRE 2.0 step controls LAMMPS's `min_modify` sets (docs/quasistatic.md says how the
/// defaults were chosen).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MinimizeSpec {
    #[serde(default)]
    pub etol: f64,
    /// Largest force on a vertex (model force units).
    pub ftol: f64,
    pub maxiter: u64,
    /// Largest move of a coordinate in one FIRE step (model lengths; `min_modify dmax`).
    #[serde(default = "default_dmax")]
    pub dmax: f64,
    /// Largest FIRE timestep, in multiples of the initial one (`min_modify tmax`).
    #[serde(default = "default_tmax")]
    pub tmax: f64,
    /// The native engine's minimiser. The deck always runs FIRE 2.0 (LAMMPS has no L-BFGS).
    #[serde(default)]
    pub method: MinimizeMethod,
    /// L-BFGS correction pairs kept (method = "lbfgs").
    #[serde(default = "default_memory")]
    pub memory: usize,
}

/// Which minimiser the native engine runs (docs/quasistatic.md compares them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MinimizeMethod {
    /// FIRE 2.0, step for step as LAMMPS's `min_style fire`: `rbc check` compares the paths.
    #[default]
    Fire,
    /// L-BFGS with a backtracking line search: every force must derive from an energy (no
    /// micropipette suction); `rbc check` compares the converged end shapes with LAMMPS's FIRE.
    Lbfgs,
}

impl MinimizeMethod {
    pub fn name(self) -> &'static str {
        match self {
            MinimizeMethod::Fire => "FIRE 2.0",
            MinimizeMethod::Lbfgs => "L-BFGS",
        }
    }
}

/// L-BFGS memory unless the scene says otherwise (docs/quasistatic.md).
pub const DEFAULT_LBFGS_MEMORY: usize = 10;

fn default_memory() -> usize {
    DEFAULT_LBFGS_MEMORY
}

/// FIRE's `dmax` unless the scene says otherwise (LAMMPS's default; it never limits a step of
/// the built-in scenes).
pub const DEFAULT_DMAX: f64 = 0.1;
/// FIRE's `tmax` unless the scene says otherwise (LAMMPS's default). The stretching scene sets
/// 5: with 10 the grown step exceeds what the stiff modes of a cell under 100 pN or more allow
/// and FIRE restarts uphill until it gives up (docs/quasistatic.md). It is not the default
/// because the swelling of a prestressed Nv = 500 cell (−15 pN/µm) folds with 5 and holds
/// with 10 (tests/scene.rs).
pub const DEFAULT_TMAX: f64 = 10.0;

fn default_dmax() -> f64 {
    DEFAULT_DMAX
}
fn default_tmax() -> f64 {
    DEFAULT_TMAX
}

impl MinimizeSpec {
    /// The FIRE 2.0 parameters of this spec: LAMMPS's defaults but `dmax` and `tmax` (the
    /// limit of 2000 uphill restarts stays: LAMMPS 2025 no longer lets `min_modify` change it).
    pub fn fire(&self) -> crate::engine::fire2::Fire2 {
        crate::engine::fire2::Fire2 { dmax: self.dmax, tmax: self.tmax, ..crate::engine::fire2::Fire2::lammps() }
    }

    /// The L-BFGS parameters of this spec: `memory` pairs, and FIRE's `dmax` as the largest
    /// move of a coordinate in one iteration.
    pub fn lbfgs(&self) -> crate::engine::lbfgs::Lbfgs {
        crate::engine::lbfgs::Lbfgs { memory: self.memory, max_step: self.dmax }
    }
}

impl UnitsSpec {
    /// The matched quantities in SI (what [`crate::model::units::Units::new`] takes), for
    /// conversions before a model is built (`rbc sweep --time`).
    pub fn unit_match(&self) -> crate::model::units::UnitMatch {
        crate::model::units::UnitMatch {
            diameter_model: self.diameter_model,
            diameter_si: self.diameter * 1e-6,
            shear_modulus_model: self.shear_modulus_model,
            shear_modulus_si: self.shear_modulus * crate::model::units::PN_PER_UM,
            viscosity_model: self.viscosity_model,
            viscosity_si: self.viscosity,
            temperature: self.temperature,
        }
    }
}
