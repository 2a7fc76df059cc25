//! The LAMMPS deck of a scene: from a [`Model`], the data file (every particle of
//! [`Model::initial`] with its velocity, the topology of the terms present, the reference
//! positions and the coupling state), one input deck that loads the plugin and runs the whole
//! protocol, and a parameter report (docs/deck.md describes them).
//!
//! A deck holds exactly the terms of [`Model::terms`]: each maps to one LAMMPS style,
//!
//! | term | style |
//! |---|---|
//! | springs | `bond_style rbc/wlcpow` on the cytoskeleton edges (or the one-component network); WLC only (`n = none`) for the prestressed network |
//! | C/A repulsion (prestressed network) | `angle_style rbc/area` on the cytoskeleton triangles (angle type 2), C per triangle (`prestress f T`) |
//! | viscosity | `bond_style rbc/visc` on the edges of every network (`hybrid` with springs) |
//! | bending | `dihedral_style rbc/bending` on the bilayer hinges |
//! | local area | `angle_style rbc/area` on the bilayer triangles |
//! | global area, volume | `fix rbc/volume` (always defined: it reports the cell's A and V) |
//! | coupling (elastic, breaking, dissipative) | `fix rbc/coupling` |
//! | fluid | `pair_style rbc/dpd` with the model's pair table |
//!
//! so that a deck with one term switched on (`rbc check`) compares that term alone with the
//! native engine. Numbers are written in Rust's shortest round-trip form, so LAMMPS reads back
//! exactly the positions, velocities and parameters of the model, and the files depend on
//! nothing but the model (no dates, no paths): regenerating gives the same bytes.

use crate::engine::membrane::{MembraneReport, MembraneTerms};
use crate::kernels::coupling::Reaction;
use crate::model::cell::CellKind;
use crate::model::params::Repulsion;
use crate::model::units::{g, Quantity, ZERO_CELSIUS};
use crate::scene::model::{types, FIRE_DT0, FIRST_ID, MASS};
use crate::scene::spec::MinimizeMethod;
use crate::scene::stability::{largest_stable_timestep, ViscousNetwork};
use crate::scene::{CellParams, Load, Model, Protocol};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Neighbour-list skin (LAMMPS `neighbor SKIN bin`), the engine's default.
const SKIN: f64 = 0.3;
/// The per-atom columns of the dynamic decks' trajectory.
const DUMP_COLUMNS: &str = "id mol type x y z ix iy iz vx vy vz";

#[derive(Debug, Error)]
pub enum DeckError {
    /// The model holds something no style of the plugin can express.
    #[error("the LAMMPS deck cannot express {0}")]
    Unsupported(String),
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
}

/// What to write besides the scene itself.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeckOptions {
    /// Replaces the scene's step count (dynamic scenes) or caps the iterations of each
    /// minimisation (quasi-static scenes), e.g. for a short CI run.
    pub steps: Option<u64>,
    /// Stop after the setup's `run 0` (forces and thermo of the initial state), without the
    /// protocol.
    pub setup_only: bool,
    /// Apply the loads (and swelling target) of this quasi-static stage (0-based) before the
    /// setup's `run 0`, e.g. to compare a load's forces at step 0.
    pub setup_stage: Option<usize>,
}

/// A membrane energy that the deck's thermo output reports in its own column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnergyTerm {
    Springs,
    Bending,
    LocalArea,
    GlobalArea,
    Volume,
    Coupling,
    /// The prestressed network's C/A: the per-atom angle energies summed over the cytoskeleton
    /// (its triangles are the only angles on cytoskeleton atoms).
    AreaRepulsion,
    /// The local area term in a deck whose angle style also carries the C/A term (so that
    /// `eangle` holds both): the per-atom angle energies summed over the bilayer.
    BilayerLocalArea,
}

impl EnergyTerm {
    /// The column name in the thermo output (`thermo_modify colname`).
    pub fn column(self) -> &'static str {
        match self {
            EnergyTerm::Springs => "E_springs",
            EnergyTerm::Bending => "E_bending",
            EnergyTerm::LocalArea => "E_local_area",
            EnergyTerm::GlobalArea => "E_global_area",
            EnergyTerm::Volume => "E_volume",
            EnergyTerm::Coupling => "E_coupling",
            EnergyTerm::AreaRepulsion => "E_area_repulsion",
            EnergyTerm::BilayerLocalArea => "E_local_area",
        }
    }

    /// The same energy in the native engine's report.
    pub fn of(self, report: &MembraneReport) -> f64 {
        match self {
            EnergyTerm::Springs => report.springs,
            EnergyTerm::Bending => report.bending,
            EnergyTerm::LocalArea => report.local_area,
            EnergyTerm::GlobalArea => report.global_area,
            EnergyTerm::Volume => report.volume,
            EnergyTerm::Coupling => report.coupling,
            EnergyTerm::AreaRepulsion => report.area_repulsion,
            EnergyTerm::BilayerLocalArea => report.local_area,
        }
    }

    /// The LAMMPS thermo keyword that holds it.
    pub fn keyword(self) -> &'static str {
        match self {
            EnergyTerm::Springs => "ebond",
            EnergyTerm::Bending => "edihed",
            EnergyTerm::LocalArea => "eangle",
            EnergyTerm::GlobalArea => "f_shape[1][7]",
            EnergyTerm::Volume => "f_shape[1][8]",
            EnergyTerm::Coupling => "f_link",
            EnergyTerm::AreaRepulsion => "c_E_area_repulsion",
            EnergyTerm::BilayerLocalArea => "c_E_local_area",
        }
    }
}

/// Thermo columns of the cell's current area and volume.
pub const AREA_COLUMN: &str = "A_cell";
pub const VOLUME_COLUMN: &str = "V_cell";
/// The thermo keywords behind them (fix rbc/volume's array, every deck has it), and the count of
/// broken connections (fix rbc/coupling's vector, decks with coupling).
pub const AREA_KEYWORD: &str = "f_shape[1][2]";
pub const VOLUME_KEYWORD: &str = "f_shape[1][4]";
pub const BROKEN_KEYWORD: &str = "f_link[1]";
/// The fluid's thermal temperature, its flow removed (decks with fluid; scene::thermal), and
/// its thermo column.
pub const PECULIAR_KEYWORD: &str = "v_T_peculiar";
pub const PECULIAR_COLUMN: &str = "T_fluid_peculiar";

/// The three files of a scene's deck, as text.
#[derive(Debug, Clone, PartialEq)]
pub struct Deck {
    /// The scene name: the files are `<name>.data`, `in.<name>` and `params.md`.
    pub name: String,
    pub data: String,
    pub input: String,
    pub params: String,
    /// The energies the thermo output reports by term, in column order.
    pub energies: Vec<EnergyTerm>,
}

impl Deck {
    pub fn data_file(&self) -> String {
        format!("{}.data", self.name)
    }

    pub fn input_file(&self) -> String {
        format!("in.{}", self.name)
    }

    pub const PARAMS_FILE: &'static str = "params.md";

    /// Builds the deck of `model`.
    pub fn build(model: &Model, options: &DeckOptions) -> Result<Deck, DeckError> {
        let plan = Plan::new(model)?;
        let energies = plan.energies();
        Ok(Deck {
            name: model.scene.name.clone(),
            data: plan.data_file(),
            input: plan.input(options),
            params: plan.params_report(),
            energies,
        })
    }

    /// Writes the three files into `dir` (created if missing); returns their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, DeckError> {
        let io = |path: &Path, e: std::io::Error| DeckError::Io { path: path.to_path_buf(), message: e.to_string() };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let mut written = Vec::new();
        for (file, text) in [(self.data_file(), &self.data), (self.input_file(), &self.input), (Deck::PARAMS_FILE.to_string(), &self.params)] {
            let path = dir.join(file);
            std::fs::write(&path, text).map_err(|e| io(&path, e))?;
            written.push(path);
        }
        Ok(written)
    }
}

/// Shortest round-trip text of `x`: Rust's `{}` or `{:e}`, whichever is shorter.
pub fn num(x: f64) -> String {
    let plain = format!("{x}");
    let sci = format!("{x:e}");
    if sci.len() < plain.len() {
        sci
    } else {
        plain
    }
}

