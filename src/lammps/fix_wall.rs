//! `fix rbc/wall`: bounce-back off two planar no-slip walls ([`crate::kernels::bounce::wall_bounce`],
//! through the native engine's [`Channel`]), and its C ABI for `lammps-plugin/fix_rbc_wall.cpp`.
//!
//! The C++ class calls [`rbc_wall_apply`] in `post_integrate`, after `fix nve` drifted the atoms:
//! as in the engine's [`crate::engine::walls::WallBounceBack`], the position before the drift is
//! `x − v Δt`, so nothing needs remembering and every owned atom is bounced on its own rank.

use super::abi::{slice, vec3s_mut, write_message, RbcReport, RBC_ERROR, RBC_OK};
use crate::engine::walls::{Channel, Wall};
use crate::engine::SimBox;
use crate::geom::Vec3;
use crate::kernels::bounce::WallFault;
use std::ffi::c_char;

const STYLE: &str = "Fix rbc/wall";
const AXES: [char; 3] = ['x', 'y', 'z'];

/// The fix's arguments and LAMMPS's box, as the C++ class parses and reads them.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbcWallParams {
    /// 0, 1, 2 for x, y, z.
    pub axis: i32,
    pub lo: f64,
    pub lo_velocity: [f64; 3],
    pub hi: f64,
    pub hi_velocity: [f64; 3],
    /// `domain->boxlo`, `domain->boxhi`, `domain->periodicity`.
    pub boxlo: [f64; 3],
    pub boxhi: [f64; 3],
    pub periodic: [i32; 3],
}

impl RbcWallParams {
    /// The engine's channel of these walls in this box, with the engine's checks (axis not
    /// periodic, walls inside the box and in order, velocities finite and tangential).
    pub fn channel(&self) -> Result<Channel, String> {
        let sim_box = SimBox::new(Vec3::from(self.boxlo), Vec3::from(self.boxhi), self.periodic.map(|p| p != 0))
            .map_err(|e| format!("{STYLE}: {e}"))?;
        let axis = usize::try_from(self.axis).unwrap_or(usize::MAX);
        let lo = Wall { position: self.lo, velocity: Vec3::from(self.lo_velocity) };
        let hi = Wall { position: self.hi, velocity: Vec3::from(self.hi_velocity) };
        Channel::new(&sim_box, axis, lo, hi).map_err(|e| format!("{STYLE}: {e}"))
    }
}

/// Bounces the owned atoms `i < nlocal` with `mask[i] & groupbit` that are beyond a wall after
/// the drift; returns how many. `x`, `v` and `mask` hold at least `nlocal` rows.
pub fn apply(channel: &Channel, x: &mut [Vec3], v: &mut [Vec3], in_group: impl Fn(usize) -> bool, dt: f64) -> Result<u64, (usize, WallFault)> {
    let mut bounces = 0;
    for i in 0..x.len().min(v.len()) {
        if !in_group(i) {
            continue;
        }
        if let Some(b) = channel.bounce(&x[i], &v[i], dt).map_err(|f| (i, f))? {
            x[i] = b.x;
            v[i] = b.v;
            bounces += 1;
        }
    }
    Ok(bounces)
}

/// The message for `error->one` about local atom `i`.
fn describe(channel: &Channel, fault: WallFault, id: i64, step: i64) -> String {
    let (name, lo, hi) = (AXES[channel.axis()], channel.lo().position, channel.hi().position);
    match fault {
        WallFault::AlreadyOutside { old } => format!(
            "{STYLE}: on step {step}, atom {id} of the fix group was already outside the channel before \
             the drift ({name} = {old}, walls at {lo} and {hi}); start every atom of the group between \
             the walls, and keep the wall atoms out of the group"
        ),
        WallFault::CrossedChannel { travel } => format!(
            "{STYLE}: on step {step}, atom {id} moved {travel} along {name} in one step, across the whole \
             channel; the timestep is far too large"
        ),
    }
}

