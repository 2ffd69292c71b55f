//! The beam gives the same displacements on 1, 2 and 3 ranks for every method, in result
//! files that every rank writes its rows of; every partitioner gives the same answer; a
//! rank finds the whole lattice's failure units from its part.
mod common;
use common::*;

#[test]
fn beam_is_independent_of_the_number_of_ranks() {
    let mut first: Option<Vec<(String, Vec<f64>)>> = None;
    let mut first_mesh: Option<Vec<Vec<f64>>> = None;
    for ranks in [1, 2, 3] {
        let dir = scratch(&format!("ranks{ranks}"));
        let d = dir.to_str().unwrap();
        hlsm_ok(
            ranks,
            &["--lattice-size", "0.5", "--out", d, "-ksp_rtol", "1e-12"],
        );
        let fields: Vec<(String, Vec<f64>)> = ["fem", "lsm", "hlsm"]
            .iter()
            .map(|m| {
                let file = dir.join(format!("beam_{m}.h5"));
                let mut u = dataset(&file, "fields/displacement");
                // Rows that ranks other than 0 recovered on their own.
                u.extend(dataset(&file, "fields/strain"));
                (m.to_string(), u)
            })
            .collect();
        // The mesh in the original order, bit for bit, whichever rank wrote which rows.
        let mesh: Vec<Vec<f64>> = ["mesh/points", "mesh/triangles"]
            .iter()
            .map(|d| dataset(&dir.join("beam_hlsm.h5"), d))
            .collect();
        match &first_mesh {
            None => first_mesh = Some(mesh),
            Some(reference) => assert!(reference == &mesh, "the mesh differs on {ranks} ranks"),
        }
        for run in summary(&dir.join("beam_summary.json")).runs {
            assert_eq!(run.ranks, ranks);
        }
        match &first {
            None => first = Some(fields),
            Some(reference) => {
                for ((m, a), (_, b)) in reference.iter().zip(&fields) {
                    let d = rel_diff(a, b);
                    assert!(d < 1e-8, "{m} on {ranks} ranks differs by {d:e}");
                }
            }
        }
    }
}

#[test]
fn the_block_operator_gives_the_aij_displacements_on_1_and_3_ranks() {
    let solve = |ranks: usize, options: &[&str]| {
        let dir = scratch(&format!(
            "block_{ranks}_{}",
            options.join("_").replace('-', "")
        ));
        // The same lattice and solver, CG and GAMG's finest level multiplying with the copy.
        let d = dir.to_str().unwrap();
        let mut args = vec!["--lattice-size", "0.5", "--out", d, "-ksp_rtol", "1e-12"];
        args.extend(options);
        hlsm_ok(ranks, &args);
        let runs = summary(&dir.join("beam_summary.json")).runs;
        let fields: Vec<Vec<f64>> = ["fem", "lsm", "hlsm"]
            .iter()
            .map(|m| dataset(&dir.join(format!("beam_{m}.h5")), "fields/displacement"))
            .collect();
        let iterations: Vec<usize> = runs.iter().map(|r| r.ksp.iterations).collect();
        // Used with a Krylov method and GAMG (the default); not with block Jacobi.
        let asked = options.contains(&"-hlsm_block_operator") && !options.contains(&"off");
        let block = asked && !options.contains(&"bjacobi");
        let named = if block { "block" } else { "aij" };
        assert!(runs.iter().all(|r| r.ksp.operator == named), "{options:?}");
        (fields, iterations)
    };
    let (reference, _) = solve(1, &[]);
    for ranks in [1, 3] {
        // Off by default for a single solve, and when said off.
        let (_, aij_iterations) = solve(ranks, &[]);
        if ranks == 3 {
            solve(ranks, &["-hlsm_block_operator", "off"]);
        }
        let (fields, iterations) = solve(ranks, &["-hlsm_block_operator"]);
        for (m, (a, b)) in ["fem", "lsm", "hlsm"]
            .iter()
            .zip(reference.iter().zip(&fields))
        {
            let d = rel_diff(a, b);
            assert!(
                d < 1e-8,
                "{m} with the block operator on {ranks} ranks differs by {d:e}"
            );
        }
        for (a, b) in aij_iterations.iter().zip(&iterations) {
            assert!(
                a.abs_diff(*b) <= 1,
                "iterations {aij_iterations:?} against {iterations:?}"
            );
        }
    }
}

