//! Self-intersection of a triangulated surface: two triangles that share no vertex and cross
//! each other, found on a uniform grid of the triangles' bounding boxes (linear in the
//! triangle count for a surface of even resolution).
//!
//! Two such triangles cross when an edge of one passes through the interior of the other. The
//! test is strict (a touch at a corner or along an edge within round-off does not count), and
//! coplanar overlaps, where no edge passes through the other's plane, are not detected.

use crate::geom::Vec3;
use std::collections::HashMap;

/// The first pair `(s, t)`, `s < t`, of crossing triangles (smallest `s`, then smallest `t`), or
/// `None`. The triangles' vertex indices must be in range.
pub fn first_crossing(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Option<(usize, usize)> {
    if triangles.len() < 2 {
        return None;
    }
    let corners = |t: &[u32; 3]| t.map(|i| vertices[i as usize]);
    let bounds = |t: &[u32; 3]| {
        let p = corners(t);
        let lo = p[0].inf(&p[1]).inf(&p[2]);
        let hi = p[0].sup(&p[1]).sup(&p[2]);
        (lo, hi)
    };
    // Cells about as large as a triangle, so that each holds a few.
    let size = triangles.iter().map(|t| {
        let (lo, hi) = bounds(t);
        (hi - lo).max()
    });
    let h = (size.sum::<f64>() / triangles.len() as f64).max(f64::MIN_POSITIVE);
    let origin = vertices.iter().fold(Vec3::repeat(f64::INFINITY), |m, p| m.inf(p));
    let cell = |p: &Vec3| ((p - origin) / h).map(|c| c.floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut spans = Vec::with_capacity(triangles.len());
    // Triangles spanning more than this many cells along an axis are tested against every
    // other one (after a bounding-box test) instead of being listed in each cell.
    const MAX_SPAN: i64 = 8;
    let mut oversized = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        let (lo, hi) = bounds(tri);
        let (a, b) = (cell(&lo), cell(&hi));
        spans.push((a, b));
        if (0..3).any(|d| b[d].saturating_sub(a[d]) > MAX_SPAN) {
            oversized.push(t);
            continue;
        }
        for i in a.x..=b.x {
            for j in a.y..=b.y {
                for k in a.z..=b.z {
                    grid.entry([i, j, k]).or_default().push(t as u32);
                }
            }
        }
    }
    let overlap = |s: usize, t: usize| {
        let ((a, b), (c, d)) = (bounds(&triangles[s]), bounds(&triangles[t]));
        (0..3).all(|k| a[k] <= d[k] && c[k] <= b[k])
    };
    let mut candidates = Vec::new();
    for (s, tri) in triangles.iter().enumerate() {
        let (a, b) = spans[s];
        candidates.clear();
        if oversized.binary_search(&s).is_ok() {
            candidates.extend((s + 1..triangles.len()).filter(|&t| overlap(s, t)).map(|t| t as u32));
        } else {
            candidates.extend(oversized.iter().filter(|&&t| t > s && overlap(s, t)).map(|&t| t as u32));
            for i in a.x..=b.x {
                for j in a.y..=b.y {
                    for k in a.z..=b.z {
                        if let Some(list) = grid.get(&[i, j, k]) {
                            candidates.extend(list.iter().copied().filter(|&t| t as usize > s));
                        }
                    }
                }
            }
        }
        candidates.sort_unstable();
        candidates.dedup();
        let p = corners(tri);
        for &t in &candidates {
            let other = &triangles[t as usize];
            if other.iter().any(|v| tri.contains(v)) {
                continue;
            }
            let q = corners(other);
            if edges_cross(&p, &q) || edges_cross(&q, &p) {
                return Some((s, t as usize));
            }
        }
    }
    None
}

/// Whether an edge of `p` passes through the interior of triangle `q`.
fn edges_cross(p: &[Vec3; 3], q: &[Vec3; 3]) -> bool {
    (0..3).any(|k| segment_crosses(&p[k], &p[(k + 1) % 3], q))
}

/// Möller–Trumbore, strictly inside both the segment and the triangle (relative margin 1e-9).
fn segment_crosses(a: &Vec3, b: &Vec3, q: &[Vec3; 3]) -> bool {
    const MARGIN: f64 = 1e-9;
    let d = b - a;
    let (e1, e2) = (q[1] - q[0], q[2] - q[0]);
    let pvec = d.cross(&e2);
    let det = e1.dot(&pvec);
    let scale = d.norm() * e1.norm() * e2.norm();
    if det.abs() <= 1e-12 * scale {
        return false; // parallel to the plane (or a degenerate triangle)
    }
    let tvec = a - q[0];
    let u = tvec.dot(&pvec) / det;
    let qvec = tvec.cross(&e1);
    let v = d.dot(&qvec) / det;
    let t = e2.dot(&qvec) / det;
    u > MARGIN && v > MARGIN && u + v < 1.0 - MARGIN && t > MARGIN && t < 1.0 - MARGIN
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_through_a_triangle_crosses_it_and_one_beside_it_does_not() {
        let q = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        assert!(segment_crosses(&Vec3::new(0.2, 0.2, -1.0), &Vec3::new(0.2, 0.2, 1.0), &q));
        assert!(!segment_crosses(&Vec3::new(0.8, 0.8, -1.0), &Vec3::new(0.8, 0.8, 1.0), &q));
        assert!(!segment_crosses(&Vec3::new(0.2, 0.2, 0.5), &Vec3::new(0.2, 0.2, 1.0), &q));
    }
}
