//! The observables of each scene, computed from membrane [`Snapshot`]s of a native run, in
//! physical units (each column names its unit), and the files they go to.
//!
//! - [`measure`]: geometry of a snapshot (extents, axes, binned area ratios, rotation).
//! - [`experiment`]: what each experiment reports (docs/run.md), one [`Observer`] per run.
//! - [`fluctuations`]: the fluctuations' RMS against the averaging window and height distribution.
//! - [`thermo`]: the generic columns (temperature, energies by term, area and volume, leaks).
//! - [`plot`]: PNG line charts (plotters, with the font in `assets/`).
//! - [`dump`]: LAMMPS-style text trajectory frames of the membrane.
//!
//! [`Snapshot`]: crate::scene::native::Snapshot

pub mod dump;
pub mod experiment;
pub mod fluctuations;
pub mod measure;
pub mod micropipette;
pub mod plot;
pub mod summary;
pub mod thermo;

pub use experiment::Observer;

use std::io::Write;

/// Rows of numbers under named columns (units in the names: `force_pN`, `time_s`, ...).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(columns: &[&str]) -> Table {
        Table { columns: columns.iter().map(|c| c.to_string()).collect(), rows: Vec::new() }
    }

    /// The column named `name`, if any.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// The CSV header: `# comment` lines, then the column names.
    pub fn write_header(&self, out: &mut impl Write, comments: &[String]) -> std::io::Result<()> {
        for c in comments {
            writeln!(out, "# {c}")?;
        }
        writeln!(out, "{}", self.columns.join(","))
    }

    /// One CSV row; a NaN (a value that does not exist, such as an empty bin's mean) is an
    /// empty field, which CSV readers take as missing.
    pub fn write_row(out: &mut impl Write, row: &[f64]) -> std::io::Result<()> {
        let cells: Vec<String> = row.iter().map(|v| if v.is_nan() { String::new() } else { format!("{v:.8e}") }).collect();
        writeln!(out, "{}", cells.join(","))
    }
}
