//! Import of Gmsh `.msh` 4.1 ASCII meshes: 2D linear triangles become the lattice, line
//! elements in physical groups become named boundary parts.

use super::Lattice;
use std::collections::{BTreeMap, HashMap};

/// A mesh read from a Gmsh file.
#[derive(Clone, Debug)]
pub struct GmshMesh {
    /// Particles (the nodes of the triangles) and counter-clockwise triangles.
    pub lattice: Lattice,
    /// Boundary edges per physical group name.
    pub parts: BTreeMap<String, Vec<[usize; 2]>>,
}

struct Lines<'a> {
    iter: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    section: &'static str,
}

impl<'a> Lines<'a> {
    fn next_line(&mut self) -> Result<(usize, &'a str), String> {
        for (i, l) in self.iter.by_ref() {
            if !l.trim().is_empty() {
                return Ok((i + 1, l.trim()));
            }
        }
        Err(format!("truncated in {}", self.section))
    }

    fn numbers<T: std::str::FromStr>(
        &mut self,
        at_least: usize,
    ) -> Result<(usize, Vec<T>), String> {
        let (n, l) = self.next_line()?;
        let v: Result<Vec<T>, _> = l.split_whitespace().map(str::parse).collect();
        match v {
            Ok(v) if v.len() >= at_least => Ok((n, v)),
            _ => Err(format!(
                "line {n}: expected {at_least} numbers in {}, found '{l}' (truncated or malformed file)",
                self.section
            )),
        }
    }

    fn expect_end(&mut self, end: &str) -> Result<(), String> {
        let (n, l) = self.next_line()?;
        if l == end {
            Ok(())
        } else {
            Err(format!(
                "line {n}: expected {end}, found '{l}' (truncated or malformed {})",
                self.section
            ))
        }
    }
}

