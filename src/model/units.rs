//! Physical ↔ model unit conversion (eqs. S19–S27).
//!
//! The user matches three quantities between the physical cell and the model: a length (the
//! cell diameter D0), a shear modulus (µ) and a viscosity (η). Everything else follows:
//!
//! - length      `r' = D0^P / D0^M` (S19),
//! - modulus     `µ' = µ^P / µ^M` (N/m per model unit),
//! - energy      `E' = µ' r'²`, so `kBT^M = kBT^P / E' = (µ^M/µ^P)(D0^M/D0^P)² kBT^P` (S21–S22),
//! - force       `N' = E' / r' = µ' r'` (S23–S24),
//! - time        `τ' = (D0^P/D0^M)(η^P/η^M)(µ^M/µ^P)` s `= r' η' / µ'` (S25–S27),
//! - mass        `m' = N' τ'² / r'`.
//!
//! Every other scale is the product of powers of `r'`, `m'` and `τ'` given by its SI
//! [`Dimension`], so no scale has a formula of its own that could drift from the others.
//!
//! The paper quotes membrane viscosities and the coupling friction in units that are not the
//! ones the formulas need; [`paper_membrane_viscosity`] and [`PN_S_PER_UM`] make those
//! conversions explicit (see docs/units.md).

use serde::Serialize;
use thiserror::Error;

/// Boltzmann constant (J/K, exact in the 2019 SI).
pub const BOLTZMANN: f64 = 1.380_649e-23;
/// 0 °C in kelvin.
pub const ZERO_CELSIUS: f64 = 273.15;
/// The length the paper folds into its membrane viscosities: its "0.372 Pa s" is a 2-D
/// viscosity `0.372 Pa·s × 1 µm = 3.72e-7 Pa·s·m` (= N·s/m).
pub const PAPER_MEMBRANE_LENGTH: f64 = 1e-6;
/// One pN·s/µm in N·s/m. The paper prints the coupling friction f_bs as "pN·µm⁻¹·s⁻¹", which
/// is not a friction coefficient (force per velocity); the value is 0.194 pN·s/µm.
pub const PN_S_PER_UM: f64 = 1e-6;
/// One pN/µm (= µN/m) in N/m.
pub const PN_PER_UM: f64 = 1e-6;

/// A paper membrane viscosity "in Pa s" (value × 1 µm) as a 2-D viscosity in Pa·s·m.
pub fn paper_membrane_viscosity(value_pa_s: f64) -> f64 {
    value_pa_s * PAPER_MEMBRANE_LENGTH
}

/// A physical dimension as exponents of length, mass and time (SI base units m, kg, s).
/// Exponents are real so that `kp` (energy × length^(n-1)) has one too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Dimension {
    pub length: f64,
    pub mass: f64,
    pub time: f64,
}

impl Dimension {
    pub const fn new(length: f64, mass: f64, time: f64) -> Dimension {
        Dimension { length, mass, time }
    }
    pub const NONE: Dimension = Dimension::new(0.0, 0.0, 0.0);
    pub const LENGTH: Dimension = Dimension::new(1.0, 0.0, 0.0);
    pub const ENERGY: Dimension = Dimension::new(2.0, 1.0, -2.0);
    /// Product of two dimensions (exponents add).
    pub fn times(self, other: Dimension) -> Dimension {
        Dimension::new(self.length + other.length, self.mass + other.mass, self.time + other.time)
    }
    /// This dimension raised to a power (exponents scale).
    pub fn pow(self, k: f64) -> Dimension {
        Dimension::new(self.length * k, self.mass * k, self.time * k)
    }
}

/// The quantities the converter knows by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Quantity {
    Length,
    Area,
    Volume,
    Time,
    Mass,
    Energy,
    Force,
    /// Membrane tension and 2-D elastic moduli (shear, area), N/m.
    Tension,
    /// Spring constant (force per length), N/m.
    SpringConstant,
    /// Friction coefficient (force per velocity), N·s/m.
    Friction,
    /// 3-D (fluid) viscosity, Pa·s.
    Viscosity,
    /// 2-D (membrane) viscosity, Pa·s·m = N·s/m.
    MembraneViscosity,
    Pressure,
    Velocity,
    Rate,
}

