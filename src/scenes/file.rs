//! Scene files (TOML): geometry, lattice, material, supports, loads, probes and run
//! defaults. The format is documented in the README; unknown keys are errors. Strings
//! become enums when the file is read; every value, from the file or the command line,
//! is validated here, once, in [`SceneSource::build`] and [`SceneSource::methods`].

use super::closed_forms::{self, ClosedForm};
use super::strict;
use super::{
    Defaults, Fixed, FractureSpec, PartProbe, PointForce, Probe, ProbeShape, Scene, Strategy,
    Traction, TractionLoad, DEFAULT_STEPS, MAX_STEPS,
};
use crate::fields::Quantity;
use crate::geom::Point;
use crate::geometry::{self, Domain};
use crate::lattice::generate::{self, LatticeSpec, Structure};
use crate::lattice::{gmsh, quality, regular, Lattice};
use crate::methods::hlsm::{Layout, SubSprings};
use crate::methods::material::{Material, Plane};
use crate::methods::{Dof, Method, MethodChoice};
use crate::show::written;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The largest scene file read (bytes): a scene is a few kilobytes.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;
/// The default limit on a lattice's particles (`--max-particles` changes it): about
/// 13 GB for hlsm on one rank at the 3.4 kB per particle measured by `run/bench`.
pub const DEFAULT_MAX_PARTICLES: usize = 4_000_000;
/// The largest random move of structures b and d, as a fraction of the lattice size,
/// when neither the scene nor the command line gives one.
pub const DEFAULT_DISTURBANCE: f64 = 0.2;
/// The largest magnitude a number in a scene may have: beyond it squared norms in the
/// solver overflow.
pub const MAX_MAGNITUDE: f64 = crate::geom::MAX_MAGNITUDE;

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
    fracture: Option<FractureFile>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct FractureFile {
    steps: Option<usize>,
    strategy: Option<Strategy>,
    load_on: Option<String>,
}

