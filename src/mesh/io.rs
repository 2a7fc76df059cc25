//! Reading and writing meshes as OFF and OBJ files (vertices and triangles only).
//!
//! Reading is strict: a malformed line is a [`MeshError::Parse`] naming the file and line, and
//! a mesh that parses but is not a closed, consistently and outwardly oriented genus-0 surface
//! is a [`MeshError::InFile`] wrapping the [`Mesh::validate`] error, with the file lines of
//! the elements it names. An inward-oriented mesh is only reversed when
//! [`ReadOptions::flip_inward`] asks for it.
//!
//! - OFF: the header `OFF` (optionally followed by the counts on the same line), then
//!   `nv nf ne`, `nv` lines `x y z`, `nf` lines `3 i j k` with 0-based indices, optionally
//!   followed by a numeric face colour (ignored). `#` starts a comment.
//! - OBJ: `v x y z` (an optional weight `w = 1` or an RGB colour after the coordinates is
//!   ignored) and `f i j k`, each index `i`, `i/t`, `i//n` or `i/t/n`, 1-based, or negative
//!   (relative to the last vertex read so far). Other statements (`vt`, `vn`, `o`, `g`, `s`,
//!   `usemtl`, ...) are ignored. Line continuations (`\`) are not supported.
//!
//! Faces that are not triangles are rejected (naming the line) rather than split, since a
//! split changes the membrane's network.

use super::{Mesh, MeshError};
use crate::geom::Vec3;
use std::fmt::Write as _;
use std::path::Path;

/// A mesh file format, chosen from the file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Off,
    Obj,
}

impl Format {
    /// `.off` or `.obj`, in any letter case.
    pub fn from_path(path: &Path) -> Result<Format, MeshError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("off") => Ok(Format::Off),
            Some("obj") => Ok(Format::Obj),
            _ => Err(MeshError::Io {
                path: path.display().to_string(),
                message: "unknown mesh format: the file name must end in .off or .obj".into(),
            }),
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Reverse every triangle if the (consistently oriented) mesh encloses a negative volume.
    pub flip_inward: bool,
}

/// Reads and validates a mesh; the format follows the file extension.
pub fn read(path: &Path, options: &ReadOptions) -> Result<Mesh, MeshError> {
    let format = Format::from_path(path)?;
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| MeshError::Io { path: name.clone(), message: e.to_string() })?;
    parse(&text, format, &name, options)
}

/// Parses and validates mesh text; `name` is the file name used in error messages.
pub fn parse(text: &str, format: Format, name: &str, options: &ReadOptions) -> Result<Mesh, MeshError> {
    let parsed = match format {
        Format::Off => parse_off(text, name)?,
        Format::Obj => parse_obj(text, name)?,
    };
    let mut mesh = parsed.mesh;
    if options.flip_inward && mesh.volume() < 0.0 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
    }
    match mesh.validate() {
        Ok(_) => Ok(mesh),
        Err(error) => {
            let note = locate(&error, &parsed.vertex_lines, &parsed.face_lines, format);
            Err(MeshError::InFile { path: name.to_string(), error: Box::new(error), note })
        }
    }
}

/// Writes `mesh`; the format follows the file extension.
pub fn write(mesh: &Mesh, path: &Path) -> Result<(), MeshError> {
    let format = Format::from_path(path)?;
    let text = to_text(mesh, format)?;
    std::fs::write(path, text).map_err(|e| MeshError::Io { path: path.display().to_string(), message: e.to_string() })
}

/// The file text of `mesh`. Coordinates are written in Rust's shortest round-trip form, so
/// reading the text back gives the identical mesh.
pub fn to_text(mesh: &Mesh, format: Format) -> Result<String, MeshError> {
    if let Some(v) = mesh.vertices.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(MeshError::NonFiniteVertex { vertex: v });
    }
    let nv = mesh.nv();
    if let Some((t, &v)) =
        mesh.triangles.iter().enumerate().find_map(|(t, tri)| tri.iter().find(|&&v| v as usize >= nv).map(|v| (t, v)))
    {
        return Err(MeshError::VertexOutOfRange { triangle: t, vertex: v, nv });
    }
    let mut s = String::with_capacity(40 * (nv + mesh.triangles.len()));
    match format {
        Format::Off => {
            let _ = writeln!(s, "OFF\n{} {} 0", nv, mesh.triangles.len());
            for p in &mesh.vertices {
                let _ = writeln!(s, "{:?} {:?} {:?}", p.x, p.y, p.z);
            }
            for [a, b, c] in &mesh.triangles {
                let _ = writeln!(s, "3 {a} {b} {c}");
            }
        }
        Format::Obj => {
            let _ = writeln!(s, "# {} vertices, {} triangles; lengths in um", nv, mesh.triangles.len());
            for p in &mesh.vertices {
                let _ = writeln!(s, "v {:?} {:?} {:?}", p.x, p.y, p.z);
            }
            for [a, b, c] in &mesh.triangles {
                let _ = writeln!(s, "f {} {} {}", a + 1, b + 1, c + 1);
            }
        }
    }
    Ok(s)
}