impl Quantity {
    pub const ALL: [Quantity; 15] = [
        Quantity::Length,
        Quantity::Area,
        Quantity::Volume,
        Quantity::Time,
        Quantity::Mass,
        Quantity::Energy,
        Quantity::Force,
        Quantity::Tension,
        Quantity::SpringConstant,
        Quantity::Friction,
        Quantity::Viscosity,
        Quantity::MembraneViscosity,
        Quantity::Pressure,
        Quantity::Velocity,
        Quantity::Rate,
    ];

    pub fn dimension(self) -> Dimension {
        use Quantity::*;
        let d = Dimension::new;
        match self {
            Length => d(1.0, 0.0, 0.0),
            Area => d(2.0, 0.0, 0.0),
            Volume => d(3.0, 0.0, 0.0),
            Time => d(0.0, 0.0, 1.0),
            Mass => d(0.0, 1.0, 0.0),
            Energy => d(2.0, 1.0, -2.0),
            Force => d(1.0, 1.0, -2.0),
            Tension | SpringConstant => d(0.0, 1.0, -2.0),
            Friction | MembraneViscosity => d(0.0, 1.0, -1.0),
            Viscosity => d(-1.0, 1.0, -1.0),
            Pressure => d(-1.0, 1.0, -2.0),
            Velocity => d(1.0, 0.0, -1.0),
            Rate => d(0.0, 0.0, -1.0),
        }
    }

    /// Short name used on the command line (`--to-model time=1e-3`) and in JSON keys.
    pub fn name(self) -> &'static str {
        use Quantity::*;
        match self {
            Length => "length",
            Area => "area",
            Volume => "volume",
            Time => "time",
            Mass => "mass",
            Energy => "energy",
            Force => "force",
            Tension => "tension",
            SpringConstant => "spring_constant",
            Friction => "friction",
            Viscosity => "viscosity",
            MembraneViscosity => "membrane_viscosity",
            Pressure => "pressure",
            Velocity => "velocity",
            Rate => "rate",
        }
    }

    pub fn from_name(name: &str) -> Option<Quantity> {
        Quantity::ALL.into_iter().find(|q| q.name() == name)
    }

    /// The SI unit of one model unit of this quantity.
    pub fn si_unit(self) -> &'static str {
        use Quantity::*;
        match self {
            Length => "m",
            Area => "m²",
            Volume => "m³",
            Time => "s",
            Mass => "kg",
            Energy => "J",
            Force => "N",
            Tension | SpringConstant => "N/m",
            Friction => "N·s/m",
            Viscosity => "Pa·s",
            MembraneViscosity => "Pa·s·m",
            Pressure => "Pa",
            Velocity => "m/s",
            Rate => "1/s",
        }
    }

    /// The unit as it appears in a JSON key: ASCII, `_per_` for a quotient.
    pub fn si_unit_key(self) -> &'static str {
        use Quantity::*;
        match self {
            Length => "m",
            Area => "m2",
            Volume => "m3",
            Time => "s",
            Mass => "kg",
            Energy => "j",
            Force => "n",
            Tension | SpringConstant => "n_per_m",
            Friction => "n_s_per_m",
            Viscosity => "pa_s",
            MembraneViscosity => "pa_s_m",
            Pressure => "pa",
            Velocity => "m_per_s",
            Rate => "per_s",
        }
    }

    /// JSON key of this scale, e.g. `time_scale_s`.
    pub fn scale_key(self) -> String {
        format!("{}_scale_{}", self.name(), self.si_unit_key())
    }

    /// How the scale follows from the three matches, for people.
    pub fn formula(self) -> &'static str {
        use Quantity::*;
        match self {
            Length => "r' = D0^P / D0^M  (S19)",
            Area => "r'²",
            Volume => "r'³",
            Time => "τ' = (D0^P/D0^M)(η^P/η^M)(µ^M/µ^P) s = r' η'/µ'  (S27)",
            Mass => "m' = N' τ'² / r'",
            Energy => "E' = (µ^P/µ^M) r'²; kBT^M = kBT^P/E'  (S21-S22)",
            Force => "N' = E'/r' = (µ^P/µ^M)(D0^P/D0^M)  (S24)",
            Tension => "µ' = µ^P/µ^M = N'/r'  (matched)",
            SpringConstant => "N'/r'",
            Friction => "N' τ'/r'",
            Viscosity => "η' = η^P/η^M = N' τ'/r'²  (matched)",
            MembraneViscosity => "η' r' = N' τ'/r'",
            Pressure => "N'/r'²",
            Velocity => "r'/τ'",
            Rate => "1/τ'",
        }
    }
}

