//! Geometry of a membrane snapshot: extents, principal axes, binned area ratios, material
//! point angles, and the least-squares line the tank-treading frequency comes from. Pure
//! functions of positions, in whatever length unit the positions have.

use crate::geom::triangle_area;
use crate::Vec3;
use nalgebra::{Matrix3, SymmetricEigen};

/// `max − min` of the projections of `x` on `direction` (a unit vector).
pub fn extent(x: &[Vec3], direction: &Vec3) -> f64 {
    let (lo, hi) = x.iter().map(|p| p.dot(direction)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s), hi.max(s)));
    hi - lo
}

/// Directions sampled for [`transverse_diameter`]: half a turn in steps of half a degree.
const TRANSVERSE_DIRECTIONS: usize = 360;

/// The largest extent of `x` over directions perpendicular to the coordinate axis `axis`
/// (0, 1, 2): the transverse diameter of a cell stretched along that axis.
pub fn transverse_diameter(x: &[Vec3], axis: usize) -> f64 {
    let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
    (0..TRANSVERSE_DIRECTIONS)
        .map(|k| {
            let phi = std::f64::consts::PI * k as f64 / TRANSVERSE_DIRECTIONS as f64;
            let mut d = Vec3::zeros();
            d[u] = phi.cos();
            d[w] = phi.sin();
            extent(x, &d)
        })
        .fold(0.0, f64::max)
}

pub fn centroid(x: &[Vec3]) -> Vec3 {
    x.iter().sum::<Vec3>() / x.len().max(1) as f64
}

/// The cell's principal axes (eigenvectors of the gyration tensor) and its extent along each,
/// largest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    pub directions: [Vec3; 3],
    pub extents: [f64; 3],
}

pub fn principal_axes(x: &[Vec3]) -> Axes {
    let c = centroid(x);
    let g = x.iter().map(|p| (p - c) * (p - c).transpose()).sum::<Matrix3<f64>>() / x.len().max(1) as f64;
    let eigen = SymmetricEigen::new(g);
    let mut axes: Vec<(f64, Vec3)> = (0..3)
        .map(|k| {
            let d: Vec3 = eigen.eigenvectors.column(k).into();
            (extent(x, &d), d)
        })
        .collect();
    axes.sort_by(|a, b| b.0.total_cmp(&a.0));
    Axes { directions: [axes[0].1, axes[1].1, axes[2].1], extents: [axes[0].0, axes[1].0, axes[2].0] }
}

/// The angle (degrees, in (−90, 90]) between the flow direction (axis `flow`) and the cell's
/// longest axis within the flow–gradient plane (axes `flow`, `gradient`), measured from the
/// flow toward the gradient direction: the inclination of a cell in shear flow. The axis is
/// the major eigenvector of the gyration tensor projected on that plane.
pub fn inclination(x: &[Vec3], flow: usize, gradient: usize) -> f64 {
    let c = centroid(x);
    let (mut sxx, mut sxz, mut szz) = (0.0, 0.0, 0.0);
    for p in x {
        let (a, b) = (p[flow] - c[flow], p[gradient] - c[gradient]);
        sxx += a * a;
        sxz += a * b;
        szz += b * b;
    }
    // Major axis of the 2×2 tensor [[sxx, sxz], [sxz, szz]].
    let angle = 0.5 * (2.0 * sxz).atan2(sxx - szz);
    let deg = angle.to_degrees();
    if deg <= -90.0 {
        deg + 180.0
    } else {
        deg
    }
}

/// Current over reference area of the triangles whose centroid falls in each of `bins` bins of
/// width `width` from `lo` along `coordinate` (NaN for a bin without triangles).
pub fn area_ratio_profile(
    x: &[Vec3],
    triangles: &[[u32; 3]],
    a0: &[f64],
    coordinate: impl Fn(&Vec3) -> f64,
    lo: f64,
    width: f64,
    bins: usize,
) -> Vec<f64> {
    let (mut area, mut reference) = (vec![0.0; bins], vec![0.0; bins]);
    for (t, &a0) in triangles.iter().zip(a0) {
        let [a, b, c] = t.map(|v| x[v as usize]);
        let k = ((coordinate(&((a + b + c) / 3.0)) - lo) / width).floor();
        if k >= 0.0 && (k as usize) < bins {
            area[k as usize] += triangle_area(&a, &b, &c);
            reference[k as usize] += a0;
        }
    }
    area.iter().zip(&reference).map(|(a, r)| if *r > 0.0 { a / r } else { f64::NAN }).collect()
}

