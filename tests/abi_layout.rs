//! The C header of the plugin (`lammps-plugin/rbc_kernels.h`) against the Rust `#[repr(C)]`
//! structs it mirrors (`src/lammps/`): the size, the alignment and the offset of every field of
//! every shared struct, as the C++ compiler that builds the plugin lays them out. A field added,
//! removed, renamed, retyped or reordered on one side only fails here (a missing field fails the
//! probe's compilation, which the test reports), instead of corrupting memory in LAMMPS.
//!
//! The table below names each Rust struct, its C name and its fields in order (`rust = c` where
//! a Rust keyword forced another name). Every struct the header defines must be in the table.

use rbc::lammps::*;
use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::path::Path;
use std::process::Command;

struct Layout {
    c_name: &'static str,
    size: usize,
    align: usize,
    /// (C field name, Rust offset), in declaration order.
    fields: Vec<(&'static str, usize)>,
}

macro_rules! c_field {
    ($rust:ident) => {
        stringify!($rust)
    };
    ($rust:ident, $c:ident) => {
        stringify!($c)
    };
}

macro_rules! layouts {
    ($( $ty:ty => $c:literal { $( $f:ident $(= $cf:ident)? ),* $(,)? } )*) => {
        vec![$(Layout {
            c_name: $c,
            size: size_of::<$ty>(),
            align: align_of::<$ty>(),
            fields: vec![$( (c_field!($f $(, $cf)?), offset_of!($ty, $f)) ),*],
        }),*]
    };
}

fn shared_structs() -> Vec<Layout> {
    layouts! {
        abi::RbcReport => "RbcReport" { tag, nall, step, message, capacity }
        bond_wlcpow::WlcPowCoeff => "RbcWlcPowCoeff" { kbt, p, x0, n }
        bond_wlcpow::RbcBondWlcPowArgs => "RbcBondWlcPowArgs" { x, xref, f, nlocal, nall, newton_bond, bondlist, nbondlist, coeff, ntypes, ebond, fbond }
        pair_dpd::DpdCoeff => "RbcDpdCoeff" { a, gamma, rc, s }
        pair_dpd::PairTally => "RbcPairTally" { i, j, energy, fpair }
        pair_dpd::RbcPairDpdArgs => "RbcPairDpdArgs" { x, v, f, type_ = type, tag, nlocal, nall, newton_pair, inum, ilist, numneigh, firstneigh, special_lj, neighmask, sbbits, coeff, ntypes, kbt, dt, seed, step, tally, tally_capacity, ntally }
        fix_coupling::RbcCouplingParams => "RbcCouplingParams" { kbs, sigma_bs, breakable, one_third, thermostat, kbt, cbs, fbs, seed }
        fix_coupling::RbcCouplingAtoms => "RbcCouplingAtoms" { x, v, tag, mask, groupbit, nlocal, nall, partner, centre, broken, half_box }
        fix_coupling::RbcCouplingOut => "RbcCouplingOut" { energy, virial }
        dihedral_bending::BendingCoeff => "RbcBendingCoeff" { kb, theta0 }
        dihedral_bending::RbcDihedralBendingArgs => "RbcDihedralBendingArgs" { x, f, nlocal, nall, newton_bond, dihedrallist, ndihedrallist, coeff, ntypes, fold_limit, edihedral, fdihedral }
        angle_area::AreaCoeff => "RbcAreaCoeff" { kl, c, prestress, f, tension }
        angle_area::RbcAngleAreaArgs => "RbcAngleAreaArgs" { x, xref, f, nlocal, nall, newton_bond, anglelist, nanglelist, coeff, ntypes, eangle, fangle }
        fix_volume::VolumeCoeff => "RbcVolumeCoeff" { ka, kv, vratio }
        fix_volume::RbcFixVolumeArgs => "RbcFixVolumeArgs" { x, shift, f, molecule, mask, groupbit, nlocal, nall, newton_bond, anglelist, nanglelist, angle_type, cell_of_molecule, nmolecule, ncells }
        bond_visc::ViscCoeff => "RbcViscCoeff" { gamma_t, gamma_c, kbt }
        bond_visc::RbcBondViscArgs => "RbcBondViscArgs" { x, v, tag, f, nlocal, nall, newton_bond, bondlist, nbondlist, coeff, ntypes, seed, step, dt, fbond }
        fix_pipette::PipetteCoeff => "RbcPipetteCoeff" { mouth, axis, radius, rim, k, delta, dp }
        fix_pipette::RbcFixPipetteArgs => "RbcFixPipetteArgs" { x, shift, f, mask, groupbit, nlocal, nall, newton_bond, anglelist, nanglelist, angle_type, eatom, vatom }
        fix_wall::RbcWallParams => "RbcWallParams" { axis, lo, lo_velocity, hi, hi_velocity, boxlo, boxhi, periodic }
        fix_bounce::RbcBounceAtoms => "RbcBounceAtoms" { x, v, tag, kind = type, mask, groupbit, nlocal, inner_type, outer_type, boxlo, boxhi, periodic, nall }
        fix_bounce::Reach => "RbcBounceReach" { edge, fluid_since_build, vertex_since_build, fluid_step, vertex_step }
    }
}

const HEADER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/lammps-plugin/rbc_kernels.h");

/// The names of the structs the header defines (`struct Name {`; opaque declarations
/// `struct Name;` have no layout to share).
fn header_structs() -> Vec<String> {
    let text = std::fs::read_to_string(HEADER).unwrap_or_else(|e| panic!("{HEADER}: {e}"));
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("struct "))
        .filter_map(|rest| rest.strip_suffix('{').map(|name| name.trim().to_string()))
        .collect()
}

