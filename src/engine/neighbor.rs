//! Neighbour search: a cell grid, particles sorted by cell, and Verlet half lists with a skin.
//!
//! **Cells.** Each dimension is cut into `n ≥ 1` cells no shorter than the list cutoff
//! `rc + skin`, so every pair within the cutoff lies in cells at most one apart in the
//! *unwrapped* cell lattice. Periodic dimensions are searched through images: an offset `o` from
//! cell `c` reaches cell `(c + o) mod n` shifted by `⌊(c + o)/n⌋` box lengths. With `n ≥ 3` the
//! offsets −1, 0, +1 reach three distinct cells; with `n = 2` the offsets ±1 reach the same cell
//! through two different images, and with `n = 1` the cell itself through its images (a
//! particle can then meet its own image, as it does in LAMMPS when the box is shorter than
//! the cutoff). A box shorter than the list cutoff uses offsets up to `⌈(rc + skin)/len⌉`.
//! Each interaction (pair and image) is found exactly once: the half stencil keeps the offsets
//! that are lexicographically positive in (z, y, x), plus `j > i` within a cell.
//!
//! **Sorting.** Every rebuild wraps positions into the box and sorts the particles by cell
//! (z slowest) and within a cell by x, so a cell's particles are contiguous, neighbours are
//! close in memory and a row of cells along x is sorted by x. A z-layer of cells is then a
//! contiguous range of indices, which is what the force summation's decomposition builds on
//! (see [`super::forces`]).
//!
//! **Lists.** For particle `i` of z-layer `a` the list holds first the neighbours in layer `a`
//! (offsets with `oz = 0`), then those in the next layer `(a + 1) mod nz` (`oz > 0`); each
//! entry is the neighbour's index and an image code. The list is rebuilt when some particle
//! has moved more than skin/2 since the last build (LAMMPS's `neigh_modify check yes`).

use super::boxes::SimBox;
use super::state::State;
use super::EngineError;
use crate::geom::Vec3;
use rayon::prelude::*;

/// The cells of one box at one list cutoff.
#[derive(Debug, Clone)]
pub struct CellGrid {
    n: [usize; 3],
    inv_cell: Vec3,
    lo: Vec3,
    periodic: [bool; 3],
    /// Largest offset searched per dimension (1 unless a periodic box is shorter than the cutoff).
    reach: [i64; 3],
    /// Shift vector of each image code.
    shifts: Vec<Vec3>,
}

/// Image codes are `u16`; a box so small that more images are needed is rejected.
const MAX_IMAGE_CODES: usize = 1 << 16;

impl CellGrid {
    pub fn new(sim_box: &SimBox, list_cutoff: f64) -> Result<CellGrid, EngineError> {
        if !(list_cutoff.is_finite() && list_cutoff > 0.0) {
            return Err(EngineError::BadBox(format!("neighbour list cutoff {list_cutoff} must be positive and finite")));
        }
        let len = sim_box.len();
        // The margin keeps cells strictly longer than the cutoff, so a position rounded onto a
        // cell face can never put a pair within the cutoff two cells apart.
        let min_cell = list_cutoff * (1.0 + 1e-9);
        let mut n = [1usize; 3];
        let mut reach = [1i64; 3];
        for d in 0..3 {
            n[d] = ((len[d] / min_cell).floor() as usize).max(1);
            // The z-layers are the tasks of the parallel force pass: an even count shares
            // evenly between two threads (15 layers would leave one thread idle 1/16 of the
            // time) at the price of slightly longer cells.
            if d == 2 && n[d] > 2 && n[d] % 2 == 1 {
                n[d] -= 1;
            }
            if sim_box.periodic()[d] && n[d] == 1 {
                reach[d] = (min_cell / len[d]).ceil() as i64;
            }
        }
        let span: Vec<usize> = (0..3).map(|d| if sim_box.periodic()[d] { 2 * reach[d] as usize + 1 } else { 1 }).collect();
        let codes = span[0] * span[1] * span[2];
        if codes > MAX_IMAGE_CODES {
            return Err(EngineError::BadBox(format!(
                "box {len:?} is so much smaller than the list cutoff {list_cutoff} that {codes} periodic images would be searched"
            )));
        }
        let mut shifts = Vec::with_capacity(codes);
        for code in 0..codes {
            let s = [code % span[0], (code / span[0]) % span[1], code / (span[0] * span[1])];
            let mut shift = Vec3::zeros();
            for d in 0..3 {
                shift[d] = (s[d] as f64 - (span[d] / 2) as f64) * len[d];
            }
            shifts.push(shift);
        }
        let inv_cell = Vec3::new(n[0] as f64 / len.x, n[1] as f64 / len.y, n[2] as f64 / len.z);
        Ok(CellGrid { n, inv_cell, lo: sim_box.lo(), periodic: sim_box.periodic(), reach, shifts })
    }

