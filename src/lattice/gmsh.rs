//! Import of Gmsh `.msh` 4.1 meshes, ASCII or binary, read by the `mshio` crate: 2D
//! linear triangles become the lattice, line elements in physical groups become named
//! boundary parts. On top of the parser: the checks and messages of a lattice (2D only,
//! linear elements only, no duplicate nodes, no degenerate triangles, finite coordinates,
//! a particle limit).

use super::Lattice;
use mshio::mshfile::ElementType;
use std::collections::{BTreeMap, HashMap};

/// A mesh read from a Gmsh file.
#[derive(Clone, Debug)]
pub struct GmshMesh {
    /// Particles (the nodes of the triangles) and counter-clockwise triangles.
    pub lattice: Lattice,
    /// Boundary edges per physical group name.
    pub parts: BTreeMap<String, Vec<[usize; 2]>>,
}

/// Parses a `.msh` 4.1 file (ASCII or binary) of at most `max_particles` nodes.
pub fn parse(bytes: &[u8], max_particles: usize) -> Result<GmshMesh, String> {
    let storage = check_format(bytes)?;
    if let Storage::Ascii = storage {
        check_node_lines(bytes)?;
    }
    let bytes = &with_tags_kept(bytes, storage);
    let msh = mshio::parse_msh_bytes(bytes).map_err(|e| parser_error(bytes, &e))?;
    let data = &msh.data;
    if let Some(e) = &data.entities {
        if !e.volumes.is_empty() {
            return Err("the mesh is not 2D: it has volume entities".into());
        }
    }
    let nodes = data.nodes.as_ref().ok_or("no $Nodes section")?;
    if nodes.num_nodes as u128 > max_particles as u128 {
        return Err(format!(
            "{} nodes, more than the limit {max_particles} (--max-particles)",
            nodes.num_nodes
        ));
    }
    let listed: usize = nodes.node_blocks.iter().map(|b| b.nodes.len()).sum();
    if listed as u64 != nodes.num_nodes {
        return Err(format!(
            "$Nodes says {} nodes and holds {listed}",
            nodes.num_nodes
        ));
    }
    let mut coords: HashMap<u64, [f64; 2]> = HashMap::new();
    let mut order: Vec<u64> = Vec::new();
    for block in &nodes.node_blocks {
        // The tags as a map tag -> index (`with_tags_kept`).
        let tags: Vec<u64> = match &block.node_tags {
            None if block.nodes.is_empty() => Vec::new(),
            // The header was not where `with_tags_kept` looks: mshio numbered the nodes
            // in file order, which need not be their tags.
            None => {
                return Err("$Nodes: cannot read the node tags as the file gives them (a $Nodes header on a line of its own, with its four numbers on the next, is expected)".into())
            }
            Some(map) if map.len() != block.nodes.len() => {
                return Err(format!(
                    "$Nodes: the block of entity {} gives {} nodes {} distinct tags (a tag given twice)",
                    block.entity_tag,
                    block.nodes.len(),
                    map.len()
                ))
            }
            Some(map) => {
                let mut t = vec![0; block.nodes.len()];
                map.iter().for_each(|(&tag, &i)| t[i] = tag);
                t
            }
        };
        for (n, tag) in block.nodes.iter().zip(tags) {
            if !(n.x.is_finite() && n.y.is_finite() && n.z.is_finite()) {
                return Err(format!(
                    "node {tag} has a coordinate that is not a finite number"
                ));
            }
            let magnitude = n.x.abs().max(n.y.abs());
            if magnitude > crate::geom::MAX_MAGNITUDE {
                return Err(format!(
                    "node {tag} has a coordinate of magnitude {magnitude:e}, above {:e}",
                    crate::geom::MAX_MAGNITUDE
                ));
            }
            if n.z != 0.0 {
                return Err(format!("the mesh is not 2D: node {tag} has z = {}", n.z));
            }
            if tag == 0 {
                return Err("$Nodes: node tag 0 (reserved by Gmsh)".into());
            }
            if coords.insert(tag, [n.x, n.y]).is_some() {
                return Err(format!("$Nodes: node tag {tag} is given twice"));
            }
            order.push(tag);
        }
    }
    let curve_groups = curve_groups(&msh);
    let elements = data.elements.as_ref().ok_or("no $Elements section")?;
    let listed: usize = elements
        .element_blocks
        .iter()
        .map(|b| b.elements.len())
        .sum();
    if listed as u64 != elements.num_elements {
        return Err(format!(
            "$Elements says {} elements and holds {listed}",
            elements.num_elements
        ));
    }
    let mut triangles: Vec<[u64; 3]> = Vec::new();
    let mut lines: Vec<(i32, [u64; 2])> = Vec::new();
    for block in &elements.element_blocks {
        match block.element_type {
            ElementType::Tri3 => triangles.extend(block.elements.iter().map(|e| [e.nodes[0], e.nodes[1], e.nodes[2]])),
            ElementType::Lin2 => lines.extend(block.elements.iter().map(|e| (block.entity_tag, [e.nodes[0], e.nodes[1]]))),
            ElementType::Pnt => {}
            other => {
                return Err(format!(
                    "element type {other:?} is not a linear triangle, line or point: the lattice takes 2D linear meshes (3-node triangles)"
                ))
            }
        }
    }
    if triangles.is_empty() {
        return Err("no triangles (3-node elements) in the mesh".into());
    }
    let names = physical_names(bytes)?;
    // Gmsh 4.1 puts an element in a physical group through its entity's line in
    // $Entities: without them every named line group would be dropped without a word.
    let named_lines = names.keys().any(|&(dim, _)| dim == 1);
    if data.entities.is_none() && named_lines && !lines.is_empty() {
        return Err(
            "$PhysicalNames names line groups, but there is no $Entities section, through which Gmsh 4.1 puts elements in groups: save the mesh with its entities"
                .into(),
        );
    }
    build(coords, order, triangles, lines, &curve_groups, &names)
}

