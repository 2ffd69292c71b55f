//! The small version of every study runs, writes its report, CSVs and charts, and the
//! fem convergence rate on the cantilever is the known one.
mod common;
use common::*;

/// A quick study takes up to about a minute alone here, and this file's tests run side by
/// side on two cores.
const STUDY_S: u64 = 600;

fn study(name: &str) -> Scratch {
    study_with(name, &[]).0
}

/// [`study`] with PETSc options `petsc`, which its report names; also what it printed.
fn study_with(name: &str, petsc: &[&str]) -> (Scratch, String) {
    let dir = scratch(&format!("study-{name}"));
    let args = ["study", name, "--quick", "--out", dir.to_str().unwrap()];
    let said = text(&hlsm_ok_for(STUDY_S, 2, &[&args[..], petsc].concat()).stdout);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.starts_with(&format!("# Study `{name}`")), "{report}");
    let options = match petsc {
        [] => "none beyond each run's defaults".to_string(),
        _ => petsc.join(" "),
    };
    assert!(
        report.contains(&format!("PETSc options: {options}.")),
        "{report}"
    );
    let mut pngs = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        let len = std::fs::metadata(&path).unwrap().len();
        assert!(len > 0, "{} is empty", path.display());
        if path.extension().is_some_and(|x| x == "png") {
            pngs += 1;
            let stem = path.file_stem().unwrap().to_str().unwrap();
            // A chart has its vector copy and data; a crack drawing is a picture only.
            let drawing = stem.contains("_cracks_");
            assert!(
                drawing
                    || dir.join(format!("{stem}.svg")).exists()
                        && dir.join(format!("{stem}.csv")).exists(),
                "{stem}"
            );
            assert!(
                report.contains(&format!("({stem}.png)")),
                "{stem} not in the report"
            );
        }
    }
    assert!(pngs > 0);
    // Every table next to the report is linked from it.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        if name.ends_with(".csv") {
            assert!(
                report.contains(&format!("({name})")),
                "{name} not in the report"
            );
        }
    }
    (dir, said)
}

