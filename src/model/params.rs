//! Model parameters derived from physical inputs (Table S1/S2, eqs. S6–S7, S16–S18).
//!
//! Physical inputs are SI (N/m, J, Pa·s·m, N·s/m, N); [`Units`] turns them into model units,
//! and the spring network is then matched to the target shear modulus µ0 at the mean
//! stress-free spring length. docs/params.md derives every formula used here.
//!
//! The shear modulus of a triangular network of central springs with energy `U(l)` at
//! spring length `l`, defined by the energy of an area-preserving pure shear
//! (`W = 2µγ²` under `F = diag(e^γ, e^-γ)`), is `µ = (√3/4) (U'' + 3U'/l)`; its area modulus
//! is `K = (√3/2) (U'' - U'/l)` plus `2C/A²` from a `C/A` term. With `lm = l0/x0` for each
//! spring both networks of the model reduce to
//! `µ0 = √3 kBT / (4 p l0) · [x0/(2(1-x0)³) + x0 + m W(x0)]`, `W(x) = 1/(4(1-x)²) - 1/4 + x`,
//! with `m = n` for WLC+POW (kp eliminated by the stress-free condition) and `m = 3` for
//! WLC + C/A (the C/A energy does not change under an area-preserving shear).

use super::units::{paper_membrane_viscosity, Dimension, Quantity, Units, PN_PER_UM, PN_S_PER_UM};
use crate::kernels::spring::{SpringRest, WlcPow};
use crate::kernels::viscosity::Viscosity;
use crate::kernels::KernelError;
use thiserror::Error;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Vertex count of the paper's full-resolution cell (one junctional complex per vertex).
pub const PAPER_FULL_NV: usize = 23_867;

/// Why a parameter set is unusable. Each variant names the parameter.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ParamError {
    #[error("{name} must be positive and finite, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    #[error("{name} must be finite, got {value}")]
    NotFinite { name: &'static str, value: f64 },
    #[error("x0 = l0/lm must lie strictly between 0 and 1, got {0}")]
    X0OutOfRange(f64),
    #[error("the repulsion exponent n must be at least 2 (n ≤ 1 has no finite repulsion energy), got {0}")]
    ExponentTooSmall(i32),
    #[error(
        "{network} viscosity: γT = {gamma_t}, γC = {gamma_c} (γC/γT = {ratio}) violates 3γC > γT; \
         the random force of S17 needs √(3γC - γT) real and non-zero (choose γC/γT > 1/3)",
        ratio = gamma_c / gamma_t
    )]
    ViscositySplit { network: &'static str, gamma_t: f64, gamma_c: f64 },
    #[error("{network} viscosity: γT = {gamma_t} and γC = {gamma_c} must be finite and non-negative")]
    NegativeFriction { network: &'static str, gamma_t: f64, gamma_c: f64 },
    #[error(
        "prestress T̄ = {tension} (model units) is not below the triangle's WLC tension f·P/(4A) = \
         {wlc_tension} (√3 f/l0 if equilateral): C = {c} would make C/A attractive"
    )]
    RepulsionNotPositive { tension: f64, wlc_tension: f64, c: f64 },
    #[error("the lumped coupling scaling (× {nv_full}/Nv) needs the vertex count Nv")]
    LumpedNeedsNv { nv_full: usize },
}

fn positive(name: &'static str, value: f64) -> Result<f64, ParamError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::NotPositive { name, value })
    }
}

/// `W(x) = 1/(4(1-x)²) - 1/4 + x`: the WLC tension in units of kBT/p.
pub fn wlc_tension_factor(x: f64) -> f64 {
    let s = 1.0 - x;
    0.25 / (s * s) - 0.25 + x
}

/// `x/(2(1-x)³) + x`: `l0 · U''_WLC` in units of kBT/p at `x = l0/lm`.
fn wlc_stiffness_factor(x: f64) -> f64 {
    x / (2.0 * (1.0 - x).powi(3)) + x
}

