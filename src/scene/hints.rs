//! What to try when a run stops: the hints the scene layer appends to an engine error, since
//! it knows the scene's fields and the engine and the kernels do not.

use super::model::CellParams;
use crate::engine::membrane::MembraneTerms;
use crate::engine::EngineError;
use crate::model::params::Repulsion;

/// The hint for `e`, the error that stopped a cell with `params` and `terms` ("" when there is
/// none; otherwise it starts with "; "). A fold names the fold limit it went beyond and, on a
/// compressively prestressed cell, what the docs say to change.
pub fn after(e: &EngineError, terms: &MembraneTerms, params: &CellParams) -> String {
    if !e.is_fold() {
        return String::new();
    }
    format!("{}{}", prestress(params), fold_limit(terms))
}

/// The same for an error known only by its text (LAMMPS's, from the plugin's dihedral style),
/// whose message already names the fold limit.
pub fn after_message(message: &str, params: &CellParams) -> &'static str {
    if message.contains("the membrane has folded") {
        prestress(params)
    } else {
        ""
    }
}

/// A compressive prestress several times the shear modulus pushes the cytoskeleton's vertices
/// along the surface wherever the mesh is irregular, and the bilayer, which has no shear
/// stiffness, folds under the coupling on a coarse mesh: at T̄ = −30 pN/µm the unswollen cell
/// folds at Nv = 200 and 500 and holds at Nv = 2000 (measured; −15 pN/µm holds at 500).
pub fn prestress(params: &CellParams) -> &'static str {
    match params.two().map(|p| p.cytoskeleton.repulsion) {
        Some(Repulsion::Area { tension }) if tension < 0.0 => {
            "; a compressive prestress folds the bilayer of a coarse mesh: use a finer mesh (cell.nv = 2000 holds at -30 pN/µm) or a smaller |cell.prestress|"
        }
        _ => "",
    }
}

/// Where the fold limit comes from, for a mesh whose triangles meet at wide angles at rest
/// (a tetrahedron, Nv = 12) rather than one that folded.
fn fold_limit(terms: &MembraneTerms) -> String {
    let degrees = (terms.fold_limit.to_degrees() * 1e6).round() / 1e6;
    format!(
        "; the fold limit is cell.fold_limit_deg = {degrees}: a valid coarse mesh whose neighbouring triangles meet at wider angles needs a larger one (up to 180, which turns the check off)"
    )
}