#[test]
fn paper_study() {
    let dir = study("paper");
    let rows = std::fs::read_to_string(dir.join("headlines.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 4 * 3);
    // Six fields a row: the headline's name is quoted (it holds a comma).
    for row in rows.lines().skip(1) {
        let fields = row.split('"').nth(2).unwrap().split(',').count();
        assert_eq!(fields, 5, "{row}");
    }
}

#[test]
fn fracture_study_runs_what_a_fracture_run_runs() {
    let (dir, said) = study_with("fracture", &[]);
    // Its runs keep one checkpoint, at the end: there is nothing to resume (each said
    // "a run stopped before its end continues with --resume ...").
    assert!(!said.contains("--resume"), "{said}");
    let rows = std::fs::read_to_string(dir.join("fracture_runs.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 2 * 2 * 3, "{rows}");
    let row = rows
        .lines()
        .find(|l| l.starts_with("fracture_3pb,all,fem,"))
        .unwrap();
    let field: Vec<&str> = row.split(',').collect();
    let (peak, broken): (f64, usize) = (field[5].parse().unwrap(), field[7].parse().unwrap());
    assert!(peak.is_finite() && peak > 0.0 && broken > 0, "{row}");
    // The same run outside the study: the same peak and breakings.
    let out = dir.join("direct");
    hlsm_ok(
        2,
        &[
            "fracture_3pb",
            "--method",
            "fem",
            "--strategy",
            "all",
            "--lattice-size",
            "16",
            "--steps",
            "20",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let j = json(&out.join("fracture_3pb_summary.json"));
    let run = &j["runs"][0];
    assert_eq!(run["peak_load"].as_f64().unwrap(), peak);
    assert_eq!(run["broken"]["unit"].as_array().unwrap().len(), broken);
}

#[test]
fn convergence_study_measures_the_known_fem_rate() {
    let dir = study("convergence");
    let csv = std::fs::read_to_string(dir.join("convergence.csv")).unwrap();
    let pts: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("cantilever,fem,"))
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[2].parse().unwrap(), c[5].parse().unwrap())
        })
        .collect();
    assert_eq!(pts.len(), 3);
    let rate = hlsm_par::io::chart::loglog_slope(&pts).unwrap();
    assert!(
        (1.5..=2.5).contains(&rate),
        "fem L2 displacement rate {rate}"
    );
}

#[test]
fn lattices_layouts_and_speed_accuracy_studies() {
    study("lattices");
    let (dir, _) = study_with("layouts", &["-ksp_rtol", "1e-9"]);
    let csv = std::fs::read_to_string(dir.join("layouts.csv")).unwrap();
    let zero: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(zero, ["6", "5", "6", "5"]);
    let dir = study("speed-accuracy");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for scene in [
        "beam",
        "plate_hole",
        "brazilian_disc",
        "crack_plate",
        "cantilever",
    ] {
        assert!(
            report.contains(&format!("**{scene}**: cheapest at 10 % error")),
            "{scene}"
        );
    }
    // The claim names the lsm sizes its table has (the quick version runs 1 m only).
    let claim = &report[report.find("## The paper's claim").unwrap()..];
    let sizes: Vec<String> = claim
        .lines()
        .filter_map(|l| l.strip_prefix("| lsm, size "))
        .map(|l| format!("{} m", l.split(' ').next().unwrap()))
        .collect();
    assert!(!sizes.is_empty(), "{claim}");
    let named = format!("against lsm at {} on the beam", sizes.join(" and "));
    assert!(claim.contains(&named), "{named}: {claim}");
}

#[test]
fn stability_study() {
    let dir = study("stability");
    let csv = std::fs::read_to_string(dir.join("nu_solvers.csv")).unwrap();
    // 2 scenes x 2 planes x 2 nu x 3 methods x 4 solvers.
    assert_eq!(csv.lines().count(), 1 + 96);
    // MUMPS always solves these (nonsingular) systems.
    assert!(
        csv.lines()
            .filter(|l| l.contains("MUMPS"))
            .all(|l| l.split(',').nth(4) == Some("1")),
        "{csv}"
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("## Sub-spring layouts") && report.contains("## Disturbed lattices"));
}

#[test]
fn target_error_study_replays_the_stop_rule() {
    let dir = study("target-error");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for scene in ["cantilever", "crack_plate", "beam"] {
        assert!(report.contains(&format!("## {scene}: ")), "{scene}");
    }
    // fem on the cantilever reaches 10 % and 1 % (its true error below each).
    for e in ["10.000 %", "1.000 %"] {
        let row = report
            .lines()
            .find(|l| l.starts_with(&format!("| {e} | fem | reached")))
            .unwrap_or_else(|| panic!("{e}: {report}"));
        let truth: f64 = row
            .split('|')
            .nth(9)
            .unwrap()
            .trim()
            .trim_end_matches(" %")
            .parse()
            .unwrap();
        let target: f64 = e.trim_end_matches(" %").parse().unwrap();
        assert!(truth < target, "{row}");
    }
    assert!(report.contains("reported as not converging") && report.contains("log(1/h)"));
    assert!(report.contains("crack_plate reference: fem at lattice size"));
    assert!(
        report.contains("- fem: ") && report.contains("cost "),
        "{report}"
    );
    let csv = std::fs::read_to_string(dir.join("target_error.csv")).unwrap();
    assert!(csv.lines().filter(|l| l.starts_with("beam,fem,")).count() >= 3);
}

#[test]
fn boundaries_study_compares_calibration_orientation_and_recovery() {
    let dir = study("boundaries");
    let csv = std::fs::read_to_string(dir.join("boundaries.csv")).unwrap();
    // 3 scenes x 18 variants x 2 sizes.
    assert_eq!(csv.lines().count(), 1 + 3 * 18 * 2, "{csv}");
    // lsm with fitted springs is fem on x = 0 of plate_hole (all but a few triangles fit).
    let sxx = |method: &str, calibration: &str| -> f64 {
        csv.lines()
            .find(|l| l.starts_with(&format!("plate_hole,{method},{calibration},0,")))
            .unwrap()
            .split(',')
            .nth(7)
            .unwrap()
            .parse()
            .unwrap()
    };
    let (fem, lsm_t, lsm_l) = (
        sxx("fem", "lattice"),
        sxx("lsm", "triangle"),
        sxx("lsm", "lattice"),
    );
    assert!(
        (lsm_t - fem).abs() < 1e-3 * fem && lsm_l > 2.0 * fem,
        "{fem} {lsm_t} {lsm_l}"
    );
}

#[test]
fn solvers_study_keeps_hlsm_gamg_flat_and_compares_presets() {
    let dir = study("solvers");
    let csv = std::fs::read_to_string(dir.join("hlsm_gamg.csv")).unwrap();
    let iterations = |scene: &str, variant: &str| -> Vec<usize> {
        csv.lines()
            .filter(|l| l.starts_with(&format!("{scene},{variant},")))
            .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
            .collect()
    };
    for scene in ["cantilever", "beam", "plate_hole", "crack_plate"] {
        let its = iterations(scene, "default");
        assert_eq!(its.len(), 2, "{scene}: {csv}");
        let (lo, hi) = (its.iter().min().unwrap(), its.iter().max().unwrap());
        assert!(*hi as f64 <= 1.5 * *lo as f64, "{scene}: {its:?}");
    }
    // Unscaled, the cantilever's iterations grow from 1e3 to 1e4 particles; scaled not.
    let plain = iterations("cantilever", "no DOF scaling");
    let scaled = iterations("cantilever", "default");
    assert!(plain[1] > scaled[1] + 5, "{plain:?} against {scaled:?}");
    let presets = std::fs::read_to_string(dir.join("presets.csv")).unwrap();
    for preset in ["gamg", "hypre", "ml", "mumps", "jacobi"] {
        assert!(
            presets
                .lines()
                .any(|l| l.starts_with(&format!("hlsm,{preset},"))),
            "{preset}: {presets}"
        );
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("| rigid modes only"), "{report}");
}

#[test]
fn a_study_that_fails_leaves_no_folder_it_made() {
    // A solver that stops short of a solution: the first solve is an error.
    let dir = scratch_out("study-failing");
    let fail = || {
        let d = dir.to_str().unwrap();
        let args = [
            "study",
            "paper",
            "--quick",
            "--out",
            d,
            "-ksp_type",
            "preonly",
            "-pc_type",
            "jacobi",
        ];
        let out = hlsm(2, &args);
        assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    };
    fail();
    assert!(!dir.exists(), "left {}", dir.display());
    // Into a folder that holds an earlier run's report: the report goes, as it would
    // stand for this run's.
    std::fs::create_dir_all(&*dir).unwrap();
    std::fs::write(
        dir.join("report.md"),
        "# Study `paper`\nPETSc options: none\n",
    )
    .unwrap();
    fail();
    assert!(dir.exists(), "a folder the run did not make is left");
    assert!(
        !dir.join("report.md").exists(),
        "the earlier report is left"
    );
}