/// How a file stores its data, from `$MeshFormat`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Storage {
    Ascii,
    /// Binary, with `size_t` of this many bytes.
    Binary(usize),
}

/// The version line, checked before parsing for a message that names it; the storage.
fn check_format(bytes: &[u8]) -> Result<Storage, String> {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(200)]);
    let mut lines = head.lines().map(str::trim);
    if lines.next() != Some("$MeshFormat") {
        return Err("not a Gmsh .msh file (no $MeshFormat at the start)".into());
    }
    let mut words = lines.next().unwrap_or("").split_whitespace();
    let version = words.next().unwrap_or("?");
    if version != "4.1" {
        return Err(format!(
            "Gmsh format {} is not supported (use 4.1)",
            version.escape_debug()
        ));
    }
    let binary = match words.next() {
        Some("0") => false,
        Some("1") => true,
        kind => {
            let kind = kind.unwrap_or("nothing").escape_debug();
            return Err(format!(
                "$MeshFormat gives file type {kind} (0 for ASCII, 1 for binary)"
            ));
        }
    };
    // mshio reads size_t fields of the size given here and panics on a size it has no
    // reader for; Gmsh writes its machine's sizeof(size_t).
    let size = match (words.next(), words.next()) {
        (Some(w @ ("4" | "8")), None) => w.parse().expect("4 or 8"),
        (Some(w), None) => {
            return Err(format!(
                "$MeshFormat gives data size {} (4 or 8: the size of size_t Gmsh writes)",
                w.escape_debug()
            ))
        }
        (None, _) => return Err("$MeshFormat gives no data size".into()),
        (Some(_), Some(w)) => {
            return Err(format!(
                "$MeshFormat has '{}' after the data size",
                w.escape_debug()
            ))
        }
    };
    Ok(if binary {
        Storage::Binary(size)
    } else {
        Storage::Ascii
    })
}

/// `bytes` with the `$Nodes` header's largest tag raised to the most a tag can be, so
/// that mshio keeps every node's tag. When the header's tag range is as wide as the
/// count of nodes, mshio numbers the nodes in file order and drops the tags the file
/// gives: nodes listed out of tag order took each other's places, and a tag given twice
/// went unseen. Unchanged when there is no header to raise (mshio then says what is
/// wrong). Line numbers stay those of the file.
fn with_tags_kept(bytes: &[u8], storage: Storage) -> Vec<u8> {
    let mut out = bytes.to_vec();
    let header = [&b"\n$Nodes\n"[..], b"\n$Nodes\r\n"]
        .iter()
        .find_map(|line| find(bytes, line).map(|at| at + line.len()));
    let Some(header) = header else {
        return out;
    };
    if let Storage::Binary(size) = storage {
        // numEntityBlocks, numNodes, minNodeTag, maxNodeTag: size_t each; all bits set
        // is the largest in either byte order.
        if let Some(max) = out.get_mut(header + 3 * size..header + 4 * size) {
            max.fill(0xff);
        }
        return out;
    }
    let end = bytes[header..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |e| header + e);
    let end = if bytes[..end].ends_with(b"\r") {
        end - 1
    } else {
        end
    };
    let line = String::from_utf8_lossy(&bytes[header..end]);
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != 4 {
        return out;
    }
    let raised = format!("{} {} {} {}", fields[0], fields[1], fields[2], u64::MAX);
    out.splice(header..end, raised.into_bytes());
    out
}

