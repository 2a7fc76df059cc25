//! Mesh generation against the exact Evans–Fung surface, the quality report, OFF/OBJ I/O with
//! every error kind, cells and multi-cell membranes, and the `rbc mesh` command.
//!
//! The largest mesh (Nv = 23,867) takes about a second at the test profile's opt-level 2.
mod common;

use rbc::mesh::io::{self, Format, ReadOptions};
use rbc::mesh::{generate, quality, Mesh, MeshError};
use rbc::model::cell::{CellError, CellKind, Membrane, Placement, ReferenceShape, Role};
use rbc::Vec3;
use std::f64::consts::PI;
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------
// The exact surface, computed here independently of the generator: the Evans–Fung profile as
// printed, `z(r) = D0 √(1 - 4r²/D0²) (a0 + a1 r²/D0² + a2 r⁴/D0⁴)`, integrated as a surface of
// revolution with r = (D0/2) sin θ (smooth in θ up to the rim), by composite Simpson.

const D0: f64 = 7.82;
const A0: f64 = 0.0518;
const A1: f64 = 2.0026;
const A2: f64 = -4.491;

fn half_thickness(r: f64) -> f64 {
    let s = r * r / (D0 * D0);
    D0 * (1.0 - 4.0 * s).max(0.0).sqrt() * (A0 + A1 * s + A2 * s * s)
}

/// `(r, z, dr/dθ, dz/dθ)` of the upper half at polar angle θ ∈ [0, π/2].
fn profile(theta: f64) -> (f64, f64, f64, f64) {
    let (sin, cos) = theta.sin_cos();
    let r = 0.5 * D0 * sin;
    let s = sin * sin / 4.0; // r²/D0²
    let p = A0 + A1 * s + A2 * s * s;
    let dp_ds = A1 + 2.0 * A2 * s;
    let ds = sin * cos / 2.0;
    (r, D0 * cos * p, 0.5 * D0 * cos, D0 * (-sin * p + cos * dp_ds * ds))
}

fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n).map(|k| f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 }).sum();
    (f(a) + f(b) + inner) * h / 3.0
}

/// Exact area and volume of the cell (both halves).
fn exact_area_volume() -> (f64, f64) {
    let area = 2.0 * simpson(|t| { let (r, _, dr, dz) = profile(t); 2.0 * PI * r * dr.hypot(dz) }, 0.0, PI / 2.0, 20_000);
    let volume = 2.0 * simpson(|t| { let (r, z, dr, _) = profile(t); 2.0 * PI * r * z * dr }, 0.0, PI / 2.0, 20_000);
    (area, volume)
}

/// Largest thickness and where: golden-section search of z(r) on the rim side of the dimple.
fn exact_max_thickness() -> (f64, f64) {
    let (mut a, mut b) = (1.0, 3.8);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if half_thickness(c) > half_thickness(d) { b = d } else { a = c }
    }
    let r = 0.5 * (a + b);
    (2.0 * half_thickness(r), r)
}

fn mesh(nv: usize) -> &'static Mesh {
    static MESHES: OnceLock<Vec<(usize, Mesh)>> = OnceLock::new();
    let all = MESHES.get_or_init(|| [100, 500, 2000, 23_867].map(|n| (n, generate::biconcave(n).unwrap())).to_vec());
    &all.iter().find(|(n, _)| *n == nv).expect("a precomputed Nv").1
}

// ---------------------------------------------------------------------------------------------
// Generation

#[test]
fn quadrature_reproduces_the_papers_exact_surface() {
    let (area, volume) = exact_area_volume();
    assert!((area - 134.1).abs() < 0.05, "area {area}");
    assert!((volume - 94.1).abs() < 0.05, "volume {volume}");
    let (thickness, r) = exact_max_thickness();
    assert!((thickness - 2.57).abs() < 0.005 && (r - 2.74).abs() < 0.005, "{thickness} at {r}");
    assert!((2.0 * half_thickness(0.0) - 0.81).abs() < 0.001);
}

#[test]
fn every_vertex_lies_on_the_analytic_surface() {
    for nv in [100, 500, 23_867] {
        for (v, p) in mesh(nv).vertices.iter().enumerate() {
            // Implicit form, well conditioned up to the rim: z² = D0² (1 - 4s) P(s)², s = r²/D0².
            let s = (p.x * p.x + p.y * p.y) / (D0 * D0);
            let residual = p.z * p.z - D0 * D0 * (1.0 - 4.0 * s) * (A0 + A1 * s + A2 * s * s).powi(2);
            assert!(residual.abs() < 1e-12 && s <= 0.25 + 1e-15, "Nv {nv} vertex {v} {p:?}: residual {residual:e}");
        }
    }
    let sphere = generate::sphere(777, 2.5).unwrap();
    assert!(sphere.vertices.iter().all(|p| (p.norm() - 2.5).abs() < 1e-13));
}

