//! The shipped scenes solve with every method on 1 and 2 ranks; fine fem meets the
//! closed forms; an imported Gmsh mesh solves; the mesh command draws.
mod common;
use common::*;

/// Solves `scene` with every method on 1 and 2 ranks: converged, a good lattice, every
/// probe's CSV written, the same displacements on both.
fn solves_with_every_method_on_1_and_2_ranks(scene: &str) {
    let mut first: Option<Vec<f64>> = None;
    for ranks in [1, 2] {
        let dir = scratch(&format!("scene-{scene}-{ranks}"));
        hlsm_ok(
            ranks,
            &[scene, "--out", dir.to_str().unwrap(), "-ksp_rtol", "1e-12"],
        );
        let runs = summary(&dir.join(format!("{scene}_summary.json"))).runs;
        assert_eq!(runs.len(), 3, "{scene}");
        let mut all = Vec::new();
        for run in &runs {
            let m = &run.method;
            assert!(run.ksp.reason.starts_with("CONVERGED"), "{scene} {m}");
            assert!(run.mesh.min_angle_deg > 15.0);
            for p in &run.probes {
                let csv = dir.join(format!("{scene}_{m}_{}.csv", p.name));
                let text = std::fs::read_to_string(&csv).unwrap();
                assert!(text.lines().count() > 1, "{}", csv.display());
            }
            all.extend(dataset(
                &dir.join(format!("{scene}_{m}.h5")),
                "fields/displacement",
            ));
        }
        match &first {
            None => first = Some(all),
            Some(a) => assert!(rel_diff(a, &all) < 1e-8, "{scene}: {:e}", rel_diff(a, &all)),
        }
    }
}

#[test]
fn beam_solves_with_every_method_on_1_and_2_ranks() {
    solves_with_every_method_on_1_and_2_ranks("beam");
}

#[test]
fn plate_hole_solves_with_every_method_on_1_and_2_ranks() {
    solves_with_every_method_on_1_and_2_ranks("plate_hole");
}

#[test]
fn brazilian_disc_solves_with_every_method_on_1_and_2_ranks() {
    solves_with_every_method_on_1_and_2_ranks("brazilian_disc");
}

#[test]
fn crack_plate_solves_with_every_method_on_1_and_2_ranks() {
    solves_with_every_method_on_1_and_2_ranks("crack_plate");
}

#[test]
fn fracture_3pb_runs_its_fracture_test_with_every_method() {
    // The shipped scene as it is: 100 load steps to 0.5 mm, 2 ranks.
    runs_its_fracture_test_with_every_method("fracture_3pb", 0.5);
}

#[test]
fn fracture_3pb_platens_runs_its_fracture_test_with_every_method() {
    runs_its_fracture_test_with_every_method("fracture_3pb_platens", 1.0);
}

fn runs_its_fracture_test_with_every_method(scene: &str, deflection: f64) {
    let dir = scratch(&format!("scene-{scene}"));
    hlsm_ok(2, &[scene, "--out", dir.to_str().unwrap()]);
    let text = std::fs::read_to_string(dir.join(format!("{scene}_summary.json"))).unwrap();
    let s: hlsm_par::fracture::summary::FractureSummary = serde_json::from_str(&text).unwrap();
    assert_eq!(s.runs.len(), 3);
    for r in &s.runs {
        let m = &r.method;
        assert_eq!(r.strategy, "all");
        assert!(r.broken_pieces > 0 && r.peak_load > 0.0, "{m}");
        assert_eq!(r.curve.deflection.len(), r.curve.load.len());
        assert_eq!(r.broken.x.len(), r.broken_pieces);
        assert!(r.deflection_at_peak > 0.0 && r.deflection_at_peak <= deflection + 1e-12);
        for f in [
            "fracture.h5",
            "fracture.xmf",
            "crack.png",
            "load.png",
            "load.csv",
        ] {
            assert!(dir.join(format!("{scene}_{m}_{f}")).is_file(), "{m} {f}");
        }
        let h5 = hdf5::File::open(dir.join(format!("{scene}_{m}_fracture.h5"))).unwrap();
        let frames = h5.group("frames").unwrap().member_names().unwrap();
        assert!(!frames.is_empty());
        let last = h5
            .dataset(&format!("frames/{}/intact", frames.last().unwrap()))
            .unwrap();
        let intact: Vec<u8> = last.read_raw().unwrap();
        let broken_pieces = intact.iter().filter(|&&i| i == 0).count();
        assert!(
            broken_pieces >= r.broken_pieces,
            "{m}: every broken unit loses its pieces"
        );
    }
}