#[derive(Deserialize, Debug)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
enum GeometrySpec {
    Rectangle {
        width: f64,
        height: f64,
        #[serde(default, deserialize_with = "strict::point")]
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
        #[serde(deserialize_with = "strict::points")]
        outer: Vec<Point>,
        names: Option<Vec<String>>,
        #[serde(default, deserialize_with = "strict::rings")]
        holes: Vec<Vec<Point>>,
    },
    Gmsh {
        file: String,
    },
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct LatticeFile {
    structure: Option<Structure>,
    size: f64,
    disturbance: Option<f64>,
    seed: Option<u64>,
    angle: Option<f64>,
    calibration: Option<crate::methods::calibration::Calibration>,
    row_ends: Option<regular::RowEnds>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct MaterialFile {
    #[serde(rename = "E")]
    e: f64,
    nu: f64,
    plane: Option<Plane>,
    tensile_strength: Option<f64>,
}

#[derive(Debug, Clone)]
enum ValueSpec {
    Number(f64),
    Exact(ClosedForm),
}

/// A number, or a closed form's table: said so when it is neither (serde's untagged
/// enums only say that nothing matched).
impl<'de> Deserialize<'de> for ValueSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        match toml::Value::deserialize(d)? {
            toml::Value::Float(v) => Ok(ValueSpec::Number(v)),
            toml::Value::Integer(v) => Ok(ValueSpec::Number(v as f64)),
            toml::Value::Table(t) => ClosedForm::deserialize(toml::Value::Table(t))
                .map(ValueSpec::Exact)
                .map_err(|e| D::Error::custom(e.message())),
            other => Err(D::Error::custom(format!(
                "expected a number or a closed form {{ kind = \"...\", ... }}, found {}",
                other.type_str()
            ))),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct FixSpec {
    on: Option<String>,
    #[serde(default, deserialize_with = "strict::opt_point")]
    at: Option<Point>,
    ux: Option<ValueSpec>,
    uy: Option<ValueSpec>,
}

#[derive(Debug)]
enum TractionSpec {
    Uniform([f64; 2]),
    Exact(ClosedForm),
}

/// Two numbers, or a closed form's table (as [`ValueSpec`]).
impl<'de> Deserialize<'de> for TractionSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        match toml::Value::deserialize(d)? {
            toml::Value::Table(t) => ClosedForm::deserialize(toml::Value::Table(t))
                .map(TractionSpec::Exact)
                .map_err(|e| D::Error::custom(e.message())),
            v @ toml::Value::Array(_) => strict::point(v)
                .map(TractionSpec::Uniform)
                .map_err(|e| D::Error::custom(e.message())),
            other => Err(D::Error::custom(format!(
                "expected [tx, ty] or a closed form {{ kind = \"...\", ... }}, found {}",
                other.type_str()
            ))),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct LoadSpec {
    on: Option<String>,
    #[serde(default, deserialize_with = "strict::opt_point")]
    at: Option<Point>,
    #[serde(default, deserialize_with = "strict::opt_point")]
    force: Option<[f64; 2]>,
    traction: Option<TractionSpec>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ProbeSpec {
    name: String,
    quantity: Quantity,
    #[serde(default, deserialize_with = "strict::opt_segment")]
    line: Option<[Point; 2]>,
    samples: Option<usize>,
    #[serde(default, deserialize_with = "strict::opt_point")]
    point: Option<Point>,
    on: Option<String>,
    window: Option<f64>,
    reference: Option<ClosedForm>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct DefaultsFile {
    method: Option<MethodChoice>,
    layout: Option<Layout>,
    subsprings: Option<usize>,
    petsc: Option<Vec<String>>,
    solver: Option<crate::presets::Solver>,
    recovery: Option<crate::fields::Recovery>,
}

/// Values the command line sets over the scene file's (parsed, not yet validated).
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
    /// Methods to run.
    pub method: Option<MethodChoice>,
    /// hlsm sub-spring layout.
    pub layout: Option<Layout>,
    /// hlsm sub springs per piece.
    pub subsprings: Option<usize>,
    /// The most particles a lattice may have.
    pub max_particles: Option<usize>,
    /// Rotation of the lattice rows (degrees).
    pub lattice_angle: Option<f64>,
    /// How piece springs are calibrated.
    pub calibration: Option<crate::methods::calibration::Calibration>,
    /// Where hlsm's particle strains are evaluated.
    pub recovery: Option<crate::fields::Recovery>,
    /// How the rows of a regular rectangle end on its left and right edges.
    pub row_ends: Option<regular::RowEnds>,
    /// Fracture load steps.
    pub steps: Option<usize>,
    /// Fracture breaking strategy.
    pub strategy: Option<Strategy>,
}

/// A value with the name of where it came from (`--nu`, `material.nu`) for messages.
struct Sourced<T> {
    value: T,
    key: &'static str,
}

/// The command line's value if given, else the file's.
fn pick<T>(flag: Option<T>, flag_key: &'static str, file: T, file_key: &'static str) -> Sourced<T> {
    match flag {
        Some(value) => Sourced {
            value,
            key: flag_key,
        },
        None => Sourced {
            value: file,
            key: file_key,
        },
    }
}

/// Whether `v` is 0 or finite with a magnitude in `[1 / MAX_MAGNITUDE, MAX_MAGNITUDE]`:
/// what the formulas can square and multiply without overflow or underflow (a traction
/// of 1e-320 became a zero load).
fn in_range(v: f64) -> bool {
    v == 0.0 || (v.is_finite() && (1.0 / MAX_MAGNITUDE..=MAX_MAGNITUDE).contains(&v.abs()))
}

/// Checks a number is 0 or of a magnitude the solver can square (`in_range`).
pub fn check_number(key: &str, v: f64) -> Result<f64, String> {
    if in_range(v) {
        Ok(v)
    } else {
        Err(format!(
            "{key}: {} is not 0 or a finite number of magnitude in [{:e}, {MAX_MAGNITUDE:e}]",
            written(v),
            1.0 / MAX_MAGNITUDE
        ))
    }
}

fn check_point(key: &str, p: Point) -> Result<Point, String> {
    if p.iter().all(|&v| in_range(v)) {
        Ok(p)
    } else {
        Err(format!(
            "{key}: {p:?} is not a pair of numbers each 0 or of magnitude in [{:e}, {MAX_MAGNITUDE:e}]",
            1.0 / MAX_MAGNITUDE
        ))
    }
}

fn check_positive(key: &str, v: f64) -> Result<f64, String> {
    check_number(key, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{key}: {v} must be > 0"))
    }
}

/// Checks a name used in file names: letters, digits, `_`, `-`, `.`, not starting with
/// a dot, so results stay inside the output folder.
pub fn check_file_name(key: &str, name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{key}: '{}' must be 1 to 100 letters, digits, '_', '-' or '.', not starting with '.' (it names result files)",
            name.escape_debug()
        ))
    }
}

/// A parsed scene file, not yet built into a lattice.
#[derive(Debug)]
pub struct SceneSource {
    file: SceneFile,
    source: String,
    dir: PathBuf,
    text: String,
}

impl SceneSource {
    /// Parses `text`; `source` names the file in errors, `dir` resolves files it refers to.
    pub fn parse(text: &str, source: &str, dir: &Path) -> Result<Self, String> {
        let file: SceneFile = toml::from_str(text).map_err(|e| toml_error(source, text, &e))?;
        let s = SceneSource {
            file,
            source: source.to_string(),
            dir: dir.to_path_buf(),
            text: text.to_string(),
        };
        s.defaults()?;
        Ok(s)
    }

    /// Reads a scene file from disk (a regular file of at most [`MAX_SCENE_BYTES`]).
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = crate::files::read_limited(path, MAX_SCENE_BYTES)?;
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
        defaults(&self.file.defaults).map_err(|e| self.in_file(e))
    }

    /// The methods to run: the command line's choice over the scene's defaults (all three,
    /// hlsm with layout d and 2 sub springs, if neither says).
    pub fn methods(&self, o: &Overrides) -> Result<Vec<Method>, String> {
        let d = &self.file.defaults;
        let choice = self.method_choice(o);
        let layout = o.layout.or(d.layout).unwrap_or(Layout::D);
        let count = pick(
            o.subsprings,
            "--subsprings",
            d.subsprings.unwrap_or(2),
            "defaults.subsprings",
        );
        if !(1..=64).contains(&count.value) {
            let e = format!(
                "{} {}: must be a whole number from 1 to 64",
                count.key, count.value
            );
            return Err(if o.subsprings.is_some() {
                e
            } else {
                self.in_file(e)
            });
        }
        let subs = SubSprings {
            layout,
            count: count.value,
        };
        Ok(choice
            .kinds()
            .into_iter()
            .map(|k| Method::new(k, subs))
            .collect())
    }

    /// Whether the scene is a fracture test (it has a `[fracture]` table).
    pub fn is_fracture(&self) -> bool {
        self.file.fracture.is_some()
    }

    /// Whether the scene's lattice is a Gmsh mesh, read as it is (not generated).
    pub fn is_gmsh(&self) -> bool {
        matches!(self.file.geometry, GeometrySpec::Gmsh { .. })
    }

    /// The lattice structure with `o` (the command line's over the scene's).
    pub fn structure(&self, o: &Overrides) -> Structure {
        o.structure
            .or(self.file.lattice.as_ref().and_then(|l| l.structure))
            .unwrap_or(Structure::C)
    }

    /// Whether the structure with `o` moves particles at random: b or d with a
    /// disturbance above 0 (the command line's over the scene's, else the default).
    pub fn moves_particles(&self, o: &Overrides) -> bool {
        let disturbance = o
            .disturbance
            .or(self.file.lattice.as_ref().and_then(|l| l.disturbance))
            .unwrap_or(DEFAULT_DISTURBANCE);
        self.structure(o).disturbed() && disturbance > 0.0
    }

    /// Which methods the run asks for: the command line's over the scene's (all if
    /// neither says).
    pub fn method_choice(&self, o: &Overrides) -> MethodChoice {
        o.method
            .or(self.file.defaults.method)
            .unwrap_or(MethodChoice::All)
    }

    /// The lattice size with `o` (the command line's over the scene's), and the particle
    /// count estimated before building; `None` for a Gmsh mesh, whose lattice is fixed.
    pub fn lattice_estimate(&self, o: &Overrides) -> Result<Option<(f64, f64)>, String> {
        if let GeometrySpec::Gmsh { .. } = &self.file.geometry {
            return Ok(None);
        }
        let spec = lattice_spec(&self.file, o)?;
        Ok(Some((spec.size, particle_estimate(&self.file, &spec)?)))
    }

    /// Builds the lattice and everything on it.
    pub fn build(&self, overrides: &Overrides) -> Result<Scene, String> {
        build(&self.file, &self.source, &self.dir, overrides).map_err(|e| {
            // Errors about a command-line value name the flag, not the file.
            if e.starts_with("--") {
                e
            } else {
                self.in_file(e)
            }
        })
    }

    /// An error about the file: after its name, the line of the key the error starts
    /// with (`fix[0].ux: ...`; a key inside an inline table at the table's line), as
    /// TOML's own errors have it.
    fn in_file(&self, e: String) -> String {
        match line_of_key(&self.text, &e) {
            Some(l) => format!("{}: {e}", at_line(&self.source, l)),
            None => format!("{}: {e}", self.source),
        }
    }
}

/// `source` at line `l`: `file.toml:12`, or for a built-in scene, whose source is
/// `beam (the built-in meshes/beam.toml)`, the line inside the parenthesis.
fn at_line(source: &str, l: usize) -> String {
    match source.strip_suffix(')') {
        Some(named) => format!("{named}:{l})"),
        None => format!("{source}:{l}"),
    }
}

/// The line (1-based) of the `key = value` line whose full key ([`key_at`]) starts
/// `message`, or the nearest enclosing key that has a line of its own.
fn line_of_key(text: &str, message: &str) -> Option<usize> {
    let mut key = message.split([':', ' ']).next()?;
    let lines = text.lines().count();
    loop {
        if let Some(l) = (1..=lines).find(|&l| key_at(text, l).as_deref() == Some(key)) {
            return Some(l);
        }
        key = &key[..key.rfind('.')?];
    }
}

/// A TOML error as one line with the line it concerns; an unknown key is reported at its
/// own line (TOML reports the table's).
fn toml_error(source: &str, text: &str, e: &toml::de::Error) -> String {
    let message = e.message().replace('\n', " ");
    let mut line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    if let (Some(l), Some(key)) = (line, unknown_field(&message)) {
        let own = text.lines().enumerate().skip(l - 1).find(|(_, t)| {
            let t = t.trim_start();
            t.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        });
        if let Some((k, _)) = own {
            line = Some(k + 1);
        }
    }
    if let Some(own) = line.and_then(|l| culprit_line(text, l, &message)) {
        line = Some(own);
    }
    let value = line.and_then(|l| text.lines().nth(l - 1)?.split_once('=').map(|(_, v)| v));
    let message = in_toml_words(&message, value.unwrap_or_default().trim());
    match (line, line.and_then(|l| key_at(text, l))) {
        (Some(l), Some(key)) if !message.contains(&key) => {
            format!("{}: {key}: {message}", at_line(source, l))
        }
        (Some(l), _) => format!("{}: {message}", at_line(source, l)),
        _ => format!("{source}: {message}"),
    }
}

/// The full key (`lattice.structure`, `probe[0].quantity`) of the `key = value` line
/// `line` (1-based), from the table headers above it.
fn key_at(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let this = lines.get(line - 1)?.trim();
    let key = this.split_once('=')?.0.trim();
    if key.is_empty() || key.starts_with('[') {
        return None;
    }
    let header = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['));
    let Some(header) = header else {
        return Some(key.to_string());
    };
    if let Some(name) = header.strip_prefix("[[").and_then(|h| h.strip_suffix("]]")) {
        let name = name.trim();
        let index = lines[..line - 1]
            .iter()
            .filter(|l| {
                l.trim()
                    .strip_prefix("[[")
                    .and_then(|h| h.strip_suffix("]]"))
                    .map(str::trim)
                    == Some(name)
            })
            .count()
            - 1;
        return Some(format!("{name}[{index}].{key}"));
    }
    let name = header.trim_start_matches('[').trim_end_matches(']').trim();
    Some(format!("{name}.{key}"))
}

/// Where serde blames a whole table (`[geometry]`, whose `shape` picks the fields), the
/// one `key = value` line of that table (after the header at `line`, 1-based) whose value
/// is the one `message` names (`invalid type: string "sixty"`, `invalid length 3`).
fn culprit_line(text: &str, line: usize, message: &str) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    if !lines.get(line - 1)?.trim_start().starts_with('[') {
        return None;
    }
    let fits = |value: &str| -> bool {
        if let Some(rest) = message.strip_prefix("invalid type: string \"") {
            let shown = rest.split('"').next().unwrap_or_default();
            return value == format!("\"{shown}\"") || value == format!("'{shown}'");
        }
        if let Some(rest) = message.strip_prefix("invalid type: ") {
            let shown = rest.split('`').nth(1).unwrap_or_default();
            return !shown.is_empty() && value == shown
                || rest.starts_with("sequence") && value.starts_with('[')
                || rest.starts_with("map") && value.starts_with('{');
        }
        if let Some(rest) = message.strip_prefix("invalid length ") {
            let n: usize = rest
                .split(',')
                .next()
                .and_then(|n| n.parse().ok())
                .unwrap_or(0);
            return toml::from_str::<toml::Table>(&format!("v = {value}"))
                .ok()
                .and_then(|t| t.get("v").and_then(|v| v.as_array().map(Vec::len)))
                == Some(n);
        }
        false
    };
    let matches: Vec<usize> = lines[line..]
        .iter()
        .take_while(|l| !l.trim_start().starts_with('['))
        .enumerate()
        .filter(|(_, l)| {
            let value = l.split_once('=').map(|(_, v)| v);
            let value = value.map(|v| v.split(" #").next().unwrap_or(v).trim());
            value.is_some_and(fits)
        })
        .map(|(k, _)| line + k + 1)
        .collect();
    (matches.len() == 1).then(|| matches[0])
}

/// serde's names of types, as a scene file's TOML calls them.
const TOML_WORDS: [(&str, &str); 9] = [
    ("invalid type: sequence", "invalid type: array"),
    ("expected a sequence", "expected an array"),
    ("expected f64", "expected a number"),
    ("expected usize", "expected a whole number >= 0"),
    ("expected u64", "expected a whole number >= 0"),
    ("expected u32", "expected a whole number >= 0"),
    ("expected i64", "expected a whole number"),
    ("expected i32", "expected a whole number"),
    ("invalid type: floating point", "invalid type: number"),
];

/// A serde message in TOML's words ([`TOML_WORDS`]): "invalid type: map, expected f64"
/// for `E = 1979-05-27` reads "invalid type: date-time, expected a number". `value` is
/// the blamed line's value, which tells a date-time (serde's map) from a table.
fn in_toml_words(message: &str, value: &str) -> String {
    let map = match value.starts_with(|c: char| c.is_ascii_digit()) {
        true => "invalid type: date-time",
        false => "invalid type: table",
    };
    TOML_WORDS.iter().fold(
        message.replace("invalid type: map", map),
        |m, (serde, toml)| m.replace(serde, toml),
    )
}

fn unknown_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split('`').next()
}

