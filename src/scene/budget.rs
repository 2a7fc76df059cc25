//! Resource bounds, checked from the scene before anything is allocated: the particle count,
//! the memory of the particles, the membrane topology and the neighbour lists, the size of
//! the data file `rbc gen` writes and of the trajectory a run writes. A scene above the budget is refused with the estimate and
//! the field that drives it, instead of growing until the out-of-memory killer or an `alloc`
//! abort stops it.
//!
//! The memory budget is the machine's available memory (`MemAvailable` of /proc/meminfo)
//! unless `--max-memory` (any `rbc` subcommand) sets it; the output budget is the free space of
//! the output folder's file system. The costs per particle are upper estimates measured on the
//! built-in scenes (peak resident memory of `rbc run` and `rbc gen` over the particle count,
//! docs/troubleshooting.md), so the estimate errs on the large side.

use super::spec::Experiment;
use super::{SceneError, SourcedScene};
use crate::model::units::{Quantity, Units};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Bytes per particle of the engine and the model: positions, velocities, forces and their
/// copies (the model's initial state, the engine's state and sort buffers), and the data-file
/// line the deck writer builds in memory.
pub const BYTES_PER_PARTICLE: u64 = 600;
/// Bytes per membrane particle on top of that: the mesh generation's work arrays, the
/// topology (springs, triangles, dihedrals, coupling map) and the per-term work arrays.
pub const BYTES_PER_MEMBRANE_PARTICLE: u64 = 2000;
/// Bytes per neighbour pair of the Verlet half lists (a `u32` index in the list and one in the
/// build buffer).
pub const BYTES_PER_PAIR: u64 = 8;
/// Bytes per cell of the neighbour grid (its particle range and sort keys).
pub const BYTES_PER_GRID_CELL: u64 = 16;
/// The engine's neighbour skin (model lengths), added to the cutoff of the lists.
const SKIN: f64 = 0.3;
/// Bytes of one data-file particle (its atom, velocity and per-atom lines).
const DATA_LINE: u64 = 300;
/// Bytes of one membrane particle's line in a trajectory frame, upper estimates: `rbc run`'s
/// `id type x y z` (six decimals, about 40 B) and the deck's dump `id mol type x y z ix iy iz vx
/// vy vz` (%.17g, about 170 B).
pub const NATIVE_FRAME_LINE: u64 = 48;
pub const LAMMPS_FRAME_LINE: u64 = 200;
/// Bytes of a frame's header (timestep, atom count, box bounds).
const FRAME_HEADER: u64 = 256;

/// The limit set by `--max-memory` (bytes; 0: none set, use the machine's).
static MAX_MEMORY: AtomicU64 = AtomicU64::new(0);

/// Sets the memory budget of every scene built from now on (`--max-memory`).
pub fn set_max_memory(bytes: u64) {
    MAX_MEMORY.store(bytes, Ordering::Relaxed);
}

/// The memory budget (bytes) and where it comes from.
pub fn memory_budget() -> (u64, &'static str) {
    match MAX_MEMORY.load(Ordering::Relaxed) {
        0 => match available_memory() {
            Some(b) => (b, "the machine's available memory (MemAvailable); --max-memory overrides"),
            None => (8 << 30, "8 GiB, the default where /proc/meminfo is not readable; --max-memory overrides"),
        },
        b => (b, "--max-memory"),
    }
}

fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A size such as `8G`, `512M`, `1.5GiB`, `2e9` (bytes): binary multiples K, M, G, T.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    // The unit is the trailing letters, so that an exponent (`2e9`) stays in the number.
    let digits = t.trim_end_matches(|c: char| c.is_ascii_alphabetic()).len();
    let (number, unit) = t.split_at(digits);
    let value: f64 = number.trim().parse().map_err(|_| format!("{text:?} is not a size (examples: 8G, 512M, 2e9)"))?;
    let scale = match unit.trim().to_ascii_uppercase().trim_end_matches("IB").trim_end_matches('B') {
        "" => 1u64,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => return Err(format!("{text:?}: unknown unit {unit:?} (use K, M, G or T)")),
    };
    let bytes = value * scale as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("{text:?} must be a positive size"));
    }
    Ok(bytes as u64)
}

