//! The LAMMPS plugin of the rbc model, `librbc_lammps_plugin.so`.
//!
//! The style classes are C++ (this folder's `*.cpp`: LAMMPS bookkeeping only, compiled by
//! `build.rs`); every force they apply comes from the Rust kernels through the C ABI of
//! [`rbc::lammps::abi`], linked into this library from the `rbc` crate. LAMMPS's own symbols
//! stay undefined here and resolve against the LAMMPS process that loads the plugin.
//!
//! A cdylib exports only Rust's `#[no_mangle]` symbols, not those of the C++ archive, so the
//! entry point LAMMPS looks up must be this Rust function; it hands over to the C++ registration.

use std::ffi::{c_char, c_void};

// Keeps the kernels' C ABI in the link (the C++ glue calls it).
pub use rbc::lammps::abi;

extern "C" {
    /// Registers every style of the plugin with LAMMPS (lammps-plugin/plugin.cpp).
    fn rbc_lammps_register_styles(lmp: *mut c_void, handle: *mut c_void, regfunc: *mut c_void);
}

/// The entry point `plugin load` calls: `lmp` is the LAMMPS instance, `handle` the dlopen handle
/// of this library and `regfunc` LAMMPS's `plugin_register`.
///
/// # Safety
/// Only LAMMPS calls this, with valid pointers.
#[no_mangle]
pub unsafe extern "C" fn lammpsplugin_init(lmp: *mut c_void, handle: *mut c_void, regfunc: *mut c_void) {
    rbc_lammps_register_styles(lmp, handle, regfunc);
}

/// The identifier of the sources this plugin was built from ([`rbc::BUILD_ID`]), which `rbc`
/// compares with its own before it loads the plugin.
#[no_mangle]
pub extern "C" fn rbc_plugin_build_id() -> *const c_char {
    rbc::BUILD_ID_C.as_ptr() as *const c_char
}