    /// Cells per dimension.
    pub fn cells(&self) -> [usize; 3] {
        self.n
    }

    pub fn count(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// The linear cell index (x fastest) of a position. Positions outside a non-periodic
    /// extent go to the nearest boundary cell, which keeps cells of neighbours at most one
    /// apart.
    #[inline]
    pub fn cell_of(&self, x: &Vec3) -> usize {
        let mut c = [0usize; 3];
        for d in 0..3 {
            let t = ((x[d] - self.lo[d]) * self.inv_cell[d]).floor();
            c[d] = t.clamp(0.0, (self.n[d] - 1) as f64) as usize;
        }
        c[0] + self.n[0] * (c[1] + self.n[1] * c[2])
    }

    /// The shift vector of an image code.
    #[inline]
    pub fn shift(&self, code: u16) -> Vec3 {
        self.shifts[code as usize]
    }

    /// The cell reached from cell `c` (per-dimension indices) by offset `o`, with its image
    /// code; `None` beyond a non-periodic face.
    fn neighbour(&self, c: [usize; 3], o: [i64; 3]) -> Option<(usize, u16)> {
        let mut cell = [0usize; 3];
        let mut code = 0usize;
        let mut stride = 1usize;
        for d in 0..3 {
            let t = c[d] as i64 + o[d];
            let n = self.n[d] as i64;
            if self.periodic[d] {
                let span = 2 * self.reach[d] + 1;
                cell[d] = t.rem_euclid(n) as usize;
                code += (t.div_euclid(n) + self.reach[d]) as usize * stride;
                stride *= span as usize;
            } else {
                if t < 0 || t >= n {
                    return None;
                }
                cell[d] = t as usize;
            }
        }
        Some((cell[0] + self.n[0] * (cell[1] + self.n[1] * cell[2]), code as u16))
    }

    /// The half stencil of cell `c` as runs of consecutive cells (contiguous particles) with
    /// one image code each: `same_layer` gets the cells with `oz = 0`, starting with `c` itself
    /// (whose particles before and including `i` the caller skips), `next_layer` those with
    /// `oz > 0`.
    fn half_stencil(&self, c: [usize; 3], same_layer: &mut Vec<Run>, next_layer: &mut Vec<Run>) {
        same_layer.clear();
        next_layer.clear();
        let [mx, my, mz] = self.reach;
        for ox in 0..=mx {
            push_run(same_layer, self.neighbour(c, [ox, 0, 0]), self.n[0]);
        }
        for oy in 1..=my {
            for ox in -mx..=mx {
                push_run(same_layer, self.neighbour(c, [ox, oy, 0]), self.n[0]);
            }
        }
        for oz in 1..=mz {
            for oy in -my..=my {
                for ox in -mx..=mx {
                    push_run(next_layer, self.neighbour(c, [ox, oy, oz]), self.n[0]);
                }
            }
        }
    }
}

/// Consecutive cells `first..=last` reached with one image code.
#[derive(Debug, Clone, Copy)]
struct Run {
    first: usize,
    last: usize,
    code: u16,
}

/// Appends a cell to the runs, extending the last run when the cell follows it in its row of
/// `nx` cells with the same image (the x-neighbours of an interior cell are one run, whose
/// particles are then sorted by x).
fn push_run(runs: &mut Vec<Run>, cell: Option<(usize, u16)>, nx: usize) {
    let Some((cell, code)) = cell else { return };
    match runs.last_mut() {
        Some(run) if run.code == code && run.last + 1 == cell && run.last / nx == cell / nx => run.last = cell,
        _ => runs.push(Run { first: cell, last: cell, code }),
    }
}

/// The neighbours of the particles of one z-layer of cells.
#[derive(Debug, Clone, Default)]
pub struct Layer {
    /// The layer's particles are indices `start..end`.
    pub start: usize,
    pub end: usize,
    /// Per particle `k` of the layer: its same-layer neighbours are entries
    /// `offsets[2k]..offsets[2k+1]`, its next-layer neighbours `offsets[2k+1]..offsets[2k+2]`.
    pub offsets: Vec<u32>,
    /// Neighbour indices.
    pub neighbours: Vec<u32>,
    /// Image code of each entry ([`CellGrid::shift`]).
    pub images: Vec<u16>,
}

/// Verlet half lists over a cell grid, rebuilt when a particle has moved more than skin/2.
#[derive(Debug, Clone)]
pub struct NeighborList {
    grid: CellGrid,
    skin: f64,
    list_cutoff: f64,
    cell_start: Vec<usize>,
    layers: Vec<Layer>,
    x_at_build: Vec<Vec3>,
    builds: u64,
    /// `listed[ti * ntypes + tj]`: whether pairs of these types are listed at all (all when
    /// empty). Types that never interact stay out of the lists: a dense membrane's own pairs
    /// would otherwise outnumber the fluid's many times over.
    listed: Vec<bool>,
    ntypes: usize,
    /// The box, for [`Self::needs_rebuild`] when no pair is listed.
    lo: Vec3,
    hi: Vec3,
    periodic: [bool; 3],
}

impl NeighborList {
    /// Lists for pairs within `cutoff` (the largest interaction cutoff) with a `skin ≥ 0`.
    pub fn new(sim_box: &SimBox, cutoff: f64, skin: f64) -> Result<NeighborList, EngineError> {
        if !(skin.is_finite() && skin >= 0.0) {
            return Err(EngineError::BadBox(format!("neighbour skin {skin} must be finite and ≥ 0")));
        }
        let list_cutoff = cutoff + skin;
        let grid = CellGrid::new(sim_box, list_cutoff)?;
        Ok(NeighborList {
            grid,
            skin,
            list_cutoff,
            cell_start: Vec::new(),
            layers: Vec::new(),
            x_at_build: Vec::new(),
            builds: 0,
            listed: Vec::new(),
            ntypes: 0,
            lo: sim_box.lo(),
            hi: sim_box.hi(),
            periodic: sim_box.periodic(),
        })
    }

