//! The loads of the quasi-static scenes as engine [`Contribution`]s, each calling its kernel
//! (no physics here): the micropipette ([`PipetteLoad`]: contact and suction,
//! [`crate::kernels::pipette`]) and the optical-tweezers beads ([`PatchLoad`],
//! [`crate::kernels::patch`]).
//!
//! Like [`MembraneForces`](super::membrane::MembraneForces) they keep their vertices in
//! *membrane ids* (engine id = `id_offset + membrane id`), gather unwrapped positions in that
//! order and add their forces back through an index map refreshed on every re-sort, so the
//! forces do not depend on the engine's ordering or thread count.
//!
//! Both work in the FIRE minimiser ([`super::minimize`]), which evaluates every contribution:
//! the contact and the patch forces have energies that the minimiser sees; the suction does
//! not derive from an energy, so with suction on stop on forces only (`etol = 0`). The scene
//! changes the load between minimisations through a handle ([`PipetteHandle`],
//! [`PatchHandle`]), which stays valid after the term is handed to the simulation.

use super::simulation::{Contribution, ForceContext};
use super::state::State;
use super::EngineError;
use crate::geom::Vec3;
use crate::kernels::patch::{self, PatchForce};
use crate::kernels::pipette::{self, Contact, Pipette};
use crate::kernels::{KernelError, Tally};
use crate::model::cell::Membrane;
use std::sync::{Arc, Mutex};

/// The kernel's error with its membrane indices named by atom id (`id_offset + index`).
fn kernel_error(term: &str, step: u64, id_offset: u32) -> impl Fn(KernelError) -> EngineError + '_ {
    move |source| EngineError::Kernel { term: term.to_string(), step, source }.with_atom_ids(id_offset)
}

/// Engine indices of membrane ids `0..n` after a re-sort (`u32::MAX` where missing).
fn index_map(state: &State, n: usize, id_offset: u32) -> Vec<u32> {
    let map = state.index_of_ids();
    (0..n as u32).map(|k| map.get((k + id_offset) as usize).copied().unwrap_or(u32::MAX)).collect()
}

/// Gathers the unwrapped positions of `vertices` (membrane ids) into `x`.
fn gather_positions(ctx: &ForceContext, index: &[u32], vertices: &[u32], id_offset: u32, x: &mut [Vec3]) -> Result<(), EngineError> {
    for &v in vertices {
        let i = index.get(v as usize).copied().unwrap_or(u32::MAX);
        if i == u32::MAX {
            return Err(EngineError::BadState(format!("load vertex id {} is not in the state", v + id_offset)));
        }
        x[v as usize] = ctx.state.unwrapped(ctx.sim_box, i as usize);
    }
    Ok(())
}

/// What the pipette did at its latest evaluation (model units).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PipetteReport {
    pub step: u64,
    /// The aspiration length `L`: the largest axial coordinate of the bilayer (negative when
    /// the cell is outside).
    pub aspiration_length: f64,
    pub contact_energy: f64,
    /// Total contact force on the membrane.
    pub contact_force: Vec3,
    /// Total suction force on the membrane.
    pub suction_force: Vec3,
}

struct PipetteShared {
    dp0: f64,
    report: PipetteReport,
}

/// Changes the suction pressure of a [`PipetteLoad`] and reads its report.
#[derive(Clone)]
pub struct PipetteHandle(Arc<Mutex<PipetteShared>>);

impl PipetteHandle {
    fn lock(&self) -> std::sync::MutexGuard<'_, PipetteShared> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Sets `ΔP0` from the next force evaluation on (call [`Simulation::setup`](super::Simulation::setup)
    /// to re-evaluate now).
    pub fn set_pressure(&self, dp0: f64) -> Result<(), EngineError> {
        if !dp0.is_finite() {
            return Err(EngineError::BadParameter(format!("pipette: suction pressure ΔP0 = {dp0} is not finite")));
        }
        self.lock().dp0 = dp0;
        Ok(())
    }

