//! Bounce-back of fluid particles on moving membranes: no fluid particle crosses a bilayer.
//!
//! Over a drift each fluid particle moves on a segment and each membrane triangle's vertices
//! move linearly from their old to their new positions; a particle whose segment crosses a
//! moving triangle is bounced back off the earliest triangle it hits, with its velocity relative
//! to the triangle reversed, and the triangle's corners take the reaction (the rule, its
//! conservation properties and the crossing test are [`crate::kernels::bounce`]'s). Here the
//! candidates come from a grid of the triangles' swept bounding boxes ([`SweptSurface`]).
//! `fix rbc/bounce` ([`crate::lammps::fix_bounce`]) has its own loop over each rank's instances
//! of the triangles, surface by surface in the same order; both resolve each particle with
//! [`crate::kernels::bounce::bounce_off_surface`].
//!
//! Reactions are velocity changes of the membrane vertices in the same post-drift call,
//! `Δv_k = −Σ w_k J / m_k` summed over the step's bounces: every bounce of a step is computed
//! from the membrane's motion over the drift (the swept triangles), its reaction added to a
//! per-vertex impulse, and the sum applied after all bounces. So the result does not depend on
//! the order the particles are visited in (up to the round-off of that sum), which LAMMPS needs
//! (ranks bounce their atoms independently, one `MPI_Allreduce` of the impulses per step), and
//! the velocity-Verlet step stays as it is: the changed half-step velocities go into the force
//! evaluation and the second half kick like any other. Frozen membrane particles are held:
//! inverse mass 0, no reaction, and a particle bouncing off held vertices only gets the plain
//! bounce-back `v' = 2u − v` (the momentum it gains is the holder's).
//!
//! Every `check_every` steps all fluid particles are checked with the winding number: an
//! inner particle outside every cell, or an outer one inside a cell, is a *leak*. Leaks are
//! counted in the [`BounceReport`] or stop the run ([`LeakPolicy`]); never silently.

use super::boxes::SimBox;
use super::fill::{CellSurface, Frame, TriangleGrid};
use super::simulation::Boundary;
use super::state::State;
use super::EngineError;
use crate::geom::Vec3;
pub use crate::kernels::bounce::crossing;
use crate::kernels::bounce::{bounce_off_surface, TriangleBounce};
use crate::model::cell::Membrane;
use std::sync::{Arc, Mutex};

/// What happens when a check finds fluid on the wrong side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeakPolicy {
    /// Count it in the report (thermo prints it) and go on.
    Count,
    /// Stop the run with an error naming the step and particles.
    Error,
}

/// Counters for thermo output.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BounceReport {
    /// Bounces since the start.
    pub reflections: u64,
    /// Fluid particles on the wrong side at the latest check.
    pub leaked: u64,
    /// Step of the latest check.
    pub checked_at: u64,
    pub checks: u64,
}

/// Reflects fluid particles of types `inner_type` and `outer_type` off the cells' bilayers
/// (see the module docs).
pub struct MembraneBounceBack {
    surfaces: Vec<CellSurface>,
    id_offset: u32,
    nmembrane: usize,
    inner_type: u32,
    outer_type: u32,
    check_every: u64,
    policy: LeakPolicy,
    index: Vec<u32>,
    old_x: Vec<Vec3>,
    old_membrane: Vec<Vec3>,
    new_membrane: Vec<Vec3>,
    /// Inverse masses of the membrane particles, 0 for frozen ones.
    membrane_inverse_masses: Vec<f64>,
    /// Reaction impulses on the membrane particles of the current step.
    reactions: Vec<Vec3>,
    report: Arc<Mutex<BounceReport>>,
}

/// One cell's surface swept over a drift: its triangles at their positions before (`old`) and
/// after (`new`) it, binned by their swept boxes for the candidate search.
pub struct SweptSurface<'a> {
    surface: &'a CellSurface,
    old: &'a [Vec3],
    new: &'a [Vec3],
    grid: TriangleGrid,
    frame: Frame,
    /// The largest swept box edge: no segment farther than this outside the surface's
    /// bounds can cross it.
    margin: f64,
}