/// Atom ids (1-based) as LAMMPS `group id` ranges `a:b`, wrapped into `&`-continued lines.
fn id_ranges(ids: &[u32]) -> String {
    let mut sorted: Vec<u32> = ids.iter().map(|i| i + 1).collect();
    sorted.sort_unstable();
    sorted.dedup();
    let mut items = Vec::new();
    let mut k = 0;
    while k < sorted.len() {
        let start = sorted[k];
        while k + 1 < sorted.len() && sorted[k + 1] == sorted[k] + 1 {
            k += 1;
        }
        items.push(if sorted[k] == start { start.to_string() } else { format!("{start}:{}", sorted[k]) });
        k += 1;
    }
    let mut out = String::new();
    let mut line = 0;
    for item in items {
        if line > 80 {
            out.push_str(" &\n   ");
            line = 0;
        }
        out.push(' ');
        out.push_str(&item);
        line += item.len() + 1;
    }
    out
}

/// A bond type of the deck: which style, on which edges.
struct BondType {
    comment: &'static str,
    style: BondStyle,
    edges: Vec<[u32; 2]>,
}

#[derive(Clone, Copy)]
enum BondStyle {
    Spring,
    /// Viscosity with (γT, γC) variable names.
    Viscosity(&'static str, &'static str),
}

/// One `variable NAME index VALUE # COMMENT` line.
struct Variable {
    name: String,
    value: f64,
    /// The value as written: shortest round-trip, or a plain integer for counts.
    text: String,
    comment: String,
}

/// Everything the three files are written from, decided once.
struct Plan<'a> {
    model: &'a Model,
    terms: MembraneTerms,
    two: bool,
    bonds: Vec<BondType>,
    /// The surface network's triangles (bilayer, or the one-component network): angle type 1.
    triangles: &'a [[u32; 3]],
    /// The prestressed network's cytoskeleton triangles with their C/A term: angle type 2
    /// (empty without the term).
    repulsion_triangles: &'a [[u32; 3]],
    /// The cytoskeleton is the prestressed WLC + C/A network (`Repulsion::Area`).
    prestressed: bool,
    dihedrals: &'a [[u32; 4]],
    /// Named parameters, in deck order.
    variables: Vec<Variable>,
    ghost: f64,
}

