//! The fluid regime of a flow scene (docs/regime.md): Reynolds and Mach numbers and the
//! viscous stress against the bulk modulus of the outer DPD fluid, in model and physical units,
//! and the check that a scene stays in the regime its experiment needs.
//!
//! - length: the cell radius `R = D0^M / 2` of the units match;
//! - velocity `U`: `γ̇ R` in shear (tank-treading); the centreline velocity
//!   `u_max = τw H / (4η)` of plane Poiseuille flow in a channel of height `H` (channel flow);
//! - `Re = ρ U R / η` (mass 1 per particle, so the number density is the mass density);
//! - sound speed from the Groot–Warren equation of state `p = ρ kBT + α a ρ²`, `α ≈ 0.101`
//!   (Groot & Warren, J. Chem. Phys. 107, 4423 (1997), eq. 25 with their fit): `c² = dp/dρ =
//!   kBT + 2α a ρ`; `Ma = U / c`;
//! - bulk modulus `K = ρ dp/dρ = ρ c²` and the viscous stress `η γ̇` (`γ̇ = U/R` in shear, the wall
//!   rate `τw/η` in a channel): `ηγ̇/K` is the relative density change the flow's stresses
//!   impose; at low Re it, not Ma², measures compressibility (pressure scales as ηγ̇, not ρU²).
//!
//! η is the measured viscosity of the set (`fluid.viscosity_outer`, from `rbc viscosity`) or,
//! without it, the kinetic-theory estimate of [`dpd_viscosity_estimate`], marked as such.
//! Real cells tank-tread at Re ≈ 1e-5 in a nearly incompressible liquid; the scene is refused
//! when Re, Ma or ηγ̇/K exceeds [`LIMIT`] unless `run.allow_regime` gives the reason to run it.

use super::spec::{Experiment, FluidSpec, Scene};
use super::{SceneError, SourcedScene};
use crate::model::units::{Quantity, Units};

/// Largest Re, Ma and ηγ̇/K a tank-treading or channel-flow scene accepts without
/// `run.allow_regime`: an error of order 10 % from inertia or compressibility.
pub const LIMIT: f64 = 0.1;
/// Groot & Warren's fitted coefficient of the excess pressure `α a ρ²` (valid for ρ > 2).
pub const GROOT_WARREN_ALPHA: f64 = 0.101;

/// Where the viscosity of a regime comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViscositySource {
    Measured,
    /// Kinetic theory; overestimates the measured η by about a third at s = 1/4, γ = 43
    /// (12.0 against 8.79 ± 0.20, docs/viscosity.md).
    Estimated,
}

/// The regime of the outer fluid of a flow scene, in model units (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regime {
    pub flow: &'static str,
    pub radius: f64,
    pub velocity: f64,
    pub shear_rate: f64,
    pub density: f64,
    pub viscosity: f64,
    pub viscosity_source: ViscositySource,
    pub sound_speed: f64,
    pub bulk_modulus: f64,
    pub reynolds: f64,
    pub mach: f64,
    /// ηγ̇ / K.
    pub stress_over_bulk: f64,
}

/// Kinetic-theory viscosity of a DPD fluid with the dissipative weight `(1 − r/rc)^{2s}`
/// (Groot & Warren 1997 eqs. 21–23, weights generalised; Marsh, Backx & Ernst, Phys. Rev. E
/// 56, 1676 (1997)): `η_D = (2π γ ρ² / 15) rc⁵ B(5, 2s+1)` and
/// `η_K = 3 kBT / (2γ · 4π rc³ B(3, 2s+1))` (mass 1), B the beta function. s = 1 gives
/// Groot & Warren's `45 kBT / (4π γ rc³) + 2π γ ρ² rc⁵ / 1575`.
pub fn dpd_viscosity_estimate(kbt: f64, density: f64, gamma: f64, s: f64, rc: f64) -> f64 {
    let e = 2.0 * s;
    let b5 = 24.0 / (1..=5).map(|k| e + k as f64).product::<f64>();
    let b3 = 2.0 / (1..=3).map(|k| e + k as f64).product::<f64>();
    let dissipative = 2.0 * std::f64::consts::PI * gamma * density * density / 15.0 * rc.powi(5) * b5;
    let kinetic = 3.0 * kbt / (2.0 * gamma * 4.0 * std::f64::consts::PI * rc.powi(3) * b3);
    dissipative + kinetic
}

/// `c² = kBT + 2α a ρ` of the Groot–Warren equation of state.
pub fn sound_speed(kbt: f64, repulsion: f64, density: f64) -> f64 {
    (kbt + 2.0 * GROOT_WARREN_ALPHA * repulsion * density).sqrt()
}

