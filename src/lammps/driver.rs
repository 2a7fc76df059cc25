//! LAMMPS inside this process, through its C library API (`library.h`; feature `lammps`).
//!
//! The process links `liblammps.so.0` normally (build.rs), so the plugin that `plugin load`
//! opens resolves LAMMPS's symbols against it. LAMMPS runs as one MPI rank without a launcher
//! (`lammps_open_no_mpi` initialises MPI itself).
//!
//! LAMMPS keeps process-wide state (MPI; the registry of plugin styles, which stay registered
//! after the instance that loaded them is closed), so one [`Lammps`] is open at a time:
//! opening from another thread waits until the open one is dropped (so parallel tests take
//! turns), opening a second one on the same thread is an error. [`finalize`] ends MPI for good.

use super::sys;
use crate::geom::Vec3;
use std::cell::Cell;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LammpsError {
    #[error("LAMMPS did not start with arguments {args:?}: {message}")]
    Open { args: Vec<String>, message: String },
    #[error("LAMMPS command failed: {command}\n  LAMMPS says: {message}")]
    Command { command: String, message: String },
    #[error("plugin file {path} does not exist; build it with `cargo build -p rbc-lammps-plugin` (see docs/lammps.md)")]
    PluginMissing { path: String },
    #[error(
        "after `plugin load {path}` LAMMPS has no {category} style {name}: a failed plugin load is only a line \
         in the LAMMPS log (unresolved symbols, a LAMMPS version other than the one the plugin was built for), \
         so run with -screen or -log to read it"
    )]
    StyleMissing { path: String, category: String, name: String },
    /// What LAMMPS's `plugin load` would only write to its log (it opens the file the same way).
    #[error("LAMMPS cannot load the plugin: Open of file {path} failed: {message}")]
    PluginLoad { path: String, message: String },
    #[error(
        "the plugin {path} was built from other sources than this rbc (plugin {plugin}, rbc {rbc}): rebuild both, \
         `cargo build --release --features lammps && cargo build --release -p rbc-lammps-plugin` (same profile)"
    )]
    PluginMismatch { path: String, plugin: String, rbc: String },
    #[error("{0}")]
    Usage(String),
}

