//! `rbc params`: every model parameter of a cell, derived from physical inputs, with its
//! physical value, its model value and the formula linking them.

use super::units::{print_units, units_json, MatchArgs};
use crate::model::units::g;
use crate::geom::triangle_area;
use crate::mesh::generate;
use crate::model::params::{
    kp_dimension, CouplingScaling, Geometry, MembraneViscosity, OneComponent, OneComponentInputs, Repulsion, ShearModulusPreset,
    SpringNetwork, TwoComponent, TwoComponentInputs, C_DIMENSION, PAPER_FULL_NV,
};
use crate::model::units::{paper_membrane_viscosity, Dimension, Quantity, Units, PN_PER_UM, PN_S_PER_UM};
use anyhow::{anyhow, Context};
use serde_json::{json, Map, Value};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CouplingArg {
    /// Same physical k_bs, c_bs, f_bs, σ_bs per connection at every Nv (the paper's choice).
    PerConnection,
    /// Each connection lumps NV_FULL/Nv junctional complexes: all four × NV_FULL/Nv.
    Lumped,
}

/// Derive the model parameters of a cell (springs, bending, viscosity, coupling).
///
/// Physical defaults are Table S1 of the paper; the unit system is set by the --match-*
/// options (see `rbc units --help`). Spring parameters are matched at the mean stress-free
/// spring length: the mean edge of the generated biconcave mesh with --nv vertices, or
/// --l0-um. With neither, Nv = 500.
#[derive(Debug, clap::Args)]
pub struct ParamsArgs {
    #[command(flatten)]
    pub matched: MatchArgs,
    /// Vertex count of the biconcave mesh whose edges are the stress-free springs.
    #[arg(long)]
    pub nv: Option<usize>,
    /// Mean stress-free spring length in µm, instead of the mesh's (with --nv, overrides it).
    #[arg(long)]
    pub l0_um: Option<f64>,
    /// Shear modulus preset: default (Table S1, 6 µN/m), healthy-37 (6.2), healthy-41 (4.9),
    /// ring-37 (14.5), ring-41 (20.4) (Table S2, µN/m).
    #[arg(long, default_value = "default", value_parser = preset_names())]
    pub preset: String,
    /// Cytoskeleton shear modulus µs in µN/m (= pN/µm); overrides --preset.
    #[arg(long)]
    pub mu_s_un_per_m: Option<f64>,
    /// Bilayer bending modulus kc in J.
    #[arg(long, default_value = "2.4e-19")]
    pub kc_j: f64,
    /// Cytoskeleton membrane viscosity ηs in Pa·s·µm: the paper's "Pa s" figure, a 2-D
    /// viscosity with its 1 µm length unit folded in (0.372 → 3.72e-7 Pa·s·m).
    #[arg(long, default_value_t = 0.372)]
    pub eta_s_pa_s_um: f64,
    /// Bilayer membrane viscosity ηb in Pa·s·µm (as --eta-s-pa-s-um).
    #[arg(long, default_value_t = 0.008)]
    pub eta_b_pa_s_um: f64,
    /// One-component model only: total membrane viscosity in Pa·s·µm (default ηs + ηb).
    #[arg(long, requires = "one_component")]
    pub eta_m_pa_s_um: Option<f64>,
    /// Coupling spring constant k_bs per connection in pN/µm.
    #[arg(long, default_value_t = 46.0)]
    pub kbs_pn_per_um: f64,
    /// Coupling tangential friction f_bs per connection in pN·s/µm (the paper prints the unit
    /// as pN·µm⁻¹·s⁻¹, which is not a friction coefficient).
    #[arg(long, default_value_t = 0.194)]
    pub fbs_pn_s_per_um: f64,
    /// Coupling normal damping c_bs per connection in pN·s/µm (default: equal to f_bs).
    #[arg(long)]
    pub cbs_pn_s_per_um: Option<f64>,
    /// Coupling bond strength σ_bs per connection in pN.
    #[arg(long, default_value_t = 10.0)]
    pub sigma_bs_pn: f64,
    /// Bilayer local area constraint k_l (model units of energy/area).
    #[arg(long, default_value_t = 5000.0)]
    pub kl: f64,
    /// Global volume constraint k_v (model units of energy/volume).
    #[arg(long, default_value_t = 5000.0)]
    pub kv: f64,
    /// x0 = l0/lm (dimensionless; the paper's lm = 2.2 l0). A fraction a/b is accepted.
    #[arg(long, default_value = "1/2.2", value_parser = number)]
    pub x0: f64,
    /// Repulsion exponent n of the power term (integer ≥ 2).
    #[arg(long, default_value_t = 2)]
    pub n: i32,
    /// γC/γT of the membrane viscosity (dimensionless; must exceed 1/3, S17). A fraction
    /// a/b is accepted.
    #[arg(long, default_value = "1/2", value_parser = number)]
    pub gamma_ratio: f64,
    /// Coarse-graining of the coupling constants.
    #[arg(long, value_enum, default_value_t = CouplingArg::PerConnection)]
    pub coupling: CouplingArg,
    /// Vertex count of the full-resolution cell for --coupling lumped.
    #[arg(long, default_value_t = PAPER_FULL_NV)]
    pub nv_full: usize,
    /// Mean isotropic tension T̄ of the cytoskeleton at rest in pN/µm (positive = tensile),
    /// e.g. -30. Selects the prestressed WLC + C/A network (S7) instead of WLC+POW.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "one_component")]
    pub prestress_pn_per_um: Option<f64>,
    /// Derive the one-component model of Fedosov et al. 2010 instead of the two-component one.
    #[arg(long)]
    pub one_component: bool,
    /// One-component model: local area constraint k_d (model units of energy/area).
    #[arg(long, default_value_t = 100.0)]
    pub kd: f64,
    /// One-component model: global area constraint k_a (model units of energy/area).
    #[arg(long, default_value_t = 4900.0)]
    pub ka: f64,
    /// Print machine-readable JSON.
    #[arg(long)]
    pub json: bool,
}