/// A parsed mesh and the (1-based) file line of each vertex and face.
struct Parsed {
    mesh: Mesh,
    vertex_lines: Vec<usize>,
    face_lines: Vec<usize>,
}

/// Lines with comments stripped, numbered from 1, blank ones left out.
fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty())
}

fn parse_error(name: &str, line: usize, message: impl Into<String>) -> MeshError {
    MeshError::Parse { path: name.to_string(), line, message: message.into() }
}

fn coordinate(name: &str, line: usize, token: &str) -> Result<f64, MeshError> {
    match token.parse::<f64>() {
        Ok(c) if c.is_finite() => Ok(c),
        Ok(_) => Err(parse_error(name, line, format!("non-finite coordinate `{token}`"))),
        Err(_) => Err(parse_error(name, line, format!("expected a number, found `{token}`"))),
    }
}

fn count(name: &str, line: usize, token: Option<&str>, what: &str) -> Result<usize, MeshError> {
    let token = token.ok_or_else(|| parse_error(name, line, format!("missing the {what}")))?;
    token.parse().map_err(|_| parse_error(name, line, format!("the {what} must be a non-negative integer, found `{token}`")))
}

fn not_a_triangle(name: &str, line: usize, n: usize) -> MeshError {
    parse_error(name, line, format!("a face with {n} vertices: only triangles are supported"))
}

fn parse_off(text: &str, name: &str) -> Result<Parsed, MeshError> {
    let mut lines = content_lines(text);
    let (header_line, header) = lines.next().ok_or_else(|| parse_error(name, 1, "empty file: expected the OFF header"))?;
    let mut tokens = header.split_whitespace();
    match tokens.next() {
        Some("OFF") => {}
        Some(other) => {
            return Err(parse_error(
                name,
                header_line,
                format!("expected the header `OFF`, found `{other}` (only plain OFF with 3-D vertices is supported)"),
            ))
        }
        None => unreachable!("content lines are not blank"),
    }
    // The counts follow the header on the same line or on the next one.
    let (counts_line, counts): (usize, Vec<&str>) = match tokens.collect::<Vec<_>>() {
        rest if !rest.is_empty() => (header_line, rest),
        _ => {
            let (l, c) = lines.next().ok_or_else(|| parse_error(name, header_line, "missing the counts `nv nf ne`"))?;
            (l, c.split_whitespace().collect())
        }
    };
    if counts.len() > 3 {
        return Err(parse_error(name, counts_line, "expected the counts `nv nf ne`, found extra values"));
    }
    let nv = count(name, counts_line, counts.first().copied(), "vertex count")?;
    let nf = count(name, counts_line, counts.get(1).copied(), "face count")?;
    if let Some(&ne) = counts.get(2) {
        count(name, counts_line, Some(ne), "edge count")?;
    }
    // A vertex line takes at least 6 bytes (`0 0 0` and its end) and a face line 8: the
    // capacities are bounded by what the file can hold, so an absurd header allocates nothing
    // and fails at the line where the file ends.
    let (nv_fit, nf_fit) = (nv.min(text.len() / 6), nf.min(text.len() / 8));
    let mut last_line = counts_line;
    let mut vertices = Vec::with_capacity(nv_fit);
    let mut vertex_lines = Vec::with_capacity(nv_fit);
    for k in 0..nv {
        let (l, content) = lines.next().ok_or_else(|| {
            parse_error(name, last_line, format!("the file ends after {k} of its {nv} vertices"))
        })?;
        last_line = l;
        let tokens: Vec<&str> = content.split_whitespace().collect();
        if tokens.len() != 3 {
            return Err(parse_error(name, l, format!("expected a vertex `x y z`, found {} values", tokens.len())));
        }
        let c = [coordinate(name, l, tokens[0])?, coordinate(name, l, tokens[1])?, coordinate(name, l, tokens[2])?];
        vertices.push(Vec3::new(c[0], c[1], c[2]));
        vertex_lines.push(l);
    }

    let mut triangles = Vec::with_capacity(nf_fit);
    let mut face_lines = Vec::with_capacity(nf_fit);
    for k in 0..nf {
        let (l, content) = lines
            .next()
            .ok_or_else(|| parse_error(name, last_line, format!("the file ends after {k} of its {nf} faces")))?;
        last_line = l;
        let mut tokens = content.split_whitespace();
        let n = count(name, l, tokens.next(), "face's vertex count")?;
        if n != 3 {
            return Err(not_a_triangle(name, l, n));
        }
        let mut tri = [0u32; 3];
        for slot in &mut tri {
            let token = tokens.next().ok_or_else(|| parse_error(name, l, "a triangle needs 3 vertex indices"))?;
            let i: usize = token
                .parse()
                .map_err(|_| parse_error(name, l, format!("expected a vertex index, found `{token}`")))?;
            if i >= nv {
                return Err(parse_error(name, l, format!("vertex index {i} is out of range: the file has {nv} vertices (indices 0 to {})", nv as i64 - 1)));
            }
            *slot = i as u32;
        }
        if let Some(bad) = tokens.find(|t| t.parse::<f64>().is_err()) {
            return Err(parse_error(name, l, format!("unexpected `{bad}` after the triangle's indices (only a numeric colour may follow)")));
        }
        triangles.push(tri);
        face_lines.push(l);
    }
    if let Some((l, _)) = lines.next() {
        return Err(parse_error(name, l, format!("unexpected data after the {nf} faces the header announced")));
    }
    Ok(Parsed { mesh: Mesh { vertices, triangles }, vertex_lines, face_lines })
}