/// The spring network's repulsion, which fixes its reference state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Repulsion {
    /// `kp / ((n-1) l^(n-1))` per spring (S6), kp chosen so each spring is force-free at its
    /// own l0: the network is stress-free.
    Power,
    /// `C/A` per triangle instead of the power term (S7, prestressed micropipette case). C is
    /// chosen so the mean isotropic tension of each triangle at its reference shape is `tension`
    /// (model units; positive = tensile).
    Area { tension: f64 },
}

/// A WLC spring network matched to a shear modulus (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringNetwork {
    pub law: WlcPow,
    /// x0 = l0 / lm, the same for every spring.
    pub x0: f64,
    /// The mean stress-free spring length used to match µ0.
    pub mean_l0: f64,
    pub repulsion: Repulsion,
    /// µ0, the shear modulus the network has at `mean_l0`.
    pub shear_modulus: f64,
    /// K, the network's area modulus at `mean_l0` (without bilayer or area constraints).
    pub area_modulus: f64,
}

fn check_shape(x0: f64, n: i32) -> Result<(), ParamError> {
    if !(x0 > 0.0 && x0 < 1.0) {
        return Err(ParamError::X0OutOfRange(x0));
    }
    if n <= 1 {
        return Err(ParamError::ExponentTooSmall(n));
    }
    Ok(())
}

impl SpringNetwork {
    /// WLC+POW network, stress-free at every spring's own l0, with shear modulus `mu0` at the
    /// mean length: `p = √3 kBT [x0/(2(1-x0)³) + x0 + n W(x0)] / (4 l0 µ0)`.
    pub fn stress_free(kbt: f64, mu0: f64, mean_l0: f64, x0: f64, n: i32) -> Result<SpringNetwork, ParamError> {
        positive("kBT", kbt)?;
        positive("shear modulus µ0", mu0)?;
        positive("mean spring length l0", mean_l0)?;
        check_shape(x0, n)?;
        let bracket = wlc_stiffness_factor(x0) + n as f64 * wlc_tension_factor(x0);
        let p = SQRT3 * kbt * bracket / (4.0 * mean_l0 * mu0);
        Ok(SpringNetwork {
            law: WlcPow { kbt, p, n },
            x0,
            mean_l0,
            repulsion: Repulsion::Power,
            shear_modulus: mu0,
            area_modulus: 2.0 * mu0,
        })
    }

    /// WLC + C/A network whose mean isotropic tension at the reference shape is `tension`
    /// (S7), with shear modulus `mu0` there:
    /// `p = √3 kBT [x0/(2(1-x0)³) + x0 + 3 W(x0)] / (4 l0 µ0)`, `K = 2 (µ0 - T̄)`.
    /// `n` is kept for the kernel's law but no spring carries a power term.
    pub fn prestressed(
        kbt: f64,
        mu0: f64,
        tension: f64,
        mean_l0: f64,
        x0: f64,
        n: i32,
    ) -> Result<SpringNetwork, ParamError> {
        positive("kBT", kbt)?;
        positive("shear modulus µ0", mu0)?;
        positive("mean spring length l0", mean_l0)?;
        if !tension.is_finite() {
            return Err(ParamError::NotFinite { name: "prestress T̄", value: tension });
        }
        check_shape(x0, n)?;
        let bracket = wlc_stiffness_factor(x0) + 3.0 * wlc_tension_factor(x0);
        let p = SQRT3 * kbt * bracket / (4.0 * mean_l0 * mu0);
        let network = SpringNetwork {
            law: WlcPow { kbt, p, n },
            x0,
            mean_l0,
            repulsion: Repulsion::Area { tension },
            shear_modulus: mu0,
            area_modulus: 2.0 * (mu0 - tension),
        };
        network.mean_repulsion_constant()?;
        Ok(network)
    }

    pub fn mean_l_max(&self) -> f64 {
        self.mean_l0 / self.x0
    }

    /// The tension `f = (kBT/p) W(x0)` of the WLC part of every spring at its own l0 (the same
    /// for all springs, since every spring sits at x = x0).
    pub fn rest_wlc_tension(&self) -> f64 {
        self.law.wlc_tension(self.x0)
    }