/// In an ASCII file, each node's tag and coordinates on lines of their own with as many
/// numbers as they need: mshio reads numbers across line ends, so a coordinate missing
/// was found (if at all) lines later, at the section's end. Anything else is left to
/// mshio.
fn check_node_lines(bytes: &[u8]) -> Result<(), String> {
    let Some(start) = find(bytes, b"\n$Nodes") else {
        return Ok(());
    };
    let first = bytes[..=start].iter().filter(|&&b| b == b'\n').count() + 1;
    let text = String::from_utf8_lossy(&bytes[start + 1..]);
    let mut lines = text.lines().zip(first..).skip(2).peekable();
    let fields = |l: &str| l.split_whitespace().count();
    let number = |w: Option<&str>| w.and_then(|w| w.parse::<u64>().ok());
    while let Some((line, _)) = lines.next() {
        if line.trim() == "$EndNodes" {
            return Ok(());
        }
        // entityDim entityTag parametric numNodesInBlock
        let mut w = line.split_whitespace();
        let (Some(dim), _, Some(parametric), Some(n)) = (
            number(w.next()),
            w.next(),
            number(w.next()),
            number(w.next()),
        ) else {
            return Ok(());
        };
        let want = 3 + if parametric == 1 { dim as usize } else { 0 };
        for (what, count) in [("tag takes", 1), ("coordinates take", want)] {
            for _ in 0..n {
                let Some((line, at)) = lines.next() else {
                    return Ok(());
                };
                if lines.peek().is_none() {
                    return Err(format!(
                        "line {at}: the file ends inside $Nodes (truncated file)"
                    ));
                }
                if fields(line) != count {
                    return Err(format!(
                        "line {at}: $Nodes: a node's {what} {count} number{} on a line of its own, this line has {}",
                        if count == 1 { "" } else { "s" },
                        fields(line)
                    ));
                }
            }
        }
    }
    Ok(())
}

/// mshio's error as one line, with the line of the file where it happened.
fn parser_error(bytes: &[u8], e: &mshio::error::MshParserError<&[u8]>) -> String {
    // Where the innermost error is, from its slice's start: mshio parses a section's
    // content as a slice of its own, whose remaining length says nothing of the file's.
    let base = bytes.as_ptr() as usize;
    let at = e.backtrace.first().and_then(|(rest, _)| {
        let start = rest.as_ptr() as usize;
        (base..=base + bytes.len())
            .contains(&start)
            .then(|| start - base)
    });
    // Innermost first: what went wrong (mshio's sentences), then where (its contexts).
    let (mut reasons, mut places) = (Vec::new(), Vec::new());
    for (_, k) in e.filtered_backtrace().iter() {
        match k.context() {
            Some(c) => places.push(c.to_string()),
            None => {
                let r = format!("{k}");
                let r = r.trim().trim_end_matches('.');
                // A sentence's capital, not an acronym's ("MSH").
                let acronym = r.chars().nth(1).is_some_and(char::is_uppercase);
                let mut c = r.chars();
                if let Some(first) = c.next() {
                    match acronym {
                        true => reasons.push(r.to_string()),
                        false => reasons.push(first.to_lowercase().chain(c).collect()),
                    }
                }
            }
        }
    }
    let line = at.map(|o| bytes[..o].iter().filter(|&&b| b == b'\n').count() + 1);
    let place = line.map(|l| format!("line {l}: ")).unwrap_or_default();
    let reason = if reasons.is_empty() {
        "unexpected text".to_string()
    } else {
        reasons.join("; ")
    };
    let within = if places.is_empty() {
        String::new()
    } else {
        format!(" in {}", places.join(", in "))
    };
    format!("{place}{reason}{within} (truncated or malformed file)")
}

/// Physical group tags of every curve entity.
fn curve_groups(msh: &mshio::MshFile<u64, i32, f64>) -> HashMap<i32, Vec<i32>> {
    msh.data
        .entities
        .iter()
        .flat_map(|e| e.curves.iter())
        .map(|c| (c.tag, c.physical_tags.clone()))
        .collect()
}

