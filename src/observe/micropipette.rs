//! The micropipette's per-stage observables (docs/micropipette.md, after Discher et al. 1994's
//! fluorescence measurement): the aspiration length `L` of the bilayer and how far the
//! cytoskeleton followed it, and the area ratios `A/A0` of both networks at the cap and the
//! entrance of the aspirated tongue. Pure functions of a snapshot; lengths in whatever unit
//! the positions have.
//!
//! Regions, by triangle centroid (`s` along the pipette axis from the mouth plane inwards, `r`
//! from the axis): the *cap* is the last `Rp/2` of the bilayer's tongue, `L − Rp/2 < s ≤ L`;
//! the *entrance* the ring of membrane at the mouth, `|s| ≤ Rp/2` and `r < 2 Rp` (the tongue's
//! first `Rp/2` and the cell's surface just outside, where the network is drawn in). Both are
//! defined only once the tongue is longer than `Rp` (so that they do not overlap);
//! otherwise their ratios are NaN. A network with no triangle in a region (a cytoskeleton that
//! did not follow the bilayer) has NaN there.

use super::experiment::PlotData;
use super::Table;
use crate::geom::triangle_area;
use crate::model::cell::Network;
use crate::Vec3;

/// The pipette as the observables see it: mouth centre, unit axis into the pipette, inner
/// radius `Rp`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipetteFrame {
    pub mouth: Vec3,
    pub axis: Vec3,
    pub radius: f64,
}

impl PipetteFrame {
    /// Axial coordinate `s` (positive inside the pipette).
    pub fn axial(&self, x: &Vec3) -> f64 {
        (x - self.mouth).dot(&self.axis)
    }

    /// Distance `r` from the axis.
    pub fn radial(&self, x: &Vec3) -> f64 {
        let d = x - self.mouth;
        (d - self.axis * d.dot(&self.axis)).norm()
    }
}

/// `A/A0` of the cytoskeleton and of the bilayer in one region (equal for a one-component cell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaRatios {
    pub cytoskeleton: f64,
    pub bilayer: f64,
}

/// What one stage of aspiration measured (lengths in the positions' unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aspiration {
    /// `L`: the bilayer's farthest point along the axis from the mouth (negative: outside).
    pub length: f64,
    /// `L / Rp`.
    pub length_over_radius: f64,
    /// The cytoskeleton's farthest vertex along the axis from the mouth.
    pub cytoskeleton_length: f64,
    /// How far the cytoskeleton followed: its length over `L` (NaN while `L ≤ 0`).
    pub cytoskeleton_reach: f64,
    pub cap: AreaRatios,
    pub entrance: AreaRatios,
}

impl Aspiration {
    /// The same with its lengths divided by `per_unit` (model lengths per µm: µm).
    pub fn scaled(self, per_unit: f64) -> Aspiration {
        Aspiration { length: self.length / per_unit, cytoskeleton_length: self.cytoskeleton_length / per_unit, ..self }
    }
}

/// The farthest axial coordinate of the vertices of `network`.
fn farthest(frame: &PipetteFrame, x: &[Vec3], network: &Network) -> f64 {
    network.triangles.iter().flatten().map(|&v| frame.axial(&x[v as usize])).fold(f64::NEG_INFINITY, f64::max)
}

/// `A/A0` of the triangles of `network` whose centroid lies in `lo < s ≤ hi`, `r < r_max`
/// (NaN if none).
fn area_ratio_between(frame: &PipetteFrame, x: &[Vec3], network: &Network, (lo, hi): (f64, f64), r_max: f64) -> f64 {
    let (mut area, mut reference) = (0.0, 0.0);
    for (t, &a0) in network.triangles.iter().zip(&network.triangle_a0) {
        let [a, b, c] = t.map(|v| x[v as usize]);
        let centroid = (a + b + c) / 3.0;
        let s = frame.axial(&centroid);
        if s > lo && s <= hi && frame.radial(&centroid) < r_max {
            area += triangle_area(&a, &b, &c);
            reference += a0;
        }
    }
    if reference > 0.0 {
        area / reference
    } else {
        f64::NAN
    }
}

/// The stage's observables for the networks `cytoskeleton` and `bilayer` (the same network
/// for a one-component cell) at positions `x`.
pub fn measure(frame: &PipetteFrame, x: &[Vec3], cytoskeleton: &Network, bilayer: &Network) -> Aspiration {
    let length = farthest(frame, x, bilayer);
    let cytoskeleton_length = farthest(frame, x, cytoskeleton);
    let half = 0.5 * frame.radius;
    let region = |band: (f64, f64), r_max: f64| {
        if length > frame.radius {
            AreaRatios {
                cytoskeleton: area_ratio_between(frame, x, cytoskeleton, band, r_max),
                bilayer: area_ratio_between(frame, x, bilayer, band, r_max),
            }
        } else {
            AreaRatios { cytoskeleton: f64::NAN, bilayer: f64::NAN }
        }
    };
    Aspiration {
        length,
        length_over_radius: length / frame.radius,
        cytoskeleton_length,
        cytoskeleton_reach: if length > 0.0 { cytoskeleton_length / length } else { f64::NAN },
        cap: region((length - half, length), f64::INFINITY),
        entrance: region((-half, half), 2.0 * frame.radius),
    }
}

