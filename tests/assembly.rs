//! Distributed assembly and solve: exact preallocation, a nonsingular hlsm system, and
//! the run summary's contents.
mod common;
use common::*;

#[test]
fn assembly_makes_no_mallocs_and_the_summary_is_complete() {
    let dir = scratch("mallocs");
    let d = dir.to_str().unwrap();
    let json_path = dir.join("s.json");
    hlsm_ok(2, &["--out", d, "--json", json_path.to_str().unwrap()]);
    let runs = summary(&json_path).runs;
    assert_eq!(runs.len(), 3);
    // Counts are whole numbers in the JSON (they were written as 66032.0).
    let untyped = json(&json_path);
    for key in ["nnz", "assembly_mallocs", "dofs"] {
        assert!(
            untyped["runs"][0][key].is_u64(),
            "{key}: {}",
            untyped["runs"][0][key]
        );
    }
    for run in &runs {
        assert_eq!(run.assembly_mallocs, 0, "{}", run.method);
        assert_eq!(
            (run.scene.as_str(), run.plane.as_str(), run.ranks),
            ("beam", "stress", 2)
        );
        assert!(run.e > 0.0 && run.alpha2d > 0.0 && run.kn > 0.0 && run.ks > 0.0);
        assert_eq!(
            (run.ksp.ksp_type.as_str(), run.ksp.pc.as_str()),
            ("cg", "gamg")
        );
        assert!(run.ksp.reason.starts_with("CONVERGED"));
        assert!(run.ksp.iterations > 0);
        let t = &run.timings_s;
        for v in [t.mesh, t.partition, t.assemble, t.solve, t.output, t.total] {
            assert!(v >= 0.0);
        }
        let h = run.headline.as_ref().expect("the beam has a headline");
        assert_eq!(h.name, "uy(30,0)");
        assert!((h.reference + 5.0e-4).abs() < 1e-18);
        let (v, r) = (h.value, h.reference);
        assert!((h.rel_error - (v - r) / r.abs()).abs() < 1e-12);
        // Downward, and within 20 % of Euler-Bernoulli on this coarse lattice.
        assert!(v < 0.0 && (v - r).abs() < 0.2 * r.abs(), "{v}");
        let dofs_per_particle = if run.method == "hlsm" { 4 } else { 2 };
        assert_eq!(run.dofs, dofs_per_particle * run.particles);
        assert_eq!(run.bond_pieces, 3 * run.triangles);
    }
    assert_eq!(runs[2].layout.as_deref(), Some("d"));
    assert_eq!(runs[2].subsprings, Some(2));
}

#[test]
fn mumps_factorises_the_pinned_hlsm_system_and_agrees_with_cg() {
    let lu = scratch("mumps");
    let cg = scratch("cg");
    let out = hlsm_ok(
        2,
        &[
            "--method",
            "hlsm",
            "--out",
            lu.to_str().unwrap(),
            "-ksp_type",
            "preonly",
            "-pc_type",
            "lu",
            "-pc_factor_mat_solver_type",
            "mumps",
            "-mat_mumps_icntl_24",
            "1",
        ],
    );
    assert!(
        !text(&out.stderr).contains("was not used"),
        "{}",
        text(&out.stderr)
    );
    hlsm_ok(
        2,
        &[
            "--method",
            "hlsm",
            "--out",
            cg.to_str().unwrap(),
            "-ksp_rtol",
            "1e-12",
        ],
    );
    let a = dataset(&lu.join("beam_hlsm.h5"), "fields/displacement");
    let b = dataset(&cg.join("beam_hlsm.h5"), "fields/displacement");
    assert!(rel_diff(&a, &b) < 1e-8, "{:e}", rel_diff(&a, &b));
    let g = dataset(&lu.join("beam_hlsm.h5"), "fields/general_dofs");
    assert!(g.iter().all(|v| v.is_finite()));
    assert_eq!(summary(&lu.join("beam_summary.json")).runs[0].ksp.pc, "lu");
}

