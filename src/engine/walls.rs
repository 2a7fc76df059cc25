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
//! - frozen wall particles ([`freeze_wall_layers`]): DPD particles of the fluid beyond each
//!   wall, at least `rc` deep, frozen with the wall's velocity and set to exactly the fluid's
//!   density. The fluid near a wall then feels the same conservative push from both sides (so
//!   its density stays flat) and the wall's friction. Frozen particles do not drift in the integrator; the boundary
//!   moves those beyond a moving wall with it.
//! - [`BodyForce`], a [`Contribution`]: a constant force on chosen types, optionally only in
//!   a slab, for pressure-driven flow and the reverse-Poiseuille viscosity measurement.

use super::boxes::SimBox;
use super::simulation::{Boundary, Contribution, ForceContext};
use super::state::{Particle, State};
use super::{EngineError, Settings, Simulation};
use crate::geom::Vec3;
use crate::kernels::dpd::{Dpd, DpdCoeffs};
use rand::{rngs::StdRng, Rng, SeedableRng};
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

/// How the frozen layers beyond the walls are made ([`freeze_wall_layers`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallLayers {
    /// Least depth of each layer, from the wall to the box face; at least `rc`.
    pub thickness: f64,
    /// The largest DPD cutoff: fluid within `rc` of a wall must see a full layer.
    pub rc: f64,
    /// Number density the layers are set to (the fluid's).
    pub density: f64,
    /// Particle type of the wall particles.
    pub kind: u32,
    /// Seed of the particles added to or dropped from a layer.
    pub seed: u64,
    /// Make each layer from an equilibrated tile of fluid instead (for a random filling).
    pub equilibrate: Option<LayerFluid>,
}

/// The fluid whose structure the wall layers take on: DPD repulsion `a` and weight exponent
/// `s` at `kBT` (the structure depends on `a/kBT`, ρ, rc and s only, so the equilibration
/// runs with the friction and timestep of standard DPD water, γ = 4.5 and Δt = 0.01 in units
/// of `rc √(m/kBT)`, for 3 of those time units, in a periodic tile of about 4 rc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerFluid {
    pub repulsion: f64,
    pub s: f64,
    pub kbt: f64,
}

/// Steps of [`LayerFluid`]'s equilibration.
const LAYER_EQUILIBRATION_STEPS: u64 = 300;

/// Turns everything beyond each wall of `channel` into its frozen wall layer: every particle
/// there is frozen, given the wall's velocity and the type `layers.kind`; the particles
/// between the walls are left as they are. Meant for a fluid filling the box, so that the
/// layers carry the fluid's structure: an equilibrated one as it is; with `layers.equilibrate`
/// (a random filling) each layer is replaced by a tile of DPD fluid equilibrated on its own and
/// repeated over the wall (a random, ideal-gas layer lets the fluid press about 45 % denser
/// than the bulk against the wall, within 0.1 rc of it; an equilibrated one about 3 %: test
/// `equilibrated_wall_layers_keep_the_fluid_from_piling_up_at_the_walls`).
///
/// Each layer is then set to exactly the fluid's density, slab by slab (slabs at most rc/10
/// thick, surplus particles dropped and missing ones added at random places, by `layers.seed`).
/// Why: a frozen layer is one quenched sample, and the fluid's density next to the wall
/// follows exp(−ΔU/kBT) of its repulsion. With a = 25, ρ = 3 the wall half-space pushes a
/// particle at contact with about 7.9 kBT, so a layer only 5 % denser than the fluid (one
/// standard deviation of a 200-particle sample) already lowers the contact density by about a
/// third (the long Couette test had 2.71 against 3.0 in the 0.5-wide bin next to such a wall).
///
/// Checks that each layer is at least `thickness ≥ rc` deep. The particles between the walls
/// keep their order; the wall particles are appended with ids after the largest one. Returns
/// the number of wall particles.
pub fn freeze_wall_layers(state: &mut State, sim_box: &SimBox, channel: &Channel, layers: &WallLayers) -> Result<usize, EngineError> {
    let a = channel.axis;
    let WallLayers { thickness, rc, density, kind, seed, equilibrate } = *layers;
    if !(thickness.is_finite() && rc.is_finite() && thickness >= rc) {
        return Err(EngineError::BadParameter(format!(
            "wall layers: thickness {thickness} must be at least the cutoff rc = {rc}"
        )));
    }
    if !(density.is_finite() && density > 0.0) {
        return Err(EngineError::BadParameter(format!("wall layers: density {density} must be positive and finite")));
    }
    if kind as usize >= state.masses.len() {
        return Err(EngineError::BadParameter(format!("wall layers: type {kind} has no mass ({} types)", state.masses.len())));
    }
    let (box_lo, box_hi) = (sim_box.lo()[a], sim_box.hi()[a]);
    let room = [("lower", box_lo, channel.lo.position), ("upper", channel.hi.position, box_hi)];
    for (which, from, to) in room {
        if to - from < thickness {
            return Err(EngineError::BadParameter(format!(
                "wall layers: only {} between the {which} wall and the box face along {}, less than the thickness {thickness}",
                to - from,
                AXES[a]
            )));
        }
    }
    // Each wall's layer as positions: the particles beyond it, or an equilibrated tiling.
    let mut rng = StdRng::seed_from_u64(seed);
    let walls = [channel.lo, channel.hi];
    let mut layer: [Vec<Vec3>; 2] = [Vec::new(), Vec::new()];
    let keep: Vec<bool> = (0..state.len())
        .map(|i| match channel.wall_beyond(state.x[i][a]) {
            Some(w) => {
                layer[usize::from(w == channel.hi)].push(state.x[i]);
                false
            }
            None => true,
        })
        .collect();
    if let Some(fluid) = equilibrate {
        let mass = state.masses[kind as usize];
        for (k, &(_, from, to)) in room.iter().enumerate() {
            layer[k] = equilibrated_layer(sim_box, a, (from, to), density, rc, mass, &fluid, &mut rng)?;
        }
    }
    // Exactly the fluid's density in every slab of the layer.
    let cross_section = sim_box.volume() / sim_box.len()[a];
    for (x, &(_, from, to)) in layer.iter_mut().zip(&room) {
        let slabs = (10.0 * (to - from) / rc).ceil().max(1.0) as usize;
        let h = (to - from) / slabs as f64;
        let target = (density * cross_section * h).round() as usize;
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); slabs];
        for (i, p) in x.iter().enumerate() {
            members[(((p[a] - from) / h) as usize).min(slabs - 1)].push(i);
        }
        let mut dropped = vec![false; x.len()];
        let mut added = Vec::new();
        for (k, slab) in members.iter().enumerate() {
            if slab.len() > target {
                // A uniformly random subset of the surplus, independent of the order.
                for j in rand::seq::index::sample(&mut rng, slab.len(), slab.len() - target).iter() {
                    dropped[slab[j]] = true;
                }
            }
            for _ in slab.len()..target {
                let mut p = sim_box.lo() + Vec3::new(rng.gen(), rng.gen(), rng.gen()).component_mul(&sim_box.len());
                p[a] = from + (k as f64 + rng.gen::<f64>()) * h;
                added.push(p);
            }
        }
        *x = x.iter().zip(&dropped).filter(|(_, &d)| !d).map(|(p, _)| *p).chain(added).collect();
    }
    state.retain(&keep);
    let mut next_id = state.ids.iter().max().map_or(0, |&m| m + 1);
    for (x, wall) in layer.iter().zip(walls) {
        for &p in x {
            state.push(Particle { x: p, v: wall.velocity, kind, id: next_id, molecule: 0, frozen: true });
            next_id = next_id.checked_add(1).ok_or_else(|| EngineError::BadParameter("wall layers: ids overflow u32".into()))?;
        }
    }
    Ok(layer[0].len() + layer[1].len())
}

