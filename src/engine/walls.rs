//! Planar walls and body forces: the pieces of channel flows (Couette, Poiseuille) and of the
//! viscosity measurement.
//!
//! A [`Channel`] is two planar walls normal to one non-periodic axis of the box, each with its
//! own tangential velocity. Three things make a wall:
//!
//! - [`WallBounceBack`], a [`Boundary`]: a mobile particle that crosses a wall during the drift
//!   is bounced back: its velocity relative to the wall is reversed (`v ← 2U − v`) and it
//!   travels the rest of the step from the crossing point with that velocity, which puts it
//!   back inside. Reversing the tangential part too (not only the normal part, as a specular
//!   wall would) is what gives no slip. The rule is [`crate::kernels::bounce::wall_bounce`],
//!   shared with `fix rbc/wall` ([`crate::lammps::fix_wall`]).
//! - frozen wall particles ([`freeze_wall_layers`]): DPD particles of an equilibrated fluid
//!   beyond each wall, at least `rc` deep, frozen with the wall's velocity. The fluid near a
//!   wall then feels the same conservative push from both sides (so its density stays flat)
//!   and the wall's friction. Frozen particles do not drift in the integrator; the boundary
//!   moves those beyond a moving wall with it.
//! - [`BodyForce`], a [`Contribution`]: a constant force on chosen types, optionally only in
//!   a slab, for pressure-driven flow and the reverse-Poiseuille viscosity measurement.

use super::boxes::SimBox;
use super::simulation::{Boundary, Contribution, ForceContext};
use super::state::State;
use super::EngineError;
use crate::geom::Vec3;
pub use crate::kernels::bounce::Wall;
use crate::kernels::bounce::{wall_beyond, wall_bounce, Bounced, WallFault};
use crate::kernels::Tally;

const AXES: [char; 3] = ['x', 'y', 'z'];

/// Two walls normal to `axis`, the fluid between `lo.position` and `hi.position`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    axis: usize,
    lo: Wall,
    hi: Wall,
}

impl Channel {
    /// Checks that `axis` is a non-periodic dimension of `sim_box`, that both walls lie inside
    /// the box in the order lo < hi and that their velocities are finite and tangential.
    pub fn new(sim_box: &SimBox, axis: usize, lo: Wall, hi: Wall) -> Result<Channel, EngineError> {
        let bad = |m: String| Err(EngineError::BadParameter(format!("channel walls: {m}")));
        if axis > 2 {
            return bad(format!("axis {axis} does not exist (0, 1, 2 are x, y, z)"));
        }
        let name = AXES[axis];
        if sim_box.periodic()[axis] {
            return bad(format!("the box is periodic along {name}; walls need a non-periodic axis"));
        }
        let (box_lo, box_hi) = (sim_box.lo()[axis], sim_box.hi()[axis]);
        for (which, w) in [("lower", lo), ("upper", hi)] {
            if !(w.position.is_finite() && w.position >= box_lo && w.position <= box_hi) {
                return bad(format!("{which} wall at {name} = {} is outside the box [{box_lo}, {box_hi}]", w.position));
            }
            if !w.velocity.iter().all(|c| c.is_finite()) {
                return bad(format!("{which} wall velocity {:?} is not finite", w.velocity));
            }
            if w.velocity[axis] != 0.0 {
                return bad(format!(
                    "{which} wall velocity {:?} has a normal component {}; walls may only slide",
                    w.velocity, w.velocity[axis]
                ));
            }
        }
        if lo.position >= hi.position {
            return bad(format!("lower wall at {name} = {} is not below the upper one at {}", lo.position, hi.position));
        }
        Ok(Channel { axis, lo, hi })
    }

    pub fn axis(&self) -> usize {
        self.axis
    }

    pub fn lo(&self) -> Wall {
        self.lo
    }

    pub fn hi(&self) -> Wall {
        self.hi
    }