/// Mean edge length of `network` at positions `x`: with the pipette's diameter, how well the
/// mesh resolves the pipette.
pub fn mean_edge(x: &[Vec3], network: &Network) -> f64 {
    network.edges.iter().map(|&[a, b]| (x[a as usize] - x[b as usize]).norm()).sum::<f64>() / network.edges.len().max(1) as f64
}

/// The wall function Φ of [`half_space_length`]: Theret et al. (1988) give Φ ≈ 2.0–2.1 for
/// the usual pipette wall thickness (outer over inner radius about 1.5, as the scene's glass).
pub const WALL_FUNCTION: f64 = 2.1;

/// The classical small-deformation aspiration length of an elastic half-space (Theret,
/// Levesque, Sato, Nerem & Wheeler 1988, J. Biomech. Eng. 110:190) written for a membrane of
/// shear modulus µs: `ΔP Rp / µs = (2π/Φ) L/Rp`, so `L = Φ ΔP Rp² / (2π µs)`. Units: ΔP in Pa
/// (pN/µm²), Rp in µm, µs in pN/µm, `L` in µm. Meant for small `L/Rp` only.
pub fn half_space_length(pressure: f64, radius: f64, shear_modulus: f64) -> f64 {
    WALL_FUNCTION * pressure * radius * radius / (std::f64::consts::TAU * shear_modulus)
}

/// The chart of `profiles` (the rows of [`super::Observer::profiles`]: stage, ΔP, axial
/// position, cytoskeleton and bilayer `A/A0`): both networks' area ratio along the axis, one
/// pair of series per loaded stage.
pub fn profile_plot(name: &str, profiles: &Table) -> PlotData {
    let mut series = Vec::new();
    let mut pressures: Vec<f64> = profiles.rows.iter().map(|r| r[1]).filter(|&p| p != 0.0).collect();
    pressures.dedup();
    for p in pressures {
        for (column, network) in [(3, "cytoskeleton"), (4, "bilayer")] {
            let points: Vec<(f64, f64)> = profiles.rows.iter().filter(|r| r[1] == p && r[column].is_finite()).map(|r| (r[2], r[column])).collect();
            series.push((format!("{network}, {p} Pa"), points));
        }
    }
    PlotData {
        title: format!("{name}: area ratios along the pipette axis"),
        x_label: "axial position from the mouth (µm; > 0 inside the pipette)".into(),
        y_label: "A/A0".into(),
        series,
        markers: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of unit right triangles along x from 0 to n, in the plane z = 0: two per unit
    /// square, reference area 1/2 each.
    fn strip(n: u32) -> (Vec<Vec3>, Network) {
        let mut x = Vec::new();
        for i in 0..=n {
            x.push(Vec3::new(i as f64, 0.0, 0.0));
            x.push(Vec3::new(i as f64, 1.0, 0.0));
        }
        let triangles: Vec<[u32; 3]> = (0..n).flat_map(|i| [[2 * i, 2 * i + 2, 2 * i + 1], [2 * i + 1, 2 * i + 2, 2 * i + 3]]).collect();
        let a0 = vec![0.5; triangles.len()];
        let mut edges: Vec<[u32; 2]> = triangles.iter().flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]]).map(|[a, b]| [a.min(b), a.max(b)]).collect();
        edges.sort_unstable();
        edges.dedup();
        (x, Network { edges, triangles, triangle_a0: a0, ..Network::default() })
    }

    #[test]
    fn cap_and_entrance_of_a_strip_stretched_at_its_tip() {
        let (mut x, net) = strip(8);
        // Stretch the last unit (x from 7 to 8) to length 2: the strip's tip triangles double.
        x[16].x = 9.0;
        x[17].x = 9.0;
        let frame = PipetteFrame { mouth: Vec3::new(1.0, 0.0, 0.0), axis: Vec3::x(), radius: 2.0 };
        let a = measure(&frame, &x, &net, &net);
        assert_eq!(a.length, 8.0);
        assert_eq!(a.length_over_radius, 4.0);
        assert_eq!(a.cytoskeleton_reach, 1.0);
        // The cap is s in (7, 8]: the stretched pair's centroids are at x = 8 1/3 and 8 2/3.
        assert!((a.cap.cytoskeleton - 2.0).abs() < 1e-12, "{a:?}");
        // The entrance |s| <= 1: the pairs with centroids at x = 1/3 to 1 2/3, unstretched.
        assert!((a.entrance.bilayer - 1.0).abs() < 1e-12, "{a:?}");
        assert!((mean_edge(&x, &net) - (27.0 + 7.0 * 2f64.sqrt() + 5f64.sqrt()) / 33.0).abs() < 1e-12);
    }

    #[test]
    fn a_network_that_stays_outside_has_no_cap_value() {
        let (x, net) = strip(8);
        let (y, short) = strip(3);
        let frame = PipetteFrame { mouth: Vec3::new(2.0, 0.0, 0.0), axis: Vec3::x(), radius: 1.0 };
        let mut all = x.clone();
        all.extend(y);
        let shifted = Network { triangles: short.triangles.iter().map(|t| t.map(|v| v + 18)).collect(), ..short };
        let a = measure(&frame, &all, &shifted, &net);
        assert_eq!(a.cytoskeleton_length, 1.0);
        assert!((a.cytoskeleton_reach - 1.0 / 6.0).abs() < 1e-12);
        assert!(a.cap.cytoskeleton.is_nan() && (a.cap.bilayer - 1.0).abs() < 1e-12, "{a:?}");
    }
}