/// What a scene will take, before it is built.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub membrane_particles: f64,
    pub fluid_particles: f64,
    /// Mean neighbours per particle within the list cutoff (cutoff + skin).
    pub neighbours_per_particle: f64,
    pub grid_cells: f64,
    /// Bytes of each part.
    pub membrane_bytes: f64,
    pub fluid_bytes: f64,
    pub neighbour_bytes: f64,
    pub grid_bytes: f64,
    /// The LAMMPS data file of the deck (bytes).
    pub data_file_bytes: f64,
}

impl Estimate {
    pub fn particles(&self) -> f64 {
        self.membrane_particles + self.fluid_particles
    }
    pub fn memory(&self) -> f64 {
        self.membrane_bytes + self.fluid_bytes + self.neighbour_bytes + self.grid_bytes
    }
    /// The part that costs most, with the scene field behind it.
    fn cause(&self, scene: &super::Scene) -> (&'static str, String) {
        let parts = [
            (self.membrane_bytes, "cell"),
            (self.fluid_bytes, "fluid"),
            (self.neighbour_bytes, "neighbours"),
            (self.grid_bytes, "grid"),
        ];
        let largest = parts.iter().max_by(|a, b| a.0.total_cmp(&b.0)).map(|p| p.1).unwrap_or("cell");
        let cutoff = scene.fluid.map_or(1.0, |f| f.cutoff);
        // Beyond the usual ρ = 3 to 5 the density is the unusual input, else the box.
        let fluid_field = if scene.fluid.is_some_and(|f| f.density > 10.0) { "fluid.density" } else { "domain.size" };
        let membrane_field = if scene.cell.mesh.is_some() { "cell.mesh" } else { "cell.nv" };
        let lists = format!("the neighbour lists: {} neighbours per particle within the cutoff + skin {:.3}", si(self.neighbours_per_particle), cutoff + SKIN);
        match largest {
            "cell" => (membrane_field, format!("the membrane of {} particles", si(self.membrane_particles))),
            "fluid" => (fluid_field, format!("{} fluid particles (fluid.density × the box of domain.size)", si(self.fluid_particles))),
            "neighbours" if cutoff > 1.5 => ("fluid.cutoff", lists),
            "neighbours" if self.membrane_particles >= self.fluid_particles => (membrane_field, lists),
            "neighbours" => (fluid_field, lists),
            _ => ("domain.size", format!("the neighbour grid of {} cells", si(self.grid_cells))),
        }
    }
}