/// A number, or a fraction `a/b` of two numbers.
fn number(text: &str) -> Result<f64, String> {
    let parse = |t: &str| t.trim().parse::<f64>().map_err(|e| format!("{t:?}: {e}"));
    match text.split_once('/') {
        Some((a, b)) => Ok(parse(a)? / parse(b)?),
        None => parse(text),
    }
}

fn preset_names() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(ShearModulusPreset::ALL.map(|p| p.name()))
}

/// One reported parameter.
struct Row {
    key: &'static str,
    symbol: &'static str,
    model: f64,
    /// SI value and unit, if the parameter has a physical counterpart.
    si: Option<(f64, String)>,
    /// The value in the unit people quote (µm, µN/m, pN·s/µm, ...), for the table.
    shown: String,
    formula: String,
}

/// Builds rows, converting each model value to SI with its dimension.
struct Report<'a> {
    units: &'a Units,
    rows: Vec<Row>,
}

/// A display unit: the SI value is multiplied by `factor`.
struct Shown(&'static str, f64);

const UM: Shown = Shown("µm", 1e6);
const UN_PER_M: Shown = Shown("µN/m", 1e6);
const PN_UM: Shown = Shown("pN/µm", 1e6);
const PN_S_UM: Shown = Shown("pN·s/µm", 1e6);
const PA_S_UM: Shown = Shown("Pa·s·µm", 1e6);
const PN: Shown = Shown("pN", 1e12);

impl Report<'_> {
    fn dimensionless(&mut self, key: &'static str, symbol: &'static str, model: f64, formula: impl Into<String>) {
        self.rows.push(Row { key, symbol, model, si: None, shown: String::new(), formula: formula.into() });
    }

    fn quantity(&mut self, key: &'static str, symbol: &'static str, model: f64, q: Quantity, shown: Option<Shown>, formula: impl Into<String>) {
        self.dimension(key, symbol, model, q.dimension(), q.si_unit(), shown, formula)
    }

    #[allow(clippy::too_many_arguments)]
    fn dimension(
        &mut self,
        key: &'static str,
        symbol: &'static str,
        model: f64,
        d: Dimension,
        si_unit: &str,
        shown: Option<Shown>,
        formula: impl Into<String>,
    ) {
        let si = self.units.to_si_dim(d, model);
        let shown = match shown {
            Some(Shown(unit, factor)) => format!("{} {unit}", g(si * factor)),
            None => format!("{} {si_unit}", g(si)),
        };
        self.rows.push(Row { key, symbol, model, si: Some((si, si_unit.to_string())), shown, formula: formula.into() });
    }

    fn network(&mut self, net: &SpringNetwork, l0_source: &str) {
        let n = net.law.n;
        self.quantity("kbt", "kBT", net.law.kbt, Quantity::Energy, None, "kB T / E'  (S22)");
        self.quantity("mean_l0", "l0", net.mean_l0, Quantity::Length, Some(UM), l0_source.to_string());
        self.dimensionless("x0", "x0", net.x0, "l0/lm (paper: lm = 2.2 l0)");
        self.quantity("mean_lm", "lm", net.mean_l_max(), Quantity::Length, Some(UM), "l0/x0, per spring with its own l0");
        self.quantity("mu0", "µ0", net.shear_modulus, Quantity::Tension, Some(UN_PER_M), "µs/µ'");
        let w = "W(x0) = 1/(4(1-x0)²) - 1/4 + x0";
        match net.repulsion {
            Repulsion::Power => {
                self.dimensionless("n", "n", n as f64, "repulsion exponent (S6)");
                self.quantity(
                    "p",
                    "p",
                    net.law.p,
                    Quantity::Length,
                    Some(Shown("nm", 1e9)),
                    format!("√3 kBT [x0/(2(1-x0)³) + x0 + n W(x0)] / (4 l0 µ0), {w}"),
                );
                self.dimension(
                    "kp_mean",
                    "kp",
                    net.mean_kp(),
                    kp_dimension(n),
                    &if n == 2 { "J·m".to_string() } else { format!("J·m^{}", n - 1) },
                    None,
                    "l0^n (kBT/p) W(x0): force-free at l0; per spring with its own l0",
                );
            }
            Repulsion::Area { tension } => {
                self.quantity("prestress", "T̄", tension, Quantity::Tension, Some(PN_UM), "T̄^P/µ'  (positive = tensile)");
                self.quantity(
                    "p",
                    "p",
                    net.law.p,
                    Quantity::Length,
                    Some(Shown("nm", 1e9)),
                    format!("√3 kBT [x0/(2(1-x0)³) + x0 + 3 W(x0)] / (4 l0 µ0), {w}"),
                );
                let c = net.mean_repulsion_constant().expect("checked when the network was built");
                self.dimension(
                    "c_mean",
                    "C",
                    c,
                    C_DIMENSION,
                    "J·m²",
                    None,
                    "A0² (√3 f/l0 - T̄), f = (kBT/p) W(x0) (S7); per triangle A0 (f P0/4 - T̄ A0)",
                );
            }
        }
        self.quantity(
            "network_area_modulus",
            "K_net",
            net.area_modulus,
            Quantity::Tension,
            Some(UN_PER_M),
            match net.repulsion {
                Repulsion::Power => "2 µ0 (stress-free triangular network)",
                Repulsion::Area { .. } => "2 (µ0 - T̄)",
            },
        );
    }

    fn viscosity(&mut self, keys: [&'static str; 3], symbols: [&'static str; 3], v: &MembraneViscosity, ratio: f64) {
        let mv = Quantity::MembraneViscosity;
        self.quantity(keys[0], symbols[0], v.eta, mv, Some(PA_S_UM), "2-D viscosity / (η' r'); paper's \"Pa s\" = Pa·s·µm");
        self.quantity(keys[1], symbols[1], v.gamma_t, Quantity::Friction, Some(PN_S_UM), format!("η / (√3 (1 + r/4)), r = γC/γT = {}  (S18)", g(ratio)));
        self.quantity(keys[2], symbols[2], v.gamma_c, Quantity::Friction, Some(PN_S_UM), "r γT; S17 needs 3γC > γT");
    }

    fn json(&self) -> Value {
        let mut map = Map::new();
        for r in &self.rows {
            let mut entry = json!({"symbol": r.symbol, "model": r.model, "formula": r.formula});
            if let Some((si, unit)) = &r.si {
                entry["si"] = json!(si);
                entry["si_unit"] = json!(unit);
            }
            map.insert(r.key.to_string(), entry);
        }
        Value::Object(map)
    }

    fn print(&self) {
        println!("  {:<21} {:<6} {:>12}   {:<20} formula", "parameter", "symbol", "model", "physical");
        for r in &self.rows {
            println!("  {:<21} {:<6} {:>12}   {:<20} {}", r.key, r.symbol, g(r.model), r.shown, r.formula);
        }
    }
}

