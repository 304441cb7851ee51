//! The vertices of a mesh file (STL, binary or ASCII, and Wavefront OBJ), for a collision
//! mesh's convex hull: a hull needs the points only, not the faces, normals or materials.

use std::path::Path;

/// The vertices of `path`, scaled per axis, or why they cannot be read.
pub(crate) fn read_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<[f64; 3]>, String> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let points = match ext.as_str() {
        "stl" => stl(&bytes)?,
        "obj" => obj(&String::from_utf8_lossy(&bytes))?,
        other => {
            return Err(format!(
                "{}: .{other} meshes are not read (STL and OBJ are)",
                path.display()
            ));
        }
    };
    if points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(format!("{}: a vertex is not finite", path.display()));
    }
    Ok(points
        .into_iter()
        .map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]])
        .collect())
}

fn stl(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    // Binary STL: an 80-byte header, a triangle count, then 50 bytes per triangle. An ASCII
    // file starts with "solid" but so do some binary ones: the size decides.
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * n {
            let mut out = Vec::with_capacity(3 * n);
            for t in 0..n {
                let tri = &bytes[84 + 50 * t..];
                for v in 0..3 {
                    let at = 12 + 12 * v;
                    let f = |k: usize| {
                        let b = &tri[at + 4 * k..at + 4 * k + 4];
                        f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
                    };
                    out.push([f(0), f(1), f(2)]);
                }
            }
            return Ok(out);
        }
    }
    let text = String::from_utf8_lossy(bytes);
    let mut out = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        if it.next() == Some("vertex") {
            out.push(three(&mut it, line)?);
        }
    }
    if out.is_empty() {
        return Err("neither a binary STL (its size disagrees with its triangle count) nor an ASCII one (no vertex lines)".into());
    }
    Ok(out)
}

fn obj(text: &str) -> Result<Vec<[f64; 3]>, String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        if it.next() == Some("v") {
            out.push(three(&mut it, line)?);
        }
    }
    if out.is_empty() {
        return Err("no vertex (v) lines".into());
    }
    Ok(out)
}

fn three<'a>(it: &mut impl Iterator<Item = &'a str>, line: &str) -> Result<[f64; 3], String> {
    let mut p = [0.0; 3];
    for v in &mut p {
        *v = it
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("a vertex line without three numbers: {line:?}"))?;
    }
    Ok(p)
}

/// The vertices of the convex hull of `points` (parry3d's), or `None` when they span no volume.
pub(crate) fn hull(points: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    use rapier3d::math::{Real, Vector};
    let pts: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p[0] as Real, p[1] as Real, p[2] as Real))
        .collect();
    if pts.len() < 4 {
        return None;
    }
    let (v, tris) = rapier3d::parry::transformation::try_convex_hull(&pts).ok()?;
    if tris.len() < 4 {
        return None;
    }
    Some(
        v.iter()
            .map(|q| [q.x as f64, q.y as f64, q.z as f64])
            .collect(),
    )
}
