//! Build script of the `rbc` crate. Without the `lammps` feature it does nothing. With it, it
//! prepares the in-process LAMMPS driver (src/lammps/driver.rs):
//! - generates Rust bindings of LAMMPS's C library API (`library.h`) with bindgen, using the
//!   `libclang.so` of the PyPI `libclang` wheel unless `LIBCLANG_PATH` says otherwise;
//! - links this package's tests and binaries against `liblammps.so.0`, with an RPATH to it and to
//!   `libmpi.so.12`, so that the plugin the driver loads can resolve LAMMPS's symbols.
//!
//! The link flags go to tests and binaries only (`rustc-link-arg-tests/-bins`), not to
//! dependents: the plugin cdylib (lammps-plugin/) links this crate but must leave LAMMPS's
//! symbols undefined, to be resolved by whichever LAMMPS process loads it.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    build_id();
    #[cfg(feature = "lammps")]
    lammps::build();
}

/// `RBC_BUILD_ID`: the crate version and a hash of every source file of the crate and of the
/// plugin, the same whichever features compile the crate. The plugin links this crate, so it
/// carries the identifier of the sources it was built from; `rbc` refuses a plugin whose
/// identifier differs from its own (src/lammps/driver.rs).
fn build_id() {
    use std::path::{Path, PathBuf};
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if matches!(p.extension().and_then(|e| e.to_str()), Some("rs" | "cpp" | "h" | "toml")) {
                out.push(p);
            }
        }
    }
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap());
    let mut files = vec![root.join("Cargo.toml"), root.join("lammps-plugin/Cargo.toml")];
    for dir in ["src", "lammps-plugin/src"] {
        walk(&root.join(dir), &mut files);
        println!("cargo:rerun-if-changed={dir}");
    }
    let plugin = root.join("lammps-plugin");
    files.extend(std::fs::read_dir(&plugin).into_iter().flatten().flatten().map(|e| e.path()).filter(|p| {
        p.is_file() && matches!(p.extension().and_then(|e| e.to_str()), Some("cpp" | "h" | "rs"))
    }));
    println!("cargo:rerun-if-changed=lammps-plugin");
    files.sort();
    files.dedup();
    // FNV-1a over each file's path (relative to the root) and contents.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &files {
        let name = f.strip_prefix(&root).unwrap_or(f).to_string_lossy().into_owned();
        for b in name.bytes().chain(std::fs::read(f).unwrap_or_default()) {
            hash = (hash ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    println!("cargo:rustc-env=RBC_BUILD_ID={}-{hash:016x}", std::env::var("CARGO_PKG_VERSION").unwrap());
}

#[cfg(feature = "lammps")]
#[path = "lammps-plugin/locate_lammps.rs"]
mod locate_lammps;

#[cfg(feature = "lammps")]
mod lammps {
    use super::locate_lammps;
    use std::path::{Path, PathBuf};

    pub fn build() {
        let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap());
        let paths = locate_lammps::locate(&root).unwrap_or_else(|e| panic!("feature `lammps`: {e}"));
        locate_lammps::rerun_if_changed(&paths);
        bindings(&paths.include, paths.libclang_dir.as_deref());
        link(&paths.lib_dir, &paths.mpi_lib_dir);
    }

    fn bindings(include: &Path, libclang_dir: Option<&Path>) {
        println!("cargo:rerun-if-env-changed=LIBCLANG_PATH");
        if std::env::var_os("LIBCLANG_PATH").is_none() {
            match libclang_dir {
                // bindgen loads libclang at run time and looks here first.
                Some(dir) => std::env::set_var("LIBCLANG_PATH", dir),
                None => panic!(
                    "feature `lammps`: bindgen needs libclang.so; run `bash scripts/setup-lammps.sh` \
                     (installs the PyPI wheel `libclang`) or set LIBCLANG_PATH"
                ),
            }
        }
        let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap()).join("lammps_library.rs");
        bindgen::Builder::default()
            .header(include.join("library.h").to_string_lossy())
            // The wheel is built with 32-bit atom ids (tagint = int) and 64-bit bigint.
            .clang_arg("-DLAMMPS_SMALLBIG")
            .allowlist_function("lammps_.*")
            .allowlist_type("_LMP_.*")
            .prepend_enum_name(false)
            .layout_tests(false)
            .generate()
            .unwrap_or_else(|e| panic!("feature `lammps`: bindgen over {}/library.h failed: {e}", include.display()))
            .write_to_file(&out)
            .unwrap_or_else(|e| panic!("cannot write {}: {e}", out.display()));
    }

    fn link(lib_dir: &Path, mpi_lib_dir: &Path) {
        // RPATH rather than RUNPATH (--disable-new-dtags): an RPATH of the executable also serves
        // the dependencies of its libraries, here liblammps.so.0's libmpi.so.12, which the wheel
        // does not find by itself (its own RPATH is $ORIGIN and lammps.libs/).
        let flags = [
            format!("-L{}", lib_dir.display()),
            "-Wl,--disable-new-dtags".to_string(),
            format!("-Wl,-rpath,{}:{}", lib_dir.display(), mpi_lib_dir.display()),
            "-llammps".to_string(),
        ];
        for kind in ["tests", "bins"] {
            for flag in &flags {
                println!("cargo:rustc-link-arg-{kind}={flag}");
            }
        }
    }
}