/// The estimate for a scene that has passed [`super::validate::check`].
pub fn estimate(s: &SourcedScene) -> Result<Estimate, SceneError> {
    let scene = &s.scene;
    let units = Units::new(scene.units.unit_match()).map_err(|e| s.invalid("units", e.to_string()))?;
    let per_um = 1e-6 / units.scale(Quantity::Length);
    let size = scene.domain.size.map(|l| l * per_um);
    let networks = match scene.cell.model {
        super::spec::CellModel::TwoComponent => 2.0,
        super::spec::CellModel::OneComponent => 1.0,
    };
    let nv = match (&scene.cell.nv, &scene.cell.mesh) {
        (Some(nv), _) => *nv as f64,
        // A vertex and its two triangles take at least 20 bytes of OFF or OBJ text, and the
        // readers refuse more vertices than the file can hold.
        (None, Some(path)) => std::fs::metadata(s.relative(path)).map_or(0.0, |m| m.len() as f64 / 20.0),
        (None, None) => 0.0,
    };
    let membrane_particles = networks * nv;
    let cutoff = scene.fluid.map_or(1.0, |f| f.cutoff);
    let has_walls = matches!(scene.experiment, Experiment::TankTreading { .. } | Experiment::ChannelFlow { .. });
    let (box_volume, fluid_particles) = match scene.fluid {
        Some(f) => {
            let layers = if has_walls { 2.0 * cutoff.max(1.0) * size[0] * size[1] } else { 0.0 };
            let volume = size[0] * size[1] * size[2] + layers;
            (volume, f.density * volume)
        }
        None => (size[0] * size[1] * size[2], 0.0),
    };
    let particles = membrane_particles + fluid_particles;
    let list_cutoff = cutoff + SKIN;
    let neighbours_per_particle = particles / box_volume * 4.0 / 3.0 * std::f64::consts::PI * list_cutoff.powi(3);
    let grid_cells: f64 = size.iter().map(|l| (l / list_cutoff).floor().max(1.0)).product();
    Ok(Estimate {
        membrane_particles,
        fluid_particles,
        neighbours_per_particle,
        grid_cells,
        membrane_bytes: membrane_particles * (BYTES_PER_PARTICLE + BYTES_PER_MEMBRANE_PARTICLE) as f64,
        fluid_bytes: fluid_particles * BYTES_PER_PARTICLE as f64,
        neighbour_bytes: 0.5 * particles * neighbours_per_particle * BYTES_PER_PAIR as f64,
        grid_bytes: grid_cells * BYTES_PER_GRID_CELL as f64,
        data_file_bytes: particles * DATA_LINE as f64,
    })
}

/// Refuses a scene whose estimate exceeds the memory budget, or whose particles do not fit
/// the 32-bit ids of the engine and of LAMMPS; returns the estimate otherwise.
pub fn check(s: &SourcedScene) -> Result<Estimate, SceneError> {
    let e = estimate(s)?;
    let (budget, from) = memory_budget();
    let (field, what) = e.cause(&s.scene);
    if e.particles() >= u32::MAX as f64 {
        return Err(s.invalid(field, format!("{} particles: more than the 32-bit atom ids hold ({what})", si(e.particles()))));
    }
    if e.memory() > budget as f64 {
        return Err(s.invalid(
            field,
            format!(
                "the run would need about {} of memory ({} particles; membrane {}, fluid {}, neighbour lists {}, grid {}), above the budget of {} ({from}); most of it is {what}",
                bytes(e.memory()),
                si(e.particles()),
                bytes(e.membrane_bytes),
                bytes(e.fluid_bytes),
                bytes(e.neighbour_bytes),
                bytes(e.grid_bytes),
                bytes(budget as f64),
            ),
        ));
    }
    Ok(e)
}

/// The frames of the trajectory of a run of `steps` steps (the scene's unless given): dynamic
/// scenes one every `run.dump_every` steps from step 0 and the last step, the relaxation stage
/// included (the deck dumps it); quasi-static ones the start and one per stage.
pub fn frames(scene: &super::Scene, steps: Option<u64>) -> f64 {
    match &scene.experiment {
        Experiment::Stretching { forces, .. } => forces.len() as f64 + 1.0,
        Experiment::Micropipette { pressures, .. } => pressures.len() as f64 + 1.0,
        _ => {
            let total = scene.run.equilibrate as f64 + steps.or(scene.run.steps).unwrap_or(0) as f64;
            (total / scene.run.dump_every.max(1) as f64).floor() + 2.0
        }
    }
}