impl Regime {
    /// The regime of a flow scene, `None` for a scene without imposed flow (or fluid).
    pub fn of(scene: &Scene, units: &Units) -> Option<Regime> {
        let f: &FluidSpec = scene.fluid.as_ref()?;
        let kbt = units.kbt_model;
        let repulsion = f.repulsion.unwrap_or(75.0 * kbt / f.density);
        let (viscosity, viscosity_source) = match f.viscosity_outer {
            Some(eta) => (eta, ViscositySource::Measured),
            None => (dpd_viscosity_estimate(kbt, f.density, f.gamma_outer, f.s, f.cutoff), ViscositySource::Estimated),
        };
        let radius = units.matched.diameter_model / 2.0;
        let (flow, velocity, shear_rate) = match &scene.experiment {
            Experiment::TankTreading { shear_rate } => {
                let rate = units.to_model(Quantity::Rate, *shear_rate);
                ("shear, U = γ̇ R", rate * radius, rate)
            }
            Experiment::ChannelFlow { wall_shear_stress, .. } => {
                let tau = units.to_model(Quantity::Pressure, *wall_shear_stress);
                let height = units.to_model(Quantity::Length, scene.domain.size[2] * 1e-6);
                ("channel, U = τw H / 4η (centreline)", tau * height / (4.0 * viscosity), tau / viscosity)
            }
            _ => return None,
        };
        let c = sound_speed(kbt, repulsion, f.density);
        let bulk = f.density * c * c;
        Some(Regime {
            flow,
            radius,
            velocity,
            shear_rate,
            density: f.density,
            viscosity,
            viscosity_source,
            sound_speed: c,
            bulk_modulus: bulk,
            reynolds: f.density * velocity * radius / viscosity,
            mach: velocity / c,
            stress_over_bulk: viscosity * shear_rate / bulk,
        })
    }

    /// The numbers over [`LIMIT`], as `name = value` items.
    pub fn violations(&self) -> Vec<String> {
        [("Re", self.reynolds), ("Ma", self.mach), ("ηγ̇/K", self.stress_over_bulk)]
            .into_iter()
            .filter(|(_, v)| v.is_nan() || *v > LIMIT)
            .map(|(n, v)| format!("{n} = {}", sig(v)))
            .collect()
    }

    /// The report lines of a run's summary and of the deck header (model and physical units).
    pub fn lines(&self, units: &Units, allowed: Option<&str>) -> Vec<String> {
        let si = |q: Quantity, v: f64| units.to_si(q, v);
        let source = match self.viscosity_source {
            ViscositySource::Measured => "measured, fluid.viscosity_outer",
            ViscositySource::Estimated => "kinetic-theory estimate: give fluid.viscosity_outer from rbc viscosity",
        };
        let mut lines = vec![
            format!(
                "fluid regime ({}; R = {} µm): Re = {}, Ma = {}, ηγ̇/K = {} (limit {LIMIT} each, docs/regime.md)",
                self.flow,
                sig(si(Quantity::Length, self.radius) * 1e6),
                sig(self.reynolds),
                sig(self.mach),
                sig(self.stress_over_bulk)
            ),
            format!(
                "  U = {} ({} µm/s), γ̇ = {} ({} 1/s), c = {} ({} µm/s), η = {} ({} mPa·s, {source})",
                sig(self.velocity),
                sig(si(Quantity::Velocity, self.velocity) * 1e6),
                sig(self.shear_rate),
                sig(si(Quantity::Rate, self.shear_rate)),
                sig(self.sound_speed),
                sig(si(Quantity::Velocity, self.sound_speed) * 1e6),
                sig(self.viscosity),
                sig(si(Quantity::Viscosity, self.viscosity) * 1e3),
            ),
            format!(
                "  K = ρc² = {} ({} Pa), ηγ̇ = {} ({} Pa), mass density {} kg/m³",
                sig(self.bulk_modulus),
                sig(si(Quantity::Pressure, self.bulk_modulus)),
                sig(self.viscosity * self.shear_rate),
                sig(si(Quantity::Pressure, self.viscosity * self.shear_rate)),
                sig(self.density * units.mass / units.length.powi(3)),
            ),
        ];
        if let Some(reason) = allowed {
            lines.push(format!("  outside the regime, run by request (run.allow_regime): {reason}"));
        }
        lines
    }
}

/// Four significant digits, fixed-point between 1e-3 and 1e5.
fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        format!("{:.*}", (3 - e).max(0) as usize, v)
    } else {
        format!("{v:.3e}")
    }
}

/// The regime lines of a scene's model (none for a scene without flow).
pub fn report(scene: &Scene, units: &Units) -> Vec<String> {
    Regime::of(scene, units).map_or(Vec::new(), |r| r.lines(units, scene.run.allow_regime.as_deref()))
}

/// Refuses a flow scene outside the regime unless `run.allow_regime` says why to run it.
pub fn check(s: &SourcedScene) -> Result<(), SceneError> {
    let scene = &s.scene;
    let allowed = scene.run.allow_regime.as_deref();
    if allowed.is_some_and(|r| r.trim().is_empty()) {
        return Err(s.invalid("run.allow_regime", "give the reason for running outside the fluid regime (a non-empty text)"));
    }
    let Ok(units) = Units::new(scene.units.unit_match()) else { return Ok(()) };
    let Some(regime) = Regime::of(scene, &units) else {
        if allowed.is_some() {
            return Err(s.invalid("run.allow_regime", "only tank-treading and channel-flow have a flow regime to allow"));
        }
        return Ok(());
    };
    let over = regime.violations();
    if over.is_empty() || allowed.is_some() {
        return Ok(());
    }
    Err(s.invalid(
        "experiment",
        format!(
            "the outer fluid is outside the regime of the experiment: {} (limit {LIMIT}; U = {:.4}, c = {:.4}, η = {:.4}, K = {:.4}, ηγ̇ = {:.4} in model units). \
             Lower them with the units match, γ, a or the temperature (docs/regime.md), or run anyway with run.allow_regime = \"<reason>\"",
            over.join(", "),
            regime.velocity,
            regime.sound_speed,
            regime.viscosity,
            regime.bulk_modulus,
            regime.viscosity * regime.shear_rate,
        ),
    ))
}
