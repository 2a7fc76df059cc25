//! A mutation fuzzer on stable Rust (no nightly `cargo fuzz`, no extra dependency): each
//! input is one of the built-in scenes or a small mesh file, changed by a few random edits
//! (numbers swapped for extreme values, bytes and lines deleted, duplicated or truncated), and
//! fed to the scene parser and validator with the resource estimate, the OFF and OBJ readers
//! with the mesh checks, and the deck writer. Any input must give a value or an error, never a
//! panic; a panic fails the test with the input that caused it.
//!
//! A hand-written mutator rather than `proptest` or `arbitrary`: the inputs that matter are
//! near-valid files (one key changed), which structured generators reach only through a full
//! grammar of scenes and meshes, and a mutator of real files reaches directly.
//!
//! CI runs 10⁴ parser and 10⁴ mesh executions and 100 deck builds (seconds). The documented
//! run, `cargo test --profile test --features lammps --test fuzz -- --ignored --nocapture`,
//! runs 10⁶ of each of the first two and 10⁴ deck builds (docs/troubleshooting.md).

use rbc::lammps::deck::{Deck, DeckOptions};
use rbc::mesh::{generate, io};
use rbc::scene::{budget, Model, SourcedScene, BUILTIN};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// xorshift64*: deterministic, so a failure reproduces from its seed and index.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values a mistyping user or a hostile file puts where a number was.
const EXTREMES: [&str; 24] = [
    "0", "-0.0", "-1", "1e308", "-1e308", "1e-308", "5e-324", "nan", "inf", "-inf", "1e4", "1e9", "18446744073709551615",
    "9223372036854775808", "-9223372036854775808", "4294967296", "\"x\"", "[]", "{}", "true", "0.5", "100", "2.5e-4", "12",
];

/// One random edit of `text`.
fn mutate(rng: &mut Rng, text: &str) -> String {
    let bytes = text.as_bytes();
    match rng.below(8) {
        // A number replaced by an extreme value.
        0..=2 => {
            let starts: Vec<usize> = (0..bytes.len())
                .filter(|&i| bytes[i].is_ascii_digit() && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'.' || bytes[i - 1] == b'_')))
                .collect();
            if starts.is_empty() {
                return text.to_string();
            }
            let s = starts[rng.below(starts.len())];
            let e = (s..bytes.len()).find(|&i| !(bytes[i].is_ascii_alphanumeric() || b".+-".contains(&bytes[i]))).unwrap_or(bytes.len());
            format!("{}{}{}", &text[..s], EXTREMES[rng.below(EXTREMES.len())], &text[e..])
        }
        // A line deleted or duplicated.
        3 | 4 => {
            let mut lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return String::new();
            }
            let k = rng.below(lines.len());
            if rng.below(2) == 0 {
                lines.remove(k);
            } else {
                lines.insert(k, lines[k]);
            }
            lines.join("\n")
        }
        // A byte replaced (possibly making the text invalid UTF-8, which the readers do not see:
        // they take `&str`; the scene loader's UTF-8 check is a separate test).
        5 => {
            let mut b = bytes.to_vec();
            if !b.is_empty() {
                let k = rng.below(b.len());
                b[k] = b" \n=[]{}\",.#-e0123456789"[rng.below(23)];
            }
            String::from_utf8_lossy(&b).into_owned()
        }
        // Truncated.
        6 => text[..text.char_indices().map(|(i, _)| i).nth(rng.below(text.chars().count() + 1)).unwrap_or(text.len())].to_string(),
        // A range deleted.
        _ => {
            let a = rng.below(bytes.len() + 1);
            let b = (a + rng.below(40)).min(bytes.len());
            let (a, b) = (text.floor_char_boundary_compat(a), text.floor_char_boundary_compat(b));
            format!("{}{}", &text[..a], &text[b..])
        }
    }
}

trait FloorBoundary {
    fn floor_char_boundary_compat(&self, i: usize) -> usize;
}