fn parse_obj(text: &str, name: &str) -> Result<Parsed, MeshError> {
    let mut vertices = Vec::new();
    let mut vertex_lines = Vec::new();
    // Faces with 0-based indices, checked against the final vertex count at the end because
    // positive indices may refer to vertices defined further down.
    let mut faces: Vec<([i64; 3], usize)> = Vec::new();
    for (l, content) in content_lines(text) {
        let mut tokens = content.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let values = tokens.map(|t| coordinate(name, l, t)).collect::<Result<Vec<f64>, _>>()?;
                match values.len() {
                    3 | 6 => {}
                    4 if values[3] == 1.0 => {}
                    4 => return Err(parse_error(name, l, format!("vertex weight w = {} is not supported (only 1)", values[3]))),
                    n => return Err(parse_error(name, l, format!("expected a vertex `v x y z`, found {n} values"))),
                }
                vertices.push(Vec3::new(values[0], values[1], values[2]));
                vertex_lines.push(l);
            }
            Some("f") => {
                let corners: Vec<&str> = tokens.collect();
                if corners.len() != 3 {
                    return Err(not_a_triangle(name, l, corners.len()));
                }
                let mut tri = [0i64; 3];
                for (slot, corner) in tri.iter_mut().zip(&corners) {
                    let index = corner.split('/').next().unwrap_or("");
                    let i: i64 = index
                        .parse()
                        .map_err(|_| parse_error(name, l, format!("expected a vertex index in `{corner}`")))?;
                    *slot = match i {
                        0 => return Err(parse_error(name, l, "vertex index 0: OBJ indices start at 1")),
                        i if i > 0 => i - 1,
                        i => {
                            let resolved = vertices.len() as i64 + i;
                            if resolved < 0 {
                                return Err(parse_error(
                                    name,
                                    l,
                                    format!("relative vertex index {i} reaches before the first vertex ({} read so far)", vertices.len()),
                                ));
                            }
                            resolved
                        }
                    };
                }
                faces.push((tri, l));
            }
            _ => {} // vt, vn, o, g, s, usemtl, mtllib, ...: not part of the network
        }
    }
    let nv = vertices.len();
    let mut triangles = Vec::with_capacity(faces.len());
    let mut face_lines = Vec::with_capacity(faces.len());
    for (tri, l) in faces {
        if let Some(&i) = tri.iter().find(|&&i| i as usize >= nv) {
            return Err(parse_error(name, l, format!("vertex index {} is out of range: the file has {nv} vertices", i + 1)));
        }
        triangles.push(tri.map(|i| i as u32));
        face_lines.push(l);
    }
    Ok(Parsed { mesh: Mesh { vertices, triangles }, vertex_lines, face_lines })
}

/// Where the elements named by a validation error are in the file, e.g.
/// ` [triangle 4: line 12; vertex 7: line 9]`. OBJ vertex numbers are also given 1-based.
fn locate(error: &MeshError, vertex_lines: &[usize], face_lines: &[usize], format: Format) -> String {
    let (triangles, vertices): (Vec<usize>, Vec<usize>) = match *error {
        MeshError::RepeatedVertex { triangle, .. } | MeshError::DegenerateTriangle { triangle, .. } => (vec![triangle], vec![]),
        MeshError::SelfIntersection { t1, t2, .. } => (vec![t1, t2], vec![]),
        MeshError::OpenEdge { a, b, triangle } => (vec![triangle], vec![a as usize, b as usize]),
        MeshError::NonManifoldEdge { a, b, .. } => (vec![], vec![a as usize, b as usize]),
        MeshError::InconsistentOrientation { a, b, t1, t2 } => (vec![t1, t2], vec![a as usize, b as usize]),
        MeshError::IsolatedVertex { vertex } | MeshError::NonManifoldVertex { vertex } | MeshError::NonFiniteVertex { vertex } => {
            (vec![], vec![vertex])
        }
        _ => (vec![], vec![]),
    };
    let mut parts: Vec<String> = triangles
        .iter()
        .filter_map(|&t| face_lines.get(t).map(|l| format!("triangle {t}: line {l}")))
        .collect();
    parts.extend(vertices.iter().filter_map(|&v| {
        vertex_lines.get(v).map(|l| match format {
            Format::Off => format!("vertex {v}: line {l}"),
            Format::Obj => format!("vertex {v} (OBJ index {}): line {l}", v + 1),
        })
    }));
    if parts.is_empty() {
        String::new()
    } else {
        format!(" [{}]", parts.join("; "))
    }
}
