//! Fracture runs: a bar in tension against its closed form, rank independence,
//! restart, fragments, and the re-solve path's pattern.
mod common;
use common::*;
use hlsm_par::fracture::summary::{FractureRun, FractureSummary};
use std::path::{Path, PathBuf};

fn fracture_summary(file: &Path) -> FractureSummary {
    let s = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

/// Asserts that runs `a` and `b` (`what` tells them apart) break the same units in the
/// same order at the same points, and that their loads agree to the solver's tolerance.
fn assert_same_breakings(a: &FractureRun, b: &FractureRun, what: &str) {
    assert_eq!(a.broken.unit, b.broken.unit, "{}: {what}", a.method);
    // Where each broke, as the rank that measured it told the others.
    assert_eq!(
        (&a.broken.x, &a.broken.y),
        (&b.broken.x, &b.broken.y),
        "{}: {what}",
        a.method
    );
    let d = rel_diff(&a.curve.load, &b.curve.load);
    assert!(d < 1e-6, "{}: {what}: loads differ by {d:e}", a.method);
}

fn run_of<'a>(s: &'a FractureSummary, method: &str) -> &'a FractureRun {
    s.runs.iter().find(|r| r.method == method).unwrap()
}

/// A bar of equilateral triangles, `n` bonds long and `rows` rows high, with zig-zag
/// ends (no half cells: every bond has length 1) as a Gmsh file with the parts `left`
/// and `right` (the end particles).
fn zigzag_bar(n: usize, rows: usize) -> String {
    let h = 0.75f64.sqrt();
    let id = |i: usize, j: usize| j * (n + 1) + i + 1;
    let mut nodes = Vec::new();
    for j in 0..=rows {
        for i in 0..=n {
            nodes.push(((i as f64 + 0.5 * (j % 2) as f64), j as f64 * h));
        }
    }
    let mut tris = Vec::new();
    for j in 0..rows {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i, j + 1), id(i + 1, j + 1));
            if j % 2 == 0 {
                tris.extend([[a, b, c], [b, d, c]]);
            } else {
                tris.extend([[a, d, c], [a, b, d]]);
            }
        }
    }
    let ends = |i: usize| {
        (0..rows)
            .map(move |j| [id(i, j), id(i, j + 1)])
            .collect::<Vec<_>>()
    };
    let (left, right) = (ends(0), ends(n));
    let (w, hh) = (n as f64 + 0.5, rows as f64 * h);
    let mut s = format!(
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n3\n1 1 \"left\"\n1 2 \"right\"\n2 3 \"body\"\n$EndPhysicalNames\n$Entities\n0 2 1 0\n1 0 0 0 0 {hh} 0 1 1 0\n2 {w} 0 0 {w} {hh} 0 1 2 0\n1 0 0 0 {w} {hh} 0 1 3 0\n$EndEntities\n$Nodes\n1 {0} 1 {0}\n2 1 0 {0}\n",
        nodes.len()
    );
    for k in 1..=nodes.len() {
        s += &format!("{k}\n");
    }
    for (x, y) in &nodes {
        s += &format!("{x} {y} 0\n");
    }
    let total = left.len() + right.len() + tris.len();
    s += &format!("$EndNodes\n$Elements\n3 {total} 1 {total}\n");
    let mut t = 1;
    for (curve, edges) in [(1, &left), (2, &right)] {
        s += &format!("1 {curve} 1 {}\n", edges.len());
        for [a, b] in edges.iter() {
            s += &format!("{t} {a} {b}\n");
            t += 1;
        }
    }
    s += &format!("2 1 2 {}\n", tris.len());
    for [a, b, c] in &tris {
        s += &format!("{t} {a} {b} {c}\n");
        t += 1;
    }
    s + "$EndElements\n"
}