    /// The rest parameters of a spring whose stress-free length is `l0`: `lm = l0/x0` and, for
    /// the power repulsion, the kp that makes it force-free at l0; no power term for C/A.
    pub fn spring_rest(&self, l0: f64) -> SpringRest {
        match self.repulsion {
            Repulsion::Power => SpringRest::stress_free(&self.law, l0, self.x0),
            Repulsion::Area { .. } => SpringRest { l_max: l0 / self.x0, kp: 0.0 },
        }
    }

    /// kp of a spring at the mean length (0 for the C/A network).
    pub fn mean_kp(&self) -> f64 {
        self.spring_rest(self.mean_l0).kp
    }

    /// C of a triangle with reference perimeter `perimeter0` and area `area0`, so that its
    /// mean isotropic tension `f·P/(4A) - C/A²` equals T̄: `C = A (f P/4 - T̄ A)`. For an
    /// equilateral triangle this is S7. 0 for the power-repulsion network (no C/A term).
    pub fn repulsion_constant(&self, perimeter0: f64, area0: f64) -> Result<f64, ParamError> {
        let Repulsion::Area { tension } = self.repulsion else {
            return Ok(0.0);
        };
        triangle_repulsion_constant(self.rest_wlc_tension(), tension, perimeter0, area0)
    }

    /// C of the equilateral triangle of side `mean_l0`.
    pub fn mean_repulsion_constant(&self) -> Result<f64, ParamError> {
        let l = self.mean_l0;
        self.repulsion_constant(3.0 * l, SQRT3 / 4.0 * l * l)
    }
}

/// C of one triangle of a WLC + C/A network whose springs all pull with `rest_tension` f at
/// their stress-free lengths, so that the triangle's mean isotropic tension at its reference
/// shape (perimeter `perimeter0`, area `area0`) is `tension` T̄: `C = A (f P/4 - T̄ A)`.
/// [`SpringNetwork::repulsion_constant`] and `angle_style rbc/area` (its `prestress` form) both
/// use it. An error unless `C > 0`.
pub fn triangle_repulsion_constant(rest_tension: f64, tension: f64, perimeter0: f64, area0: f64) -> Result<f64, ParamError> {
    positive("triangle perimeter", perimeter0)?;
    positive("triangle area", area0)?;
    let wlc_tension = rest_tension * perimeter0 / (4.0 * area0);
    let c = area0 * area0 * (wlc_tension - tension);
    if c > 0.0 {
        Ok(c)
    } else {
        Err(ParamError::RepulsionNotPositive { tension, wlc_tension, c })
    }
}

/// Membrane viscosity of one network on its edges (S16–S18): `η = √3 γT + √3 γC / 4`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MembraneViscosity {
    /// 2-D viscosity η (model units).
    pub eta: f64,
    pub gamma_t: f64,
    pub gamma_c: f64,
}

impl MembraneViscosity {
    /// S18.
    pub fn eta_of(gamma_t: f64, gamma_c: f64) -> f64 {
        SQRT3 * gamma_t + SQRT3 * gamma_c / 4.0
    }

    /// Splits η with `γC = ratio · γT`: `γT = η / (√3 (1 + ratio/4))`.
    pub fn from_eta(network: &'static str, eta: f64, ratio: f64) -> Result<MembraneViscosity, ParamError> {
        positive("membrane viscosity η", eta)?;
        if !ratio.is_finite() {
            return Err(ParamError::NotFinite { name: "γC/γT ratio", value: ratio });
        }
        let gamma_t = eta / (SQRT3 * (1.0 + ratio / 4.0));
        MembraneViscosity::from_gammas(network, gamma_t, ratio * gamma_t)
    }

    /// Takes γT and γC as given; requires `3γC > γT` (S17).
    pub fn from_gammas(network: &'static str, gamma_t: f64, gamma_c: f64) -> Result<MembraneViscosity, ParamError> {
        if !(gamma_t >= 0.0 && gamma_c >= 0.0 && gamma_t.is_finite() && gamma_c.is_finite()) {
            return Err(ParamError::NegativeFriction { network, gamma_t, gamma_c });
        }
        if !(3.0 * gamma_c > gamma_t) {
            return Err(ParamError::ViscositySplit { network, gamma_t, gamma_c });
        }
        Ok(MembraneViscosity { eta: MembraneViscosity::eta_of(gamma_t, gamma_c), gamma_t, gamma_c })
    }