impl<'a> Plan<'a> {
    fn new(model: &'a Model) -> Result<Plan<'a>, DeckError> {
        let t = model.terms;
        let m = &model.membrane;
        let two = model.kind == CellKind::TwoComponent;
        if m.cells.len() != 1 {
            return Err(DeckError::Unsupported(format!("{} cells (the deck reports one cell's area and volume)", m.cells.len())));
        }
        let network = match &model.params {
            CellParams::Two(p) => &p.cytoskeleton,
            CellParams::One(p) => &p.network,
        };
        let prestressed = network.repulsion != Repulsion::Power;
        if prestressed && !two {
            return Err(DeckError::Unsupported("a C/A repulsion on a one-component network".into()));
        }
        if t.coupling_dissipative && !t.coupling_elastic && two {
            return Err(DeckError::Unsupported(
                "coupling friction without the elastic coupling: fix rbc/coupling needs kbs > 0".into(),
            ));
        }
        let (springs_net, surface) = if two { (&m.cytoskeleton, &m.bilayer) } else { (&m.combined, &m.combined) };
        let mut bonds = Vec::new();
        if t.springs {
            bonds.push(BondType {
                comment: if two { "cytoskeleton springs" } else { "network springs" },
                style: BondStyle::Spring,
                edges: springs_net.edges.clone(),
            });
        }
        if t.viscosity {
            if two {
                bonds.push(BondType {
                    comment: "cytoskeleton viscosity",
                    style: BondStyle::Viscosity("gammaT_s", "gammaC_s"),
                    edges: m.cytoskeleton.edges.clone(),
                });
                bonds.push(BondType {
                    comment: "bilayer viscosity",
                    style: BondStyle::Viscosity("gammaT_b", "gammaC_b"),
                    edges: m.bilayer.edges.clone(),
                });
            } else {
                bonds.push(BondType {
                    comment: "network viscosity",
                    style: BondStyle::Viscosity("gammaT", "gammaC"),
                    edges: m.combined.edges.clone(),
                });
            }
        }
        // Ghost atoms must cover a spring at full extension, the coupling's search patch (three
        // bilayer edges around the search centre) and the pair cut-off, plus the skin.
        let max_l0 = springs_net.edge_l0.iter().chain(&surface.edge_l0).fold(0.0f64, |a, &b| a.max(b));
        let pair_cut = model.fluid.map_or(0.0, |f| f.cutoff);
        let reach = (max_l0 / network.x0).max(4.0 * max_l0).max(pair_cut) + SKIN;
        let ghost = (reach * 100.0).ceil() / 100.0;
        let mut plan = Plan {
            model,
            terms: t,
            two,
            bonds,
            triangles: &surface.triangles,
            repulsion_triangles: if prestressed && t.area_repulsion { &m.cytoskeleton.triangles } else { &[] },
            prestressed,
            dihedrals: &surface.dihedrals,
            variables: Vec::new(),
            ghost,
        };
        plan.variables = plan.parameters();
        Ok(plan)
    }

    fn energies(&self) -> Vec<EnergyTerm> {
        let t = &self.terms;
        let mut e = Vec::new();
        let repulsion = self.area_repulsion();
        let present = [
            (t.springs, EnergyTerm::Springs),
            (repulsion, EnergyTerm::AreaRepulsion),
            (t.bending, EnergyTerm::Bending),
            (t.local_area && !repulsion, EnergyTerm::LocalArea),
            (t.local_area && repulsion, EnergyTerm::BilayerLocalArea),
            (self.global_ka().is_some(), EnergyTerm::GlobalArea),
            (t.volume, EnergyTerm::Volume),
            (self.two && t.coupling_elastic, EnergyTerm::Coupling),
        ];
        for (on, term) in present {
            if on {
                e.push(term);
            }
        }
        e
    }

    /// Whether the deck has the prestressed network's C/A term (angle type 2).
    fn area_repulsion(&self) -> bool {
        !self.repulsion_triangles.is_empty()
    }

    /// ka of the global area term, where the model has one.
    fn global_ka(&self) -> Option<f64> {
        if !self.terms.global_area {
            return None;
        }
        match &self.model.params {
            CellParams::Two(_) => self.terms.bilayer_ka,
            CellParams::One(p) => Some(p.ka),
        }
    }

    fn kbt(&self) -> f64 {
        self.model.params.kbt()
    }

    /// The deck's `variable` lines: every model parameter of the terms present.
    fn parameters(&self) -> Vec<Variable> {
        let model = self.model;
        let u = &model.units;
        let t = &self.terms;
        let mut v: Vec<Variable> = Vec::new();
        let mut add = |name: &str, value: f64, comment: String| {
            // Counts, steps and seeds must reach LAMMPS as integers ("1e5" is no integer there).
            let integer = matches!(name, "seed" | "n" | "steps" | "maxiter" | "thermo_every" | "dump_every" | "T_bins" | "T_fluid_bins");
            let text = if integer { format!("{}", value as u64) } else { num(value) };
            v.push(Variable { name: name.to_string(), value, text, comment })
        };
        let phys = |q: Quantity, x: f64, unit: &str, factor: f64| format!("{} {unit}", g(u.to_si(q, x) * factor));
        add("kBT", self.kbt(), format!("thermal energy, kB T at {} °C", g(u.matched.temperature - ZERO_CELSIUS)));
        add("seed", model.scene.seed as f64, "seed of every random force (DPD, viscosity, coupling)".into());
        let network = match &model.params {
            CellParams::Two(p) => &p.cytoskeleton,
            CellParams::One(p) => &p.network,
        };
        if t.springs {
            add("p", network.law.p, format!("persistence length, {}", phys(Quantity::Length, network.law.p, "nm", 1e9)));
            add("x0", network.x0, "l0/lm of every spring".into());
            if !self.prestressed {
                add("n", network.law.n as f64, "exponent of the POW repulsion".into());
            }
        }
        if let (true, Repulsion::Area { tension }) = (self.area_repulsion(), network.repulsion) {
            let f = network.rest_wlc_tension();
            add("f_wlc", f, format!("tension of every WLC spring at its l0, (kBT/p) W(x0), {}", phys(Quantity::Force, f, "pN", 1e12)));
            add("T_prestress", tension, format!("prestress T̄ of the cytoskeleton at rest, {}", phys(Quantity::Tension, tension, "pN/µm", 1e6)));
        }
        match &model.params {
            CellParams::Two(p) => {
                if t.bending {
                    add("kb", p.kb, format!("bending coefficient 2 kc/√3, {}", phys(Quantity::Energy, p.kb, "J", 1.0)));
                }
                if t.local_area {
                    add("kl", p.kl, "local area stiffness".into());
                }
                if let Some(ka) = self.global_ka() {
                    add("ka", ka, "global area stiffness".into());
                }
                if t.volume {
                    add("kv", p.kv, "volume stiffness".into());
                }
                if t.viscosity {
                    for (suffix, visc, what) in [("s", &p.cytoskeleton_viscosity, "cytoskeleton"), ("b", &p.bilayer_viscosity, "bilayer")] {
                        let eta = phys(Quantity::MembraneViscosity, visc.eta, "Pa·s·µm", 1e6);
                        add(&format!("gammaT_{suffix}"), visc.gamma_t, format!("{what} viscosity γT (η = {eta})"));
                        add(&format!("gammaC_{suffix}"), visc.gamma_c, format!("{what} viscosity γC"));
                    }
                }
                if t.coupling_elastic {
                    let c = &p.coupling;
                    add("kbs", c.kbs, format!("coupling spring, {}", phys(Quantity::SpringConstant, c.kbs, "pN/µm", 1e6)));
                    if t.coupling_breaking {
                        add("sigma_bs", c.sigma_bs, format!("coupling strength, {}", phys(Quantity::Force, c.sigma_bs, "pN", 1e12)));
                    }
                    if t.coupling_dissipative {
                        add("cbs", c.cbs, format!("coupling normal damping, {}", phys(Quantity::Friction, c.cbs, "pN·s/µm", 1e6)));
                        add("fbs", c.fbs, format!("coupling tangential friction, {}", phys(Quantity::Friction, c.fbs, "pN·s/µm", 1e6)));
                    }
                }
            }
            CellParams::One(p) => {
                if t.bending {
                    add("kb", p.kb, format!("bending coefficient 2 kc/√3, {}", phys(Quantity::Energy, p.kb, "J", 1.0)));
                }
                if t.local_area {
                    add("kd", p.kd, "local area stiffness".into());
                }
                if let Some(ka) = self.global_ka() {
                    add("ka", ka, "global area stiffness".into());
                }
                if t.volume {
                    add("kv", p.kv, "volume stiffness".into());
                }
                if t.viscosity {
                    add("gammaT", p.viscosity.gamma_t, "membrane viscosity γT".into());
                    add("gammaC", p.viscosity.gamma_c, "membrane viscosity γC".into());
                }
            }
        }
        if t.bending {
            // The scene's own number, not the model's radians: the plugin converts it as the scene does.
            add("fold_limit", model.scene.cell.fold_limit_deg, "largest angle between adjacent bilayer normals before a fold stops the run, degrees (cell.fold_limit_deg)".into());
        }
        if let Some(f) = model.fluid {
            add("rho", f.density, "fluid number density".into());
            add("rc", f.cutoff, "DPD cut-off".into());
            add("s", f.s, "exponent of the DPD random weight".into());
            add("a_fluid", f.repulsion, "DPD repulsion between fluid particles".into());
            add("gamma_out", f.gamma_outer, "DPD friction of the plasma (outside)".into());
            add("gamma_in", f.gamma_inner, "DPD friction of the cytosol (inside)".into());
            add("gamma_io", 0.5 * (f.gamma_inner + f.gamma_outer), "DPD friction between cytosol and plasma".into());
            add("gamma_mem", f.gamma_membrane, "DPD friction between fluid and membrane".into());
        }
        if let Some(b) = crate::scene::thermal::PeculiarBins::of(model) {
            add("T_bins", b.bins as f64, "bins along z of the fluid's thermal temperature (its flow profile removed)".into());
            add("T_fluid_bins", b.fluid_bins as f64, "those overlapping the fluid: one degree of freedom less each".into());
        }
        if let Some(w) = model.walls {
            add("H", w.height, format!("channel height (walls at z = 0 and z = H), {}", phys(Quantity::Length, w.height, "µm", 1e6)));
            add("u_lo", w.velocity_lo, format!("x velocity of the lower wall, {}", phys(Quantity::Velocity, w.velocity_lo, "µm/s", 1e6)));
            add("u_hi", w.velocity_hi, format!("x velocity of the upper wall, {}", phys(Quantity::Velocity, w.velocity_hi, "µm/s", 1e6)));
            if w.body_force != 0.0 {
                add("g_x", w.body_force, "body force along x on every fluid particle (pressure gradient / density)".into());
            }
        }
        match &model.protocol {
            Protocol::Dynamics { dt, steps } => {
                let networks = if model.terms.viscosity { ViscousNetwork::of_cell(&model.params, &model.membrane) } else { Vec::new() };
                let limit = largest_stable_timestep(MASS, model.nmembrane(), &networks);
                let stable = limit.map_or(String::new(), |(network, max)| format!("; explicit limit of the {network} viscosity {} (docs/timestep.md)", g(max)));
                add("dt", *dt, format!("timestep, {}{stable}", phys(Quantity::Time, *dt, "µs", 1e6)));
                add("steps", *steps as f64, "steps to run".into());
                if model.scene.run.equilibrate > 0 {
                    add("equilibrate", model.scene.run.equilibrate as f64, "relaxation steps before the sampled run".into());
                }
            }
            Protocol::QuasiStatic { stages, minimize } => {
                add("min_dt", FIRE_DT0, "initial FIRE timestep (FIRE grows it to tmax times this)".into());
                add("dmax", minimize.dmax, "FIRE: largest move of a coordinate in one step".into());
                add("tmax", minimize.tmax, "FIRE: largest timestep over the initial one".into());
                add("etol", minimize.etol, "minimize: relative energy tolerance".into());
                add("ftol", minimize.ftol, "minimize: largest force on an atom (min_modify norm max)".into());
                add("maxiter", minimize.maxiter as f64, "minimize: iterations per stage".into());
                if let Load::Pipette { mouth, axis, radius, rim, contact_stiffness, contact_range } = &model.load {
                    add("Rp", *radius, format!("pipette inner radius, {}", phys(Quantity::Length, *radius, "µm", 1e6)));
                    add("rim", *rim, format!("rounding radius of the mouth (half the glass wall), {}; not in the scene", phys(Quantity::Length, *rim, "µm", 1e6)));
                    add("k_contact", *contact_stiffness, "glass contact stiffness; not in the scene".into());
                    add("delta", *contact_range, format!("glass contact range, {}; not in the scene", phys(Quantity::Length, *contact_range, "µm", 1e6)));
                    for (k, c) in ["x", "y", "z"].iter().enumerate() {
                        add(&format!("mouth_{c}"), mouth[k], format!("pipette mouth centre, {c}"));
                        add(&format!("axis_{c}"), axis[k], format!("pipette axis (into the pipette), {c}"));
                    }
                }
                let swollen = stages.iter().any(|s| s.volume_ratio != 1.0);
                for (k, stage) in stages.iter().enumerate() {
                    if swollen {
                        add(&format!("vratio{}", k + 1), stage.volume_ratio, format!("stage {}: target V/V0", k + 1));
                    }
                    match &model.load {
                        Load::Patches { .. } => add(&format!("F{}", k + 1), stage.load, format!("stage {}: {}", k + 1, stage.label)),
                        Load::Pipette { .. } => add(&format!("dP{}", k + 1), stage.load, format!("stage {}: {}", k + 1, stage.label)),
                        Load::None => {}
                    }
                }
            }
        }
        add("thermo_every", model.scene.run.thermo_every as f64, "thermo output interval".into());
        add("dump_every", model.scene.run.dump_every as f64, "trajectory frame interval (dynamic scenes)".into());
        v
    }

    /// The variable holding exactly `value`, as `${name}`, or the number itself.
    fn var(&self, value: f64, candidates: &[&str]) -> String {
        candidates
            .iter()
            .find(|name| self.variables.iter().any(|v| v.name == **name && v.value == value))
            .map_or_else(|| num(value), |name| format!("${{{name}}}"))
    }

    fn data_file(&self) -> String {
        let model = self.model;
        let s0 = &model.initial;
        let n = s0.len();
        let mut s = String::new();
        let source = Path::new(&model.source).file_name().map_or(model.source.clone(), |f| f.to_string_lossy().into_owned());
        writeln!(s, "LAMMPS data file of scene {} ({}), written by rbc gen; model units\n", model.scene.name, source).unwrap();
        writeln!(s, "{n} atoms\n{} atom types", types::COUNT).unwrap();
        let nbonds: usize = self.bonds.iter().map(|b| b.edges.len()).sum();
        if nbonds > 0 {
            writeln!(s, "{nbonds} bonds\n{} bond types", self.bonds.len()).unwrap();
        }
        let angle_types = if self.area_repulsion() { 2 } else { 1 };
        writeln!(s, "{} angles\n{angle_types} angle types", self.triangles.len() + self.repulsion_triangles.len()).unwrap();
        if self.terms.bending {
            writeln!(s, "{} dihedrals\n1 dihedral types", self.dihedrals.len()).unwrap();
        }
        s.push('\n');
        let (lo, hi) = (model.sim_box.lo(), model.sim_box.hi());
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            writeln!(s, "{} {} {axis}lo {axis}hi", num(lo[k]), num(hi[k])).unwrap();
        }
        s += "\nMasses\n\n";
        for t in 0..types::COUNT {
            writeln!(s, "{} {}  # {}", t + 1, num(MASS), types::NAMES[t as usize]).unwrap();
        }
        // Atoms in id order: the engine's ids are the LAMMPS ids.
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| s0.ids[i]);
        s += "\nAtoms # molecular\n\n";
        for &i in &order {
            let (x, im) = (s0.x[i], s0.images[i]);
            writeln!(
                s,
                "{} {} {} {} {} {} {} {} {}",
                s0.ids[i],
                s0.molecules[i],
                s0.types[i] + 1,
                num(x.x),
                num(x.y),
                num(x.z),
                im[0],
                im[1],
                im[2]
            )
            .unwrap();
        }
        s += "\nVelocities\n\n";
        for &i in &order {
            let v = s0.v[i];
            writeln!(s, "{} {} {} {}", s0.ids[i], num(v.x), num(v.y), num(v.z)).unwrap();
        }
        if nbonds > 0 {
            s += "\nBonds\n\n";
            let mut k = 0;
            for (t, b) in self.bonds.iter().enumerate() {
                for e in &b.edges {
                    k += 1;
                    writeln!(s, "{k} {} {} {}", t + 1, e[0] + 1, e[1] + 1).unwrap();
                }
            }
        }
        s += "\nAngles\n\n";
        let typed = self.triangles.iter().map(|t| (1, t)).chain(self.repulsion_triangles.iter().map(|t| (2, t)));
        for (k, (angle_type, tri)) in typed.enumerate() {
            writeln!(s, "{} {angle_type} {} {} {}", k + 1, tri[0] + 1, tri[1] + 1, tri[2] + 1).unwrap();
        }
        if self.terms.bending {
            s += "\nDihedrals\n\n";
            for (k, d) in self.dihedrals.iter().enumerate() {
                writeln!(s, "{} 1 {} {} {} {}", k + 1, d[0] + 1, d[1] + 1, d[2] + 1, d[3] + 1).unwrap();
            }
        }
        // Reference (stress-free) positions: each cell's mesh in its own frame, so that every
        // l0, A0 and V0 is computed from the very numbers the native engine uses.
        s += "\nrbc_xref\n\n";
        let m = &model.membrane;
        for &i in &order {
            let (atom, id) = (s0.ids[i], (s0.ids[i] - FIRST_ID) as usize);
            match m.particle_cell.get(id) {
                Some(&c) => {
                    let cell = &m.cells[c as usize];
                    let vertex = (id - cell.first as usize) % cell.nv as usize;
                    let p = model.shape.mesh.vertices[vertex];
                    writeln!(s, "{atom} {} {} {}", num(p.x), num(p.y), num(p.z)).unwrap();
                }
                None => writeln!(s, "{atom} 0 0 0").unwrap(),
            }
        }
        if self.coupling() {
            s += "\nrbc_link\n\n";
            let mut partner = vec![0u32; n];
            for &[cyto, bilayer] in &m.coupling.pairs {
                partner[cyto as usize] = bilayer + 1;
            }
            for &i in &order {
                let (atom, id) = (s0.ids[i], (s0.ids[i] - FIRST_ID) as usize);
                writeln!(s, "{atom} {} 0 0", partner.get(id).copied().unwrap_or(0)).unwrap();
            }
        }
        s
    }

    /// The stiffness keywords of `fix rbc/volume`: `kv 0` when neither global term is present,
    /// so that the fix still reports the cell's area and volume.
    fn volume_keywords(&self) -> String {
        let ka = if self.global_ka().is_some() { " ka ${ka}" } else { "" };
        let kv = if self.terms.volume { " kv ${kv}" } else { " kv 0" };
        format!("{ka}{kv}")
    }

    fn coupling(&self) -> bool {
        self.two && self.terms.coupling_elastic
    }

    fn terms_line(&self) -> (Vec<&'static str>, Vec<&'static str>) {
        let t = &self.terms;
        let all = [
            (t.springs, "springs"),
            (t.bending, "bending"),
            (t.local_area, "local area"),
            (self.global_ka().is_some(), "global area"),
            (t.volume, "volume"),
            (self.coupling(), "coupling (elastic)"),
            (self.coupling() && t.coupling_breaking, "coupling breaking"),
            (self.coupling() && t.coupling_dissipative, "coupling friction"),
            (t.viscosity, "membrane viscosity"),
        ];
        // The C/A term exists only in the prestressed network.
        let repulsion = [(self.area_repulsion(), "C/A repulsion")];
        let all = all.iter().chain(repulsion.iter().filter(|_| self.prestressed));
        let on = all.clone().filter(|(b, _)| *b).map(|(_, n)| *n).collect();
        let off = all.filter(|(b, _)| !*b).map(|(_, n)| *n).collect();
        (on, off)
    }

    fn input(&self, options: &DeckOptions) -> String {
        let model = self.model;
        let name = &model.scene.name;
        let mut s = String::new();
        let w = &mut s;
        let description = if model.scene.description.is_empty() { String::new() } else { format!(": {}", model.scene.description) };
        writeln!(w, "# Scene {name}{description}.").unwrap();
        writeln!(w, "# Written by `rbc gen` from {}; every number is in model units (params.md", source_name(model)).unwrap();
        writeln!(w, "# gives each one's physical value and formula).").unwrap();
        writeln!(w, "#").unwrap();
        writeln!(w, "# Run from this folder with the rbc plugin (librbc_lammps_plugin.so, docs/lammps.md):").unwrap();
        writeln!(w, "#   lmp -var plugin /path/to/librbc_lammps_plugin.so -in in.{name}").unwrap();
        writeln!(w, "# or put its folder on LAMMPS_PLUGIN_PATH (LAMMPS then loads it at start-up), or the plugin").unwrap();
        writeln!(w, "# into this folder: lmp -in in.{name}").unwrap();
        writeln!(w, "# Any parameter below can be overridden the same way: lmp -var steps 1000 ...").unwrap();
        let (on, off) = self.terms_line();
        writeln!(w, "#").unwrap();
        writeln!(w, "# Membrane terms present: {}.", on.join(", ")).unwrap();
        writeln!(w, "# Left out (independent of this experiment in Table S1, or not in the model): {}.", if off.is_empty() { "none".to_string() } else { off.join(", ") }).unwrap();
        writeln!(w, "# Fluid: {}.", if model.fluid.is_some() { "DPD solvent (pair_style rbc/dpd)" } else { "none (membrane only, no pair style)" }).unwrap();
        for line in crate::scene::regime::report(&model.scene, &model.units) {
            writeln!(w, "# {line}").unwrap();
        }
        if options.setup_only {
            writeln!(w, "# Setup only: the initial state is evaluated (run 0) and the protocol is left out.").unwrap();
        }
        w.push('\n');
        // Loaded only where the file is: with the plugin found through LAMMPS_PLUGIN_PATH an
        // unconditional `plugin load` of the default name printed "Open of file ... failed".
        w.push_str("# the plugin: -var plugin FILE, else ./librbc_lammps_plugin.so if here, else LAMMPS_PLUGIN_PATH's\n");
        w.push_str("variable        plugin index ./librbc_lammps_plugin.so\n");
        w.push_str("variable        plugin_here equal is_file(${plugin})\n");
        w.push_str("if              \"${plugin_here}\" then \"plugin load ${plugin}\"\n");
        w.push_str("# folder of the data file and the trajectory (a driver running several decks sets it)\n");
        w.push_str("variable        dir index .\n\n");

        w.push_str("# ---- parameters (index variables: `lmp -var NAME VALUE` overrides any of them)\n");
        for v in &self.variables {
            let text = match (v.name.as_str(), options.steps, &model.protocol) {
                ("steps", Some(steps), _) => steps.to_string(),
                ("maxiter", Some(steps), Protocol::QuasiStatic { minimize, .. }) => steps.min(minimize.maxiter).to_string(),
                _ => v.text.clone(),
            };
            writeln!(w, "variable        {:<13} index {text:<24} # {}", v.name, v.comment).unwrap();
        }
        writeln!(w, "variable        {:<13} index {:<24} # ghost-atom cut-off: max(lm, 4 l0, rc) + skin", "ghost", num(self.ghost)).unwrap();
        w.push('\n');

        w.push_str("# ---- system\n");
        w.push_str("units           lj\n");
        w.push_str("atom_style      molecular\n");
        let periodic = model.sim_box.periodic().map(|p| if p { "p" } else { "f" });
        writeln!(w, "boundary        {} {} {}", periodic[0], periodic[1], periodic[2]).unwrap();
        w.push_str("comm_modify     vel yes cutoff ${ghost}\n");
        writeln!(w, "neighbor        {} bin", num(SKIN)).unwrap();
        w.push_str("neigh_modify    delay 0 every 1 check yes\n");
        w.push_str(match model.protocol {
            Protocol::Dynamics { .. } => "timestep        ${dt}\n",
            Protocol::QuasiStatic { .. } => {
                "timestep        ${min_dt}                   # FIRE's initial step\n\
                 # atoms kept in id order, so FIRE's sums run in the order of the native engine's\n\
                 atom_modify     sort 0 0.0\n"
            }
        });
        w.push_str("# reference (stress-free) positions: every l0, A0 and V0 comes from them\n");
        w.push_str("fix             rbc_xref all property/atom d2_rbc_xref 3 ghost yes\n");
        if self.coupling() {
            w.push_str("# bilayer-cytoskeleton connections: partner, search centre, broken flag\n");
            w.push_str("fix             rbc_link all property/atom i_rbc_partner i_rbc_centre i_rbc_broken\n");
            writeln!(w, "read_data       ${{dir}}/{name}.data fix rbc_xref NULL rbc_xref fix rbc_link NULL rbc_link").unwrap();
        } else {
            writeln!(w, "read_data       ${{dir}}/{name}.data fix rbc_xref NULL rbc_xref").unwrap();
        }
        w.push('\n');
        w.push_str("# ---- groups (atom types: 1 bilayer, 2 cytoskeleton, 3 cytosol, 4 plasma, 5 wall)\n");
        w.push_str("group           membrane type 1 2\n");
        w.push_str("group           bilayer type 1\n");
        if self.two {
            w.push_str("group           cytoskeleton type 2\n");
        }
        w.push_str("group           fluid type 3 4\n");
        w.push_str("group           wall type 5\n");
        if model.fixed.is_empty() {
            w.push_str("group           held empty\n");
        } else {
            writeln!(w, "# held vertices ({} atoms: adhesion or attachment)", model.fixed.len()).unwrap();
            writeln!(w, "group           held id{}", id_ranges(&model.fixed)).unwrap();
        }
        w.push_str("group           mobile subtract all held wall\n");
        if let Load::Patches { minus, plus } = &model.load {
            writeln!(w, "# the atoms the beads pull at the ends of the x axis ({} and {}; cytoskeleton partners of the contact patches on a two-component cell)", minus.len(), plus.len()).unwrap();
            writeln!(w, "group           patch_minus id{}", id_ranges(minus)).unwrap();
            writeln!(w, "group           patch_plus id{}", id_ranges(plus)).unwrap();
        }
        w.push('\n');

        self.styles(w);
        self.walls(w);
        self.output(w);

        if let (Some(k), Protocol::QuasiStatic { stages, .. }) = (options.setup_stage, &model.protocol) {
            if k < stages.len() {
                writeln!(w, "# ---- the loads of stage {} ({}) in the initial state", k + 1, stages[k].label).unwrap();
                self.stage_load(w, k + 1);
                w.push('\n');
            }
        }
        w.push_str("# ---- the initial state: every force and energy at step 0\n");
        w.push_str("run             0\n");
        if !options.setup_only {
            w.push('\n');
            self.protocol(w);
        }
        s
    }

    fn styles(&self, w: &mut String) {
        let model = self.model;
        let t = &self.terms;
        w.push_str("# ---- membrane styles (docs/styles/*.md)\n");
        let spring = self.bonds.iter().any(|b| matches!(b.style, BondStyle::Spring));
        let visc = self.bonds.iter().any(|b| matches!(b.style, BondStyle::Viscosity(..)));
        match (spring, visc) {
            (true, true) => w.push_str("bond_style      hybrid rbc/wlcpow rbc/visc ${seed}\n"),
            (true, false) => w.push_str("bond_style      rbc/wlcpow\n"),
            (false, true) => w.push_str("bond_style      rbc/visc ${seed}\n"),
            (false, false) => {}
        }
        for (k, b) in self.bonds.iter().enumerate() {
            let prefix = |style: &str| if spring && visc { format!("{style} ") } else { String::new() };
            let coeffs = match b.style {
                BondStyle::Spring if self.prestressed => format!("{}${{kBT}} ${{p}} ${{x0}} none", prefix("rbc/wlcpow")),
                BondStyle::Spring => format!("{}${{kBT}} ${{p}} ${{x0}} ${{n}}", prefix("rbc/wlcpow")),
                BondStyle::Viscosity(gt, gc) => format!("{}${{{gt}}} ${{{gc}}} ${{kBT}}", prefix("rbc/visc")),
            };
            writeln!(w, "bond_coeff      {} {coeffs:<40} # {}", k + 1, b.comment).unwrap();
        }
        let kl_name = if self.two { "kl" } else { "kd" };
        if t.local_area || self.area_repulsion() {
            w.push_str("angle_style     rbc/area\n");
            if t.local_area {
                writeln!(w, "angle_coeff     1 ${{{kl_name}}} 0                             # surface triangles: local area").unwrap();
            } else {
                w.push_str("angle_coeff     1 0 0                                # surface triangles (for the fixes only)\n");
            }
            if self.area_repulsion() {
                w.push_str("angle_coeff     2 0 prestress ${f_wlc} ${T_prestress} # cytoskeleton triangles: C/A, C = A0 (f P0/4 - T A0) each\n");
            }
        } else {
            w.push_str("angle_style     zero\n");
            w.push_str("angle_coeff     1                                    # surface triangles (for the fixes only)\n");
        }
        if t.bending {
            w.push_str("dihedral_style  rbc/bending fold_limit ${fold_limit}\n");
            w.push_str("dihedral_coeff  1 ${kb} 0\n");
        }
        let volume = self.volume_keywords();
        writeln!(w, "# cell area and volume (A, V in f_shape[1][2], [1][4]); its energy is {}", if t.volume || self.global_ka().is_some() { "the global terms" } else { "zero (diagnostics only)" }).unwrap();
        writeln!(w, "fix             shape bilayer rbc/volume 1{volume}").unwrap();
        if self.coupling() {
            let mut line = String::from("fix             link cytoskeleton rbc/coupling angle_type 1 kbs ${kbs}");
            if t.coupling_breaking {
                line += " sigma_bs ${sigma_bs}";
            }
            line += match t.coupling_reaction {
                Reaction::Exact => " reaction exact",
                Reaction::OneThird => " reaction one_third",
            };
            if t.coupling_dissipative {
                line += " thermostat ${kBT} ${cbs} ${fbs} ${seed}";
            }
            writeln!(w, "{line}").unwrap();
            w.push_str("fix_modify      link energy yes\n");
        }
        if model.fluid.is_some() {
            w.push_str("\n# ---- DPD fluid: plasma outside, cytosol inside, friction with the membrane\n");
            w.push_str("pair_style      rbc/dpd ${kBT} ${rc} ${seed}\n");
            for i in 0..types::COUNT as usize {
                for j in i..types::COUNT as usize {
                    let c = model.dpd.pair(i, j).coeffs();
                    let a = self.var(c.a, &["a_fluid"]);
                    let gamma = self.var(c.gamma, &["gamma_out", "gamma_in", "gamma_io", "gamma_mem"]);
                    writeln!(
                        w,
                        "pair_coeff      {} {} {a} {gamma} {} {}{}",
                        i + 1,
                        j + 1,
                        self.var(c.rc, &["rc"]),
                        self.var(c.s, &["s"]),
                        if c.a == 0.0 && c.gamma == 0.0 { "   # inert" } else { "" }
                    )
                    .unwrap();
                }
            }
        }
        w.push('\n');
    }

    /// The boundaries of dynamic scenes with fluid: the membrane bounce-back, no-slip walls
    /// with their frozen layers, and the channel's body force. `fix rbc/bounce` records the
    /// positions before the drift, so it comes before every integrating fix (the wall layers'
    /// `nve/noforce`, then `fix nve`); the two bounce-back fixes act in this order.
    fn walls(&self, w: &mut String) {
        let model = self.model;
        if model.fluid.is_some() {
            w.push_str("# ---- fluid bounced back off the moving bilayer; cytosol (type 3) inside, plasma (4) outside\n");
            if model.fixed.is_empty() {
                w.push_str("fix             bounce fluid rbc/bounce angle_type 1 inner 3 outer 4\n");
            } else {
                w.push_str("# held vertices take no reaction from the bounces (they are not integrated)\n");
                w.push_str("fix             bounce fluid rbc/bounce angle_type 1 inner 3 outer 4 held held\n");
            }
        }
        if let Some(walls) = model.walls {
            w.push_str("# ---- walls at z = 0 and z = H: fluid bounced back with no slip; the frozen wall particles\n");
            w.push_str("#      beyond them keep their wall's velocity and move with it (fix nve/noforce)\n");
            w.push_str("fix             walls fluid rbc/wall axis z lo 0 ${u_lo} 0 0 hi ${H} ${u_hi} 0 0\n");
            w.push_str("fix             wall_layers wall nve/noforce\n");
            if walls.body_force != 0.0 {
                w.push_str("fix             flow fluid addforce ${g_x} 0 0            # pressure-driven flow\n");
            }
        }
        if model.fluid.is_some() || model.walls.is_some() {
            w.push('\n');
        }
    }

    fn output(&self, w: &mut String) {
        let model = self.model;
        w.push_str("# ---- output: energies by term (model energy units), the cell's area and volume\n");
        let mut cols = vec!["step".to_string(), "temp".into(), "pe".into()];
        let mut names = Vec::new();
        if self.area_repulsion() {
            w.push_str("# eangle holds the local area and the C/A term: each apart, from the per-atom angle\n");
            w.push_str("# energies of the network whose triangles carry it\n");
            w.push_str("compute         pe_angle all pe/atom angle\n");
            w.push_str("compute         E_area_repulsion cytoskeleton reduce sum c_pe_angle\n");
            if self.terms.local_area {
                w.push_str("compute         E_local_area bilayer reduce sum c_pe_angle\n");
            }
        }
        for e in self.energies() {
            cols.push(e.keyword().into());
            names.push((e.keyword(), e.column()));
        }
        if self.coupling() {
            cols.push(BROKEN_KEYWORD.into());
            names.push((BROKEN_KEYWORD, "broken"));
        }
        if let Load::Pipette { .. } = model.load {
            cols.push("f_pipette".into());
            cols.push("f_pipette[1]".into());
            names.push(("f_pipette", "E_contact"));
            names.push(("f_pipette[1]", "L_aspirated"));
        }
        if let Load::Patches { .. } = model.load {
            cols.push("f_pull_plus".into());
            cols.push("f_pull_minus".into());
            names.push(("f_pull_plus", "E_load_plus"));
            names.push(("f_pull_minus", "E_load_minus"));
        }
        if model.fluid.is_some() {
            w.push_str("# the fluid's thermal temperature: the mean x velocity of each slab along z (the flow\n");
            w.push_str("# profile) removed, over 3 N - T_fluid_bins degrees of freedom (rbc's fluid_temperature_peculiar_K)\n");
            w.push_str("compute         T_flow fluid temp/profile 1 0 0 z ${T_bins}\n");
            w.push_str("variable        T_peculiar equal (c_T_flow[1]+c_T_flow[2]+c_T_flow[3])/(3*count(fluid)-${T_fluid_bins})\n");
            cols.push(PECULIAR_KEYWORD.into());
            names.push((PECULIAR_KEYWORD, PECULIAR_COLUMN));
        }
        cols.push(AREA_KEYWORD.into());
        cols.push(VOLUME_KEYWORD.into());
        names.push((AREA_KEYWORD, AREA_COLUMN));
        names.push((VOLUME_KEYWORD, VOLUME_COLUMN));
        match model.load {
            Load::Patches { .. } => {
                // Thermo columns must exist from the first run: the loads start at zero.
                w.push_str("fix             pull_plus patch_plus addforce 0 0 0\n");
                w.push_str("fix             pull_minus patch_minus addforce 0 0 0\n");
            }
            Load::Pipette { .. } => {
                w.push_str("# the micropipette: hard frictionless glass (contact energy in pe) and suction, off at first\n");
                w.push_str("fix             pipette bilayer rbc/pipette 1 mouth ${mouth_x} ${mouth_y} ${mouth_z} &\n");
                w.push_str("                axis ${axis_x} ${axis_y} ${axis_z} radius ${Rp} rim ${rim} k ${k_contact} delta ${delta} dp 0\n");
                w.push_str("fix_modify      pipette energy yes\n");
            }
            Load::None => {}
        }
        writeln!(w, "thermo_style    custom {}", cols.join(" ")).unwrap();
        // temp over the mobile atoms, 3 N - 3 degrees of freedom, as the engine's Thermo (group
        // all counted the resting wall layers and held vertices).
        w.push_str("compute         T_mobile mobile temp\n");
        w.push_str("thermo_modify   norm no format float %.15g temp T_mobile\n");
        for (keyword, column) in names {
            writeln!(w, "thermo_modify   colname {keyword} {column}").unwrap();
        }
        w.push_str("thermo          ${thermo_every}\n");
        if let Protocol::Dynamics { .. } = model.protocol {
            writeln!(w, "dump            traj membrane custom ${{dump_every}} ${{dir}}/{}.lammpstrj {DUMP_COLUMNS}", model.scene.name).unwrap();
            // Full precision, so the trajectory compares with the native engine's to round-off.
            w.push_str("dump_modify     traj sort id format float %.17g\n");
        }
        w.push('\n');
    }

    fn protocol(&self, w: &mut String) {
        let model = self.model;
        let name = &model.scene.name;
        match &model.protocol {
            Protocol::Dynamics { .. } => {
                w.push_str("# ---- dynamics: velocity Verlet; the DPD pairs and the membrane's own dissipative terms\n");
                w.push_str("#      thermostat the system. Held vertices and wall particles are not integrated.\n");
                w.push_str("fix             integrate mobile nve\n");
                if model.scene.run.equilibrate > 0 {
                    w.push_str("# the relaxation stage: the start shape and the fluid settle before the sampled run\n");
                    w.push_str("run             ${equilibrate}\n");
                }
                w.push_str("run             ${steps}\n");
                w.push_str("# the last step, when it is no multiple of dump_every (LAMMPS dumps only the multiples)\n");
                writeln!(
                    w,
                    "if              \"$(v_steps % v_dump_every) != 0\" then \"write_dump membrane custom ${{dir}}/{name}.lammpstrj {DUMP_COLUMNS} modify append yes sort id format float %.17g\""
                )
                .unwrap();
            }
            Protocol::QuasiStatic { stages, minimize } => {
                w.push_str("# ---- quasi-static: one FIRE minimisation per stage, one trajectory frame after each\n");
                if minimize.method == MinimizeMethod::Lbfgs {
                    w.push_str("# (the scene's native engine minimises by L-BFGS, which LAMMPS lacks: FIRE 2.0 here reaches\n");
                    w.push_str("# the same ftol, and `rbc check` compares the converged end shapes, not the paths)\n");
                }
                w.push_str("min_style       fire\n");
                w.push_str("min_modify      norm max dmax ${dmax} tmax ${tmax}\n");
                if !model.fixed.is_empty() {
                    w.push_str("fix             hold held setforce 0 0 0\n");
                }
                for (k, stage) in stages.iter().enumerate() {
                    let n = k + 1;
                    writeln!(w, "\n# stage {n} of {}: {}", stages.len(), stage.label).unwrap();
                    self.stage_load(w, n);
                    // The evaluation limit out of the way: the engine's FIRE counts iterations only.
                    w.push_str("minimize        ${etol} ${ftol} ${maxiter} $(10*v_maxiter)\n");
                    let append = if k == 0 { " modify sort id format float %.17g" } else { " modify sort id format float %.17g append yes" };
                    writeln!(w, "write_dump      membrane custom ${{dir}}/{name}.lammpstrj id mol type x y z ix iy iz{append}").unwrap();
                }
            }
        }
    }

    fn stage_load(&self, w: &mut String, n: usize) {
        if let Protocol::QuasiStatic { stages, .. } = &self.model.protocol {
            if stages.iter().any(|s| s.volume_ratio != 1.0) {
                w.push_str("# the swelling target: fix rbc/volume redefined with the stage's V/V0\n");
                writeln!(w, "fix             shape bilayer rbc/volume 1{} vratio ${{vratio{n}}}", self.volume_keywords()).unwrap();
            }
        }
        match &self.model.load {
            Load::Patches { .. } => {
                w.push_str("# the total force on each patch, spread evenly over its atoms\n");
                writeln!(w, "fix             pull_plus patch_plus addforce $(v_F{n}/count(patch_plus)) 0 0").unwrap();
                writeln!(w, "fix             pull_minus patch_minus addforce $(-v_F{n}/count(patch_minus)) 0 0").unwrap();
                w.push_str("fix_modify      pull_plus energy yes\n");
                w.push_str("fix_modify      pull_minus energy yes\n");
            }
            Load::Pipette { .. } => {
                w.push_str("# the suction\n");
                writeln!(w, "fix_modify      pipette dp ${{dP{n}}}").unwrap();
            }
            Load::None => {}
        }
    }

    /// params.md: each parameter's physical value, model value and formula.
    fn params_report(&self) -> String {
        let model = self.model;
        let u = &model.units;
        let m = &u.matched;
        let mut s = String::new();
        let w = &mut s;
        writeln!(w, "# Parameters of scene `{}`\n", model.scene.name).unwrap();
        writeln!(w, "Written by `rbc gen` from {}. The deck `in.{}` uses the model values; `rbc params` and", source_name(model), model.scene.name).unwrap();
        w.push_str("`rbc units` derive the same numbers (docs/params.md, docs/units.md).\n\n");
        w.push_str("## Units (eqs. S19–S27)\n\n");
        w.push_str("| matched | model | physical |\n|---|---|---|\n");
        writeln!(w, "| cell diameter D0 | {} | {} µm |", g(m.diameter_model), g(m.diameter_si * 1e6)).unwrap();
        writeln!(w, "| shear modulus µ | {} | {} µN/m |", g(m.shear_modulus_model), g(m.shear_modulus_si * 1e6)).unwrap();
        writeln!(w, "| viscosity η | {} | {} mPa·s |", g(m.viscosity_model), g(m.viscosity_si * 1e3)).unwrap();
        writeln!(w, "| temperature | kBT = {} | {} °C |\n", g(u.kbt_model), g(m.temperature - ZERO_CELSIUS)).unwrap();
        w.push_str("| quantity | 1 model unit = | formula |\n|---|---|---|\n");
        for q in Quantity::ALL {
            writeln!(w, "| {} | {} {} | {} |", q.name(), g(u.scale(q)), q.si_unit(), q.formula()).unwrap();
        }
        w.push_str("\n## Cell\n\n");
        let nv = model.shape.nv();
        writeln!(w, "{} cell, Nv = {nv} vertices per network, {} triangles, {} edges; reference area {} and volume {} (model units).\n",
            match model.kind { CellKind::TwoComponent => "Two-component", CellKind::OneComponent => "One-component" },
            model.shape.mesh.triangles.len(), model.shape.topology.edges.len(), g(model.shape.area), g(model.shape.volume)).unwrap();
        w.push_str("| parameter | model | physical | formula |\n|---|---|---|---|\n");
        let row = |w: &mut String, name: &str, model_value: f64, q: Option<(Quantity, &str, f64)>, formula: &str| {
            let physical = q.map_or(String::new(), |(q, unit, factor)| format!("{} {unit}", g(u.to_si(q, model_value) * factor)));
            writeln!(w, "| {name} | {} | {physical} | {formula} |", g(model_value)).unwrap();
        };
        let network = match &model.params {
            CellParams::Two(p) => &p.cytoskeleton,
            CellParams::One(p) => &p.network,
        };
        row(w, "kBT", self.kbt(), Some((Quantity::Energy, "J", 1.0)), "kB T / E' (S22)");
        row(w, "mean l0", network.mean_l0, Some((Quantity::Length, "µm", 1e6)), "mean edge of the mesh");
        row(w, "µ0", network.shear_modulus, Some((Quantity::Tension, "µN/m", 1e6)), "µs / µ'");
        row(w, "x0", network.x0, None, "l0/lm of every spring");
        match network.repulsion {
            Repulsion::Power => {
                row(w, "p", network.law.p, Some((Quantity::Length, "nm", 1e9)), "√3 kBT [x0/(2(1-x0)³) + x0 + n W(x0)] / (4 l0 µ0), W(x) = 1/(4(1-x)²) - 1/4 + x");
                row(w, "n", network.law.n as f64, None, "POW exponent (S6); kp = l0^n (kBT/p) W(x0) per spring, force-free at l0");
            }
            Repulsion::Area { tension } => {
                row(w, "p", network.law.p, Some((Quantity::Length, "nm", 1e9)), "√3 kBT [x0/(2(1-x0)³) + x0 + 3 W(x0)] / (4 l0 µ0), W(x) = 1/(4(1-x)²) - 1/4 + x (WLC springs, no POW term)");
                row(w, "f", network.rest_wlc_tension(), Some((Quantity::Force, "pN", 1e12)), "(kBT/p) W(x0), every spring's WLC tension at its l0");
                row(w, "T̄", tension, Some((Quantity::Tension, "pN/µm", 1e6)), "prestress: mean isotropic tension of the cytoskeleton at rest (S7)");
                if let Ok(c) = network.mean_repulsion_constant() {
                    row(w, "C (mean triangle)", c, None, "C = A0 (f P0/4 - T̄ A0) per cytoskeleton triangle from its reference shape (S7); here the equilateral one of side mean l0");
                }
            }
        }
        match &model.params {
            CellParams::Two(p) => {
                row(w, "kb", p.kb, Some((Quantity::Energy, "J", 1.0)), "2 kc/√3 (S8)");
                row(w, "kl", p.kl, Some((Quantity::Tension, "N/m", 1.0)), "Σ kl (A - A0)²/(2 A0) (S9)");
                row(w, "kv", p.kv, Some((Quantity::Pressure, "Pa", 1.0)), "kv (V - V0)²/(2 V0) (S9)");
                for (what, v) in [("cytoskeleton", &p.cytoskeleton_viscosity), ("bilayer", &p.bilayer_viscosity)] {
                    row(w, &format!("η {what}"), v.eta, Some((Quantity::MembraneViscosity, "Pa·s·µm", 1e6)), "2-D viscosity / (η' r')");
                    row(w, &format!("γT {what}"), v.gamma_t, Some((Quantity::Friction, "pN·s/µm", 1e6)), "η / (√3 (1 + r/4)), r = γC/γT (S18)");
                    row(w, &format!("γC {what}"), v.gamma_c, Some((Quantity::Friction, "pN·s/µm", 1e6)), "r γT");
                }
                let c = &p.coupling;
                row(w, "kbs", c.kbs, Some((Quantity::SpringConstant, "pN/µm", 1e6)), "k_bs / (N'/r'), per connection");
                row(w, "cbs", c.cbs, Some((Quantity::Friction, "pN·s/µm", 1e6)), "c_bs / (N'τ'/r')");
                row(w, "fbs", c.fbs, Some((Quantity::Friction, "pN·s/µm", 1e6)), "f_bs / (N'τ'/r')");
                row(w, "σbs", c.sigma_bs, Some((Quantity::Force, "pN", 1e12)), "σ_bs / N'");
            }
            CellParams::One(p) => {
                row(w, "kb", p.kb, Some((Quantity::Energy, "J", 1.0)), "2 kc/√3 (S8)");
                row(w, "kd", p.kd, Some((Quantity::Tension, "N/m", 1.0)), "Σ kd (A - A0)²/(2 A0)");
                row(w, "ka", p.ka, Some((Quantity::Tension, "N/m", 1.0)), "ka (A - A0)²/(2 A0)");
                row(w, "kv", p.kv, Some((Quantity::Pressure, "Pa", 1.0)), "kv (V - V0)²/(2 V0)");
                row(w, "η", p.viscosity.eta, Some((Quantity::MembraneViscosity, "Pa·s·µm", 1e6)), "2-D viscosity / (η' r')");
                row(w, "γT", p.viscosity.gamma_t, Some((Quantity::Friction, "pN·s/µm", 1e6)), "η / (√3 (1 + r/4)) (S18)");
                row(w, "γC", p.viscosity.gamma_c, Some((Quantity::Friction, "pN·s/µm", 1e6)), "r γT");
            }
        }
        let (on, off) = self.terms_line();
        writeln!(w, "\nTerms in the deck: {}. Left out: {}.", on.join(", "), if off.is_empty() { "none".into() } else { off.join(", ") }).unwrap();
        if let Some(f) = model.fluid {
            w.push_str("\n## Fluid (DPD, model units)\n\n| parameter | model |\n|---|---|\n");
            for (name, value) in [("density ρ", f.density), ("repulsion a", f.repulsion), ("γ plasma", f.gamma_outer), ("γ cytosol", f.gamma_inner), ("γ fluid–membrane", f.gamma_membrane), ("random weight exponent s", f.s), ("cut-off rc", f.cutoff)] {
                writeln!(w, "| {name} | {} |", g(value)).unwrap();
            }
            w.push_str("\nThe fluid's viscosity in physical units follows from `rbc viscosity` (docs/viscosity.md).\n");
        }
        w.push_str("\n## Box, walls, loads, run\n\n");
        let (lo, hi) = (model.sim_box.lo(), model.sim_box.hi());
        let per_um = model.per_um();
        writeln!(w, "- box from ({}, {}, {}) to ({}, {}, {}) model lengths ({} × {} × {} µm), {} particles ({} membrane)",
            g(lo.x), g(lo.y), g(lo.z), g(hi.x), g(hi.y), g(hi.z),
            g((hi.x - lo.x) / per_um), g((hi.y - lo.y) / per_um), g((hi.z - lo.z) / per_um), model.initial.len(), model.nmembrane()).unwrap();
        if let Some(wl) = model.walls {
            writeln!(w, "- walls at z = 0 and z = {} (frozen layers {} deep), velocities {} and {} ({} and {} µm/s), body force {}",
                g(wl.height), g(wl.layer), g(wl.velocity_lo), g(wl.velocity_hi),
                g(u.to_si(Quantity::Velocity, wl.velocity_lo) * 1e6), g(u.to_si(Quantity::Velocity, wl.velocity_hi) * 1e6), g(wl.body_force)).unwrap();
        }
        if !model.fixed.is_empty() {
            writeln!(w, "- {} membrane particles held fixed", model.fixed.len()).unwrap();
        }
        if let crate::scene::spec::Experiment::Micropipette { swelling, swelling_stages, .. } = &model.scene.experiment {
            writeln!(w, "- the data file's cell is already swollen to V/V0 = {} ({swelling_stages} FIRE stages when the model was built; the reference positions stay biconcave), with the pipette's rounded mouth sealing on its rim", g(*swelling)).unwrap();
        }
        match &model.protocol {
            Protocol::Dynamics { dt, steps } => {
                writeln!(w, "- dynamics: dt = {} ({} µs), {steps} steps ({} ms)", g(*dt), g(u.to_si(Quantity::Time, *dt) * 1e6), g(u.to_si(Quantity::Time, *dt * *steps as f64) * 1e3)).unwrap();
            }
            Protocol::QuasiStatic { stages, minimize } => {
                writeln!(w, "- quasi-static: FIRE, etol {}, ftol {} ({} pN), at most {} iterations per stage", g(minimize.etol), g(minimize.ftol), g(u.to_si(Quantity::Force, minimize.ftol) * 1e12), minimize.maxiter).unwrap();
                w.push_str("\n| stage | label | V/V0 | load (model) | load (physical) |\n|---|---|---|---|---|\n");
                let unit = match model.load {
                    Load::Patches { .. } => "pN",
                    Load::Pipette { .. } => "Pa",
                    Load::None => "",
                };
                for (k, st) in stages.iter().enumerate() {
                    writeln!(w, "| {} | {} | {} | {} | {} {unit} |", k + 1, st.label, g(st.volume_ratio), g(st.load), g(st.load_physical)).unwrap();
                }
            }
        }
        s
    }
}

