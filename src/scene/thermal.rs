//! The fluid's thermal (peculiar) temperature, defined once for both engines: the kinetic
//! temperature of the mobile fluid with its flow removed, the mass-weighted mean x velocity of
//! each slab of width about [`BIN_WIDTH`] along z subtracted from its particles. The imposed
//! flows run along x and vary along z (the shear between the walls of tank-treading, the
//! Poiseuille profile of channel flow, also while they develop from rest), so binning removes
//! them without assuming their shape; the raw temperature counts them as heat.
//!
//! `T = Σ m [(vx − ū_bin)² + vy² + vz²] / (3 N − B)`: one degree of freedom less per bin that
//! overlaps the fluid (`B`, from the geometry, so that LAMMPS needs no count of occupied bins).
//! LAMMPS computes the sum with `compute temp/profile 1 0 0 z bins` (its tensor's trace) and
//! the same bins: the box along z cut into equal bins, a coordinate outside a periodic box
//! wrapped once, the bin index truncated and clamped, as `ComputeTempProfile::bin_assign`.

use super::model::{types, Model};
use crate::engine::State;

/// The largest bin width (model lengths): a quarter of the DPD cut-off. Near a wall that starts
/// moving the profile is steep; at 1.0 its spread within a bin read as 1 % of kBT more in
/// channel flow and 40 % in tank-treading at 20 1/s, at 0.25 within 0.3 % of the 0.1 result.
pub const BIN_WIDTH: f64 = 0.25;

/// The bins of a model's fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeculiarBins {
    /// Bins along the box's z.
    pub bins: usize,
    /// Those that overlap the fluid (all but the wall layers' in channels).
    pub fluid_bins: usize,
    lo: f64,
    len: f64,
    periodic: bool,
}

impl PeculiarBins {
    /// The bins of `model`'s fluid; `None` without fluid.
    pub fn of(model: &Model) -> Option<PeculiarBins> {
        model.fluid?;
        let (lo, len) = (model.sim_box.lo().z, model.sim_box.len().z);
        let bins = (len / BIN_WIDTH).ceil().max(1.0) as usize;
        let width = len / bins as f64;
        // The fluid lies between the walls (at 0 and the height) or fills the box.
        let (from, to) = model.walls.as_ref().map_or((lo, lo + len), |w| (0.0, w.height));
        let first = ((from - lo) / width).floor().max(0.0) as usize;
        let last = (((to - lo) / width).ceil().max(0.0) as usize).min(bins);
        Some(PeculiarBins { bins, fluid_bins: last.saturating_sub(first), lo, len, periodic: model.sim_box.periodic()[2] })
    }

    fn bin(&self, z: f64) -> usize {
        let mut z = z;
        if self.periodic {
            if z < self.lo {
                z += self.len;
            }
            if z >= self.lo + self.len {
                z -= self.len;
            }
        }
        (((z - self.lo) * (self.bins as f64 / self.len)) as i64).clamp(0, self.bins as i64 - 1) as usize
    }

    /// The peculiar temperature (kB = 1) of the mobile fluid of `state` (inner and outer fluid
    /// types, not frozen); 0 without enough of it.
    pub fn temperature(&self, state: &State) -> f64 {
        let fluid: Vec<usize> =
            (0..state.len()).filter(|&i| !state.frozen[i] && (state.types[i] == types::INNER || state.types[i] == types::OUTER)).collect();
        let mass = |i: usize| state.masses[state.types[i] as usize];
        let (mut momentum, mut bin_mass) = (vec![0.0; self.bins], vec![0.0; self.bins]);
        for &i in &fluid {
            let k = self.bin(state.x[i].z);
            momentum[k] += mass(i) * state.v[i].x;
            bin_mass[k] += mass(i);
        }
        let mut twice_ke = 0.0;
        for &i in &fluid {
            let k = self.bin(state.x[i].z);
            let v = state.v[i];
            let flow = momentum[k] / bin_mass[k];
            twice_ke += mass(i) * ((v.x - flow).powi(2) + v.y * v.y + v.z * v.z);
        }
        let dof = 3.0 * fluid.len() as f64 - self.fluid_bins as f64;
        if dof > 0.0 {
            twice_ke / dof
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Particle;
    use crate::Vec3;

    /// A linear shear profile with thermal-like noise: the peculiar temperature is the noise's
    /// alone, whatever the shear, and the bins count the fluid's between walls.
    #[test]
    fn a_shear_profile_is_removed_and_the_noise_kept() {
        let bins = PeculiarBins { bins: 40, fluid_bins: 40, lo: 0.0, len: 10.0, periodic: false };
        let temperature = |shear: f64| {
            let mut s = State::new(vec![1.0; types::COUNT as usize]);
            for k in 0..4000u32 {
                let z = (k as f64 + 0.5) * 10.0 / 4000.0;
                // ±0.1 alternating within each bin: exactly zero mean per bin.
                let noise = if k % 2 == 0 { 0.1 } else { -0.1 };
                let v = Vec3::new(shear * z + noise, noise, -noise);
                s.push(Particle { x: Vec3::new(0.0, 0.0, z), v, kind: types::OUTER, id: k + 1, molecule: 0, frozen: false });
            }
            bins.temperature(&s)
        };
        let want = 3.0 * 0.01 * 4000.0 / (3.0 * 4000.0 - 40.0);
        // Within a bin of 0.25 the profile still spreads by shear × 0.25 / √12.
        for shear in [0.0, 0.01, 0.1] {
            let spread = (shear * 0.25f64).powi(2) / 12.0 * 4000.0 / (3.0 * 4000.0 - 40.0);
            assert!((temperature(shear) - want - spread).abs() < 2e-3 * want, "shear {shear}: {}", temperature(shear));
        }
    }
}