fn defaults(d: &DefaultsFile) -> Result<Defaults, String> {
    let petsc = d.petsc.clone().unwrap_or_default();
    let mut after_option = false;
    for o in &petsc {
        if o.starts_with("--") {
            return Err(format!(
                "defaults.petsc: '{o}' is not a PETSc option (PETSc's take one dash)"
            ));
        }
        let is_option = o.starts_with('-') && o.parse::<f64>().is_err();
        if !is_option && !after_option {
            return Err(format!(
                "defaults.petsc: '{o}' is neither a PETSc option (one dash) nor the value of one"
            ));
        }
        after_option = is_option;
    }
    crate::files::options_files(&petsc).map_err(|e| format!("defaults.petsc: {e}"))?;
    Ok(Defaults {
        method: d.method,
        layout: d.layout,
        subsprings: d.subsprings,
        petsc,
        solver: d.solver,
    })
}

fn material(m: Option<&MaterialFile>, o: &Overrides) -> Result<(Material, Option<f64>), String> {
    let m = m.ok_or("missing [material] (E, nu, plane)")?;
    let e = pick(o.young, "--young", m.e, "material.E");
    let nu = pick(o.nu, "--nu", m.nu, "material.nu");
    if !(e.value > 1.0 / MAX_MAGNITUDE && e.value <= MAX_MAGNITUDE) {
        return Err(format!(
            "{} {}: Young's modulus must be a number in ({:e}, {MAX_MAGNITUDE:e}]",
            e.key,
            written(e.value),
            1.0 / MAX_MAGNITUDE
        ));
    }
    if !(nu.value > -1.0 && nu.value < 0.5) {
        return Err(format!(
            "{} {}: Poisson's ratio must lie in (-1, 0.5)",
            nu.key,
            written(nu.value)
        ));
    }
    if let Some(t) = m.tensile_strength {
        check_positive("material.tensile_strength", t)?;
    }
    let material = Material {
        e: e.value,
        nu: nu.value,
        plane: o.plane.or(m.plane).unwrap_or(Plane::Stress),
    };
    Ok((material, m.tensile_strength))
}