/// Opens the plugin at `path` as LAMMPS's `plugin load` does (`dlopen`, all symbols now), so
/// that a failure shows the loader's reason, and refuses a plugin whose build identifier is not
/// this crate's [`crate::BUILD_ID`].
pub fn check_plugin(path: &Path) -> Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let shown = path.display().to_string();
    if !path.is_file() {
        return Err(LammpsError::PluginMissing { path: shown });
    }
    let c = CString::new(path.as_os_str().as_bytes()).map_err(|_| LammpsError::Usage(format!("plugin path {shown:?} contains a NUL byte")))?;
    // SAFETY: a valid C path; the handle is closed below, and nothing of the library is kept.
    let handle = unsafe { libc::dlopen(c.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
    if handle.is_null() {
        let message = unsafe { libc::dlerror() };
        let message = if message.is_null() { "unknown error".to_string() } else { unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned() };
        return Err(LammpsError::PluginLoad { path: shown, message });
    }
    let symbol = unsafe { libc::dlsym(handle, c"rbc_plugin_build_id".as_ptr()) };
    let plugin = if symbol.is_null() {
        "none (built before plugins carried a build identifier, or not an rbc plugin)".to_string()
    } else {
        // SAFETY: the symbol is the plugin's `extern "C" fn() -> *const c_char`, returning a static C string.
        let f: extern "C" fn() -> *const c_char = unsafe { std::mem::transmute(symbol) };
        unsafe { CStr::from_ptr(f()) }.to_string_lossy().into_owned()
    };
    unsafe { libc::dlclose(handle) };
    if plugin != crate::BUILD_ID {
        return Err(LammpsError::PluginMismatch { path: shown, plugin, rbc: crate::BUILD_ID.to_string() });
    }
    Ok(())
}

pub type Result<T> = std::result::Result<T, LammpsError>;

/// One open LAMMPS instance.
pub struct Lammps {
    handle: *mut c_void,
    _turn: MutexGuard<'static, ()>,
}

static TURN: Mutex<()> = Mutex::new(());
static FINALIZED: AtomicBool = AtomicBool::new(false);
thread_local! {
    static HOLDS_TURN: Cell<bool> = const { Cell::new(false) };
}

/// What `lammps_gather*` should read: `double` or `int` per-atom values.
#[derive(Clone, Copy)]
enum Datatype {
    Int = 0,
    Double = 1,
}

impl Lammps {
    /// Starts LAMMPS with command-line `args` (as for `lmp`, without the program name), e.g.
    /// `["-screen", "none", "-log", "none", "-nocite"]`.
    pub fn open(args: &[&str]) -> Result<Lammps> {
        if FINALIZED.load(Ordering::SeqCst) {
            return Err(LammpsError::Usage("LAMMPS cannot be opened again after finalize()".into()));
        }
        if HOLDS_TURN.with(Cell::get) {
            return Err(LammpsError::Usage(
                "a LAMMPS instance is already open on this thread; LAMMPS's process-wide state \
                 (MPI, plugins) allows one at a time"
                    .into(),
            ));
        }
        // A test that panicked while holding the turn poisons the lock; its instance is gone.
        let turn = TURN.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let owned: Vec<CString> = std::iter::once("rbc")
            .chain(args.iter().copied())
            .map(cstring)
            .collect::<Result<_>>()?;
        let mut argv: Vec<*mut c_char> = owned.iter().map(|s| s.as_ptr() as *mut c_char).collect();
        argv.push(std::ptr::null_mut());
        let handle = unsafe { sys::lammps_open_no_mpi(owned.len() as c_int, argv.as_mut_ptr(), std::ptr::null_mut()) };
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        if handle.is_null() {
            return Err(LammpsError::Open { args, message: "lammps_open_no_mpi returned no instance".into() });
        }
        HOLDS_TURN.with(|h| h.set(true));
        let mut lmp = Lammps { handle, _turn: turn };
        if let Some(message) = lmp.last_error() {
            return Err(LammpsError::Open { args, message });
        }
        Ok(lmp)
    }

    /// Runs one input line.
    pub fn command(&mut self, cmd: &str) -> Result<()> {
        let c = cstring(cmd)?;
        unsafe { sys::lammps_command(self.handle, c.as_ptr()) };
        self.check(cmd)
    }

    /// Runs several input lines (an input deck as one string; `&` continuations work).
    pub fn commands(&mut self, script: &str) -> Result<()> {
        let c = cstring(script)?;
        unsafe { sys::lammps_commands_string(self.handle, c.as_ptr()) };
        self.check(script)
    }

    /// `plugin load path`, then checks that every `(category, name)` style now exists, since a
    /// failed load is only a log line.
    pub fn load_plugin(&mut self, path: &Path, styles: &[(&str, &str)]) -> Result<()> {
        let shown = path.display().to_string();
        if !path.is_file() {
            return Err(LammpsError::PluginMissing { path: shown });
        }
        check_plugin(path)?;
        self.command(&format!("plugin load {}", quoted(&shown)))?;
        for &(category, name) in styles {
            if !self.has_style(category, name) {
                return Err(LammpsError::StyleMissing {
                    path: shown,
                    category: category.into(),
                    name: name.into(),
                });
            }
        }
        Ok(())
    }

    /// Whether LAMMPS knows style `name` of `category` ("bond", "pair", "fix", ...).
    pub fn has_style(&self, category: &str, name: &str) -> bool {
        let (Ok(c), Ok(n)) = (CString::new(category), CString::new(name)) else { return false };
        unsafe { sys::lammps_has_style(self.handle, c.as_ptr(), n.as_ptr()) == 1 }
    }

    /// The last error LAMMPS recorded, if any; reading it clears it.
    pub fn last_error(&mut self) -> Option<String> {
        if unsafe { sys::lammps_has_error(self.handle) } == 0 {
            return None;
        }
        let mut buf = vec![0 as c_char; 4096];
        unsafe { sys::lammps_get_last_error_message(self.handle, buf.as_mut_ptr(), buf.len() as c_int) };
        let message = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy().trim().to_string();
        Some(message)
    }

    /// Total number of atoms.
    pub fn natoms(&self) -> usize {
        unsafe { sys::lammps_get_natoms(self.handle) as usize }
    }

    /// An integer setting (`lammps_extract_setting`: "nlocal", "newton_bond", "dimension", ...);
    /// -1 for an unknown name.
    pub fn setting(&self, name: &str) -> i32 {
        let Ok(c) = CString::new(name) else { return -1 };
        unsafe { sys::lammps_extract_setting(self.handle, c.as_ptr()) }
    }

    /// The current value of a thermo keyword ("pe", "press", "step", ...). With `units lj`,
    /// energies are per atom unless `thermo_modify norm no`.
    pub fn thermo(&mut self, keyword: &str) -> Result<f64> {
        let c = cstring(keyword)?;
        let value = unsafe { sys::lammps_get_thermo(self.handle, c.as_ptr()) };
        self.check(&format!("(thermo keyword {keyword})"))?;
        Ok(value)
    }

    /// A per-atom `double` vector or `n x 3` array of all atoms, ordered by atom id (ids must be
    /// 1..=natoms): "x", "v", "f", or "c_ID", "f_ID", "d_name", "d2_name" (`lammps_gather`).
    pub fn gather_f64(&mut self, name: &str, count: usize) -> Result<Vec<f64>> {
        let mut data = vec![0.0f64; self.natoms() * count];
        self.gather(name, Datatype::Double, count, data.as_mut_ptr() as *mut c_void)?;
        Ok(data)
    }

    /// A per-atom `int` quantity of all atoms ordered by atom id: "id", "type", "mask", "i_name".
    pub fn gather_i32(&mut self, name: &str, count: usize) -> Result<Vec<i32>> {
        let mut data = vec![0i32; self.natoms() * count];
        self.gather(name, Datatype::Int, count, data.as_mut_ptr() as *mut c_void)?;
        Ok(data)
    }

    /// Positions, velocities or forces ("x", "v", "f") of all atoms ordered by atom id.
    pub fn gather_vec3(&mut self, name: &str) -> Result<Vec<Vec3>> {
        Ok(self.gather_f64(name, 3)?.chunks_exact(3).map(Vec3::from_column_slice).collect())
    }

    /// This rank's owned atoms' `n x 3` array ("x", "v", "f"), in LAMMPS's local order.
    pub fn local_vec3(&self, name: &str) -> Result<Vec<Vec3>> {
        let rows = self.extract_atom(name)? as *const *const f64;
        let n = self.nlocal();
        if n == 0 {
            return Ok(Vec::new());
        }
        // memory->create allocates `double **` rows contiguously behind rows[0].
        let flat = unsafe { std::slice::from_raw_parts(*rows, 3 * n) };
        Ok(flat.chunks_exact(3).map(Vec3::from_column_slice).collect())
    }

    /// This rank's owned atoms' ids ("id") or types ("type"), in LAMMPS's local order.
    pub fn local_i32(&self, name: &str) -> Result<Vec<i32>> {
        let p = self.extract_atom(name)? as *const i32;
        Ok(unsafe { super::abi::slice(p, self.nlocal()) }.to_vec())
    }

    /// A global vector of compute `id` (e.g. the 6 components of `compute ID all pressure`).
    pub fn compute_vector(&mut self, id: &str, len: usize) -> Result<Vec<f64>> {
        let c = cstring(id)?;
        let p = unsafe {
            sys::lammps_extract_compute(self.handle, c.as_ptr(), sys::LMP_STYLE_GLOBAL as c_int, sys::LMP_TYPE_VECTOR as c_int)
        } as *const f64;
        self.check(&format!("(global vector of compute {id})"))?;
        if p.is_null() {
            return Err(LammpsError::Usage(format!("compute {id} has no global vector")));
        }
        Ok(unsafe { std::slice::from_raw_parts(p, len) }.to_vec())
    }

    /// The value of an equal-style expression, e.g. `f_shape[1][4]` or `c_myTemp/2` (through a
    /// scratch `equal` variable, which reaches fix and compute values the thermo look-up does not).
    pub fn evaluate(&mut self, expression: &str) -> Result<f64> {
        self.command(&format!("variable rbc_driver_eval equal \"{expression}\""))?;
        let name = cstring("rbc_driver_eval")?;
        let p = unsafe { sys::lammps_extract_variable(self.handle, name.as_ptr(), std::ptr::null()) } as *mut f64;
        self.check(&format!("(evaluating {expression})"))?;
        if p.is_null() {
            return Err(LammpsError::Usage(format!("{expression} cannot be evaluated")));
        }
        // An equal-style variable comes back as a freshly allocated double.
        let value = unsafe { *p };
        unsafe { sys::lammps_free(p as *mut c_void) };
        Ok(value)
    }

    /// A global scalar of compute `id`.
    pub fn compute_scalar(&mut self, id: &str) -> Result<f64> {
        let c = cstring(id)?;
        let p = unsafe {
            sys::lammps_extract_compute(self.handle, c.as_ptr(), sys::LMP_STYLE_GLOBAL as c_int, sys::LMP_TYPE_SCALAR as c_int)
        } as *const f64;
        self.check(&format!("(global scalar of compute {id})"))?;
        if p.is_null() {
            return Err(LammpsError::Usage(format!("compute {id} has no global scalar")));
        }
        Ok(unsafe { *p })
    }

    fn nlocal(&self) -> usize {
        self.setting("nlocal").max(0) as usize
    }

    fn extract_atom(&self, name: &str) -> Result<*mut c_void> {
        let c = cstring(name)?;
        let p = unsafe { sys::lammps_extract_atom(self.handle, c.as_ptr()) };
        if p.is_null() && self.nlocal() > 0 {
            return Err(LammpsError::Usage(format!("LAMMPS has no per-atom property {name}")));
        }
        Ok(p)
    }

    fn gather(&mut self, name: &str, datatype: Datatype, count: usize, data: *mut c_void) -> Result<()> {
        let c = cstring(name)?;
        unsafe { sys::lammps_gather(self.handle, c.as_ptr(), datatype as c_int, count as c_int, data) };
        self.check(&format!("(gather {name})"))
    }

    fn check(&mut self, what: &str) -> Result<()> {
        match self.last_error() {
            None => Ok(()),
            Some(message) => Err(LammpsError::Command { command: what.to_string(), message }),
        }
    }
}

impl Drop for Lammps {
    fn drop(&mut self) {
        unsafe { sys::lammps_close(self.handle) };
        HOLDS_TURN.with(|h| h.set(false));
    }
}

/// Finalises MPI (once per process, after every [`Lammps`] is dropped); LAMMPS cannot be
/// opened again afterwards. Calling it again does nothing.
pub fn finalize() -> Result<()> {
    if HOLDS_TURN.with(Cell::get) {
        return Err(LammpsError::Usage("finalize() while a LAMMPS instance is still open".into()));
    }
    let _turn = TURN.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if !FINALIZED.swap(true, Ordering::SeqCst) {
        unsafe { sys::lammps_mpi_finalize() };
    }
    Ok(())
}

fn cstring(s: &str) -> Result<CString> {
    CString::new(s).map_err(|_| LammpsError::Usage(format!("text passed to LAMMPS contains a NUL byte: {s:?}")))
}

/// A path as one LAMMPS word (LAMMPS splits on whitespace unless quoted).
fn quoted(s: &str) -> String {
    if s.contains(char::is_whitespace) {
        format!("\"{s}\"")
    } else {
        s.to_string()
    }
}