#[test]
fn fine_mesh_matches_exact_area_volume_and_thickness() {
    let m = mesh(23_867);
    let r = quality::report(m).unwrap();
    let (area, volume) = exact_area_volume();
    assert!((r.area_um2 / area - 1.0).abs() < 0.01, "area {} vs {area}", r.area_um2);
    assert!((r.volume_um3 / volume - 1.0).abs() < 0.01, "volume {} vs {volume}", r.volume_um3);
    assert_eq!(r.euler_characteristic, 2);

    let (thickness, r_max) = exact_max_thickness();
    let h = r.edge_length_um.mean;
    let top = m.vertices.iter().max_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
    let bottom = m.vertices.iter().min_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
    assert!(((top.z - bottom.z) / thickness - 1.0).abs() < 0.01, "max thickness {}", top.z - bottom.z);
    assert!((top.x.hypot(top.y) - r_max).abs() < 2.0 * h, "thickest at r = {}", top.x.hypot(top.y));
    // Centre thickness: the vertices nearest the axis on either side.
    let nearest = |upper: bool| {
        m.vertices.iter().filter(|p| (p.z > 0.0) == upper).min_by(|a, b| a.xy().norm().total_cmp(&b.xy().norm())).unwrap()
    };
    let centre = nearest(true).z - nearest(false).z;
    assert!((centre / 0.81 - 1.0).abs() < 0.01, "centre thickness {centre}");
    assert!((r.bounding_box_um[0] / D0 - 1.0).abs() < 0.01);
}

#[test]
fn area_and_volume_deficits_shrink_as_h_squared() {
    // An inscribed polyhedron misses O(h²) of area and volume; h² ∝ 1/Nv.
    let (area, volume) = exact_area_volume();
    let deficit = |nv: usize| {
        let m = mesh(nv);
        (1.0 - m.area() / area, 1.0 - m.volume() / volume)
    };
    let (a500, v500) = deficit(500);
    let (a2000, v2000) = deficit(2000);
    let (a_fine, v_fine) = deficit(23_867);
    for d in [a500, v500, a2000, v2000, a_fine, v_fine] {
        assert!(d > 0.0, "an inscribed mesh must underestimate, deficit {d}");
    }
    for (coarse, fine, ratio) in [(a500, a2000, 4.0), (v500, v2000, 4.0), (a2000, a_fine, 23_867.0 / 2000.0)] {
        let observed = coarse / fine;
        assert!((observed / ratio - 1.0).abs() < 0.25, "deficit ratio {observed}, expected about {ratio}");
    }
}

#[test]
fn generated_meshes_are_uniform_with_no_thin_triangles() {
    for nv in [100, 500, 2000, 23_867] {
        let r = quality::report(mesh(nv)).unwrap();
        let e = &r.edge_length_um;
        assert!(r.min_angle_deg > 35.0 && r.max_angle_deg < 100.0, "Nv {nv}: angles {} to {}", r.min_angle_deg, r.max_angle_deg);
        assert!(e.min / e.mean > 0.75 && e.max / e.mean < 1.35, "Nv {nv}: edges {e:?}");
        assert!(e.std / e.mean < 0.11, "Nv {nv}: edges {e:?}");
        let a = &r.triangle_area_um2;
        assert!(a.min / a.mean > 0.75 && a.max / a.mean < 1.35, "Nv {nv}: areas {a:?}");
        assert_eq!(r.triangles_below_30_deg, 0);
    }
}

#[test]
fn spacing_is_uniform_from_dimple_to_rim() {
    // Mean edge length in radial bands (by edge midpoint) must not depend on where the band
    // is, although the map from the sphere stretches the rim differently from the dimple.
    let m = mesh(23_867);
    let topo = m.validate().unwrap();
    let mean = common::mean_edge(m, &topo);
    let bands = [0.0, 1.0, 2.0, 3.0, 3.5, 3.8, 4.0];
    let mut sums = vec![(0.0, 0usize); bands.len() - 1];
    for &[a, b] in &topo.edges {
        let (p, q) = (m.vertices[a as usize], m.vertices[b as usize]);
        let r = ((p + q) / 2.0).xy().norm();
        let k = bands.windows(2).position(|w| r >= w[0] && r < w[1]).unwrap();
        sums[k].0 += (q - p).norm();
        sums[k].1 += 1;
    }
    for (k, (sum, n)) in sums.iter().enumerate() {
        let band_mean = sum / *n as f64 / mean;
        assert!((band_mean - 1.0).abs() < 0.02, "band {k}: mean edge {band_mean} of the overall mean");
    }
}