/// The `$PhysicalNames` section, `(dimension, tag) -> name`. mshio does not read it; it
/// is text in ASCII and binary files alike, so it is read here by hand.
fn physical_names(bytes: &[u8]) -> Result<HashMap<(i32, i32), String>, String> {
    let mut names = HashMap::new();
    let Some(start) = find(bytes, b"$PhysicalNames") else {
        return Ok(names);
    };
    let end = find(&bytes[start..], b"$EndPhysicalNames").ok_or("truncated in $PhysicalNames")?;
    let text = String::from_utf8_lossy(&bytes[start..start + end]);
    let mut lines = text.lines().skip(1);
    let count: usize = lines
        .next()
        .and_then(|l| l.trim().parse().ok())
        .ok_or("$PhysicalNames: no count of names")?;
    let mut given: HashMap<(i32, String), i32> = HashMap::new();
    let mut read = 0;
    for l in lines.filter(|l| !l.trim().is_empty()) {
        let mut w = l.trim().splitn(3, char::is_whitespace);
        let dim = w.next().and_then(|s| s.parse().ok());
        let tag = w.next().and_then(|s| s.parse().ok());
        let name = w.next().map(str::trim).and_then(|s| {
            s.strip_prefix('"')
                .and_then(|s| s.strip_suffix('"'))
                .filter(|n| !n.is_empty() && !n.contains('"') && n.trim() == *n)
        });
        let (Some(d), Some(t), Some(nm)) = (dim, tag, name) else {
            return Err(format!(
                "malformed physical name '{}' (expected: dimension, tag, \"name\", the name with no quote in it and no space at its ends)",
                l.trim()
            ));
        };
        if names.insert((d, t), nm.to_string()).is_some() {
            return Err(format!(
                "physical group {t} of dimension {d} is named twice"
            ));
        }
        if let Some(other) = given.insert((d, nm.to_string()), t) {
            return Err(format!(
                "physical name \"{nm}\" is given to groups {other} and {t} of dimension {d} (their parts would join)"
            ));
        }
        read += 1;
    }
    if read != count {
        return Err(format!(
            "$PhysicalNames says {count} names and holds {read}"
        ));
    }
    Ok(names)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// Refuses triangles that overlap without sharing an edge (counter-clockwise triangles
/// whose directed edges are `directed`): the triangles' angles at a node must close the
/// full turn inside the mesh, and fill the region's angle where one stretch of boundary
/// passes the node (where several do, they may not pass the full turn, and
/// [`check_touching`] refuses the node once no overlap is left to blame).
fn check_cover(
    lattice: &Lattice,
    directed: &HashMap<(usize, usize), usize>,
    tags: &[u64],
) -> Result<(), String> {
    use std::f64::consts::TAU;
    let angle = |a: [f64; 2], b: [f64; 2]| {
        // From a counter-clockwise to b, in [0, 2 pi).
        let t = (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
        if t < 0.0 {
            t + TAU
        } else {
            t
        }
    };
    let p = &lattice.points;
    let d = |a: usize, b: usize| [p[b][0] - p[a][0], p[b][1] - p[a][1]];
    let n = p.len();
    let mut sum = vec![0.0; n];
    for t in &lattice.triangles {
        for k in 0..3 {
            let (v, next, prev) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            sum[v] += angle(d(v, next), d(v, prev));
        }
    }
    let (mut out, mut inc): (Vec<Vec<usize>>, Vec<Vec<usize>>) = (vec![vec![]; n], vec![vec![]; n]);
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            out[a].push(b);
            inc[b].push(a);
        }
    }
    for v in 0..n {
        let want = match (out[v].as_slice(), inc[v].as_slice()) {
            ([], []) => Some(TAU),
            ([w], [u]) => Some(angle(d(v, *w), d(v, *u))),
            _ => None,
        };
        let ok = match want {
            Some(w) => (sum[v] - w).abs() <= 1e-9 * TAU,
            None => sum[v] <= TAU * (1.0 + 1e-9),
        };
        if !ok {
            return Err(format!(
                "triangles overlap at node {}: their angles there add up to {:.2} degrees, the region's angle is {}",
                tags[v],
                sum[v].to_degrees(),
                want.map_or("at most 360 degrees".into(), |w| format!("{:.2} degrees", w.to_degrees()))
            ));
        }
    }
    Ok(())
}

/// Refuses a node that several stretches of boundary pass (counter-clockwise triangles
/// whose directed edges are `directed`): the mesh touches itself there, and triangles
/// joined at one node turn about it freely. A polygon given a point twice is refused
/// the same way.
fn check_touching(directed: &HashMap<(usize, usize), usize>, tags: &[u64]) -> Result<(), String> {
    let mut leaving = vec![0usize; tags.len()];
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            leaving[a] += 1;
        }
    }
    match leaving.iter().position(|&n| n > 1) {
        Some(v) => Err(format!(
            "the mesh touches itself at node {}: {} stretches of boundary pass it, so the parts it joins there would turn about it",
            tags[v], leaving[v]
        )),
        None => Ok(()),
    }
}