#[test]
fn a_diverged_solve_is_an_error_and_writes_no_result() {
    let dir = scratch("diverged");
    let out = hlsm(
        2,
        &[
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_type",
            "cg",
            "-pc_type",
            "none",
            "-ksp_max_it",
            "3",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("DIVERGED_ITS"),
        "{}",
        text(&out.stderr)
    );
    assert!(!dir.join("beam_fem.h5").exists());
    let s = summary(&dir.join("beam_summary.json"));
    assert!(s.runs.is_empty());
    assert_eq!(s.failed.len(), 1);
    assert!(s.failed[0].method == "fem" && s.failed[0].reason.contains("DIVERGED_ITS"));
}

#[test]
fn a_method_that_fails_leaves_the_others_and_an_honest_summary() {
    // fem and lsm converge in under 20 iterations on the beam, hlsm does not.
    let dir = scratch("partial");
    std::fs::write(dir.join("beam_hlsm.h5"), b"stale").unwrap();
    std::fs::write(dir.join("beam_hlsm_uy_axis.csv"), b"stale").unwrap();
    let out = hlsm(2, &["--out", dir.to_str().unwrap(), "-ksp_max_it", "20"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("fem ") && stdout.contains("lsm ") && stdout.contains("hlsm   failed"),
        "{stdout}"
    );
    let s = summary(&dir.join("beam_summary.json"));
    let ran: Vec<&str> = s.runs.iter().map(|r| r.method.as_str()).collect();
    assert_eq!(ran, ["fem", "lsm"]);
    assert_eq!(s.failed[0].method, "hlsm");
    for r in &s.runs {
        let files = r.files.as_ref().unwrap();
        assert!(
            std::path::Path::new(&files.hdf5).exists()
                && std::path::Path::new(&files.xdmf).exists()
        );
    }
    // The stale hlsm results are gone, and no temporary file is left.
    assert!(!dir.join("beam_hlsm.h5").exists() && !dir.join("beam_hlsm_uy_axis.csv").exists());
    let partial = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("partial")
        })
        .count();
    assert_eq!(partial, 0);
}

