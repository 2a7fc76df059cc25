//! Membrane forces in the engine: every term of a [`Membrane`] the scene switches on, each by
//! calling its kernel driver (no physics here).
//!
//! The term keeps its topology in *membrane ids* (the [`Membrane`]'s global particle ids; the
//! engine id of membrane particle `k` is `id_offset + k`). Each evaluation gathers the
//! membrane's unwrapped positions and velocities into arrays in membrane-id order, runs the
//! kernels on them into a local force array and adds that to the engine's forces through the
//! index map refreshed in [`Contribution::reordered`]. The kernels thus see one fixed order
//! whatever the engine's sorting and thread count, so the forces are independent of both
//! bitwise, and element numbers in errors are those of the [`Membrane`]'s arrays.
//!
//! The membrane's reference geometry (`l0`, `A0`, `V0`) must be in model units, like the
//! positions (scale the mesh before building the [`ReferenceShape`](crate::model::cell::ReferenceShape)).

use super::simulation::{Contribution, ForceContext};
use super::state::State;
use super::EngineError;
use crate::geom::Vec3;
use crate::kernels::coupling::dissipative::{self, Thermostat};
use crate::kernels::coupling::{self, elastic, Coupling as CouplingKernel, CouplingMap, Projections, Reaction};
use crate::kernels::spring::SpringRest;
use crate::kernels::viscosity::Viscosity;
use crate::kernels::{area, bending, repulsion, spring, viscosity, volume, KernelError, Tally};
use crate::mesh::Topology;
use crate::model::cell::{CellKind, Membrane, Network};
use crate::model::params::{OneComponent, Repulsion, TwoComponent};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Which membrane terms a scene evaluates. `Default` is the paper's models: everything on,
/// global area only where the model has it (one-component cells; two-component cells only
/// with `bilayer_ka`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MembraneTerms {
    /// WLC+POW springs (WLC only for the prestressed network) on the cytoskeleton or the
    /// one-component network.
    pub springs: bool,
    /// C/A on the cytoskeleton triangles; acts only for the prestressed network (S7).
    pub area_repulsion: bool,
    pub bending: bool,
    pub local_area: bool,
    pub global_area: bool,
    /// `ka` of a global area term on two-component bilayers (the paper has none: `None`).
    pub bilayer_ka: Option<f64>,
    pub volume: bool,
    pub coupling_elastic: bool,
    /// Damping, friction and random force of the connections.
    pub coupling_dissipative: bool,
    /// Connections break at `kbs d > σbs`.
    pub coupling_breaking: bool,
    pub coupling_reaction: Reaction,
    /// Membrane viscosity on the edges of every network.
    pub viscosity: bool,
    /// The bending term's fold limit (radians, `(0, π]`): adjacent bilayer normals further
    /// apart stop the run as a fold ([`bending::Bending::new`]).
    pub fold_limit: f64,
}

impl Default for MembraneTerms {
    fn default() -> Self {
        MembraneTerms {
            springs: true,
            area_repulsion: true,
            bending: true,
            local_area: true,
            global_area: true,
            bilayer_ka: None,
            volume: true,
            coupling_elastic: true,
            coupling_dissipative: true,
            coupling_breaking: true,
            coupling_reaction: Reaction::Exact,
            viscosity: true,
            fold_limit: bending::Bending::DEFAULT_FOLD_LIMIT,
        }
    }
}

impl MembraneTerms {
    /// Everything off; switch terms on one by one.
    pub fn none() -> MembraneTerms {
        MembraneTerms {
            springs: false,
            area_repulsion: false,
            bending: false,
            local_area: false,
            global_area: false,
            bilayer_ka: None,
            volume: false,
            coupling_elastic: false,
            coupling_dissipative: false,
            coupling_breaking: false,
            coupling_reaction: Reaction::Exact,
            viscosity: false,
            fold_limit: bending::Bending::DEFAULT_FOLD_LIMIT,
        }
    }
}

