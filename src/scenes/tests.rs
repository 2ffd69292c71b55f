use super::file::{Overrides, SceneSource};
use super::held::check_rigid_motion;
use super::*;
use crate::lattice::generate::Structure;
use std::path::Path;

fn build(text: &str) -> Result<Scene, String> {
    SceneSource::parse(text, "test.toml", Path::new("."))
        .and_then(|s| s.build(&Overrides::default()))
}

const GOOD: &str = r#"
[geometry]
shape = "rectangle"
width = 10.0
height = 4.0
[lattice]
size = 1.0
[material]
E = 1e9
nu = 0.2
[[fix]]
on = "left"
ux = 0.0
uy = 0.0
[[load]]
at = [10.0, 2.0]
force = [0.0, -1.0]
"#;

fn with(replace: &str, by: &str) -> String {
    assert!(GOOD.contains(replace), "{replace}");
    GOOD.replace(replace, by)
}

#[test]
fn every_shipped_scene_builds_with_its_points_parts_and_probes() {
    for (name, _) in SHIPPED {
        let s = open(name).unwrap().build(&Overrides::default()).unwrap();
        assert_eq!(s.name, name);
        check_rigid_motion(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!s.fixed.is_empty(), "{name}");
        assert!(!s.probes.is_empty(), "{name}");
        assert!(s.quality.min_angle_deg > 15.0, "{name}: {:?}", s.quality);
        for f in &s.forces {
            assert!(f.force != [0.0, 0.0]);
        }
    }
}

#[test]
fn the_particle_estimate_is_near_the_lattice_for_every_structure() {
    // `--max-particles 6000` built 8140 particles of structure b on the cantilever.
    for (name, _) in SHIPPED {
        for structure in [Structure::A, Structure::B, Structure::C, Structure::D] {
            let o = Overrides {
                structure: Some(structure),
                ..Default::default()
            };
            let source = open(name).unwrap();
            let (_, estimate) = source.lattice_estimate(&o).unwrap().unwrap();
            let built = source.build(&o).unwrap().lattice.points.len() as f64;
            // 0.86 (the beam's regular strip: its row ends) to 1.14; structures a and b
            // were at 0.6 before the Delaunay density.
            let ratio = estimate / built;
            assert!(
                (0.85..1.2).contains(&ratio),
                "{name} {structure:?}: {estimate} for {built}"
            );
        }
    }
}

#[test]
fn a_good_scene_builds_and_overrides_apply() {
    let s = build(GOOD).unwrap();
    assert_eq!(s.name, "test");
    assert!(s.lattice.find_point([10.0, 2.0], 1e-9).is_some());
    assert_eq!(
        s.parts.keys().cloned().collect::<Vec<_>>(),
        ["bottom", "left", "right", "top"]
    );
    let o = Overrides {
        lattice_size: Some(0.5),
        nu: Some(0.3),
        ..Default::default()
    };
    let fine = SceneSource::parse(GOOD, "t.toml", Path::new("."))
        .unwrap()
        .build(&o)
        .unwrap();
    assert!(fine.lattice.points.len() > 3 * s.lattice.points.len());
    assert_eq!(fine.material.nu, 0.3);
}

fn fails(text: &str, expect: &[&str]) {
    let e = build(text).map(|_| ()).unwrap_err();
    assert!(!e.contains('\n'), "one line: {e}");
    assert!(e.starts_with("test.toml"), "names the file: {e}");
    for x in expect {
        assert!(e.contains(x), "expected '{x}' in: {e}");
    }
}

#[test]
fn unknown_keys_are_errors_naming_the_key_and_line() {
    fails(&format!("colour = 1\n{GOOD}"), &["test.toml:1", "colour"]);
    fails(&with("size = 1.0", "size = 1.0\nspacing = 2"), &["spacing"]);
    fails(
        &with("shape = \"rectangle\"", "shape = \"rectangle\"\nradius = 3"),
        &["radius"],
    );
    fails(
        &with("shape = \"rectangle\"", "shape = \"hexagon\""),
        &["hexagon"],
    );
}