/// The lattice to build, checked (Gmsh scenes have none).
fn lattice_spec(file: &SceneFile, o: &Overrides) -> Result<LatticeSpec, String> {
    let lf = file
        .lattice
        .as_ref()
        .ok_or("missing [lattice] (structure, size)")?;
    let size = pick(o.lattice_size, "--lattice-size", lf.size, "lattice.size");
    if !(size.value.is_finite() && size.value > 0.0) {
        return Err(format!(
            "{} {}: must be a finite number > 0",
            size.key,
            written(size.value)
        ));
    }
    let disturbance = pick(
        o.disturbance,
        "--disturbance",
        lf.disturbance.unwrap_or(DEFAULT_DISTURBANCE),
        "lattice.disturbance",
    );
    if !(0.0..0.5).contains(&disturbance.value) {
        return Err(format!(
            "{} {}: must lie in [0, 0.5)",
            disturbance.key,
            written(disturbance.value)
        ));
    }
    let structure = o.structure.or(lf.structure).unwrap_or(Structure::C);
    let angle = pick(
        o.lattice_angle,
        "--lattice-angle",
        lf.angle.unwrap_or(0.0),
        "lattice.angle",
    );
    if !(angle.value.is_finite() && angle.value.abs() <= 360.0) {
        return Err(format!(
            "{} {}: must be a number of degrees in [-360, 360]",
            angle.key,
            written(angle.value)
        ));
    }
    // A turn by a whole number of turns more or less is the same turn, and the same
    // lattice (360 built another one than 0, 180 another than -180).
    let turn = angle.value - 360.0 * (angle.value / 360.0).round();
    // To a nano-degree, so that the whole turn's roundoff (-349.9 + 360 =
    // 10.100000000000023) makes no other lattice.
    let turn = (turn * 1e9).round() / 1e9;
    let turn = if turn == -180.0 { 180.0 } else { turn };
    if turn.abs() >= 1e-6 && !structure.regular() {
        return Err(format!(
            "{} {}: turns the rows of the regular structures c and d, not structure {}",
            angle.key,
            written(angle.value),
            crate::names::Named::name(structure)
        ));
    }
    Ok(LatticeSpec {
        structure,
        size: size.value,
        disturbance: disturbance.value,
        seed: o.seed.or(lf.seed).unwrap_or(1),
        // Below a micro-degree a turn moves no particle by more than roundoff.
        angle: if turn.abs() < 1e-6 { 0.0 } else { turn },
    })
}