/// Energies of the latest evaluation per term (model units), and each cell's current area
/// and enclosed volume (bilayer or single network), for thermo output.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MembraneReport {
    pub step: u64,
    pub springs: f64,
    pub area_repulsion: f64,
    pub bending: f64,
    pub local_area: f64,
    pub global_area: f64,
    pub volume: f64,
    pub coupling: f64,
    pub cell_area: Vec<f64>,
    pub cell_volume: Vec<f64>,
    /// Connections broken so far, all cells.
    pub broken_connections: usize,
}

impl MembraneReport {
    pub fn total_energy(&self) -> f64 {
        self.springs + self.area_repulsion + self.bending + self.local_area + self.global_area + self.volume + self.coupling
    }
}

/// Parameters of one network kind, resolved to kernel parameters.
struct SpringSet {
    law: spring::WlcPow,
    edges: Vec<[u32; 2]>,
    rest: Vec<SpringRest>,
    /// C per cytoskeleton triangle for the prestressed network; empty for WLC+POW.
    c_over_a: Vec<f64>,
    triangles: Vec<[u32; 3]>,
}

/// Bilayer-like terms of one network (bilayer or one-component network).
struct SurfaceSet {
    bending: bending::Bending,
    dihedrals: Vec<[u32; 4]>,
    faces: Vec<[u32; 2]>,
    local: area::LocalArea,
    global: Option<area::GlobalArea>,
    volume: volume::Volume,
    triangles: Vec<[u32; 3]>,
    triangle_a0: Vec<f64>,
    triangle_cell: Vec<u32>,
}

struct CouplingSet {
    kernel: CouplingKernel,
    cbs: f64,
    fbs: f64,
    kbt: f64,
    /// One map per cell (indices are membrane ids).
    maps: Vec<CouplingMap>,
    broken: Vec<Vec<bool>>,
    /// Each connection's search centre, moved by the search as the cytoskeleton slips.
    centres: Vec<Vec<u32>>,
    /// Scratch of the combined coupling driver.
    work: Projections,
}

/// The membrane force term (see the module docs).
pub struct MembraneForces {
    terms: MembraneTerms,
    id_offset: u32,
    nparticles: usize,
    area0: Vec<f64>,
    volume0: Vec<f64>,
    springs: Vec<SpringSet>,
    surfaces: Vec<SurfaceSet>,
    viscous: Vec<(Viscosity, Vec<[u32; 2]>)>,
    coupling: Option<CouplingSet>,
    /// Engine index of each membrane particle.
    index: Vec<u32>,
    ids: Vec<u32>,
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    f: Vec<Vec3>,
    /// The membrane viscosity's forces, computed beside the other terms (on a second thread
    /// when there is one) and added after them, in that order whatever the thread count.
    f_viscous: Vec<Vec3>,
    cell_energy: Vec<f64>,
    report: Arc<Mutex<MembraneReport>>,
    /// Each cell's reference `V0`, which [`MembraneForces::set_volume_ratio`] scales.
    reference_volume0: Vec<f64>,
}

fn kernel_error(term: &str, step: u64) -> impl Fn(KernelError) -> EngineError + '_ {
    move |source| EngineError::Kernel { term: term.to_string(), step, source }
}

fn setup_error(source: KernelError) -> EngineError {
    EngineError::Kernel { term: "membrane setup".to_string(), step: 0, source }
}

/// The faces `(a, b, c)`, `(d, c, b)` of each dihedral, as triangle numbers of `network`.
fn dihedral_faces(network: &Network) -> Result<Vec<[u32; 2]>, EngineError> {
    let key = |t: &[u32; 3]| {
        let mut k = *t;
        k.sort_unstable();
        k
    };
    let by_vertices: HashMap<[u32; 3], u32> = network.triangles.iter().enumerate().map(|(t, tri)| (key(tri), t as u32)).collect();
    network
        .dihedrals
        .iter()
        .enumerate()
        .map(|(k, &[a, b, c, d])| {
            let find = |tri: [u32; 3]| {
                by_vertices.get(&key(&tri)).copied().ok_or_else(|| {
                    EngineError::BadParameter(format!("dihedral {k} face {tri:?} is not a triangle of its network"))
                })
            };
            Ok([find([a, b, c])?, find([d, c, b])?])
        })
        .collect()
}

