//! The trajectory as a LAMMPS text dump (`dump atom`-like custom columns `id type x y z`), which
//! OVITO and VMD read: one frame per call, membrane particles only, unwrapped positions in
//! model lengths, ids and types 1-based as in LAMMPS.

use crate::engine::SimBox;
use crate::Vec3;
use std::io::Write;

/// One frame of the particles `x` (index = membrane id) with engine types `types`.
pub fn write_frame(out: &mut impl Write, timestep: u64, sim_box: &SimBox, x: &[Vec3], types: &[u32]) -> std::io::Result<()> {
    let flags: Vec<&str> = sim_box.periodic().iter().map(|&p| if p { "pp" } else { "ff" }).collect();
    writeln!(out, "ITEM: TIMESTEP\n{timestep}\nITEM: NUMBER OF ATOMS\n{}", x.len())?;
    writeln!(out, "ITEM: BOX BOUNDS {}", flags.join(" "))?;
    for a in 0..3 {
        writeln!(out, "{:.6} {:.6}", sim_box.lo()[a], sim_box.hi()[a])?;
    }
    writeln!(out, "ITEM: ATOMS id type x y z")?;
    for (k, p) in x.iter().enumerate() {
        writeln!(out, "{} {} {:.6} {:.6} {:.6}", k + 1, types[k] + 1, p.x, p.y, p.z)?;
    }
    Ok(())
}