/// Checks the walls against the box; on failure writes why into `message`.
///
/// # Safety
/// `params` must be valid; `message` must hold `capacity` bytes.
#[no_mangle]
pub unsafe extern "C" fn rbc_wall_check(params: *const RbcWallParams, message: *mut c_char, capacity: usize) -> i32 {
    match (*params).channel() {
        Ok(_) => RBC_OK,
        Err(e) => {
            write_message(message, capacity, &e);
            RBC_ERROR
        }
    }
}

/// Bounces the group's owned atoms off the walls after the drift of `dt` (`x`, `v`: nlocal
/// rows, updated in place; `mask`: nlocal) and adds the number of bounces to `*bounces`.
///
/// # Safety
/// The arrays must hold `nlocal` rows; `report` as in [`RbcReport`].
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rbc_wall_apply(
    params: *const RbcWallParams,
    x: *mut [f64; 3],
    v: *mut [f64; 3],
    mask: *const i32,
    groupbit: i32,
    nlocal: i32,
    dt: f64,
    bounces: *mut i64,
    report: *const RbcReport,
) -> i32 {
    let report = &*report;
    let channel = match (*params).channel() {
        Ok(c) => c,
        Err(e) => return report.fail(&e),
    };
    let n = nlocal.max(0) as usize;
    let mask = slice(mask, n);
    match apply(&channel, vec3s_mut(x, n), vec3s_mut(v, n), |i| mask[i] & groupbit != 0, dt) {
        Ok(k) => {
            *bounces += k as i64;
            RBC_OK
        }
        Err((i, fault)) => report.fail(&describe(&channel, fault, report.atom_id(i), report.step)),
    }
}

// The size the C++ header asserts too (lammps-plugin/rbc_kernels.h).
const _: () = assert!(std::mem::size_of::<RbcWallParams>() == 136);

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> RbcWallParams {
        RbcWallParams {
            axis: 2,
            lo: 1.0,
            lo_velocity: [0.0; 3],
            hi: 9.0,
            hi_velocity: [0.5, 0.0, 0.0],
            boxlo: [0.0; 3],
            boxhi: [10.0; 3],
            periodic: [1, 1, 0],
        }
    }

    #[test]
    fn walls_are_checked_against_the_box() {
        assert!(params().channel().is_ok());
        let e = RbcWallParams { axis: 0, ..params() }.channel().unwrap_err();
        assert!(e.contains("periodic along x"), "{e}");
        let e = RbcWallParams { hi: 11.0, ..params() }.channel().unwrap_err();
        assert!(e.contains("outside the box"), "{e}");
        let e = RbcWallParams { hi_velocity: [0.0, 0.0, 1.0], ..params() }.channel().unwrap_err();
        assert!(e.contains("normal component"), "{e}");
        let e = RbcWallParams { lo: 9.5, ..params() }.channel().unwrap_err();
        assert!(e.contains("not below"), "{e}");
    }

    /// An atom past the upper wall is mirrored about it with `2U − v`; one outside the group is
    /// left alone; one outside before the drift is an error naming it.
    #[test]
    fn group_atoms_beyond_a_wall_are_bounced() {
        let ch = params().channel().unwrap();
        let dt = 0.1;
        let v0 = Vec3::new(0.0, 0.0, 1.0);
        let mut x = vec![Vec3::new(5.0, 5.0, 9.05), Vec3::new(5.0, 5.0, 9.05), Vec3::new(5.0, 5.0, 5.0)];
        let mut v = vec![v0; 3];
        let k = apply(&ch, &mut x, &mut v, |i| i != 1, dt).unwrap();
        assert_eq!(k, 1);
        // Crossed at 9 after 0.05; 0.05 more at (1, 0, -1).
        assert!((x[0] - Vec3::new(5.05, 5.0, 8.95)).norm() < 1e-12, "{:?}", x[0]);
        assert_eq!(v[0], Vec3::new(1.0, 0.0, -1.0));
        assert_eq!((x[1].z, x[2].z), (9.05, 5.0));
        let mut far = vec![Vec3::new(5.0, 5.0, 9.5)];
        let fault = apply(&ch, &mut far, &mut [v0], |_| true, dt).unwrap_err();
        assert!(matches!(fault, (0, WallFault::AlreadyOutside { .. })));
        assert!(describe(&ch, fault.1, 42, 7).contains("on step 7, atom 42"));
    }
}
