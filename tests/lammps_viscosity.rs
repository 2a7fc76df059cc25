//! The shear viscosity of DPD water by reverse Poiseuille flow (docs/viscosity.md), measured by
//! the native engine and by LAMMPS's own `pair_style dpd/ext` with the same protocol and fit
//! (`rbc viscosity`): the two must agree within their statistical errors. A short version of
//! the documented command (about 40 s); it fails, never skips, when LAMMPS is missing.
#![cfg(feature = "lammps")]

mod lammps_common;

use std::process::Command;

/// `rbc viscosity` on DPD water (its defaults: a = 25, γ = 4.5, ρ = 3, kBT = 1) at test size.
fn measure() -> Vec<(String, f64, f64)> {
    let out = Command::new(env!("CARGO_BIN_EXE_rbc"))
        .args(["viscosity", "--edges", "6,6,12", "--g", "0.1", "--equilibration", "1000", "--blocks", "10"])
        .args(["--block-steps", "1000", "--threads", "1", "--json"])
        .arg("--lmp")
        .arg(lammps_common::lmp_binary())
        .output()
        .expect("rbc viscosity runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "rbc viscosity failed:\n{text}\n{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    assert!(json["note"].is_null(), "{}", json["note"]);
    json["estimates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["code"].as_str().unwrap().to_string(), e["eta"].as_f64().unwrap(), e["eta_error"].as_f64().unwrap()))
        .collect()
}

#[test]
fn engine_and_lammps_pair_dpd_give_the_same_viscosity() {
    let estimates = measure();
    assert_eq!(estimates.iter().map(|e| e.0.as_str()).collect::<Vec<_>>(), ["rbc engine", "LAMMPS"]);
    let [(_, engine, engine_err), (_, lammps, lammps_err)] = [estimates[0].clone(), estimates[1].clone()];
    println!("η: engine {engine:.4} ± {engine_err:.4}, LAMMPS {lammps:.4} ± {lammps_err:.4}");
    let sigma = (engine_err * engine_err + lammps_err * lammps_err).sqrt();
    // Each error is about 5 % of η; the bound resolves a difference of about 20 %.
    assert!(sigma < 0.08 * lammps, "errors too large to compare: ±{sigma}");
    assert!((engine - lammps).abs() < 3.0 * sigma, "engine η {engine} ± {engine_err}, LAMMPS η {lammps} ± {lammps_err}");
}