#[test]
fn every_partitioner_gives_the_one_rank_displacements_and_reports_its_split() {
    let solve = |ranks: usize, partitioner: &str| {
        // `geometric+rcm`: the particles of each part in reverse Cuthill-McKee order.
        let (partitioner, ordering) = partitioner
            .split_once('+')
            .unwrap_or((partitioner, "natural"));
        let dir = scratch(&format!("part_{partitioner}_{ordering}_{ranks}"));
        let d = dir.to_str().unwrap();
        hlsm_ok(
            ranks,
            &[
                "plate_hole",
                "--method",
                "hlsm",
                "--partitioner",
                partitioner,
                "--ordering",
                ordering,
                "--out",
                d,
                "-ksp_rtol",
                "1e-12",
            ],
        );
        let u = dataset(&dir.join("plate_hole_hlsm.h5"), "fields/displacement");
        (
            u,
            summary(&dir.join("plate_hole_summary.json")).runs.remove(0),
        )
    };
    let (reference, one) = solve(1, "metis");
    let q = one.partition.as_ref().unwrap().quality;
    assert_eq!((q.edge_cut, q.ghost_fraction, q.imbalance), (0, 0.0, 1.0));
    let mut cases = vec![
        ("metis", 3),
        ("geometric", 3),
        ("geometric+rcm", 3),
        ("metis+rcm", 1),
    ];
    if cfg!(feature = "petsc64") {
        // Debian's 64-bit PETSc links a 32-bit PT-Scotch: refused as bad input.
        let out = hlsm(
            2,
            &[
                "plate_hole",
                "--partitioner",
                "ptscotch",
                "--out",
                "/nonexistent/x",
            ],
        );
        assert_eq!(out.status.code(), Some(2));
        assert!(text(&out.stderr).contains("--partitioner ptscotch: Debian's 64-bit-index PETSc"));
    } else {
        cases.extend([("ptscotch", 2), ("ptscotch", 4)]);
    }
    for (partitioner, ranks) in cases {
        let (u, run) = solve(ranks, partitioner);
        let d = rel_diff(&reference, &u);
        assert!(d < 1e-8, "{partitioner} on {ranks} ranks differs by {d:e}");
        let p = run.partition.unwrap();
        let (name, ordering) = partitioner
            .split_once('+')
            .unwrap_or((partitioner, "natural"));
        assert_eq!(
            (p.partitioner.as_str(), p.ordering.as_str()),
            (name, ordering)
        );
        let q = p.quality;
        if ranks == 1 {
            assert_eq!(q.edge_cut, 0);
            continue;
        }
        assert_eq!(q.edges, one.partition.as_ref().unwrap().quality.edges);
        // plate_hole has 8718 bonds; any sensible split of it cuts some and few.
        assert!(
            q.edge_cut > 0 && q.edge_cut < q.edges / 10,
            "{partitioner}: {q:?}"
        );
        assert!(
            q.ghost_fraction > 0.0 && q.ghost_fraction < 0.3,
            "{partitioner}: {q:?}"
        );
        assert!(
            q.imbalance >= 1.0 && q.imbalance < 1.1,
            "{partitioner}: {q:?}"
        );
        assert!(run.timings_s.setup > 0.0 && run.timings_s.setup < run.timings_s.solve);
        assert!(run.memory_mib.solve >= run.memory_mib.mesh && run.memory_mib.mesh > 0.0);
        let (held, peak) = (run.resident_mib, run.memory_mib);
        assert!(held.distribute > 0.0 && held.distribute <= peak.distribute);
        assert!(held.solve > 0.0 && held.solve <= peak.solve);
        assert_eq!(
            run.petsc_index_bits,
            if cfg!(feature = "petsc64") { 64 } else { 32 }
        );
    }
}

