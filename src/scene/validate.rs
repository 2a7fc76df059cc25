//! The rules of a scene that its types do not express: which fields each experiment takes
//! (Table S1: a parameter the paper calls independent of an experiment is not accepted there,
//! rather than silently unused), and the ranges of the values. Each error names the field and
//! its line and says what is allowed.

use super::spec::*;
use super::{SceneError, SourcedScene};

/// The temperatures a scene may have (K): liquid water at atmospheric pressure.
pub const TEMPERATURE_K: (f64, f64) = (273.15, 373.15);
/// The largest timestep of a dynamic scene (model time units): Groot & Warren's bound for
/// the DPD fluid (ρ = 3, a = 25 kBT, velocity Verlet with λ = 1/2), beyond which its
/// temperature drifts by more than a few per cent.
pub const MAX_DT: f64 = 0.06;

/// Dynamic experiments run in fluid with a timestep; the others are quasi-static.
pub fn is_dynamic(experiment: &Experiment) -> bool {
    matches!(experiment, Experiment::Fluctuations { .. } | Experiment::TankTreading { .. } | Experiment::ChannelFlow { .. })
}

pub fn kind_name(experiment: &Experiment) -> &'static str {
    match experiment {
        Experiment::Stretching { .. } => "stretching",
        Experiment::Micropipette { .. } => "micropipette",
        Experiment::Fluctuations { .. } => "fluctuations",
        Experiment::TankTreading { .. } => "tank-treading",
        Experiment::ChannelFlow { .. } => "channel-flow",
    }
}