/// Parses the text of a `.msh` 4.1 ASCII file.
pub fn parse(text: &str) -> Result<GmshMesh, String> {
    let mut lines = Lines {
        iter: text.lines().enumerate().peekable(),
        section: "the file",
    };
    let mut version_ok = false;
    let mut names: HashMap<(i32, i32), String> = HashMap::new();
    let mut curve_groups: HashMap<i32, Vec<i32>> = HashMap::new();
    let mut nodes: HashMap<i64, [f64; 2]> = HashMap::new();
    let mut node_order: Vec<i64> = Vec::new();
    let mut triangles: Vec<[i64; 3]> = Vec::new();
    let mut lines_by_curve: Vec<(i32, [i64; 2])> = Vec::new();
    let mut seen_nodes = false;
    let mut seen_elements = false;
    while let Some((n, l)) = lines.iter.next() {
        let l = l.trim();
        match l {
            "$MeshFormat" => {
                lines.section = "$MeshFormat";
                let (n, f) = lines.next_line()?;
                let w: Vec<&str> = f.split_whitespace().collect();
                if w.first() != Some(&"4.1") {
                    return Err(format!(
                        "line {}: Gmsh format {} is not supported (use 4.1)",
                        n,
                        w.first().unwrap_or(&"?")
                    ));
                }
                if w.get(1) != Some(&"0") {
                    return Err(format!(
                        "line {n}: binary .msh files are not supported (save as ASCII)"
                    ));
                }
                version_ok = true;
                lines.expect_end("$EndMeshFormat")?;
            }
            "$PhysicalNames" => {
                lines.section = "$PhysicalNames";
                let (_, c) = lines.numbers::<usize>(1)?;
                for _ in 0..c[0] {
                    let (n, l) = lines.next_line()?;
                    let mut w = l.splitn(3, char::is_whitespace);
                    let dim = w.next().and_then(|s| s.parse().ok());
                    let tag = w.next().and_then(|s| s.parse().ok());
                    let name = w.next().map(|s| s.trim().trim_matches('"').to_string());
                    match (dim, tag, name) {
                        (Some(d), Some(t), Some(nm)) => names.insert((d, t), nm),
                        _ => return Err(format!("line {n}: malformed physical name '{l}'")),
                    };
                }
                lines.expect_end("$EndPhysicalNames")?;
            }
            "$Entities" => {
                lines.section = "$Entities";
                let (_, c) = lines.numbers::<usize>(4)?;
                if c[3] > 0 {
                    return Err("the mesh is not 2D: it has volume entities".into());
                }
                for _ in 0..c[0] {
                    lines.next_line()?;
                }
                for _ in 0..c[1] {
                    let (n, v) = lines.numbers::<f64>(8)?;
                    let np = v[7] as usize;
                    if v.len() < 8 + np {
                        return Err(format!("line {n}: truncated curve entity"));
                    }
                    curve_groups.insert(
                        v[0] as i32,
                        v[8..8 + np].iter().map(|&t| t as i32).collect(),
                    );
                }
                for _ in 0..c[2] {
                    lines.next_line()?;
                }
                lines.expect_end("$EndEntities")?;
            }
            "$Nodes" => {
                lines.section = "$Nodes";
                let (_, c) = lines.numbers::<usize>(4)?;
                for _ in 0..c[0] {
                    let (_, b) = lines.numbers::<i64>(4)?;
                    let (parametric, count) = (b[2] != 0, b[3] as usize);
                    let mut tags = Vec::with_capacity(count);
                    for _ in 0..count {
                        tags.push(lines.numbers::<i64>(1)?.1[0]);
                    }
                    for &tag in &tags {
                        let (n, x) = lines.numbers::<f64>(if parametric { 4 } else { 3 })?;
                        if x[2].abs() > 1e-12 * (1.0 + x[0].abs() + x[1].abs()) {
                            return Err(format!(
                                "line {n}: the mesh is not 2D (node {tag} has z = {})",
                                x[2]
                            ));
                        }
                        if nodes.insert(tag, [x[0], x[1]]).is_some() {
                            return Err(format!("line {n}: duplicate node tag {tag}"));
                        }
                        node_order.push(tag);
                    }
                }
                lines.expect_end("$EndNodes")?;
                seen_nodes = true;
            }
            "$Elements" => {
                lines.section = "$Elements";
                let (_, c) = lines.numbers::<usize>(4)?;
                for _ in 0..c[0] {
                    let (n, b) = lines.numbers::<i64>(4)?;
                    let (dim, entity, kind, count) = (b[0], b[1] as i32, b[2], b[3] as usize);
                    if dim == 3 {
                        return Err(format!(
                            "line {n}: the mesh is not 2D (3D elements of type {kind})"
                        ));
                    }
                    let width = match kind {
                        15 => 1,
                        1 => 2,
                        2 => 3,
                        _ => return Err(format!("line {n}: element type {kind} is not supported (linear triangles and lines only)")),
                    };
                    for _ in 0..count {
                        let (_, e) = lines.numbers::<i64>(width + 1)?;
                        match kind {
                            2 => triangles.push([e[1], e[2], e[3]]),
                            1 => lines_by_curve.push((entity, [e[1], e[2]])),
                            _ => {}
                        }
                    }
                }
                lines.expect_end("$EndElements")?;
                seen_elements = true;
            }
            s if s.starts_with('$') && !s.starts_with("$End") => {
                // An unknown section: skip to its end.
                let end = format!("$End{}", &s[1..]);
                lines.section = "an unknown section";
                while lines.next_line()?.1 != end {}
            }
            "" => {}
            other => return Err(format!("line {}: unexpected '{other}'", n + 1)),
        }
    }
    if !version_ok {
        return Err("no $MeshFormat section: not a Gmsh file".into());
    }
    if !seen_nodes || !seen_elements {
        return Err("truncated: missing $Nodes or $Elements".into());
    }
    if triangles.is_empty() {
        return Err("the mesh has no triangles (2D linear triangles are needed)".into());
    }
    build(
        nodes,
        node_order,
        triangles,
        lines_by_curve,
        &curve_groups,
        &names,
    )
}