#[test]
fn a_value_of_the_wrong_type_is_named_in_toml_words() {
    // serde's words read "invalid type: map, expected f64" for a date-time.
    let typed = |value: &str, expect: &str| {
        fails(
            &with("E = 1e9", &format!("E = {value}")),
            &["test.toml:9: material.E", expect],
        );
    };
    typed("1979-05-27", "invalid type: date-time, expected a number");
    typed("{ a = 1 }", "invalid type: table, expected a number");
    typed("[1e9]", "invalid type: array, expected a number");
    typed("\"1e9\"", "invalid type: string \"1e9\", expected a number");
    let fracture = format!("{GOOD}[fracture]\nsteps = 2.5\n");
    fails(
        &fracture,
        &[
            "fracture.steps",
            "invalid type: number `2.5`, expected a whole number >= 0",
        ],
    );
    fails(
        &with("force = [0.0, -1.0]", "force = 1.0"),
        &["load[0].force", "expected an array"],
    );
}

#[test]
fn material_errors() {
    let no_material = GOOD.replace("[material]\nE = 1e9\nnu = 0.2\n", "");
    fails(&no_material, &["missing [material]"]);
    fails(&with("nu = 0.2", "nu = 0.5"), &["material.nu 0.5"]);
    fails(&with("nu = 0.2", "nu = -1.0"), &["material.nu -1"]);
    fails(&with("E = 1e9", "E = 0.0"), &["material.E 0"]);
    // A value in range of its type but not of the model: at its line too, as TOML's
    // own errors (it named the file only).
    fails(
        &with("nu = 0.2", "nu = 0.5"),
        &["test.toml:10: material.nu 0.5"],
    );
    fails(
        &with("force = [0.0, -1.0]", "force = [0.0, 1e-300]"),
        &["test.toml:17: load[0].force"],
    );
    fails(
        &with("nu = 0.2", "nu = 0.2\nplane = \"shell\""),
        &["material.plane", "shell"],
    );
}

#[test]
fn parts_and_points_must_exist() {
    fails(
        &with("on = \"left\"", "on = \"west\""),
        &["fix[0].on", "west", "left"],
    );
    fails(
        &with("at = [10.0, 2.0]", "at = [12.0, 2.0]"),
        &["load[0].at", "outside the body"],
    );
    fails(
        &with("force = [0.0, -1.0]", "traction = [0.0, -1.0]"),
        &["load[0]"],
    );
    fails(
        &with("ux = 0.0\nuy = 0.0", ""),
        &["fix[0]", "fixes nothing"],
    );
}

#[test]
fn geometry_and_lattice_errors() {
    let bowtie = with(
        "shape = \"rectangle\"\nwidth = 10.0\nheight = 4.0",
        "shape = \"polygon\"\nouter = [[0.0, 0.0], [10.0, 4.0], [10.0, 0.0], [0.0, 4.0]]",
    );
    fails(&bowtie, &["geometry", "intersects itself"]);
    let square = |holes: &str| {
        with(
            "shape = \"rectangle\"\nwidth = 10.0\nheight = 4.0",
            &format!("shape = \"polygon\"\nouter = [[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]]\nnames = [\"bottom\", \"right\", \"top\", \"left\"]\nholes = [{holes}]"),
        )
    };
    // A hole of no area (it said the body had no triangles), a spike, a hole on the
    // outer boundary and two holes that touch are named with the point.
    fails(
        &square("[[2.0, 2.0], [4.0, 2.0], [3.0, 2.0]]"),
        &["geometry: hole 0 touches itself at [3.0, 2.0]"],
    );
    fails(
        &square("[[2.0, 1.0], [4.0, 1.0], [3.0, 1.0], [3.0, 3.0]]"),
        &["hole 0 touches itself at [3.0, 1.0]"],
    );
    fails(
        &square("[[0.0, 2.0], [4.0, 1.0], [3.0, 3.0]]"),
        &["hole 0 touches the outer boundary at [0.0, 2.0]", "notch"],
    );
    fails(
        &square("[[2.0, 1.0], [4.0, 1.0], [4.0, 3.0]], [[4.0, 2.0], [6.0, 2.0], [6.0, 3.0]]"),
        &["hole 1 touches hole 0 at [4.0, 2.0]", "pinched"],
    );
    // Close is not touching.
    fails(
        &square("[[2.0, 1.0], [4.0, 1.0]]"),
        &["geometry: holes[0]: a hole needs at least 3 points (it has 2)"],
    );
    fails(&square("[]"), &["holes[0]", "(it has 0)"]);
    // Far from the origin a body keeps its area (it lost it to round-off at 1e9).
    let far = with("width = 10.0", "width = 10.0\norigin = [1e9, 1e9]");
    let far = far.replace("at = [10.0, 2.0]", "at = [1000000010.0, 1000000002.0]");
    let scene = build(&far).unwrap_or_else(|e| panic!("{e}"));
    let near = build(GOOD).unwrap();
    assert_eq!(scene.quality.particles, near.quality.particles);
    assert_eq!(scene.quality.triangles, near.quality.triangles);
    let apart = "[[2.0, 1.0], [4.0, 1.0], [4.0, 3.0]], [[4.01, 2.0], [6.0, 2.0], [6.0, 3.0]]";
    build(&square(apart)).unwrap();
    fails(
        &with("size = 1.0", "size = 5.0"),
        &["lattice", "larger than the body"],
    );
    fails(&with("size = 1.0", "size = -1.0"), &["lattice.size"]);
    fails(
        &with("size = 1.0", "size = 1.0\nstructure = \"e\""),
        &["lattice.structure"],
    );
    fails(&with("width = 10.0", "width = -10.0"), &["geometry.width"]);
}

