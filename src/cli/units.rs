//! `rbc units`: the model's unit system from three matched quantities (eqs. S19–S27), and
//! conversions of single values both ways.

use crate::model::units::{g, Quantity, UnitMatch, Units, ZERO_CELSIUS};
use anyhow::{anyhow, Context};
use serde_json::{json, Map, Value};

/// The three matches and the temperature. Shared with `rbc params`.
#[derive(Debug, Clone, clap::Args)]
pub struct MatchArgs {
    /// D0^M: the cell diameter in model units.
    #[arg(long, default_value_t = 7.82)]
    pub match_d0_model: f64,
    /// D0^P: the same diameter in µm.
    #[arg(long, default_value_t = 7.82)]
    pub match_d0_um: f64,
    /// µ^M: the matched shear modulus in model units.
    #[arg(long, default_value_t = 12.125)]
    pub match_mu_model: f64,
    /// µ^P: the same shear modulus in µN/m (= pN/µm).
    #[arg(long, default_value_t = 4.725)]
    pub match_mu_un_per_m: f64,
    /// η^M: the matched (3-D, fluid) viscosity in model units.
    #[arg(long, default_value_t = 1.8)]
    pub match_eta_model: f64,
    /// η^P: the same viscosity in mPa·s (the default is the cytosol, 6 mPa·s).
    #[arg(long, default_value_t = 6.0)]
    pub match_eta_mpa_s: f64,
    /// Physical temperature in °C (sets kBT^P; kBT^M follows by S22).
    #[arg(long, default_value_t = 37.0)]
    pub temperature_c: f64,
}

impl MatchArgs {
    pub fn units(&self) -> anyhow::Result<Units> {
        let matched = UnitMatch {
            diameter_model: self.match_d0_model,
            diameter_si: self.match_d0_um * 1e-6,
            shear_modulus_model: self.match_mu_model,
            shear_modulus_si: self.match_mu_un_per_m * 1e-6,
            viscosity_model: self.match_eta_model,
            viscosity_si: self.match_eta_mpa_s * 1e-3,
            temperature: self.temperature_c + ZERO_CELSIUS,
        };
        Ok(Units::new(matched)?)
    }
}

/// Convert physical to model units from three matched quantities (eqs. S19-S27).
///
/// The defaults are the paper's tank-treading example (D0^M = 7.82, µ^M = 12.125, η^M = 1.8
/// against 7.82 µm, 4.725 µN/m, 6 mPa·s, at 37 °C). Every other scale follows from these.
#[derive(Debug, clap::Args)]
pub struct UnitsArgs {
    #[command(flatten)]
    pub matched: MatchArgs,
    /// Convert a physical value to model units: QUANTITY=VALUE with VALUE in the quantity's SI
    /// unit (length m, area m², volume m³, time s, mass kg, energy J, force N, tension N/m,
    /// spring_constant N/m, friction N·s/m, viscosity Pa·s, membrane_viscosity Pa·s·m,
    /// pressure Pa, velocity m/s, rate 1/s). Repeatable.
    #[arg(long, value_name = "QUANTITY=VALUE")]
    pub to_model: Vec<String>,
    /// Convert a model value to physical SI units: QUANTITY=VALUE (names as for --to-model).
    /// Repeatable.
    #[arg(long, value_name = "QUANTITY=VALUE")]
    pub to_si: Vec<String>,
    /// Print machine-readable JSON (the time scale is under `time_scale_s`).
    #[arg(long)]
    pub json: bool,
}

/// One requested conversion.
struct Conversion {
    quantity: Quantity,
    si: f64,
    model: f64,
}

fn parse_conversion(text: &str) -> anyhow::Result<(Quantity, f64)> {
    let (name, value) = text.split_once('=').ok_or_else(|| anyhow!("expected QUANTITY=VALUE, got {text:?}"))?;
    let quantity = Quantity::from_name(name.trim()).ok_or_else(|| {
        let names: Vec<_> = Quantity::ALL.iter().map(|q| q.name()).collect();
        anyhow!("unknown quantity {name:?}; known: {}", names.join(", "))
    })?;
    let value: f64 = value.trim().parse().with_context(|| format!("value of {name}: {value:?}"))?;
    Ok((quantity, value))
}

/// The unit system as JSON: the inputs, kBT, every scale under `<quantity>_scale_<unit>`.
pub fn units_json(units: &Units) -> Value {
    let mut map = Map::new();
    map.insert("inputs".into(), serde_json::to_value(units.matched).expect("plain numbers"));
    map.insert("kbt_j".into(), json!(units.kbt_si));
    map.insert("kbt_model".into(), json!(units.kbt_model));
    for q in Quantity::ALL {
        map.insert(q.scale_key(), json!(units.scale(q)));
    }
    map.insert(
        "formulas".into(),
        Value::Object(Quantity::ALL.iter().map(|q| (q.scale_key(), json!(q.formula()))).collect()),
    );
    Value::Object(map)
}

/// The unit system as a table for people.
pub fn print_units(units: &Units) {
    let m = &units.matched;
    println!(
        "Model units from three matches (eqs. S19-S27), T = {:.2} °C ({:.2} K)",
        m.temperature - ZERO_CELSIUS,
        m.temperature
    );
    println!("  {:<16} {:>12}   physical", "matched", "model");
    println!("  {:<16} {:>12}   {} µm", "diameter D0", g(m.diameter_model), g(m.diameter_si * 1e6));
    println!("  {:<16} {:>12}   {} µN/m", "shear modulus µ", g(m.shear_modulus_model), g(m.shear_modulus_si * 1e6));
    println!("  {:<16} {:>12}   {} mPa·s", "viscosity η", g(m.viscosity_model), g(m.viscosity_si * 1e3));
    println!();
    println!("  kBT^P = kB T = {} J;  kBT^M = kBT^P / E' = {}  (S22)", g(units.kbt_si), g(units.kbt_model));
    println!();
    println!("  {:<19} {:>22}   formula", "quantity", "1 model unit =");
    for q in Quantity::ALL {
        println!("  {:<19} {:>14} {:<7}   {}", q.name(), g(units.scale(q)), q.si_unit(), q.formula());
    }
}

pub fn run(args: UnitsArgs) -> anyhow::Result<()> {
    let units = args.matched.units()?;
    let mut conversions = Vec::new();
    for text in &args.to_model {
        let (quantity, si) = parse_conversion(text)?;
        conversions.push(Conversion { quantity, si, model: units.to_model(quantity, si) });
    }
    for text in &args.to_si {
        let (quantity, model) = parse_conversion(text)?;
        conversions.push(Conversion { quantity, si: units.to_si(quantity, model), model });
    }
    if args.json {
        let mut out = units_json(&units);
        let list: Vec<Value> = conversions
            .iter()
            .map(|c| json!({"quantity": c.quantity.name(), "si": c.si, "si_unit": c.quantity.si_unit(), "model": c.model}))
            .collect();
        out["conversions"] = Value::Array(list);
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    print_units(&units);
    if !conversions.is_empty() {
        println!();
        println!("  conversions");
        for c in &conversions {
            println!("  {:<19} {:>14} {:<7} = {:>14} model units", c.quantity.name(), g(c.si), c.quantity.si_unit(), g(c.model));
        }
    }
    Ok(())
}
