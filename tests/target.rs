//! `--target-error`: the lattice an accuracy needs, with an honest error estimate.
mod common;
use common::*;

/// Runs a target run into a fresh folder: its exit code, standard error and JSON
/// summary, and the folder (kept while the caller holds it).
fn target_run(name: &str, args: &[&str]) -> (Option<i32>, String, serde_json::Value, Scratch) {
    let dir = scratch(name);
    let d = dir.to_str().unwrap().to_string();
    let mut all = args.to_vec();
    all.extend(["--out", &d]);
    let out = hlsm(2, &all);
    let scene = args[0];
    let v = json(&dir.join(format!("{scene}_target.json")));
    (out.status.code(), text(&out.stderr), v, dir)
}

fn f(v: &serde_json::Value) -> Option<f64> {
    v.as_f64()
}

#[test]
fn cantilever_fem_estimates_within_a_factor_2_and_stops_at_the_first_level_below_e() {
    // From a coarse start the true errors are about 5.2, 1.9, 0.98, 0.49, 0.25 %. E is
    // kept off them by more than the estimate's own spread (at E = 1 % the level with
    // 0.98 % is estimated at 1.12 % and the run takes one more level: the safe side).
    for (e, name) in [(0.007, "0.007"), (0.003, "0.003")] {
        let (code, err, v, _dir) = target_run(
            &format!("target_cantilever_{name}"),
            &[
                "cantilever",
                "--method",
                "fem",
                "--lattice-size",
                "2",
                "--target-error",
                name,
            ],
        );
        assert_eq!(code, Some(0), "{err}");
        let seq = &v["sequences"][0];
        assert_eq!(seq["verdict"], "reached");
        let levels = seq["levels"].as_array().unwrap();
        let chosen = seq["chosen_level"].as_u64().unwrap() as usize;
        assert_eq!(
            chosen,
            levels.len() - 1,
            "stops at the level that reached E"
        );
        let truth: Vec<f64> = levels
            .iter()
            .map(|l| f(&l["true_error"]).unwrap())
            .collect();
        println!("E {e}: true errors {truth:?}");
        // A trusted estimate needs four levels (two windows whose orders agree): the
        // first level from the fourth on whose true error is below E.
        let first_below = (3..truth.len()).find(|&k| truth[k] < e).unwrap();
        assert_eq!(chosen, first_below, "E {e}: {truth:?}");
        assert!(truth[chosen - 1] >= e, "E {e}: the level before is above E");
        for (k, l) in levels.iter().enumerate() {
            let t = truth[k];
            for key in ["estimated_error", "final_estimated_error"] {
                if let Some(est) = f(&l[key]) {
                    println!("level {k} {key}: estimate {est:.4e}, true {t:.4e}");
                    assert!(
                        est / t < 2.0 && t / est < 2.0,
                        "level {k} {key}: {est} vs {t}"
                    );
                }
            }
            assert_eq!(f(&l["estimated_error"]).is_some(), k >= 3, "level {k}");
            assert!(f(&l["final_estimated_error"]).is_some(), "level {k}");
        }
        // The extrapolated value is closer to the exact one than the last level.
        let exact = seq["final_run"]["probes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "uy_tip")
            .unwrap()["reference"][0]
            .as_f64()
            .unwrap();
        let last = f(&levels[chosen]["value"]).unwrap();
        let x = f(&seq["extrapolated"]).unwrap();
        assert!(
            (x - exact).abs() < 0.2 * (last - exact).abs(),
            "{x} {last} {exact}"
        );
        println!("cost ratio {}", seq["cost_ratio"]);
    }
}

#[test]
fn the_beam_deflection_against_point_supports_is_reported_as_not_converging() {
    // From any start (from 0.5 the first three levels look second order).
    for start in ["1", "0.5"] {
        let dir = scratch(&format!("target_beam_{start}"));
        let d = dir.join("out");
        let out = hlsm(
            2,
            &[
                "beam",
                "--method",
                "fem",
                "--lattice-size",
                start,
                "--target-error",
                "0.01",
                "--out",
                d.to_str().unwrap(),
            ],
        );
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("does not converge") && err.contains("log(1/h)"),
            "{err}"
        );
        assert!(err.contains("nothing was solved"), "{err}");
        assert_eq!(
            err.lines().filter(|l| l.contains("not reached")).count(),
            1,
            "{err}"
        );
        assert!(!d.exists(), "the result folder was made");
    }
    // With --target-error-anyway the sequence is solved and shown, with no estimate.
    let (code, err, v, _dir) = target_run(
        "target_beam_anyway",
        &[
            "beam",
            "--method",
            "fem",
            "--target-error",
            "0.01",
            "--target-error-anyway",
            "--max-particles",
            "8000",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    let seq = &v["sequences"][0];
    assert!(v["singular"].as_str().unwrap().contains("point support"));
    let levels = seq["levels"].as_array().unwrap();
    assert!(levels.len() >= 4, "{levels:?}");
    assert!(
        levels.iter().all(|l| l["estimated_error"].is_null()),
        "no fake estimate"
    );
    assert!(seq["chosen_level"].is_null() && seq["extrapolated"].is_null());
}

#[test]
fn the_sequence_on_a_cracked_plate_is_diagnosed_not_estimated() {
    // lsm's opening jumps with the way each lattice meets the crack: an order far from 1.
    let (code, err, v, _dir) = target_run(
        "target_crack",
        &["crack_plate", "--method", "lsm", "--target-error", "0.001"],
    );
    assert_eq!(code, Some(1), "{err}");
    let seq = &v["sequences"][0];
    assert_eq!(seq["verdict"], "not_trusted");
    assert!(err.contains("asymptotic range"), "{err}");
}

#[test]
fn auto_runs_two_levels_of_every_method_and_continues_with_one() {
    let (code, err, v, _dir) = target_run(
        "target_auto",
        &["cantilever", "--method", "auto", "--target-error", "0.01"],
    );
    assert_eq!(code, Some(0), "{err}");
    let auto = &v["auto"];
    let chosen = auto["chosen"].as_str().unwrap();
    assert_eq!(auto["predictions"].as_array().unwrap().len(), 3);
    let seqs = v["sequences"].as_array().unwrap();
    for s in seqs {
        let n = s["levels"].as_array().unwrap().len();
        if s["method"] == chosen {
            assert_eq!(s["verdict"], "reached");
            assert!(n >= 3);
        } else {
            assert_eq!(s["verdict"], "not_chosen");
            assert_eq!(n, 2);
        }
    }
}

#[test]
fn bad_target_values_are_bad_input() {
    for (k, (args, expect)) in [
        (vec!["--target-error", "0"], "--target-error 0"),
        (vec!["--target-error", "-0.01"], "--target-error -0.01"),
        (vec!["--target-error", "nan"], "--target-error NaN"),
        (vec!["--target-error", "1.5"], "--target-error 1.5"),
        (
            vec!["--target-error", "1e-300"],
            "--target-error 1e-300: below 1e-12",
        ),
        (vec!["--method", "auto"], "--method auto"),
        (vec!["--target", "uy_mid"], "--target"),
        (
            vec!["--target-error", "0.01", "--target", "nothing"],
            "--target nothing",
        ),
        (
            vec!["--target-error", "0.01", "--target-ratio", "1"],
            "--target-ratio 1",
        ),
        (
            vec!["meshes/plate_gmsh.toml", "--target-error", "0.01"],
            "Gmsh",
        ),
        (
            vec!["fracture_3pb", "--target-error", "0.01"],
            "fracture test",
        ),
        (
            vec!["cantilever", "--target-error", "0.01", "--json", "/tmp"],
            "--json /tmp: is a folder",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = scratch_out(&format!("target_bad_{k}"));
        let d = dir.to_str().unwrap().to_string();
        let mut all = args.clone();
        all.extend(["--out", &d]);
        let out = hlsm(2, &all);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: '{expect}' in {err}");
        let lines = err.lines().filter(|l| l.contains(expect)).count();
        assert_eq!(lines, 1, "{args:?}: printed once: {err}");
        assert!(!dir.exists(), "{args:?} wrote output");
    }
}

#[test]
fn a_method_whose_solve_fails_ends_its_sequence_only() {
    let (code, err, v, _dir) = target_run(
        "target_failed",
        &[
            "cantilever",
            "--method",
            "all",
            "--target-error",
            "0.01",
            "-ksp_max_it",
            "20",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    let seqs = v["sequences"].as_array().unwrap();
    let verdict = |m: &str| seqs.iter().find(|s| s["method"] == m).unwrap()["verdict"].clone();
    assert_eq!(verdict("hlsm"), "failed", "{err}");
    assert_eq!(verdict("fem"), "reached", "{err}");
    assert!(err.contains("hlsm: level"), "{err}");
    let h5 = v["sequences"][0]["final_run"]["files"]["hdf5"]
        .as_str()
        .unwrap();
    let out = std::path::Path::new(h5).parent().unwrap();
    assert!(out.join("cantilever_fem.h5").exists());
    assert!(
        !out.join("cantilever_hlsm.h5").exists(),
        "the failed method's files are removed"
    );
}

#[test]
fn a_scene_that_defaults_to_auto_chooses_with_a_target() {
    let dir = scratch("target_auto_scene");
    let text = std::fs::read_to_string("meshes/cantilever.toml").unwrap()
        + "\n[defaults]\nmethod = \"auto\"\n";
    let scene = dir.join("auto.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("out");
    hlsm_ok(
        2,
        &[
            scene.to_str().unwrap(),
            "--target-error",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let v = json(&out.join("cantilever_target.json"));
    assert!(v["auto"]["chosen"].is_string(), "{v}");
    // Without a target, auto is refused.
    let bad = hlsm(
        2,
        &[
            scene.to_str().unwrap(),
            "--out",
            dir.join("o2").to_str().unwrap(),
        ],
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(common::text(&bad.stderr).contains("method auto"));
}

#[test]
fn a_quantity_fem_reproduces_on_every_lattice_is_resolved_not_oscillating() {
    // Uniform tension: P1 elements give the exact corner displacement on any lattice, so
    // the levels differ by round-off of either sign (1e-10 relative here).
    let args = |e: &'static str, rtol: &'static str| {
        [
            "tension_square",
            "--method",
            "fem",
            "--lattice-size",
            "20",
            "--target-error",
            e,
            "-ksp_rtol",
            rtol,
        ]
    };
    let (code, err, v, _dir) = target_run("target_resolved", &args("0.05", "1e-10"));
    assert_eq!(code, Some(0), "{err}");
    let seq = &v["sequences"][0];
    assert_eq!(seq["verdict"], "reached");
    let levels = seq["levels"].as_array().unwrap();
    assert_eq!(seq["chosen_level"], 2, "three levels that agree are enough");
    assert_eq!(levels.len(), 3);
    assert_eq!(levels[2]["resolved"], true);
    assert!(levels[2]["observed_order"].is_null());
    let est = f(&levels[2]["estimated_error"]).unwrap();
    assert!(
        est > 0.0 && est <= 1e-8,
        "the spread, within 100 rtol: {est}"
    );
    let last = f(&levels[2]["value"]).unwrap();
    assert_eq!(f(&seq["extrapolated"]), Some(last));
    for l in levels {
        let spread = (f(&l["value"]).unwrap() - last).abs() / last.abs();
        assert!(spread <= est, "{spread} {est}");
    }
    // A target finer than the solves resolve is refused with the reason, not chased.
    let (code, err, v, _dir) = target_run("target_resolved_tight", &args("1e-12", "1e-10"));
    assert_eq!(code, Some(1), "{err}");
    let seq = &v["sequences"][0];
    assert_eq!(seq["verdict"], "not_trusted", "{seq}");
    assert_eq!(seq["levels"].as_array().unwrap().len(), 3);
    assert!(err.contains("lower -ksp_rtol"), "{err}");
    // A loose solver's noise is named as such, not only as an oscillation.
    let (code, err, _v, _dir) = target_run("target_loose", &args("0.05", "1e-3"));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("within what a solve to a relative residual of")
            && err.contains("lower -ksp_rtol"),
        "{err}"
    );
}

#[test]
fn a_line_probe_across_a_hole_is_valued_on_the_samples_every_level_has() {
    // Along y = 5 the line crosses the hole (r = 10); which samples fall inside each
    // level's polygonal hole changes with the lattice (85, 83, 84, 83 of 101 kept).
    let dir = scratch("target_cross");
    let plate = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/meshes/plate_hole.toml"
    ))
    .unwrap();
    let scene = dir.join("plate_hole.toml");
    std::fs::write(
        &scene,
        format!("{plate}\n[[probe]]\nname = \"ux_cross\"\nquantity = \"ux\"\nline = [[0.0, 5.0], [50.0, 5.0]]\nsamples = 101\n"),
    )
    .unwrap();
    let out = dir.join("out");
    let run = hlsm(
        2,
        &[
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--method",
            "fem",
            "--lattice-size",
            "8",
            "--target",
            "ux_cross",
            "--target-error",
            "0.01",
            "--max-particles",
            "2000",
        ],
    );
    let err = text(&run.stderr);
    let v = json(&out.join("plate_hole_target.json"));
    let seq = &v["sequences"][0];
    let levels = seq["levels"].as_array().unwrap();
    let common = seq["common_samples"].as_u64().unwrap() as usize;
    let kept: Vec<usize> = levels
        .iter()
        .map(|l| l["values"].as_array().unwrap().len())
        .collect();
    assert!(
        common > 50 && kept.iter().all(|&k| k >= common),
        "{common} {kept:?}: {err}"
    );
    assert!(
        kept.iter().any(|&k| k > common),
        "the sample sets differ: {kept:?}"
    );
    // A level's samples and their RMS.
    let rms_of = |l: &serde_json::Value| {
        let vals = l["values"].as_array().unwrap();
        let squares: f64 = vals.iter().map(|x| x.as_f64().unwrap().powi(2)).sum();
        (vals.len(), (squares / vals.len() as f64).sqrt())
    };
    // Where a level kept just the common samples its value is their RMS, where it kept
    // more it is not the RMS of all of them.
    let (mut just, mut more) = (0, 0);
    for l in levels {
        let (kept, rms) = rms_of(l);
        let value = f(&l["value"]).unwrap();
        if kept == common {
            assert!((value - rms).abs() <= 1e-14 * rms, "{rms} {value}");
            just += 1;
        } else {
            assert!((value - rms).abs() > 1e-12 * rms, "{rms} {value}");
            more += 1;
        }
    }
    assert!(just > 0 && more > 0);
}

/// Levels that differ by no more than a loose solver leaves are no estimate, whatever
/// order they seem to have: with -ksp_rtol 1e-3 the cantilever's tip was "reached" at a
/// true error of 0.146 % for a target of 0.12 % on 2 ranks (1, 3 and 4 ranks failed).
#[test]
fn levels_within_the_solvers_noise_are_not_trusted() {
    let (code, err, v, _dir) = target_run(
        "target-loose",
        &[
            "cantilever",
            "--method",
            "fem",
            "--target-error",
            "0.0012",
            "--max-particles",
            "100000",
            "-ksp_rtol",
            "1e-3",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("within what a solve to a relative residual of"),
        "{err}"
    );
    assert!(err.contains("lower -ksp_rtol"), "{err}");
    assert_ne!(v["sequences"][0]["verdict"], "reached", "{v}");
}

/// Bad input is found before a refused quantity: `--json` at a folder on the beam, whose
/// headline is refused as singular, read as the refusal (exit 1).
#[test]
fn bad_input_comes_before_a_refused_quantity() {
    let dir = scratch_out("target-order");
    let folder = std::env::temp_dir();
    let args = [
        "beam",
        "--target-error",
        "0.01",
        "--out",
        dir.to_str().unwrap(),
    ];
    let out = hlsm(
        2,
        &[&args[..], &["--json", folder.to_str().unwrap()]].concat(),
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("is a folder"), "{err}");
    // The refusal itself leaves no folder made for it.
    let out = hlsm(2, &args);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(!dir.exists());
    // Unless PETSc writes its log there at its end (it could not open it, and the job
    // was aborted after 20 s).
    let log = format!(":{}/log.txt", dir.display());
    let out = hlsm(2, &[&args[..], &["-log_view", &log]].concat());
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !err.contains("PETSC ERROR") && !err.contains("did not stop"),
        "{err}"
    );
    assert!(dir.join("log.txt").is_file());
}
