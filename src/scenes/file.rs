//! Scene files (TOML): geometry, lattice, material, supports, loads, probes and run
//! defaults. The format is documented in the README; unknown keys are errors.

use super::closed_forms::ClosedForm;
use super::{Defaults, Fixed, PointForce, Probe, ProbeShape, Scene, Traction, TractionLoad};
use crate::geometry::{self, Domain};
use crate::lattice::generate::{self, LatticeSpec, Structure};
use crate::lattice::{gmsh, quality, regular, Lattice};
use crate::methods::material::{Material, Plane};
use crate::methods::triangle::Point;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    name: Option<String>,
    description: Option<String>,
    geometry: GeometrySpec,
    lattice: Option<LatticeFile>,
    material: Option<MaterialFile>,
    #[serde(default)]
    fix: Vec<FixSpec>,
    #[serde(default)]
    load: Vec<LoadSpec>,
    #[serde(default)]
    probe: Vec<ProbeSpec>,
    headline: Option<String>,
    reference: Option<ClosedForm>,
    #[serde(default)]
    defaults: DefaultsFile,
}

#[derive(Deserialize, Debug)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
enum GeometrySpec {
    Rectangle {
        width: f64,
        height: f64,
        #[serde(default)]
        origin: Point,
    },
    PlateWithHole {
        width: f64,
        height: f64,
        radius: f64,
    },
    QuarterDisc {
        radius: f64,
    },
    CrackedRectangle {
        width: f64,
        height: f64,
        crack: f64,
    },
    Polygon {
        outer: Vec<Point>,
        names: Option<Vec<String>>,
        #[serde(default)]
        holes: Vec<Vec<Point>>,
    },
    Gmsh {
        file: String,
    },
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct LatticeFile {
    structure: Option<String>,
    size: f64,
    disturbance: Option<f64>,
    seed: Option<u64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct MaterialFile {
    #[serde(rename = "E")]
    e: f64,
    nu: f64,
    plane: Option<String>,
    tensile_strength: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
enum ValueSpec {
    Number(f64),
    Exact(ClosedForm),
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct FixSpec {
    on: Option<String>,
    at: Option<Point>,
    ux: Option<ValueSpec>,
    uy: Option<ValueSpec>,
}

#[derive(Deserialize, Debug)]
#[serde(untagged)]
enum TractionSpec {
    Uniform([f64; 2]),
    Exact(ClosedForm),
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct LoadSpec {
    on: Option<String>,
    at: Option<Point>,
    force: Option<[f64; 2]>,
    traction: Option<TractionSpec>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ProbeSpec {
    name: String,
    quantity: String,
    line: Option<[Point; 2]>,
    samples: Option<usize>,
    point: Option<Point>,
    reference: Option<ClosedForm>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct DefaultsFile {
    method: Option<String>,
    layout: Option<String>,
    subsprings: Option<usize>,
    petsc: Option<Vec<String>>,
}

/// Values the command line sets over the scene file's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Lattice size.
    pub lattice_size: Option<f64>,
    /// Lattice structure.
    pub structure: Option<Structure>,
    /// Disturbance seed.
    pub seed: Option<u64>,
    /// Disturbance amplitude (fraction of the size).
    pub disturbance: Option<f64>,
    /// Poisson's ratio.
    pub nu: Option<f64>,
    /// Young's modulus.
    pub young: Option<f64>,
    /// Plane stress or strain.
    pub plane: Option<Plane>,
}

/// Quantities a probe can sample.
pub const QUANTITIES: [&str; 8] = ["ux", "uy", "exx", "eyy", "exy", "sxx", "syy", "sxy"];

/// A parsed scene file, not yet built into a lattice.
#[derive(Debug)]
pub struct SceneSource {
    file: SceneFile,
    source: String,
    dir: PathBuf,
}

impl SceneSource {
    /// Parses `text`; `source` names the file in errors, `dir` resolves files it refers to.
    pub fn parse(text: &str, source: &str, dir: &Path) -> Result<Self, String> {
        let file: SceneFile = toml::from_str(text).map_err(|e| toml_error(source, text, &e))?;
        let s = SceneSource {
            file,
            source: source.to_string(),
            dir: dir.to_path_buf(),
        };
        s.defaults()?;
        Ok(s)
    }

    /// Reads a scene file from disk.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Self::parse(&text, &path.display().to_string(), &dir)
    }

    /// The file's name in messages.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The run defaults the scene sets (checked).
    pub fn defaults(&self) -> Result<Defaults, String> {
        defaults(&self.file.defaults).map_err(|e| format!("{}: {e}", self.source))
    }

    /// Builds the lattice and everything on it.
    pub fn build(&self, overrides: &Overrides) -> Result<Scene, String> {
        build(&self.file, &self.source, &self.dir, overrides)
            .map_err(|e| format!("{}: {e}", self.source))
    }
}

fn toml_error(source: &str, text: &str, e: &toml::de::Error) -> String {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    let message = e.message().replace('\n', " ");
    match line {
        Some(l) => format!("{source}:{l}: {message}"),
        None => format!("{source}: {message}"),
    }
}

fn material(m: Option<MaterialFile>, o: &Overrides) -> Result<(Material, Option<f64>), String> {
    let m = m.ok_or("missing [material] (E, nu, plane)")?;
    let plane = match (o.plane, m.plane.as_deref()) {
        (Some(p), _) => p,
        (None, None | Some("stress")) => Plane::Stress,
        (None, Some("strain")) => Plane::Strain,
        (None, Some(p)) => return Err(format!("material.plane: '{p}' is not stress or strain")),
    };
    let mat = Material {
        e: o.young.unwrap_or(m.e),
        nu: o.nu.unwrap_or(m.nu),
        plane,
    };
    mat.validate().map_err(|e| format!("material: {e}"))?;
    if let Some(t) = m.tensile_strength {
        if t.is_nan() || t <= 0.0 {
            return Err(format!("material.tensile_strength: {t} must be > 0"));
        }
    }
    Ok((mat, m.tensile_strength))
}

fn domain(g: &GeometrySpec, size: f64) -> Result<Domain, String> {
    let positive = |key: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(format!("geometry.{key}: {v} must be > 0"))
        }
    };
    match g {
        GeometrySpec::Rectangle {
            width,
            height,
            origin,
        } => {
            positive("width", *width)?;
            positive("height", *height)?;
            Ok(geometry::rectangle(*origin, *width, *height))
        }
        GeometrySpec::PlateWithHole {
            width,
            height,
            radius,
        } => {
            positive("width", *width)?;
            positive("height", *height)?;
            positive("radius", *radius)?;
            if radius >= width || radius >= height {
                return Err(format!("geometry.radius: {radius} leaves no plate"));
            }
            Ok(geometry::plate_with_hole(*width, *height, *radius, size))
        }
        GeometrySpec::QuarterDisc { radius } => {
            positive("radius", *radius)?;
            Ok(geometry::quarter_disc(*radius, size))
        }
        GeometrySpec::CrackedRectangle {
            width,
            height,
            crack,
        } => {
            positive("width", *width)?;
            positive("height", *height)?;
            positive("crack", *crack)?;
            if crack >= width {
                return Err(format!(
                    "geometry.crack: {crack} must be shorter than the width {width}"
                ));
            }
            Ok(geometry::cracked_rectangle(*width, *height, *crack))
        }
        GeometrySpec::Polygon {
            outer,
            names,
            holes,
        } => geometry::polygon(outer.clone(), names.clone(), holes.clone())
            .map_err(|e| format!("geometry: {e}")),
        GeometrySpec::Gmsh { .. } => unreachable!("gmsh meshes have no domain"),
    }
}

/// Points the lattice must contain: where supports and point loads act.
fn required_points(file: &SceneFile) -> Vec<Point> {
    file.fix
        .iter()
        .filter_map(|f| f.at)
        .chain(file.load.iter().filter_map(|l| l.at))
        .collect()
}

struct Body {
    lattice: Lattice,
    parts: BTreeMap<String, Vec<[usize; 2]>>,
    domain: Option<Domain>,
}

fn body(file: &SceneFile, dir: &Path, o: &Overrides) -> Result<Body, String> {
    if let GeometrySpec::Gmsh { file: name } = &file.geometry {
        let m = gmsh::read(&dir.join(name)).map_err(|e| format!("geometry.file: {e}"))?;
        return Ok(Body {
            lattice: m.lattice,
            parts: m.parts,
            domain: None,
        });
    }
    let lf = file
        .lattice
        .as_ref()
        .ok_or("missing [lattice] (structure, size)")?;
    let structure = match (o.structure, lf.structure.as_deref()) {
        (Some(s), _) => s,
        (None, None) => Structure::C,
        (None, Some(s)) => Structure::parse(s)
            .ok_or_else(|| format!("lattice.structure: '{s}' is not a, b, c or d"))?,
    };
    let size = o.lattice_size.unwrap_or(lf.size);
    let disturbance = o.disturbance.or(lf.disturbance).unwrap_or(0.2);
    if !(0.0..0.5).contains(&disturbance) {
        return Err(format!(
            "lattice.disturbance: {disturbance} must lie in [0, 0.5)"
        ));
    }
    let spec = LatticeSpec {
        structure,
        size,
        disturbance,
        seed: o.seed.or(lf.seed).unwrap_or(1),
    };
    if !(size > 0.0 && size.is_finite()) {
        return Err(format!("lattice.size: {size} must be > 0"));
    }
    let d = domain(&file.geometry, size)?;
    d.validate().map_err(|e| format!("geometry: {e}"))?;
    let tol = 1e-9 * d.scale();
    let required = required_points(file);
    for (k, p) in required.iter().enumerate() {
        if !d.contains(*p, tol) {
            return Err(format!(
                "the point {p:?} ({}) is outside the body",
                point_key(file, k)
            ));
        }
    }
    let lattice = match (&file.geometry, structure) {
        (
            GeometrySpec::Rectangle {
                width,
                height,
                origin,
            },
            Structure::C,
        ) => regular::rectangle(*width, *height, size).ok().map(|mut l| {
            l.points
                .iter_mut()
                .for_each(|p| *p = [p[0] + origin[0], p[1] + origin[1]]);
            l
        }),
        _ => None,
    }
    .filter(|l| required.iter().all(|&r| l.find_point(r, tol).is_some()));
    let lattice = match lattice {
        Some(l) => l,
        None => generate::generate(&d, &spec, &required).map_err(|e| format!("lattice: {e}"))?,
    };
    let mut parts: BTreeMap<String, Vec<[usize; 2]>> = BTreeMap::new();
    for [a, b] in lattice.boundary_edges() {
        if let Some(name) = d.part_of(lattice.points[a], lattice.points[b], tol.max(1e-6 * size)) {
            parts.entry(name.to_string()).or_default().push([a, b]);
        }
    }
    Ok(Body {
        lattice,
        parts,
        domain: Some(d),
    })
}

fn point_key(file: &SceneFile, k: usize) -> String {
    let fixes = file
        .fix
        .iter()
        .enumerate()
        .filter(|(_, f)| f.at.is_some())
        .map(|(i, _)| format!("fix[{i}].at"));
    let loads = file
        .load
        .iter()
        .enumerate()
        .filter(|(_, l)| l.at.is_some())
        .map(|(i, _)| format!("load[{i}].at"));
    fixes.chain(loads).nth(k).unwrap_or_default()
}

fn part<'a>(
    parts: &'a BTreeMap<String, Vec<[usize; 2]>>,
    key: &str,
    name: &str,
) -> Result<&'a Vec<[usize; 2]>, String> {
    parts.get(name).ok_or_else(|| {
        let known: Vec<&str> = parts.keys().map(String::as_str).collect();
        format!(
            "{key}: no boundary part '{name}' (parts: {})",
            known.join(", ")
        )
    })
}

fn particle_at(lattice: &Lattice, key: &str, p: Point, tol: f64) -> Result<usize, String> {
    lattice
        .find_point(p, tol)
        .ok_or_else(|| format!("{key}: no particle at {p:?} (the point is not on the lattice)"))
}

fn defaults(d: &DefaultsFile) -> Result<Defaults, String> {
    if let Some(m) = &d.method {
        if !["fem", "lsm", "hlsm", "all"].contains(&m.as_str()) {
            return Err(format!(
                "defaults.method: '{m}' is not fem, lsm, hlsm or all"
            ));
        }
    }
    if let Some(l) = &d.layout {
        if crate::methods::hlsm::Layout::parse(l).is_none() {
            return Err(format!("defaults.layout: '{l}' is not a, b, c or d"));
        }
    }
    if let Some(n) = d.subsprings {
        if !(1..=64).contains(&n) {
            return Err(format!("defaults.subsprings: {n} must be from 1 to 64"));
        }
    }
    if let Some(bad) = d.petsc.iter().flatten().find(|o| o.starts_with("--")) {
        return Err(format!(
            "defaults.petsc: '{bad}' is not a PETSc option (one dash)"
        ));
    }
    Ok(Defaults {
        method: d.method.clone(),
        layout: d.layout.clone(),
        subsprings: d.subsprings,
        petsc: d.petsc.clone().unwrap_or_default(),
    })
}

fn build(file: &SceneFile, source: &str, dir: &Path, o: &Overrides) -> Result<Scene, String> {
    let (material, tensile_strength) = material(file.material.clone(), o)?;
    let Body {
        lattice,
        parts,
        domain,
    } = body(file, dir, o)?;
    let scale = lattice
        .points
        .iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()))
        .max(1.0);
    let tol = 1e-9 * scale;

    let mut fixed = Vec::new();
    for (i, f) in file.fix.iter().enumerate() {
        let key = format!("fix[{i}]");
        let particles: Vec<usize> = match (&f.on, f.at) {
            (Some(name), None) => {
                let mut ps: Vec<usize> = part(&parts, &format!("{key}.on"), name)?
                    .iter()
                    .flatten()
                    .copied()
                    .collect();
                ps.sort_unstable();
                ps.dedup();
                ps
            }
            (None, Some(p)) => vec![particle_at(&lattice, &format!("{key}.at"), p, tol)?],
            _ => {
                return Err(format!(
                    "{key}: give exactly one of 'on' (a boundary part) or 'at' (a point)"
                ))
            }
        };
        if f.ux.is_none() && f.uy.is_none() {
            return Err(format!("{key}: fixes nothing (give ux and/or uy)"));
        }
        for (component, value) in [(0, &f.ux), (1, &f.uy)] {
            let Some(value) = value else { continue };
            for &p in &particles {
                let v = match value {
                    ValueSpec::Number(v) => *v,
                    ValueSpec::Exact(c) => c
                        .displacement(lattice.points[p], &material)
                        .map(|u| u[component])
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| format!("{key}: the closed form gives no displacement component {component}"))?,
                };
                fixed.push(Fixed {
                    particle: p,
                    component,
                    value: v,
                });
            }
        }
    }

    let mut forces = Vec::new();
    let mut tractions = Vec::new();
    for (i, l) in file.load.iter().enumerate() {
        let key = format!("load[{i}]");
        match (&l.on, l.at, l.force, &l.traction) {
            (None, Some(p), Some(force), None) => forces.push(PointForce {
                particle: particle_at(&lattice, &format!("{key}.at"), p, tol)?,
                force,
            }),
            (Some(name), None, None, Some(t)) => tractions.push(Traction {
                edges: part(&parts, &format!("{key}.on"), name)?.clone(),
                load: match t {
                    TractionSpec::Uniform(v) => TractionLoad::Uniform(*v),
                    TractionSpec::Exact(c) => TractionLoad::Exact(c.clone()),
                },
            }),
            _ => {
                return Err(format!(
                    "{key}: give 'at' with 'force', or 'on' with 'traction'"
                ))
            }
        }
    }

    let mut probes = Vec::new();
    for (i, p) in file.probe.iter().enumerate() {
        let key = format!("probe[{i}]");
        if !QUANTITIES.contains(&p.quantity.as_str()) {
            return Err(format!(
                "{key}.quantity: '{}' is not one of {}",
                p.quantity,
                QUANTITIES.join(", ")
            ));
        }
        if p.name.is_empty()
            || !p
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!(
                "{key}.name: '{}' must be letters, digits, '_' or '-'",
                p.name
            ));
        }
        let shape = match (p.line, p.samples, p.point) {
            (Some(line), samples, None) => {
                let samples = samples.unwrap_or(50);
                if samples < 2 {
                    return Err(format!("{key}.samples: {samples} must be at least 2"));
                }
                ProbeShape::Line {
                    from: line[0],
                    to: line[1],
                    samples,
                }
            }
            (None, None, Some(point)) => ProbeShape::Point(point),
            _ => {
                return Err(format!(
                    "{key}: give 'line' (with optional 'samples') or 'point'"
                ))
            }
        };
        if let Some(d) = &domain {
            let outside = shape.points().into_iter().all(|x| !d.contains(x, tol));
            if outside {
                return Err(format!("{key}: the probe lies outside the body"));
            }
        }
        probes.push(Probe {
            name: p.name.clone(),
            quantity: p.quantity.clone(),
            shape,
            reference: p.reference.clone(),
        });
    }
    if probes
        .iter()
        .map(|p| &p.name)
        .collect::<std::collections::HashSet<_>>()
        .len()
        != probes.len()
    {
        return Err("probe: two probes have the same name".into());
    }
    if let Some(h) = &file.headline {
        match probes.iter().find(|p| &p.name == h) {
            Some(Probe {
                shape: ProbeShape::Point(_),
                reference: Some(_),
                ..
            }) => {}
            Some(_) => {
                return Err(format!(
                    "headline: probe '{h}' must be a point probe with a reference"
                ))
            }
            None => return Err(format!("headline: no probe named '{h}'")),
        }
    }
    let name = file.name.clone().unwrap_or_else(|| {
        Path::new(source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into())
    });
    let quality = quality(&lattice);
    Ok(Scene {
        name,
        description: file.description.clone().unwrap_or_default(),
        lattice,
        material,
        tensile_strength,
        fixed,
        forces,
        tractions,
        parts,
        probes,
        headline: file.headline.clone(),
        reference: file.reference.clone(),
        defaults: defaults(&file.defaults)?,
        quality,
    })
}