impl<'a> SweptSurface<'a> {
    /// `old` and `new` are unwrapped positions indexed as the surface's triangles.
    pub fn new(surface: &'a CellSurface, old: &'a [Vec3], new: &'a [Vec3]) -> SweptSurface<'a> {
        let corners = |t: &[u32; 3], x: &[Vec3]| t.map(|v| x[v as usize]);
        let boxes: Vec<(Vec3, Vec3)> = surface
            .triangles
            .iter()
            .map(|t| {
                let (a, b) = (corners(t, old), corners(t, new));
                let lo = a.iter().chain(&b).fold(Vec3::repeat(f64::INFINITY), |m, p| m.inf(p));
                let hi = a.iter().chain(&b).fold(Vec3::repeat(f64::NEG_INFINITY), |m, p| m.sup(p));
                (lo, hi)
            })
            .collect();
        let grid = TriangleGrid::new(&boxes, 1.0);
        let frame = surface.frame(new);
        let margin = boxes.iter().map(|(a, b)| (b - a).max()).fold(0.0, f64::max);
        SweptSurface { surface, old, new, grid, frame, margin }
    }

    /// The bounce (kernels::bounce) of a particle of inverse mass `inverse_mass` now at `x` that
    /// was at `x_old` before the drift and drifted with `v`, positions as the caller stores them
    /// (any periodic image: the segment is moved to the surface's image and the result back),
    /// off the vertices of inverse masses `vertex_inverse_masses` (indexed as `old`, `new`).
    #[allow(clippy::too_many_arguments)]
    pub fn bounce(
        &self,
        sim_box: &SimBox,
        x_old: &Vec3,
        x: &Vec3,
        v: &Vec3,
        inverse_mass: f64,
        vertex_inverse_masses: &[f64],
        dt: f64,
    ) -> Option<TriangleBounce> {
        let (lo, hi, margin) = (self.frame.lo, self.frame.hi, self.margin);
        let p1 = self.frame.image_of(sim_box, x);
        let shift = p1 - x;
        let p0 = x_old + shift;
        let (seg_lo, seg_hi) = (p0.inf(&p1), p0.sup(&p1));
        if (0..3).any(|d| seg_hi[d] < lo[d] - margin || seg_lo[d] > hi[d] + margin) {
            return None;
        }
        let candidates = |visit: &mut dyn FnMut(usize)| self.grid.for_triangles(&seg_lo, &seg_hi, visit);
        let mut b = bounce_off_surface(&p0, &p1, v, inverse_mass, dt, &self.surface.triangles, self.old, self.new, vertex_inverse_masses, candidates)?;
        b.bounced.x -= shift;
        Some(b)
    }
}

/// Bounces every particle `i < x.len()` for which `fluid_inverse_mass(i)` gives an inverse
/// mass off every surface, surface by surface (so a particle bounced off one is tested against
/// the next from where it was bounced to); `x_old` are the positions before the drift,
/// `old`/`new` the surfaces' vertex positions, `vertex_inverse_masses` their inverse masses (0:
/// held). Adds the reaction impulses `−w_k J` into `reactions` (one per vertex) without
/// applying them, so that every bounce sees the vertices' motion over the drift. Returns the
/// number of bounces. The engine's loop (`fix rbc/bounce` runs the same rule per rank, see the
/// module's head).
#[allow(clippy::too_many_arguments)]
pub fn bounce_particles(
    surfaces: &[CellSurface],
    old: &[Vec3],
    new: &[Vec3],
    vertex_inverse_masses: &[f64],
    sim_box: &SimBox,
    x_old: &[Vec3],
    x: &mut [Vec3],
    v: &mut [Vec3],
    fluid_inverse_mass: impl Fn(usize) -> Option<f64>,
    dt: f64,
    reactions: &mut [Vec3],
) -> u64 {
    let mut reflections = 0;
    for s in surfaces {
        let swept = SweptSurface::new(s, old, new);
        for i in 0..x.len() {
            let Some(inverse_mass) = fluid_inverse_mass(i) else { continue };
            if let Some(b) = swept.bounce(sim_box, &x_old[i], &x[i], &v[i], inverse_mass, vertex_inverse_masses, dt) {
                x[i] = b.bounced.x;
                v[i] = b.bounced.v;
                for (&k, r) in s.triangles[b.triangle].iter().zip(b.reactions()) {
                    reactions[k as usize] += r;
                }
                reflections += 1;
            }
        }
    }
    reflections
}

/// Which of the `points` `(index, position, inner)` are on the wrong side of the surfaces at
/// the vertex positions `x`: inner ones enclosed by no surface, outer ones enclosed by one
/// (winding number, [`CellSurface::contains`]). Returns their indices.
pub fn wrong_side(surfaces: &[CellSurface], x: &[Vec3], sim_box: &SimBox, points: impl Iterator<Item = (usize, Vec3, bool)>) -> Vec<usize> {
    let frames: Vec<_> = surfaces.iter().map(|s| s.frame(x)).collect();
    points
        .filter(|(_, p, inner)| {
            let inside = surfaces.iter().zip(&frames).any(|(s, fr)| s.contains(x, fr, &fr.image_of(sim_box, p)));
            inside != *inner
        })
        .map(|(i, _, _)| i)
        .collect()
}

impl MembraneBounceBack {
    /// Bounce-back on every cell of `membrane` (particle `k` has engine id `id_offset + k`),
    /// with a leak check every `check_every` steps (0: never, allowed only with
    /// [`LeakPolicy::Count`], whose report then stays at zero checks).
    pub fn new(
        membrane: &Membrane,
        id_offset: u32,
        inner_type: u32,
        outer_type: u32,
        check_every: u64,
        policy: LeakPolicy,
    ) -> Result<MembraneBounceBack, EngineError> {
        if check_every == 0 && policy == LeakPolicy::Error {
            return Err(EngineError::BadParameter("leak policy Error needs a check interval > 0".into()));
        }
        Ok(MembraneBounceBack {
            surfaces: CellSurface::of_membrane(membrane),
            id_offset,
            nmembrane: membrane.positions.len(),
            inner_type,
            outer_type,
            check_every,
            policy,
            index: Vec::new(),
            old_x: Vec::new(),
            old_membrane: vec![Vec3::zeros(); membrane.positions.len()],
            new_membrane: vec![Vec3::zeros(); membrane.positions.len()],
            membrane_inverse_masses: vec![0.0; membrane.positions.len()],
            reactions: vec![Vec3::zeros(); membrane.positions.len()],
            report: Arc::new(Mutex::new(BounceReport::default())),
        })
    }