pub fn check(s: &SourcedScene) -> Result<(), SceneError> {
    let scene = &s.scene;
    let err = |field: &str, message: String| Err(s.invalid(field, message));
    let positive = |field: &str, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { err(field, format!("{v} must be a positive finite number")) };
    let non_negative = |field: &str, v: f64| if v.is_finite() && v >= 0.0 { Ok(()) } else { err(field, format!("{v} must be finite and ≥ 0")) };
    let kind = kind_name(&scene.experiment);

    if scene.name.is_empty() || !scene.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
        return err("name", format!("{:?} must be non-empty letters, digits, '-' or '_' (it names the deck and data files)", scene.name));
    }

    // The cell.
    let c = &scene.cell;
    match (c.nv, &c.mesh) {
        (Some(nv), None) if nv < 12 => return err("cell.nv", format!("{nv} vertices: at least 12 are needed")),
        (Some(_), None) | (None, Some(_)) => {}
        _ => return err("cell", "give exactly one of nv (a generated biconcave mesh) and mesh (a file)".into()),
    }
    if c.prestress.is_some() && c.cytoskeleton != CytoskeletonLaw::Prestressed {
        return err("cell.prestress", "only with cytoskeleton = \"prestressed\"".into());
    }
    if let Some(p) = c.prestress {
        if !p.is_finite() {
            return err("cell.prestress", format!("{p} is not finite"));
        }
    }
    if let Some(ShearModulus::Value(v)) = c.shear_modulus {
        positive("cell.shear_modulus", v)?;
    }
    for (field, value) in [
        ("cell.bending_modulus", c.bending_modulus),
        ("cell.coupling_stiffness", c.coupling_stiffness),
        ("cell.coupling_strength", c.coupling_strength),
        ("cell.coupling_friction", c.coupling_friction),
        ("cell.cytoskeleton_viscosity", c.cytoskeleton_viscosity),
        ("cell.bilayer_viscosity", c.bilayer_viscosity),
        ("cell.kl", c.kl),
        ("cell.kv", c.kv),
    ] {
        if let Some(v) = value {
            positive(field, v)?;
        }
    }
    if !(c.fold_limit_deg > 0.0 && c.fold_limit_deg <= 180.0) {
        return err("cell.fold_limit_deg", format!("{} must be an angle in degrees in (0, 180] (180 turns the fold check off; the default is {DEFAULT_FOLD_LIMIT_DEG})", c.fold_limit_deg));
    }
    if !c.tilt.is_finite() {
        return err("cell.tilt", format!("{} is not finite", c.tilt));
    }
    if let Some(p) = c.centre {
        if p.iter().any(|x| !x.is_finite()) {
            return err("cell.centre", format!("{p:?} is not finite"));
        }
    }
    if c.model == CellModel::OneComponent {
        for (field, set) in [
            ("cell.coupling_stiffness", c.coupling_stiffness.is_some()),
            ("cell.coupling_strength", c.coupling_strength.is_some()),
            ("cell.coupling_friction", c.coupling_friction.is_some()),
            ("cell.kl", c.kl.is_some()),
        ] {
            if set {
                return err(field, "a one-component cell has no bilayer–cytoskeleton coupling or separate local area term".into());
            }
        }
        if c.cytoskeleton == CytoskeletonLaw::Prestressed {
            return err("cell.cytoskeleton", "the one-component model has only the stress-free network".into());
        }
    }
    // Table S1: viscosities and friction only where the physics is dissipative, strength only
    // where connections break.
    let dissipative = matches!(scene.experiment, Experiment::TankTreading { .. });
    let friction = dissipative || matches!(scene.experiment, Experiment::ChannelFlow { .. });
    for (field, set, allowed, where_) in [
        ("cell.coupling_friction", c.coupling_friction.is_some(), friction, "tank-treading and channel-flow"),
        ("cell.cytoskeleton_viscosity", c.cytoskeleton_viscosity.is_some(), dissipative, "tank-treading"),
        ("cell.bilayer_viscosity", c.bilayer_viscosity.is_some(), dissipative, "tank-treading"),
    ] {
        if set && !allowed {
            return err(field, format!("Table S1 calls it independent of {kind}: the scene has no such term; allowed only in {where_}"));
        }
    }
    if c.coupling_strength.is_some() && !matches!(scene.experiment, Experiment::ChannelFlow { .. }) {
        return err("cell.coupling_strength", format!("connections do not break in {kind}; allowed only in channel-flow"));
    }

    // Units and box.
    let u = &scene.units;
    for (field, v) in [
        ("units.diameter_model", u.diameter_model),
        ("units.diameter", u.diameter),
        ("units.shear_modulus_model", u.shear_modulus_model),
        ("units.shear_modulus", u.shear_modulus),
        ("units.viscosity_model", u.viscosity_model),
        ("units.viscosity", u.viscosity),
        ("units.temperature", u.temperature),
    ] {
        positive(field, v)?;
    }
    for v in scene.domain.size {
        positive("domain.size", v)?;
    }
    // The model's water-borne membrane and fluid (Table S1's parameters are measured between
    // room and body temperature): liquid water at atmospheric pressure.
    if !(TEMPERATURE_K.0..=TEMPERATURE_K.1).contains(&u.temperature) {
        return err(
            "units.temperature",
            format!("{} K is outside {} to {} K, where the cell's water is liquid (the paper's are at 37 and 41 °C, 310.15 and 314.15 K)", u.temperature, TEMPERATURE_K.0, TEMPERATURE_K.1),
        );
    }

    // Fluid where the experiment is dynamic, none where it is quasi-static.
    let dynamic = is_dynamic(&scene.experiment);
    match (&scene.fluid, dynamic) {
        (None, true) => return err("fluid", format!("{kind} runs in DPD fluid: add a [fluid] table")),
        (Some(_), false) => return err("fluid", format!("{kind} is quasi-static and has no fluid: remove [fluid]")),
        (Some(f), true) => {
            positive("fluid.density", f.density)?;
            non_negative("fluid.gamma_outer", f.gamma_outer)?;
            non_negative("fluid.gamma_inner", f.gamma_inner)?;
            non_negative("fluid.gamma_membrane", f.gamma_membrane)?;
            positive("fluid.s", f.s)?;
            positive("fluid.cutoff", f.cutoff)?;
            if let Some(a) = f.repulsion {
                non_negative("fluid.repulsion", a)?;
            }
        }
        (None, false) => {}
    }

    // The experiment.
    match &scene.experiment {
        Experiment::Stretching { forces, patch_diameter } => {
            if forces.is_empty() {
                return err("experiment.forces", "give at least one force (pN)".into());
            }
            for &f in forces {
                non_negative("experiment.forces", f)?;
            }
            positive("experiment.patch_diameter", *patch_diameter)?;
        }
        Experiment::Micropipette { pipette_radius, pressures, swelling, swelling_stages } => {
            positive("experiment.pipette_radius", *pipette_radius)?;
            if pressures.is_empty() {
                return err("experiment.pressures", "give at least one suction pressure (Pa)".into());
            }
            for &p in pressures {
                non_negative("experiment.pressures", p)?;
            }
            if !(swelling.is_finite() && *swelling >= 1.0) {
                return err("experiment.swelling", format!("{swelling} must be ≥ 1 (a multiple of the biconcave volume)"));
            }
            if *swelling > 1.0 && *swelling_stages == 0 {
                return err("experiment.swelling_stages", "swelling needs at least one stage".into());
            }
        }
        Experiment::Fluctuations { fixed_fraction, sample_radius } => {
            if !(fixed_fraction.is_finite() && *fixed_fraction > 0.0 && *fixed_fraction < 1.0) {
                return err("experiment.fixed_fraction", format!("{fixed_fraction} must lie in (0, 1)"));
            }
            positive("experiment.sample_radius", *sample_radius)?;
        }
        Experiment::TankTreading { shear_rate } => positive("experiment.shear_rate", *shear_rate)?,
        Experiment::ChannelFlow { wall_shear_stress, attachment } => {
            non_negative("experiment.wall_shear_stress", *wall_shear_stress)?;
            match attachment {
                Attachment::Line { length } => positive("experiment.attachment.length", *length)?,
                Attachment::Disc { diameter } => positive("experiment.attachment.diameter", *diameter)?,
            }
        }
    }

    // The run.
    let r = &scene.run;
    if dynamic {
        match r.dt {
            None => return err("run.dt", format!("{kind} is dynamic: give the timestep dt (model time units)")),
            Some(dt) => {
                positive("run.dt", dt)?;
                if dt > MAX_DT {
                    return err(
                        "run.dt",
                        format!("{dt} model time units is beyond {MAX_DT}, where velocity-Verlet DPD no longer holds its temperature (Groot & Warren 1997, J. Chem. Phys. 107, 4423); the stiff membrane terms (kl = kv = 5000) need Δt ≤ 0.01"),
                    );
                }
            }
        }
        if !r.steps.is_some_and(|n| n > 0) {
            return err("run.steps", format!("{kind} is dynamic: give steps ≥ 1"));
        }
        if r.minimize.is_some() {
            return err("run.minimize", format!("{kind} is dynamic: minimize is for the quasi-static scenes"));
        }
    } else {
        if r.dt.is_some() || r.steps.is_some() {
            return err(if r.dt.is_some() { "run.dt" } else { "run.steps" }, format!("{kind} is quasi-static: give run.minimize instead"));
        }
        match r.minimize {
            None => return err("run.minimize", format!("{kind} is quasi-static: give minimize = {{ ftol = ..., maxiter = ... }}")),
            Some(m) => {
                non_negative("run.minimize", m.etol)?;
                non_negative("run.minimize", m.ftol)?;
                if m.maxiter == 0 {
                    return err("run.minimize", "maxiter must be ≥ 1".into());
                }
                positive("run.minimize", m.dmax)?;
                if !(m.tmax.is_finite() && m.tmax >= 1.0) {
                    return err("run.minimize", format!("tmax = {} must be ≥ 1 (the largest FIRE step over the initial one)", m.tmax));
                }
                if m.memory == 0 || m.memory > 1000 {
                    return err("run.minimize", format!("memory = {} must be from 1 to 1000 (L-BFGS correction pairs; 3–20 is usual)", m.memory));
                }
                if m.method == MinimizeMethod::Lbfgs && matches!(scene.experiment, Experiment::Micropipette { .. }) {
                    return err(
                        "run.minimize",
                        "method = \"lbfgs\" needs forces that derive from an energy, and the micropipette's suction does not (its line search would fail); use method = \"fire\"".into(),
                    );
                }
            }
        }
    }
    if r.thermo_every == 0 {
        return err("run.thermo_every", "must be ≥ 1".into());
    }
    if r.dump_every == 0 {
        return err("run.dump_every", "must be ≥ 1".into());
    }
    super::regime::check(s)
}