/// Compiles and runs a C++ program that prints the header's layout of `structs`: lines
/// `S size align` and `S.field offset`.
fn c_layout(structs: &[Layout]) -> BTreeMap<String, usize> {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("abi_layout");
    std::fs::create_dir_all(&dir).unwrap();
    let mut src = String::from("#include \"rbc_kernels.h\"\n#include <cstdio>\nint main() {\n");
    for s in structs {
        let c = s.c_name;
        src += &format!("  std::printf(\"{c} %zu %zu\\n\", sizeof({c}), alignof({c}));\n");
        for (field, _) in &s.fields {
            src += &format!("  std::printf(\"{c}.{field} %zu\\n\", offsetof({c}, {field}));\n");
        }
    }
    src += "  return 0;\n}\n";
    let probe_src = dir.join("probe.cpp");
    let probe = dir.join("probe");
    std::fs::write(&probe_src, src).unwrap();
    // The compiler the plugin's build (the `cc` crate) uses: $CXX, else c++.
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "c++".into());
    let include = concat!(env!("CARGO_MANIFEST_DIR"), "/lammps-plugin");
    let out = Command::new(&cxx)
        .args(["-std=c++17", "-I", include, "-o"])
        .arg(&probe)
        .arg(&probe_src)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C++ compiler `{cxx}` (the plugin needs one too): {e}"));
    assert!(
        out.status.success(),
        "rbc_kernels.h does not have the fields the Rust structs have (the probe {} does not compile):\n{}",
        probe_src.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&probe).output().unwrap();
    assert!(run.status.success());
    let mut layout = BTreeMap::new();
    for line in String::from_utf8(run.stdout).unwrap().lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [name, size, align] => {
                layout.insert(format!("{name} size"), size.parse().unwrap());
                layout.insert(format!("{name} align"), align.parse().unwrap());
            }
            [field, offset] => {
                layout.insert(field.to_string(), offset.parse().unwrap());
            }
            _ => panic!("unexpected probe line {line:?}"),
        }
    }
    layout
}

#[test]
fn every_struct_of_the_c_header_is_in_the_table() {
    let table: Vec<&str> = shared_structs().iter().map(|s| s.c_name).collect();
    let missing: Vec<String> = header_structs().into_iter().filter(|h| !table.contains(&h.as_str())).collect();
    assert!(missing.is_empty(), "rbc_kernels.h defines {missing:?}, which tests/abi_layout.rs does not check");
}

#[test]
fn the_c_header_lays_out_every_shared_struct_as_rust_does() {
    let structs = shared_structs();
    let c = c_layout(&structs);
    let mut differences = Vec::new();
    for s in &structs {
        let mut rust = vec![(format!("{} size", s.c_name), s.size), (format!("{} align", s.c_name), s.align)];
        rust.extend(s.fields.iter().map(|(f, off)| (format!("{}.{f}", s.c_name), *off)));
        for (key, value) in rust {
            if c.get(&key) != Some(&value) {
                differences.push(format!("{key}: Rust {value}, C {:?}", c.get(&key)));
            }
        }
    }
    assert!(differences.is_empty(), "rbc_kernels.h and the Rust #[repr(C)] structs differ:\n{}", differences.join("\n"));
}