    /// Lists only the pairs of types `(ti, tj)` with `listed[ti * ntypes + tj]` (a symmetric
    /// table), from the next build on.
    pub fn restrict_to(&mut self, listed: Vec<bool>, ntypes: usize) -> Result<(), EngineError> {
        if listed.len() != ntypes * ntypes || (0..ntypes).any(|i| (0..ntypes).any(|j| listed[i * ntypes + j] != listed[j * ntypes + i])) {
            return Err(EngineError::BadParameter(format!("a listed-pairs table must be symmetric, {ntypes} × {ntypes}")));
        }
        (self.listed, self.ntypes) = (listed, ntypes);
        Ok(())
    }

    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    pub fn skin(&self) -> f64 {
        self.skin
    }

    pub fn list_cutoff(&self) -> f64 {
        self.list_cutoff
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The z-layers, in index order; together they cover every particle once.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Index of the layer that receives a layer's next-layer entries, `None` beyond a
    /// non-periodic top face.
    pub fn next_layer(&self, layer: usize) -> Option<usize> {
        let nz = self.layers.len();
        if layer + 1 < nz {
            Some(layer + 1)
        } else if self.grid.periodic[2] {
            Some(0)
        } else {
            None
        }
    }

    /// Total number of list entries (pairs within the list cutoff).
    pub fn entries(&self) -> usize {
        self.layers.iter().map(|l| l.neighbours.len()).sum()
    }

    /// Whether some particle has moved more than skin/2 since the last build (always true
    /// before the first build or when the particle count changed). With no pair listed, only
    /// whether a particle left the box across a periodic side.
    pub fn needs_rebuild(&self, x: &[Vec3]) -> bool {
        if self.builds == 0 || x.len() != self.x_at_build.len() {
            return true;
        }
        if !self.listed.is_empty() && !self.listed.contains(&true) {
            // No pair interacts (a membrane without fluid): the lists stay empty wherever the
            // particles go, and a rebuild only wraps those that left the box. Rebuilding on
            // every half-skin move would re-sort the state and every term's index maps for
            // nothing (12 % of a stretching minimisation).
            return x.iter().any(|p| (0..3).any(|d| self.periodic[d] && !(p[d] >= self.lo[d] && p[d] < self.hi[d])));
        }
        let trigger = 0.25 * self.skin * self.skin;
        x.par_iter()
            .with_min_len(4096)
            .zip(self.x_at_build.par_iter())
            .any(|(x, x0)| !((x - x0).norm_squared() <= trigger))
    }

    /// Wraps positions into the box (updating image flags), sorts the particles by cell and
    /// rebuilds the lists.
    pub fn rebuild(&mut self, state: &mut State, sim_box: &SimBox) -> Result<(), EngineError> {
        let n = state.len();
        if let Some(i) = state.x.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
            return Err(EngineError::NonFinite { id: state.ids[i], what: "position" });
        }
        // A position a million box lengths out means the run has blown up (and would overflow
        // the image flags); say so rather than wrap it.
        let (lo, len) = (sim_box.lo(), sim_box.len());
        if let Some(i) = state.x.iter().position(|x| (0..3).any(|d| ((x[d] - lo[d]) / len[d]).abs() > 1e6)) {
            return Err(EngineError::BadState(format!(
                "particle id {} is at {:?}, over a million box lengths out: the run has blown up (timestep too large for the forces?)",
                state.ids[i], state.x[i]
            )));
        }
        state.x.par_iter_mut().zip(state.images.par_iter_mut()).for_each(|(x, image)| {
            let (w, k) = sim_box.wrap(x);
            *x = w;
            for d in 0..3 {
                image[d] = image[d].saturating_add(k[d]);
            }
        });
        let cells: Vec<u32> = state.x.par_iter().with_min_len(4096).map(|x| self.grid.cell_of(x) as u32).collect();
        // Counting sort, stable, so the order is a function of the configuration alone.
        let ncells = self.grid.count();
        let mut start = vec![0usize; ncells + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            order[fill[c as usize]] = i as u32;
            fill[c as usize] += 1;
        }
        // Within a cell by x, so that a run of cells along x is sorted by x and the list
        // build can bound its candidates by a binary search (ties by index: deterministic).
        let x = &state.x;
        let mut rest = &mut order[..];
        let mut cells_of_order = Vec::with_capacity(ncells);
        for c in 0..ncells {
            let (head, tail) = rest.split_at_mut(start[c + 1] - start[c]);
            cells_of_order.push(head);
            rest = tail;
        }
        cells_of_order.par_iter_mut().with_min_len(256).for_each(|cell| {
            cell.sort_unstable_by(|&a, &b| x[a as usize].x.total_cmp(&x[b as usize].x).then(a.cmp(&b)));
        });
        state.permute(&order);
        self.cell_start = start;

        let [nx, ny, nz] = self.grid.n;
        let layer_cells = nx * ny;
        self.layers.resize_with(nz, Layer::default);
        let (grid, cell_start, rlist2) = (&self.grid, &self.cell_start, self.list_cutoff * self.list_cutoff);
        if let Some(i) = state.types.iter().position(|&t| !self.listed.is_empty() && t as usize >= self.ntypes) {
            return Err(EngineError::BadState(format!("particle id {} has type {} beyond the {} of the pair table", state.ids[i], state.types[i], self.ntypes)));
        }
        let filter = PairFilter { listed: &self.listed, ntypes: self.ntypes, types: &state.types };
        let x = &state.x;
        self.layers.par_iter_mut().with_max_len(1).enumerate().for_each(|(cz, layer)| {
            layer.start = cell_start[cz * layer_cells];
            layer.end = cell_start[(cz + 1) * layer_cells];
            build_layer(grid, cell_start, x, &filter, rlist2, cz, layer);
        });
        self.x_at_build.clone_from(&state.x);
        self.builds += 1;
        Ok(())
    }