    pub fn pressure(&self) -> f64 {
        self.lock().dp0
    }

    pub fn report(&self) -> PipetteReport {
        self.lock().report
    }
}

/// The micropipette: contact on the bilayer vertices and suction on the bilayer triangles.
pub struct PipetteLoad {
    pipette: Pipette,
    contact: Contact,
    id_offset: u32,
    /// Outward bilayer triangles (suction) and the contact vertices, membrane ids.
    triangles: Vec<[u32; 3]>,
    vertices: Vec<u32>,
    /// Every vertex either acts on, in increasing id.
    touched: Vec<u32>,
    index: Vec<u32>,
    x: Vec<Vec3>,
    f: Vec<Vec3>,
    shared: Arc<Mutex<PipetteShared>>,
}

impl PipetteLoad {
    /// The pipette with the contact on `vertices` and suction `dp0` on the outward
    /// `triangles` (membrane ids; engine id = `id_offset + id`).
    pub fn new(
        pipette: Pipette,
        contact: Contact,
        dp0: f64,
        vertices: Vec<u32>,
        triangles: Vec<[u32; 3]>,
        id_offset: u32,
    ) -> Result<PipetteLoad, EngineError> {
        let mut sorted = vertices.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != vertices.len() {
            return Err(EngineError::BadParameter("pipette: the contact vertices must be distinct".into()));
        }
        let Some(n) = vertices.iter().chain(triangles.iter().flatten()).max().map(|&m| m as usize + 1) else {
            return Err(EngineError::BadParameter("pipette: no vertices or triangles to act on".into()));
        };
        if id_offset as u64 + n as u64 > u32::MAX as u64 {
            return Err(EngineError::BadParameter(format!("pipette: membrane ids up to {n} from id {id_offset} overflow u32")));
        }
        let mut touched: Vec<u32> = sorted.iter().chain(triangles.iter().flatten()).copied().collect();
        touched.sort_unstable();
        touched.dedup();
        let load = PipetteLoad {
            pipette,
            contact,
            id_offset,
            triangles,
            vertices,
            touched,
            index: Vec::new(),
            x: vec![Vec3::zeros(); n],
            f: vec![Vec3::zeros(); n],
            shared: Arc::new(Mutex::new(PipetteShared { dp0: 0.0, report: PipetteReport::default() })),
        };
        load.handle().set_pressure(dp0)?;
        Ok(load)
    }

    /// The pipette on every cell's bilayer (two-component cells) or single network
    /// (one-component cells) of `membrane`: contact on all their vertices, suction on all
    /// their triangles.
    pub fn for_membrane(membrane: &Membrane, id_offset: u32, pipette: Pipette, contact: Contact, dp0: f64) -> Result<PipetteLoad, EngineError> {
        let triangles: Vec<[u32; 3]> = membrane.bilayer.triangles.iter().chain(&membrane.combined.triangles).copied().collect();
        let mut vertices: Vec<u32> = triangles.iter().flatten().copied().collect();
        vertices.sort_unstable();
        vertices.dedup();
        PipetteLoad::new(pipette, contact, dp0, vertices, triangles, id_offset)
    }

    pub fn handle(&self) -> PipetteHandle {
        PipetteHandle(Arc::clone(&self.shared))
    }
}

impl Contribution for PipetteLoad {
    fn name(&self) -> &str {
        "pipette"
    }