    /// Distance between the walls.
    pub fn width(&self) -> f64 {
        self.hi.position - self.lo.position
    }

    /// The wall a coordinate along the axis is beyond, if any.
    fn wall_beyond(&self, c: f64) -> Option<Wall> {
        wall_beyond(&self.lo, &self.hi, c)
    }

    /// The bounce-back ([`crate::kernels::bounce::wall_bounce`]) of a mobile particle at `x`
    /// that drifted with `v` over `dt`, if it is beyond a wall: the rule of [`WallBounceBack`]
    /// and of `fix rbc/wall`.
    pub fn bounce(&self, x: &Vec3, v: &Vec3, dt: f64) -> Result<Option<Bounced>, WallFault> {
        wall_bounce(self.axis, &self.lo, &self.hi, x, v, dt)
    }
}

/// Freezes every particle beyond a wall of `channel` (the wall layers) and gives it that wall's
/// velocity; the particles between the walls are left as they are. Meant for an equilibrated
/// fluid filling the box, so that the layers have the fluid's density and structure. Checks
/// that each layer, from the wall to the box face, is at least `thickness ≥ rc` deep, so that
/// no fluid particle within `rc` of a wall misses wall particles. Returns the number frozen.
pub fn freeze_wall_layers(state: &mut State, sim_box: &SimBox, channel: &Channel, thickness: f64, rc: f64) -> Result<usize, EngineError> {
    let a = channel.axis;
    if !(thickness.is_finite() && rc.is_finite() && thickness >= rc) {
        return Err(EngineError::BadParameter(format!(
            "wall layers: thickness {thickness} must be at least the cutoff rc = {rc}"
        )));
    }
    let room = [("lower", channel.lo.position - sim_box.lo()[a]), ("upper", sim_box.hi()[a] - channel.hi.position)];
    for (which, depth) in room {
        if depth < thickness {
            return Err(EngineError::BadParameter(format!(
                "wall layers: only {depth} between the {which} wall and the box face along {}, less than the thickness {thickness}",
                AXES[a]
            )));
        }
    }
    let mut frozen = 0;
    for i in 0..state.len() {
        if let Some(w) = channel.wall_beyond(state.x[i][a]) {
            state.frozen[i] = true;
            state.v[i] = w.velocity;
            frozen += 1;
        }
    }
    Ok(frozen)
}

/// Bounce-back off the two walls of a [`Channel`] for every mobile particle, and the motion of
/// the frozen particles beyond a wall with that wall.
#[derive(Debug, Clone)]
pub struct WallBounceBack {
    channel: Channel,
    bounces: u64,
}

impl WallBounceBack {
    pub fn new(channel: Channel) -> WallBounceBack {
        WallBounceBack { channel, bounces: 0 }
    }

    /// Number of bounces so far.
    pub fn bounces(&self) -> u64 {
        self.bounces
    }
}

impl Boundary for WallBounceBack {
    fn name(&self) -> &str {
        "wall bounce-back"
    }

    /// Nothing to remember: the drift is `x += v Δt` with the `v` it leaves, so the position
    /// before it is `x − v Δt`.
    fn before_drift(&mut self, _: &State, _: &SimBox, _: u64, _: f64) -> Result<(), EngineError> {
        Ok(())
    }