impl FloorBoundary for str {
    fn floor_char_boundary_compat(&self, mut i: usize) -> usize {
        while !self.is_char_boundary(i) {
            i -= 1;
        }
        i
    }
}

/// `1` to `3` edits of one of `inputs`.
fn mutant(rng: &mut Rng, inputs: &[String]) -> String {
    let mut text = inputs[rng.below(inputs.len())].clone();
    for _ in 0..1 + rng.below(3) {
        text = mutate(rng, &text);
    }
    text
}

/// Runs `target` on `n` mutants; panics with the first input that panicked.
fn fuzz(name: &str, seed: u64, n: usize, inputs: &[String], mut target: impl FnMut(&str) -> bool) -> (usize, usize) {
    let mut rng = Rng(seed);
    let mut accepted = 0;
    for k in 0..n {
        let text = mutant(&mut rng, inputs);
        match catch_unwind(AssertUnwindSafe(|| target(&text))) {
            Ok(ok) => accepted += usize::from(ok),
            Err(_) => panic!("{name}: execution {k} (seed {seed}) panicked on:\n{text}"),
        }
    }
    eprintln!("{name}: {n} executions, {accepted} inputs accepted, {} refused with an error, 0 panics", n - accepted);
    (n, accepted)
}

fn scenes() -> Vec<String> {
    BUILTIN.iter().map(|(_, t)| t.to_string()).collect()
}

fn meshes() -> Vec<String> {
    let mut out = Vec::new();
    for nv in [12, 20, 40] {
        let m = generate::biconcave(nv).unwrap();
        out.push(io::to_text(&m, io::Format::Off).unwrap());
        out.push(io::to_text(&m, io::Format::Obj).unwrap());
    }
    out.push("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n".into());
    out
}

/// Parse, validate and estimate; `true` when the scene is accepted.
fn scene_target(text: &str) -> bool {
    match SourcedScene::parse(text, "fuzz.toml", Path::new(".")) {
        Ok(s) => budget::estimate(&s).is_ok(),
        Err(e) => {
            assert!(!e.to_string().is_empty());
            false
        }
    }
}

fn mesh_target(text: &str) -> bool {
    let format = if text.starts_with("OFF") { io::Format::Off } else { io::Format::Obj };
    let options = io::ReadOptions { flip_inward: text.len() % 2 == 0 };
    io::parse(text, format, "fuzz.mesh", &options).is_ok()
}

/// The whole path of `rbc gen` in memory: scenes on coarse meshes, a small memory budget so
/// that a mutant asking for millions of particles is refused at once.
fn deck_target(text: &str) -> bool {
    let Ok(s) = SourcedScene::parse(text, "fuzz.toml", Path::new(".")) else { return false };
    let Ok(model) = Model::build(&s) else { return false };
    Deck::build(&model, &DeckOptions::default()).is_ok()
}

fn coarse_scenes() -> Vec<String> {
    scenes().iter().map(|t| t.replacen("nv = 500", "nv = 24", 1).replacen("swelling_stages = 4", "swelling_stages = 1", 1)).collect()
}

#[test]
fn ten_thousand_mutated_scenes_and_meshes_never_panic() {
    fuzz("scene parser and validator", 1, 10_000, &scenes(), scene_target);
    fuzz("mesh readers", 2, 10_000, &meshes(), mesh_target);
    budget::set_max_memory(8 << 20);
    fuzz("deck writer", 3, 100, &coarse_scenes(), deck_target);
}

#[test]
#[ignore = "10⁶ executions: minutes; the documented fuzz run (docs/troubleshooting.md)"]
fn a_million_mutated_scenes_and_meshes_never_panic() {
    let seed = std::env::var("RBC_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(11);
    fuzz("scene parser and validator", seed, 1_000_000, &scenes(), scene_target);
    fuzz("mesh readers", seed + 1, 1_000_000, &meshes(), mesh_target);
    budget::set_max_memory(8 << 20);
    fuzz("deck writer", seed + 2, 10_000, &coarse_scenes(), deck_target);
}
