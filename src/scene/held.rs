//! The membrane vertices a scene holds fixed: the adhering cell's lowest vertices
//! (fluctuations) and the channel-flow attachment (a line between two points or a disc).

use super::spec::{Attachment, Experiment};
use crate::model::cell::{CellKind, Membrane};

/// Vertices a disc attachment must hold: fewer do not resolve a disc (one vertex is a point).
pub const MIN_DISC_VERTICES: usize = 3;

/// Membrane ids whose mesh vertex is among those of the experiment's held set. The adhering
/// cell (fluctuations) is held in both networks; the channel-flow attachment holds the bilayer
/// only (docs/scenes.md, dynamic scenes: the substrate binds the bilayer, and the dragged cytoskeleton
/// pulls away from it through the breakable connections).
/// An attachment that does not fit the cell's contact with the wall is an error naming its field.
pub fn held_vertices(
    experiment: &Experiment,
    membrane: &Membrane,
    kind: CellKind,
    per_um: f64,
    area: f64,
) -> Result<Vec<u32>, (&'static str, String)> {
    let nv = match kind {
        CellKind::TwoComponent => membrane.positions.len() / 2,
        CellKind::OneComponent => membrane.positions.len(),
    };
    let x = &membrane.positions[..nv];
    let mut by_height: Vec<usize> = (0..nv).collect();
    by_height.sort_by(|&a, &b| x[a].z.total_cmp(&x[b].z).then(a.cmp(&b)));
    let vertices: Vec<usize> = match experiment {
        Experiment::Fluctuations { fixed_fraction, .. } => {
            let n = ((fixed_fraction * nv as f64).round() as usize).clamp(1, nv);
            by_height[..n].to_vec()
        }
        Experiment::ChannelFlow { attachment, .. } => {
            let bottom = x[by_height[0]];
            // Candidates: the vertices of the lowest layer (within a fifth of a µm of the bottom).
            let low: Vec<usize> = by_height.iter().copied().take_while(|&k| x[k].z - bottom.z < 0.2 * per_um).collect();
            // The attachment sits on the upstream (−x) side of the contact ring, so the flow
            // (+x) drags the cell downstream of it.
            let anchor = *low.iter().min_by(|&&a, &&b| x[a].x.total_cmp(&x[b].x).then(a.cmp(&b))).unwrap();
            let distance = |k: usize| (x[k] - x[anchor]).norm();
            // The farthest the attachment can reach within the contact layer, plus one mean
            // edge of slack for the vertex nearest its end.
            let span = low.iter().map(|&k| distance(k)).fold(0.0, f64::max);
            let edge = span / (low.len() as f64).sqrt().max(1.0);
            let reach_um = (span + edge) / per_um;
            match attachment {
                Attachment::Line { length } if *length > reach_um => {
                    return Err(("experiment.attachment.length", format!(
                        "{length} µm is longer than the cell's contact with the wall, which spans {:.3} µm from the upstream anchor: the far end would not be held where asked",
                        span / per_um
                    )))
                }
                Attachment::Disc { diameter } if diameter / 2.0 > reach_um => {
                    return Err(("experiment.attachment.diameter", format!(
                        "{diameter} µm is wider than the cell's contact with the wall, which spans {:.3} µm from the upstream anchor",
                        span / per_um
                    )))
                }
                Attachment::Line { length } => {
                    let l = length * per_um;
                    let other = *low
                        .iter()
                        .filter(|&&k| k != anchor)
                        .min_by(|&&a, &&b| (distance(a) - l).abs().total_cmp(&(distance(b) - l).abs()).then(a.cmp(&b)))
                        .unwrap_or(&anchor);
                    let mut ends = vec![anchor, other];
                    ends.dedup();
                    ends
                }
                Attachment::Disc { diameter } => {
                    // The bottom is nearly flat here, so the distance in space is the distance on
                    // the surface to well under the vertex spacing.
                    let disc: Vec<usize> = low.iter().copied().filter(|&k| distance(k) <= diameter * per_um / 2.0).collect();
                    if disc.len() < MIN_DISC_VERTICES {
                        let spacing = (area / nv as f64).sqrt() / per_um;
                        return Err(("experiment.attachment.diameter", format!(
                            "a disc of {diameter} µm holds {} vertex(es) at Nv = {nv} (vertex spacing about {spacing:.2} µm); \
                             at least {MIN_DISC_VERTICES} resolve it: raise cell.nv to about {:.0} or widen the disc",
                            disc.len(),
                            nv as f64 * (MIN_DISC_VERTICES as f64 * spacing * spacing) / (std::f64::consts::PI * diameter * diameter / 4.0)
                        )));
                    }
                    disc
                }
            }
        }
        _ => Vec::new(),
    };
    let mut ids: Vec<u32> = vertices.iter().map(|&k| k as u32).collect();
    if kind == CellKind::TwoComponent && matches!(experiment, Experiment::Fluctuations { .. }) {
        ids.extend(vertices.iter().map(|&k| (k + nv) as u32));
    }
    ids.sort_unstable();
    ids.dedup();
    Ok(ids)
}