/// Refuses a trajectory (membrane particles, `line` bytes each per frame, see
/// [`NATIVE_FRAME_LINE`]) that would not fit in the free space of `dir` beside `beside` bytes of
/// other output, naming the field that sets its size; returns its size otherwise.
pub fn check_trajectory(s: &SourcedScene, e: &Estimate, steps: Option<u64>, line: u64, dir: &Path, beside: f64) -> Result<f64, SceneError> {
    let frames = frames(&s.scene, steps);
    let size = frames * (FRAME_HEADER as f64 + e.membrane_particles * line as f64);
    let Some(free) = free_space(dir) else { return Ok(size) };
    if size + beside <= free as f64 {
        return Ok(size);
    }
    let run = &s.scene.run;
    let (field, why) = if matches!(s.scene.experiment, Experiment::Stretching { .. } | Experiment::Micropipette { .. }) {
        (if s.scene.cell.mesh.is_some() { "cell.mesh" } else { "cell.nv" }, "one frame per stage".to_string())
    } else {
        let total = steps.or(run.steps).unwrap_or(0) + run.equilibrate;
        ("run.dump_every", format!("{total} steps at one frame every run.dump_every = {}: raise it, or run fewer steps", run.dump_every))
    };
    Err(s.invalid(
        field,
        format!(
            "the trajectory would take about {} ({} frames of {} membrane particles; {why}), more than the {} free in {}{}",
            bytes(size),
            si(frames),
            si(e.membrane_particles),
            bytes(free as f64),
            dir.display(),
            if beside > 0.0 { format!(" beside the {} of the data file", bytes(beside)) } else { String::new() }
        ),
    ))
}

/// Refuses to generate a mesh of `nv` vertices (`rbc mesh --nv`) above the memory budget.
pub fn check_mesh(nv: usize) -> Result<(), String> {
    let (budget, from) = memory_budget();
    let need = nv as f64 * BYTES_PER_MEMBRANE_PARTICLE as f64;
    if need > budget as f64 {
        return Err(format!("--nv {nv}: generating the mesh would need about {}, above the budget of {} ({from})", bytes(need), bytes(budget as f64)));
    }
    Ok(())
}

/// Refuses to write `estimate` bytes (`what`: the data file, the trajectory) into `dir` when
/// its file system has less free space.
pub fn check_output(estimate: f64, dir: &Path, what: &str, field: &str) -> Result<(), String> {
    let Some(free) = free_space(dir) else { return Ok(()) };
    if estimate > free as f64 {
        return Err(format!(
            "{what} would take about {}, more than the {} free in {} (driven by {field})",
            bytes(estimate),
            bytes(free as f64),
            dir.display()
        ));
    }
    Ok(())
}

/// Free bytes of the file system holding `dir` (or its nearest existing ancestor).
fn free_space(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let existing = dir.ancestors().find(|p| p.exists()).map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p })?;
    let c = std::ffi::CString::new(existing.as_os_str().as_bytes()).ok()?;
    let mut stat: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `stat` a writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut stat) } != 0 {
        return None;
    }
    Some(stat.f_bavail as u64 * stat.f_frsize as u64)
}

/// `1.2e7`-style counts.
fn si(x: f64) -> String {
    if x < 1e5 {
        format!("{x:.0}")
    } else {
        format!("{x:.2e}")
    }
}

/// `1.5 GiB`-style sizes.
pub fn bytes(b: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = b;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < units.len() {
        v /= 1024.0;
        k += 1;
    }
    if k + 1 == units.len() && v >= 1024.0 {
        return format!("{b:.2e} B");
    }
    format!("{v:.1} {}", units[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames of a dynamic scene: one per dump interval from step 0 plus the last; of a
    /// quasi-static one: the start and one per stage.
    #[test]
    fn trajectory_frames_follow_the_steps_and_the_dump_interval() {
        let scene = |name: &str| super::super::SourcedScene::load(name).unwrap().scene;
        let mut s = scene("fluctuations");
        s.run.dump_every = 1000;
        s.run.equilibrate = 0;
        assert_eq!(frames(&s, Some(10_500)), 12.0);
        s.run.dump_every = 1;
        assert_eq!(frames(&s, Some(1_000_000_000_000)), 1e12 + 2.0);
        let stretching = scene("stretching");
        assert_eq!(frames(&stretching, None), 7.0);
    }

    #[test]
    fn sizes_parse_with_binary_multiples() {
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("512MiB"), Ok(512 << 20));
        assert_eq!(parse_size("2e3"), Ok(2000));
        assert!(parse_size("-1G").is_err());
        assert!(parse_size("1Q").is_err());
        assert!(parse_size("lots").is_err());
    }
}