/// The body's area and boundary length, from the numbers of the geometry alone (before
/// any polyline or lattice is made), to estimate the particle count.
fn extent(g: &GeometrySpec) -> Result<(f64, f64), String> {
    use std::f64::consts::PI;
    let positive = check_positive;
    Ok(match g {
        GeometrySpec::Rectangle {
            width,
            height,
            origin,
        } => {
            check_point("geometry.origin", *origin)?;
            let (w, h) = (
                positive("geometry.width", *width)?,
                positive("geometry.height", *height)?,
            );
            (w * h, 2.0 * (w + h))
        }
        GeometrySpec::PlateWithHole {
            width,
            height,
            radius,
        } => {
            let (w, h) = (
                positive("geometry.width", *width)?,
                positive("geometry.height", *height)?,
            );
            let r = positive("geometry.radius", *radius)?;
            if r >= w || r >= h {
                return Err(format!("geometry.radius: {r} leaves no plate"));
            }
            (w * h - PI * r * r / 4.0, 2.0 * (w + h) + PI * r / 2.0)
        }
        GeometrySpec::QuarterDisc { radius } => {
            let r = positive("geometry.radius", *radius)?;
            (PI * r * r / 4.0, 2.0 * r + PI * r / 2.0)
        }
        GeometrySpec::CrackedRectangle {
            width,
            height,
            crack,
        } => {
            let (w, h) = (
                positive("geometry.width", *width)?,
                positive("geometry.height", *height)?,
            );
            let c = positive("geometry.crack", *crack)?;
            if c >= w {
                return Err(format!(
                    "geometry.crack: {c} must be shorter than the width {w}"
                ));
            }
            (w * h, 2.0 * (w + h))
        }
        GeometrySpec::Polygon { outer, holes, .. } => {
            for (i, p) in outer.iter().enumerate() {
                check_point(&format!("geometry.outer[{i}]"), *p)?;
            }
            for (k, h) in holes.iter().enumerate() {
                for (i, p) in h.iter().enumerate() {
                    check_point(&format!("geometry.holes[{k}][{i}]"), *p)?;
                }
            }
            let ring = |pts: &[Point]| {
                let n = pts.len();
                let area2: f64 = (0..n)
                    .map(|i| pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1])
                    .sum();
                let length: f64 = (0..n)
                    .map(|i| crate::geom::dist(pts[i], pts[(i + 1) % n]))
                    .sum();
                (area2.abs() / 2.0, length)
            };
            let (a, l) = ring(outer);
            holes
                .iter()
                .map(|h| ring(h))
                .fold((a, l), |(a, l), (ha, hl)| (a - ha, l + hl))
        }
        GeometrySpec::Gmsh { .. } => unreachable!("gmsh meshes have no geometry numbers"),
    })
}

/// How many more interior particles a Delaunay lattice (structures a, b) has than a
/// regular one of the same size, at most: its refinement splits every triangle larger
/// than the equilateral one, which leaves them smaller on average (1.25-1.63x on the
/// shipped bodies; the estimate without it let `--max-particles 6000` build 8140).
const DELAUNAY_DENSITY: f64 = 1.7;

/// The particles a lattice of `spec` will have: one per sqrt(3)/2 s^2 of a triangular
/// lattice ([`DELAUNAY_DENSITY`] times that for structures a, b), plus the boundary's.
fn particle_estimate(file: &SceneFile, spec: &LatticeSpec) -> Result<f64, String> {
    let (area, perimeter) = extent(&file.geometry)?;
    let s = spec.size;
    let density = if spec.structure.regular() {
        1.0
    } else {
        DELAUNAY_DENSITY
    };
    Ok(density * area / (0.75f64.sqrt() * s * s) + perimeter / s)
}

/// Refuses a lattice whose estimated particle count passes the limit, before any of it
/// is built.
fn check_particle_estimate(
    file: &SceneFile,
    spec: &LatticeSpec,
    o: &Overrides,
) -> Result<(), String> {
    let s = spec.size;
    let estimate = particle_estimate(file, spec)?;
    let limit = o.max_particles.unwrap_or(DEFAULT_MAX_PARTICLES);
    let key = if o.lattice_size.is_some() {
        "--lattice-size"
    } else {
        "lattice.size"
    };
    if estimate.is_infinite() {
        return Err(format!(
            "{key} {}: too small for the body (its particle count overflows)",
            written(s)
        ));
    }
    if estimate.is_nan() || estimate > limit as f64 {
        return Err(format!(
            "{key} {}: about {estimate:.2e} particles, more than the limit {limit} (about {} for hlsm on one rank; raise it with --max-particles)",
            written(s),
            gigabytes(estimate.min(1e30) * 3400.0)
        ));
    }
    // Every rank builds the whole lattice before the split (about 195 bytes per particle
    // with its graph, README, Scaling): past the machine's memory the run is only killed.
    let whole = estimate * WHOLE_LATTICE_BYTES;
    if let Some(memory) = crate::files::machine_memory().filter(|&m| whole > m as f64) {
        return Err(format!(
            "{key} {}: about {estimate:.2e} particles, whose whole lattice (built on every rank before the split, about {WHOLE_LATTICE_BYTES} bytes per particle) needs {}, more than this machine's {}",
            written(s),
            gigabytes(whole),
            gigabytes(memory as f64)
        ));
    }
    // At least 2 DOFs per particle (fem, lsm): PETSc's index type must number them.
    if !crate::petsc::fits_index((2.0 * estimate).min(1e18) as usize) {
        return Err(format!(
            "{key} {}: about {estimate:.2e} particles, whose unknowns exceed PETSc's {}-bit indices: build with --features petsc64",
            written(s),
            crate::petsc::INDEX_BITS
        ));
    }
    Ok(())
}

/// `bytes` in GB for a message, with two significant digits (not 16, nor `0.0 GB`).
fn gigabytes(bytes: f64) -> String {
    format!("{} GB", crate::show::sig(bytes / 1e9, 2))
}

/// Bytes per particle of the whole lattice and its graph, which every rank holds until
/// the split (measured: 745 MiB at 4e6 particles, README, Scaling).
pub const WHOLE_LATTICE_BYTES: f64 = 195.0;

fn domain(g: &GeometrySpec, size: f64) -> Result<Domain, String> {
    let d = match g {
        GeometrySpec::Rectangle {
            width,
            height,
            origin,
        } => geometry::rectangle(*origin, *width, *height),
        GeometrySpec::PlateWithHole {
            width,
            height,
            radius,
        } => geometry::plate_with_hole(*width, *height, *radius, size),
        GeometrySpec::QuarterDisc { radius } => geometry::quarter_disc(*radius, size),
        GeometrySpec::CrackedRectangle {
            width,
            height,
            crack,
        } => geometry::cracked_rectangle(*width, *height, *crack),
        GeometrySpec::Polygon {
            outer,
            names,
            holes,
        } => geometry::polygon(outer.clone(), names.clone(), holes.clone())
            .map_err(|e| format!("geometry: {e}"))?,
        GeometrySpec::Gmsh { .. } => unreachable!("gmsh meshes have no domain"),
    };
    d.validate().map_err(|e| format!("geometry: {e}"))?;
    Ok(d)
}