#[test]
fn probe_and_headline_errors() {
    let probe = "[[probe]]\nname = \"p\"\nquantity = \"uz\"\npoint = [1.0, 1.0]\n";
    fails(&format!("{GOOD}{probe}"), &["probe[0].quantity", "uz"]);
    let outside = "[[probe]]\nname = \"p\"\nquantity = \"ux\"\npoint = [20.0, 1.0]\n";
    fails(&format!("{GOOD}{outside}"), &["probe[0]", "outside"]);
    fails(
        &format!("headline = \"nope\"\n{GOOD}"),
        &["headline", "nope"],
    );
    // A reference that does not give the probe's quantity (the beam's gives uy only):
    // it read "no finite number ... its load or sizes are out of scale".
    let beam = "{ kind = \"simply_supported_beam\", length = 10.0, height = 4.0, load = 1.0 }";
    for (quantity, expect) in [("ux", "ux"), ("sxx", "sxx"), ("exx", "exx")] {
        let p = format!(
            "[[probe]]\nname = \"p\"\nquantity = \"{quantity}\"\npoint = [5.0, 2.0]\nreference = {beam}\n"
        );
        fails(
            &format!("{GOOD}{p}"),
            &[&format!(
                "probe[0].reference: a simply_supported_beam closed form gives no {expect}"
            )],
        );
    }
    let uy = format!(
        "[[probe]]\nname = \"p\"\nquantity = \"uy\"\npoint = [5.0, 2.0]\nreference = {beam}\n"
    );
    assert!(build(&format!("{GOOD}{uy}")).is_ok());
}

#[test]
fn an_unconstrained_body_is_refused() {
    let s = build(&with("ux = 0.0\nuy = 0.0", "uy = 0.0")).unwrap();
    assert!(check_rigid_motion(&s)
        .unwrap_err()
        .contains("not constrained against rigid motion"));
}