/// Edge of the periodic tile in which a layer is equilibrated, in cutoffs (the tile is
/// repeated over the wall, so its cost does not grow with the wall's area).
const LAYER_TILE_RC: f64 = 4.0;

/// One wall layer, `extent` along `axis`, at `density`: a tile of the wall's cross-section (as
/// many whole tiles of about [`LAYER_TILE_RC`] rc as fit, so the box's periodicity holds) filled
/// at random, run as a DPD fluid of its own with periodic faces ([`LayerFluid`]), and repeated
/// over the wall.
#[allow(clippy::too_many_arguments)]
fn equilibrated_layer(
    sim_box: &SimBox,
    axis: usize,
    (from, to): (f64, f64),
    density: f64,
    rc: f64,
    mass: f64,
    fluid: &LayerFluid,
    rng: &mut StdRng,
) -> Result<Vec<Vec3>, EngineError> {
    let fail = |m: String| EngineError::BadParameter(format!("wall layers: equilibrating the layer at {} = {from}..{to}: {m}", AXES[axis]));
    if let Some(d) = (0..3).find(|&d| d != axis && !sim_box.periodic()[d]) {
        return Err(fail(format!("the box must be periodic along {}, the wall's other directions", AXES[d])));
    }
    if !(fluid.kbt.is_finite() && fluid.kbt > 0.0) {
        return Err(fail(format!("kBT = {} must be positive and finite", fluid.kbt)));
    }
    let len = sim_box.len();
    let mut tiles = [1usize; 3];
    let mut tile = Vec3::zeros();
    for d in 0..3 {
        if d == axis {
            tile[d] = to - from;
        } else {
            tiles[d] = ((len[d] / (LAYER_TILE_RC * rc)).floor() as usize).max(1);
            tile[d] = len[d] / tiles[d] as f64;
        }
    }
    let mut lo = sim_box.lo();
    lo[axis] = from;
    let tile_box = SimBox::new(lo, lo + tile, [true; 3])?;
    let tau = rc * (mass / fluid.kbt).sqrt();
    let coeffs = DpdCoeffs { a: fluid.repulsion, gamma: 4.5 * mass / tau, rc, s: fluid.s };
    let dpd = Dpd::new(fluid.kbt, 1, &[(0, 0, coeffs)]).map_err(|e| fail(e.to_string()))?;
    let n = (density * tile_box.volume()).round() as usize;
    let mut state = State::new(vec![mass]);
    for id in 0..n as u32 {
        let x = lo + Vec3::new(rng.gen(), rng.gen(), rng.gen()).component_mul(&tile);
        state.push(Particle { x, v: Vec3::zeros(), kind: 0, id, molecule: 0, frozen: false });
    }
    let settings = Settings { dt: 0.01 * tau, seed: rng.gen(), ..Settings::default() };
    let mut sim = Simulation::new(state, tile_box, dpd, settings).map_err(|e| fail(e.to_string()))?;
    sim.proceed(LAYER_EQUILIBRATION_STEPS, 0, |_, _| {}).map_err(|e| fail(e.to_string()))?;
    let relaxed: Vec<Vec3> = sim.state().x.iter().map(|x| tile_box.wrap(x).0).collect();
    let mut out = Vec::with_capacity(relaxed.len() * tiles[0] * tiles[1] * tiles[2]);
    for i in 0..tiles[0] {
        for j in 0..tiles[1] {
            for k in 0..tiles[2] {
                let shift = Vec3::new(i as f64 * tile.x, j as f64 * tile.y, k as f64 * tile.z);
                out.extend(relaxed.iter().map(|x| x + shift));
            }
        }
    }
    Ok(out)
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
