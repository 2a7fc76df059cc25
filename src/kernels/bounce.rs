//! Bounce-back collision rules, written once for the native engine ([`crate::engine::bounce`],
//! [`crate::engine::walls`]) and the LAMMPS fixes `rbc/bounce` and `rbc/wall`
//! ([`crate::lammps::fix_bounce`], [`crate::lammps::fix_wall`]).
//!
//! Both rules act on one particle after the drift of a step, from where it was before the
//! drift, with the velocity `v` it drifted with. They know nothing of boxes or ranks: the caller
//! puts the particle and the surface in one periodic frame.
//!
//! - A moving triangle ([`crossing`], [`reflect_off_triangle`], [`bounce_off_surface`]): over
//!   the drift the particle moves on `p(t) = p0 + t (p1 − p0)`, `t ∈ [0,1]`, the triangle's
//!   corners linearly from old to new. The particle's height over the moving plane,
//!   `s(t) = (p(t) − a(t))·((b(t) − a(t)) × (c(t) − a(t)))`, is a cubic in `t`; where `s(0)` and
//!   `s(1)` differ in sign the crossing time is found by bisection on the exact `s(t)` and is a
//!   hit if `p(t*)` lies in the triangle then (a cubic with equal end signs may touch the plane
//!   twice and leave the particle where it started, which needs no bounce). The earliest hit of
//!   all candidate triangles wins. The particle (inverse mass `1/m`) and the triangle's contact
//!   point collide: the particle gets the impulse `J`, the corners the reaction `−J` split by
//!   the hit's barycentric weights, `Δv_k = −w_k J / m_k` (`1/m_k = 0` for a held corner), and
//!   `J` is the one that reverses their relative velocity, `v' − u' = −(v − u)`, where `u` is
//!   the contact point's velocity (barycentric mix of the corner displacements over Δt) and
//!   `u' = u + Σ w_k Δv_k`:
//!   `J = 2 μ (u − v)`, `1/μ = 1/m + Σ_k w_k² / m_k`. Linear momentum is conserved exactly;
//!   kinetic energy too, `ΔKE = J·(v − u) + |J|²/2μ = 0`, when the corners moved with their
//!   velocities over the drift (`u = Σ w_k v_k`); angular momentum at the instant of the hit
//!   (the impulse pair acts at one point). Against held corners only (`1/m_k = 0`) it is the
//!   plain bounce-back `v' = 2u − v`. (docs/engine.md, "Bounce-back with reaction", has what
//!   summing several bounces per step and not moving the corners after the hit do to energy
//!   and angular momentum.) The particle travels the rest of the step with `v'` from the hit
//!   point; if that would still leave it on the far side of the triangle's new plane it is put
//!   just in front of the triangle's new position instead.
//! - A planar wall normal to an axis sliding with tangential velocity `U` ([`Wall`],
//!   [`wall_bounce`]): a particle beyond it after the drift crossed at `t* = (p − x_old)/v` along
//!   the axis, `x_old = x − v Δt`, and continues from the crossing point with `2U − v` for the
//!   remaining `Δt − t*`: `x ← x + 2(U − v)(Δt − t*)`, which mirrors the normal coordinate about
//!   the wall. Reversing the tangential part too (not only the normal part, as a specular wall
//!   would) is what gives no slip.

use crate::geom::Vec3;

/// Where a bounced particle ends the step and how fast it goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounced {
    pub x: Vec3,
    pub v: Vec3,
}

/// Crossing time and barycentric weights of the first passage of a point moving `p0 → p1`
/// through the triangle moving `old → new`, if any.
pub fn crossing(p0: &Vec3, p1: &Vec3, old: &[Vec3; 3], new: &[Vec3; 3]) -> Option<(f64, [f64; 3])> {
    let at = |t: f64| -> (Vec3, [Vec3; 3]) { (p0 + (p1 - p0) * t, [0, 1, 2].map(|k| old[k] + (new[k] - old[k]) * t)) };
    let height = |t: f64| {
        let (p, [a, b, c]) = at(t);
        (p - a).dot(&(b - a).cross(&(c - a)))
    };
    let (s0, s1) = (height(0.0), height(1.0));
    if !(s0 * s1 < 0.0 || (s0 != 0.0 && s1 == 0.0)) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if height(mid) * s0 > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = hi;
    let (p, [a, b, c]) = at(t);
    let n = (b - a).cross(&(c - a));
    let n2 = n.norm_squared();
    if !(n2 > 0.0) {
        return None;
    }
    // Barycentric weights of p's projection: sub-triangle areas over the whole.
    let w = [(b - p).cross(&(c - p)).dot(&n) / n2, (c - p).cross(&(a - p)).dot(&n) / n2, (a - p).cross(&(b - p)).dot(&n) / n2];
    const EDGE_TOLERANCE: f64 = 1e-9;
    w.iter().all(|&wk| wk >= -EDGE_TOLERANCE).then_some((t, w))
}

/// A bounce off one triangle of a surface: the particle's new position and velocity, the impulse
/// `J` it received, and which triangle took the reaction with what barycentric weights (corner
/// `k` takes `−w_k J`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleBounce {
    pub bounced: Bounced,
    pub impulse: Vec3,
    pub triangle: usize,
    pub weights: [f64; 3],
}

impl TriangleBounce {
    /// The reaction impulse on each corner of the triangle, `−w_k J`.
    #[inline]
    pub fn reactions(&self) -> [Vec3; 3] {
        self.weights.map(|w| -self.impulse * w)
    }
}