/// Refuses a triangle whose centroid lies inside another triangle (an overlap that
/// shares no edge and keeps the angles at the nodes): triangles are bucketed by the
/// cells of a grid their bounding boxes touch, about one triangle per cell; bounding
/// boxes that cover the cells far more often than a mesh's do are refused first.
fn check_centroids(lattice: &Lattice, tags: &[u64]) -> Result<(), String> {
    use crate::geom::{bbox, cross};
    let p = &lattice.points;
    let m = lattice.triangles.len();
    if m < 2 {
        return Ok(());
    }
    let [x0, y0, x1, y1] = bbox(p);
    let cells = (m as f64).sqrt().ceil() as usize;
    let size = [(x1 - x0) / cells as f64, (y1 - y0) / cells as f64];
    let cell = |x: f64, c: usize| {
        let lo = [x0, y0][c];
        let k = if size[c] > 0.0 {
            ((x - lo) / size[c]) as usize
        } else {
            0
        };
        k.min(cells - 1)
    };
    // A mesh's triangles touch a few cells each; a hostile file must not make the grid
    // hold m x m entries.
    let limit = 64 * m;
    let mut entries = 0;
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); cells * cells];
    for (t, tri) in lattice.triangles.iter().enumerate() {
        let [a0, b0, a1, b1] = bbox(tri.iter().map(|&v| &p[v]));
        let (i0, i1, j0, j1) = (cell(a0, 0), cell(a1, 0), cell(b0, 1), cell(b1, 1));
        entries += (i1 - i0 + 1) * (j1 - j0 + 1);
        if entries > limit {
            return Err(format!(
                "the triangles overlap: their bounding boxes cover the mesh more than {limit} / {m} times over (at nodes {:?})",
                tri.map(|v| tags[v])
            ));
        }
        for i in i0..=i1 {
            for j in j0..=j1 {
                grid[i * cells + j].push(t);
            }
        }
    }
    // Strictly inside, by a margin of the triangle's size: a centroid is never near
    // another triangle's edge in a mesh without overlaps.
    let inside = |t: usize, x: [f64; 2]| {
        let [a, b, c] = lattice.triangles[t].map(|v| p[v]);
        let eps = 1e-9 * cross(a, b, c).abs();
        cross(a, b, x) > eps && cross(b, c, x) > eps && cross(c, a, x) > eps
    };
    for (t, tri) in lattice.triangles.iter().enumerate() {
        let x = lattice.triangle(t).at([1.0 / 3.0; 3]);
        let here = &grid[cell(x[0], 0) * cells + cell(x[1], 1)];
        if let Some(&o) = here.iter().find(|&&o| o != t && inside(o, x)) {
            return Err(format!(
                "triangles with nodes {:?} and {:?} overlap (the first's centroid lies inside the second)",
                tri.map(|v| tags[v]),
                lattice.triangles[o].map(|v| tags[v])
            ));
        }
    }
    Ok(())
}

fn build(
    nodes: HashMap<u64, [f64; 2]>,
    node_order: Vec<u64>,
    triangles: Vec<[u64; 3]>,
    lines_by_curve: Vec<(i32, [u64; 2])>,
    curve_groups: &HashMap<i32, Vec<i32>>,
    names: &HashMap<(i32, i32), String>,
) -> Result<GmshMesh, String> {
    let used: std::collections::HashSet<u64> = triangles.iter().flatten().copied().collect();
    let mut index: HashMap<u64, usize> = HashMap::new();
    let mut lattice = Lattice::default();
    let mut by_position: HashMap<(u64, u64), u64> = HashMap::new();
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
    // Counter-clockwise triangles of a mesh without overlaps run along each edge at
    // most once in each direction.
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for (i, t) in triangles.iter().enumerate() {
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
        let tri = lattice.triangles[last];
        for k in 0..3 {
            let edge = (tri[k], tri[(k + 1) % 3]);
            if let Some(j) = directed.insert(edge, i) {
                return Err(format!(
                    "triangles with nodes {:?} and {t:?} overlap (a duplicate or folded element: both lie on the same side of one edge)",
                    triangles[j]
                ));
            }
        }
    }
    let mut tags = vec![0; lattice.points.len()];
    index.iter().for_each(|(&tag, &i)| tags[i] = tag);
    check_cover(&lattice, &directed, &tags)?;
    check_centroids(&lattice, &tags)?;
    check_touching(&directed, &tags)?;
    let boundary: HashMap<(usize, usize), [usize; 2]> = lattice
        .boundary_edges()
        .into_iter()
        .map(|[a, b]| ((a.min(b), a.max(b)), [a, b]))
        .collect();
    let mut parts: BTreeMap<String, Vec<[usize; 2]>> = BTreeMap::new();
    for (entity, [ta, tb]) in lines_by_curve {
        let Some(groups) = curve_groups.get(&entity) else {
            // Its lines could be put in no physical group: dropped, a part went missing.
            return Err(format!(
                "line elements of curve {entity} (nodes {ta} and {tb}), which $Entities does not have"
            ));
        };
        let names: Vec<String> = groups
            .iter()
            .map(|tag| {
                names
                    .get(&(1, *tag))
                    .cloned()
                    .unwrap_or_else(|| format!("physical{tag}"))
            })
            .collect();
        if names.is_empty() {
            continue;
        }
        // A part's edge that is no boundary edge of the triangles would hold or load
        // nothing there, silently.
        let (Some(&a), Some(&b)) = (index.get(&ta), index.get(&tb)) else {
            return Err(format!(
                "a line element of part {} refers to node {}, which no triangle has",
                names[0],
                if index.contains_key(&ta) { tb } else { ta }
            ));
        };
        let Some(&edge) = boundary.get(&(a.min(b), a.max(b))) else {
            return Err(format!(
                "the line element on nodes {ta} and {tb} of part {} is no boundary edge of the triangles",
                names[0]
            ));
        };
        for name in names {
            let edges = parts.entry(name.clone()).or_default();
            if edges.contains(&edge) {
                // Twice in a part, its traction counted twice.
                return Err(format!(
                    "the line element on nodes {ta} and {tb} is in part {name} twice"
                ));
            }
            edges.push(edge);
        }
    }
    Ok(GmshMesh { lattice, parts })
}