    fn reordered(&mut self, state: &State) {
        self.index = index_map(state, self.x.len(), self.id_offset);
    }

    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        gather_positions(ctx, &self.index, &self.touched, self.id_offset, &mut self.x)?;
        let dp0 = self.shared.lock().unwrap_or_else(|e| e.into_inner()).dp0;
        let (p, x, fl) = (&self.pipette, &self.x, &mut self.f);
        self.touched.iter().for_each(|&v| fl[v as usize] = Vec3::zeros());
        let contact = pipette::accumulate_contact(p, &self.contact, &self.vertices, x, fl).map_err(kernel_error("pipette contact", ctx.step, self.id_offset))?;
        let contact_force: Vec3 = self.touched.iter().map(|&v| fl[v as usize]).sum();
        let length = pipette::aspiration_length(p, &self.triangles, x);
        let mut tally = contact;
        tally += pipette::accumulate_suction(p, dp0, length, &self.triangles, x, fl).map_err(kernel_error("pipette suction", ctx.step, self.id_offset))?;
        let total: Vec3 = self.touched.iter().map(|&v| fl[v as usize]).sum();
        for &v in &self.touched {
            f[self.index[v as usize] as usize] += fl[v as usize];
        }
        self.shared.lock().unwrap_or_else(|e| e.into_inner()).report = PipetteReport {
            step: ctx.step,
            aspiration_length: length,
            contact_energy: contact.energy,
            contact_force,
            suction_force: total - contact_force,
        };
        Ok(tally)
    }
}

/// Changes the total force of a [`PatchLoad`].
#[derive(Clone)]
pub struct PatchHandle(Arc<Mutex<PatchForce>>);

impl PatchHandle {
    /// Sets the total force from the next force evaluation on.
    pub fn set_force(&self, total: Vec3) -> Result<(), EngineError> {
        let p = PatchForce::new(total).map_err(|e| EngineError::BadParameter(e.to_string()))?;
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = p;
        Ok(())
    }

    pub fn force(&self) -> Vec3 {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).total()
    }
}

/// A constant total force spread equally over a patch of membrane vertices (one bead).
pub struct PatchLoad {
    id_offset: u32,
    vertices: Vec<u32>,
    index: Vec<u32>,
    x: Vec<Vec3>,
    f: Vec<Vec3>,
    force: Arc<Mutex<PatchForce>>,
}

impl PatchLoad {
    /// The total force `total` on the distinct, non-empty `vertices` (membrane ids, e.g. from
    /// [`patch::select`] on the membrane's positions; engine id = `id_offset + id`).
    pub fn new(total: Vec3, vertices: Vec<u32>, id_offset: u32) -> Result<PatchLoad, EngineError> {
        let force = PatchForce::new(total).map_err(|e| EngineError::BadParameter(e.to_string()))?;
        let mut sorted = vertices.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.is_empty() || sorted.len() != vertices.len() {
            return Err(EngineError::BadParameter(format!(
                "patch force: the {} vertices must be non-empty and distinct",
                vertices.len()
            )));
        }
        let n = *sorted.last().unwrap() as usize + 1;
        if id_offset as u64 + n as u64 > u32::MAX as u64 {
            return Err(EngineError::BadParameter(format!("patch force: membrane ids up to {n} from id {id_offset} overflow u32")));
        }
        Ok(PatchLoad {
            id_offset,
            vertices,
            index: Vec::new(),
            x: vec![Vec3::zeros(); n],
            f: vec![Vec3::zeros(); n],
            force: Arc::new(Mutex::new(force)),
        })
    }

    pub fn handle(&self) -> PatchHandle {
        PatchHandle(Arc::clone(&self.force))
    }
}

impl Contribution for PatchLoad {
    fn name(&self) -> &str {
        "patch force"
    }

    fn reordered(&mut self, state: &State) {
        self.index = index_map(state, self.x.len(), self.id_offset);
    }

    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        gather_positions(ctx, &self.index, &self.vertices, self.id_offset, &mut self.x)?;
        let force = *self.force.lock().unwrap_or_else(|e| e.into_inner());
        self.vertices.iter().for_each(|&v| self.f[v as usize] = Vec3::zeros());
        let tally = patch::accumulate(&force, &self.vertices, &self.x, &mut self.f).map_err(kernel_error("patch force", ctx.step, self.id_offset))?;
        for &v in &self.vertices {
            f[self.index[v as usize] as usize] += self.f[v as usize];
        }
        Ok(tally)
    }
}