fn build(
    nodes: HashMap<i64, [f64; 2]>,
    node_order: Vec<i64>,
    triangles: Vec<[i64; 3]>,
    lines_by_curve: Vec<(i32, [i64; 2])>,
    curve_groups: &HashMap<i32, Vec<i32>>,
    names: &HashMap<(i32, i32), String>,
) -> Result<GmshMesh, String> {
    let used: std::collections::HashSet<i64> = triangles.iter().flatten().copied().collect();
    let mut index: HashMap<i64, usize> = HashMap::new();
    let mut lattice = Lattice::default();
    let mut by_position: HashMap<(u64, u64), i64> = HashMap::new();
    for tag in node_order.into_iter().filter(|t| used.contains(t)) {
        let p = nodes[&tag];
        if let Some(other) = by_position.insert((p[0].to_bits(), p[1].to_bits()), tag) {
            return Err(format!("duplicate nodes {other} and {tag} at {p:?}"));
        }
        index.insert(tag, lattice.points.len());
        lattice.points.push(p);
    }
    let scale = lattice
        .points
        .iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()))
        .max(1e-300);
    for t in &triangles {
        let mut tri = [0; 3];
        for k in 0..3 {
            tri[k] = *index
                .get(&t[k])
                .ok_or_else(|| format!("triangle refers to missing node {}", t[k]))?;
        }
        lattice.triangles.push(tri);
        let last = lattice.triangles.len() - 1;
        let area = lattice.triangle(last).area;
        if area.abs() <= 1e-12 * scale * scale {
            return Err(format!("degenerate triangle with nodes {t:?} (zero area)"));
        }
        if area < 0.0 {
            lattice.triangles[last].swap(1, 2);
        }
    }
    let boundary: HashMap<(usize, usize), [usize; 2]> = lattice
        .boundary_edges()
        .into_iter()
        .map(|[a, b]| ((a.min(b), a.max(b)), [a, b]))
        .collect();
    let mut parts: BTreeMap<String, Vec<[usize; 2]>> = BTreeMap::new();
    for (entity, [a, b]) in lines_by_curve {
        let (Some(&a), Some(&b)) = (index.get(&a), index.get(&b)) else {
            continue;
        };
        let Some(&edge) = boundary.get(&(a.min(b), a.max(b))) else {
            continue;
        };
        for tag in curve_groups.get(&entity).into_iter().flatten() {
            let name = names
                .get(&(1, *tag))
                .cloned()
                .unwrap_or_else(|| format!("physical{tag}"));
            parts.entry(name).or_default().push(edge);
        }
    }
    Ok(GmshMesh { lattice, parts })
}

/// Reads a `.msh` file; errors name the file.
pub fn read(path: &std::path::Path) -> Result<GmshMesh, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse(&text).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles on the unit square with a physical group on the bottom edge.
    pub const SQUARE: &str = r#"$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
1 1 "bottom"
2 2 "body"
$EndPhysicalNames
$Entities
0 1 1 0
1 0 0 0 1 0 0 1 1 0
1 0 0 0 1 1 0 1 2 0
$EndEntities
$Nodes
2 4 1 4
1 1 0 2
1
2
0 0 0
1 0 0
2 1 0 2
3
4
1 1 0
0 1 0
$EndNodes
$Elements
2 3 1 3
1 1 1 1
1 1 2
2 1 2 2
2 1 2 3
3 1 4 3
$EndElements
"#;

    #[test]
    fn reads_triangles_and_named_parts() {
        let m = parse(SQUARE).unwrap();
        assert_eq!(m.lattice.points.len(), 4);
        assert_eq!(m.lattice.triangles.len(), 2);
        assert!((m.lattice.area() - 1.0).abs() < 1e-14);
        assert_eq!(m.parts["bottom"], vec![[0, 1]]);
    }

    #[test]
    fn rejects_broken_files() {
        let truncated = &SQUARE[..SQUARE.find("3 1 4 3").unwrap()];
        assert!(parse(truncated).unwrap_err().contains("truncated"));
        let z = SQUARE.replace("1 1 0\n0 1 0", "1 1 0.5\n0 1 0");
        assert!(parse(&z).unwrap_err().contains("not 2D"));
        let dup = SQUARE.replace("0 1 0\n$EndNodes", "1 0 0\n$EndNodes");
        assert!(
            parse(&dup).unwrap_err().contains("duplicate nodes"),
            "{:?}",
            parse(&dup)
        );
        let degenerate = SQUARE.replace("3 1 4 3", "3 1 2 1");
        assert!(parse(&degenerate).unwrap_err().contains("degenerate"));
        let v2 = SQUARE.replace("4.1 0 8", "2.2 0 8");
        assert!(parse(&v2).unwrap_err().contains("not supported"));
        assert!(parse("hello").is_err());
    }
}
