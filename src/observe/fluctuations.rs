//! Convergence figures of the fluctuations experiment, from the per-sample heights of the
//! sampled top-surface vertices ([`super::Observer::top_heights`]) after the burn-in:
//!
//! - the height RMS against the averaging window: the samples cut into blocks of `w`
//!   consecutive samples, the RMS of each vertex's height about its own block mean taken per
//!   block, and their mean and standard error over the blocks, for windows from a few samples
//!   to the whole run. Slow modes enter as the window grows; the RMS is converged when it
//!   plateaus within its error bar;
//! - the distribution of the height deviations (each vertex about its own mean over all the
//!   samples), as a probability density per nm with the Gaussian of the same variance.

use super::experiment::{PlotData, BURN_IN};
use super::Table;
use crate::engine::flow::mean_and_error;

/// Bins of the height distribution.
const BINS: usize = 41;

/// RMS of each vertex's height about its own mean over `samples` (rows: sample, columns:
/// vertex), over vertices and samples.
fn rms(samples: &[Vec<f64>]) -> f64 {
    let n = samples.len() as f64;
    let nv = samples[0].len();
    let mut sum = 0.0;
    for k in 0..nv {
        let m = samples.iter().map(|h| h[k]).sum::<f64>() / n;
        sum += samples.iter().map(|h| (h[k] - m).powi(2)).sum::<f64>();
    }
    (sum / (n * nv as f64)).sqrt()
}

/// The samples after the burn-in.
fn settled(heights: &[Vec<f64>]) -> &[Vec<f64>] {
    &heights[(heights.len() as f64 * BURN_IN).floor() as usize..]
}

/// Window lengths (samples): doubling from 4 to the whole settled run.
fn windows(n: usize) -> Vec<usize> {
    let mut w: Vec<usize> = std::iter::successors(Some(4usize), |w| Some(w * 2)).take_while(|&w| w < n).collect();
    if n >= 2 {
        w.push(n);
    }
    w
}

/// `window_s, window_samples, blocks, height_rms_nm, height_rms_error_nm` (the error is the
/// standard error over the blocks, 0 for a single block). `nm` converts a model length to nm,
/// `sample_s` is the time between samples.
pub fn rms_against_window(heights: &[Vec<f64>], nm: f64, sample_s: f64) -> Table {
    let mut t = Table::new(&["window_s", "window_samples", "blocks", "height_rms_nm", "height_rms_error_nm"]);
    let h = settled(heights);
    for w in windows(h.len()) {
        let values: Vec<f64> = h.chunks_exact(w).map(|block| rms(block) * nm).collect();
        let (mean, error) = mean_and_error(&values);
        let error = if values.len() > 1 { error } else { 0.0 };
        t.rows.push(vec![w as f64 * sample_s, w as f64, values.len() as f64, mean, error]);
    }
    t
}

/// `height_nm, probability_per_nm, gaussian_per_nm` of the deviations of each vertex's height
/// from its own mean, over the settled samples.
pub fn height_distribution(heights: &[Vec<f64>], nm: f64) -> Table {
    let mut t = Table::new(&["height_nm", "probability_per_nm", "gaussian_per_nm"]);
    let h = settled(heights);
    if h.len() < 2 {
        return t;
    }
    let n = h.len() as f64;
    let nv = h[0].len();
    let mut deviations = Vec::with_capacity(h.len() * nv);
    for k in 0..nv {
        let m = h.iter().map(|s| s[k]).sum::<f64>() / n;
        deviations.extend(h.iter().map(|s| (s[k] - m) * nm));
    }
    let sigma = (deviations.iter().map(|d| d * d).sum::<f64>() / deviations.len() as f64).sqrt();
    let half = 4.0 * sigma.max(f64::MIN_POSITIVE);
    let width = 2.0 * half / BINS as f64;
    let mut counts = vec![0usize; BINS];
    for d in &deviations {
        let k = ((d + half) / width).floor();
        if k >= 0.0 && (k as usize) < BINS {
            counts[k as usize] += 1;
        }
    }
    let total = deviations.len() as f64;
    for (k, c) in counts.iter().enumerate() {
        let x = -half + (k as f64 + 0.5) * width;
        let gauss = (-0.5 * (x / sigma).powi(2)).exp() / (sigma * (2.0 * std::f64::consts::PI).sqrt());
        t.rows.push(vec![x, *c as f64 / (total * width), gauss]);
    }
    t
}