/// Reference perimeter of each triangle from the network's edge lengths `l0`.
fn triangle_perimeters(network: &Network) -> Result<Vec<f64>, EngineError> {
    let l0: HashMap<(u32, u32), f64> =
        network.edges.iter().zip(&network.edge_l0).map(|(&[a, b], &l)| ((a.min(b), a.max(b)), l)).collect();
    network
        .triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            (0..3).try_fold(0.0, |sum, k| {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                l0.get(&(a.min(b), a.max(b)))
                    .map(|l| sum + l)
                    .ok_or_else(|| EngineError::BadParameter(format!("triangle {t} edge {a}-{b} has no reference length")))
            })
        })
        .collect()
}

impl MembraneForces {
    /// The term for `membrane` whose particle `k` has engine id `id_offset + k`, with the
    /// derived parameters of each cell kind present (`two` for two-component cells, `one` for
    /// one-component cells) and the switches `terms`.
    pub fn new(
        membrane: &Membrane,
        two: Option<&TwoComponent>,
        one: Option<&OneComponent>,
        terms: MembraneTerms,
        id_offset: u32,
    ) -> Result<MembraneForces, EngineError> {
        let has = |kind| membrane.cells.iter().any(|c| c.kind == kind);
        let need = |present: bool, what: &str| {
            if present {
                Ok(())
            } else {
                Err(EngineError::BadParameter(format!("the membrane has {what} cells but no {what} parameters")))
            }
        };
        if has(CellKind::TwoComponent) {
            need(two.is_some(), "two-component")?;
        }
        if has(CellKind::OneComponent) {
            need(one.is_some(), "one-component")?;
        }
        let nparticles = membrane.positions.len();
        if id_offset as u64 + nparticles as u64 > u32::MAX as u64 {
            return Err(EngineError::BadParameter(format!("{nparticles} membrane particles from id {id_offset} overflow u32")));
        }
        let mut springs = Vec::new();
        let mut surfaces = Vec::new();
        let mut viscous = Vec::new();
        let mut coupling = None;
        let surface = |network: &Network, kb: f64, kl: f64, ka: Option<f64>, kv: f64| -> Result<SurfaceSet, EngineError> {
            Ok(SurfaceSet {
                bending: bending::Bending::new(kb, 0.0, terms.fold_limit).map_err(setup_error)?,
                dihedrals: network.dihedrals.clone(),
                faces: dihedral_faces(network)?,
                local: area::LocalArea::new(kl).map_err(setup_error)?,
                global: ka.map(area::GlobalArea::new).transpose().map_err(setup_error)?,
                volume: volume::Volume::new(kv).map_err(setup_error)?,
                triangles: network.triangles.clone(),
                triangle_a0: network.triangle_a0.clone(),
                triangle_cell: network.triangle_cell.clone(),
            })
        };
        let spring_set = |network: &Network, law: &crate::model::params::SpringNetwork| -> Result<SpringSet, EngineError> {
            let c_over_a = match law.repulsion {
                Repulsion::Power => Vec::new(),
                Repulsion::Area { .. } => triangle_perimeters(network)?
                    .iter()
                    .zip(&network.triangle_a0)
                    .map(|(&p, &a)| law.repulsion_constant(p, a))
                    .collect::<Result<_, _>>()
                    .map_err(|e| EngineError::BadParameter(format!("C/A: {e}")))?,
            };
            Ok(SpringSet {
                law: law.law,
                edges: network.edges.clone(),
                rest: network.edge_l0.iter().map(|&l0| law.spring_rest(l0)).collect(),
                c_over_a,
                triangles: network.triangles.clone(),
            })
        };
        if let Some(p) = two.filter(|_| has(CellKind::TwoComponent)) {
            springs.push(spring_set(&membrane.cytoskeleton, &p.cytoskeleton)?);
            surfaces.push(surface(&membrane.bilayer, p.kb, p.kl, terms.bilayer_ka, p.kv)?);
            for (visc, network) in [(&p.cytoskeleton_viscosity, &membrane.cytoskeleton), (&p.bilayer_viscosity, &membrane.bilayer)] {
                viscous.push((visc.kernel(p.kbt).map_err(setup_error)?, network.edges.clone()));
            }
            let mut maps = Vec::new();
            let mut broken = Vec::new();
            let mut centres = Vec::new();
            for cell in membrane.cells.iter().filter(|c| c.kind == CellKind::TwoComponent) {
                let local: Vec<[u32; 3]> =
                    membrane.bilayer.triangles[cell.triangles.clone()].iter().map(|t| t.map(|v| v - cell.first)).collect();
                let topo = Topology::build(cell.nv as usize, &local)
                    .map_err(|e| EngineError::BadParameter(format!("cell {} bilayer: {e}", cell.molecule - 1)))?;
                let map = CouplingMap::for_cell(&local, &topo, cell.first, cell.first + cell.nv).map_err(setup_error)?;
                centres.push(map.initial_centres());
                maps.push(map);
                broken.push(vec![false; cell.nv as usize]);
            }
            let c = &p.coupling;
            let kernel = CouplingKernel {
                kbs: c.kbs,
                d0: 0.0,
                sigma_bs: terms.coupling_breaking.then_some(c.sigma_bs),
                reaction: terms.coupling_reaction,
            };
            kernel.validate().map_err(setup_error)?;
            coupling =
                Some(CouplingSet { kernel, cbs: c.cbs, fbs: c.fbs, kbt: p.kbt, maps, broken, centres, work: Projections::new() });
        }
        if let Some(p) = one.filter(|_| has(CellKind::OneComponent)) {
            springs.push(spring_set(&membrane.combined, &p.network)?);
            surfaces.push(surface(&membrane.combined, p.kb, p.kd, Some(p.ka), p.kv)?);
            viscous.push((p.viscosity.kernel(p.kbt).map_err(setup_error)?, membrane.combined.edges.clone()));
        }
        let ncells = membrane.cells.len();
        let report = MembraneReport { cell_area: vec![0.0; ncells], cell_volume: vec![0.0; ncells], ..Default::default() };
        Ok(MembraneForces {
            terms,
            id_offset,
            nparticles,
            area0: membrane.cells.iter().map(|c| c.area0).collect(),
            volume0: membrane.cells.iter().map(|c| c.volume0).collect(),
            springs,
            surfaces,
            viscous,
            coupling,
            index: Vec::new(),
            ids: (0..nparticles as u32).map(|k| k + id_offset).collect(),
            x: vec![Vec3::zeros(); nparticles],
            v: vec![Vec3::zeros(); nparticles],
            f: vec![Vec3::zeros(); nparticles],
            f_viscous: vec![Vec3::zeros(); nparticles],
            cell_energy: vec![0.0; ncells],
            report: Arc::new(Mutex::new(report)),
            reference_volume0: membrane.cells.iter().map(|c| c.volume0).collect(),
        })
    }

