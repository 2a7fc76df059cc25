//! The fluid regime of the flow scenes (rbc::scene::regime, docs/regime.md): Re, Ma and ηγ̇/K
//! against hand calculations from the units match (S19–S27) and the Groot–Warren equation of
//! state, and the refusal of a scene outside the regime unless it asks.

use rbc::model::units::Units;
use rbc::scene::regime::{dpd_viscosity_estimate, Regime, ViscositySource, LIMIT};
use rbc::scene::{SourcedScene, BUILTIN};
use std::path::Path;

fn builtin(name: &str) -> String {
    BUILTIN.iter().find(|(n, _)| *n == name).unwrap().1.to_string()
}

fn parse(text: &str) -> Result<SourcedScene, String> {
    SourcedScene::parse(text, "test.toml", Path::new(".")).map_err(|e| e.to_string())
}

fn regime(text: &str) -> Regime {
    let s = parse(text).unwrap();
    let units = Units::new(s.scene.units.unit_match()).unwrap();
    Regime::of(&s.scene, &units).expect("a flow scene")
}

/// The paper's units match by hand: r' = 1 µm, µ' = 4.725e-6/12.125 N/m, η' = 6e-3/1.8 Pa·s,
/// τ' = r'η'/µ' (S27), kBT^M = kB·310.15 K / (µ' r'²) (S22).
struct Hand {
    tau: f64,
    kbt: f64,
    pressure: f64,
}

fn hand() -> Hand {
    let mu = 4.725e-6 / 12.125;
    let eta = 6e-3 / 1.8;
    let r = 1e-6;
    Hand { tau: r * eta / mu, kbt: 1.380649e-23 * 310.15 / (mu * r * r), pressure: mu / r }
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-9 * b.abs(), "{what}: {a} against the hand value {b}");
}

#[test]
fn tank_treading_regime_matches_a_hand_calculation() {
    let h = hand();
    let r = regime(&builtin("tank-treading"));
    // Shear at 20 1/s, R = 7.82/2 model lengths, η = 8.79 measured, ρ = 3, a = 75 kBT/ρ.
    let radius = 3.91;
    let u = 20.0 * h.tau * radius;
    let c2 = h.kbt + 2.0 * 0.101 * (75.0 * h.kbt / 3.0) * 3.0;
    close(r.velocity, u, "U = γ̇R");
    close(r.sound_speed, c2.sqrt(), "c");
    close(r.reynolds, 3.0 * u * radius / 8.79, "Re");
    close(r.mach, u / c2.sqrt(), "Ma");
    close(r.stress_over_bulk, 8.79 * 20.0 * h.tau / (3.0 * c2), "ηγ̇/K");
    assert_eq!(r.viscosity_source, ViscositySource::Measured);
    // The figures for this fluid: c ≈ 0.42, K ≈ 0.21 Pa; at 20 1/s Re ≈ 0.9, Ma ≈ 1.6.
    assert!((r.sound_speed - 0.421).abs() < 1e-3 && (r.bulk_modulus * h.pressure - 0.2075).abs() < 1e-3);
    assert!((r.reynolds - 0.893).abs() < 1e-3 && (r.mach - 1.588).abs() < 1e-3, "{r:?}");
}

#[test]
fn channel_flow_regime_matches_a_hand_calculation() {
    let h = hand();
    let r = regime(&builtin("channel-flow"));
    // Plane Poiseuille flow, τw = 0.15 Pa, H = 8 µm: centreline U = τw H / 4η, wall rate τw/η.
    let tau_w = 0.15 / h.pressure;
    let u = tau_w * 8.0 / (4.0 * 8.79);
    let c2 = h.kbt + 2.0 * 0.101 * (75.0 * h.kbt / 3.0) * 3.0;
    close(r.velocity, u, "U");
    close(r.reynolds, 3.0 * u * 3.91 / 8.79, "Re");
    close(r.mach, u / c2.sqrt(), "Ma");
    close(r.stress_over_bulk, tau_w / (3.0 * c2), "τw/K");
}

/// s = 1 is Groot & Warren's own formula, 45 kBT/(4πγ rc³) + 2πγρ² rc⁵/1575.
#[test]
fn the_viscosity_estimate_is_groot_and_warrens_at_s_1() {
    let (kbt, rho, gamma, rc): (f64, f64, f64, f64) = (1.0, 3.0, 4.5, 1.0);
    let pi = std::f64::consts::PI;
    let gw = 45.0 * kbt / (4.0 * pi * gamma * rc.powi(3)) + 2.0 * pi * gamma * rho * rho * rc.powi(5) / 1575.0;
    close(dpd_viscosity_estimate(kbt, rho, gamma, 1.0, rc), gw, "η(s = 1)");
    // Both measured sets of docs/viscosity.md lie within 40 % of it (kinetic theory ignores
    // the fluid's structure).
    for (kbt, gamma, s, measured) in [(1.0, 4.5, 1.0, 0.914), (0.011, 43.0, 0.25, 8.79)] {
        let e = dpd_viscosity_estimate(kbt, 3.0, gamma, s, 1.0);
        assert!((e / measured - 1.0).abs() < 0.4, "γ = {gamma}, s = {s}: estimate {e}, measured {measured}");
    }
}

#[test]
fn scenes_outside_the_regime_are_refused_unless_they_ask() {
    for name in ["tank-treading", "channel-flow"] {
        let text = builtin(name);
        let start = text.find("allow_regime").unwrap();
        let end = start + text[start..].find('\n').unwrap();
        let without = format!("{}{}", &text[..start], &text[end..]);
        let e = parse(&without).unwrap_err();
        assert!(e.contains("experiment") && e.contains("Ma = ") && e.contains("run.allow_regime"), "{name}: {e}");
        assert!(parse(&text).is_ok(), "{name}: the built-in asks to run outside the regime");
        // An empty reason is no reason.
        let empty = format!("{}allow_regime = \"  \"{}", &text[..start], &text[end..]);
        assert!(parse(&empty).unwrap_err().contains("run.allow_regime"), "{name}");
    }
    // A slow enough shear is in the regime and needs no permission: 0.05 1/s gives
    // ηγ̇/K = 8.79 · 0.05 τ' / K ≈ 0.007.
    let text = builtin("tank-treading");
    let start = text.find("allow_regime").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let slow = format!("{}{}", &text[..start], &text[end..]).replace("shear_rate = 20.0", "shear_rate = 0.05");
    let r = regime(&slow);
    assert!(r.reynolds <= LIMIT && r.mach <= LIMIT && r.stress_over_bulk <= LIMIT, "{r:?}");
    // Fluctuations have no imposed flow: nothing to allow.
    let e = parse(&builtin("fluctuations").replace("dump_every = 2500", "dump_every = 2500\nallow_regime = \"why\"")).unwrap_err();
    assert!(e.contains("run.allow_regime") && e.contains("only tank-treading and channel-flow"), "{e}");
}