#[test]
fn cantilever_solves_with_every_method_on_1_and_2_ranks() {
    solves_with_every_method_on_1_and_2_ranks("cantilever");
}

#[test]
fn tension_square_solves_with_every_method_on_1_and_2_ranks() {
    solves_with_every_method_on_1_and_2_ranks("tension_square");
}

#[test]
fn every_shipped_scene_has_its_test() {
    let here = include_str!("scenes.rs");
    for (name, _) in hlsm_par::scenes::SHIPPED {
        let elastic = format!("fn {name}_solves_with_every_method_on_1_and_2_ranks");
        let fracture = format!("fn {name}_runs_its_fracture_test_with_every_method");
        assert!(
            here.contains(&elastic) || here.contains(&fracture),
            "{name}"
        );
    }
}

fn headline(dir: &std::path::Path, scene: &str) -> (f64, f64) {
    let runs = summary(&dir.join(format!("{scene}_summary.json"))).runs;
    let h = runs[0].headline.as_ref().expect("a headline");
    (h.value, h.reference)
}

#[test]
fn fine_fem_meets_the_brazilian_disc_and_cantilever_closed_forms() {
    let dir = scratch("fine-disc");
    hlsm_ok(
        2,
        &[
            "brazilian_disc",
            "--method",
            "fem",
            "--lattice-size",
            "0.5",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let (v, r) = headline(&dir, "brazilian_disc");
    assert!((v - r).abs() < 0.02 * r.abs(), "disc centre sxx {v} vs {r}");
    let runs = summary(&dir.join("brazilian_disc_summary.json")).runs;
    assert!(runs[0].particles <= 100_000);

    let dir = scratch("fine-cantilever");
    hlsm_ok(
        2,
        &[
            "cantilever",
            "--method",
            "fem",
            "--lattice-size",
            "0.25",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let (v, r) = headline(&dir, "cantilever");
    assert!((v - r).abs() < 0.01 * r.abs(), "tip deflection {v} vs {r}");
    let runs = summary(&dir.join("cantilever_summary.json")).runs;
    let body = runs[0]
        .body_l2_error
        .expect("the cantilever has an exact field");
    assert!(body > 0.0 && body < 0.01, "body L2 error {body}");
}

#[test]
fn a_gmsh_mesh_imports_and_fem_reproduces_uniform_tension_exactly() {
    let dir = scratch("gmsh");
    hlsm_ok(
        2,
        &[
            "meshes/plate_gmsh.toml",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_rtol",
            "1e-13",
        ],
    );
    let runs = summary(&dir.join("plate_gmsh_summary.json")).runs;
    assert_eq!(runs[0].particles, 45);
    let fem_error = runs[0].probes[0].rel_l2_error.unwrap();
    assert!(fem_error < 1e-9, "fem {fem_error}");
    // The lattice models do not pass the patch test on this irregular mesh.
    let lsm_error = runs[1].probes[0].rel_l2_error.unwrap();
    assert!(lsm_error > 1e-4, "lsm {lsm_error}");
}

#[test]
fn the_mesh_command_prints_quality_and_draws() {
    let dir = scratch("mesh-png");
    let png = dir.join("plate.png");
    let json = dir.join("mesh.json");
    let out = hlsm_ok(
        1,
        &[
            "mesh",
            "plate_hole",
            "--structure",
            "a",
            "--png",
            png.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let text = text(&out.stdout);
    assert!(
        text.contains("minimum angle") && text.contains("worst aspect ratio"),
        "{text}"
    );
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"));
    let j = common::json(&json);
    assert!(j["mesh"]["min_angle_deg"].as_f64().unwrap() >= 25.0);
    assert!(j["parts"]["hole"].as_u64().unwrap() > 0);
}

#[test]
fn lattice_stresses_are_off_on_a_boundary_that_cuts_the_rows() {
    let dir = scratch("tension-square");
    hlsm_ok(
        2,
        &["meshes/tension_square.toml", "--out", dir.to_str().unwrap()],
    );
    let runs = summary(&dir.join("tension_square_summary.json")).runs;
    let error = |run: usize, probe: usize| runs[run].probes[probe].rel_l2_error.unwrap();
    // fem is exact; lsm is right inside (x = 50) but not on x = 0 (measured: 23-43 % high).
    assert!(error(0, 0) < 1e-8 && error(0, 1) < 1e-8);
    assert!(error(1, 1) < 0.01, "lsm inside {}", error(1, 1));
    assert!(error(1, 0) > 0.1, "lsm on x = 0 {}", error(1, 0));
}

/// `(y, value)` of a probe's CSV.
fn probe_csv(file: &std::path::Path) -> Vec<(f64, f64)> {
    std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap()).collect();
            (v[1], v[2])
        })
        .collect()
}

/// A 10 x 5 plate pulled by 1 MPa on x = 10, rollers on y = 0 and on x = 0, which is
/// one part or two (`lA` above y = 2.5, `lB` below), a traction probe on each.
fn split_left_scene(split: bool) -> String {
    let (names, fix, probes) = if split {
        (
            r#""bottom", "right", "top", "lA", "lB""#,
            "[[fix]]\non = \"lA\"\nux = 0.0\n[[fix]]\non = \"lB\"\nux = 0.0\n",
            ["lA", "lB"].as_slice(),
        )
    } else {
        (
            r#""bottom", "right", "top", "left", "left""#,
            "[[fix]]\non = \"left\"\nux = 0.0\n",
            ["left"].as_slice(),
        )
    };
    let mut text = format!(
        "[geometry]\nshape = \"polygon\"\nouter = [[0, 0], [10, 0], [10, 5], [0, 5], [0, 2.5]]\nnames = [{names}]\n[lattice]\nsize = 0.5\n[material]\nE = 1e9\nnu = 0.25\n{fix}[[fix]]\non = \"bottom\"\nuy = 0.0\n[[load]]\non = \"right\"\ntraction = [1e6, 0.0]\n"
    );
    for part in probes {
        text += &format!(
            "[[probe]]\nname = \"t_{part}\"\nquantity = \"traction\"\non = \"{part}\"\nreference = {{ kind = \"uniaxial_tension\", p = 1e6 }}\n"
        );
    }
    text
}

#[test]
fn a_boundary_cut_into_two_supported_parts_shares_their_particle_s_reaction() {
    // The particle the two parts share stood for one part's half edge only, and read
    // twice the traction on both (fem: 40.8 % off on either part, exact on the one).
    let dir = scratch("traction-split");
    let mut values = Vec::new();
    for split in [true, false] {
        let file = dir.join(format!("split_{split}.toml"));
        std::fs::write(&file, split_left_scene(split)).unwrap();
        let out = dir.join(format!("out_{split}"));
        let f = file.to_str().unwrap();
        hlsm_ok(1, &[f, "--out", out.to_str().unwrap()]);
        let stem = format!("split_{split}");
        let runs = summary(&out.join(format!("{stem}_summary.json"))).runs;
        for run in &runs {
            let m = &run.method;
            let parts: &[&str] = if split { &["lA", "lB"] } else { &["left"] };
            let mut at_junction = Vec::new();
            for part in parts {
                let pts = probe_csv(&out.join(format!("{stem}_{m}_t_{part}.csv")));
                if m == "fem" {
                    assert!(
                        pts.iter().all(|p| (p.1 / 1e6 - 1.0).abs() < 1e-8),
                        "{stem} {part}: {pts:?}"
                    );
                }
                at_junction.extend(pts.iter().filter(|p| p.0 == 2.5).map(|p| p.1));
            }
            values.push((m.clone(), at_junction));
        }
    }
    // lsm's reaction at the junction is the same whether one part or two read it.
    let lsm: Vec<&Vec<f64>> = values
        .iter()
        .filter(|v| v.0 == "lsm")
        .map(|v| &v.1)
        .collect();
    assert_eq!((lsm[0].len(), lsm[1].len()), (2, 1));
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(
        same(lsm[0][0], lsm[1][0]) && same(lsm[0][1], lsm[1][0]),
        "{lsm:?}"
    );
}

#[test]
fn a_traction_probe_integrates_to_the_reaction_and_is_sigma_n_in_uniform_tension() {
    // tension_square: 1 MPa on x = 100 over a height of 100, rollers on x = 0 and y = 0.
    let dir = scratch("traction");
    hlsm_ok(
        1,
        &[
            "meshes/tension_square.toml",
            "--lattice-size",
            "5",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let runs = summary(&dir.join("tension_square_summary.json")).runs;
    for run in &runs {
        let m = &run.method;
        let mut pts = probe_csv(&dir.join(format!("tension_square_{m}_traction_x0.csv")));
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Each particle stands for half its neighbours' distances along x = 0.
        let n = pts.len();
        let total: f64 = (0..n)
            .map(|i| {
                let lo = if i > 0 { pts[i - 1].0 } else { pts[i].0 };
                let hi = if i + 1 < n { pts[i + 1].0 } else { pts[i].0 };
                pts[i].1 * (hi - lo) / 2.0
            })
            .sum();
        assert!(
            (total / 1e8 - 1.0).abs() < 1e-8,
            "{m}: the tractions integrate to {total:e}, the reaction is 1e8"
        );
        let window = run
            .probes
            .iter()
            .find(|p| p.name == "traction_x0_window")
            .unwrap();
        let sxx = run.probes.iter().find(|p| p.name == "sxx_x0").unwrap();
        if m == "fem" {
            assert!(pts.iter().all(|p| (p.1 / 1e6 - 1.0).abs() < 1e-8), "{m}");
        } else {
            // Where the recovered stress on x = 0 is off by 30 % or more, the windowed
            // traction from forces is within 10 %.
            assert!(sxx.rel_l2_error.unwrap() > 0.25, "{m}");
            assert!(
                window.rel_l2_error.unwrap() < 0.1,
                "{m}: {:?}",
                window.rel_l2_error
            );
        }
    }
}

#[test]
fn lsm_with_springs_fitted_per_triangle_solves_as_fem() {
    let dir = scratch("calibration-triangle");
    let out = hlsm_ok(
        2,
        &[
            "crack_plate",
            "--calibration",
            "triangle",
            "--allow-spurious-modes",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_rtol",
            "1e-12",
        ],
    );
    let runs = summary(&dir.join("crack_plate_summary.json")).runs;
    let u = |m: &str| {
        dataset(
            &dir.join(format!("crack_plate_{m}.h5")),
            "fields/displacement",
        )
    };
    // All but a few corner triangles fit exactly; those few are least squares.
    let fit = runs[1].fit.expect("lsm reports its fit");
    assert!(
        fit.least_squares > 0 && fit.exact > 100 * fit.least_squares,
        "{fit:?}"
    );
    let d = rel_diff(&u("fem"), &u("lsm"));
    // The paper's calibration, for scale.
    let paper = scratch("calibration-lattice");
    hlsm_ok(
        2,
        &[
            "crack_plate",
            "--method",
            "lsm",
            "--out",
            paper.to_str().unwrap(),
            "-ksp_rtol",
            "1e-12",
        ],
    );
    let d_paper = rel_diff(
        &u("fem"),
        &dataset(&paper.join("crack_plate_lsm.h5"), "fields/displacement"),
    );
    println!("lsm against fem: lattice {d_paper:e}, triangle {d:e} (the least-squares triangles); {fit:?}");
    assert!(d < 1e-4 && d_paper > 100.0 * d, "{d:e} {d_paper:e}");
    assert_eq!(runs[1].calibration, "triangle");
    assert!(runs[0].fit.is_none(), "fem fits nothing");
    // hlsm with fitted springs is indefinite: run only when asked for, with MUMPS.
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("MUMPS") && stdout.contains("negative-energy modes"),
        "{stdout}"
    );
    let refused = hlsm(
        2,
        &[
            "crack_plate",
            "--calibration",
            "triangle",
            "--out",
            scratch_out("cal-refused").to_str().unwrap(),
        ],
    );
    assert_eq!(refused.status.code(), Some(2));
    assert!(text(&refused.stderr).contains("--calibration lattice"));
    assert_eq!(runs[2].recovery, "centroid");
}

#[test]
fn fitted_springs_on_a_lattice_whose_triangles_all_fit_reproduce_a_uniform_stress() {
    // Rows ending in 30-120-30 cells (no half cells): every triangle fits, so lsm with
    // fitted springs is fem and reproduces the square's uniform tension on every line.
    let dir = scratch("row-ends-obtuse");
    hlsm_ok(
        2,
        &[
            "tension_square",
            "--method",
            "lsm",
            "--calibration",
            "triangle",
            "--row-ends",
            "obtuse",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_rtol",
            "1e-12",
        ],
    );
    let run = &summary(&dir.join("tension_square_summary.json")).runs[0];
    let fit = run.fit.unwrap();
    assert_eq!(fit.least_squares, 0, "{fit:?}");
    for p in &run.probes {
        let e = p.rel_l2_error.unwrap();
        assert!(e < 1e-8, "{}: {e:e}", p.name);
    }
    // The same lattice with the paper's springs does not.
    let paper = scratch("row-ends-obtuse-lattice");
    hlsm_ok(
        2,
        &[
            "tension_square",
            "--method",
            "lsm",
            "--row-ends",
            "obtuse",
            "--out",
            paper.to_str().unwrap(),
        ],
    );
    let run = &summary(&paper.join("tension_square_summary.json")).runs[0];
    let sxx = run.probes.iter().find(|p| p.name == "sxx_x0").unwrap();
    assert!(sxx.rel_l2_error.unwrap() > 0.1);
}

#[test]
fn solver_presets_expand_to_petsc_options_the_command_line_overrides() {
    for (preset, ksp, pc, package) in [
        ("gamg", "cg", "gamg", None),
        ("hypre", "cg", "hypre", Some("boomeramg")),
        ("ml", "cg", "ml", None),
        ("mumps", "preonly", "lu", Some("mumps")),
        ("jacobi", "cg", "jacobi", None),
    ] {
        let dir = scratch(&format!("preset-{preset}"));
        let out = hlsm_ok(
            2,
            &["beam", "--solver", preset, "--out", dir.to_str().unwrap()],
        );
        assert!(
            !text(&out.stderr).contains("was not used"),
            "{preset}: {}",
            text(&out.stderr)
        );
        let runs = summary(&dir.join("beam_summary.json")).runs;
        assert_eq!(runs.len(), 3);
        for r in &runs {
            assert_eq!(
                (r.ksp.ksp_type.as_str(), r.ksp.pc.as_str()),
                (ksp, pc),
                "{preset} {}",
                r.method
            );
            assert!(
                r.ksp.reason.starts_with("CONVERGED"),
                "{preset} {}",
                r.method
            );
            // What carried the preconditioner out: MUMPS, not PETSc's own LU.
            assert_eq!(r.ksp.package.as_deref(), package, "{preset} {}", r.method);
        }
    }
    let dir = scratch("preset-override");
    hlsm_ok(
        2,
        &[
            "beam",
            "--method",
            "fem",
            "--solver",
            "jacobi",
            "-ksp_type",
            "gmres",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let r = &summary(&dir.join("beam_summary.json")).runs[0];
    assert_eq!(
        (r.ksp.ksp_type.as_str(), r.ksp.pc.as_str()),
        ("gmres", "jacobi")
    );
    // A scene's [defaults] solver, which --solver overrides.
    let dir = scratch("preset-scene");
    let beam = std::fs::read_to_string("meshes/beam.toml").unwrap();
    let scene = dir.join("beam_jacobi.toml");
    std::fs::write(&scene, format!("{beam}\n[defaults]\nsolver = \"jacobi\"\n")).unwrap();
    for (extra, pc) in [(&[][..], "jacobi"), (&["--solver", "gamg"][..], "gamg")] {
        let out = dir.join(pc);
        let args = [
            scene.to_str().unwrap(),
            "--method",
            "fem",
            "--out",
            out.to_str().unwrap(),
        ];
        hlsm_ok(1, &[&args[..], extra].concat());
        let r = &summary(&out.join("beam_summary.json")).runs[0];
        assert_eq!(r.ksp.pc, pc, "{extra:?}");
    }
    // A bad value an option of the scene's preset meets names the scene's key.
    let out = hlsm(
        1,
        &[
            scene.to_str().unwrap(),
            "--method",
            "fem",
            "--out",
            dir.join("bad").to_str().unwrap(),
            "-pc_type",
            "foo",
        ],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "-ksp_max_it given in {}: defaults.solver",
            scene.display()
        )),
        "{err}"
    );
    // PETSc's own LU on one rank says so.
    let dir = scratch("preset-petsc-lu");
    let d = dir.to_str().unwrap();
    let args = [
        "beam",
        "--method",
        "fem",
        "-ksp_type",
        "preonly",
        "-pc_type",
        "lu",
        "--out",
        d,
    ];
    hlsm_ok(1, &args);
    let r = &summary(&dir.join("beam_summary.json")).runs[0];
    assert_eq!(
        (r.ksp.pc.as_str(), r.ksp.package.as_deref()),
        ("lu", Some("petsc"))
    );
}

#[test]
fn monitors_and_viewers_report_the_runs_solves_only() {
    // The start-up check solves a probe system with the same options; it must not print.
    let dir = scratch("monitors");
    let viewed = hlsm_ok(
        2,
        &[
            "beam",
            "-mat_view",
            "::ascii_info",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let stdout = text(&viewed.stdout);
    // The run's matrices are shown (fem: 2 DOFs per particle), not the probe's 2 x 2
    // identity (1 x 1 on each rank); the ranks' lines interleave, so no order is asked.
    assert!(stdout.contains("rows=1270, cols=1270"), "{stdout}");
    for probe in ["rows=2, cols=2,", "rows=1, cols=1,"] {
        assert!(!stdout.contains(probe), "{probe} shown: {stdout}");
    }
    // Monitors print on rank 0 only; counted in a run of their own, as rank 1's matrix
    // views can split a line of rank 0's (CI once counted 56 of 57).
    let monitored = hlsm_ok(
        2,
        &[
            "beam",
            "-ksp_converged_reason",
            "-ksp_monitor",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let stdout = text(&monitored.stdout);
    let runs = summary(&dir.join("beam_summary.json")).runs;
    assert_eq!(runs.len(), 3);
    assert_eq!(
        stdout.matches("Linear solve converged").count(),
        3,
        "{stdout}"
    );
    let zeroth = stdout.matches("  0 KSP Residual norm").count();
    assert_eq!(zeroth, 3, "{stdout}");
    let lines = stdout.matches("KSP Residual norm").count();
    let iterations: usize = runs.iter().map(|r| r.ksp.iterations + 1).sum();
    assert_eq!(lines, iterations, "{stdout}");
    // A block count the probe's few rows do not have is the real system's to check.
    for ranks in [1, 2] {
        let dir = scratch(&format!("blocks-{ranks}"));
        let args = [
            "beam",
            "--method",
            "fem",
            "-pc_type",
            "bjacobi",
            "-pc_bjacobi_blocks",
            "4",
            "--out",
            dir.to_str().unwrap(),
        ];
        hlsm_ok(ranks, &args);
        let r = &summary(&dir.join("beam_summary.json")).runs[0];
        assert_eq!(r.ksp.pc, "bjacobi");
    }
}

/// The default beam with its load times `factor` (a scene file beside `dir`), solved on 2
/// ranks: each method's headline value.
fn scaled_beam(dir: &std::path::Path, factor: f64) -> Vec<f64> {
    let load = format!("force = [0.0, {:e}]", -2000.0 * factor);
    beam_with(dir, 2, &[("force = [0.0, -2000.0]", &load)])
}

/// The default beam with each `(old, new)` line of its file replaced, solved on `ranks`:
/// each method's headline value.
fn beam_with(dir: &std::path::Path, ranks: usize, edits: &[(&str, &str)]) -> Vec<f64> {
    let mut text = std::fs::read_to_string("meshes/beam.toml").unwrap();
    let mut name = format!("beam_{ranks}");
    for (old, new) in edits {
        assert!(text.contains(old), "{old}");
        text = text.replace(old, new);
        name.extend(
            new.chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '-'),
        );
    }
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(format!("out_{name}"));
    hlsm_ok(
        ranks,
        &[scene.to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    summary(&out.join("beam_summary.json"))
        .runs
        .iter()
        .map(|r| r.headline.as_ref().unwrap().value)
        .collect()
}

#[test]
fn a_problem_in_small_units_solves_as_the_same_problem_scaled() {
    // A load of 1e-45: PETSc's absolute tolerance (1e-50) stopped the solve before its
    // first iteration ("not a solution").
    let dir = scratch("small-units");
    let unit = scaled_beam(&dir, 1.0);
    let small = scaled_beam(&dir, 1e-45 / 2000.0);
    for (u, s) in unit.iter().zip(&small) {
        let scaled = s / (1e-45 / 2000.0);
        assert!((scaled - u).abs() <= 1e-6 * u.abs(), "{scaled} against {u}");
    }
}

#[test]
fn a_system_far_from_unit_scale_solves_on_any_number_of_ranks() {
    // E = 1e35: one rank's GAMG overflowed (DIVERGED_NANORINF), two ranks solved; the
    // system is solved times a power of two. E = 1e90 under a load of 2e-87: scaled to
    // a unit stiffness, its right-hand side (about 1e-177) underflowed CG's dot
    // products, and is scaled in turn. The displacement scales as load / E.
    let dir = scratch("far-units");
    let cases = [(1e35, 1.0), (1e90, 1e-90)];
    for ranks in [1, 2] {
        let unit = beam_with(&dir, ranks, &[]);
        for (young, factor) in cases {
            let e = format!("E = {young:e}");
            let load = format!("force = [0.0, {:e}]", -2000.0 * factor);
            let edits = [("E = 1e9", e.as_str()), ("force = [0.0, -2000.0]", &load)];
            let values = beam_with(&dir, ranks, &edits);
            for (u, v) in unit.iter().zip(&values) {
                let scaled = v * young / 1e9 / factor;
                assert!(
                    (scaled - u).abs() <= 1e-6 * u.abs(),
                    "{ranks} ranks, {e}, {load}: {scaled} against {u}"
                );
            }
        }
    }
}

#[test]
fn an_absolute_tolerance_means_the_same_for_a_system_solved_scaled() {
    // The beam with E and the load times 1e81 and 1e-90: its displacement times 1e-171,
    // its unpreconditioned residual 1e-90 and its preconditioned one 1e-171 times the
    // unit beam's. The same tolerance in those units stops after as many iterations.
    let dir = scratch("atol-units");
    let text = std::fs::read_to_string("meshes/beam.toml").unwrap();
    let far = text
        .replace("E = 1e9", "E = 1e90")
        .replace("force = [0.0, -2000.0]", "force = [0.0, -2e-87]");
    let far_scene = dir.join("far.toml");
    std::fs::write(&far_scene, far).unwrap();
    for (norm, unit, scaled) in [
        ("unpreconditioned", 1e-2, 1e-92),
        ("preconditioned", 1e-9, 1e-180),
    ] {
        let iterations = |scene: &str, atol: f64| {
            let out = dir.join(format!("out_{norm}_{atol:e}"));
            let atol = format!("{atol:e}");
            hlsm_ok(
                2,
                &[
                    scene,
                    "--method",
                    "fem",
                    "-ksp_norm_type",
                    norm,
                    "-ksp_atol",
                    &atol,
                    "--out",
                    out.to_str().unwrap(),
                ],
            );
            summary(&out.join("beam_summary.json")).runs[0]
                .ksp
                .iterations
        };
        let (u, f) = (
            iterations("beam", unit),
            iterations(far_scene.to_str().unwrap(), scaled),
        );
        // Stopped by the absolute tolerance, well before the relative one (16).
        assert!(u < 14, "{norm}: {u}");
        assert_eq!(f, u, "{norm}");
    }
}

#[test]
fn lengths_are_shown_with_significant_digits_in_any_unit() {
    // A micrometre body: fixed decimals showed its bonds as 0.0000.
    let dir = scratch("micrometre");
    let scene = dir.join("tiny.toml");
    std::fs::write(
        &scene,
        "name = \"tiny\"\n[geometry]\nshape = \"rectangle\"\nwidth = 1e-6\nheight = 5e-7\n\
         [lattice]\nstructure = \"c\"\nsize = 1e-7\n[material]\nE = 1e9\nnu = 0.2\n\
         plane = \"stress\"\n[[fix]]\non = \"left\"\nux = 0.0\n[[fix]]\non = \"bottom\"\n\
         uy = 0.0\n[[load]]\non = \"right\"\ntraction = [1e6, 0.0]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = hlsm_ok(
        1,
        &[
            scene.to_str().unwrap(),
            "--method",
            "fem",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let said = text(&run.stdout);
    let mean = summary(&out.join("tiny_summary.json")).runs[0].mean_bond_length;
    assert!(mean > 5e-8 && mean < 2e-7, "{mean}");
    let shown = format!("mean bond {}", hlsm_par::show::sig(mean, 4));
    assert!(
        shown.contains("e-8") && said.contains(&shown),
        "{shown}: {said}"
    );
}

/// A closed form is placed where the body is: a rectangle at (1, 1) in uniform tension,
/// held by rollers on x = 1 and y = 1, is fem's exact field with the form's `origin` at
/// (1, 1); without it the form is the tension of a body held at x = 0 and y = 0, and
/// the same solution is far from it (20 % at the probe, 31 % over the body).
#[test]
fn a_closed_form_with_an_origin_is_placed_where_the_body_is() {
    let dir = scratch("origin");
    let errors = |origin: &str| {
        let scene = dir.join(format!("rect{}.toml", origin.len()));
        let reference = format!("{{ kind = \"uniaxial_tension\", p = 1.0{origin} }}");
        std::fs::write(
            &scene,
            format!(
                "name = \"rect\"\nheadline = \"ux_c\"\nreference = {reference}\n\
                 [geometry]\nshape = \"rectangle\"\nwidth = 4.0\nheight = 2.0\norigin = [1.0, 1.0]\n\
                 [lattice]\nsize = 0.5\n[material]\nE = 100.0\nnu = 0.2\nplane = \"stress\"\n\
                 [[fix]]\non = \"left\"\nux = 0.0\n[[fix]]\non = \"bottom\"\nuy = 0.0\n\
                 [[load]]\non = \"right\"\ntraction = [1.0, 0.0]\n\
                 [[probe]]\nname = \"ux_c\"\nquantity = \"ux\"\npoint = [5.0, 3.0]\n\
                 reference = {reference}\n"
            ),
        )
        .unwrap();
        let out = dir.join(format!("out{}", origin.len()));
        hlsm_ok(
            1,
            &[
                scene.to_str().unwrap(),
                "--method",
                "fem",
                "--out",
                out.to_str().unwrap(),
                "-ksp_rtol",
                "1e-13",
            ],
        );
        let run = summary(&out.join("rect_summary.json")).runs.remove(0);
        let headline = run.headline.expect("a headline");
        (
            headline.reference,
            headline.rel_error,
            run.body_l2_error.unwrap(),
        )
    };
    let (reference, at_probe, body) = errors(", origin = [1.0, 1.0]");
    // ux(5, 3) = p (5 - 1) / E.
    assert!((reference - 0.04).abs() < 1e-15, "{reference}");
    assert!(at_probe.abs() < 1e-9 && body < 1e-9, "{at_probe} {body}");
    let (reference, at_probe, body) = errors("");
    assert!((reference - 0.05).abs() < 1e-15, "{reference}");
    assert!(at_probe.abs() > 0.1 && body > 0.1, "{at_probe} {body}");
}
