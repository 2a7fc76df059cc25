//! The micropipette of the aspiration scene: a rigid glass tube with a rounded mouth, its hard
//! frictionless contact on the bilayer, and the suction load on the aspirated bilayer
//! (docs/kernels/pipette.md, the paper's "Micropipette Aspiration Simulation Setup").
//!
//! **Geometry.** The pipette has a mouth centre `m`, a unit axis `a` pointing from the mouth
//! into the pipette and an inner radius `Rp`. A point's axial coordinate is `s = (x - m)·a`
//! (`s > 0` inside) and its radial distance `r = |(x - m) - s a|`. The glass wall is the set of
//! points within `rim` of the *skeleton*, the half-infinite cylindrical sheet of radius
//! `Rc = Rp + rim` starting at the mouth plane (`s ≥ 0`). So the wall is `2 rim` thick, its inner
//! surface is the cylinder `r = Rp`, its outer surface `r = Rp + 2 rim`, and its end is a
//! half-torus of tube radius `rim`: the rounded mouth. In the meridian half-plane `(s, r)` the
//! distance to the skeleton is `q = √(min(s, 0)² + (r - Rc)²)`, and `d = q - rim` is the
//! signed distance to the glass surface (negative inside the glass). `q` is C¹ everywhere off
//! the skeleton, so the contact below is conservative with continuous forces.
//!
//! **Contact.** `E = (k/2) Σ_vertices max(0, δ - d)²` with a contact range `δ`; its force
//! `k (δ - d) ∇q` pushes a vertex straight away from the glass (no friction: the force is
//! normal to the surface). `δ < Rp` keeps the axis (where `∇q` is undefined) out of range. A
//! vertex more than halfway from the glass surface to the skeleton (`q ≤ rim/2`) has gone
//! through the wall rather than into it; that is an error (raise `k` or lower the load step),
//! not a force that would push it out of the far side.
//!
//! **Suction.** The pipette holds a pressure `ΔP0` below the outside. It acts on the membrane
//! that spans the opening, whether that is already past the mouth plane or still in front of
//! it: on each bilayer triangle whose centroid lies inside the opening's cylinder (`r_c < Rp`,
//! with the seal band below)
//! and behind the *suction front* `s_f = −(Rp + rim)` (`s_c > s_f`), as the force
//! `ΔP(s_c) A/3` on each vertex, with `A = (b - a) × (c - a) / 2` the outward area vector: it
//! pulls the membrane into the pipette (and presses the aspirated tongue against the wall).
//! Why the front is there: a membrane sealing on the rounded mouth touches it at `s ≥ −rim`,
//! and the part of it spanning the opening (`r < Rp`) lies at most the sagitta over a chord of
//! radius `Rp` in front of the seal, which is at most `Rp` while the membrane's radius of
//! curvature is at least `Rp` (a red cell's rim, about 1 µm, for pipettes below it). Where the
//! seal is not yet closed all round (a cell's rim is curved unequally in its two directions),
//! that part is still loaded; a test on `s_c > 0` alone leaves a cap that has not crossed the
//! mouth plane without any load, however hard the pipette sucks. Anything farther in front is
//! not in the opening (the far side of the cell, several µm away). The profile follows the
//! paper: uniform `ΔP0` on the cap, falling linearly along the aspirated part to zero at its
//! entrance, the pressure drop of the thin fluid gap between tongue and glass. With the
//! aspiration length `L` (the largest `s` of the bilayer), the loaded length `ℓ = L − s_f`
//! and the cap taken as the last `Rp` of it (a hemispherical cap of the tube's radius):
//!
//! ```text
//! ΔP(s, r) = 0                                       r ≥ Rp + h or s ≤ s_f
//!          = w(r) ΔP0 · min(1, (s − s_f) / (ℓ − Rp))  otherwise, ℓ > Rp
//!          = w(r) ΔP0                                 otherwise, ℓ ≤ Rp   (the whole loaded part is cap)
//! w(r) = 1 − t²(3 − 2t),  t = clamp((r − Rp + h) / 2h, 0, 1),  h = rim/5
//! ```
//!
//! The seal band `Rp ± h` is where the membrane meets the rounded mouth: the pressure falls
//! from the bore's value to the outside's across it instead of at a sharp radius, so a
//! triangle whose centroid crosses `r = Rp` takes its load on gradually and the forces are
//! continuous in the positions (with a sharp cut a vertex at the mouth feels ΔP A/3 appear
//! and vanish as it moves by round-off, and no minimiser can settle it). The band is
//! symmetric about `Rp`, so the opening's effective area stays π Rp², and `h` is half the
//! scenes' contact range, so a tongue held by the contact feels the full suction.
//!
//! The linear part starts where the load starts, so the profile is continuous in `L` (as `ℓ`
//! grows through `Rp` every loaded point still sees `ΔP0`); at the mouth plane of a long
//! tongue it is `ΔP0 (Rp + rim)/(L + rim)`.
//!
//! This load is a prescribed force, **not the gradient of an energy**: it depends on `L`, a
//! maximum over the vertices, and on which triangles have their centroid inside. It reports
//! no energy; a minimiser must stop on forces only (the engine's FIRE with `etol = 0`, LAMMPS
//! `min_style fire` with `etol = 0`). Its total along the axis is `ΔP0` times the projected
//! area of the cap (the cylindrical part's area vectors are radial), at most `ΔP0 π Rp²`.
//!
//! Virial: both are external forces, so their virial is `Σ (x - m)_a f_b` about the mouth
//! centre (like LAMMPS's walls, which measure positions from the wall).