    /// A mobile particle beyond a wall is bounced back ([`Channel::bounce`]); a frozen one
    /// beyond a wall moves with that wall.
    fn after_drift(&mut self, state: &mut State, _: &SimBox, step: u64, dt: f64) -> Result<(), EngineError> {
        let ch = self.channel;
        let a = ch.axis;
        for i in 0..state.len() {
            let Some(w) = ch.wall_beyond(state.x[i][a]) else { continue };
            if state.frozen[i] {
                state.x[i] += w.velocity * dt;
                continue;
            }
            let b = self.channel.bounce(&state.x[i], &state.v[i], dt).map_err(|fault| {
                EngineError::BadState(match fault {
                    WallFault::AlreadyOutside { old } => format!(
                        "wall bounce-back at step {step}: mobile particle id {} was already outside the channel \
                         ({} = {old}, walls at {} and {}) before the drift",
                        state.ids[i], AXES[a], ch.lo.position, ch.hi.position
                    ),
                    WallFault::CrossedChannel { travel } => format!(
                        "wall bounce-back at step {step}: particle id {} moved {travel} in one step, across the whole channel",
                        state.ids[i]
                    ),
                })
            })?;
            let Some(b) = b else { continue };
            state.x[i] = b.x;
            state.v[i] = b.v;
            self.bounces += 1;
        }
        Ok(())
    }
}

/// A slab `lo ≤ x[axis] < hi` (positions as the engine holds them, wrapped into the box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    pub axis: usize,
    pub lo: f64,
    pub hi: f64,
}

/// A constant force on every mobile particle of the chosen types, everywhere or only inside a
/// slab (LAMMPS `fix addforce`, with a region for the slab). It has no energy and, like
/// `fix addforce` by default, adds nothing to the virial.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyForce {
    force: Vec3,
    types: Vec<u32>,
    slab: Option<Slab>,
}

impl BodyForce {
    /// Checks that the force is finite, some type is chosen and the slab is a non-empty,
    /// finite range along an existing axis.
    pub fn new(force: Vec3, types: Vec<u32>, slab: Option<Slab>) -> Result<BodyForce, EngineError> {
        let bad = |m: String| Err(EngineError::BadParameter(format!("body force: {m}")));
        if !force.iter().all(|c| c.is_finite()) {
            return bad(format!("force {force:?} is not finite"));
        }
        if types.is_empty() {
            return bad("no particle type chosen".into());
        }
        if let Some(s) = slab {
            if s.axis > 2 {
                return bad(format!("slab axis {} does not exist (0, 1, 2 are x, y, z)", s.axis));
            }
            if !(s.lo.is_finite() && s.hi.is_finite() && s.lo < s.hi) {
                return bad(format!("slab [{}, {}) along {} is empty or not finite", s.lo, s.hi, AXES[s.axis]));
            }
        }
        Ok(BodyForce { force, types, slab })
    }

    /// The two forces of the reverse-Poiseuille protocol along `flow`: `+g` on the lower half
    /// of the box along `across`, `−g` on the upper half (both halves of a periodic box).
    pub fn reverse_poiseuille(sim_box: &SimBox, flow: usize, across: usize, g: f64, types: Vec<u32>) -> Result<[BodyForce; 2], EngineError> {
        if flow > 2 || across > 2 || flow == across {
            return Err(EngineError::BadParameter(format!(
                "reverse Poiseuille: the flow axis {flow} and the gradient axis {across} must be two different axes"
            )));
        }
        let (lo, hi) = (sim_box.lo()[across], sim_box.hi()[across]);
        let mid = 0.5 * (lo + hi);
        let mut push = Vec3::zeros();
        push[flow] = g;
        Ok([
            BodyForce::new(push, types.clone(), Some(Slab { axis: across, lo, hi: mid }))?,
            BodyForce::new(-push, types, Some(Slab { axis: across, lo: mid, hi }))?,
        ])
    }
}

impl Contribution for BodyForce {
    fn name(&self) -> &str {
        "body force"
    }

    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        let s = ctx.state;
        for i in 0..s.len() {
            // Between rebuilds positions may have drifted just past a periodic face.
            let inside = match self.slab {
                None => true,
                Some(sl) => (sl.lo..sl.hi).contains(&ctx.sim_box.wrap(&s.x[i]).0[sl.axis]),
            };
            if inside && !s.frozen[i] && self.types.contains(&s.types[i]) {
                f[i] += self.force;
            }
        }
        Ok(Tally::default())
    }
}