    /// The edge-viscosity kernel's parameters at temperature `kbt`.
    pub fn kernel(&self, kbt: f64) -> Result<Viscosity, KernelError> {
        Viscosity::new(self.gamma_t, self.gamma_c, kbt)
    }
}

/// How the bilayer–cytoskeleton coupling constants change with the resolution Nv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CouplingScaling {
    /// The same physical value per connection at every Nv, as the paper does (its
    /// fluctuation study found the lumped scaling too stiff).
    PerConnection,
    /// Each connection stands for `nv_full / Nv` junctional complexes: all four constants
    /// are multiplied by that factor.
    Lumped { nv_full: usize },
}

/// Bilayer–cytoskeleton coupling (S10–S14), model units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    /// Spring constant k_bs.
    pub kbs: f64,
    /// Normal damping c_bs.
    pub cbs: f64,
    /// Tangential friction f_bs.
    pub fbs: f64,
    /// Bond strength σ_bs: a connection whose elastic force exceeds it breaks.
    pub sigma_bs: f64,
    /// The coarse-graining factor applied to the per-connection physical values.
    pub factor: f64,
}

/// Table S1/S2 shear moduli.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShearModulusPreset {
    /// Table S1 default, 6 µN/m.
    Default,
    /// Table S2, healthy at 37 °C: 6.2 µN/m.
    Healthy37,
    /// Table S2, healthy at 41 °C: 4.9 µN/m.
    Healthy41,
    /// Table S2, ring stage at 37 °C: 14.5 µN/m.
    Ring37,
    /// Table S2, ring stage at 41 °C: 20.4 µN/m.
    Ring41,
}

impl ShearModulusPreset {
    pub const ALL: [ShearModulusPreset; 5] = [
        ShearModulusPreset::Default,
        ShearModulusPreset::Healthy37,
        ShearModulusPreset::Healthy41,
        ShearModulusPreset::Ring37,
        ShearModulusPreset::Ring41,
    ];

    /// The shear modulus in N/m.
    pub fn value(self) -> f64 {
        PN_PER_UM
            * match self {
                ShearModulusPreset::Default => 6.0,
                ShearModulusPreset::Healthy37 => 6.2,
                ShearModulusPreset::Healthy41 => 4.9,
                ShearModulusPreset::Ring37 => 14.5,
                ShearModulusPreset::Ring41 => 20.4,
            }
    }

    pub fn name(self) -> &'static str {
        match self {
            ShearModulusPreset::Default => "default",
            ShearModulusPreset::Healthy37 => "healthy-37",
            ShearModulusPreset::Healthy41 => "healthy-41",
            ShearModulusPreset::Ring37 => "ring-37",
            ShearModulusPreset::Ring41 => "ring-41",
        }
    }

    pub fn from_name(name: &str) -> Option<ShearModulusPreset> {
        ShearModulusPreset::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// Physical inputs of the two-component model (SI unless noted). `Default` is Table S1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoComponentInputs {
    /// µs, the cytoskeleton's shear modulus at rest (N/m).
    pub shear_modulus: f64,
    /// kc, the bilayer bending modulus (J).
    pub bending_modulus: f64,
    /// ηs, 2-D cytoskeleton viscosity (Pa·s·m).
    pub cytoskeleton_viscosity: f64,
    /// ηb, 2-D bilayer viscosity (Pa·s·m).
    pub bilayer_viscosity: f64,
    /// k_bs per connection (N/m).
    pub coupling_stiffness: f64,
    /// c_bs per connection (N·s/m).
    pub coupling_damping: f64,
    /// f_bs per connection (N·s/m).
    pub coupling_friction: f64,
    /// σ_bs per connection (N).
    pub coupling_strength: f64,
    /// k_l, local area constraint (model units).
    pub kl: f64,
    /// k_v, global volume constraint (model units).
    pub kv: f64,
    pub x0: f64,
    pub n: i32,
    /// γC/γT of both networks.
    pub gamma_ratio: f64,
    pub coupling_scaling: CouplingScaling,
    /// Mean isotropic tension T̄ of the cytoskeleton at rest (N/m, positive = tensile). `Some`
    /// selects the prestressed WLC + C/A network, `None` the stress-free WLC+POW one.
    pub prestress: Option<f64>,
}