#[test]
fn gmsh_scenes_read_their_mesh_and_report_its_errors() {
    let dir = std::env::temp_dir().join(format!("hlsm-scene-gmsh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let msh = include_str!("../../meshes/plate_gmsh.msh");
    std::fs::write(dir.join("m.msh"), msh).unwrap();
    let scene = |file: &str| {
        format!(
            "[geometry]\nshape = \"gmsh\"\nfile = \"{file}\"\n[material]\nE = 1.0\nnu = 0.3\n[[fix]]\non = \"left\"\nux = 0.0\n[[fix]]\non = \"bottom\"\nuy = 0.0\n[[load]]\non = \"right\"\ntraction = [1.0, 0.0]\n"
        )
    };
    let ok = SceneSource::parse(&scene("m.msh"), "g.toml", &dir)
        .unwrap()
        .build(&Overrides::default())
        .unwrap();
    assert!(ok.parts.contains_key("left") && ok.parts.contains_key("right"));
    check_rigid_motion(&ok).unwrap();
    let cut = &msh[..msh.len() / 2];
    std::fs::write(dir.join("cut.msh"), cut).unwrap();
    let e = SceneSource::parse(&scene("cut.msh"), "g.toml", &dir)
        .unwrap()
        .build(&Overrides::default())
        .unwrap_err();
    assert!(
        e.contains("g.toml") && e.contains("cut.msh") && e.contains("truncated"),
        "{e}"
    );
    let e = SceneSource::parse(&scene("none.msh"), "g.toml", &dir)
        .unwrap()
        .build(&Overrides::default())
        .unwrap_err();
    assert!(e.contains("none.msh"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn traction_probes_need_a_supported_part() {
    let probe =
        |body: &str| format!("{GOOD}[[probe]]\nname = \"t\"\nquantity = \"traction\"\n{body}\n");
    let s = build(&probe("on = \"left\"\nwindow = 2.0")).unwrap();
    let ProbeShape::Part(p) = &s.probes[0].shape else {
        panic!("a part probe")
    };
    // The left edge x = 0, y from 0 to 4: normals point to -x, lengths add up to 4.
    assert!(p
        .normal
        .iter()
        .all(|n| (n[0] + 1.0).abs() < 1e-12 && n[1].abs() < 1e-12));
    assert!((p.length.iter().sum::<f64>() - 4.0).abs() < 1e-12);
    assert!((p.arc.last().unwrap() - 4.0).abs() < 1e-12);
    for (text, expect) in [
        (
            "",
            "a 'traction' probe samples a supported boundary part: give 'on'",
        ),
        ("on = \"right\"", "the part 'right' is not supported"),
        (
            "on = \"left\"\nwindow = 0.0",
            "probe[0].window: 0 must be > 0",
        ),
        ("on = \"left\"\npoint = [0.0, 1.0]", "give 'on' without"),
    ] {
        let e = build(&probe(text)).unwrap_err();
        assert!(e.contains(expect), "{text}: {e}");
    }
    // The right edge's bottom end is held (uy) by the bottom's support, the others not:
    // the error names a particle that has no fixed component (it named the first edge's
    // first end, held or not).
    let bottom = format!("{GOOD}[[fix]]\non = \"bottom\"\nuy = 0.0\n");
    let e = build(&format!(
        "{bottom}[[probe]]\nname = \"t\"\nquantity = \"traction\"\non = \"right\"\n"
    ))
    .unwrap_err();
    let named: usize = e
        .split("(particle ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    let scene = build(&bottom).unwrap();
    assert!(scene.fixed.iter().all(|f| f.particle != named), "{e}");
    let corner = scene.lattice.points.iter().position(|p| *p == [10.0, 0.0]);
    assert!(corner.is_some_and(|c| scene.fixed.iter().any(|f| f.particle == c)));
    let e = build(&format!(
        "{GOOD}[[probe]]\nname = \"u\"\nquantity = \"ux\"\non = \"left\"\n"
    ))
    .unwrap_err();
    assert!(
        e.contains("only a 'traction' probe samples a boundary part"),
        "{e}"
    );
}

#[test]
fn a_turned_lattice_keeps_its_support_and_load_points_as_particles() {
    for name in ["plate_hole", "brazilian_disc", "cantilever"] {
        for angle in [-90.0, 30.0] {
            let o = Overrides {
                lattice_angle: Some(angle),
                ..Default::default()
            };
            let s = open(name).unwrap().build(&o).unwrap();
            let file = SHIPPED.iter().find(|(n, _)| *n == name).unwrap().1;
            let parsed: toml::Value = toml::from_str(file).unwrap();
            let points = ["fix", "load"]
                .iter()
                .filter_map(|k| parsed.get(*k).and_then(|v| v.as_array()))
                .flatten()
                .filter_map(|e| e.get("at").and_then(|a| a.as_array()).cloned());
            for at in points {
                let p = [at[0].as_float().unwrap(), at[1].as_float().unwrap()];
                assert!(
                    s.lattice.find_point(p, 1e-9).is_some(),
                    "{name} {angle}: {p:?}"
                );
            }
            assert!(
                s.quality.min_angle_deg > 15.0,
                "{name} {angle}: {:?}",
                s.quality
            );
            check_rigid_motion(&s).unwrap();
        }
    }
    // Turning the rows leaves the particle count about the same and moves them.
    let o = |a| Overrides {
        lattice_angle: Some(a),
        ..Default::default()
    };
    let flat = open("plate_hole").unwrap().build(&o(0.0)).unwrap();
    let turned = open("plate_hole").unwrap().build(&o(-90.0)).unwrap();
    let ratio = turned.lattice.points.len() as f64 / flat.lattice.points.len() as f64;
    assert!((ratio - 1.0).abs() < 0.05 && flat.lattice.points != turned.lattice.points);
    // Turns a whole number of turns apart are one turn and one lattice.
    for (a, b) in [
        (0.0, 360.0),
        (0.0, -360.0),
        (-180.0, 180.0),
        (30.0, -330.0),
        (10.1, -349.9),
    ] {
        for name in ["plate_hole", "cantilever"] {
            let [x, y] = [a, b].map(|t| open(name).unwrap().build(&o(t)).unwrap().lattice);
            assert!(
                x.points == y.points && x.triangles == y.triangles,
                "{name}: {a} and {b}"
            );
        }
    }
    let e = open("plate_hole")
        .unwrap()
        .build(&Overrides {
            lattice_angle: Some(30.0),
            structure: Some(crate::lattice::generate::Structure::A),
            ..Default::default()
        })
        .unwrap_err();
    assert!(
        e.contains("--lattice-angle 30: turns the rows of the regular structures"),
        "{e}"
    );
}

#[test]
fn a_part_s_end_stands_for_the_straight_held_edge_beyond_it_not_one_past_a_corner() {
    // x = 0 from y = 3 down to 0, then the bottom to x = 1 (body on the left of each
    // edge); the part is y from 2 down to 0.
    let pts = [[0.0, 3.0], [0.0, 2.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]];
    let boundary = [[0, 1], [1, 2], [2, 3], [3, 4]];
    let part = [[1, 2], [2, 3]];
    let lengths = |held_above: bool| {
        let mut p = PartProbe::new(&pts, &part, None);
        p.share_ends(&pts, &part, &boundary, |q, c| {
            c == Dof::Ux && (q != 0 || held_above)
        });
        p.length
    };
    // Above, straight on and held in x: its half edge too. Past the corner the bottom
    // edge's traction along x is a shear one: nothing.
    assert_eq!(lengths(true), vec![1.0, 1.0, 0.5]);
    assert_eq!(lengths(false), vec![0.5, 1.0, 0.5]);
}

#[test]
fn a_closed_part_wraps_its_arc_distance_and_a_microscopic_angle_is_none() {
    // A unit square hole, clockwise (the body outside, on the left of each edge).
    let pts = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
    let edges = [[0, 1], [1, 2], [2, 3], [3, 0]];
    let p = PartProbe::new(&pts, &edges, Some(1.0));
    assert_eq!(p.closed, Some(4.0));
    assert_eq!(p.particles.len(), 4);
    let (first, last) = (0, 3);
    assert!(
        (p.distance(first, last) - 1.0).abs() < 1e-12,
        "around the start"
    );
    // Outward normals of a hole point into it: at (0, 0) towards (+x, +y).
    let k = p.particles.iter().position(|&q| q == 0).unwrap();
    assert!(
        p.normal[k][0] > 0.0 && p.normal[k][1] > 0.0,
        "{:?}",
        p.normal[k]
    );
    let build_at = |a: f64| {
        let o = Overrides {
            lattice_angle: Some(a),
            ..Default::default()
        };
        open("brazilian_disc")
            .unwrap()
            .build(&o)
            .unwrap()
            .lattice
            .points
    };
    assert_eq!(build_at(1e-100), build_at(0.0));
}

#[test]
fn the_calibration_comes_from_the_lattice_table_or_the_command_line() {
    assert_eq!(build(GOOD).unwrap().calibration, Calibration::Lattice);
    let fitted = with("size = 1.0", "size = 1.0\ncalibration = \"triangle\"");
    assert_eq!(build(&fitted).unwrap().calibration, Calibration::Triangle);
    fails(
        &with("size = 1.0", "size = 1.0\ncalibration = \"element\""),
        &["element", "lattice", "triangle"],
    );
    let o = Overrides {
        calibration: Some(Calibration::Lattice),
        ..Default::default()
    };
    let s = SceneSource::parse(&fitted, "t.toml", Path::new("."))
        .unwrap()
        .build(&o)
        .unwrap();
    assert_eq!(s.calibration, Calibration::Lattice, "the command line wins");
}

#[test]
fn the_readme_scene_file_example_builds_the_shipped_plate_hole() {
    let readme = include_str!("../../README.md");
    let start = readme
        .find("A complete example, `meshes/plate_hole.toml`")
        .expect("the README's example");
    let body = &readme[start..];
    let from = body.find("```toml\n").expect("its toml block") + "```toml\n".len();
    let example = &body[from..from + body[from..].find("```").expect("its end")];
    let shipped = open("plate_hole").unwrap().build(&Overrides::default());
    let documented = build(example);
    assert_eq!(
        format!("{:?}", documented.unwrap()),
        format!("{:?}", shipped.unwrap()),
        "the README's example is not the shipped plate_hole"
    );
}