/// Least-squares line `y = intercept + slope t` and the standard error of the slope (from the
/// residuals, assuming independent errors; samples of a smooth rotation are close to that
/// when the rotation dominates the noise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    pub slope: f64,
    pub intercept: f64,
    pub slope_error: f64,
}

pub fn line_fit(t: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = t.len().min(y.len());
    if n < 3 {
        return None;
    }
    let (mt, my) = (t[..n].iter().sum::<f64>() / n as f64, y[..n].iter().sum::<f64>() / n as f64);
    let stt: f64 = t[..n].iter().map(|ti| (ti - mt).powi(2)).sum();
    if !(stt > 0.0) {
        return None;
    }
    let sty: f64 = t[..n].iter().zip(&y[..n]).map(|(ti, yi)| (ti - mt) * (yi - my)).sum();
    let slope = sty / stt;
    let intercept = my - slope * mt;
    let residual: f64 = t[..n].iter().zip(&y[..n]).map(|(ti, yi)| (yi - intercept - slope * ti).powi(2)).sum();
    Some(LineFit { slope, intercept, slope_error: (residual / (n as f64 - 2.0) / stt).sqrt() })
}

/// The mean rotation of material points about a moving centre in one plane (axes `u`, `w`,
/// the angle measured from `u` toward `w`), unwrapped sample to sample, so it counts whole
/// turns. Samples must be close enough that no point turns by half a turn between two.
#[derive(Debug, Clone, PartialEq)]
pub struct RotationTracker {
    u: usize,
    w: usize,
    last: Vec<f64>,
    turned: Vec<f64>,
}

impl RotationTracker {
    pub fn new(u: usize, w: usize) -> RotationTracker {
        RotationTracker { u, w, last: Vec::new(), turned: Vec::new() }
    }

    /// Adds a sample of the points `x` (the same points, in the same order, every time) and
    /// returns the mean angle turned since the first sample (radians).
    pub fn sample(&mut self, x: &[Vec3]) -> f64 {
        let c = centroid(x);
        let angles: Vec<f64> = x.iter().map(|p| (p[self.w] - c[self.w]).atan2(p[self.u] - c[self.u])).collect();
        if self.last.len() != angles.len() {
            self.turned = vec![0.0; angles.len()];
        } else {
            for ((turned, last), now) in self.turned.iter_mut().zip(&self.last).zip(&angles) {
                let mut d = now - last;
                d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
                *turned += d;
            }
        }
        self.last = angles;
        self.turned.iter().sum::<f64>() / self.turned.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotating_ring_turns_by_its_angle() {
        let ring = |phase: f64| -> Vec<Vec3> {
            (0..12).map(|k| {
                let a = phase + std::f64::consts::TAU * k as f64 / 12.0;
                Vec3::new(3.0 + 2.0 * a.cos(), 1.0, 5.0 + a.sin())
            })
            .collect()
        };
        let mut tracker = RotationTracker::new(0, 2);
        let mut last = 0.0;
        for step in 0..40 {
            last = tracker.sample(&ring(-0.4 * step as f64));
        }
        // An ellipse's points turn unevenly about the centre, but each makes the same turns.
        assert!((last - (-0.4 * 39.0)).abs() < 0.5, "{last}");
        let t: Vec<f64> = (0..10).map(|k| k as f64).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.0 - 0.5 * t).collect();
        let fit = line_fit(&t, &y).unwrap();
        assert!((fit.slope + 0.5).abs() < 1e-12 && (fit.intercept - 2.0).abs() < 1e-12 && fit.slope_error < 1e-9);
    }

    #[test]
    fn extents_and_inclination_of_a_tilted_box_of_points() {
        let tilt = 20f64.to_radians();
        let (long, short) = (Vec3::new(tilt.cos(), 0.0, tilt.sin()), Vec3::new(-tilt.sin(), 0.0, tilt.cos()));
        let x: Vec<Vec3> = (0..21)
            .flat_map(|i| (0..5).map(move |j| long * (i as f64 - 10.0) * 0.4 + short * (j as f64 - 2.0) * 0.3))
            .collect();
        assert!((inclination(&x, 0, 2) - 20.0).abs() < 1e-9);
        let axes = principal_axes(&x);
        assert!((axes.extents[0] - 8.0).abs() < 1e-9 && (axes.extents[1] - 1.2).abs() < 1e-9, "{axes:?}");
        assert!((extent(&x, &Vec3::x()) - (8.0 * tilt.cos() + 1.2 * tilt.sin())).abs() < 1e-9);
    }
}