/// What a run reports beyond its fields is measured on each rank's part of the lattice
/// and joined: the probes (points by the rank whose triangle holds them, tractions from
/// the owners of the supported particles), the body L2 error, the fit counts and the
/// spectra are the one-rank figures on 3 ranks.
#[test]
fn ranks_a_graph_partitioner_leaves_empty_are_counted_and_said() {
    // 10 particles on 6 ranks: METIS fills two parts and leaves four empty; the run is
    // still right (ux at the corner is exact), and says so.
    let dir = scratch("empty-parts");
    let d = dir.to_str().unwrap();
    let args = |p| {
        [
            "tension_square",
            "--lattice-size",
            "60",
            "--method",
            "fem",
            "--partitioner",
            p,
            "--out",
            d,
        ]
    };
    let out = hlsm_ok(6, &args("metis"));
    let said = text(&out.stdout);
    let run = summary(&dir.join("tension_square_summary.json"))
        .runs
        .remove(0);
    let q = run.partition.unwrap().quality;
    assert_eq!(q.empty_parts, 4, "{q:?}");
    assert!(
        said.contains("; 4 ranks own no particle (too few particles per rank for metis"),
        "{said}"
    );
    let h = run.headline.unwrap();
    assert!(
        (h.value - h.reference).abs() < 1e-8 * h.reference.abs(),
        "{h:?}"
    );
    let out = hlsm_ok(6, &args("geometric"));
    let run = summary(&dir.join("tension_square_summary.json"))
        .runs
        .remove(0);
    assert_eq!(run.partition.unwrap().quality.empty_parts, 0);
    assert!(!text(&out.stdout).contains("no particle"));
}

#[test]
fn probes_errors_and_figures_measured_on_the_parts_are_the_one_rank_figures() {
    let cases: [(&str, &[&str]); 2] = [
        (
            "tension_square",
            &["--calibration", "triangle", "--allow-spurious-modes"],
        ),
        ("cantilever", &[]),
    ];
    for (scene, extra) in cases {
        let run = |ranks: usize| {
            let dir = scratch(&format!("parts_{scene}_{ranks}"));
            let mut args = vec![scene, "--out", dir.to_str().unwrap(), "-ksp_rtol", "1e-12"];
            args.extend(extra);
            hlsm_ok(ranks, &args);
            summary(&dir.join(format!("{scene}_summary.json"))).runs
        };
        let (one, three) = (run(1), run(3));
        assert_eq!(one.len(), 3);
        for (a, b) in one.iter().zip(&three) {
            let m = &a.method;
            assert_eq!(
                (a.particles, a.triangles, a.bond_pieces),
                (b.particles, b.triangles, b.bond_pieces)
            );
            assert_eq!(a.fit, b.fit, "{scene} {m}: fit counts");
            assert_eq!(
                serde_json::to_string(&a.spectrum).unwrap(),
                serde_json::to_string(&b.spectrum).unwrap(),
                "{scene} {m}: spectra"
            );
            assert!(!a.probes.is_empty());
            for (p, q) in a.probes.iter().zip(&b.probes) {
                assert_eq!((&p.name, &p.x, &p.y), (&q.name, &q.x, &q.y), "{scene} {m}");
                assert!(!p.value.is_empty(), "{scene} {m} {}: no samples", p.name);
                let d = rel_diff(&p.value, &q.value);
                assert!(
                    d < 1e-8,
                    "{scene} {m} {}: differs by {d:e} on 3 ranks",
                    p.name
                );
            }
            match (a.body_l2_error, b.body_l2_error) {
                (Some(x), Some(y)) => {
                    assert!((x - y).abs() <= 1e-8 * x.abs(), "{scene} {m}: {x} {y}")
                }
                (x, y) => assert_eq!(x, y, "{scene} {m}"),
            }
        }
        if scene == "cantilever" {
            assert!(one.iter().all(|r| r.body_l2_error.is_some()));
        } else {
            let fit = one[1]
                .fit
                .expect("lsm with triangle calibration reports its fits");
            assert_eq!(fit.exact + fit.least_squares, one[1].triangles);
            assert!(one[1].probes.iter().any(|p| p.name.starts_with("traction")));
        }
    }
}