#[test]
fn topology_counts_and_valences_obey_euler() {
    for nv in [100, 500, 2000] {
        let m = mesh(nv);
        let topo = m.validate().unwrap();
        let r = quality::report(m).unwrap();
        assert_eq!((r.nv, r.triangles, r.edges), (nv, 2 * nv - 4, 3 * nv - 6));
        assert_eq!(r.edges, topo.edges.len());
        assert_eq!(r.euler_characteristic, 2);
        // Σ (6 - valence) = 6 χ = 12 for a closed triangulation; valence sums to 2E.
        let charge: i64 = r.valence.iter().map(|(&v, &n)| (6 - v as i64) * n as i64).sum();
        assert_eq!(charge, 12);
        assert_eq!(r.valence.values().sum::<usize>(), nv);
    }
    let sphere = quality::report(&generate::sphere(12, 1.0).unwrap()).unwrap();
    assert_eq!(sphere.valence.get(&5), Some(&12), "12 vertices on a sphere form an icosahedron");
}

#[test]
fn generation_is_deterministic() {
    assert_eq!(&generate::biconcave(500).unwrap(), mesh(500));
}

#[test]
fn sphere_deficits_match_the_inscribed_polyhedron_theory() {
    // A flat triangle with vertices on a sphere of radius R, circumradius ρ, lies at distance
    // d = √(R² - ρ²) from the centre; its radial projection onto the sphere has area element
    // R² d / (d² + s²)^(3/2) ≈ 1 + ρ²/R² - 3s²/(2R²) per unit triangle area (s: distance from
    // the foot of the perpendicular). For an equilateral triangle of side h (ρ² = h²/3,
    // ⟨s²⟩ = h²/12) the area deficit is 5h²/(24R²), and the volume deficit of the cones,
    // 1 - (d/R)(A_triangle/A_patch), is ρ²/(2R²) + 5h²/(24R²) = 3h²/(8R²).
    for nv in [500, 2000] {
        let radius = 2.0;
        let m = generate::sphere(nv, radius).unwrap();
        let topo = m.validate().unwrap();
        let h2 = topo.edges.iter().map(|e| (m.vertices[e[1] as usize] - m.vertices[e[0] as usize]).norm_squared()).sum::<f64>()
            / topo.edges.len() as f64;
        let area_deficit = 1.0 - m.area() / (4.0 * PI * radius * radius);
        let volume_deficit = 1.0 - m.volume() / (4.0 / 3.0 * PI * radius.powi(3));
        let (area_theory, volume_theory) = (5.0 / 24.0 * h2 / (radius * radius), 3.0 / 8.0 * h2 / (radius * radius));
        assert!((area_deficit / area_theory - 1.0).abs() < 0.05, "Nv {nv}: area deficit {area_deficit}, theory {area_theory}");
        assert!((volume_deficit / volume_theory - 1.0).abs() < 0.05, "Nv {nv}: volume deficit {volume_deficit}, theory {volume_theory}");
        let r = quality::report(&m).unwrap();
        assert!(r.min_angle_deg > 35.0, "{}", r.min_angle_deg);
    }
}

#[test]
fn invalid_generation_requests_are_errors() {
    assert!(matches!(generate::biconcave(11), Err(MeshError::Generation(_))));
    assert!(matches!(generate::sphere(11, 1.0), Err(MeshError::Generation(_))));
    for radius in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(generate::sphere(100, radius), Err(MeshError::Generation(_))), "radius {radius}");
    }
    // Negative thickness at the rim (P(1/4) < 0).
    let flat = generate::EvansFung { a2: -20.0, ..Default::default() };
    let err = generate::biconcave_with(500, &flat).unwrap_err();
    assert!(err.to_string().contains("negative thickness"), "{err}");
    assert!(generate::biconcave_with(500, &generate::EvansFung { d0: -1.0, ..Default::default() }).is_err());
}

#[test]
fn every_vertex_count_from_small_to_large_gives_a_valid_mesh() {
    for nv in (12..200).chain([499, 501, 1001, 4321]) {
        let m = generate::biconcave(nv).unwrap_or_else(|e| panic!("Nv {nv}: {e}"));
        assert_eq!(m.nv(), nv);
        m.validate().unwrap();
        let r = quality::report(&m).unwrap();
        assert!(r.min_angle_deg > 30.0, "Nv {nv}: min angle {}", r.min_angle_deg);
        // Even a coarse mesh keeps both dimples: its shape stays near the cell's (reduced
        // volume 0.644), not a flattened ring.
        assert!(r.reduced_volume > 0.5, "Nv {nv}: reduced volume {}", r.reduced_volume);
    }
    for nv in 12..100 {
        generate::sphere(nv, 1.0).unwrap_or_else(|e| panic!("sphere Nv {nv}: {e}"));
    }
}

// ---------------------------------------------------------------------------------------------
// Quality report

#[test]
fn report_of_a_regular_octahedron_is_exact() {
    let m = octahedron();
    let r = quality::report(&m).unwrap();
    let edge = 2f64.sqrt();
    assert_eq!((r.nv, r.triangles, r.edges, r.euler_characteristic), (6, 8, 12, 2));
    assert!((r.edge_length_um.min - edge).abs() < 1e-15 && (r.edge_length_um.max - edge).abs() < 1e-15);
    assert!(r.edge_length_um.std < 1e-15 && r.edge_length_um.spread < 1e-14);
    assert!((r.min_angle_deg - 60.0).abs() < 1e-12 && (r.max_angle_deg - 60.0).abs() < 1e-12);
    assert!((r.area_um2 - 8.0 * 3f64.sqrt() / 4.0 * 2.0).abs() < 1e-14);
    assert!((r.volume_um3 - 4.0 / 3.0).abs() < 1e-15);
    assert_eq!(r.valence.into_iter().collect::<Vec<_>>(), vec![(4, 6)]);
    assert_eq!(r.bounding_box_um, [2.0, 2.0, 2.0]);
}