/// γC = γT/2: inside S17's strict bound 3γC > γT (Fedosov's γT/3 sits on it, where the
/// trace part of the random force vanishes) while γT still carries most of η.
pub const DEFAULT_GAMMA_RATIO: f64 = 0.5;

impl Default for TwoComponentInputs {
    fn default() -> Self {
        TwoComponentInputs {
            shear_modulus: ShearModulusPreset::Default.value(),
            bending_modulus: 2.4e-19,
            cytoskeleton_viscosity: paper_membrane_viscosity(0.372),
            bilayer_viscosity: paper_membrane_viscosity(0.008),
            coupling_stiffness: 46.0 * PN_PER_UM,
            coupling_damping: 0.194 * PN_S_PER_UM,
            coupling_friction: 0.194 * PN_S_PER_UM,
            coupling_strength: 10e-12,
            kl: 5000.0,
            kv: 5000.0,
            x0: 1.0 / 2.2,
            n: 2,
            gamma_ratio: DEFAULT_GAMMA_RATIO,
            coupling_scaling: CouplingScaling::PerConnection,
            prestress: None,
        }
    }
}

/// The discretisation the parameters are derived for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Mean stress-free spring length (model units), e.g. the mean edge of the mesh.
    pub mean_l0: f64,
    /// Vertex count, needed only by the lumped coupling scaling.
    pub nv: Option<usize>,
}

/// All parameters of the two-component model, model units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoComponent {
    pub kbt: f64,
    pub cytoskeleton: SpringNetwork,
    /// kb = 2 kc/√3 (S8).
    pub kb: f64,
    pub kl: f64,
    pub kv: f64,
    pub cytoskeleton_viscosity: MembraneViscosity,
    pub bilayer_viscosity: MembraneViscosity,
    pub coupling: Coupling,
}

/// kb = 2 kc / √3 (S8).
pub fn bending_coefficient(kc: f64) -> f64 {
    2.0 * kc / SQRT3
}

impl TwoComponent {
    pub fn derive(inputs: &TwoComponentInputs, units: &Units, geometry: Geometry) -> Result<TwoComponent, ParamError> {
        let i = inputs;
        let kbt = units.kbt_model;
        let mu0 = units.to_model(Quantity::Tension, positive("shear modulus µs", i.shear_modulus)?);
        let cytoskeleton = match i.prestress {
            None => SpringNetwork::stress_free(kbt, mu0, geometry.mean_l0, i.x0, i.n)?,
            Some(t) => {
                let tension = units.to_model(Quantity::Tension, t);
                SpringNetwork::prestressed(kbt, mu0, tension, geometry.mean_l0, i.x0, i.n)?
            }
        };
        let kc = units.to_model(Quantity::Energy, positive("bending modulus kc", i.bending_modulus)?);
        let eta = |name, v| positive(name, v).map(|v| units.to_model(Quantity::MembraneViscosity, v));
        let cytoskeleton_viscosity = MembraneViscosity::from_eta(
            "cytoskeleton",
            eta("cytoskeleton viscosity ηs", i.cytoskeleton_viscosity)?,
            i.gamma_ratio,
        )?;
        let bilayer_viscosity =
            MembraneViscosity::from_eta("bilayer", eta("bilayer viscosity ηb", i.bilayer_viscosity)?, i.gamma_ratio)?;
        let factor = match i.coupling_scaling {
            CouplingScaling::PerConnection => 1.0,
            CouplingScaling::Lumped { nv_full } => {
                let nv = geometry.nv.ok_or(ParamError::LumpedNeedsNv { nv_full })?;
                nv_full as f64 / positive("vertex count Nv", nv as f64)?
            }
        };
        let coupling = Coupling {
            kbs: factor * units.to_model(Quantity::SpringConstant, positive("k_bs", i.coupling_stiffness)?),
            cbs: factor * units.to_model(Quantity::Friction, positive("c_bs", i.coupling_damping)?),
            fbs: factor * units.to_model(Quantity::Friction, positive("f_bs", i.coupling_friction)?),
            sigma_bs: factor * units.to_model(Quantity::Force, positive("σ_bs", i.coupling_strength)?),
            factor,
        };
        Ok(TwoComponent {
            kbt,
            cytoskeleton,
            kb: bending_coefficient(kc),
            kl: positive("k_l", i.kl)?,
            kv: positive("k_v", i.kv)?,
            cytoskeleton_viscosity,
            bilayer_viscosity,
            coupling,
        })
    }
}