/// Points the lattice must contain, with their keys: where supports and point loads act.
fn required_points(file: &SceneFile) -> Result<Vec<(Point, String)>, String> {
    let fixes = file
        .fix
        .iter()
        .enumerate()
        .filter_map(|(i, f)| f.at.map(|p| (p, format!("fix[{i}].at"))));
    let loads = file
        .load
        .iter()
        .enumerate()
        .filter_map(|(i, l)| l.at.map(|p| (p, format!("load[{i}].at"))));
    fixes
        .chain(loads)
        .map(|(p, key)| check_point(&key, p).map(|p| (p, key)))
        .collect()
}

/// The lattice with its named boundary parts.
struct Body {
    lattice: Lattice,
    parts: BTreeMap<String, Vec<[usize; 2]>>,
    domain: Option<Domain>,
}

fn body(file: &SceneFile, dir: &Path, o: &Overrides) -> Result<Body, String> {
    if let GeometrySpec::Gmsh { file: name } = &file.geometry {
        let obtuse = o
            .row_ends
            .or(file.lattice.as_ref().and_then(|l| l.row_ends));
        if obtuse == Some(regular::RowEnds::Obtuse) {
            return Err(
                "row ends obtuse: a Gmsh mesh is read as it is, its rows are not generated".into(),
            );
        }
        let limit = o.max_particles.unwrap_or(DEFAULT_MAX_PARTICLES);
        let m = gmsh::read(&dir.join(name), limit).map_err(|e| format!("geometry.file: {e}"))?;
        return Ok(Body {
            lattice: m.lattice,
            parts: m.parts,
            domain: None,
        });
    }
    let spec = lattice_spec(file, o)?;
    check_particle_estimate(file, &spec, o)?;
    let d = domain(&file.geometry, spec.size)?;
    let tol = 1e-9 * d.scale();
    let required = required_points(file)?;
    for (p, key) in &required {
        if !d.contains(*p, tol) {
            return Err(format!("{key}: the point {p:?} is outside the body"));
        }
    }
    let points: Vec<Point> = required.iter().map(|(p, _)| *p).collect();
    let (ends, ends_key) = match o.row_ends {
        Some(e) => (e, "--row-ends"),
        None => (
            file.lattice
                .as_ref()
                .and_then(|l| l.row_ends)
                .unwrap_or_default(),
            "lattice.row_ends",
        ),
    };
    let lattice = match regular_rectangle(&file.geometry, &spec, ends) {
        Some(l) if points.iter().all(|&r| l.find_point(r, tol).is_some()) => l,
        _ if ends == regular::RowEnds::Obtuse => {
            return Err(format!(
                "{ends_key} obtuse: only for a rectangle with structure c, angle 0, and supports, loads and probes at particles of that lattice"
            ))
        }
        _ => generate::generate(&d, &spec, &points).map_err(|e| format!("lattice: {e}"))?,
    };
    let mut parts: BTreeMap<String, Vec<[usize; 2]>> = BTreeMap::new();
    for [a, b] in lattice.boundary_edges() {
        if let Some(name) = d.part_of(
            lattice.points[a],
            lattice.points[b],
            tol.max(1e-6 * spec.size),
        ) {
            parts.entry(name.to_string()).or_default().push([a, b]);
        }
    }
    Ok(Body {
        lattice,
        parts,
        domain: Some(d),
    })
}

/// The fully regular lattice of a rectangle (structure c), if it fits.
fn regular_rectangle(
    g: &GeometrySpec,
    spec: &LatticeSpec,
    ends: regular::RowEnds,
) -> Option<Lattice> {
    let GeometrySpec::Rectangle {
        width,
        height,
        origin,
    } = g
    else {
        return None;
    };
    if spec.structure != Structure::C || spec.angle != 0.0 {
        return None;
    }
    let mut l = regular::rectangle_with(*width, *height, spec.size, ends).ok()?;
    l.points
        .iter_mut()
        .for_each(|p| *p = [p[0] + origin[0], p[1] + origin[1]]);
    Some(l)
}

fn part<'a>(
    parts: &'a BTreeMap<String, Vec<[usize; 2]>>,
    key: &str,
    name: &str,
) -> Result<&'a Vec<[usize; 2]>, String> {
    parts.get(name).ok_or_else(|| {
        let known: Vec<&str> = parts.keys().map(String::as_str).collect();
        let known = if known.is_empty() {
            "none".to_string()
        } else {
            known.join(", ")
        };
        format!(
            "{key}: no boundary part '{}' (parts: {known})",
            name.escape_debug()
        )
    })
}

/// The particles of boundary part `name`, sorted, each once.
fn part_particles(
    parts: &BTreeMap<String, Vec<[usize; 2]>>,
    key: &str,
    name: &str,
) -> Result<Vec<usize>, String> {
    let mut ps: Vec<usize> = part(parts, key, name)?.iter().flatten().copied().collect();
    ps.sort_unstable();
    ps.dedup();
    Ok(ps)
}

fn particle_at(lattice: &Lattice, key: &str, p: Point, tol: f64) -> Result<usize, String> {
    let p = check_point(key, p)?;
    lattice
        .find_point(p, tol)
        .ok_or_else(|| format!("{key}: no particle at {p:?} (the point is not on the lattice)"))
}

/// Where a support acts: a boundary part's particles or one particle.
fn support_particles(f: &FixSpec, key: &str, body: &Body, tol: f64) -> Result<Vec<usize>, String> {
    match (&f.on, f.at) {
        (Some(name), None) => part_particles(&body.parts, &format!("{key}.on"), name),
        (None, Some(p)) => Ok(vec![particle_at(
            &body.lattice,
            &format!("{key}.at"),
            p,
            tol,
        )?]),
        _ => Err(format!(
            "{key}: give exactly one of 'on' (a boundary part) or 'at' (a point)"
        )),
    }
}

