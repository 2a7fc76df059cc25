//! `rbc mesh`: generate a cell mesh (or read one) and report its quality.

use crate::mesh::{generate, io, quality, Mesh};
use anyhow::Context;
use serde::Serialize;
use std::io::Write as _;
use std::path::PathBuf;

/// Generate a closed cell mesh with any vertex count, or read one, and report its quality.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["nv", "input"])))]
#[command(after_help = UNITS_HELP)]
pub struct MeshArgs {
    /// Number of vertices (at least 12; the paper uses 500 and 23867).
    #[arg(long)]
    pub nv: Option<usize>,
    /// Shape to generate.
    #[arg(long, value_enum, default_value_t = Shape::Biconcave, requires = "nv")]
    pub shape: Shape,
    /// Sphere radius in µm (only with --shape sphere) [default: 3.91, half the cell diameter].
    #[arg(long, requires = "nv")]
    pub radius: Option<f64>,
    /// Read this mesh (.off or .obj) instead of generating one; it must be a closed,
    /// consistently and outwardly oriented genus-0 surface.
    #[arg(long, conflicts_with = "nv")]
    pub input: Option<PathBuf>,
    /// With --input: reverse every triangle of a consistently but inward-oriented mesh
    /// instead of rejecting it.
    #[arg(long, requires = "input")]
    pub flip_inward: bool,
    /// Print the report as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the mesh to this file; the format follows the extension (.off or .obj).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write a LAMMPS data file of a cell on this mesh (stress-free at the mesh, every
    /// membrane term's topology: springs, bilayer viscosity bonds, triangles, dihedrals, the
    /// coupling partners and the reference positions for `fix property/atom d2_rbc_xref`), in a
    /// periodic box 8 µm wider than the cell, in the default model units (docs/deck.md).
    #[arg(long)]
    pub lammps_data: Option<PathBuf>,
    /// The cell model of --lammps-data.
    #[arg(long, value_enum, default_value_t = CellModelArg::TwoComponent, requires = "lammps_data")]
    pub model: CellModelArg,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CellModelArg {
    TwoComponent,
    OneComponent,
}

const UNITS_HELP: &str = "Units: all lengths are µm, areas µm², volumes µm³, angles degrees, for generated meshes \
and for meshes read with --input (a file's coordinates are taken to be µm). The biconcave shape is the \
Evans–Fung healthy cell, diameter 7.82 µm, area 134.1 µm², volume 94.1 µm³.";

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Shape {
    /// The Evans–Fung biconcave disc of a healthy red blood cell (D0 = 7.82 µm).
    Biconcave,
    /// A sphere of --radius µm.
    Sphere,
}

/// The JSON output: where the mesh came from plus its quality report.
#[derive(Serialize)]
struct JsonReport<'a> {
    source: String,
    #[serde(flatten)]
    report: &'a quality::QualityReport,
}

pub fn run(args: MeshArgs) -> anyhow::Result<()> {
    let (mesh, source) = obtain_mesh(&args)?;
    let report = quality::report(&mesh)?;
    if let Some(path) = &args.output {
        io::write(&mesh, path)?;
    }
    let data = match &args.lammps_data {
        Some(path) => Some((path, cell_data(&mesh, &source, &report, args.model)?)),
        None => None,
    };
    if let Some((path, text)) = &data {
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    // Written with `?` rather than `println!`, so a closed pipe (`| head`) is an error, not a panic.
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&JsonReport { source, report: &report })?)?;
    } else {
        write!(out, "{}", table(&source, &report))?;
        if let Some(path) = &args.output {
            writeln!(out, "wrote {}", path.display())?;
        }
        if let Some((path, _)) = &data {
            let kind = match args.model {
                CellModelArg::TwoComponent => "two-component",
                CellModelArg::OneComponent => "one-component",
            };
            writeln!(out, "wrote {} (LAMMPS data file of a {kind} cell; styles and coefficients: rbc gen, docs/deck.md)", path.display())?;
        }
    }
    Ok(())
}