/// Physical inputs of the one-component model of Fedosov et al. (Biophys J 2010): one
/// network with WLC+POW springs, bending, local and global area and volume constraints, and
/// one membrane viscosity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneComponentInputs {
    /// µ0 (N/m).
    pub shear_modulus: f64,
    /// kc (J).
    pub bending_modulus: f64,
    /// Total 2-D membrane viscosity (Pa·s·m); default ηs + ηb of Table S1.
    pub membrane_viscosity: f64,
    /// k_d, local area constraint (model units).
    pub kd: f64,
    /// k_a, global area constraint (model units).
    pub ka: f64,
    /// k_v, global volume constraint (model units).
    pub kv: f64,
    pub x0: f64,
    pub n: i32,
    pub gamma_ratio: f64,
}

impl Default for OneComponentInputs {
    fn default() -> Self {
        let two = TwoComponentInputs::default();
        OneComponentInputs {
            shear_modulus: two.shear_modulus,
            bending_modulus: two.bending_modulus,
            membrane_viscosity: two.cytoskeleton_viscosity + two.bilayer_viscosity,
            kd: 100.0,
            ka: 4900.0,
            kv: 5000.0,
            x0: two.x0,
            n: two.n,
            gamma_ratio: two.gamma_ratio,
        }
    }
}

/// All parameters of the one-component model, model units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneComponent {
    pub kbt: f64,
    pub network: SpringNetwork,
    pub kb: f64,
    pub kd: f64,
    pub ka: f64,
    pub kv: f64,
    pub viscosity: MembraneViscosity,
    /// Area modulus of the whole membrane, `K = 2µ0 + ka + kd`.
    pub area_modulus: f64,
    /// Young's modulus `Y = 4Kµ0/(K + µ0)`.
    pub young_modulus: f64,
}

impl OneComponent {
    pub fn derive(inputs: &OneComponentInputs, units: &Units, mean_l0: f64) -> Result<OneComponent, ParamError> {
        let i = inputs;
        let kbt = units.kbt_model;
        let mu0 = units.to_model(Quantity::Tension, positive("shear modulus µ0", i.shear_modulus)?);
        let network = SpringNetwork::stress_free(kbt, mu0, mean_l0, i.x0, i.n)?;
        let kc = units.to_model(Quantity::Energy, positive("bending modulus kc", i.bending_modulus)?);
        let eta = units.to_model(Quantity::MembraneViscosity, positive("membrane viscosity η", i.membrane_viscosity)?);
        let (kd, ka) = (positive("k_d", i.kd)?, positive("k_a", i.ka)?);
        let area_modulus = network.area_modulus + ka + kd;
        Ok(OneComponent {
            kbt,
            network,
            kb: bending_coefficient(kc),
            kd,
            ka,
            kv: positive("k_v", i.kv)?,
            viscosity: MembraneViscosity::from_eta("membrane", eta, i.gamma_ratio)?,
            area_modulus,
            young_modulus: 4.0 * area_modulus * mu0 / (area_modulus + mu0),
        })
    }
}

/// Dimension of kp (energy × length^(n-1)), for reporting it in SI.
pub fn kp_dimension(n: i32) -> Dimension {
    Dimension::ENERGY.times(Dimension::LENGTH.pow((n - 1) as f64))
}

/// Dimension of C in C/A (energy × area).
pub const C_DIMENSION: Dimension = Dimension::new(4.0, 1.0, -2.0);