/// The supports. A DOF fixed twice must be fixed to the same value (then it is kept once).
fn supports(
    file: &SceneFile,
    body: &Body,
    material: &Material,
    tol: f64,
) -> Result<Vec<Fixed>, String> {
    let mut fixed: Vec<Fixed> = Vec::new();
    let mut by_dof: BTreeMap<(usize, usize), (f64, String)> = BTreeMap::new();
    for (i, f) in file.fix.iter().enumerate() {
        let key = format!("fix[{i}]");
        let particles = support_particles(f, &key, body, tol)?;
        if f.ux.is_none() && f.uy.is_none() {
            return Err(format!("{key}: fixes nothing (give ux and/or uy)"));
        }
        for (axis, value, name) in [(0, &f.ux, "ux"), (1, &f.uy, "uy")] {
            let Some(value) = value else { continue };
            let vkey = format!("{key}.{name}");
            for &p in &particles {
                let v = match value {
                    ValueSpec::Number(v) => check_number(&vkey, *v)?,
                    ValueSpec::Exact(c) => {
                        c.check(&vkey)?;
                        c
                    }
                    .displacement(body.lattice.points[p], material)
                    .map(|u| u[axis])
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("{vkey}: the closed form gives no {name}"))?,
                };
                match by_dof.get(&(p, axis)) {
                    Some((old, _)) if (old - v).abs() <= 1e-12 * old.abs().max(v.abs()) => continue,
                    Some((old, old_key)) => {
                        return Err(format!(
                            "{vkey} = {} contradicts {old_key} = {} at the particle {:?}",
                            written(v),
                            written(*old),
                            body.lattice.points[p]
                        ))
                    }
                    None => {
                        by_dof.insert((p, axis), (v, vkey.clone()));
                    }
                }
                fixed.push(Fixed {
                    particle: p,
                    component: Dof::displacement(axis),
                    value: v,
                });
            }
        }
    }
    Ok(fixed)
}

/// Point forces and edge tractions.
fn loads(
    file: &SceneFile,
    body: &Body,
    tol: f64,
) -> Result<(Vec<PointForce>, Vec<Traction>), String> {
    let mut forces = Vec::new();
    let mut tractions = Vec::new();
    for (i, l) in file.load.iter().enumerate() {
        let key = format!("load[{i}]");
        match (&l.on, l.at, l.force, &l.traction) {
            (None, Some(p), Some(force), None) => forces.push(PointForce {
                particle: particle_at(&body.lattice, &format!("{key}.at"), p, tol)?,
                force: check_point(&format!("{key}.force"), force)?,
            }),
            (Some(name), None, None, Some(t)) => tractions.push(Traction {
                edges: part(&body.parts, &format!("{key}.on"), name)?.clone(),
                load: match t {
                    TractionSpec::Uniform(v) => {
                        TractionLoad::Uniform(check_point(&format!("{key}.traction"), *v)?)
                    }
                    TractionSpec::Exact(c) => {
                        c.check(&format!("{key}.traction"))?;
                        TractionLoad::Exact(c.clone())
                    }
                },
            }),
            _ => {
                return Err(format!(
                    "{key}: give 'at' with 'force', or 'on' with 'traction'"
                ))
            }
        }
    }
    Ok((forces, tractions))
}

fn probe_shape(
    p: &ProbeSpec,
    key: &str,
    body: &Body,
    fixed: &[Fixed],
) -> Result<ProbeShape, String> {
    let traction = p.quantity == Quantity::Traction;
    match (&p.on, traction) {
        (Some(_), false) => {
            return Err(format!(
                "{key}.on: only a 'traction' probe samples a boundary part (give 'line' or 'point')"
            ))
        }
        (None, true) => {
            return Err(format!(
                "{key}: a 'traction' probe samples a supported boundary part: give 'on'"
            ))
        }
        (Some(name), true) => {
            if p.line.is_some() || p.point.is_some() || p.samples.is_some() {
                return Err(format!(
                    "{key}: give 'on' without 'line', 'samples' or 'point'"
                ));
            }
            let window = match p.window {
                Some(w) => Some(check_positive(&format!("{key}.window"), w)?),
                None => None,
            };
            let edges = part(&body.parts, &format!("{key}.on"), name)?;
            let held: std::collections::BTreeSet<usize> =
                fixed.iter().map(|f| f.particle).collect();
            if let Some(&a) = edges.iter().flatten().find(|p| !held.contains(p)) {
                return Err(format!(
                    "{key}.on: the part '{name}' is not supported (particle {a} has no fixed component): a traction from forces needs its reactions"
                ));
            }
            let mut probe = PartProbe::new(&body.lattice.points, edges, window);
            let held: std::collections::HashSet<(usize, Dof)> =
                fixed.iter().map(|f| (f.particle, f.component)).collect();
            probe.share_ends(
                &body.lattice.points,
                edges,
                &body.lattice.boundary_edges(),
                |p, c| held.contains(&(p, c)),
            );
            return Ok(ProbeShape::Part(probe));
        }
        (None, false) => {}
    }
    if p.window.is_some() {
        return Err(format!(
            "{key}.window: only a 'traction' probe averages over a window"
        ));
    }
    match (p.line, p.samples, p.point) {
        (Some(line), samples, None) => {
            let samples = samples.unwrap_or(50);
            if !(2..=100_000).contains(&samples) {
                return Err(format!("{key}.samples: {samples} must be from 2 to 100000"));
            }
            let from = check_point(&format!("{key}.line[0]"), line[0])?;
            let to = check_point(&format!("{key}.line[1]"), line[1])?;
            if from == to {
                return Err(format!("{key}.line: its two ends are the same point"));
            }
            Ok(ProbeShape::Line { from, to, samples })
        }
        (None, None, Some(point)) => Ok(ProbeShape::Point(check_point(
            &format!("{key}.point"),
            point,
        )?)),
        _ => Err(format!(
            "{key}: give 'line' (with optional 'samples') or 'point'"
        )),
    }
}

/// The error of a closed form (at scene key `key`) that gives no finite number at `x`.
fn overflow_error(key: &str, x: Point) -> String {
    format!(
        "{key}: the closed form is no finite number of magnitude at most {MAX_MAGNITUDE:e} at {x:?} (its load or sizes are out of scale)"
    )
}

/// The most samples all probes of a scene may take together.
pub const MAX_PROBE_SAMPLES: usize = 1_000_000;