use super::{gather, scatter, KernelError, Tally};
use crate::geom::Vec3;

const TERM: &str = "pipette";

/// The seal band's half-width over the mouth's rounding radius: rim/5, half the scenes' contact
/// range (0.4 rim), so the tongue, held at least the contact range inside the bore, always
/// feels the full suction, and the opening's effective area stays π Rp² (the band is
/// symmetric about Rp).
const SEAL_HALF_WIDTH_PER_RIM: f64 = 0.2;

/// The rigid pipette (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pipette {
    mouth: Vec3,
    axis: Vec3,
    radius: f64,
    rim: f64,
}

/// Where a point is relative to the pipette.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Axial coordinate `s` (positive inside the pipette).
    pub axial: f64,
    /// Signed distance to the glass surface (negative inside the glass).
    pub distance: f64,
}

impl Pipette {
    /// A pipette with mouth centre `mouth`, axis direction `axis` (any length; normalised)
    /// pointing into the pipette, inner radius `radius` and mouth rounding (half the wall
    /// thickness) `rim`.
    pub fn new(mouth: Vec3, axis: Vec3, radius: f64, rim: f64) -> Result<Pipette, KernelError> {
        let bad = |problem: String| Err(KernelError::BadParameter { term: TERM, problem });
        if !mouth.iter().all(|c| c.is_finite()) {
            return bad(format!("mouth centre {mouth:?} is not finite"));
        }
        let norm = axis.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return bad(format!("axis {axis:?} must be a finite, non-zero direction"));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return bad(format!("inner radius Rp = {radius} must be positive and finite"));
        }
        if !(rim.is_finite() && rim > 0.0) {
            return bad(format!("rim radius = {rim} must be positive and finite"));
        }
        Ok(Pipette { mouth, axis: axis / norm, radius, rim })
    }

    pub fn mouth(&self) -> Vec3 {
        self.mouth
    }

    /// The unit axis, pointing into the pipette.
    pub fn axis(&self) -> Vec3 {
        self.axis
    }

    pub fn radius(&self) -> f64 {
        self.radius
    }

    pub fn rim(&self) -> f64 {
        self.rim
    }

    /// Axial coordinate `s = (x - m)·a`.
    #[inline]
    pub fn axial(&self, x: &Vec3) -> f64 {
        (x - self.mouth).dot(&self.axis)
    }

    /// The axial coordinate `s_f = −(Rp + rim)` where the suction starts (see the module docs).
    #[inline]
    pub fn suction_front(&self) -> f64 {
        -(self.radius + self.rim)
    }

    /// Half-width of the seal band `h = rim / 5` over which the suction falls from its bore
    /// value to zero, centred on `r = Rp` (see the module docs).
    #[inline]
    pub fn seal_half_width(&self) -> f64 {
        SEAL_HALF_WIDTH_PER_RIM * self.rim
    }

    /// The suction's radial weight: 1 for `r ≤ Rp − h`, 0 for `r ≥ Rp + h`, a smoothstep
    /// between, so that a triangle whose centroid crosses the bore radius takes its load on
    /// gradually and the minimiser meets continuous forces.
    #[inline]
    pub fn seal_weight(&self, r: f64) -> f64 {
        let h = self.seal_half_width();
        let t = ((r - (self.radius - h)) / (2.0 * h)).clamp(0.0, 1.0);
        1.0 - t * t * (3.0 - 2.0 * t)
    }

    /// Radial distance `r = |(x - m) - s a|` from the axis.
    #[inline]
    pub fn radial(&self, x: &Vec3) -> f64 {
        let d = x - self.mouth;
        (d - self.axis * d.dot(&self.axis)).norm()
    }

    /// The axial coordinate and signed distance to the glass of `x` (`None` on the axis,
    /// where the radial direction is undefined; the distance there is `Rp`).
    pub fn place(&self, x: &Vec3) -> Option<Placement> {
        self.skeleton_offset(x).map(|(axial, g)| Placement { axial, distance: g.norm() - self.rim })
    }

    /// `s` and the vector from the closest skeleton point to `x`; `None` on the axis.
    #[inline]
    fn skeleton_offset(&self, x: &Vec3) -> Option<(f64, Vec3)> {
        let d = x - self.mouth;
        let s = d.dot(&self.axis);
        let radial = d - self.axis * s;
        let r = radial.norm();
        if !(r > 0.0) {
            return None;
        }
        let skeleton_radius = self.radius + self.rim;
        Some((s, self.axis * s.min(0.0) + radial * ((r - skeleton_radius) / r)))
    }
}