    /// A handle on the energies, areas and volumes of the latest evaluation; it stays valid
    /// after the term is handed to the simulation.
    pub fn report(&self) -> Arc<Mutex<MembraneReport>> {
        Arc::clone(&self.report)
    }

    /// Evaluates every switched-on term on membrane-id-ordered `x` and `v` into `self.f`: the
    /// membrane viscosity (the costliest term) beside all the others, then added to them.
    fn evaluate(&mut self, step: u64, dt: f64, seed: u32) -> Result<(Tally, MembraneReport), EngineError> {
        let (viscous, others) = rayon::join(
            || {
                let f = &mut self.f_viscous;
                f.iter_mut().for_each(|fk| *fk = Vec3::zeros());
                let mut tally = Tally::default();
                if self.terms.viscosity {
                    for (p, edges) in &self.viscous {
                        tally += viscosity::accumulate(p, edges, &self.x, &self.v, &self.ids, seed, step, dt, f)
                            .map_err(kernel_error("membrane viscosity", step))?;
                    }
                }
                Ok::<Tally, EngineError>(tally)
            },
            || Self::evaluate_elastic_and_coupling(
                self.terms,
                (&self.x, &self.v, &self.ids, &mut self.f),
                (&self.springs, &self.surfaces, &mut self.coupling),
                (&self.area0, &self.volume0, &mut self.cell_energy),
                (step, dt, seed),
            ),
        );
        let (mut tally, report) = others?;
        tally += viscous?;
        if self.terms.viscosity {
            self.f.iter_mut().zip(&self.f_viscous).for_each(|(f, fv)| *f += fv);
        }
        Ok((tally, report))
    }