fn probes(
    file: &SceneFile,
    body: &Body,
    fixed: &[Fixed],
    material: &Material,
    tol: f64,
) -> Result<Vec<Probe>, String> {
    let domain = body.domain.as_ref();
    let mut probes: Vec<Probe> = Vec::new();
    let mut samples = 0;
    for (i, p) in file.probe.iter().enumerate() {
        let key = format!("probe[{i}]");
        // Counted before the samples are made: each probe is within its limit, their
        // sum must be too.
        samples += if p.line.is_some() {
            p.samples.unwrap_or(50)
        } else {
            1
        };
        if samples > MAX_PROBE_SAMPLES {
            return Err(format!(
                "{key}: the probes' samples add up to more than {MAX_PROBE_SAMPLES}"
            ));
        }
        check_file_name(&format!("{key}.name"), &p.name)?;
        if probes.iter().any(|q| q.name == p.name) {
            return Err(format!(
                "{key}.name: a probe named '{}' comes before",
                p.name
            ));
        }
        let shape = probe_shape(p, &key, body, fixed)?;
        if let Some(r) = &p.reference {
            r.check(&format!("{key}.reference"))?;
            if !r.gives(p.quantity) {
                return Err(format!(
                    "{key}.reference: a {} closed form gives no {}",
                    r.kind(),
                    crate::names::Named::name(p.quantity)
                ));
            }
            let overflow = shape
                .points()
                .into_iter()
                .find(|&x| r.overflows(p.quantity, x, material));
            if let Some(x) = overflow {
                return Err(overflow_error(&format!("{key}.reference"), x));
            }
        }
        if let Some(d) = domain {
            if shape.points().into_iter().all(|x| !d.contains(x, tol)) {
                return Err(format!("{key}: the probe lies outside the body"));
            }
        }
        probes.push(Probe {
            name: p.name.clone(),
            quantity: p.quantity,
            shape,
            reference: p.reference.clone(),
        });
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
    Ok(probes)
}

fn scene_name(file: &SceneFile, source: &str) -> Result<String, String> {
    match &file.name {
        Some(n) => {
            check_file_name("name", n)?;
            Ok(n.clone())
        }
        None => {
            let stem = Path::new(source)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".into());
            check_file_name("name (default: the file name)", &stem)?;
            Ok(stem)
        }
    }
}

/// The fracture test of a scene with a `[fracture]` table: it needs a tensile strength
/// and a prescribed displacement to scale.
fn fracture(
    file: &SceneFile,
    tensile_strength: Option<f64>,
    fixed: &[Fixed],
    body: &Body,
    o: &Overrides,
) -> Result<Option<FractureSpec>, String> {
    let Some(f) = &file.fracture else {
        return match (o.steps, o.strategy) {
            (Some(_), _) => {
                Err("--steps: the scene has no [fracture] table: it is not a fracture test".into())
            }
            (_, Some(_)) => Err(
                "--strategy: the scene has no [fracture] table: it is not a fracture test".into(),
            ),
            _ => Ok(None),
        };
    };
    let tensile_strength = tensile_strength.ok_or(
        "material.tensile_strength: missing: a fracture test ([fracture]) needs the tensile strength",
    )?;
    let steps = pick(
        o.steps,
        "--steps",
        f.steps.unwrap_or(DEFAULT_STEPS),
        "fracture.steps",
    );
    if !(1..=MAX_STEPS).contains(&steps.value) {
        return Err(format!(
            "{} {}: must be a whole number from 1 to {MAX_STEPS}",
            steps.key, steps.value
        ));
    }
    if fixed.iter().all(|f| f.value == 0.0) {
        return Err("fix: a fracture test scales a prescribed displacement from 0, and no support prescribes a nonzero ux or uy".into());
    }
    let load_on = match &f.load_on {
        None => None,
        Some(name) => {
            let ps = part_particles(&body.parts, "fracture.load_on", name)?;
            if !fixed
                .iter()
                .any(|f| f.value != 0.0 && ps.binary_search(&f.particle).is_ok())
            {
                return Err(format!(
                    "fracture.load_on: the part '{name}' has no prescribed nonzero displacement to measure the load at"
                ));
            }
            Some(ps)
        }
    };
    let strategy = o.strategy.or(f.strategy).unwrap_or(Strategy::All);
    if strategy == Strategy::Event && o.steps.is_some() {
        return Err("--steps: no effect on this run (strategy event solves once per breaking, with no load steps)".into());
    }
    Ok(Some(FractureSpec {
        tensile_strength,
        steps: steps.value,
        strategy,
        load_on,
    }))
}

fn build(file: &SceneFile, source: &str, dir: &Path, o: &Overrides) -> Result<Scene, String> {
    let name = scene_name(file, source)?;
    let (material, tensile_strength) = material(file.material.as_ref(), o)?;
    let body = body(file, dir, o)?;
    let scale = body
        .lattice
        .points
        .iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()))
        .max(1.0);
    let tol = 1e-9 * scale;
    let fixed = supports(file, &body, &material, tol)?;
    let (forces, tractions) = loads(file, &body, tol)?;
    let probes = probes(file, &body, &fixed, &material, tol)?;
    let reference = match &file.reference {
        Some(r) => {
            r.check("reference")?;
            if !r.whole_field() {
                return Err(
                    "reference: this kind of closed form does not give both displacement components, which the body's L2 error needs (uniaxial_tension and cantilever do; give it to a probe instead)"
                        .into(),
                );
            }
            let overflow = body.lattice.points.iter().find(|&&x| {
                r.displacement(x, &material)
                    .is_some_and(|u| u.iter().any(|&v| closed_forms::out_of_scale(v)))
            });
            if let Some(x) = overflow {
                return Err(overflow_error("reference", *x));
            }
            Some(r.clone())
        }
        None => None,
    };
    let fracture = fracture(file, tensile_strength, &fixed, &body, o)?;
    let quality = quality(&body.lattice);
    let calibration = o
        .calibration
        .or(file.lattice.as_ref().and_then(|l| l.calibration))
        .unwrap_or_default();
    let recovery = o.recovery.or(file.defaults.recovery).unwrap_or_default();
    Ok(Scene {
        name,
        calibration,
        recovery,
        description: file.description.clone().unwrap_or_default(),
        lattice: body.lattice,
        material,
        tensile_strength,
        fracture,
        fixed,
        forces,
        tractions,
        parts: body.parts,
        probes,
        headline: file.headline.clone(),
        reference,
        defaults: defaults(&file.defaults)?,
        quality,
    })
}