/// The penalty contact `(k/2) max(0, δ - d)²` (model units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Stiffness k (energy / distance²).
    pub k: f64,
    /// Contact range δ (distance), `0 < δ < Rp`.
    pub range: f64,
}

impl Contact {
    /// Checks `k ≥ 0` and `0 < δ < Rp` for `pipette` (so that the axis, where the direction
    /// away from the glass is undefined, is out of range).
    pub fn new(k: f64, range: f64, pipette: &Pipette) -> Result<Contact, KernelError> {
        let bad = |problem: String| Err(KernelError::BadParameter { term: TERM, problem });
        if !(k.is_finite() && k >= 0.0) {
            return bad(format!("contact stiffness k = {k} must be finite and >= 0"));
        }
        if !(range.is_finite() && range > 0.0 && range < pipette.radius) {
            return bad(format!("contact range delta = {range} must be positive and below the inner radius {}", pipette.radius));
        }
        Ok(Contact { k, range })
    }
}

/// Why the contact of one vertex has no value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactFault {
    NonFinite,
    /// The vertex is deeper than halfway into the wall (`q ≤ rim/2`): it went through.
    ThroughWall { axial: f64, distance: f64 },
}

/// Energy of one vertex at `x` and the force on it.
#[inline]
pub fn contact(pipette: &Pipette, c: &Contact, x: &Vec3) -> Result<(f64, Vec3), ContactFault> {
    if !x.iter().all(|v| v.is_finite()) {
        return Err(ContactFault::NonFinite);
    }
    // On the axis the glass is Rp > δ away: out of range.
    let Some((s, g)) = pipette.skeleton_offset(x) else { return Ok((0.0, Vec3::zeros())) };
    let q = g.norm();
    let overlap = c.range + pipette.rim - q;
    if overlap <= 0.0 {
        return Ok((0.0, Vec3::zeros()));
    }
    if q <= 0.5 * pipette.rim {
        return Err(ContactFault::ThroughWall { axial: s, distance: q - pipette.rim });
    }
    Ok((0.5 * c.k * overlap * overlap, g * (c.k * overlap / q)))
}

/// The kernel error of a contact fault; it names the vertex by its index, which the engine
/// turns into the atom id ([`KernelError::with_particle_offset`]) as for the other terms.
fn contact_error(vertex: u32, fault: ContactFault) -> KernelError {
    let vertex = vertex as usize;
    match fault {
        ContactFault::NonFinite => KernelError::NonFiniteVertex { term: TERM, vertex },
        ContactFault::ThroughWall { axial, distance } => KernelError::ThroughWall { term: TERM, vertex, depth: -distance, axial },
    }
}

/// Adds `(x - m)_a f_b` to the virial and `e` to the energy.
#[inline]
fn tally_external(tally: &mut Tally, e: f64, r: &Vec3, f: &Vec3) {
    tally.energy += e;
    for (w, v) in tally.virial.iter_mut().zip([r.x * f.x, r.y * f.y, r.z * f.z, r.x * f.y, r.x * f.z, r.y * f.z]) {
        *w += v;
    }
}

/// Adds the contact forces on `vertices` (each listed once). The virial is about the mouth.
pub fn accumulate_contact(pipette: &Pipette, c: &Contact, vertices: &[u32], x: &[Vec3], f: &mut [Vec3]) -> Result<Tally, KernelError> {
    let mut tally = Tally::default();
    for &v in vertices {
        let xv = x[v as usize];
        let (e, fv) = contact(pipette, c, &xv).map_err(|fault| contact_error(v, fault))?;
        if e > 0.0 {
            f[v as usize] += fv;
            tally_external(&mut tally, e, &(xv - pipette.mouth), &fv);
        }
    }
    Ok(tally)
}