    /// Every term but the membrane viscosity, into `f`.
    #[allow(clippy::type_complexity)]
    fn evaluate_elastic_and_coupling(
        t: MembraneTerms,
        (x, v, ids, f): (&[Vec3], &[Vec3], &[u32], &mut Vec<Vec3>),
        (springs, surfaces, coupling): (&[SpringSet], &[SurfaceSet], &mut Option<CouplingSet>),
        (area0, volume0, cell_energy): (&[f64], &[f64], &mut Vec<f64>),
        (step, dt, seed): (u64, f64, u32),
    ) -> Result<(Tally, MembraneReport), EngineError> {
        f.iter_mut().for_each(|fk| *fk = Vec3::zeros());
        let mut tally = Tally::default();
        let ncells = area0.len();
        let mut report = MembraneReport { step, cell_area: vec![0.0; ncells], cell_volume: vec![0.0; ncells], ..Default::default() };
        for s in springs {
            if t.springs {
                let tl = spring::accumulate(&s.law, &s.edges, &s.rest, x, f).map_err(kernel_error("springs", step))?;
                report.springs += tl.energy;
                tally += tl;
            }
            if t.area_repulsion && !s.c_over_a.is_empty() {
                let strength = repulsion::Strength::PerTriangle(&s.c_over_a);
                let tl = repulsion::accumulate(&strength, &s.triangles, x, f).map_err(kernel_error("C/A", step))?;
                report.area_repulsion += tl.energy;
                tally += tl;
            }
        }
        for s in surfaces {
            // Phase 1 of the per-cell terms; both networks write disjoint cells.
            area::totals(&s.triangles, &s.triangle_cell, x, &mut report.cell_area).map_err(kernel_error("area", step))?;
            volume::totals(&s.triangles, &s.triangle_cell, x, &mut report.cell_volume).map_err(kernel_error("volume", step))?;
        }
        for s in surfaces {
            if t.bending {
                let tl = bending::accumulate(&s.bending, &s.dihedrals, &s.faces, x, f).map_err(kernel_error("bending", step))?;
                report.bending += tl.energy;
                tally += tl;
            }
            if t.local_area {
                let tl = area::accumulate_local(&s.local, &s.triangles, &s.triangle_a0, x, f)
                    .map_err(kernel_error("local area", step))?;
                report.local_area += tl.energy;
                tally += tl;
            }
            if let Some(global) = s.global.as_ref().filter(|_| t.global_area) {
                cell_energy.iter_mut().for_each(|e| *e = 0.0);
                tally += area::accumulate_global(
                    global,
                    &s.triangles,
                    &s.triangle_cell,
                    &report.cell_area,
                    area0,
                    x,
                    f,
                    cell_energy,
                )
                .map_err(kernel_error("global area", step))?;
                let e = cells_of(&s.triangle_cell, cell_energy);
                report.global_area += e;
                tally.energy += e;
            }
            if t.volume {
                cell_energy.iter_mut().for_each(|e| *e = 0.0);
                tally += volume::accumulate(
                    &s.volume,
                    &s.triangles,
                    &s.triangle_cell,
                    &report.cell_volume,
                    volume0,
                    x,
                    f,
                    cell_energy,
                )
                .map_err(kernel_error("volume", step))?;
                let e = cells_of(&s.triangle_cell, cell_energy);
                report.volume += e;
                tally.energy += e;
            }
        }
        if let Some(c) = coupling {
            let th = Thermostat { cbs: c.cbs, fbs: c.fbs, kbt: c.kbt, dt, seed };
            for ((map, broken), centres) in c.maps.iter().zip(&mut c.broken).zip(&mut c.centres) {
                match (t.coupling_elastic, t.coupling_dissipative) {
                    // Both from one search (bitwise the two drivers called in turn).
                    (true, true) => {
                        let out = coupling::accumulate(&c.kernel, &th, map, x, v, ids, step, broken, centres, &mut c.work, f)
                            .map_err(kernel_error("coupling", step))?;
                        report.coupling += out.elastic.tally.energy;
                        tally += out.elastic.tally;
                        tally += out.dissipative;
                    }
                    (true, false) => {
                        let out =
                            elastic::accumulate(&c.kernel, map, x, broken, centres, f).map_err(kernel_error("coupling", step))?;
                        report.coupling += out.tally.energy;
                        tally += out.tally;
                    }
                    (false, true) => {
                        tally += dissipative::accumulate(&c.kernel, &th, map, x, v, ids, step, broken, centres, f)
                            .map_err(kernel_error("coupling friction", step))?;
                    }
                    (false, false) => {}
                }
                report.broken_connections += broken.iter().filter(|&&b| b).count();
            }
        }
        Ok((tally, report))
    }
}