#[test]
fn unused_petsc_options_are_reported() {
    let dir = scratch("unused");
    let out = hlsm_ok(
        1,
        &[
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_tyep",
            "gmres",
        ],
    );
    assert!(
        text(&out.stderr).contains("warning: PETSc option -ksp_tyep gmres was not used"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn the_hdf5_file_has_the_documented_layout() {
    let dir = scratch("layout");
    hlsm_ok(
        2,
        &[
            "--method",
            "hlsm",
            "--layout",
            "b",
            "--subsprings",
            "3",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let file = hdf5::File::open(dir.join("beam_hlsm.h5")).unwrap();
    let n = file.dataset("mesh/points").unwrap().shape();
    let m = file.dataset("mesh/triangles").unwrap().shape();
    assert_eq!(n[1], 2);
    assert_eq!(m[1], 3);
    for (name, cols) in [
        ("displacement", 3),
        ("strain", 3),
        ("stress", 3),
        ("general_dofs", 2),
    ] {
        assert_eq!(
            file.dataset(&format!("fields/{name}")).unwrap().shape(),
            vec![n[0], cols],
            "{name}"
        );
    }
    let text_attr = |k: &str| {
        file.attr(k)
            .unwrap()
            .read_scalar::<hdf5::types::VarLenUnicode>()
            .unwrap()
            .to_string()
    };
    assert_eq!(text_attr("method"), "hlsm");
    assert_eq!(text_attr("layout"), "b");
    // Named as the JSON and the datasets name it.
    assert_eq!(text_attr("recovery"), "centroid");
    assert_eq!(text_attr("ksp_operator"), "aij");
    assert_eq!(
        file.attr("subsprings")
            .unwrap()
            .read_scalar::<i64>()
            .unwrap(),
        3
    );
    assert_eq!(file.attr("E").unwrap().read_scalar::<f64>().unwrap(), 1e9);
    // Counter-clockwise triangles with global particle numbers.
    let p = file
        .dataset("mesh/points")
        .unwrap()
        .read_raw::<f64>()
        .unwrap();
    let t = file
        .dataset("mesh/triangles")
        .unwrap()
        .read_raw::<i64>()
        .unwrap();
    for tri in t.chunks(3) {
        let q = |i: i64| [p[2 * i as usize], p[2 * i as usize + 1]];
        let (a, b, c) = (q(tri[0]), q(tri[1]), q(tri[2]));
        assert!((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]) > 0.0);
    }
    // The displacement with a zero z, so that ParaView's Warp By Vector takes it from
    // every XDMF reader (on two components the Xdmf3 readers' made pvbatch abort).
    let u = file
        .dataset("fields/displacement")
        .unwrap()
        .read_2d::<f64>()
        .unwrap();
    assert!(u.column(2).iter().all(|&z| z == 0.0));
    assert!(u.column(1).iter().any(|&y| y != 0.0));
    let xmf = std::fs::read_to_string(dir.join("beam_hlsm.xmf")).unwrap();
    assert!(xmf.contains("beam_hlsm.h5:/fields/general_dofs"));
    assert!(xmf.contains(&format!(
        "Dimensions=\"{} 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">beam_hlsm.h5:/fields/displacement<",
        n[0]
    )));
    // No temporary file is left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        assert!(!e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".partial"));
    }
}

#[test]
fn negative_shear_springs_redirect_the_default_cg_and_refuse_an_explicit_one() {
    let dir = scratch("nu045");
    let out = hlsm_ok(
        2,
        &[
            "--method",
            "hlsm",
            "--nu",
            "0.45",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let stdout = text(&out.stdout);
    assert!(stdout.contains("CG+GAMG replaced by MUMPS LU"), "{stdout}");
    let run = &summary(&dir.join("beam_summary.json")).runs[0];
    assert_eq!(
        (run.ksp.ksp_type.as_str(), run.ksp.pc.as_str()),
        ("preonly", "lu")
    );
    assert!(run.negative_ks);
    assert!(run.notes[0].contains("nu = 0.45 > 1/3 in plane stress"));
    // fem has no springs: none of them negative, and no note saying so.
    let fem_dir = scratch("nu045fem");
    let fem = hlsm_ok(
        1,
        &[
            "--method",
            "fem",
            "--nu",
            "0.45",
            "--out",
            fem_dir.to_str().unwrap(),
        ],
    );
    assert!(!text(&fem.stdout).contains("negative shear springs"));
    assert!(!summary(&fem_dir.join("beam_summary.json")).runs[0].negative_ks);
    assert!(run.spectrum.triangles_with_negative_eigenvalues > 0);
    // Asked for CG explicitly: stopped, with the cause and the remedy, nothing written.
    let dir = scratch("nu045cg");
    let out = hlsm(
        2,
        &[
            "--method",
            "hlsm",
            "--nu",
            "0.45",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_type",
            "cg",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("CG needs a positive definite one") && err.contains("use -ksp_type gmres"),
        "{err}"
    );
    assert!(!dir.join("beam_hlsm.h5").exists());
}

#[test]
fn layouts_with_spurious_modes_are_refused_unless_allowed() {
    let dir = scratch("layout-c");
    let out = hlsm(
        1,
        &[
            "--method",
            "hlsm",
            "--layout",
            "c",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("spurious zero-energy mode"),
        "{}",
        text(&out.stderr)
    );
    assert!(!dir.join("beam_hlsm.h5").exists());
    hlsm_ok(
        1,
        &[
            "--method",
            "hlsm",
            "--layout",
            "c",
            "--allow-spurious-modes",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let run = &summary(&dir.join("beam_summary.json")).runs[0];
    assert_eq!(run.spectrum.spurious_modes_per_triangle, 1);
    assert!(run.notes[0].contains("--allow-spurious-modes"));
}

#[test]
fn inspect_reports_spurious_modes_negative_eigenvalues_and_ks() {
    let dir = scratch("inspect");
    let c = dir.join("c.json");
    hlsm_ok(
        1,
        &[
            "inspect",
            "--method",
            "hlsm",
            "--layout",
            "c",
            "--lattice-size",
            "2",
            "--json",
            c.to_str().unwrap(),
        ],
    );
    let file = json(&c);
    assert_eq!(file["scene"], "beam");
    let j = &file["inspections"][0];
    assert_eq!(file["inspections"].as_array().unwrap().len(), 1);
    assert_eq!(j["method"], "hlsm");
    assert!(j["spurious_modes"]["per_triangle"].as_u64().unwrap() >= 1);
    // On the beam the neighbours hold the per-triangle modes: none in the assembled system.
    assert_eq!(j["spurious_modes"]["assembled"], 0);
    assert_eq!(j["negative_eigenvalues"]["assembled"], 0);
    assert!(j["ks"].as_f64().unwrap() > 0.0);
    // On 2 ranks, as `mpirun -n 2 hlsm-par` runs (rank 0 inspects, the others wait at
    // the same verdict).
    let d = dir.join("d.json");
    hlsm_ok(
        2,
        &[
            "inspect",
            "--method",
            "hlsm",
            "--nu",
            "0.45",
            "--lattice-size",
            "2",
            "--json",
            d.to_str().unwrap(),
        ],
    );
    let file = json(&d);
    let j = &file["inspections"][0];
    assert_eq!(j["spurious_modes"]["per_triangle"], 0);
    assert!(j["ks"].as_f64().unwrap() < 0.0);
    assert!(j["negative_eigenvalues"]["per_triangle"].as_u64().unwrap() > 0);
    // Every method: the same shape, one inspection each.
    let all = dir.join("all.json");
    hlsm_ok(
        1,
        &[
            "inspect",
            "--lattice-size",
            "2",
            "--json",
            all.to_str().unwrap(),
        ],
    );
    let file = json(&all);
    assert_eq!(file["scene"], "beam");
    let methods: Vec<_> = file["inspections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["method"].clone())
        .collect();
    assert_eq!(methods, ["fem", "lsm", "hlsm"]);
}

#[test]
fn inspect_takes_every_method_of_a_scene_whose_runs_choose_one_for_a_target() {
    let dir = scratch("inspect-auto");
    let scene = dir.join("auto.toml");
    std::fs::write(
        &scene,
        "[geometry]\nshape = \"rectangle\"\nwidth = 10.0\nheight = 10.0\n[defaults]\n\
         method = \"auto\"\n[lattice]\nsize = 2.0\n[material]\nE = 1e9\nnu = 0.2\n\
         plane = \"stress\"\n[[fix]]\non = \"left\"\nux = 0.0\n[[fix]]\non = \"bottom\"\n\
         uy = 0.0\n[[load]]\non = \"right\"\ntraction = [1e6, 0.0]\n",
    )
    .unwrap();
    let s = scene.to_str().unwrap();
    let said = text(&hlsm_ok(1, &["inspect", s]).stdout);
    for m in [
        "fem: no springs (the lattice's, unused: kn",
        "lsm: kn",
        "hlsm (layout d, 2 sub springs): kn",
    ] {
        assert!(said.contains(m), "{m}: {said}");
    }
    // Asked for on the command line, auto is still refused.
    let out = hlsm(1, &["inspect", s, "--method", "auto"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("method auto chooses a method for a target error"));
}

/// hlsm solved for `l exx`, `l eyy` (the default) and for the strains as they are
/// (`-hlsm_no_dof_scaling`) gives the same displacements and general DOFs: the scaling
/// goes in and comes out exactly. On the cantilever at lattice size 0.25 (lengths in m,
/// rtol 1e-12) the scaled system took 26 CG + GAMG iterations, the unscaled one more.
#[test]
fn the_dof_scaling_changes_the_iterations_not_the_solution() {
    let scaled = scratch("dof_scaled");
    let plain = scratch("dof_plain");
    let run = |dir: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "cantilever",
            "--method",
            "hlsm",
            "--lattice-size",
            "0.25",
            "--out",
            dir.to_str().unwrap(),
            "-ksp_rtol",
            "1e-12",
        ];
        args.extend_from_slice(extra);
        hlsm_ok(2, &args);
        summary(&dir.join("cantilever_summary.json")).runs[0]
            .ksp
            .iterations
    };
    let its_scaled = run(&scaled, &[]);
    let its_plain = run(&plain, &["-hlsm_no_dof_scaling"]);
    for field in ["fields/displacement", "fields/general_dofs"] {
        let a = dataset(&scaled.join("cantilever_hlsm.h5"), field);
        let b = dataset(&plain.join("cantilever_hlsm.h5"), field);
        assert!(rel_diff(&a, &b) < 1e-8, "{field}: {:e}", rel_diff(&a, &b));
    }
    assert!(its_scaled <= 30, "{its_scaled} iterations scaled");
    assert!(
        its_plain >= its_scaled + 8,
        "{its_plain} unscaled, {its_scaled} scaled"
    );
}

/// `-hlsm_matmult_bench N` logs N products in the stage `matmult`; a count that is not
/// one is bad input naming the option.
#[test]
fn the_matmult_bench_runs_in_its_own_stage_and_checks_its_count() {
    let dir = scratch("matmult");
    let log = dir.join("log.txt");
    std::fs::create_dir_all(&dir).unwrap();
    let view = format!(":{}", log.display());
    hlsm_ok(
        1,
        &[
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
            "-hlsm_matmult_bench",
            "7",
            "-log_view",
            &view,
        ],
    );
    let text_log = std::fs::read_to_string(&log).unwrap();
    let stage = text_log
        .split("--- Event Stage")
        .find(|s| s.trim_start().contains(": matmult"))
        .expect("a matmult stage");
    let count: usize = stage
        .lines()
        .find(|l| l.starts_with("MatMult "))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse().ok())
        .expect("MatMult in the matmult stage");
    assert_eq!(count, 7);
    let bad = scratch("matmult_bad");
    let out = hlsm(
        1,
        &[
            "--method",
            "fem",
            "--out",
            bad.to_str().unwrap(),
            "-hlsm_matmult_bench",
            "many",
        ],
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("-hlsm_matmult_bench"));
    assert!(!bad.join("beam_fem.h5").exists());
}

/// A run killed after its first method: standard output already shows that method's row
/// (the table was printed at the end: a killed job's log was empty), and the summary of
/// the run before, which no longer says what the folder holds, is gone (it stayed,
/// listing 635 particles beside the new run's results).
#[test]
fn a_run_killed_after_its_first_method_shows_its_row_and_leaves_no_old_summary() {
    use std::io::BufRead;
    let dir = scratch("killed-run");
    let d = dir.to_str().unwrap();
    hlsm_ok(2, &["--lattice-size", "2", "--out", d]);
    let json = dir.join("beam_summary.json");
    let hlsm_before = std::fs::metadata(dir.join("beam_hlsm.h5")).unwrap().len();
    assert!(json.is_file());
    let mut run = mpirun()
        .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par")])
        .args(["--lattice-size", "0.06", "--out", d])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(run.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    let row = loop {
        match lines.next() {
            Some(Ok(l)) if l.starts_with("fem ") => break l,
            Some(Ok(l)) => seen.push(l),
            other => panic!("no fem row before {other:?}: {seen:?}"),
        }
    };
    // Still running: hlsm's result is the old one.
    let hlsm_now = std::fs::metadata(dir.join("beam_hlsm.h5")).unwrap().len();
    assert!(
        run.try_wait().unwrap().is_none(),
        "the row came at the end of the run"
    );
    // The child is `timeout`, which passes the signal on to mpirun, and mpirun to the
    // ranks.
    let pid = run.id().to_string();
    std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap();
    let _ = run.wait();
    assert_eq!(hlsm_now, hlsm_before, "the row came at the end of the run");
    assert!(seen[0].starts_with("beam scene: "), "{seen:?}");
    assert!(row.contains("-5.2"), "{row}");
    assert!(!json.exists(), "the run before's summary is left");
}

/// A second run of a scene whose probe is gone removes that probe's file of the run
/// before (it stayed, from a lattice of 183 particles, beside results of 635).
#[test]
fn a_probe_the_scene_no_longer_has_leaves_no_file() {
    let dir = scratch("stale-probe");
    let d = dir.to_str().unwrap();
    hlsm_ok(1, &["--lattice-size", "2", "--method", "fem", "--out", d]);
    let (mid, axis) = (
        dir.join("beam_fem_uy_mid.csv"),
        dir.join("beam_fem_uy_axis.csv"),
    );
    assert!(mid.is_file() && axis.is_file());
    let beam =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml")).unwrap();
    let cut = beam.find("[[probe]]\nname = \"uy_mid\"").unwrap();
    let scene = dir.join("beam.toml");
    std::fs::write(&scene, beam[..cut].replace("headline = \"uy_mid\"\n", "")).unwrap();
    hlsm_ok(1, &[scene.to_str().unwrap(), "--method", "fem", "--out", d]);
    assert!(!mid.exists(), "the earlier run's uy_mid is left");
    assert!(axis.is_file());
    // Another method's files are that method's own.
    hlsm_ok(1, &["--lattice-size", "2", "--method", "lsm", "--out", d]);
    hlsm_ok(1, &[scene.to_str().unwrap(), "--method", "fem", "--out", d]);
    assert!(dir.join("beam_lsm_uy_mid.csv").is_file());
}

/// A scene without a headline has no headline columns in the table (they read
/// "-  - reference" over a column of dashes).
#[test]
fn a_scene_without_a_headline_prints_no_headline_columns() {
    let dir = scratch("no-headline");
    let beam =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml")).unwrap();
    let scene = dir.join("beam.toml");
    std::fs::write(&scene, beam.replace("headline = \"uy_mid\"\n", "")).unwrap();
    let out = hlsm_ok(
        1,
        &[
            scene.to_str().unwrap(),
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let said = text(&out.stdout);
    let head = said.lines().find(|l| l.starts_with("method")).unwrap();
    assert!(head.trim_end().ends_with("solve_s"), "{said}");
    let row = said.lines().find(|l| l.starts_with("fem ")).unwrap();
    assert_eq!(row.split_whitespace().count(), 6, "{said}");
}