/// The suction pressure difference `ΔP(s, r)` at axial position `s` and radial distance `r`
/// for aspiration length `L` (see the module docs): zero outside the seal band (`r ≥ Rp + h`) and in
/// front of the rounded mouth (`s ≤ −rim`).
#[inline]
pub fn suction_pressure(pipette: &Pipette, dp0: f64, length: f64, s: f64, r: f64) -> f64 {
    let front = pipette.suction_front();
    let seal = pipette.seal_weight(r);
    if !(seal > 0.0 && s > front) {
        return 0.0;
    }
    let tube = length - front - pipette.radius;
    if tube > 0.0 {
        seal * dp0 * ((s - front) / tube).min(1.0)
    } else {
        seal * dp0
    }
}

/// The aspiration length `L`: the largest axial coordinate of the triangles' vertices
/// (`-∞` for no triangles; negative when nothing is inside).
pub fn aspiration_length(pipette: &Pipette, triangles: &[[u32; 3]], x: &[Vec3]) -> f64 {
    triangles.iter().flatten().fold(f64::NEG_INFINITY, |l, &v| l.max(pipette.axial(&x[v as usize])))
}

/// The suction forces on the vertices of one outward triangle `x` for aspiration length
/// `length` (all zero when its centroid is outside the loaded region).
#[inline]
pub fn suction(pipette: &Pipette, dp0: f64, length: f64, x: &[Vec3; 3]) -> [Vec3; 3] {
    let centroid = (x[0] + x[1] + x[2]) / 3.0;
    let p = suction_pressure(pipette, dp0, length, pipette.axial(&centroid), pipette.radial(&centroid));
    if p == 0.0 {
        return [Vec3::zeros(); 3];
    }
    let third = (x[1] - x[0]).cross(&(x[2] - x[0])) * (p / 6.0);
    [third; 3]
}

/// Adds the suction forces on the outward `triangles` for the aspiration length `length`
/// (from [`aspiration_length`], reduced over ranks where the triangles are split). No
/// energy; the virial is about the mouth.
pub fn accumulate_suction(
    pipette: &Pipette,
    dp0: f64,
    length: f64,
    triangles: &[[u32; 3]],
    x: &[Vec3],
    f: &mut [Vec3],
) -> Result<Tally, KernelError> {
    if !dp0.is_finite() {
        return Err(KernelError::BadParameter { term: TERM, problem: format!("suction pressure ΔP0 = {dp0} is not finite") });
    }
    let mut tally = Tally::default();
    for (t, tri) in triangles.iter().enumerate() {
        let xt = gather(x, tri);
        if !xt.iter().all(|p| p.iter().all(|c| c.is_finite())) {
            return Err(KernelError::NonFinite { term: TERM, element: t });
        }
        let ft = suction(pipette, dp0, length, &xt);
        if ft[0] == Vec3::zeros() {
            continue;
        }
        for k in 0..3 {
            tally_external(&mut tally, 0.0, &(xt[k] - pipette.mouth), &ft[k]);
        }
        scatter(f, tri, &ft);
    }
    Ok(tally)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pipette() -> Pipette {
        Pipette::new(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.0, 2.0), 1.5, 0.4).unwrap()
    }

    /// The signed distance on the three parts of the glass: inner wall, outer wall, mouth.
    #[test]
    fn distance_to_the_glass() {
        let p = pipette();
        let at = |s: f64, r: f64| p.place(&(Vec3::new(1.0 + r, 2.0, 3.0 + s))).unwrap();
        assert!((at(2.0, 1.2).distance - 0.3).abs() < 1e-14, "inside, 0.3 from the inner wall");
        assert!((at(2.0, 2.5).distance - 0.2).abs() < 1e-14, "outside, 0.2 from the outer wall at 2.3");
        assert!((at(-0.5, 1.9).distance - 0.1).abs() < 1e-14, "0.5 in front of the mouth's torus");
        assert!((at(1.0, 1.6).distance + 0.1).abs() < 1e-14, "0.1 deep in the glass");
        assert_eq!(at(-0.5, 1.9).axial, -0.5);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let z = Vec3::zeros();
        assert!(Pipette::new(z, z, 1.0, 0.1).is_err());
        assert!(Pipette::new(z, Vec3::x(), 0.0, 0.1).is_err());
        assert!(Pipette::new(z, Vec3::x(), 1.0, -0.1).is_err());
        let p = pipette();
        assert!(Contact::new(1.0, 1.5, &p).is_err(), "range up to the axis");
        assert!(Contact::new(-1.0, 0.1, &p).is_err());
        assert!(Contact::new(1.0, 0.1, &p).is_ok());
    }
}