/// The bar's scene: both ends held to the exact uniaxial field `ux = p x / E` (so the
/// field is uniform and every bond along the bar has the same elongation), the load
/// measured at the right end; E = 1000, sigma_t = 1, p = 5 (5 x the strength at the end).
fn bar_scene(dir: &Path, strategy: &str, steps: usize) -> PathBuf {
    std::fs::write(dir.join("bar.msh"), zigzag_bar(20, 6)).unwrap();
    let toml = format!(
        r#"name = "bar"
[geometry]
shape = "gmsh"
file = "bar.msh"
[material]
E = 1000.0
nu = 0.2
plane = "stress"
tensile_strength = 1.0
[[fix]]
on = "left"
ux = {{ kind = "uniaxial_tension", p = 5.0 }}
[[fix]]
at = [0.0, 0.0]
uy = 0.0
[[fix]]
on = "right"
ux = {{ kind = "uniaxial_tension", p = 5.0 }}
[fracture]
steps = {steps}
strategy = "{strategy}"
load_on = "right"
"#
    );
    let path = dir.join("bar.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// sigma_t x the bar's cross-section (6 rows of height sqrt(3)/2, unit thickness).
fn bar_strength() -> f64 {
    6.0 * 0.75f64.sqrt()
}

#[test]
fn a_bar_in_tension_breaks_at_its_strength() {
    let dir = scratch("bar-event");
    let scene = bar_scene(&dir, "event", 1);
    let out = dir.join("out");
    hlsm_ok(
        1,
        &[
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--checkpoint-every",
            "1",
        ],
    );
    let s = fracture_summary(&out.join("bar_summary.json"));
    let strength = bar_strength();
    // fem and lsm: a uniform field, so every element (bond along the bar) reaches its
    // limit at once: the event's load is sigma_t x area to the solver tolerance.
    for m in ["fem", "lsm"] {
        let r = run_of(&s, m);
        let first = r.curve.load[1];
        assert!(
            (first - strength).abs() < 1e-6 * strength,
            "{m}: first break at {first}, expected {strength}"
        );
        assert_eq!(r.peak_load, first, "{m}: the first break is the peak");
        assert!((r.limit - if m == "fem" { 1.0 } else { 1e-3 }).abs() < 1e-12);
    }
    // ParaView plays an XDMF series sorted by time: an `event` run's time is the event,
    // as its deflection goes down after a breaking.
    for m in ["fem", "lsm", "hlsm"] {
        let xmf = std::fs::read_to_string(out.join(format!("bar_{m}_fracture.xmf"))).unwrap();
        let times: Vec<f64> = xmf
            .split("<Time Value=\"")
            .skip(1)
            .map(|t| t[..t.find('"').unwrap()].parse().unwrap())
            .collect();
        assert!(times.len() > 1, "{m}: {times:?}");
        assert!(times.windows(2).all(|w| w[0] < w[1]), "{m}: {times:?}");
    }
    // The summary lists every result file, and they are there.
    for r in &s.runs {
        assert_eq!(r.files.len(), 6, "{:?}", r.files);
        for f in &r.files {
            assert!(Path::new(f).is_file(), "{f}");
        }
    }
    // `event`: every solve after the first follows a breaking; none is scaled.
    for r in &s.runs {
        assert!(r.resolves > 0, "{}", r.method);
        assert_eq!(r.cost.after_break.solves, r.resolves, "{}", r.method);
        assert_eq!(r.cost.scaled_solves, 0, "{}", r.method);
    }
    // fem then carries nothing: the elements of a cross-section went together.
    let fem = run_of(&s, "fem");
    assert!(*fem.curve.load.last().unwrap() < 0.01 * fem.peak_load);
    // lsm keeps carrying after its bonds along the bar are gone: the diagonal pieces
    // couple the triangle's strain (README, Fracture). hlsm breaks early near the ends,
    // where its strain DOFs leave the uniform field (the boundary layer of issue 10).
    let lsm = run_of(&s, "lsm");
    let kept = *lsm.curve.load.last().unwrap() / lsm.peak_load;
    assert!(kept > 0.5, "lsm keeps {kept}");
    let hlsm = run_of(&s, "hlsm");
    // The measured values, for the README (`-- --nocapture`).
    eprintln!(
        "bar: lsm keeps {kept:.3} of its peak at the end, hlsm peaks at {:.3} of the strength",
        hlsm.peak_load / strength
    );
    assert!(
        hlsm.peak_load < 0.95 * strength && hlsm.peak_load > 0.7 * strength,
        "hlsm peak {} of {strength}",
        hlsm.peak_load
    );
    assert!(*hlsm.curve.load.last().unwrap() < 0.01 * hlsm.peak_load);
}

#[test]
fn load_steps_find_the_strength_to_the_step() {
    // 500 steps to 5 x the strength: a step is 1 % of it.
    let dir = scratch("bar-all");
    let scene = bar_scene(&dir, "all", 500);
    let out = dir.join("out");
    hlsm_ok(
        1,
        &[
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--method",
            "fem",
        ],
    );
    let r = fracture_summary(&out.join("bar_summary.json"))
        .runs
        .remove(0);
    let strength = bar_strength();
    assert!(
        r.peak_load <= strength * (1.0 + 1e-9) && r.peak_load > 0.98 * strength,
        "{} vs {strength}",
        r.peak_load
    );
    assert!(*r.curve.load.last().unwrap() < 0.01 * r.peak_load);
    assert!(r.steps < 500, "stops once nothing is carried");
    // The cut frees the right part (held only along x): reported, taken out, no failure.
    assert!(!r.fragments.is_empty());
    assert_eq!(r.cost.mallocs, 0, "re-solves reuse the first pattern");
}

fn three_point_bending(ranks: usize, out: &Path, extra: &[&str]) -> FractureSummary {
    let mut args = vec![
        "fracture_3pb",
        "--lattice-size",
        "16",
        "--steps",
        "40",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    hlsm_ok(ranks, &args);
    fracture_summary(&out.join("fracture_3pb_summary.json"))
}

/// The result files of `method`'s fracture_3pb run in `one` (1 rank) and `three` (3
/// ranks, each writing its block of the time series' rows, rank 0 the crack drawing of
/// the ranks' bonds joined): the same mesh, frames, pieces and drawing; displacements
/// within solver tolerance.
fn same_result_files(one: &Path, three: &Path, method: &str) {
    let stem = format!("fracture_3pb_{method}");
    let [a, b] =
        [one, three].map(|d| hdf5::File::open(d.join(format!("{stem}_fracture.h5"))).unwrap());
    for name in ["mesh/points", "results/curve", "results/broken_at"] {
        let [x, y] = [&a, &b].map(|f| f.dataset(name).unwrap().read_raw::<f64>().unwrap());
        let d = if name == "results/curve" {
            rel_diff(&x, &y)
        } else {
            (x != y) as u8 as f64
        };
        assert!(d < 1e-6, "{stem}: {name} differs on 3 ranks ({d:e})");
    }
    let [x, y] = [&a, &b].map(|f| {
        f.dataset("mesh/triangles")
            .unwrap()
            .read_raw::<i64>()
            .unwrap()
    });
    assert_eq!(x, y, "{stem}: mesh/triangles");
    let frames = a.group("frames").unwrap().member_names().unwrap();
    assert!(frames.len() >= 2, "{stem}: {frames:?}");
    assert_eq!(frames, b.group("frames").unwrap().member_names().unwrap());
    for name in &frames {
        for set in ["intact", "intact_pieces"] {
            let at = format!("frames/{name}/{set}");
            let [x, y] = [&a, &b].map(|f| f.dataset(&at).unwrap().read_raw::<u8>().unwrap());
            assert_eq!(x, y, "{stem}: {at}");
        }
        let at = format!("frames/{name}/displacement");
        let [x, y] = [&a, &b].map(|f| f.dataset(&at).unwrap().read_raw::<f64>().unwrap());
        assert!(rel_diff(&x, &y) < 1e-6, "{stem}: {at}");
    }
    let last = format!("frames/{}/intact_pieces", frames.last().unwrap());
    let pieces = a.dataset(&last).unwrap().read_raw::<u8>().unwrap();
    assert!(
        pieces.iter().any(|&c| c < 3),
        "{stem}: a broken piece in the last frame"
    );
    let png = |d: &Path| std::fs::read(d.join(format!("{stem}_crack.png"))).unwrap();
    assert!(
        png(one) == png(three),
        "{stem}: the crack drawing differs on 3 ranks"
    );
}

#[test]
fn three_point_bending_breaks_the_same_bonds_on_1_2_and_3_ranks() {
    let dir = scratch("3pb-ranks");
    let one = three_point_bending(1, &dir.join("1"), &[]);
    let two = three_point_bending(2, &dir.join("2"), &[]);
    // Each rank measures the units at its own particles: three ranks split the notch.
    let three = three_point_bending(3, &dir.join("3"), &[]);
    for (a, b) in one.runs.iter().zip(&three.runs) {
        assert_same_breakings(a, b, "3 ranks");
        assert_eq!(a.steps, b.steps, "{}: 3 ranks", a.method);
        same_result_files(&dir.join("1"), &dir.join("3"), &a.method);
        let mib = b.cost.peak_memory_mib;
        assert!(
            mib > 1.0 && mib < 1e5,
            "{}: peak memory {mib} MiB",
            a.method
        );
    }
    // By default the re-solves multiply with the block copy, taken again after each
    // update; the assembled matrix gives the same breakings.
    let aij = three_point_bending(2, &dir.join("aij"), &["-hlsm_block_operator", "false"]);
    for (a, b) in aij.runs.iter().zip(&two.runs) {
        assert_eq!(a.broken.unit, b.broken.unit, "{}: block operator", a.method);
        assert_eq!(
            (a.cost.operator.as_deref(), b.cost.operator.as_deref()),
            (Some("aij"), Some("block"))
        );
        let d = rel_diff(&a.curve.load, &b.curve.load);
        assert!(
            d < 1e-6,
            "{}: block operator: loads differ by {d:e}",
            a.method
        );
    }
    for (a, b) in one.runs.iter().zip(&two.runs) {
        assert_eq!(a.method, b.method);
        assert!(a.broken_pieces > 0, "{}: something breaks", a.method);
        assert_eq!(
            a.broken.unit, b.broken.unit,
            "{}: same units, same order",
            a.method
        );
        assert!(
            rel_diff(&a.curve.load, &b.curve.load) < 1e-6,
            "{}",
            a.method
        );
        assert_eq!(a.cost.mallocs, 0);
        // The split is recorded as for an elastic run.
        let p = b.partition.as_ref().expect("the partition");
        assert_eq!(
            (p.partitioner.as_str(), p.ordering.as_str()),
            ("geometric", "natural")
        );
        assert!(p.quality.edge_cut > 0 && a.partition.as_ref().unwrap().quality.edge_cut == 0);
        // `all`: the solves after a step's first follow a breaking; a step's first
        // only raises the load, and is the last solution scaled (the problem is linear
        // in the load): nothing solved.
        let within_steps: usize = a.step_log.iter().map(|l| l.resolves).sum();
        assert_eq!(a.cost.after_break.solves, within_steps, "{}", a.method);
        assert!(a.steps > 1, "{}", a.method);
        assert_eq!(a.cost.scaled_solves, a.steps - 1, "{}", a.method);
        for l in a.step_log.iter().skip(1).filter(|l| l.resolves == 0) {
            assert_eq!(l.iterations, 0, "{}: step {}", a.method, l.step);
        }
        // The beam-theory estimate 2 b h^2 sigma_t / (3 L) = 16.7 N, within 40 % on
        // this coarse lattice.
        assert!(
            (a.peak_load / 16.67 - 1.0).abs() < 0.4,
            "{}: {}",
            a.method,
            a.peak_load
        );
    }
    assert_eq!(one.runs.len(), 3);
}

#[test]
fn ranks_that_own_no_particle_take_part_in_a_fracture_run() {
    // 10 particles on 6 ranks: METIS leaves 4 ranks without a particle. Such a rank
    // has no solution of its own, and took its empty solution for "not solved yet" at
    // every solve (calling collectives the others did not: the run hung).
    let dir = scratch("fracture-empty-ranks");
    let scene = dir.join("square.toml");
    std::fs::write(
        &scene,
        r#"name = "square"
[geometry]
shape = "rectangle"
width = 100.0
height = 100.0
[lattice]
structure = "c"
size = 60.0
[material]
E = 1000.0
nu = 0.2
plane = "stress"
tensile_strength = 1.0
[[fix]]
on = "left"
ux = 0.0
[[fix]]
on = "bottom"
uy = 0.0
[[fix]]
on = "right"
ux = 0.5
[fracture]
steps = 5
strategy = "all"
"#,
    )
    .unwrap();
    let run = |ranks: usize, name: &str| {
        let out = dir.join(name);
        let said = hlsm_ok(
            ranks,
            &[
                scene.to_str().unwrap(),
                "--partitioner",
                "metis",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        (
            fracture_summary(&out.join("square_summary.json")),
            text(&said.stdout),
        )
    };
    let (one, _) = run(1, "1");
    let (six, said) = run(6, "6");
    assert!(said.contains("4 ranks own no particle"), "{said}");
    for (a, b) in one.runs.iter().zip(&six.runs) {
        assert!(a.broken_pieces > 0, "{}: something breaks", a.method);
        assert_same_breakings(a, b, "6 ranks");
    }
    assert_eq!(six.runs.len(), 3);
}

#[test]
fn a_uniform_field_at_the_strength_breaks_the_same_units_on_1_and_3_ranks() {
    // A strip pulled to twice the strain at the strength: every element (and bond)
    // reaches its limit exactly at step 10 of 20, where only rounding tells them apart.
    let dir = scratch("uniform-limit");
    let scene = dir.join("uniform.toml");
    std::fs::write(
        &scene,
        r#"name = "uniform"
[geometry]
shape = "rectangle"
width = 100.0
height = 20.0
[lattice]
structure = "c"
size = 5.0
[material]
E = 1000.0
nu = 0.25
plane = "stress"
tensile_strength = 1.0
[[fix]]
on = "left"
ux = 0.0
[[fix]]
at = [0.0, 0.0]
uy = 0.0
[[fix]]
on = "right"
ux = 0.2
[fracture]
steps = 20
"#,
    )
    .unwrap();
    let run = |ranks: usize, strategy: &str| {
        let out = dir.join(format!("{ranks}-{strategy}"));
        hlsm_ok(
            ranks,
            &[
                scene.to_str().unwrap(),
                "--method",
                "fem",
                "--strategy",
                strategy,
                "--out",
                out.to_str().unwrap(),
            ],
        );
        fracture_summary(&out.join("uniform_summary.json"))
    };
    for strategy in ["all", "critical"] {
        let (one, three) = (run(1, strategy), run(3, strategy));
        let (a, b) = (&one.runs[0], &three.runs[0]);
        assert_eq!(a.broken.unit, b.broken.unit, "{strategy}");
        assert_eq!(a.steps, b.steps, "{strategy}");
        let first = a.step_log.iter().find(|l| l.broken > 0).expect("a break");
        assert_eq!(
            first.step, 11,
            "{strategy}: nothing breaks at the strength itself"
        );
    }
}

#[test]
fn a_fracture_run_asked_to_view_the_finest_operator_multiplies_with_the_matrix() {
    // The block copy is the default, but PETSc cannot write it: the run falls back.
    let dir = scratch("3pb-view-mat");
    let file = dir.join("levels.bin");
    let viewer = format!("binary:{}", file.display());
    let s = three_point_bending(
        1,
        &dir.join("out"),
        &["--method", "hlsm", "-mg_levels_ksp_view_mat", &viewer],
    );
    assert_eq!(s.runs[0].cost.operator.as_deref(), Some("aij"));
    assert!(std::fs::metadata(&file).is_ok_and(|m| m.len() > 0));
}

#[test]
fn a_checkpoint_folder_another_run_writes_into_is_refused() {
    // Another run holds the folder's lock (this test stands in for it): a second run
    // into it removed the first one's files and overwrote its frames.
    let dir = scratch("3pb-locked");
    let ckpt = dir.join("fracture_3pb_lsm_checkpoint");
    std::fs::create_dir_all(&ckpt).unwrap();
    let held = std::fs::File::open(&ckpt).unwrap();
    held.try_lock().unwrap();
    let args = [
        "fracture_3pb",
        "--lattice-size",
        "16",
        "--steps",
        "20",
        "--method",
        "lsm",
        "--out",
        dir.to_str().unwrap(),
    ];
    let out = hlsm(2, &args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(
            "fracture_3pb_lsm_checkpoint: another run is writing its checkpoints into this folder"
        ),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&*dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        left,
        vec![std::ffi::OsString::from("fracture_3pb_lsm_checkpoint")]
    );
    // Once it ends, the folder is free again.
    drop(held);
    hlsm_ok(2, &args);
    assert!(ckpt.join("MANIFEST.json").is_file());
}

#[test]
fn a_run_stops_before_its_checkpoints_fill_the_disk() {
    // A reserve larger than any disk: the first checkpoint finds it nearly full.
    let dir = scratch("3pb-disk");
    let out = mpirun()
        .env("HLSM_PAR_DISK_RESERVE_MIB", "1000000000000")
        .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par"), "fracture_3pb"])
        .args(["--lattice-size", "16", "--steps", "20", "--method", "lsm"])
        .args(["--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("the disk is nearly full"), "{err}");
    // No checkpoint of this run exists to continue (one of another run may).
    assert!(err.contains("this run wrote none yet"), "{err}");
    assert_eq!(err.matches("nearly full").count(), 1, "printed once: {err}");
    let ckpt = dir.join("fracture_3pb_lsm_checkpoint");
    assert!(!ckpt.join("MANIFEST.json").exists());
    // The summary lists the run as failed, with the reason.
    let summary = json(&dir.join("fracture_3pb_summary.json"));
    assert_eq!(summary["runs"].as_array().unwrap().len(), 0);
    let reason = summary["failed"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("the disk is nearly full"), "{reason}");
    // A reserve that is no whole number is bad input, not the default.
    for (name, value, expect) in [
        (
            "HLSM_PAR_DISK_RESERVE_MIB",
            "1e8",
            "expected a whole number",
        ),
        (
            "HLSM_PAR_ABORT_AFTER_CHECKPOINT",
            "0",
            "expected a whole number",
        ),
        // It said "expected a whole number" of one.
        (
            "HLSM_PAR_DISK_RESERVE_MIB",
            "99999999999999999999",
            "a whole number past the largest",
        ),
    ] {
        let bad = dir.join("bad");
        let out = mpirun()
            .env(name, value)
            .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par"), "fracture_3pb"])
            .args(["--lattice-size", "16", "--steps", "20", "--method", "lsm"])
            .args(["--out", bad.to_str().unwrap()])
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("{name}={value}: {expect}")), "{err}");
        assert!(!bad.exists());
    }
}

/// fracture_3pb at 4 mm with `event` and `method`, run through on one rank, and killed
/// after checkpoint `abort` (one every `every` events) on `ranks[0]` ranks and resumed on
/// `ranks[1]`: both summaries.
fn event_run_and_resumed(
    method: &str,
    every: &str,
    abort: &str,
    ranks: [usize; 2],
) -> [FractureRun; 2] {
    let dir = scratch(&format!("3pb-resume-event-{method}"));
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    let args = [
        "fracture_3pb",
        "--lattice-size",
        "4",
        "--strategy",
        "event",
        "--method",
        method,
        "--checkpoint-every",
        every,
    ];
    let summary = |ranks: usize, out: &Path, extra: &[&str]| {
        hlsm_ok(
            ranks,
            &[&args[..], &["--out", out.to_str().unwrap()], extra].concat(),
        );
        fracture_summary(&out.join("fracture_3pb_summary.json"))
            .runs
            .remove(0)
    };
    let whole = summary(1, &full, &[]);
    let out = mpirun()
        .env("HLSM_PAR_ABORT_AFTER_CHECKPOINT", abort)
        .args(["-n", &ranks[0].to_string(), env!("CARGO_BIN_EXE_hlsm-par")])
        .args(args)
        .args(["--out", cut.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let ckpt = cut.join(format!("fracture_3pb_{method}_checkpoint"));
    let resumed = summary(ranks[1], &cut, &["--resume", ckpt.to_str().unwrap()]);
    assert!(resumed.resumed && !whole.resumed);
    assert_same_breakings(&whole, &resumed, "resumed");
    [whole, resumed]
}

/// hlsm `event` at 4 mm finds a mechanism before its first checkpoint (event 5) and
/// another after: the resumed run replays the first breaking by breaking and must pin
/// the same DOFs, also when the checkpoint was written on 2 ranks and is continued on 3
/// (each rank then learns the broken units from the ranks that measure them).
#[test]
fn a_resumed_event_run_pins_the_same_mechanisms() {
    let [a, b] = event_run_and_resumed("hlsm", "5", "1", [2, 3]);
    assert!(a.mechanisms.modes >= 2 && !a.mechanisms.pinned.is_empty());
    assert_eq!(a.mechanisms, b.mechanisms);
}

/// fem `event` at 4 mm deletes a support's corner element at event 1, which cuts the
/// beam loose; the next event's solve finds it. Killed between the two, the resumed
/// run must still report the fragments, at the same event.
#[test]
fn a_resumed_event_run_reports_the_fragments_of_its_last_breaking() {
    let [a, b] = event_run_and_resumed("fem", "1", "1", [1, 1]);
    assert!(!a.fragments.is_empty(), "the beam comes loose");
    assert_eq!(a.fragments, b.fragments);
    let last = |r: &FractureRun| r.step_log.last().map(|l| (l.step, l.fragments));
    assert_eq!(last(&a), last(&b));
}

#[test]
fn a_killed_run_resumed_equals_an_uninterrupted_one() {
    let dir = scratch("3pb-resume");
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    let args = ["--method", "hlsm", "--checkpoint-every", "5"];
    let whole = three_point_bending(1, &full, &args);
    // Stop hard after the second checkpoint (step 10).
    let out = mpirun()
        .env("HLSM_PAR_ABORT_AFTER_CHECKPOINT", "2")
        .args(["-n", "1", env!("CARGO_BIN_EXE_hlsm-par"), "fracture_3pb"])
        .args([
            "--lattice-size",
            "16",
            "--steps",
            "40",
            "--out",
            cut.to_str().unwrap(),
        ])
        .args(args)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(!cut.join("fracture_3pb_summary.json").exists());
    let ckpt = cut.join("fracture_3pb_hlsm_checkpoint");
    // Its log (standard output to a pipe, a pseudo-terminal for the rank under mpirun)
    // says where it continues from and shows the saved steps; a progress bar drawn to
    // nowhere swallowed both.
    let log = text(&out.stdout);
    assert!(
        log.contains(&format!(
            "a checkpoint every 5 steps into {0} (a run stopped before its end continues with --resume {0})",
            ckpt.display()
        )),
        "{log}"
    );
    assert!(
        log.contains("fracture_3pb hlsm: step 10: deflection "),
        "{log}"
    );
    let resumed = three_point_bending(
        1,
        &cut,
        &[&args[..], &["--resume", ckpt.to_str().unwrap()]].concat(),
    );
    let (a, b) = (&whole.runs[0], &resumed.runs[0]);
    assert!(b.resumed && !a.resumed);
    assert_eq!(a.broken.unit, b.broken.unit);
    // The mechanisms searched breaking by breaking, as the uninterrupted run did.
    assert_eq!(a.mechanisms, b.mechanisms);
    assert_eq!(a.curve.deflection, b.curve.deflection);
    assert!(rel_diff(&a.curve.load, &b.curve.load) < 1e-6);
    // The time series holds every saved frame, before and after the stop.
    let h5 = cut.join("fracture_3pb_hlsm_fracture.h5");
    let f = hdf5::File::open(&h5).unwrap();
    assert_eq!(f.group("frames").unwrap().member_names().unwrap().len(), 8);
    // The finished checkpoint continued once more: nothing is solved (and it says so,
    // not where a stopped run continues from), the results are the same, and no
    // operator is claimed for solves this process did not make.
    let again = dir.join("again");
    let ckpt_arg = ["--resume", ckpt.to_str().unwrap()];
    let out = hlsm_ok(
        1,
        &[
            &["fracture_3pb", "--lattice-size", "16", "--steps", "40"][..],
            &["--out", again.to_str().unwrap()],
            &args,
            &ckpt_arg,
        ]
        .concat(),
    );
    let log = text(&out.stdout);
    assert!(
        log.contains(&format!(
            "fracture_3pb hlsm: the checkpoint in {} is of a finished run: nothing is solved, its results are written again",
            ckpt.display()
        )) && !log.contains("a run stopped before its end"),
        "{log}"
    );
    let c = fracture_summary(&again.join("fracture_3pb_summary.json")).runs[0].clone();
    assert_eq!(
        (&c.broken.unit, &c.curve.load),
        (&b.broken.unit, &b.curve.load)
    );
    assert_eq!(c.cost.operator, None);
    assert!(b.cost.operator.is_some());
    // Another method's run, or the same with another material, cannot continue it.
    let refused = |extra: &[&str], out: &str, expect: &str| {
        let o = dir.join(out);
        let mut args = vec!["fracture_3pb", "--lattice-size", "16", "--steps", "40"];
        args.extend(extra);
        args.extend([
            "--out",
            o.to_str().unwrap(),
            "--resume",
            ckpt.to_str().unwrap(),
        ]);
        let r = hlsm(1, &args);
        assert_eq!(r.status.code(), Some(2), "{}", text(&r.stderr));
        assert!(text(&r.stderr).contains(expect), "{}", text(&r.stderr));
        assert!(!o.exists());
    };
    refused(
        &["--method", "lsm"],
        "other",
        "the checkpoint is of another run (scene fracture_3pb with hlsm): method hlsm there, lsm in this run; the method's layout",
    );
    refused(
        &["--method", "hlsm", "--young", "5000"],
        "stiffer",
        "(scene fracture_3pb with hlsm): the method's layout and sub springs, material, calibration, loads or supports",
    );
    // Only what differs is named.
    refused(
        &["--method", "hlsm", "--strategy", "critical"],
        "critical",
        "(scene fracture_3pb with hlsm): strategy all there, critical in this run\n",
    );
    refused(
        &[
            "--method",
            "hlsm",
            "--calibration",
            "triangle",
            "--allow-spurious-modes",
        ],
        "fitted",
        "material, calibration, loads or supports",
    );
}

#[test]
fn negative_shear_springs_shatter_the_specimen_without_a_long_search() {
    // hlsm at nu = 0.45 in plane strain (ks < 0: MUMPS): the first breakings cascade
    // through the lattice. The mechanism search took every fragment's free motions and
    // every negative eigenvalue for mechanisms: 51 s on one rank for this lattice of
    // size 16 in 40 steps, more than 400 s for the scene's own in 10 (the hang limit of
    // the test is 120 s).
    let dir = scratch("fracture-negative-ks");
    let s = three_point_bending(
        2,
        &dir,
        &["--method", "hlsm", "--plane", "strain", "--nu", "0.45"],
    );
    let run = run_of(&s, "hlsm");
    assert!(run.broken_pieces > 0 && !run.fragments.is_empty());
    assert!(run.steps < 40, "{} steps", run.steps);
}

/// A saved frame shows the point of the curve its step logs: at the loaded particle its
/// displacement is the frame's deflection. An `event` solve is at the full prescribed
/// displacement and scaled to the event; the frames held the unscaled field (uy -0.5 in
/// every frame whose deflection was 0.17-0.34).
#[test]
fn every_frame_shows_the_deflection_it_is_saved_at() {
    let dir = scratch("3pb-frames");
    for strategy in ["event", "all"] {
        let out = dir.join(strategy);
        let mut args = vec!["fracture_3pb", "--lattice-size", "16", "--method", "fem"];
        args.extend(["--strategy", strategy, "--checkpoint-every", "2", "--out"]);
        args.push(out.to_str().unwrap());
        if strategy == "all" {
            args.extend(["--steps", "40"]);
        }
        hlsm_ok(2, &args);
        let f = hdf5::File::open(out.join("fracture_3pb_fem_fracture.h5")).unwrap();
        let points = f.dataset("mesh/points").unwrap().read_2d::<f64>().unwrap();
        let loaded = (0..points.nrows())
            .find(|&k| points[[k, 0]] == 200.0 && points[[k, 1]] == 100.0)
            .expect("the loaded particle");
        let frames = f.group("frames").unwrap();
        let names = frames.member_names().unwrap();
        assert!(names.len() >= 3, "{strategy}: {names:?}");
        let mut below_full = 0;
        for name in names {
            let g = frames.group(&name).unwrap();
            let deflection = g.attr("deflection").unwrap().read_scalar::<f64>().unwrap();
            // The step is a whole number stored as one, the group's name.
            let step = g.attr("step").unwrap();
            assert!(step.dtype().unwrap().is::<i64>(), "{strategy} frame {name}");
            assert_eq!(
                step.read_scalar::<i64>().unwrap(),
                name.parse::<i64>().unwrap()
            );
            let u = g.dataset("displacement").unwrap().read_2d::<f64>().unwrap();
            assert!(u.column(2).iter().all(|&z| z == 0.0), "uz = 0");
            let uy = u[[loaded, 1]];
            assert!(
                (uy + deflection).abs() <= 1e-9 * deflection.abs().max(1e-3),
                "{strategy} frame {name}: uy {uy} at deflection {deflection}"
            );
            below_full += usize::from(deflection < 0.499);
        }
        assert!(
            below_full > 0,
            "{strategy}: frames before the full deflection"
        );
    }
}

/// A new run's first checkpoint replaces the checkpoint of the run before it, and with
/// it that run's results: killed after it, the new run left the old run's finished
/// results beside its own checkpoint, as if they were its.
#[test]
fn a_new_run_killed_leaves_no_results_of_the_run_before() {
    let dir = scratch("3pb-stale");
    let out = dir.to_str().unwrap();
    let base = [
        "fracture_3pb",
        "--lattice-size",
        "16",
        "--method",
        "lsm",
        "--out",
        out,
    ];
    hlsm_ok(1, &[&base[..], &["--steps", "10"]].concat());
    let old = [
        "fracture_3pb_lsm_fracture.h5",
        "fracture_3pb_lsm_fracture.xmf",
        "fracture_3pb_lsm_crack.png",
        "fracture_3pb_lsm_load.png",
        "fracture_3pb_lsm_load.svg",
        "fracture_3pb_lsm_load.csv",
    ];
    assert!(old.iter().all(|f| dir.join(f).is_file()));
    let killed = mpirun()
        .env("HLSM_PAR_ABORT_AFTER_CHECKPOINT", "1")
        .args(["-n", "1", env!("CARGO_BIN_EXE_hlsm-par")])
        .args(base)
        .args(["--steps", "20", "--checkpoint-every", "5"])
        .output()
        .unwrap();
    assert_eq!(killed.status.code(), Some(3), "{}", text(&killed.stderr));
    for f in old {
        assert!(!dir.join(f).exists(), "{f} of the run before is left");
    }
    let ckpt = dir.join("fracture_3pb_lsm_checkpoint");
    assert!(ckpt.join("MANIFEST.json").is_file());
    // It continues as its own run.
    let resumed = hlsm_ok(
        1,
        &[
            &base[..],
            &["--steps", "20", "--resume", ckpt.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(text(&resumed.stdout).contains("step 20:"));
    assert!(old.iter().all(|f| dir.join(f).is_file()));
}

/// fem `all` at 8 mm cuts fragments loose at step 32 and goes on to step 40: killed after
/// its checkpoint at step 33 and resumed, the run reports none of those fragments again
/// (the resumed run said each came loose once more), and the same fragments in all.
#[test]
fn a_resumed_run_does_not_report_the_fragments_again() {
    let dir = scratch("3pb-fragments-once");
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    let args = [
        "fracture_3pb",
        "--lattice-size",
        "8",
        "--method",
        "fem",
        "--steps",
        "40",
        "--checkpoint-every",
        "11",
    ];
    let run = |out: &Path, extra: &[&str]| {
        let log = text(
            &hlsm_ok(
                1,
                &[&args[..], &["--out", out.to_str().unwrap()], extra].concat(),
            )
            .stdout,
        );
        let summary = fracture_summary(&out.join("fracture_3pb_summary.json"));
        (summary.runs[0].fragments.clone(), log)
    };
    let (whole, _) = run(&full, &[]);
    assert!(whole.iter().any(|f| f.step <= 33), "{whole:?}");
    let killed = mpirun()
        .env("HLSM_PAR_ABORT_AFTER_CHECKPOINT", "3")
        .args(["-n", "1", env!("CARGO_BIN_EXE_hlsm-par")])
        .args(args)
        .args(["--out", cut.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(killed.status.code(), Some(3), "{}", text(&killed.stderr));
    let ckpt = cut.join("fracture_3pb_fem_checkpoint");
    let (resumed, log) = run(&cut, &["--resume", ckpt.to_str().unwrap()]);
    assert_eq!(whole, resumed);
    for line in log.lines().filter(|l| l.contains("came loose")) {
        let step: usize = line
            .split("step ")
            .nth(1)
            .unwrap()
            .split(':')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(step > 33, "reported again: {line}");
    }
}

#[test]
fn a_specimen_in_other_units_breaks_the_same_units_at_loads_in_proportion() {
    // E = 1e43 MPa with the strength times the same: nothing in a fracture run may
    // depend on the unit (its re-solves keep the power of two the first solve scaled
    // the system by, for the preconditioner they reuse).
    let dir = scratch("fracture-units");
    let text = std::fs::read_to_string("meshes/fracture_3pb.toml").unwrap();
    let run = |factor: f64| {
        let mut scene = text.clone();
        for (old, value) in [("E = 1000.0", 1000.0), ("tensile_strength = 1.0", 1.0)] {
            assert!(scene.contains(old), "{old}");
            let key = old.split(" = ").next().unwrap();
            scene = scene.replace(old, &format!("{key} = {:e}", value * factor));
        }
        let file = dir.join(format!("bend_{factor:e}.toml"));
        std::fs::write(&file, scene).unwrap();
        let out = dir.join(format!("out_{factor:e}"));
        let args = [
            "--lattice-size",
            "16",
            "--steps",
            "20",
            "--out",
            out.to_str().unwrap(),
        ];
        hlsm_ok(1, &[&[file.to_str().unwrap()][..], &args].concat());
        fracture_summary(&out.join("fracture_3pb_summary.json"))
    };
    let (unit, far) = (run(1.0), run(1e40));
    for u in &unit.runs {
        let f = run_of(&far, &u.method);
        assert_eq!(f.broken_pieces, u.broken_pieces, "{}", u.method);
        let ratio = f.peak_load / u.peak_load / 1e40;
        assert!((ratio - 1.0).abs() < 1e-6, "{}: {ratio}", u.method);
    }
    assert!(unit.runs.iter().all(|r| r.broken_pieces > 0));
}

/// The checkpoint in `ckpt` with its state's broken units replaced by `order`, signed
/// again in its manifest (a forgery its checksums cannot find).
fn forge_broken_units(ckpt: &Path, order: &[u64]) {
    forge_state(ckpt, |s| s["state"]["order"] = serde_json::json!(order));
}

/// Edits the checkpoint's state file (identity, state, frames) with `edit` and signs it
/// again in the manifest.
fn forge_state(ckpt: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let manifest = ckpt.join("MANIFEST.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    let state = m["state"].as_str().unwrap().to_string();
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join(&state)).unwrap()).unwrap();
    edit(&mut s);
    let bytes = serde_json::to_vec(&s).unwrap();
    std::fs::write(ckpt.join(&state), &bytes).unwrap();
    let file = m["files"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|f| f["name"] == state.as_str())
        .unwrap();
    file["bytes"] = serde_json::json!(bytes.len());
    file["fnv64"] = serde_json::json!(hlsm_par::fnv::Fnv::of(&bytes));
    std::fs::write(&manifest, serde_json::to_vec_pretty(&m).unwrap()).unwrap();
}

#[test]
fn a_checkpoint_whose_broken_units_are_not_this_lattices_is_refused() {
    let dir = scratch("3pb-forged-units");
    let run = dir.join("run");
    let args = ["fracture_3pb", "--lattice-size", "16", "--steps", "40"];
    let method = ["--method", "lsm"];
    hlsm_ok(
        2,
        &[&args[..], &method, &["--out", run.to_str().unwrap()]].concat(),
    );
    let ckpt = run.join("fracture_3pb_lsm_checkpoint");
    let s = fracture_summary(&run.join("fracture_3pb_summary.json"));
    let (first, units) = (s.runs[0].broken.unit[0] as u64, s.runs[0].unit_count);
    let resume = |out: &Path| {
        let from = [
            "--resume",
            ckpt.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        hlsm(2, &[&args[..], &method, &from].concat())
    };
    for (order, says) in [
        (
            vec![first, first],
            format!("broken unit {first} is not one of the"),
        ),
        (
            vec![units as u64],
            format!("broken unit {units} is not one of the {units} units"),
        ),
    ] {
        forge_broken_units(&ckpt, &order);
        let out = dir.join(format!("resumed-{}", order[1 % order.len()]));
        let r = resume(&out);
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains(&says) && err.contains("listed twice"), "{err}");
        assert!(!out.join("fracture_3pb_lsm_fracture.h5").exists(), "{err}");
    }
    // A fragment larger than the lattice, re-signed: it went into the summary.
    forge_broken_units(
        &ckpt,
        &s.runs[0]
            .broken
            .unit
            .iter()
            .map(|&u| u as u64)
            .collect::<Vec<_>>(),
    );
    let particles = s.runs[0].particles;
    forge_state(&ckpt, |st| {
        st["state"]["fragments"] =
            serde_json::json!([{"step": 1, "particles": 1_000_000_000u64, "at": [0.0, 0.0]}]);
    });
    let r = resume(&dir.join("resumed-fragment"));
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "a fragment of 1000000000 particles, not a part of this lattice's {particles}"
        )),
        "{err}"
    );
    // Frames that are not the steps' (dropped, or moved off the log's point): the result
    // kept fewer frames, or other points, without a word.
    let mut frames = serde_json::Value::Null;
    forge_state(&ckpt, |st| {
        frames = st["frames"].clone();
        st["state"]["fragments"] = serde_json::json!([]);
    });
    for (edit, says) in [
        (
            serde_json::json!([]),
            "the frames' steps [] do not end at the".to_string(),
        ),
        (
            {
                let mut f = frames.clone();
                f[0]["step"] = serde_json::json!(5);
                f
            },
            format!(
                "frame '{}' is named for another step than its 5",
                frames[0]["file"].as_str().unwrap()
            ),
        ),
        (
            {
                let mut f = frames.clone();
                f[0]["load"] = serde_json::json!(123.0);
                f
            },
            format!(
                "frame '{}' shows another point than the step log's",
                frames[0]["file"].as_str().unwrap()
            ),
        ),
    ] {
        forge_state(&ckpt, |st| st["frames"] = edit);
        let r = resume(&dir.join("resumed-frames"));
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains(&says), "{err}");
    }
}
