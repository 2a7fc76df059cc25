//! rbc: the two-component red blood cell model of the paper in `shared/seed`.
//!
//! Layers, bottom up:
//! - [`geom`]: vectors and triangle primitives.
//! - [`mesh`]: triangulated closed surfaces, their topology, generation, quality and file I/O.
//! - [`model`]: physical units, derived model parameters, and cells built from meshes.
//! - [`kernels`]: every force term, written once, as energy plus exact forces (and the
//!   dissipative and random forces); the LAMMPS plugin and the native engine both call these.
//! - [`engine`]: the native engine (state, neighbour search, integrator) that runs the kernels.
//! - [`cli`]: the `rbc` command-line tool.
//! - [`lammps`]: the C ABI of the kernels for the LAMMPS plugin, and (feature `lammps`) an
//!   in-process LAMMPS driver.

pub mod cli;
pub mod engine;
pub mod geom;
pub mod kernels;
pub mod mesh;
pub mod model;
pub mod scene;
pub mod lammps;
pub mod observe;

pub use geom::Vec3;

/// The identifier of the sources this crate was built from (the version and a hash of every
/// source file of the crate and the plugin; build.rs). The plugin carries the same one.
pub const BUILD_ID: &str = env!("RBC_BUILD_ID");
/// [`BUILD_ID`] NUL-terminated, for the plugin's C entry point `rbc_plugin_build_id`.
pub const BUILD_ID_C: &str = concat!(env!("RBC_BUILD_ID"), "\0");