#[test]
fn report_measures_a_known_bad_triangle() {
    // A right isosceles triangle (45°, 45°, 90°) and a 3-4-5 triangle's angles.
    let angles = quality::triangle_angles_deg([Vec3::zeros(), Vec3::new(4.0, 0.0, 0.0), Vec3::new(0.0, 3.0, 0.0)]);
    assert!((angles[0] - 90.0).abs() < 1e-12);
    assert!((angles[1] - (3.0f64 / 4.0).atan().to_degrees()).abs() < 1e-12);
    assert!((angles.iter().sum::<f64>() - 180.0).abs() < 1e-12);
    let mut m = octahedron();
    m.vertices[0] *= 3.0; // stretches the four triangles around vertex 0
    let r = quality::report(&m).unwrap();
    let long = (9.0f64 + 1.0).sqrt();
    assert!((r.edge_length_um.max - long).abs() < 1e-14);
    assert!((r.edge_length_um.spread - (long - 2f64.sqrt()) / r.edge_length_um.mean).abs() < 1e-14);
    assert!(r.min_angle_deg < 30.0 && r.triangles_below_30_deg == 4);
}

#[test]
fn report_serializes_with_its_field_names() {
    let r = quality::report(mesh(100)).unwrap();
    let json = serde_json::to_value(&r).unwrap();
    for key in ["nv", "triangles", "edges", "area_um2", "volume_um3", "min_angle_deg", "max_angle_deg", "valence", "edge_length_um"] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    let back: quality::QualityReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, r);
}

#[test]
fn report_rejects_out_of_range_indices() {
    let mut m = octahedron();
    m.triangles[3][1] = 6;
    assert_eq!(quality::report(&m).unwrap_err(), MeshError::VertexOutOfRange { triangle: 3, vertex: 6, nv: 6 });
}

// ---------------------------------------------------------------------------------------------
// File I/O

/// The regular octahedron with vertices ±e_k, outward triangles.
fn octahedron() -> Mesh {
    let vertices = vec![
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 0.0, -1.0),
    ];
    let triangles = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    Mesh { vertices, triangles }
}

const TETRA_OFF: &str = "OFF\n# a tetrahedron\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

fn off(text: &str) -> Result<Mesh, MeshError> {
    io::parse(text, Format::Off, "t.off", &ReadOptions::default())
}

fn obj(text: &str) -> Result<Mesh, MeshError> {
    io::parse(text, Format::Obj, "t.obj", &ReadOptions::default())
}