/// Reads a `.msh` file of at most `max_particles` nodes; errors name the file.
pub fn read(path: &std::path::Path, max_particles: usize) -> Result<GmshMesh, String> {
    // About 100 bytes per node and 2 triangles per node in ASCII, with room to spare.
    let limit = (max_particles as u64)
        .saturating_mul(400)
        .saturating_add(1 << 24);
    let bytes = crate::files::read_bytes_limited(path, limit)?;
    parse(&bytes, max_particles).map_err(|e| format!("{}: {e}", path.display()))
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
        let m = parse(SQUARE.as_bytes(), 1000).unwrap();
        assert_eq!(m.lattice.points.len(), 4);
        assert_eq!(m.lattice.triangles.len(), 2);
        assert!((m.lattice.area() - 1.0).abs() < 1e-14);
        assert_eq!(m.parts["bottom"], vec![[0, 1]]);
        // Without $Entities no element can be put in its group: refused, not dropped.
        let start = SQUARE.find("$Entities").unwrap();
        let end = SQUARE.find("$EndEntities\n").unwrap() + "$EndEntities\n".len();
        let bare = format!("{}{}", &SQUARE[..start], &SQUARE[end..]);
        let e = parse(bare.as_bytes(), 1000).unwrap_err();
        assert!(e.contains("there is no $Entities section"), "{e}");
    }

    /// Asserts that `text` is refused with an error containing `want`.
    fn refused(text: String, want: &str) {
        let e = parse(text.as_bytes(), 1000).unwrap_err();
        assert!(e.contains(want), "{want}: {e}");
    }

    /// Each triangle as its corners' coordinates, in an order of their own.
    fn corners(m: &GmshMesh) -> Vec<[[f64; 2]; 3]> {
        let mut t: Vec<_> = m
            .lattice
            .triangles
            .iter()
            .map(|t| t.map(|v| m.lattice.points[v]))
            .collect();
        t.iter_mut()
            .for_each(|c| c.sort_by(|a, b| a.partial_cmp(b).unwrap()));
        t.sort_by(|a, b| a.partial_cmp(b).unwrap());
        t
    }

    /// A part's edges as their ends' coordinates, in an order of their own.
    fn part(m: &GmshMesh, name: &str) -> Vec<[[f64; 2]; 2]> {
        let mut e: Vec<_> = m.parts[name]
            .iter()
            .map(|e| e.map(|v| m.lattice.points[v]))
            .collect();
        e.sort_by(|a, b| a.partial_cmp(b).unwrap());
        e
    }

    #[test]
    fn a_binary_file_reads_as_its_ascii_original() {
        // Gmsh 4.8.4's `gmsh -0 meshes/plate_gmsh.msh -bin -format msh41 -save_all`, and
        // the same with each node block listed in another order (by hand: mshio took the
        // nodes in file order, and the triangles overlapped).
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/");
        let ascii = parse(
            &std::fs::read(format!("{dir}meshes/plate_gmsh.msh")).unwrap(),
            1000,
        )
        .unwrap();
        for file in ["plate_gmsh_binary.msh", "plate_gmsh_binary_permuted.msh"] {
            let bytes = std::fs::read(format!("{dir}tests/data/{file}")).unwrap();
            let m = parse(&bytes, 1000).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(corners(&m), corners(&ascii), "{file}");
            assert_eq!(
                m.parts.keys().collect::<Vec<_>>(),
                ascii.parts.keys().collect::<Vec<_>>()
            );
            for name in ascii.parts.keys() {
                assert_eq!(part(&m, name), part(&ascii, name), "{file}: {name}");
            }
        }
    }

    #[test]
    fn a_format_line_mshio_has_no_reader_for_is_refused() {
        // mshio panicked on a binary file's data size of 9 (it reads size_t of 1, 2, 4, 8
        // or 16 bytes) and on any data size past 255 (found by fuzzing).
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/");
        let binary = std::fs::read(format!("{dir}tests/data/plate_gmsh_binary.msh")).unwrap();
        let line = b"4.1 1 8";
        let at = find(&binary, line).unwrap();
        for (format, want) in [
            ("4.1 1 9", "data size 9"),
            ("4.1 1 16", "data size 16"),
            ("4.1 1 300", "data size 300"),
            ("4.1 01 8", "file type 01"),
            ("4.1 1", "no data size"),
            ("4.1 1 8 8", "'8' after the data size"),
        ] {
            let mut bytes = binary[..at].to_vec();
            bytes.extend_from_slice(format.as_bytes());
            bytes.extend_from_slice(&binary[at + line.len()..]);
            let e = parse(&bytes, 1000).unwrap_err();
            assert!(e.contains(want), "{format}: {e}");
        }
        // The last: mshio's own refusal of a space at the end (its offsets are of the
        // header's slice: it was put on the file's last line).
        for (format, want) in [
            ("4.1 0 300", "data size 300"),
            ("4.1 2 8", "file type 2"),
            ("4.1 0 8\x1b[31m", "data size 8\\u{1b}[31m"),
            ("4\x07.1 0 8", "format 4\\u{7}.1 is"),
            ("4.1 0 8 ", "line 2: "),
        ] {
            refused(SQUARE.replace("4.1 0 8", format), want);
        }
    }

    #[test]
    fn node_tags_are_read_as_the_file_gives_them() {
        let square = parse(SQUARE.as_bytes(), 1000).unwrap();
        // Nodes 1 and 2 listed in the other order, each with its own coordinates: the
        // same mesh. mshio numbered them in file order, which swapped them (and turned
        // the triangle 1-2-4 inside out).
        let listed = SQUARE.replace("1\n2\n0 0 0\n1 0 0\n", "2\n1\n1 0 0\n0 0 0\n");
        assert_ne!(listed, SQUARE);
        let m = parse(listed.as_bytes(), 1000).unwrap();
        assert_eq!(corners(&m), corners(&square));
        assert_eq!(part(&m, "bottom"), part(&square, "bottom"));
        // The same again with CRLF line ends and in a header with spaces.
        let crlf = listed
            .replace("$Nodes\n2 4 1 4", "$Nodes\n2  4 1 4")
            .replace('\n', "\r\n");
        assert_eq!(
            corners(&parse(crlf.as_bytes(), 1000).unwrap()),
            corners(&square)
        );
        // A header that mshio reads and the raise does not find: refused, not numbered
        // in file order.
        for odd in ["$Nodes\n2 4\n1 4", " $Nodes\n2 4 1 4"] {
            let text = SQUARE.replace("$Nodes\n2 4 1 4", odd);
            assert_ne!(text, SQUARE);
            let e = parse(text.as_bytes(), 1000).expect_err(odd);
            assert!(
                e.contains("cannot read the node tags as the file gives them"),
                "{odd:?}: {e}"
            );
        }
        // A tag twice in a block (node 4 then never given), in two blocks, and tag 0.
        refused(
            SQUARE.replace("3\n4\n", "3\n3\n"),
            "the block of entity 1 gives 2 nodes 1 distinct tags",
        );
        refused(
            SQUARE.replace("3\n4\n", "1\n4\n"),
            "node tag 1 is given twice",
        );
        refused(SQUARE.replace("3\n4\n", "0\n4\n"), "node tag 0");
    }

    #[test]
    fn rejects_broken_files() {
        let truncated = &SQUARE[..SQUARE.find("3 1 4 3").unwrap()];
        assert!(parse(truncated.as_bytes(), 1000)
            .unwrap_err()
            .contains("truncated"));
        // Far nodes: the triangles' areas overflowed, and an unrelated one was blamed.
        let far = SQUARE.replace("1 1 0\n0 1 0", "1e300 1 0\n0 1 0");
        let err = parse(far.as_bytes(), 1000).unwrap_err();
        assert!(err.contains("magnitude 1e300, above 1e100"), "{err}");
        // A node's coordinate missing: named at its line (line 20), not at $EndNodes.
        for (from, to, what) in [
            ("1 1 0\n0 1 0", "1 1\n0 1 0", "line 24: $Nodes: a node's coordinates take 3 numbers on a line of its own, this line has 2"),
            ("3\n4\n1 1 0", "3 4\n1 1 0", "line 22: $Nodes: a node's tag takes 1 number on a line of its own, this line has 2"),
        ] {
            let cut = SQUARE.replace(from, to);
            let err = parse(cut.as_bytes(), 1000).unwrap_err();
            assert!(err.contains(what), "{err}");
        }
        let z = SQUARE.replace("1 1 0\n0 1 0", "1 1 0.5\n0 1 0");
        assert!(parse(z.as_bytes(), 1000).unwrap_err().contains("not 2D"));
        let dup = SQUARE.replace("0 1 0\n$EndNodes", "1 0 0\n$EndNodes");
        assert!(
            parse(dup.as_bytes(), 1000)
                .unwrap_err()
                .contains("duplicate nodes"),
            "{:?}",
            parse(dup.as_bytes(), 1000)
        );
        // A copy of a triangle, and one folded over another (1-2-4 covers 1-2-3 in part).
        for extra in ["4 1 2 3", "4 1 2 4"] {
            let more = SQUARE
                .replace("2 1 2 2\n2 1 2 3\n", "2 1 2 3\n2 1 2 3\n")
                .replace("$Elements\n2 3 1 3", "$Elements\n2 4 1 4")
                .replace("3 1 4 3\n", &format!("3 1 4 3\n{extra}\n"));
            let err = parse(more.as_bytes(), 1000).unwrap_err();
            assert!(err.contains("overlap"), "{extra}: {err}");
        }
        // A triangle joined to the square at node 3 only: it turned about it freely (a
        // zero-energy mode, exit 0).
        let bow = SQUARE
            .replace("$Nodes\n2 4 1 4", "$Nodes\n3 6 1 6")
            .replace("$EndNodes", "2 1 0 2\n5\n6\n2 1 0\n2 2 0\n$EndNodes")
            .replace("$Elements\n2 3 1 3", "$Elements\n2 4 1 4")
            .replace("2 1 2 2\n", "2 1 2 3\n")
            .replace("3 1 4 3\n", "3 1 4 3\n4 3 5 6\n");
        let err = parse(bow.as_bytes(), 1000).unwrap_err();
        assert!(err.contains("the mesh touches itself at node 3"), "{err}");
        let degenerate = SQUARE.replace("3 1 4 3", "3 1 2 1");
        assert!(parse(degenerate.as_bytes(), 1000)
            .unwrap_err()
            .contains("degenerate"));
        // mshio's reason first, then where: it read "cannot parse (node section, in ...,
        // in An invalid node definition was encountered., in y coordinate; ...)".
        let word = SQUARE.replace("1 0 0\n2 1 0 2", "1 x 0\n2 1 0 2");
        let err = parse(word.as_bytes(), 1000).unwrap_err();
        assert!(
            err.starts_with(
                "line 20: an invalid node definition was encountered in y coordinate, in "
            ),
            "{err}"
        );
        let v2 = SQUARE.replace("4.1 0 8", "2.2 0 8");
        assert!(parse(v2.as_bytes(), 1000)
            .unwrap_err()
            .contains("not supported"));
        assert!(parse("hello".as_bytes(), 1000).is_err());
    }

    #[test]
    fn boundary_parts_that_would_hold_or_load_the_wrong_edges_are_refused() {
        // Lines of a curve $Entities does not have: dropped, part 'bottom' went missing.
        refused(
            SQUARE.replace("2 3 1 3\n1 1 1 1\n", "2 3 1 3\n1 9 1 1\n"),
            "line elements of curve 9 (nodes 1 and 2), which $Entities does not have",
        );
        // A name with a space at an end: a part ' bottom' no scene would name.
        refused(
            SQUARE.replace("1 1 \"bottom\"", "1 1 \" bottom\""),
            "malformed physical name '1 1 \" bottom\"'",
        );
        // The bottom edge twice in its part: its traction counted twice.
        refused(
            SQUARE.replace("2 3 1 3\n1 1 1 1\n1 1 2", "2 4 1 4\n1 1 1 2\n1 1 2\n4 2 1"),
            "the line element on nodes 2 and 1 is in part bottom twice",
        );
        // A line on a node of no triangle, and on the diagonal, inside the body.
        refused(
            SQUARE.replace("1 1 1 1\n1 1 2", "1 1 1 1\n1 1 7"),
            "refers to node 7, which no triangle has",
        );
        refused(
            SQUARE.replace("1 1 1 1\n1 1 2", "1 1 1 1\n1 1 3"),
            "the line element on nodes 1 and 3 of part bottom is no boundary edge",
        );
        // One name for two groups, a group named twice, a count that is not the names'.
        let names = |section: &str| SQUARE.replace("2\n1 1 \"bottom\"\n2 2 \"body\"\n", section);
        refused(
            names("3\n1 1 \"bottom\"\n1 3 \"bottom\"\n2 2 \"body\"\n"),
            "physical name \"bottom\" is given to groups 1 and 3",
        );
        refused(
            names("3\n1 1 \"bottom\"\n1 1 \"top\"\n2 2 \"body\"\n"),
            "physical group 1 of dimension 1 is named twice",
        );
        refused(
            names("5\n1 1 \"bottom\"\n2 2 \"body\"\n"),
            "$PhysicalNames says 5 names and holds 2",
        );
        refused(
            names("2\n1 1 \"bottom\n2 2 \"body\"\n"),
            "malformed physical name '1 1 \"bottom'",
        );
        assert!(parse(SQUARE.as_bytes(), 1000).is_ok());
        // A header count that is not the section's.
        refused(
            SQUARE.replace("2 3 1 3\n", "2 4 1 3\n"),
            "$Elements says 4 elements and holds 3",
        );
    }
}