/// Plots of the two tables.
pub fn plots(name: &str, window: &Table, distribution: &Table) -> [PlotData; 2] {
    let col = |t: &Table, c: &str| t.column(c).unwrap_or_default();
    let pairs = |x: Vec<f64>, y: Vec<f64>| x.into_iter().zip(y).collect::<Vec<_>>();
    let rms = col(window, "height_rms_nm");
    let err = col(window, "height_rms_error_nm");
    let w = col(window, "window_s");
    [
        PlotData {
            title: format!("{name}: height RMS against the averaging window"),
            x_label: "window (s)".into(),
            y_label: "height RMS (nm)".into(),
            series: vec![
                ("RMS (mean over blocks)".into(), pairs(w.clone(), rms.clone())),
                ("mean + standard error".into(), pairs(w.clone(), rms.iter().zip(&err).map(|(r, e)| r + e).collect())),
                ("mean − standard error".into(), pairs(w, rms.iter().zip(&err).map(|(r, e)| r - e).collect())),
            ],
            markers: vec![],
        },
        PlotData {
            title: format!("{name}: distribution of the height deviations"),
            x_label: "height about the vertex's mean (nm)".into(),
            y_label: "probability density (1/nm)".into(),
            series: vec![
                ("measured".into(), pairs(col(distribution, "height_nm"), col(distribution, "probability_per_nm"))),
                ("Gaussian, same variance".into(), pairs(col(distribution, "height_nm"), col(distribution, "gaussian_per_nm"))),
            ],
            markers: vec![],
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Heights of independent Gaussian samples of a known σ: every window gives σ (a window of
    /// w samples underestimates it by the factor √((w−1)/w), the sample-variance bias), and the
    /// distribution is the Gaussian's.
    #[test]
    fn white_noise_has_a_flat_window_curve_and_a_gaussian_distribution() {
        use rand::{rngs::StdRng, SeedableRng};
        use rand_distr::{Distribution, Normal};
        let mut rng = StdRng::seed_from_u64(7);
        let normal = Normal::new(0.0, 2.0).unwrap();
        let heights: Vec<Vec<f64>> = (0..1250).map(|_| (0..20).map(|_| 5.0 + normal.sample(&mut rng)).collect()).collect();
        let t = rms_against_window(&heights, 1.0, 0.1);
        for row in &t.rows {
            let w = row[1];
            let expected = 2.0 * ((w - 1.0) / w).sqrt();
            assert!((row[3] - expected).abs() < 0.05 * expected, "{row:?} against {expected}");
        }
        assert_eq!(t.rows.last().unwrap()[1], 1000.0, "the last window is the whole settled run");
        let d = height_distribution(&heights, 1.0);
        let peak = d.rows.iter().map(|r| r[1]).fold(0.0, f64::max);
        assert!((peak - 1.0 / (2.0 * (2.0 * std::f64::consts::PI).sqrt())).abs() < 0.1 * peak, "{peak}");
        let mass: f64 = d.rows.iter().map(|r| r[1]).sum::<f64>() * (d.rows[1][0] - d.rows[0][0]);
        assert!((mass - 1.0).abs() < 1e-3, "{mass}");
    }

    /// A drift (a slowly sinking surface) makes the RMS grow with the window: the figure shows a
    /// run that has not relaxed.
    #[test]
    fn a_drift_makes_the_rms_grow_with_the_window() {
        let heights: Vec<Vec<f64>> = (0..1000).map(|k| vec![-0.01 * k as f64; 5]).collect();
        let t = rms_against_window(&heights, 1.0, 1.0);
        let rms = t.column("height_rms_nm").unwrap();
        assert!(rms.windows(2).all(|p| p[1] > p[0]), "{rms:?}");
    }
}