/// Where the scene came from, without a folder path (decks must not depend on where they were
/// generated).
fn source_name(model: &Model) -> String {
    match Path::new(&model.source).file_name() {
        Some(f) if !model.source.starts_with("builtin:") => f.to_string_lossy().into_owned(),
        _ => model.source.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_stay_short() {
        for x in [0.0, 1.0, -2.5, 1e-20, 123456789.0, 0.1 + 0.2, 1.0 / 3.0, 6.02e23, f64::MIN_POSITIVE] {
            let text = num(x);
            assert_eq!(text.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{x} as {text}");
            assert!(text.len() <= format!("{x}").len());
        }
        assert_eq!(num(1e-20), "1e-20");
        assert_eq!(num(0.5), "0.5");
    }

    #[test]
    fn id_ranges_compress_runs() {
        assert_eq!(id_ranges(&[0, 1, 2, 4, 9, 10]), " 1:3 5 10:11");
        let long: Vec<u32> = (0..200).step_by(2).collect();
        let text = id_ranges(&long);
        assert!(text.contains("&\n"), "long lists are continued: {text}");
        let ids: Vec<u32> = text.split_whitespace().filter(|t| *t != "&").map(|t| t.parse().unwrap()).collect();
        assert_eq!(ids, long.iter().map(|i| i + 1).collect::<Vec<_>>());
    }
}