fn parse_error(result: Result<Mesh, MeshError>) -> (String, usize, String) {
    match result {
        Err(MeshError::Parse { path, line, message }) => (path, line, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

/// The validation error wrapped in `InFile`, and the full message.
fn invalid(result: Result<Mesh, MeshError>) -> (MeshError, String) {
    match result {
        Err(e @ MeshError::InFile { .. }) => {
            let message = e.to_string();
            let MeshError::InFile { error, .. } = e else { unreachable!() };
            (*error, message)
        }
        other => panic!("expected an invalid-mesh error, got {other:?}"),
    }
}

#[test]
fn round_trips_are_exact() {
    for m in [mesh(500).clone(), generate::sphere(300, 1.7).unwrap(), octahedron()] {
        for format in [Format::Off, Format::Obj] {
            let text = io::to_text(&m, format).unwrap();
            let back = io::parse(&text, format, "round-trip", &ReadOptions::default()).unwrap();
            assert_eq!(back, m, "{format:?}");
        }
    }
}

#[test]
fn files_are_written_and_read_by_extension() {
    let dir = std::env::temp_dir().join(format!("rbc-mesh-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = mesh(100);
    for name in ["cell.off", "cell.obj", "CELL.OBJ"] {
        let path = dir.join(name);
        io::write(m, &path).unwrap();
        assert_eq!(&io::read(&path, &ReadOptions::default()).unwrap(), m, "{name}");
    }
    let unknown = io::write(m, &dir.join("cell.stl")).unwrap_err();
    assert!(matches!(unknown, MeshError::Io { ref path, .. } if path.ends_with("cell.stl")), "{unknown}");
    let missing = io::read(&dir.join("missing.off"), &ReadOptions::default()).unwrap_err();
    assert!(matches!(missing, MeshError::Io { ref path, .. } if path.ends_with("missing.off")), "{missing}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn off_reads_comments_counts_on_the_header_line_and_face_colours() {
    let m = off(TETRA_OFF).unwrap();
    assert_eq!((m.nv(), m.triangles.len()), (4, 4));
    assert!((m.volume() - 1.0 / 6.0).abs() < 1e-15);
    let same_line = "OFF 4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1 # apex\n3 0 2 1 255 0 0\n3 0 1 3\n\n3 0 3 2\n3 1 2 3\n";
    assert_eq!(off(same_line).unwrap(), m);
}

#[test]
fn off_errors_name_the_file_and_line() {
    let cases: &[(&str, usize, &str)] = &[
        ("", 1, "empty file"),
        ("COFF\n4 4 6\n", 1, "expected the header `OFF`"),
        ("OFF\n", 1, "missing the counts"),
        ("OFF\nfour 4 6\n", 2, "vertex count must be a non-negative integer"),
        ("OFF\n4 4 6 1\n", 2, "extra values"),
        ("OFF\n4 4 6\n0 0\n", 3, "expected a vertex `x y z`, found 2 values"),
        ("OFF\n4 4 6\n0 0 0\n1 zero 0\n", 4, "expected a number, found `zero`"),
        ("OFF\n4 4 6\n0 0 0\n1 nan 0\n", 4, "non-finite coordinate"),
        ("OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n", 5, "ends after 3 of its 4 vertices"),
        ("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 0 1 2 3\n", 7, "a face with 4 vertices: only triangles"),
        ("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1\n", 7, "needs 3 vertex indices"),
        ("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 4\n", 7, "vertex index 4 is out of range"),
        ("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 -1\n", 7, "expected a vertex index, found `-1`"),
        ("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2 red\n", 7, "unexpected `red`"),
        ("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n", 7, "ends after 1 of its 2 faces"),
        ("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n", 8, "unexpected data after the 1 faces"),
    ];
    for &(text, line, message) in cases {
        let (path, got_line, got) = parse_error(off(text));
        assert_eq!(path, "t.off");
        assert_eq!(got_line, line, "{text:?}: {got}");
        assert!(got.contains(message), "{text:?}: `{got}` lacks `{message}`");
        let full = MeshError::Parse { path, line, message: got }.to_string();
        assert!(full.starts_with(&format!("t.off:{line}: ")), "{full}");
    }
}

#[test]
fn obj_reads_slash_forms_negative_indices_and_ignores_other_statements() {
    let text = "# tetrahedron\nmtllib x.mtl\no tet\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0 0.5 0.5 0.5\nv 0 0 1\n\
                vt 0 0\nvn 0 0 1\ng side\ns off\nusemtl red\nf 1/1 3/1 2/1\nf 1//1 2//1 4//1\nf -4/1/1 -1/1/1 -2/1/1\nf 2 3 4\n";
    let m = obj(text).unwrap();
    assert_eq!(m, off(TETRA_OFF).unwrap());
    // A face may use vertices defined after it.
    let forward = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
    assert_eq!(obj(forward).unwrap(), m);
}

#[test]
fn obj_errors_name_the_file_and_line() {
    let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
    let cases: Vec<(String, usize, &str)> = vec![
        (format!("{v}f 1 2 3 4\n"), 5, "a face with 4 vertices: only triangles"),
        (format!("{v}f 1 2\n"), 5, "a face with 2 vertices"),
        (format!("{v}f 1 2 0\n"), 5, "vertex index 0: OBJ indices start at 1"),
        (format!("{v}f 1 2 -5\n"), 5, "relative vertex index -5 reaches before the first vertex"),
        (format!("{v}f 1 2 x/1\n"), 5, "expected a vertex index in `x/1`"),
        (format!("{v}f 1 2 3\nf 1 2 9\n"), 6, "vertex index 9 is out of range: the file has 4 vertices"),
        ("v 0 0\n".to_string(), 1, "found 2 values"),
        ("v 0 0 0 2\n".to_string(), 1, "vertex weight w = 2"),
        ("v 0 0 0\nv 0 inf 0\n".to_string(), 2, "non-finite coordinate"),
    ];
    for (text, line, message) in cases {
        let (path, got_line, got) = parse_error(obj(&text));
        assert_eq!(path, "t.obj");
        assert_eq!(got_line, line, "{text:?}: {got}");
        assert!(got.contains(message), "{text:?}: `{got}` lacks `{message}`");
    }
}

#[test]
fn invalid_surfaces_are_rejected_naming_the_element_and_its_line() {
    let head = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"; // vertex v is on line v + 3
    // Open: the last face is missing.
    let (e, msg) = invalid(off("OFF\n4 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n"));
    assert!(matches!(e, MeshError::OpenEdge { .. }), "{e}");
    assert_eq!(e, MeshError::OpenEdge { a: 2, b: 1, triangle: 0 });
    assert!(msg.starts_with("t.off: edge (2, 1)") && msg.contains("triangle 0: line 7"), "{msg}");
    // Inconsistent: one face reversed.
    let (e, msg) = invalid(off(&format!("{head}3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 3 2\n")));
    assert!(matches!(e, MeshError::InconsistentOrientation { .. }), "{e}");
    assert!(msg.contains("line 10"), "{msg}");
    // Repeated vertex in a face.
    let (e, msg) = invalid(off(&format!("{head}3 0 2 1\n3 0 1 3\n3 0 3 3\n3 1 2 3\n")));
    assert_eq!(e, MeshError::RepeatedVertex { triangle: 2, vertices: [0, 3, 3] });
    assert!(msg.contains("triangle 2: line 9"), "{msg}");
    // Non-manifold edge: a fin (a third triangle on edge 0-1) on a closed tetrahedron.
    let fin = "OFF\n5 6 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0 -1 -1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 4 1\n3 0 1 4\n";
    let (e, _) = invalid(off(fin));
    assert!(matches!(e, MeshError::NonManifoldEdge { count: 3, .. } | MeshError::NonManifoldEdge { count: 4, .. }), "{e}");
    // Non-manifold vertex: two tetrahedra sharing only vertex 0.
    let bowtie = "OFF\n7 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n-1 0 0\n0 -1 0\n0 0 -1\n\
                  3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 4 5\n3 0 6 4\n3 0 5 6\n3 4 6 5\n";
    let (e, msg) = invalid(off(bowtie));
    assert_eq!(e, MeshError::NonManifoldVertex { vertex: 0 });
    assert!(msg.contains("vertex 0: line 3"), "{msg}");
    // Isolated vertex.
    let (e, msg) = invalid(off("OFF\n5 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 5 5\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"));
    assert_eq!(e, MeshError::IsolatedVertex { vertex: 4 });
    assert!(msg.contains("vertex 4: line 7"), "{msg}");
    // Degenerate: the apex in the plane of face (0, 1) and collinear with them.
    let (e, msg) = invalid(off("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0.5 0 0\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"));
    assert!(matches!(e, MeshError::DegenerateTriangle { triangle: 1, .. }), "{e:?}");
    assert!(msg.contains("triangle 1: line 8"), "{msg}");
    // Genus: a torus-like closed surface is out of scope here; a doubly covered tetrahedron
    // (both orientations of every face) fails as non-manifold, checked above. Two separate
    // tetrahedra have χ = 4.
    let two = "OFF\n8 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n\
               3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 4 6 5\n3 4 5 7\n3 4 7 6\n3 5 6 7\n";
    let (e, _) = invalid(off(two));
    assert!(matches!(e, MeshError::NotGenusZero { chi: 4, .. }), "{e}");
    // OBJ vertex numbers are reported 1-based too.
    let (e, msg) = invalid(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 5 5 5\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"));
    assert_eq!(e, MeshError::IsolatedVertex { vertex: 4 });
    assert!(msg.contains("vertex 4 (OBJ index 5): line 5"), "{msg}");
}

#[test]
fn inward_meshes_are_flipped_only_on_request() {
    let inward = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n";
    let (e, _) = invalid(off(inward));
    assert!(matches!(e, MeshError::InwardOrientation { volume } if (volume + 1.0 / 6.0).abs() < 1e-15), "{e}");
    let flipped = io::parse(inward, Format::Off, "t.off", &ReadOptions { flip_inward: true }).unwrap();
    assert!((flipped.volume() - 1.0 / 6.0).abs() < 1e-15);
    // An outward mesh is left alone by the option.
    assert_eq!(io::parse(TETRA_OFF, Format::Off, "t.off", &ReadOptions { flip_inward: true }).unwrap(), off(TETRA_OFF).unwrap());
}

// ---------------------------------------------------------------------------------------------
// Cells

fn shape(nv: usize) -> ReferenceShape {
    ReferenceShape::new(mesh(nv).clone()).unwrap()
}

#[test]
fn two_component_cell_has_coincident_partnered_networks() {
    let s = shape(500);
    let nv = 500u32;
    let mut membrane = Membrane::new();
    assert_eq!(membrane.add_cell(&s, CellKind::TwoComponent, Placement::identity()).unwrap(), 0);
    let cell = &membrane.cells[0];
    assert_eq!((cell.molecule, cell.first, cell.nv, cell.particles()), (1, 0, nv, 0..1000));
    assert_eq!(membrane.positions.len(), 1000);
    for j in 0..nv as usize {
        assert_eq!(membrane.positions[j], membrane.positions[j + 500], "d0 = 0 at vertex {j}");
        assert_eq!(membrane.positions[j], s.mesh.vertices[j]);
        assert_eq!((membrane.role[j], membrane.role[j + 500]), (Role::Bilayer, Role::Cytoskeleton));
        assert_eq!(membrane.coupling.pairs[j], [j as u32 + nv, j as u32]);
    }
    let (b, c) = (&membrane.bilayer, &membrane.cytoskeleton);
    assert_eq!((b.edges.len(), b.triangles.len(), b.dihedrals.len()), (1494, 996, 1494));
    // Same connectivity, cytoskeleton ids shifted by Nv.
    assert_eq!(c.edges, b.edges.iter().map(|e| e.map(|v| v + nv)).collect::<Vec<_>>());
    assert_eq!(c.triangles, b.triangles.iter().map(|t| t.map(|v| v + nv)).collect::<Vec<_>>());
    assert_eq!(c.dihedrals, b.dihedrals.iter().map(|d| d.map(|v| v + nv)).collect::<Vec<_>>());
    assert!(b.edges.iter().flatten().all(|&v| v < nv) && c.edges.iter().flatten().all(|&v| v >= nv));
    assert_eq!(b.edge_l0, c.edge_l0);
    assert!(membrane.combined.edges.is_empty());
    // Each connection's search triangles are exactly the bilayer triangles around its partner.
    for (k, &[_, partner]) in membrane.coupling.pairs.iter().enumerate() {
        let near = membrane.coupling.near(k);
        let around: Vec<u32> = (0..b.triangles.len() as u32).filter(|&t| b.triangles[t as usize].contains(&partner)).collect();
        let mut sorted = near.to_vec();
        sorted.sort_unstable();
        assert_eq!(sorted, around, "connection {k}");
    }
    assert!((membrane.cell_volumes(&membrane.positions)[0] - cell.volume0).abs() < 1e-12 * cell.volume0);
    assert!((cell.area0 - mesh(500).area()).abs() < 1e-12 * cell.area0);
}

#[test]
fn reference_geometry_is_kept_apart_from_start_positions() {
    let s = shape(500);
    let mut membrane = Membrane::new();
    let inflated: Vec<Vec3> = s.mesh.vertices.iter().map(|p| p * 1.1).collect();
    membrane.add_cell_from(&s, CellKind::TwoComponent, Placement::identity(), &inflated).unwrap();
    let x = &membrane.positions;
    let b = &membrane.bilayer;
    for (e, &[i, j]) in b.edges.iter().enumerate() {
        // l0 is the reference length, measured here from the reference mesh itself.
        let reference = (s.mesh.vertices[j as usize] - s.mesh.vertices[i as usize]).norm();
        assert!((b.edge_l0[e] - reference).abs() < 1e-15);
        assert!(((x[j as usize] - x[i as usize]).norm() - 1.1 * reference).abs() < 1e-13);
    }
    for (t, tri) in b.triangles.iter().enumerate() {
        let [p, q, r] = tri.map(|v| s.mesh.vertices[v as usize]);
        assert!((b.triangle_a0[t] - 0.5 * (q - p).cross(&(r - p)).norm()).abs() < 1e-15);
    }
    let cell = &membrane.cells[0];
    assert!((cell.volume0 - mesh(500).volume()).abs() < 1e-12);
    assert!((membrane.cell_volumes(x)[0] / cell.volume0 - 1.331).abs() < 1e-12);
    assert!((membrane.cell_areas(x)[0] / cell.area0 - 1.21).abs() < 1e-12);

    let err = membrane.add_cell_from(&s, CellKind::TwoComponent, Placement::identity(), &inflated[..10]).unwrap_err();
    assert_eq!(err, CellError::StartPositionCount { expected: 500, got: 10 });
    let mut bad = inflated.clone();
    bad[7].y = f64::NAN;
    assert_eq!(membrane.add_cell_from(&s, CellKind::OneComponent, Placement::identity(), &bad).unwrap_err(), CellError::NonFiniteStart { vertex: 7 });
    assert_eq!(membrane.cells.len(), 1, "failed additions leave the membrane unchanged");
    assert_eq!(membrane.positions.len(), 1000);
}

#[test]
fn scenes_concatenate_cells_with_offsets_and_placements() {
    let big = shape(500);
    let small = shape(100);
    let turn = nalgebra::UnitQuaternion::from_axis_angle(&Vec3::x_axis(), 0.7);
    let moved = Placement { rotation: turn, translation: Vec3::new(10.0, -3.0, 2.0) };
    let mut m = Membrane::new();
    m.add_cell(&big, CellKind::TwoComponent, Placement::identity()).unwrap();
    m.add_cell(&small, CellKind::OneComponent, moved).unwrap();
    m.add_cell(&small, CellKind::TwoComponent, Placement::at(Vec3::new(0.0, 20.0, 0.0))).unwrap();

    let firsts: Vec<(u32, u32)> = m.cells.iter().map(|c| (c.first, c.molecule)).collect();
    assert_eq!(firsts, vec![(0, 1), (1000, 2), (1100, 3)]);
    assert_eq!(m.positions.len(), 1300);
    assert_eq!(m.cells[2].particles(), 1100..1300);
    for (i, &cell) in m.particle_cell.iter().enumerate() {
        assert!(m.cells[cell as usize].particles().contains(&i), "particle {i}");
    }
    assert!(m.role[1000..1100].iter().all(|&r| r == Role::Combined));
    // The one-component cell: its own network, ids from 1000, rigidly placed.
    let c = &m.combined;
    assert_eq!((c.edges.len(), c.triangles.len()), (294, 196));
    assert!(c.edges.iter().flatten().all(|&v| (1000..1100).contains(&v)));
    assert!(c.triangle_cell.iter().all(|&k| k == 1));
    for j in 0..100 {
        let expected = turn.to_rotation_matrix() * small.mesh.vertices[j] + Vec3::new(10.0, -3.0, 2.0);
        assert!((m.positions[1000 + j] - expected).norm() < 1e-13);
    }
    for (e, &[i, j]) in c.edges.iter().enumerate() {
        assert!(((m.positions[j as usize] - m.positions[i as usize]).norm() - c.edge_l0[e]).abs() < 1e-13);
    }
    // Third cell: bilayer 1100..1200, cytoskeleton 1200..1300, its elements after cell 0's.
    let third = &m.cells[2];
    assert_eq!(third.edges, 1494..1494 + 294);
    assert_eq!(&m.bilayer.edges[third.edges.clone()], &small.topology.edges.iter().map(|e| e.map(|v| v + 1100)).collect::<Vec<_>>()[..]);
    assert_eq!(m.cytoskeleton.edges[third.edges.start], small.topology.edges[0].map(|v| v + 1200));
    assert_eq!(m.coupling.pairs[500], [1200, 1100]);
    assert!(m.coupling.near(500).iter().all(|&t| m.bilayer.triangle_cell[t as usize] == 2 && m.bilayer.triangles[t as usize].contains(&1100)));
    // Per-cell volumes from the triangle → cell arrays are those of each cell alone.
    let volumes = m.cell_volumes(&m.positions);
    for (k, cell) in m.cells.iter().enumerate() {
        assert!((volumes[k] / cell.volume0 - 1.0).abs() < 1e-12, "cell {k}: {} vs {}", volumes[k], cell.volume0);
    }
    assert!((volumes[0] - volumes[1]).abs() > 1.0, "different cells, different volumes");
}

#[test]
fn reference_shape_rejects_invalid_meshes() {
    let mut m = octahedron();
    m.triangles[0].swap(1, 2);
    assert!(matches!(ReferenceShape::new(m), Err(MeshError::InconsistentOrientation { .. })));
}

// ---------------------------------------------------------------------------------------------
// The command

fn rbc(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rbc")).args(args).output().expect("run rbc")
}

#[test]
fn cli_json_report() {
    let out = rbc(&["mesh", "--nv", "500", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["nv"], 500);
    assert_eq!(json["triangles"], 996);
    assert_eq!(json["edges"], 1494);
    assert_eq!(json["euler_characteristic"], 2);
    let (area, volume) = exact_area_volume();
    let a = json["area_um2"].as_f64().unwrap();
    let v = json["volume_um3"].as_f64().unwrap();
    assert!(a < area && a / area > 0.98 && v < volume && v / volume > 0.98, "{a} {v}");
    assert!(json["min_angle_deg"].as_f64().unwrap() > 35.0);
    assert!(json["edge_length_um"]["mean"].as_f64().unwrap() > 0.0);

    let sphere = rbc(&["mesh", "--nv", "200", "--shape", "sphere", "--radius", "2", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&sphere.stdout).unwrap();
    let a = json["area_um2"].as_f64().unwrap();
    assert!(a < 16.0 * PI && a > 0.97 * 16.0 * PI, "{a}");
}

#[test]
fn cli_writes_and_reads_meshes_and_reports_errors() {
    let dir = std::env::temp_dir().join(format!("rbc-mesh-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cell.obj");
    let file = file.to_str().unwrap();
    let out = rbc(&["mesh", "--nv", "300", "-o", file]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(table.contains("µm²") && table.contains("Euler characteristic"), "{table}");
    let read = rbc(&["mesh", "--input", file, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
    assert_eq!(json["nv"], 300);
    assert_eq!(json["area_um2"].as_f64().unwrap(), generate::biconcave(300).unwrap().area());

    let bad = dir.join("bad.off");
    std::fs::write(&bad, "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 0 1 2 3\n").unwrap();
    let out = rbc(&["mesh", "--input", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.off:7:") && stderr.contains("only triangles"), "{stderr}");

    let inward = dir.join("inward.off");
    std::fs::write(&inward, "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n").unwrap();
    let out = rbc(&["mesh", "--input", inward.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--flip-inward"));
    let out = rbc(&["mesh", "--input", inward.to_str().unwrap(), "--flip-inward", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((json["volume_um3"].as_f64().unwrap() - 1.0 / 6.0).abs() < 1e-15);

    let help = String::from_utf8(rbc(&["mesh", "--help"]).stdout).unwrap();
    assert!(help.contains("lengths are µm") && help.contains("--flip-inward"), "{help}");

    for args in [&["mesh"][..], &["mesh", "--nv", "100", "--radius", "2"], &["mesh", "--nv", "10"]] {
        let out = rbc(args);
        assert!(!out.status.success(), "{args:?} should fail");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