/// The three matched quantities and the physical temperature. Each pair is the value of the
/// same quantity in model units and in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitMatch {
    /// D0^M: cell diameter in model units.
    pub diameter_model: f64,
    /// D0^P: cell diameter (m).
    pub diameter_si: f64,
    /// µ^M: shear modulus in model units.
    pub shear_modulus_model: f64,
    /// µ^P: shear modulus (N/m).
    pub shear_modulus_si: f64,
    /// η^M: viscosity in model units.
    pub viscosity_model: f64,
    /// η^P: viscosity (Pa·s).
    pub viscosity_si: f64,
    /// Physical temperature (K).
    pub temperature: f64,
}

impl UnitMatch {
    /// The paper's tank-treading example: D0^M = 7.82, µ^M = 12.125, η^M = 1.8 against
    /// 7.82 µm, 4.725 µN/m and 6 mPa·s (the cytosol), at 37 °C.
    pub fn paper_tank_treading() -> UnitMatch {
        UnitMatch {
            diameter_model: 7.82,
            diameter_si: 7.82e-6,
            shear_modulus_model: 12.125,
            shear_modulus_si: 4.725e-6,
            viscosity_model: 1.8,
            viscosity_si: 6e-3,
            temperature: ZERO_CELSIUS + 37.0,
        }
    }
}

impl Default for UnitMatch {
    fn default() -> Self {
        UnitMatch::paper_tank_treading()
    }
}

/// An input the converter cannot use.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UnitsError {
    #[error("{name} must be positive and finite, got {value}")]
    NotPositive { name: &'static str, value: f64 },
}

/// The model's unit system: what one model unit of each quantity is in SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Units {
    pub matched: UnitMatch,
    /// r' (m).
    pub length: f64,
    /// τ' (s).
    pub time: f64,
    /// m' (kg).
    pub mass: f64,
    /// kBT^P (J).
    pub kbt_si: f64,
    /// kBT^M: the thermal energy in model units (S22).
    pub kbt_model: f64,
}

impl Units {
    pub fn new(matched: UnitMatch) -> Result<Units, UnitsError> {
        let m = &matched;
        for (name, value) in [
            ("D0^M (model diameter)", m.diameter_model),
            ("D0^P (physical diameter)", m.diameter_si),
            ("µ^M (model shear modulus)", m.shear_modulus_model),
            ("µ^P (physical shear modulus)", m.shear_modulus_si),
            ("η^M (model viscosity)", m.viscosity_model),
            ("η^P (physical viscosity)", m.viscosity_si),
            ("temperature (K)", m.temperature),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(UnitsError::NotPositive { name, value });
            }
        }
        let length = m.diameter_si / m.diameter_model;
        let modulus = m.shear_modulus_si / m.shear_modulus_model;
        let viscosity = m.viscosity_si / m.viscosity_model;
        let energy = modulus * length * length;
        let time = length * viscosity / modulus;
        let force = energy / length;
        let mass = force * time * time / length;
        let kbt_si = BOLTZMANN * m.temperature;
        Ok(Units { matched, length, time, mass, kbt_si, kbt_model: kbt_si / energy })
    }

    /// SI value of one model unit of dimension `d`.
    pub fn scale_of(&self, d: Dimension) -> f64 {
        self.length.powf(d.length) * self.mass.powf(d.mass) * self.time.powf(d.time)
    }

    /// SI value of one model unit of `q`.
    pub fn scale(&self, q: Quantity) -> f64 {
        self.scale_of(q.dimension())
    }

    pub fn to_model(&self, q: Quantity, si: f64) -> f64 {
        si / self.scale(q)
    }

    pub fn to_si(&self, q: Quantity, model: f64) -> f64 {
        model * self.scale(q)
    }

    pub fn to_model_dim(&self, d: Dimension, si: f64) -> f64 {
        si / self.scale_of(d)
    }

    pub fn to_si_dim(&self, d: Dimension, model: f64) -> f64 {
        model * self.scale_of(d)
    }
}

/// `x` with 6 significant digits, fixed-point when that is short, like C's `%g`: how the
/// parameter reports and the decks print physical values.
pub fn g(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let fixed = format!("{:.*}", (5 - e).max(0) as usize, x);
        if fixed.contains('.') {
            fixed.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            fixed
        }
    } else {
        let sci = format!("{x:.5e}");
        let (mantissa, exponent) = sci.split_once('e').expect("{:e} has an exponent");
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        format!("{mantissa}e{exponent}")
    }
}