    /// Calls `visit(i, j, shift)` for every list entry: particle `i` and the image of particle
    /// `j` at `x_j + shift`. For checks and diagnostics; the force loop reads [`Self::layers`].
    pub fn for_each_entry(&self, mut visit: impl FnMut(usize, usize, Vec3)) {
        for layer in &self.layers {
            for k in 0..layer.end - layer.start {
                for e in layer.offsets[2 * k] as usize..layer.offsets[2 * k + 2] as usize {
                    visit(layer.start + k, layer.neighbours[e] as usize, self.grid.shift(layer.images[e]));
                }
            }
        }
    }
}

/// Which type pairs are listed (see [`NeighborList::restrict_to`]).
struct PairFilter<'a> {
    listed: &'a [bool],
    ntypes: usize,
    types: &'a [u32],
}

impl PairFilter<'_> {
    /// The listed flags of `i` against every type (`None`: all listed).
    #[inline]
    fn row(&self, i: usize) -> Option<&[bool]> {
        if self.listed.is_empty() {
            return None;
        }
        let t = self.types[i] as usize;
        Some(&self.listed[t * self.ntypes..(t + 1) * self.ntypes])
    }
}

/// Fills the lists of z-layer `cz`.
fn build_layer(grid: &CellGrid, cell_start: &[usize], x: &[Vec3], filter: &PairFilter, rlist2: f64, cz: usize, layer: &mut Layer) {
    let [nx, ny, _] = grid.n;
    layer.offsets.clear();
    layer.neighbours.clear();
    layer.images.clear();
    layer.offsets.push(0);
    let (mut same, mut next) = (Vec::new(), Vec::new());
    let mut scratch = Scratch::default();
    for cy in 0..ny {
        for cx in 0..nx {
            let cell = cx + nx * (cy + ny * cz);
            grid.half_stencil([cx, cy, cz], &mut same, &mut next);
            for i in cell_start[cell]..cell_start[cell + 1] {
                let xi = x[i];
                let row = filter.row(i);
                if row.is_some_and(|r| !r.contains(&true)) {
                    // A type that interacts with nothing: no candidates to look at.
                    layer.offsets.push(layer.neighbours.len() as u32);
                    layer.offsets.push(layer.neighbours.len() as u32);
                    continue;
                }
                let listed = (row, filter.types);
                // The first run starts with the cell itself, where only j > i are new pairs.
                scratch.append(layer, grid, cell_start, x, listed, rlist2, &xi, &same, i + 1);
                layer.offsets.push(layer.neighbours.len() as u32);
                if let Some(first) = next.first() {
                    scratch.append(layer, grid, cell_start, x, listed, rlist2, &xi, &next, cell_start[first.first]);
                }
                layer.offsets.push(layer.neighbours.len() as u32);
            }
        }
    }
}

