//! The native engine: the reference the LAMMPS plugin is checked against.
//!
//! It owns the particle state, the box, the neighbour search and the integrator, and calls the
//! force kernels of [`crate::kernels`] for all physics. Its integration order is LAMMPS's
//! (`fix nve`), the noise is the kernels' counter-based generator keyed on (seed, step, ids),
//! and every sum runs in an order fixed by the configuration alone, so a run is bitwise
//! reproducible on any number of threads.
//!
//! - [`boxes`]: the orthogonal box and its periodic images.
//! - [`state`]: particles in structure-of-arrays form.
//! - [`neighbor`]: cell grid, sorting by cell, Verlet half lists.
//! - [`forces`]: the DPD pair forces over the lists, summed deterministically.
//! - [`integrate`]: velocity Verlet and Groot–Warren.
//! - [`simulation`]: the driver, thermo output and the hook for further force terms.
//! - [`walls`]: planar walls (bounce-back, frozen layers, sliding) and body forces.
//! - [`flow`]: velocity and density profiles, fits, the reverse-Poiseuille viscosity.
//! - [`minimize`]: FIRE energy minimisation and overdamped relaxation for quasi-static scenes.
//! - [`fire2`]: FIRE 2.0 step for step as LAMMPS's `min_style fire` runs it (the scenes' minimiser).
//! - [`loads`]: the micropipette and optical-tweezers loads of those scenes.

pub mod boxes;
pub mod flow;
pub mod forces;
pub mod integrate;
pub mod neighbor;
pub mod simulation;
pub mod state;
pub mod membrane;
pub mod fill;
pub mod bounce;
pub mod walls;
pub mod fire2;
pub mod lbfgs;
pub mod minimize;
pub mod loads;

pub use boxes::SimBox;
pub use integrate::Integrator;
pub use simulation::{Boundary, Contribution, ForceContext, Settings, Simulation, Thermo};
pub use state::{Particle, State};

use crate::kernels::KernelError;
use thiserror::Error;

/// Everything that can stop a run. Particles are named by global id.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EngineError {
    #[error("box: {0}")]
    BadBox(String),
    #[error("state: {0}")]
    BadState(String),
    #[error("{0}")]
    BadParameter(String),
    #[error("particle id {id} has a non-finite {what}")]
    NonFinite { id: u32, what: &'static str },
    #[error("DPD pair of ids {id_i} and {id_j} at step {step}: {problem}")]
    Pair { step: u64, id_i: u32, id_j: u32, problem: &'static str },
    #[error("{term} at step {step}: {source}")]
    Kernel { term: String, step: u64, source: KernelError },
    /// A membrane term's error, its particles numbered by their atom ids (1-based, as in the
    /// deck, the trajectory and LAMMPS's messages) rather than by the kernel's array indices.
    #[error("{term} at step {step}: {source} (atoms by their ids, as in the deck and the trajectory)")]
    Membrane { term: String, step: u64, source: KernelError },
    #[error("minimisation at iteration {iteration}: {problem}")]
    Minimize { iteration: u64, problem: String },
    /// The forces failed at a minimisation iteration; the cause is kept whole, so that the
    /// scene can tell a fold from other failures.
    #[error("minimisation at iteration {iteration}: {source}")]
    MinimizeForces { iteration: u64, source: Box<EngineError> },
}

impl EngineError {
    /// A kernel error of a membrane term whose arrays are indexed by membrane id, its
    /// particles renamed to the engine ids `id_offset + membrane id`.
    /// The message without the step, for a failure whose phase the caller names instead (a
    /// minimisation's iteration: the step counter does not advance while minimising).
    pub fn without_step(&self) -> String {
        match self {
            EngineError::Kernel { term, source, .. } => format!("{term}: {source}"),
            EngineError::Membrane { term, source, .. } => format!("{term}: {source} (atoms by their ids, as in the deck and the trajectory)"),
            EngineError::Pair { id_i, id_j, problem, .. } => format!("DPD pair of ids {id_i} and {id_j}: {problem}"),
            other => other.to_string(),
        }
    }

    pub fn with_atom_ids(self, id_offset: u32) -> EngineError {
        match self {
            EngineError::Kernel { term, step, source } if source.names_particles() => {
                EngineError::Membrane { term, step, source: source.with_particle_offset(id_offset as usize) }
            }
            other => other,
        }
    }

    /// Whether the membrane folded (adjacent bilayer normals beyond the fold limit).
    pub fn is_fold(&self) -> bool {
        match self {
            EngineError::Kernel { source, .. } | EngineError::Membrane { source, .. } => matches!(source, KernelError::InvertedTriangle { .. }),
            EngineError::MinimizeForces { source, .. } => source.is_fold(),
            _ => false,
        }
    }
}