/// The data file of a cell on `mesh`: the tank-treading scene (which holds every membrane
/// term) on this mesh, its fluid and walls left out, in a periodic box around the cell.
fn cell_data(mesh: &Mesh, source: &str, report: &quality::QualityReport, model: CellModelArg) -> anyhow::Result<String> {
    use crate::lammps::deck::{Deck, DeckOptions};
    use crate::scene::{check::without_fluid, spec::CellModel, Model, SourcedScene};
    let mut sourced = SourcedScene::load("tank-treading")?;
    let margin = 8.0;
    let size = report.bounding_box_um.map(|l| l + margin);
    sourced.source = "rbc mesh".into();
    let scene = &mut sourced.scene;
    scene.name = "cell".into();
    scene.description = "a cell on a user mesh, written by rbc mesh".into();
    scene.cell.nv = None;
    // The mesh itself is handed over in memory; the path only names it.
    scene.cell.mesh = Some(source.into());
    scene.cell.tilt = 0.0;
    scene.domain.size = size;
    if model == CellModelArg::OneComponent {
        scene.cell.model = CellModel::OneComponent;
        (scene.cell.coupling_stiffness, scene.cell.coupling_friction) = (None, None);
    }
    let mut cell = without_fluid(&Model::build_with_mesh(&sourced, mesh.clone())?);
    cell.sim_box = crate::engine::SimBox::new(crate::Vec3::zeros(), crate::Vec3::from(size), [true; 3])?;
    cell.initial.v.iter_mut().for_each(|v| *v = crate::Vec3::zeros());
    Ok(Deck::build(&cell, &DeckOptions::default())?.data)
}

fn obtain_mesh(args: &MeshArgs) -> anyhow::Result<(Mesh, String)> {
    if let Some(path) = &args.input {
        let options = io::ReadOptions { flip_inward: args.flip_inward };
        let mesh = io::read(path, &options).map_err(|e| match e {
            crate::mesh::MeshError::InFile { ref error, .. }
                if matches!(**error, crate::mesh::MeshError::InwardOrientation { .. }) =>
            {
                anyhow::Error::new(e).context("pass --flip-inward to reverse the triangles")
            }
            e => e.into(),
        })?;
        return Ok((mesh, path.display().to_string()));
    }
    let nv = args.nv.context("--nv or --input is required")?;
    crate::scene::budget::check_mesh(nv).map_err(anyhow::Error::msg)?;
    match args.shape {
        Shape::Biconcave => {
            if args.radius.is_some() {
                anyhow::bail!("--radius applies to --shape sphere only");
            }
            Ok((generate::biconcave_with_progress(nv, &mut generate::stderr_progress(nv))?, "biconcave (Evans–Fung, D0 = 7.82 µm)".into()))
        }
        Shape::Sphere => {
            let radius = args.radius.unwrap_or(generate::EvansFung::default().d0 / 2.0);
            Ok((generate::sphere(nv, radius)?, format!("sphere (radius {radius} µm)")))
        }
    }
}

/// The human-readable report, one quantity per line with its unit.
fn table(source: &str, r: &quality::QualityReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let stats = |s: &mut String, name: &str, unit: &str, q: &quality::Stats| {
        let _ = writeln!(
            s,
            "  {name:<22} min {:.4}  mean {:.4}  max {:.4}  std {:.4} {unit}  (min/mean {:.3}, max/mean {:.3}, spread {:.3})",
            q.min, q.mean, q.max, q.std, q.min / q.mean, q.max / q.mean, q.spread
        );
    };
    let _ = writeln!(s, "mesh: {source}");
    let _ = writeln!(s, "  {:<22} {}", "vertices", r.nv);
    let _ = writeln!(s, "  {:<22} {}", "triangles", r.triangles);
    let _ = writeln!(s, "  {:<22} {}", "edges", r.edges);
    let _ = writeln!(s, "  {:<22} {}", "Euler characteristic", r.euler_characteristic);
    let _ = writeln!(s, "  {:<22} {:.4} µm²", "area", r.area_um2);
    let _ = writeln!(s, "  {:<22} {:.4} µm³", "volume", r.volume_um3);
    let _ = writeln!(s, "  {:<22} {:.4}", "reduced volume", r.reduced_volume);
    let [bx, by, bz] = r.bounding_box_um;
    let _ = writeln!(s, "  {:<22} {bx:.4} × {by:.4} × {bz:.4} µm", "bounding box");
    stats(&mut s, "edge length", "µm", &r.edge_length_um);
    stats(&mut s, "triangle area", "µm²", &r.triangle_area_um2);
    let _ = writeln!(s, "  {:<22} min {:.2}°  max {:.2}°", "triangle angles", r.min_angle_deg, r.max_angle_deg);
    let _ = writeln!(s, "  {:<22} {}", "triangles < 30°", r.triangles_below_30_deg);
    let valence: Vec<String> = r.valence.iter().map(|(v, n)| format!("{v}: {n}")).collect();
    let _ = writeln!(s, "  {:<22} {}", "valence (count)", valence.join(", "));
    s
}