/// Mean, min and max edge length (µm) of the biconcave mesh with `nv` vertices, and its
/// triangles' (perimeter, area) in µm and µm².
struct MeshStats {
    mean: f64,
    min: f64,
    max: f64,
    triangles: Vec<(f64, f64)>,
}

fn mesh_stats(nv: usize) -> anyhow::Result<MeshStats> {
    let mesh = generate::biconcave(nv).with_context(|| format!("generating the biconcave mesh with Nv = {nv}"))?;
    let topo = mesh.validate()?;
    let v = &mesh.vertices;
    let lengths: Vec<f64> = topo.edges.iter().map(|e| (v[e[1] as usize] - v[e[0] as usize]).norm()).collect();
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize]);
            ((b - a).norm() + (c - b).norm() + (a - c).norm(), triangle_area(&a, &b, &c))
        })
        .collect();
    Ok(MeshStats {
        mean: lengths.iter().sum::<f64>() / lengths.len() as f64,
        min: lengths.iter().copied().fold(f64::INFINITY, f64::min),
        max: lengths.iter().copied().fold(0.0, f64::max),
        triangles,
    })
}

pub fn run(args: ParamsArgs) -> anyhow::Result<()> {
    let units = args.matched.units()?;
    let nv = match (args.nv, args.l0_um) {
        (None, None) => Some(500),
        (nv, _) => nv,
    };
    let mesh = nv.map(mesh_stats).transpose()?;
    let (l0_um, l0_source) = match (args.l0_um, &mesh) {
        (Some(l), _) => (l, "given (--l0-um) / r'".to_string()),
        (None, Some(m)) => (m.mean, format!("mean edge of the Nv = {} biconcave mesh / r'", nv.unwrap_or(0))),
        (None, None) => anyhow::bail!("give --nv or --l0-um"),
    };
    let mean_l0 = units.to_model(Quantity::Length, l0_um * 1e-6);
    let preset = ShearModulusPreset::from_name(&args.preset).ok_or_else(|| anyhow!("unknown preset {}", args.preset))?;
    let shear_modulus = args.mu_s_un_per_m.map_or(preset.value(), |mu| mu * PN_PER_UM);

    let kc_model = units.to_model(Quantity::Energy, args.kc_j);
    let mut report = Report { units: &units, rows: Vec::new() };
    let network;
    let variant;
    if args.one_component {
        variant = "one-component (Fedosov et al. 2010)";
        let inputs = OneComponentInputs {
            shear_modulus,
            bending_modulus: args.kc_j,
            membrane_viscosity: paper_membrane_viscosity(args.eta_m_pa_s_um.unwrap_or(args.eta_s_pa_s_um + args.eta_b_pa_s_um)),
            kd: args.kd,
            ka: args.ka,
            kv: args.kv,
            x0: args.x0,
            n: args.n,
            gamma_ratio: args.gamma_ratio,
        };
        let p = OneComponent::derive(&inputs, &units, mean_l0)?;
        network = p.network;
        report.network(&p.network, &l0_source);
        report.quantity("kc", "kc", kc_model, Quantity::Energy, None, "kc^P / E'");
        report.quantity("kb", "kb", p.kb, Quantity::Energy, None, "2 kc/√3  (S8)");
        report.quantity("kd", "kd", p.kd, Quantity::Tension, None, "local area: Σ kd (A - A0)²/(2 A0)");
        report.quantity("ka", "ka", p.ka, Quantity::Tension, None, "global area: ka (A - A0)²/(2 A0)");
        report.quantity("kv", "kv", p.kv, Quantity::Pressure, None, "volume: kv (V - V0)²/(2 V0)");
        report.quantity("area_modulus", "K", p.area_modulus, Quantity::Tension, Some(UN_PER_M), "2 µ0 + ka + kd");
        report.quantity("young_modulus", "Y", p.young_modulus, Quantity::Tension, Some(UN_PER_M), "4 K µ0 / (K + µ0)");
        report.viscosity(["eta_m", "gamma_t", "gamma_c"], ["η_m", "γT", "γC"], &p.viscosity, args.gamma_ratio);
    } else {
        variant = if args.prestress_pn_per_um.is_some() {
            "two-component, prestressed cytoskeleton (WLC + C/A)"
        } else {
            "two-component, stress-free cytoskeleton (WLC+POW)"
        };
        let inputs = TwoComponentInputs {
            shear_modulus,
            bending_modulus: args.kc_j,
            cytoskeleton_viscosity: paper_membrane_viscosity(args.eta_s_pa_s_um),
            bilayer_viscosity: paper_membrane_viscosity(args.eta_b_pa_s_um),
            coupling_stiffness: args.kbs_pn_per_um * PN_PER_UM,
            coupling_damping: args.cbs_pn_s_per_um.unwrap_or(args.fbs_pn_s_per_um) * PN_S_PER_UM,
            coupling_friction: args.fbs_pn_s_per_um * PN_S_PER_UM,
            coupling_strength: args.sigma_bs_pn * 1e-12,
            kl: args.kl,
            kv: args.kv,
            x0: args.x0,
            n: args.n,
            gamma_ratio: args.gamma_ratio,
            coupling_scaling: match args.coupling {
                CouplingArg::PerConnection => CouplingScaling::PerConnection,
                CouplingArg::Lumped => CouplingScaling::Lumped { nv_full: args.nv_full },
            },
            prestress: args.prestress_pn_per_um.map(|t| t * PN_PER_UM),
        };
        let p = TwoComponent::derive(&inputs, &units, Geometry { mean_l0, nv })?;
        network = p.cytoskeleton;
        report.network(&p.cytoskeleton, &l0_source);
        report.quantity("kc", "kc", kc_model, Quantity::Energy, None, "kc^P / E'");
        report.quantity("kb", "kb", p.kb, Quantity::Energy, None, "2 kc/√3  (S8)");
        report.quantity("kl", "kl", p.kl, Quantity::Tension, None, "local area: Σ kl (A - A0)²/(2 A0)  (S9)");
        report.quantity("kv", "kv", p.kv, Quantity::Pressure, None, "volume: kv (V - V0)²/(2 V0)  (S9)");
        report.viscosity(["eta_s", "gamma_t_s", "gamma_c_s"], ["ηs", "γT_s", "γC_s"], &p.cytoskeleton_viscosity, args.gamma_ratio);
        report.viscosity(["eta_b", "gamma_t_b", "gamma_c_b"], ["ηb", "γT_b", "γC_b"], &p.bilayer_viscosity, args.gamma_ratio);
        let c = &p.coupling;
        let per = if c.factor == 1.0 { "per connection".to_string() } else { format!("× {:.4} (lumped)", c.factor) };
        report.dimensionless("coupling_factor", "×", c.factor, "1 per connection; NV_FULL/Nv lumped");
        report.quantity("kbs", "k_bs", c.kbs, Quantity::SpringConstant, Some(PN_UM), format!("k_bs/(N'/r'), {per}"));
        report.quantity("cbs", "c_bs", c.cbs, Quantity::Friction, Some(PN_S_UM), format!("c_bs/(N'τ'/r'), {per}"));
        report.quantity("fbs", "f_bs", c.fbs, Quantity::Friction, Some(PN_S_UM), format!("f_bs/(N'τ'/r'), {per}"));
        report.quantity("sigma_bs", "σ_bs", c.sigma_bs, Quantity::Force, Some(PN), format!("σ_bs/N', {per}"));
    }

    // Per-spring and per-triangle ranges over the mesh, in model units.
    let r_um = units.length * 1e6;
    let mut ranges = Map::new();
    if let Some(m) = &mesh {
        ranges.insert("l0_min".into(), json!(m.min / r_um));
        ranges.insert("l0_max".into(), json!(m.max / r_um));
        if network.repulsion == Repulsion::Power {
            // kp ∝ l0^n: its extremes are those of l0.
            let kp = |l_um: f64| network.spring_rest(l_um / r_um).kp;
            ranges.insert("kp_min".into(), json!(kp(m.min)));
            ranges.insert("kp_max".into(), json!(kp(m.max)));
        } else {
            let mut cs = Vec::with_capacity(m.triangles.len());
            for &(perimeter, area) in &m.triangles {
                cs.push(network.repulsion_constant(perimeter / r_um, area / (r_um * r_um))?);
            }
            ranges.insert("c_min".into(), json!(cs.iter().copied().fold(f64::INFINITY, f64::min)));
            ranges.insert("c_max".into(), json!(cs.iter().copied().fold(0.0, f64::max)));
        }
    }

    if args.json {
        let out = json!({
            "variant": variant,
            "nv": nv,
            "params": report.json(),
            "mesh_ranges": ranges,
            "units": units_json(&units),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    print_units(&units);
    println!();
    println!("Parameters: {variant}{}", nv.map_or(String::new(), |n| format!(", Nv = {n}")));
    report.print();
    if !ranges.is_empty() {
        println!();
        println!("  over the mesh (model units):");
        for (k, v) in &ranges {
            println!("    {k:<8} {}", g(v.as_f64().unwrap_or(f64::NAN)));
        }
    }
    Ok(())
}