/// The bounce of a particle of inverse mass `inverse_mass` that left `p0` with velocity `v` and
/// hit the triangle moving `old → new` (corner inverse masses `corner_inverse_masses`, 0 for a
/// held corner) at time `t` (fraction of the step `dt`) at barycentric weights `w` (module
/// docs): where it ends and the impulse `J` it got.
#[allow(clippy::too_many_arguments)]
pub fn reflect_off_triangle(
    p0: &Vec3,
    v: &Vec3,
    inverse_mass: f64,
    t: f64,
    w: &[f64; 3],
    old: &[Vec3; 3],
    new: &[Vec3; 3],
    corner_inverse_masses: &[f64; 3],
    dt: f64,
) -> (Bounced, Vec3) {
    let (a, b) = (old, new);
    let u: Vec3 = (0..3).map(|k| (b[k] - a[k]) * (w[k] / dt)).sum();
    let inverse_reduced_mass = inverse_mass + (0..3).map(|k| w[k] * w[k] * corner_inverse_masses[k]).sum::<f64>();
    let impulse = (u - v) * (2.0 / inverse_reduced_mass);
    let v_new = v + impulse * inverse_mass;
    let at = |k: usize| a[k] + (b[k] - a[k]) * t;
    let hit: Vec3 = (0..3).map(|k| at(k) * w[k]).sum();
    let mut x_new = hit + v_new * ((1.0 - t) * dt);
    // The side the particle came from, relative to the triangle's new plane.
    let n = (b[1] - b[0]).cross(&(b[2] - b[0]));
    let side = ((p0 - a[0]).dot(&(a[1] - a[0]).cross(&(a[2] - a[0])))).signum();
    if (x_new - b[0]).dot(&n) * side <= 0.0 {
        let q: Vec3 = (0..3).map(|k| b[k] * w[k]).sum();
        let edge = (b[1] - b[0]).norm();
        x_new = q + n.normalize() * (side * 1e-6 * edge);
    }
    (Bounced { x: x_new, v: v_new }, impulse)
}

/// The bounce of a particle of inverse mass `inverse_mass` moving `p0 → p1` with velocity `v`
/// over a step `dt` off the earliest of the candidate triangles it crosses, if any. `triangles`
/// index `old` and `new` (the corner positions before and after the drift) and
/// `vertex_inverse_masses` (0 for held vertices); `candidates` calls its argument with every
/// triangle that may be crossed (repeats allowed), in an order fixed by the geometry, so that
/// ties go the same way everywhere.
#[allow(clippy::too_many_arguments)]
pub fn bounce_off_surface(
    p0: &Vec3,
    p1: &Vec3,
    v: &Vec3,
    inverse_mass: f64,
    dt: f64,
    triangles: &[[u32; 3]],
    old: &[Vec3],
    new: &[Vec3],
    vertex_inverse_masses: &[f64],
    candidates: impl FnOnce(&mut dyn FnMut(usize)),
) -> Option<TriangleBounce> {
    let corners = |t: &[u32; 3], x: &[Vec3]| t.map(|k| x[k as usize]);
    let mut first: Option<(f64, [f64; 3], usize)> = None;
    candidates(&mut |t| {
        let tri = &triangles[t];
        if let Some((tc, w)) = crossing(p0, p1, &corners(tri, old), &corners(tri, new)) {
            if first.map_or(true, |(tf, _, _)| tc < tf) {
                first = Some((tc, w, t));
            }
        }
    });
    let (tc, weights, triangle) = first?;
    let tri = &triangles[triangle];
    let corner_inverse_masses = tri.map(|k| vertex_inverse_masses[k as usize]);
    let (bounced, impulse) =
        reflect_off_triangle(p0, v, inverse_mass, tc, &weights, &corners(tri, old), &corners(tri, new), &corner_inverse_masses, dt);
    Some(TriangleBounce { bounced, impulse, triangle, weights })
}

/// One planar wall: where it stands along the channel axis and how fast it slides (its
/// velocity must be tangential).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub position: f64,
    pub velocity: Vec3,
}

/// Why a particle could not be bounced off a pair of walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WallFault {
    /// It was beyond a wall already before the drift, at `old` along the axis.
    AlreadyOutside { old: f64 },
    /// Its bounce would put it beyond a wall again: it moved `travel` along the axis in one
    /// step, across the whole channel.
    CrossedChannel { travel: f64 },
}

/// The wall of the pair `lo < hi` (normal to one axis) that the coordinate `c` along the axis
/// is beyond, if any.
#[inline]
pub fn wall_beyond(lo: &Wall, hi: &Wall, c: f64) -> Option<Wall> {
    if c < lo.position {
        Some(*lo)
    } else if c > hi.position {
        Some(*hi)
    } else {
        None
    }
}

/// The bounce of a particle at `x` after a drift of `dt` with velocity `v` off the walls
/// `lo < hi` normal to `axis`, if it is beyond one (module docs); `Ok(None)` if it is between
/// them.
#[inline]
pub fn wall_bounce(axis: usize, lo: &Wall, hi: &Wall, x: &Vec3, v: &Vec3, dt: f64) -> Result<Option<Bounced>, WallFault> {
    let Some(w) = wall_beyond(lo, hi, x[axis]) else { return Ok(None) };
    let old = x[axis] - v[axis] * dt;
    if wall_beyond(lo, hi, old).is_some() {
        return Err(WallFault::AlreadyOutside { old });
    }
    let remaining = dt - (w.position - old) / v[axis];
    let bounced = x + (w.velocity - v) * (2.0 * remaining);
    if wall_beyond(lo, hi, bounced[axis]).is_some() {
        return Err(WallFault::CrossedChannel { travel: (v[axis] * dt).abs() });
    }
    Ok(Some(Bounced { x: bounced, v: w.velocity * 2.0 - v }))
}