#[test]
fn the_same_run_again_on_four_ranks_writes_the_same_bits() {
    // PETSc 3.18's parallel Galerkin product in GAMG adds the other ranks' parts of a
    // coarse row in the order they arrive, so two GAMG runs on 3 or more ranks differ in
    // the last digits (README, Scaling). hlsm-par's own split, assembly, recovery and
    // output must not: with a solver whose set-up is local, the files are the same bits.
    let run = |tag: &str| {
        let dir = scratch(tag);
        let d = dir.to_str().unwrap();
        let args = [
            "plate_hole",
            "--method",
            "hlsm",
            "--out",
            d,
            "-pc_type",
            "jacobi",
            "-ksp_max_it",
            "100000",
        ];
        // Without Open MPI's single-copy transfers the messages' order varies most.
        let out = mpirun()
            .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
            .args(["-n", "4", env!("CARGO_BIN_EXE_hlsm-par")])
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out.stderr));
        let file = dir.join("plate_hole_hlsm.h5");
        let fields: Vec<Vec<f64>> = ["fields/displacement", "fields/strain", "fields/stress"]
            .iter()
            .map(|f| dataset(&file, f))
            .collect();
        let headline = json(&dir.join("plate_hole_summary.json"))["runs"][0]["headline"]["value"]
            .as_f64()
            .unwrap();
        (fields, headline.to_bits())
    };
    // Before each rank assembled its own rows only, the entries a rank sent to a row's
    // owner were added in the order they arrived: about half the runs here differed from
    // the first.
    let a = run("again0");
    for n in 1..8 {
        let b = run(&format!("again{n}"));
        for (k, (x, y)) in a.0.iter().zip(&b.0).enumerate() {
            let same =
                x.len() == y.len() && x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits());
            assert!(same, "field {k} of run {n} differs from run 0's (4 ranks)");
        }
        assert_eq!(
            a.1, b.1,
            "the headline of run {n} differs from run 0's (4 ranks)"
        );
    }
}

/// The failure units each rank finds from its part alone are the whole lattice's, numbered
/// alike, on 1, 2, 3, 4 and 6 ranks, on a regular lattice, an unstructured one and ranks
/// without a particle; every rank learns the broken units; and the bodies, mechanism
/// search zones and mechanism pins found from the parts of a damaged lattice are the
/// whole's; and only rank 0 keeps a fracture test's whole lattice (the check is the
/// example `part_units`).
#[test]
fn a_rank_finds_the_whole_lattices_failure_units_from_its_part() {
    let example = example("part_units");
    let cases = [
        ("fracture_3pb", "2.0", "geometric"),
        ("plate_hole", "0.5", "geometric"),
        // Ranks that own no particle (METIS on 10 particles).
        ("tension_square", "60", "metis"),
    ];
    for (scene, size, partitioner) in cases {
        for ranks in ["1", "2", "3", "4", "6"] {
            let out = mpirun()
                .args(["-n", ranks])
                .arg(&example)
                .args([scene, size, partitioner])
                .output()
                .unwrap();
            let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
            assert!(
                out.status.success() && stdout.contains("units agree"),
                "{scene} on {ranks} ranks: {stdout}{stderr}"
            );
        }
    }
}