    pub fn report(&self) -> Arc<Mutex<BounceReport>> {
        Arc::clone(&self.report)
    }

    fn is_fluid(&self, state: &State, i: usize) -> bool {
        let t = state.types[i];
        (t == self.inner_type || t == self.outer_type) && !state.frozen[i]
    }

    fn inverse_mass(state: &State, i: usize) -> f64 {
        if state.frozen[i] {
            0.0
        } else {
            1.0 / state.masses[state.types[i] as usize]
        }
    }

    fn gather_membrane(&self, state: &State, sim_box: &SimBox, out: &mut [Vec3]) -> Result<(), EngineError> {
        for (k, &i) in self.index.iter().enumerate() {
            if i == u32::MAX {
                return Err(EngineError::BadState(format!("membrane particle id {} is not in the state", k as u32 + self.id_offset)));
            }
            out[k] = state.unwrapped(sim_box, i as usize);
        }
        Ok(())
    }

    /// Fluid particles on the wrong side now, as ids.
    fn leaks(&self, state: &State, sim_box: &SimBox) -> Vec<u32> {
        let points = (0..state.len()).filter(|&i| self.is_fluid(state, i)).map(|i| (i, state.x[i], state.types[i] == self.inner_type));
        wrong_side(&self.surfaces, &self.new_membrane, sim_box, points).into_iter().map(|i| state.ids[i]).collect()
    }
}

impl Boundary for MembraneBounceBack {
    fn name(&self) -> &str {
        "membrane bounce-back"
    }

    fn reordered(&mut self, state: &State) {
        let map = state.index_of_ids();
        self.index = (0..self.nmembrane as u32)
            .map(|k| map.get((k + self.id_offset) as usize).copied().unwrap_or(u32::MAX))
            .collect();
    }

    fn before_drift(&mut self, state: &State, sim_box: &SimBox, _step: u64, _dt: f64) -> Result<(), EngineError> {
        self.old_x.clear();
        self.old_x.extend_from_slice(&state.x);
        let mut old = std::mem::take(&mut self.old_membrane);
        let result = self.gather_membrane(state, sim_box, &mut old);
        self.old_membrane = old;
        result
    }

    fn after_drift(&mut self, state: &mut State, sim_box: &SimBox, step: u64, dt: f64) -> Result<(), EngineError> {
        let mut new = std::mem::take(&mut self.new_membrane);
        let result = self.gather_membrane(state, sim_box, &mut new);
        self.new_membrane = new;
        result?;
        for (k, &i) in self.index.iter().enumerate() {
            self.membrane_inverse_masses[k] = Self::inverse_mass(state, i as usize);
        }
        let fluid: Vec<Option<f64>> = (0..state.len()).map(|i| self.is_fluid(state, i).then(|| Self::inverse_mass(state, i))).collect();
        self.reactions.fill(Vec3::zeros());
        let reflections = bounce_particles(
            &self.surfaces,
            &self.old_membrane,
            &self.new_membrane,
            &self.membrane_inverse_masses,
            sim_box,
            &self.old_x,
            &mut state.x,
            &mut state.v,
            |i| fluid[i],
            dt,
            &mut self.reactions,
        );
        for ((&i, r), w) in self.index.iter().zip(&self.reactions).zip(&self.membrane_inverse_masses) {
            state.v[i as usize] += r * *w;
        }
        let checking = self.check_every > 0 && step % self.check_every == 0;
        let leaked = if checking { Some(self.leaks(state, sim_box)) } else { None };
        let mut report = self.report.lock().unwrap_or_else(|e| e.into_inner());
        report.reflections += reflections;
        if let Some(ids) = leaked {
            report.leaked = ids.len() as u64;
            report.checked_at = step;
            report.checks += 1;
            if !ids.is_empty() && self.policy == LeakPolicy::Error {
                let shown: Vec<u32> = ids.iter().take(10).copied().collect();
                return Err(EngineError::BadState(format!(
                    "step {step}: {} fluid particles are on the wrong side of a membrane (ids {shown:?}...)",
                    ids.len()
                )));
            }
        }
        Ok(())
    }
}