/// Where one particle's hits gather before they are copied into its list.
#[derive(Default)]
struct Scratch {
    j: Vec<u32>,
    code: Vec<u16>,
}

impl Scratch {
    /// Appends to the list the particles of `runs` (the first from index `from`) within the
    /// list cutoff of `xi`. Every candidate is written and the count advanced only for a hit,
    /// so the loop has no unpredictable branch.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn append(
        &mut self,
        layer: &mut Layer,
        grid: &CellGrid,
        cell_start: &[usize],
        x: &[Vec3],
        (row, types): (Option<&[bool]>, &[u32]),
        rlist2: f64,
        xi: &Vec3,
        runs: &[Run],
        from: usize,
    ) {
        let reach = rlist2.sqrt();
        let candidates: usize = runs.iter().map(|r| cell_start[r.last + 1] - cell_start[r.first]).sum();
        if self.j.len() < candidates {
            self.j.resize(candidates, 0);
            self.code.resize(candidates, 0);
        }
        let (hit_j, hit_code) = (&mut self.j[..], &mut self.code[..]);
        let mut hits = 0;
        for (k, run) in runs.iter().enumerate() {
            let s = xi - grid.shift(run.code);
            let begin = if k == 0 { from } else { cell_start[run.first] };
            let end = cell_start[run.last + 1];
            let begin = begin.min(end);
            // The run is sorted by x: only the slab |x_j − s_x| < reach can hold hits.
            let run_x = &x[begin..end];
            let (lo, hi) = (run_x.partition_point(|p| p.x <= s.x - reach), run_x.partition_point(|p| p.x < s.x + reach));
            for (j, xj) in (begin + lo..begin + hi).zip(&run_x[lo..hi]) {
                let (dx, dy, dz) = (xj.x - s.x, xj.y - s.y, xj.z - s.z);
                hit_j[hits] = j as u32;
                hit_code[hits] = run.code;
                let listed = row.map_or(true, |r| r[types[j] as usize]);
                hits += (listed && dx * dx + dy * dy + dz * dz < rlist2) as usize;
            }
        }
        layer.neighbours.extend_from_slice(&hit_j[..hits]);
        layer.images.extend_from_slice(&hit_code[..hits]);
    }
}