/// Energy of the cells that own at least one of `triangle_cell` (each cell once).
fn cells_of(triangle_cell: &[u32], cell_energy: &[f64]) -> f64 {
    let mut seen = vec![false; cell_energy.len()];
    triangle_cell.iter().for_each(|&c| seen[c as usize] = true);
    cell_energy.iter().zip(&seen).filter(|(_, &s)| s).map(|(e, _)| e).sum()
}

impl Contribution for MembraneForces {
    fn name(&self) -> &str {
        "membrane"
    }

    fn reordered(&mut self, state: &State) {
        let map = state.index_of_ids();
        self.index = (0..self.nparticles as u32)
            .map(|k| map.get((k + self.id_offset) as usize).copied().unwrap_or(u32::MAX))
            .collect();
    }

    fn add_forces(&mut self, ctx: &ForceContext, f: &mut [Vec3]) -> Result<Tally, EngineError> {
        if let Some(k) = self.index.iter().position(|&i| i == u32::MAX) {
            return Err(EngineError::BadState(format!("membrane particle id {} is not in the state", k as u32 + self.id_offset)));
        }
        for (k, &i) in self.index.iter().enumerate() {
            self.x[k] = ctx.state.unwrapped(ctx.sim_box, i as usize);
            self.v[k] = ctx.v[i as usize];
        }
        let (tally, report) = self.evaluate(ctx.step, ctx.dt, ctx.seed).map_err(|e| e.with_atom_ids(self.id_offset))?;
        for (k, &i) in self.index.iter().enumerate() {
            f[i as usize] += self.f[k];
        }
        *self.report.lock().unwrap_or_else(|e| e.into_inner()) = report;
        Ok(tally)
    }
}

impl MembraneForces {
    /// Sets every cell's target volume to `ratio` times its reference `V0` (the hypotonic
    /// swelling of the micropipette scene, raised stage by stage); 1 restores `V0`. Acts from
    /// the next force evaluation on.
    pub fn set_volume_ratio(&mut self, ratio: f64) -> Result<(), EngineError> {
        if !(ratio.is_finite() && ratio > 0.0) {
            return Err(EngineError::BadParameter(format!("target volume ratio V/V0 = {ratio} must be positive and finite")));
        }
        self.volume0 = self.reference_volume0.iter().map(|v0| v0 * ratio).collect();
        Ok(())
    }
}
