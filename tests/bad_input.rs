//! Bad input: a one-line message, exit code 2, and no output written.
mod common;
use common::*;

fn rejected(name: &str, args: &[&str], expect: &str) {
    let dir = scratch_out(name);
    let mut all: Vec<&str> = args.to_vec();
    let d = dir.to_str().unwrap().to_string();
    all.extend(["--out", &d]);
    let out = hlsm(2, &all);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(expect),
        "{args:?}: expected '{expect}' in: {err}"
    );
    assert_eq!(
        err.lines().filter(|l| l.contains(expect)).count(),
        1,
        "printed once: {err}"
    );
    assert!(!dir.exists(), "{args:?} wrote {}", dir.display());
}

/// The default beam solved with fem at lattice size 2 on 2 ranks into `dir`, with the
/// options `extra`.
fn small_fem(dir: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "--lattice-size",
        "2",
        "--method",
        "fem",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend(extra);
    hlsm(2, &args)
}

#[test]
fn poisson_ratio_out_of_range() {
    rejected("nu1", &["--nu", "0.5"], "--nu 0.5");
    rejected("nu2", &["--nu", "-1"], "--nu -1");
}

#[test]
fn young_modulus_not_positive() {
    rejected("e0", &["--young", "0"], "--young 0");
    rejected("e1", &["--young", "-3"], "--young -3");
}

#[test]
fn a_lattice_past_the_machine_memory_is_refused_whatever_the_particle_limit() {
    // Every rank builds the whole lattice before the split: 4e10 particles were killed
    // by the system (signal 9) with the limit raised.
    rejected(
        "mem1",
        &[
            "--lattice-size",
            "0.0001",
            "--max-particles",
            "18446744073709551615",
        ],
        "more than this machine's",
    );
    // A built-in scene's error says it is built in: no meshes/beam.toml need be there.
    rejected(
        "mem2",
        &["--max-particles", "10"],
        "beam (the built-in meshes/beam.toml:13): lattice.size 1",
    );
}

#[test]
fn loads_that_do_no_work_are_bad_input() {
    // A zero force: every method solved for a zero field and reported 100 % errors.
    let dir = scratch("zero-load");
    let text = std::fs::read_to_string("meshes/beam.toml").unwrap();
    let old = "force = [0.0, -2000.0]";
    assert!(text.contains(old));
    let scene = dir.join("zero.toml");
    std::fs::write(&scene, text.replace(old, "force = [0.0, 0.0]")).unwrap();
    rejected(
        "zero1",
        &[scene.to_str().unwrap()],
        &format!("{}: the loads do no work", scene.display()),
    );
}

#[test]
fn lattice_size_not_positive_or_larger_than_the_body() {
    rejected("l0", &["--lattice-size", "0"], "--lattice-size 0");
    rejected("l1", &["--lattice-size", "-2"], "--lattice-size -2");
    rejected("l2", &["--lattice-size", "7"], "larger than the body");
}

#[test]
fn unknown_flag_or_value() {
    rejected("f0", &["--methd", "fem"], "unexpected argument '--methd'");
    rejected("f1", &["--method", "xfem"], "'xfem'");
    rejected("f2", &["--layout", "e"], "invalid value 'e' for '--layout");
    // What the argument takes, on the one line.
    rejected(
        "f2m",
        &["--method", "bogus"],
        "for '--method <METHOD>' [possible values: fem, lsm, hlsm, all, auto]",
    );
    rejected(
        "f2s",
        &["study", "nosuch"],
        "invalid value 'nosuch' for '[NAME]' [possible values: paper, convergence,",
    );
    rejected("f3", &["stray"], "no scene 'stray'");
    rejected("f4", &["beam", "extra"], "unexpected argument 'extra'");
    // clap lists what is missing below its first line: the list is kept on the one line.
    rejected(
        "f4b",
        &["study"],
        "the following required arguments were not provided: <NAME> (see --help)",
    );
    rejected(
        "f5",
        &["--partitioner", "parmetis"],
        "invalid value 'parmetis' for '--partitioner",
    );
    // A partitioning type PETSc does not know: bad input naming the option (exit 1 before).
    rejected(
        "f5p",
        &[
            "--lattice-size",
            "2",
            "--partitioner",
            "ptscotch",
            "-mat_partitioning_type",
            "bogus",
        ],
        "--partitioner ptscotch: PETSc refused the partitioning options -mat_partitioning_type bogus:",
    );
    // An imbalance PETSc refuses was blamed on -mat_partitioning_type, not given.
    rejected(
        "f5q",
        &[
            "--lattice-size",
            "2",
            "--partitioner",
            "ptscotch",
            "-mat_partitioning_ptscotch_imbalance",
            "5",
        ],
        "--partitioner ptscotch: PETSc refused the partitioning options -mat_partitioning_ptscotch_imbalance 5:",
    );
}

#[test]
fn help_explains_both_kinds_of_options() {
    let out = hlsm_ok(1, &["--help"]);
    let s = text(&out.stdout);
    assert!(s.contains("--lattice-size") && s.contains("-pc_factor_mat_solver_type mumps"));
}

fn scene_file(name: &str, text: &str) -> ScratchFile {
    scratch(name).file(&format!("{name}.toml"), text)
}

const SCENE: &str = "[geometry]\nshape = \"rectangle\"\nwidth = 10.0\nheight = 2.0\n[lattice]\nsize = 1.0\n[material]\nE = 1.0\nnu = 0.3\n[[fix]]\non = \"left\"\nux = 0.0\nuy = 0.0\n[[load]]\non = \"right\"\ntraction = [0.0, -1.0]\n";

#[test]
fn scene_file_errors_name_the_file_and_key() {
    let p = scene_file(
        "unknown_key",
        &SCENE.replace("size = 1.0", "size = 1.0\ncolour = 3"),
    );
    rejected("sk", &[p.to_str().unwrap()], "unknown_key.toml:7");
    let p = scene_file(
        "bad_part",
        &SCENE.replace("on = \"right\"", "on = \"east\""),
    );
    rejected(
        "sp",
        &[p.to_str().unwrap()],
        "load[0].on: no boundary part 'east'",
    );
    // A whole-field reference that gives one displacement component: its body error
    // was refused as an overflow of its load or sizes.
    let p = scene_file(
        "partial_reference",
        &format!("reference = {{ kind = \"griffith_crack\", a = 1.0, p = 1.0 }}\n{SCENE}"),
    );
    rejected(
        "spr",
        &[p.to_str().unwrap()],
        "reference: this kind of closed form does not give both displacement components",
    );
    let p = scene_file(
        "free_body",
        &SCENE.replace("ux = 0.0\nuy = 0.0", "uy = 0.0"),
    );
    rejected(
        "sf",
        &[p.to_str().unwrap()],
        "not constrained against rigid motion",
    );
    // Inside [geometry], whose `shape` picks the keys, serde blames the table: the
    // message names the key all the same.
    for (tag, from, to, expect) in [
        (
            "g1",
            "width = 10.0",
            "width = \"ten\"",
            "g1-scene.toml:3: geometry.width: invalid type: string \"ten\"",
        ),
        (
            "g2",
            "height = 2.0",
            "height = 2.0\norigin = [0.0, 0.0, 0.0]",
            "g2-scene.toml:5: geometry.origin: invalid length 3",
        ),
    ] {
        let p = scene_file(&format!("{tag}-scene"), &SCENE.replace(from, to));
        rejected(tag, &[p.to_str().unwrap()], expect);
    }
    let p = scene_file("big_lattice", &SCENE.replace("size = 1.0", "size = 3.0"));
    rejected("sl", &[p.to_str().unwrap()], "larger than the body");
    rejected("sm", &["meshes/nowhere.toml"], "meshes/nowhere.toml");
}

/// The base scene of the hostile-input review: a 10 x 5 rectangle at size 0.5, left
/// `ux = 0`, bottom `uy = 0`, a traction on the right.
const HOSTILE: &str = "[geometry]\nshape = \"rectangle\"\nwidth = 10.0\nheight = 5.0\n[lattice]\nsize = 0.5\n[material]\nE = 1e9\nnu = 0.2\n[[fix]]\non = \"left\"\nux = 0.0\n[[fix]]\non = \"bottom\"\nuy = 0.0\n[[load]]\non = \"right\"\ntraction = [1e6, 0.0]\n";

fn hostile(name: &str, from: &str, to: &str) -> ScratchFile {
    assert!(HOSTILE.contains(from), "{from}");
    scene_file(name, &HOSTILE.replacen(from, to, 1))
}

#[test]
fn more_ranks_than_particles_stop_every_rank_without_a_hang() {
    let p = scene_file(
        "tiny",
        &HOSTILE
            .replace("width = 10.0\nheight = 5.0", "width = 1.0\nheight = 1.0")
            .replace("size = 0.5", "size = 1.0"),
    );
    let dir = scratch_out("tiny-out");
    let out = hlsm(12, &[p.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot be split over 12 ranks"), "{err}");
    assert!(!dir.exists());
}

#[test]
fn an_input_error_on_one_rank_only_ends_every_rank_and_is_printed() {
    let (a, b) = (scratch("one-rank-a"), scratch("one-rank-b"));
    std::fs::write(a.join("s.toml"), HOSTILE).unwrap();
    let exe = env!("CARGO_BIN_EXE_hlsm-par");
    let out = mpirun()
        .args(["-n", "1", "-wdir"])
        .arg(&a)
        .args([exe, "s.toml", "--out", "o", ":", "-n", "1", "-wdir"])
        .arg(&b)
        .args([exe, "s.toml", "--out", "o"])
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("[rank 1]") && err.contains("s.toml"), "{err}");
    assert!(!a.join("o").exists() && !b.join("o").exists());
}

#[test]
fn a_scene_name_cannot_leave_the_output_folder() {
    for (tag, name) in [
        ("n1", "../../escaped"),
        ("n2", "/tmp/escaped"),
        ("n3", "a/b"),
    ] {
        let p = scene_file(tag, &format!("name = \"{name}\"\n{HOSTILE}"));
        rejected(&format!("{tag}-run"), &[&p.to_string_lossy()], "name: '");
    }
    // Control characters are shown escaped: the message stays one line and rings no bell.
    let p = scene_file("n4", &format!("name = \"a\\nb\\u0007\"\n{HOSTILE}"));
    rejected(
        "n4-run",
        &[&p.to_string_lossy()],
        "name: 'a\\nb\\u{7}' must be",
    );
}

#[test]
fn contradictory_supports_are_refused_and_equal_ones_merged() {
    let p = hostile(
        "contradict",
        "on = \"bottom\"\nuy = 0.0\n",
        "on = \"bottom\"\nuy = 0.0\n[[fix]]\non = \"bottom\"\nuy = 1.0\n",
    );
    rejected(
        "contradict-run",
        &[p.to_str().unwrap()],
        "fix[2].uy = 1 contradicts fix[1].uy = 0",
    );
    let dir = scratch("merged");
    let p = hostile(
        "merged",
        "on = \"bottom\"\nuy = 0.0\n",
        "on = \"bottom\"\nuy = 0.0\n[[fix]]\non = \"bottom\"\nuy = 0.0\n",
    );
    hlsm_ok(
        1,
        &[
            p.to_str().unwrap(),
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
}

#[test]
fn huge_lattices_and_endless_files_are_refused_before_allocating() {
    let p = hostile("huge", "size = 0.5", "size = 0.5");
    rejected(
        "h1",
        &[p.to_str().unwrap(), "--lattice-size", "1e-9"],
        "more than the limit 4000000 (about 2.0e14 GB for hlsm on one rank;",
    );
    rejected(
        "h2",
        &[p.to_str().unwrap(), "--lattice-size", "1e-20"],
        "more than the limit",
    );
    rejected(
        "h3",
        &[
            p.to_str().unwrap(),
            "--lattice-size",
            "0.1",
            "--max-particles",
            "1000",
        ],
        "more than the limit 1000",
    );
    let zero = scratch("zero");
    let link = zero.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    rejected("h4", &[link.to_str().unwrap()], "not a regular file");
    // Gmsh: a node count past the limit, a NaN coordinate.
    let dir = scratch("gmsh-bad");
    let msh = std::fs::read_to_string("meshes/plate_gmsh.msh").unwrap();
    let scene = std::fs::read_to_string("meshes/plate_gmsh.toml").unwrap();
    std::fs::write(
        dir.join("big.msh"),
        msh.replacen("$Nodes\n1 45 1 45", "$Nodes\n1 4500000000 1 4500000000", 1),
    )
    .unwrap();
    let big = dir.join("big.toml");
    std::fs::write(&big, scene.replace("plate_gmsh.msh", "big.msh")).unwrap();
    rejected("h5", &[big.to_str().unwrap()], "more than the limit");
    // The first coordinate line comes after the 45 node tags of the single block.
    let start = msh.lines().position(|l| l == "$Nodes").unwrap() + 3 + 45;
    let nan: Vec<String> = msh
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == start {
                format!("nan {}", l.split_once(' ').unwrap().1)
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(dir.join("nan.msh"), nan.join("\n") + "\n").unwrap();
    let nan_scene = dir.join("nan.toml");
    std::fs::write(&nan_scene, scene.replace("plate_gmsh.msh", "nan.msh")).unwrap();
    rejected("h6", &[nan_scene.to_str().unwrap()], "not a finite number");
}

#[test]
fn non_finite_loads_and_supports_are_bad_input_naming_the_key() {
    let p = hostile("nan-t", "traction = [1e6, 0.0]", "traction = [nan, 0.0]");
    rejected("t1", &[p.to_str().unwrap()], "load[0].traction");
    let p = hostile(
        "inf-f",
        "on = \"right\"\ntraction = [1e6, 0.0]",
        "at = [10.0, 5.0]\nforce = [inf, 0.0]",
    );
    rejected("t2", &[p.to_str().unwrap()], "load[0].force");
    let p = hostile("nan-u", "ux = 0.0", "ux = nan");
    rejected("t3", &[p.to_str().unwrap()], "fix[0].ux");
    // A subnormal traction became a zero load: 0 iterations, a zero field, exit 0.
    let p = hostile(
        "subnormal-t",
        "traction = [1e6, 0.0]",
        "traction = [1e-320, 0.0]",
    );
    rejected("t4", &[p.to_str().unwrap()], "load[0].traction");
    let p = hostile("tiny-u", "ux = 0.0", "ux = 1e-101");
    rejected(
        "t5",
        &[p.to_str().unwrap()],
        "fix[0].ux: 1e-101 is not 0 or",
    );
}

#[test]
fn unclear_messages_are_clear() {
    let holes = HOSTILE.replace(
        "shape = \"rectangle\"\nwidth = 10.0\nheight = 5.0",
        "shape = \"polygon\"\nouter = [[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]]\nnames = [\"bottom\", \"right\", \"top\", \"left\"]\nholes = [[[2.0, 1.0], [8.0, 1.0], [8.0, 4.0], [2.0, 4.0]], [[3.0, 2.0], [4.0, 2.0], [4.0, 3.0], [3.0, 3.0]]]",
    );
    let p = scene_file("nested", &holes);
    rejected("m1", &[p.to_str().unwrap()], "hole 1 lies inside hole 0");
    let inf = holes.replace(
        "[10.0, 5.0], [0.0, 5.0]]\nnames",
        "[1e300, 5.0], [0.0, 5.0]]\nnames",
    );
    let p = scene_file("inf-vertex", &inf);
    rejected("m2", &[p.to_str().unwrap()], "geometry.outer[2]");
    let p = hostile(
        "nan-origin",
        "height = 5.0",
        "height = 5.0\norigin = [nan, 0.0]",
    );
    rejected("m3", &[p.to_str().unwrap()], "geometry.origin");
    let drawings = scratch("png");
    let png = drawings.join("drawing");
    let out = hlsm(2, &["mesh", "beam", "--png", png.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("ending in .png"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        std::fs::read_dir(png.parent().unwrap()).unwrap().count(),
        0,
        "nothing written"
    );
    rejected("m5", &["--young", "1e300"], "--young 1e300");
    let text = format!("{HOSTILE}[defaults]\npetsc = [\"ksp_type\", \"cg\"]\n");
    let p = scene_file("petsc-dash", &text);
    rejected("m6", &[p.to_str().unwrap()], "defaults.petsc: 'ksp_type'");
    let p = hostile("key-line", "nu = 0.2", "nu = 0.2\nshear = 1.0");
    rejected(
        "m7",
        &[p.to_str().unwrap()],
        "key-line.toml:10: material.shear: unknown field `shear`",
    );
    rejected("m8", &["beam", "--scene", "cantilever"], "given twice");
}

#[test]
fn an_unwritable_summary_path_is_found_before_solving() {
    let dir = scratch("json-missing");
    let json = dir.join("no/such/folder/s.json");
    let out = hlsm(
        2,
        &[
            "--out",
            dir.join("out").to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--json") && err.contains("does not exist"),
        "{err}"
    );
    assert!(!dir.join("out").exists(), "nothing written");
}

const FRACTURE_BAR: &str = r#"
name = "fbar"
[geometry]
shape = "rectangle"
width = 10.0
height = 2.0
[lattice]
size = 1.0
[material]
E = 1000.0
nu = 0.2
tensile_strength = 1.0
[[fix]]
on = "left"
ux = 0.0
uy = 0.0
[[fix]]
on = "right"
ux = 0.01
[fracture]
steps = 10
"#;

#[test]
fn fracture_input_errors_name_the_key_or_flag() {
    let no_strength = scene_file("sf1", &FRACTURE_BAR.replace("tensile_strength = 1.0\n", ""));
    rejected(
        "f1",
        &[no_strength.to_str().unwrap()],
        "material.tensile_strength: missing: a fracture test",
    );
    let no_load = scene_file("sf2", &FRACTURE_BAR.replace("ux = 0.01", "ux = 0.0"));
    rejected(
        "f2",
        &[no_load.to_str().unwrap()],
        "no support prescribes a nonzero ux or uy",
    );
    let zero_steps = scene_file("sf3", &FRACTURE_BAR.replace("steps = 10", "steps = 0"));
    rejected(
        "f3",
        &[zero_steps.to_str().unwrap()],
        "fracture.steps 0: must be a whole number from 1",
    );
    rejected(
        "f4",
        &["fracture_3pb", "--steps", "0"],
        "--steps 0: must be a whole number from 1",
    );
    rejected(
        "f5",
        &["beam", "--steps", "10"],
        "--steps: the scene has no [fracture] table",
    );
    rejected(
        "f2e",
        &["fracture_3pb", "--strategy", "event", "--steps", "10"],
        "--steps: no effect on this run (strategy event",
    );
    rejected(
        "f6",
        &["beam", "--strategy", "event"],
        "--strategy: the scene has no [fracture] table",
    );
    rejected(
        "f7",
        &["fracture_3pb", "--checkpoint-every", "0"],
        "--checkpoint-every 0",
    );
    rejected("f8", &["fracture_3pb", "--strategy", "fast"], "fast");
    rejected(
        "f8a",
        &["fracture_3pb", "--reuse-growth", "nan"],
        "--reuse-growth NaN: must be a number from 0 to 1e6",
    );
    rejected(
        "f8b",
        &["fracture_3pb", "--reuse-growth", "-1"],
        "--reuse-growth -1: must be a number from 0 to 1e6",
    );
    rejected(
        "f8c",
        &["beam", "--reuse-growth", "2"],
        "--reuse-growth: the scene beam has no [fracture] table",
    );
    let bad_part = scene_file(
        "sf9",
        &FRACTURE_BAR.replace("steps = 10", "load_on = \"left\""),
    );
    rejected(
        "f9",
        &[bad_part.to_str().unwrap()],
        "fracture.load_on: the part 'left' has no prescribed",
    );
}

#[test]
fn a_missing_foreign_or_corrupt_checkpoint_is_refused() {
    let empty = scratch("ckpt-empty");
    let e = empty.to_str().unwrap();
    let gone = empty.join("no-such-folder");
    let g = gone.to_str().unwrap();
    rejected(
        "r0",
        &["fracture_3pb", "--method", "fem", "--resume", g],
        &format!("--resume {g}: no such folder"),
    );
    // A link to itself (it said no such folder).
    let looped = empty.join("loop");
    std::os::unix::fs::symlink(&looped, &looped).unwrap();
    rejected(
        "r0l",
        &[
            "fracture_3pb",
            "--method",
            "fem",
            "--resume",
            looped.to_str().unwrap(),
        ],
        "loop: cannot read: Too many levels of symbolic links",
    );
    let file = empty.join("a-file");
    std::fs::write(&file, "").unwrap();
    rejected(
        "r0f",
        &[
            "fracture_3pb",
            "--method",
            "fem",
            "--resume",
            file.to_str().unwrap(),
        ],
        "a-file: not a folder (a checkpoint is a folder",
    );
    rejected(
        "r1",
        &["fracture_3pb", "--method", "fem", "--resume", e],
        "no MANIFEST.json",
    );
    rejected(
        "r2",
        &["fracture_3pb", "--resume", e],
        "--resume continues one method's run",
    );
    std::fs::write(empty.join("MANIFEST.json"), "{ not json").unwrap();
    rejected(
        "r3",
        &["fracture_3pb", "--method", "fem", "--resume", e],
        "MANIFEST.json is corrupt",
    );
}

#[test]
fn a_checkpoint_folder_that_is_a_file_is_found_before_solving() {
    let out = scratch("ckpt-file");
    std::fs::write(out.join("fracture_3pb_fem_checkpoint"), b"not a folder").unwrap();
    let o = out.to_str().unwrap();
    let r = hlsm(
        2,
        &[
            "fracture_3pb",
            "--method",
            "fem",
            "--lattice-size",
            "16",
            "--out",
            o,
        ],
    );
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("the checkpoint folder is a file"), "{err}");
    assert!(!out.join("fracture_3pb_summary.json").exists());
    assert!(!out.join("fracture_3pb_fem_fracture.h5").exists());
}

#[test]
fn obtuse_row_ends_only_on_regular_rectangles() {
    rejected(
        "rowends",
        &["plate_hole", "--row-ends", "obtuse"],
        "--row-ends obtuse: only for a rectangle",
    );
    rejected("rowends2", &["--row-ends", "full"], "'full'");
}

/// Runs the `lone_failure` example (built beside the test binaries) on 2 ranks.
fn lone_failure(mode: &str) -> (std::process::Output, std::time::Duration) {
    let example = example("lone_failure");
    let start = std::time::Instant::now();
    let out = mpirun()
        .args(["-n", "2"])
        .arg(&example)
        .arg(mode)
        .output()
        .unwrap();
    (out, start.elapsed())
}

#[test]
fn a_failure_no_other_rank_saw_ends_the_job_instead_of_hanging() {
    let (out, took) = lone_failure("alone");
    let err = text(&out.stderr);
    // `timeout 120` would give 124: the job must end by itself, soon after the grace.
    assert_ne!(out.status.code(), Some(124), "hung: {err}");
    assert!(!out.status.success(), "{err}");
    assert!(took.as_secs() < 60, "took {took:?}: {err}");
    assert_eq!(
        err.matches("[rank 1]: output failed: rank 1 could not write its part")
            .count(),
        1,
        "{err}"
    );
    assert!(
        err.contains("[rank 1]: the other ranks did not stop within 2 s"),
        "{err}"
    );
}

#[test]
fn a_failure_every_rank_saw_ends_normally_with_its_code() {
    let (out, _) = lone_failure("together");
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("could not write its part").count(), 1, "{err}");
    assert!(!err.contains("aborting"), "{err}");
}

#[test]
fn ranks_that_meet_at_different_agreements_end_the_job_at_once() {
    let (out, took) = lone_failure("astray");
    let err = text(&out.stderr);
    assert_ne!(out.status.code(), Some(124), "hung: {err}");
    assert!(!out.status.success(), "{err}");
    // Not after the grace: the meeting completes, out of step.
    assert!(took.as_secs() < 30, "took {took:?}: {err}");
    assert!(
        err.contains("[rank 1]: output failed: rank 1 could not write its part"),
        "{err}"
    );
    assert!(err.contains("the ranks are out of step"), "{err}");
}

#[test]
fn summary_names_the_system_cannot_write_are_refused_before_solving() {
    // Found only when the summary was written, after the solve (exit 1, results left).
    let long = format!("{}.json", "a".repeat(300));
    rejected(
        "json-long",
        &["--lattice-size", "2", "--json", &long],
        "a file name of 305 bytes, longer than the 231",
    );
    let dir = scratch_out("json-out");
    let d = dir.to_str().unwrap();
    let out = hlsm(2, &["--lattice-size", "2", "--json", d, "--out", d]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("the result folder (--out) has this name"),
        "{err}"
    );
    assert!(!dir.exists());
}

#[test]
fn a_result_folder_too_long_for_parallel_hdf5_is_refused_before_solving() {
    // Open MPI's MPI-IO aborted every rank ("buffer overflow detected", exit 134) on a
    // result file's path past about 240 bytes, and left the folder made.
    let root = scratch("long-out");
    let base = root.to_str().unwrap().len() + 1;
    for (room, refused) in [(216usize, false), (217, true), (250, true)] {
        // The folder's name so that its hlsm result file's path has `room` bytes.
        let name = "d".repeat(
            room.checked_sub(base + "/beam_hlsm.h5".len())
                .expect("a temporary folder short enough for the test"),
        );
        let dir = root.join(&name);
        let out = hlsm(
            2,
            &[
                "--lattice-size",
                "2",
                "--method",
                "hlsm",
                "--out",
                dir.to_str().unwrap(),
            ],
        );
        let err = text(&out.stderr);
        if !refused {
            assert_eq!(out.status.code(), Some(0), "{err}");
            assert!(dir.join("beam_hlsm.h5").exists());
            continue;
        }
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!(
                "would have a path of {room} bytes, longer than the 216"
            )),
            "{err}"
        );
        assert_eq!(
            err.lines().filter(|l| l.contains("error")).count(),
            1,
            "{err}"
        );
        assert!(!dir.exists(), "the folder was made");
    }
}

#[test]
fn a_fracture_result_folder_too_long_for_its_last_method_is_refused_before_solving() {
    // Checked in each method's run, the last method's path (hlsm's, the longest) failed
    // after fem and lsm had run, whose results were then removed.
    let root = scratch("long-fracture-out");
    let base = root.to_str().unwrap().len() + 1;
    let name = "d".repeat(217 - base - "/fracture_3pb_hlsm_fracture.h5".len());
    let dir = root.join(&name);
    let args = ["fracture_3pb", "--lattice-size", "16", "--steps", "20"];
    let out = hlsm(2, &[&args[..], &["--out", dir.to_str().unwrap()]].concat());
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("fracture_3pb_hlsm_fracture.h5 would have a path of 217 bytes"),
        "{err}"
    );
    assert!(
        !text(&out.stdout).contains("fracture_3pb fem: step"),
        "fem ran first"
    );
    assert!(!dir.exists(), "the folder was made");
}

#[test]
fn bad_input_leaves_none_of_the_folders_made_for_out() {
    // Only the last of the folders made for `--out` was removed ("nest/a" stayed).
    let root = scratch("nested-out");
    let empty = root.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = root.join("nest/a/b");
    for args in [
        vec![
            "fracture_3pb",
            "--method",
            "fem",
            "--resume",
            empty.to_str().unwrap(),
        ],
        vec!["--lattice-size", "2", "-ksp_type", "bogus"],
    ] {
        let r = hlsm(2, &[&args[..], &["--out", out.to_str().unwrap()]].concat());
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(!root.join("nest").exists(), "{args:?}: {err}");
    }
}

#[test]
fn an_argument_that_is_not_utf8_is_bad_input() {
    // Every rank panicked in std::env::args (exit 101).
    use std::os::unix::ffi::OsStrExt;
    let dir = scratch_out("not-utf8");
    let bad = std::ffi::OsStr::from_bytes(b"\xff\xfe.json");
    let out = mpirun_for(HANG_S)
        .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par"), "--out"])
        .arg(&*dir)
        .arg("--json")
        .arg(bad)
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let said = "argument 4 (\"\\xFF\\xFE.json\") is not UTF-8 text";
    assert_eq!(err.matches(said).count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.exists());
}

#[test]
fn a_missing_options_file_is_bad_input_on_every_rank() {
    // PETSc reads an options file on rank 0 alone: a missing one used to hang rank 1.
    rejected(
        "of1",
        &[
            "--lattice-size",
            "2",
            "-options_file",
            "/no/such/petsc.opts",
        ],
        "-options_file /no/such/petsc.opts: No such file",
    );
    let scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml"))
        .unwrap()
        + "\n[defaults]\npetsc = [\"-options_file\", \"/no/such/petsc.opts\"]\n";
    let f = scene_file("of2-scene", &scene);
    rejected(
        "of2",
        &[f.to_str().unwrap()],
        "defaults.petsc: -options_file /no/such/petsc.opts",
    );
    // Named inside an options file (PETSc read it and failed with its traceback).
    let outer = scratch("of3-opts").file(
        "outer.opts",
        "-ksp_rtol 1e-9 # fine\n-options_file /no/such/inner.opts\n",
    );
    let outer_name = outer.to_str().unwrap();
    rejected(
        "of3",
        &["--lattice-size", "2", "-options_file", outer_name],
        &format!("-options_file {outer_name}: -options_file /no/such/inner.opts: No such file"),
    );
    // A file that names itself: refused, not followed for ever.
    let dir = scratch("of4-opts");
    let own = dir.file("own.opts", "");
    std::fs::write(&*own, format!("-options_file {}\n", own.display())).unwrap();
    rejected(
        "of4",
        &[
            "--lattice-size",
            "2",
            "-options_file",
            own.to_str().unwrap(),
        ],
        "options files nested more than 8 deep",
    );
}

#[test]
fn a_study_folder_that_cannot_be_made_is_bad_input_on_every_rank() {
    let dir = scratch("study-out");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = hlsm(
        2,
        &["study", "paper", "--quick", "--out", file.to_str().unwrap()],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("not a folder").count(), 1, "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn a_result_folder_that_is_a_dangling_link_or_takes_no_files_is_named_as_such() {
    let dir = scratch("out-kinds");
    let link = dir.join("dangling");
    std::os::unix::fs::symlink("/no/such/folder", &link).unwrap();
    // It read "cannot create: File exists".
    let r = hlsm(2, &["--lattice-size", "2", "--out", link.to_str().unwrap()]);
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert_eq!(
        err.matches("a link that leads nowhere (dangling, or a loop)")
            .count(),
        1,
        "{err}"
    );
    // An immutable folder (root writes into a read-only one): the summary was blamed,
    // "--json .../beam_summary.json: cannot write there".
    let fixed = dir.join("immutable");
    std::fs::create_dir(&fixed).unwrap();
    let made = std::process::Command::new("chattr")
        .arg("+i")
        .arg(&fixed)
        .status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped the immutable folder: chattr +i failed here");
    } else {
        let out = hlsm(
            2,
            &["--lattice-size", "2", "--out", fixed.to_str().unwrap()],
        );
        let _ = std::process::Command::new("chattr")
            .arg("-i")
            .arg(&fixed)
            .status();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("--out {}: cannot write there", fixed.display())),
            "{err}"
        );
    }
}

#[test]
fn a_summary_path_that_is_not_a_new_or_regular_json_file_is_refused() {
    let dir = scratch("json-kinds");
    let scene = dir.join("beam.toml");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml"),
        &scene,
    )
    .unwrap();
    let link = dir.join("link.json");
    std::os::unix::fs::symlink(dir.join("target.json"), &link).unwrap();
    let fifo = dir.join("fifo.json");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let out_dir = dir.join("out");
    let cases = [
        (scene.clone(), "a .toml name is for another kind of file"),
        (
            out_dir.join("beam_fem.h5"),
            "a .h5 name is for another kind of file",
        ),
        (link.clone(), "is not a regular file"),
        (fifo.clone(), "is not a regular file"),
        (dir.join("sub/"), "not a file name"),
    ];
    for (json, expect) in cases {
        let out = hlsm(
            2,
            &[
                scene.to_str().unwrap(),
                "--lattice-size",
                "2",
                "--out",
                out_dir.to_str().unwrap(),
                "--json",
                json.to_str().unwrap(),
            ],
        );
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{json:?}: {err}");
        assert!(
            err.contains(expect),
            "{json:?}: expected '{expect}' in {err}"
        );
        assert!(!out_dir.exists(), "{json:?}: wrote {}", out_dir.display());
    }
    // All left as they were.
    assert!(std::fs::read_to_string(&scene)
        .unwrap()
        .contains("[geometry]"));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(!dir.join("target.json").exists());
}

#[test]
fn mesh_and_inspect_check_their_files_before_the_work() {
    let dir = scratch("mesh-files");
    let blocked = dir.join("a-file");
    std::fs::write(&blocked, "x").unwrap();
    let png = blocked.join("m.png");
    let json = dir.join("j/");
    for args in [
        vec!["mesh", "beam", "--png", png.to_str().unwrap()],
        vec![
            "inspect",
            "beam",
            "--lattice-size",
            "2",
            "--json",
            json.to_str().unwrap(),
        ],
    ] {
        let out = hlsm(2, &args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            text(&out.stdout).is_empty(),
            "{args:?} worked first: {}",
            text(&out.stdout)
        );
        assert_eq!(
            err.lines().filter(|l| l.contains("hlsm-par")).count(),
            1,
            "{err}"
        );
    }
}

#[test]
fn a_solver_that_stops_short_of_a_solution_is_an_error_not_a_result() {
    // Each reports convergence (CONVERGED_ITS, or CONVERGED_RTOL at a loose tolerance)
    // without solving; the true residual tells.
    for (tag, options) in [
        ("r1", &["-ksp_type", "preonly", "-pc_type", "jacobi"][..]),
        ("r2", &["-ksp_max_it", "2", "-ksp_converged_maxits"][..]),
        ("r3", &["-ksp_rtol", "0.5"][..]),
    ] {
        let dir = scratch_out(tag);
        let out = small_fem(&dir, options);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{options:?}: {err}");
        assert_eq!(err.matches("true relative residual").count(), 1, "{err}");
        assert!(
            !dir.join("beam_fem.h5").exists(),
            "{options:?} wrote a result"
        );
    }
    // The default solve passes the same check.
    let dir = scratch("r0");
    let json = dir.join("s.json");
    let o = dir.join("out");
    hlsm_ok(
        2,
        &[
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "--out",
            o.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let r = v["runs"][0]["ksp"]["true_residual"].as_f64().unwrap();
    assert!(r > 0.0 && r < 1e-6, "{r}");
}

#[test]
fn more_multigrid_levels_than_gamg_builds_fail_naming_the_option() {
    // GAMG builds 3 levels for the beam's fem; PETSc 3.18 fails when asked for more.
    let dir = scratch_out("mg-levels");
    let out = hlsm(
        2,
        &[
            "--method",
            "fem",
            "-pc_mg_levels",
            "6",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let err = text(&out.stderr);
    // A failure of this problem's solve, not bad input: another method (or a finer
    // lattice of a target run) may take the option.
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("-pc_mg_levels 6: GAMG built fewer levels on this problem"),
        "{err}"
    );
    assert!(!dir.join("beam_fem.h5").exists());
    let dir = scratch_out("mg-levels-ok");
    hlsm_ok(
        2,
        &[
            "--method",
            "fem",
            "-pc_mg_levels",
            "3",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
}

#[test]
fn non_finite_solver_tolerances_are_bad_input() {
    for (tag, option, value, want) in [
        ("tol1", "-ksp_rtol", "nan", "a finite number >= 0"),
        ("tol2", "-ksp_atol", "inf", "a finite number >= 0"),
        ("tol3", "-ksp_rtol", "abc", "a finite number >= 0"),
        ("tol4", "-ksp_max_it", "-5", "a whole number from 1 to"),
        // Every solve diverged at its first residual.
        ("tol21", "-ksp_divtol", "1", "a finite number above 1"),
        ("tol22", "-ksp_divtol", "0", "a finite number above 1"),
        ("tol6", "-pc_gamg_threshold", "nan", "a finite number"),
    ] {
        let expect = format!("PETSc option {option} '{value}': expected {want}");
        rejected(tag, &["--lattice-size", "2", option, value], &expect);
    }
    rejected(
        "tol5",
        &["--lattice-size", "2", "-hlsm_no_dof_scaling", "false"],
        "-hlsm_no_dof_scaling 'false': a switch takes no value",
    );
    rejected(
        "tol7",
        &["--lattice-size", "2", "-hlsm_block_operator", "maybe"],
        "-hlsm_block_operator 'maybe': expected true or false (or no value)",
    );
    rejected(
        "tol8",
        &[
            "--lattice-size",
            "2",
            "-hlsm_block_operator",
            "-ksp_view_mat",
            "binary:m.bin",
        ],
        "-ksp_view_mat with -hlsm_block_operator",
    );
    rejected(
        "tol9",
        &[
            "--lattice-size",
            "2",
            "-hlsm_block_operator",
            "true",
            "-mg_levels_ksp_view_mat",
            "binary:m.bin",
        ],
        "-mg_levels_ksp_view_mat with -hlsm_block_operator",
    );
    // Each of these crashed PETSc (a segmentation fault, or ML ending the job).
    for (tag, options, expect) in [
        (
            "mg1",
            &["-pc_type", "mg", "-pc_mg_levels", "2"][..],
            "-pc_mg_levels with PC mg",
        ),
        (
            "mg2",
            &["-mg_levels_1_ksp_type", "preonly"][..],
            "-mg_levels_1_ksp_type preonly: PETSc 3.18 crashes",
        ),
        (
            "mg3",
            &["-pc_type", "ml", "-pc_ml_maxNlevels", "0"][..],
            "-pc_ml_maxNlevels '0': expected a whole number from 1 to 100",
        ),
        // 1000 levels crashed ML (SIGSEGV in ML_memory_alloc).
        (
            "mg5",
            &["-pc_type", "ml", "-pc_ml_maxNlevels", "1000"][..],
            "-pc_ml_maxNlevels '1000': expected a whole number from 1 to 100",
        ),
        // No vectors kept (SIGFPE), or 1e8 of them allocated at once (SIGSEGV).
        (
            "kv1",
            &["-ksp_type", "fcg", "-ksp_fcg_mmax", "0"][..],
            "-ksp_fcg_mmax '0': expected a whole number from 1 to 10000",
        ),
        (
            "kv2",
            &["-ksp_type", "fgmres", "-ksp_gmres_restart", "100000000"][..],
            "-ksp_gmres_restart '100000000': expected a whole number from 1 to 10000",
        ),
        (
            "mg4",
            &["-mat_type", "baij"][..],
            "-mat_type 'baij' with PC gamg",
        ),
    ] {
        let mut args = vec!["--lattice-size", "2"];
        args.extend(options);
        rejected(tag, &args, expect);
    }
    // hlsm's switches on a run without hlsm.
    rejected(
        "tol11",
        &[
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "-hlsm_no_dof_scaling",
        ],
        "-hlsm_no_dof_scaling: no effect on this run (only hlsm has strain DOFs",
    );
    // PETSc opens a viewer's file on rank 0 alone: its failure there hung the job.
    rejected(
        "tol12",
        &[
            "--lattice-size",
            "2",
            "-ksp_monitor",
            "ascii:/nonexistent-dir/m.txt",
        ],
        "PETSc option -ksp_monitor ascii:/nonexistent-dir/m.txt: folder /nonexistent-dir does not exist",
    );
    // A type, format or file mode PETSc does not know: found only when the solver read
    // the option, after the lattice was built (exit 1, a summary written).
    for (tag, value, want) in [
        ("tol13", "::bad_format", "unknown viewer format bad_format"),
        ("tol14", "bogus", "unknown viewer type bogus"),
        ("tol15", ":x.txt::bogusmode", "unknown file mode bogusmode"),
        // PETSc matches the type case and all.
        ("tol16", "ASCII", "unknown viewer type ASCII"),
        ("tol17", ":/tmp", "/tmp is a folder, not a file"),
    ] {
        rejected(
            tag,
            &["--lattice-size", "2", "-ksp_view", value],
            &format!("PETSc option -ksp_view {value}: {want}"),
        );
    }
    // A text monitor with a format crashed PETSc 3.18.
    rejected(
        "tol18",
        &["--lattice-size", "2", "-ksp_monitor", "::ascii_info"],
        "PETSc option -ksp_monitor ::ascii_info: PETSc 3.18's text monitors take no format",
    );
    // A viewer's own name takes no logical value (PETSc: "Unsupported viewer no").
    rejected(
        "tol20",
        &["--lattice-size", "2", "-ksp_monitor", "no"],
        "PETSc option -ksp_monitor no: unknown viewer type no",
    );
    // PETSc read them as its index type: they wrapped (the solve stopped after one
    // iteration), or ran a smoother for an age.
    let past_index = (hlsm_par::petsc::Int::MAX as i128 + 1).to_string();
    for (tag, option) in [("tol23", "-ksp_max_it"), ("tol24", "-mg_levels_ksp_max_it")] {
        let want = format!("PETSc option {option} '{past_index}': expected a whole number from");
        rejected(tag, &["--lattice-size", "2", option, &past_index], &want);
    }
    // Files PETSc cannot make where the folder exists: -log_view's error hung the job
    // at its end, -mat_view's stalled it 20 s, -history's crashed PETSc.
    for (tag, option, value) in [
        ("tol25", "-log_view", ":/proc/x"),
        ("tol26", "-mat_view", "ascii:/proc/x"),
        ("tol27", "-ksp_view_solution", "binary:/proc/x"),
        ("tol28", "-history", "/proc/x"),
        ("tol29", "-log_trace", "/proc/x"),
    ] {
        rejected(
            tag,
            &["--lattice-size", "2", option, value],
            &format!("PETSc option {option} {value}: folder /proc takes no new file"),
        );
    }
    // A log into the result folder the run makes is no defect: the folder is there when
    // PETSc writes (a study's is not: a failed study removes it).
    let out = scratch_out("log_in_out");
    let o = out.to_str().unwrap();
    let log = format!(":{o}/log.txt");
    hlsm_ok(
        2,
        &[
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "--out",
            o,
            "-log_view",
            &log,
        ],
    );
    let text_log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(text_log.contains("Event Stage"), "{text_log}");
    // PETSc opens the log at its very end, on rank 0 alone: it hung.
    rejected(
        "tol19",
        &["--lattice-size", "2", "-log_view", ":/tmp"],
        "PETSc option -log_view :/tmp: /tmp is a folder, not a file",
    );
    // PETSc reads `-name=value` as one name.
    rejected(
        "tol10",
        &["--lattice-size", "2", "-hlsm_block_operator=false"],
        "PETSc option -hlsm_block_operator=false: not an option of hlsm-par's",
    );
}

#[test]
fn block_counts_that_are_no_whole_number_or_leave_a_rank_without_a_block_are_bad_input() {
    for (tag, pc, option, value, want) in [
        (
            "blocks1",
            "bjacobi",
            "-pc_bjacobi_blocks",
            "abc",
            "expected a whole number from 1 to",
        ),
        (
            "blocks2",
            "bjacobi",
            "-pc_bjacobi_blocks",
            "0",
            "expected a whole number from 1 to",
        ),
        (
            "blocks3",
            "bjacobi",
            "-sub_pc_asm_blocks",
            "-3",
            "expected a whole number from 1 to",
        ),
        // PETSc refused it on rank 1 alone, and rank 0 waited for ever.
        (
            "blocks4",
            "asm",
            "-pc_asm_blocks",
            "1",
            "fewer blocks than the 2 ranks",
        ),
        // It stopped every solve before it began.
        (
            "blocks5",
            "gamg",
            "-ksp_max_it",
            "0",
            "expected a whole number from 1 to",
        ),
        // PETSc's default words fail as block counts ("Must have positive blocks").
        (
            "blocks6",
            "bjacobi",
            "-pc_bjacobi_blocks",
            "PETSC_DECIDE",
            "expected a whole number from 1 to",
        ),
    ] {
        rejected(
            tag,
            &["--lattice-size", "2", "-pc_type", pc, option, value],
            &format!("PETSc option {option} '{value}': {want}"),
        );
    }
}

#[test]
fn more_blocks_or_subdomains_than_a_rank_has_rows_are_bad_input() {
    // PETSc refused them on the ranks concerned ("Too many blocks given"), mid-run.
    // Additive Schwarz's past them ran for ever (1000 subdomains on 317 block rows).
    for (tag, pc, option) in [
        ("bjrows1", "bjacobi", "-pc_bjacobi_blocks"),
        ("bjrows2", "bjacobi", "-pc_bjacobi_local_blocks"),
        ("asmrows1", "asm", "-pc_asm_blocks"),
        ("asmrows2", "asm", "-pc_asm_local_blocks"),
    ] {
        rejected(
            tag,
            &["--lattice-size", "2", "-pc_type", pc, option, "100000"],
            &format!("PETSc option {option} 100000: "),
        );
    }
    // As many blocks as the smaller part has rows: solved.
    let dir = scratch_out("bjrows-fit");
    let out = hlsm(
        2,
        &[
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
            "-pc_type",
            "bjacobi",
            "-pc_bjacobi_blocks",
            "600",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
}

#[test]
fn viewer_switches_and_options_that_no_solver_reads_are_not_refused() {
    let dir = scratch_out("viewer-switches");
    for extra in [
        &["-ksp_monitor_cancel", "true"][..],
        &["-ksp_monitor_pause_final", "true"],
        &["-ksp_view", "::ascii_info_detail"],
        &["-ksp_converged_reason", "::failed"],
        // Unused with GAMG: PETSc warns, nothing fails.
        &["-pc_asm_blocks", "1"],
        // Switches named like viewers, which a viewer's check refused.
        &["-pc_gasm_view_subdomains", "true"],
        &["-mat_partitioning_view_imbalance", "1"],
    ] {
        let out = small_fem(&dir, extra);
        assert!(out.status.success(), "{extra:?}: {}", text(&out.stderr));
    }
}

#[test]
fn unknown_solver_types_and_unreadable_solver_options_are_bad_input() {
    for (tag, option, value, want) in [
        (
            "type1",
            "-ksp_type",
            "foo",
            "Unable to find requested KSP type foo",
        ),
        (
            "type2",
            "-pc_type",
            "bar",
            "Unable to find requested PC type bar",
        ),
        (
            "type3",
            "-mat_type",
            "baz",
            "-mat_type 'baz': hlsm-par assembles into aij",
        ),
        // PETSc knows them; SELL crashed it, SBAIJ failed every solve.
        (
            "type6",
            "-mat_type",
            "sell",
            "-mat_type 'sell': hlsm-par assembles into",
        ),
        (
            "type7",
            "-mat_type",
            "SBAIJ",
            "-mat_type 'SBAIJ': hlsm-par assembles into",
        ),
        (
            "type4",
            "-pc_gamg_square_graph",
            "abc",
            "Input string abc has no integer value",
        ),
    ] {
        rejected(tag, &["--lattice-size", "2", option, value], want);
    }
    // PETSc takes these types at set-up and fails only when the solver is applied.
    for (tag, options, want) in [
        (
            "type9",
            &["-pc_type", "shell"][..],
            "-pc_type shell: a shell PC applies a routine set in code",
        ),
        (
            "type10",
            &["-pc_type", "composite"][..],
            "-pc_type composite: PC composite needs its parts: -pc_composite_pcs",
        ),
    ] {
        let mut args = vec!["--lattice-size", "2"];
        args.extend(options);
        rejected(tag, &args, want);
    }
    // Read when the solver is set up.
    rejected(
        "type5",
        &[
            "--lattice-size",
            "2",
            "--solver",
            "mumps",
            "-mat_mumps_icntl_14",
            "abc",
        ],
        "PETSc options: Argument out of range: Input string abc has no integer value",
    );
}

#[test]
fn values_petsc_refuses_only_on_the_assembled_system_are_bad_input() {
    // The start-up probe's one-row system has no multigrid levels, no sub-blocks to
    // factor, and is never applied: PETSc reads these values only on the real system.
    for (tag, options, want) in [
        (
            "late1",
            &["-mg_coarse_pc_type", "bogus"][..],
            "Unable to find requested PC type bogus",
        ),
        (
            "late2",
            &["-pc_mg_cycle_type", "x"],
            "Unknown option x for -pc_mg_cycle_type",
        ),
        (
            "late3",
            &["-pc_type", "sor", "-pc_sor_its", "0"],
            "Relaxation requires global its 0 positive (refused once the solver met the assembled system; the options PETSc read: -pc_sor_its 0 -pc_type sor)",
        ),
        (
            "late4",
            &["-pc_type", "bjacobi", "-sub_pc_type", "ilu", "-sub_pc_factor_levels", "-1"],
            "Levels of fill negative -1",
        ),
        (
            "late5",
            &["-mg_levels_ksp_chebyshev_esteig", "a,b"],
            "-mg_levels_ksp_chebyshev_esteig a,b)",
        ),
        // PETSc crashed destroying the GAMG whose coarse solver refused them.
        (
            "late6",
            &[
                "-mg_coarse_sub_pc_type",
                "ilu",
                "-mg_coarse_sub_pc_factor_levels",
                "-1",
            ],
            "Levels of fill negative -1",
        ),
        (
            "late7",
            &["-mg_coarse_sub_pc_factor_mat_solver_type", "bogus"],
            "Could not locate solver type bogus",
        ),
        // PETSc's "no support" for the types chosen (it wrote a failed summary, exit 1).
        (
            "late11",
            &["-ksp_type", "qcg"],
            "No method applysymmetricleft for PC of type gamg (refused once the solver met the assembled system; the options PETSc read:",
        ),
        // No package factors with it (it wrote a failed summary, exit 1).
        (
            "late8",
            &[
                "-pc_type",
                "bjacobi",
                "-sub_pc_type",
                "lu",
                "-sub_pc_factor_mat_solver_type",
                "bogus",
            ],
            "Could not locate solver type bogus",
        ),
        // Checked before PETSc meets them, under any prefix: Eisenstat's omega crashed
        // PETSc, SOR's went unchecked into a diverged solve.
        (
            "late9",
            &["-pc_type", "eisenstat", "-pc_eisenstat_omega", "0.5"],
            "PETSc 3.18's Eisenstat takes only omega 1",
        ),
        (
            "late10",
            &["-mg_levels_pc_type", "sor", "-mg_levels_pc_sor_omega", "5"],
            "-mg_levels_pc_sor_omega '5': expected a number between 0 and 2",
        ),
        (
            "late11",
            &["-mg_levels_ksp_type", "gmres", "-mg_levels_ksp_gmres_restart", "0"],
            "-mg_levels_ksp_gmres_restart '0': expected a whole number from 1 to 10000",
        ),
        // Caught by the probe, with what it read.
        (
            "late12",
            &["-pc_type", "asm", "-sub_pc_type", "bogus"],
            "(the options PETSc read: -pc_type asm -sub_pc_type bogus)",
        ),
    ] {
        let mut args = vec!["--lattice-size", "2"];
        args.extend(options);
        rejected(tag, &args, want);
    }
    // Fieldsplit takes its fields from the matrix's block size, which the start-up probe
    // does not have: fem's two displacements, hlsm's displacements and strains.
    let dir = scratch_out("fieldsplit");
    for (method, fields) in [
        ("fem", &[][..]),
        (
            "hlsm",
            &[
                "-pc_fieldsplit_0_fields",
                "0,1",
                "-pc_fieldsplit_1_fields",
                "2,3",
            ],
        ),
    ] {
        let mut args = vec![
            "--lattice-size",
            "2",
            "--method",
            method,
            "--out",
            dir.to_str().unwrap(),
            "-ksp_type",
            "gmres",
            "-pc_type",
            "fieldsplit",
            "-pc_fieldsplit_type",
            "additive",
        ];
        args.extend(fields);
        let out = hlsm(2, &args);
        assert!(out.status.success(), "{method}: {}", text(&out.stderr));
    }
    // A fracture run makes no checkpoint folder; a result folder that was there stays,
    // with what it held.
    let dir = scratch_out("late-kept");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("keep.txt"), "mine").unwrap();
    let out = hlsm(
        2,
        &[
            "fracture_3pb",
            "--lattice-size",
            "16",
            "--steps",
            "2",
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
            "-pc_type",
            "sor",
            "-pc_sor_its",
            "0",
        ],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("-pc_sor_its 0"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("keep.txt")]);
}

#[test]
fn flags_that_change_nothing_in_the_run_are_bad_input() {
    for (tag, args, expect) in [
        (
            "ne1",
            &["--method", "fem", "--layout", "a"][..],
            "--layout: no effect on this run (only hlsm has sub springs and strain DOFs; this run: methods fem)",
        ),
        (
            "ne2",
            &["--method", "lsm", "--recovery", "linear"][..],
            "--recovery: no effect on this run",
        ),
        (
            "ne3",
            &["--method", "fem", "--calibration", "triangle"][..],
            "--calibration: no effect on this run (fem has no springs",
        ),
        (
            "ne4",
            &["--seed", "7"][..],
            "--seed: no effect on this run (only structures b and d move particles at random",
        ),
        (
            "ne5",
            &["--structure", "a", "--disturbance", "0.1"][..],
            "--disturbance: no effect on this run",
        ),
        (
            "ne7",
            &["--structure", "b", "--disturbance", "0", "--seed", "3"][..],
            "--seed: no effect on this run (a disturbance of 0 moves no particle",
        ),
        (
            "ne6",
            &["meshes/plate_gmsh.toml", "--lattice-size", "0.5"][..],
            "--lattice-size: no effect on this run (a Gmsh mesh is read as it is; this run: methods fem, lsm, hlsm on a Gmsh mesh)",
        ),
        (
            "ne8",
            &["--method", "fem", "--allow-spurious-modes"][..],
            "--allow-spurious-modes: no effect on this run (only hlsm has layouts and calibrations with spurious modes; this run: methods fem)",
        ),
        (
            "ne9",
            &["fracture_3pb", "--recovery", "particle"][..],
            "--recovery: no effect on this run (a fracture run recovers no strains",
        ),
    ] {
        let mut all = args.to_vec();
        if !all[0].ends_with(".toml") {
            all.extend(["--lattice-size", "2"]);
        }
        rejected(tag, &all, expect);
    }
    // Where they do change the run, they are taken.
    let dir = scratch("ne-ok");
    let out = dir.to_str().unwrap();
    hlsm_ok(
        1,
        &[
            "--lattice-size",
            "2",
            "--structure",
            "d",
            "--seed",
            "7",
            "--method",
            "lsm",
            "--out",
            out,
        ],
    );
}

#[test]
fn probes_past_the_sample_limit_or_of_zero_length_are_refused() {
    let line = |i: usize| {
        format!("[[probe]]\nname = \"p{i}\"\nquantity = \"uy\"\nline = [[0.0, 0.0], [10.0, 2.0]]\nsamples = 100000\n")
    };
    let many = SCENE.to_string() + &(0..11).map(line).collect::<String>();
    let f = scene_file("probe-cap", &many);
    rejected(
        "probe-cap-run",
        &[f.to_str().unwrap()],
        "probe[10]: the probes' samples add up to more than 1000000",
    );
    let zero = SCENE.to_string()
        + "[[probe]]\nname = \"z\"\nquantity = \"uy\"\nline = [[1.0, 1.0], [1.0, 1.0]]\n";
    let f = scene_file("probe-zero", &zero);
    rejected(
        "probe-zero-run",
        &[f.to_str().unwrap()],
        "probe[0].line: its two ends are the same point",
    );
}

#[test]
fn a_closed_output_does_not_stop_the_run() {
    // `hlsm-par | head -1`: the reader goes after the first line; the run must still
    // finish and write its files (PETSc's signal handler used to abort it).
    use std::io::BufRead;
    let dir = scratch_out("closed-stdout");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hlsm-par"))
        .args(["--lattice-size", "2", "--out", dir.to_str().unwrap()])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env_remove("PETSC_OPTIONS")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.contains("beam scene"), "{first}");
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        text(&out.stderr)
    );
    assert!(dir.join("beam_summary.json").exists());
    assert!(dir.join("beam_hlsm.h5").exists());
}

#[test]
fn a_full_standard_output_is_an_error() {
    // `> /dev/full`: the table and the help were lost with exit 0. (Under mpirun the
    // ranks write into mpirun's pipe, and mpirun loses it: only a run without mpirun
    // can tell.)
    let dir = scratch_out("full-stdout");
    for args in [
        &["--help"][..],
        &[
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "--out",
            dir.to_str().unwrap(),
        ],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hlsm-par"))
            .args(args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .env_remove("PETSC_OPTIONS")
            .stdout(std::fs::File::create("/dev/full").unwrap())
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(
            err.matches("standard output: No space left on device")
                .count(),
            1,
            "{err}"
        );
    }
}

#[test]
fn closed_form_parameters_must_be_finite_lengths_and_nonzero_loads() {
    let beam =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml")).unwrap();
    let good = "length = 60.0, height = 6.0, load = 2000.0";
    for (tag, bad, expect) in [
        (
            "cf1",
            "length = 60.0, height = 6.0, load = nan",
            "probe[0].reference.load: NaN",
        ),
        (
            "cf2",
            "length = 60.0, height = -6.0, load = 2000.0",
            "probe[0].reference.height: -6",
        ),
        (
            "cf3",
            "length = 0.0, height = 6.0, load = 2000.0",
            "probe[0].reference.length: 0",
        ),
        (
            "cf4",
            "length = 60.0, height = 6.0, load = 0.0",
            "probe[0].reference.load: 0",
        ),
        (
            "cf5",
            "length = 60.0, height = 6.0, load = 1e308",
            "probe[0].reference: the closed form is no finite number of magnitude at most 1e100 at [1.0, 0.0]",
        ),
    ] {
        assert!(beam.contains(good));
        let f = scene_file(&format!("{tag}-scene"), &beam.replacen(good, bad, 1));
        rejected(tag, &[f.to_str().unwrap(), "--lattice-size", "2"], expect);
    }
    // The scene's exact solution, checked at every particle.
    let cantilever = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/meshes/cantilever.toml"
    ))
    .unwrap();
    let exact =
        "reference = { kind = \"cantilever\", length = 48.0, height = 12.0, force_y = -1000.0 }";
    assert!(cantilever.contains(exact));
    let f = scene_file(
        "cf6-scene",
        &cantilever.replacen(exact, &exact.replace("-1000.0", "-1e308"), 1),
    );
    rejected(
        "cf6",
        &[f.to_str().unwrap(), "--lattice-size", "4"],
        "reference: the closed form is no finite number of magnitude at most 1e100 at",
    );
    // Finite, but its sum of squares overflowed: "body L2 NaN%", exit 0.
    let f = scene_file(
        "cf7-scene",
        &cantilever.replacen(exact, &exact.replace("height = 12.0", "height = 1e-99"), 1),
    );
    rejected(
        "cf7",
        &[f.to_str().unwrap(), "--lattice-size", "4"],
        "reference: the closed form is no finite number of magnitude at most 1e100 at",
    );
}

#[test]
fn points_and_lines_of_the_wrong_length_are_refused_not_cut() {
    let beam =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml")).unwrap();
    for (tag, from, to, expect) in [
        (
            "len1",
            "force = [0.0, -2000.0]",
            "force = [0.0, -2000.0, 5.0]",
            "load[0].force: invalid length 3, expected an array of length 2",
        ),
        (
            "len2",
            "at = [30.0, 6.0]",
            "at = [30.0, 6.0, 1.0]",
            "load[0].at: invalid length 3",
        ),
        (
            "len3",
            "at = [0.0, 0.0]",
            "at = [0.0]",
            "fix[0].at: invalid length 1",
        ),
        (
            "len5",
            "ux = 0.0",
            "ux = \"abc\"",
            "fix[0].ux: expected a number or a closed form { kind = \"...\", ... }, found string",
        ),
    ] {
        assert!(beam.contains(from), "{from}");
        let f = scene_file(&format!("{tag}-scene"), &beam.replacen(from, to, 1));
        rejected(tag, &[f.to_str().unwrap()], expect);
    }
    let line = SCENE.to_string()
        + "[[probe]]\nname = \"l\"\nquantity = \"uy\"\nline = [[0.0, 0.0], [10.0, 0.0], [10.0, 2.0]]\n";
    let f = scene_file("len4-scene", &line);
    rejected(
        "len4",
        &[f.to_str().unwrap()],
        "probe[0].line: invalid length 3, expected two points",
    );
}

#[test]
fn a_gmsh_triangle_over_others_without_a_shared_edge_is_refused() {
    // One element of the shipped plate moved over half the plate: it shares no edge with
    // a triangle on the same side, so only the coverage tells.
    let dir = scratch("gmsh-overlap");
    let msh = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/meshes/plate_gmsh.msh"
    ))
    .unwrap();
    assert!(msh.contains("\n88 35 45 44\n"));
    std::fs::write(
        dir.join("plate_gmsh.msh"),
        msh.replace("\n88 35 45 44\n", "\n88 1 9 45\n"),
    )
    .unwrap();
    let scene = dir.join("plate_gmsh.toml");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/plate_gmsh.toml"),
        &scene,
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = hlsm(
        2,
        &[scene.to_str().unwrap(), "--out", out_dir.to_str().unwrap()],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(
        err.matches("overlap (the first's centroid").count(),
        1,
        "{err}"
    );
    assert!(!out_dir.exists());
}

#[test]
fn a_summary_is_not_written_over_a_checkpoint() {
    let dir = scratch("json-checkpoint");
    let cp = dir.join("fracture_3pb_lsm_checkpoint");
    std::fs::create_dir_all(&cp).unwrap();
    for json in [cp.join("MANIFEST.json"), cp.join("mine.json")] {
        let out = hlsm(
            2,
            &[
                "--lattice-size",
                "2",
                "--out",
                dir.join("out").to_str().unwrap(),
                "--json",
                json.to_str().unwrap(),
            ],
        );
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{json:?}: {err}");
        assert!(err.contains("in a fracture checkpoint's folder"), "{err}");
        assert!(!json.exists());
    }
    // Results into a checkpoint folder: the flag that said so is named, nothing written.
    let out = hlsm(1, &["--method", "fem", "--out", cp.to_str().unwrap()]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "--out {}: a fracture checkpoint's folder",
            cp.display()
        )),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&cp).unwrap().count(), 0);
}

#[test]
fn short_help_counts_and_closed_forms_in_supports() {
    let out = hlsm_ok(1, &["-h"]);
    assert!(text(&out.stdout).contains("Usage"), "{}", text(&out.stdout));
    rejected(
        "count1",
        &["--lattice-size", "2", "-ksp_max_it", "1e3"],
        "PETSc option -ksp_max_it '1e3': expected a whole number from 1 to",
    );
    let cantilever = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/meshes/cantilever.toml"
    ))
    .unwrap();
    let good = "ux = { kind = \"cantilever\", length = 48.0,";
    assert!(cantilever.contains(good));
    let f = scene_file(
        "cf-fix",
        &cantilever.replacen(good, "ux = { kind = \"cantilever\", length = 0.0,", 1),
    );
    rejected(
        "cf-fix-run",
        &[f.to_str().unwrap(), "--lattice-size", "4"],
        "fix[0].ux.length: 0 must be a finite length > 0",
    );
}

#[test]
fn start_up_options_petsc_would_refuse_are_bad_input_before_petsc_starts() {
    // PETSc refused these inside PetscInitialize with its error trace (exit 1), or at its
    // very end after the results were written (`-options_left bad`: exit 0).
    for (tag, option, value, expect) in [
        ("su1", "-options_left", "bad", "expected a logical value"),
        ("su2", "-malloc_debug", "maybe", "expected a logical value"),
        (
            "su3",
            "-log_view",
            "::bad_format",
            "unknown viewer format bad_format",
        ),
        (
            "su4",
            "-petsc_sleep",
            "soon",
            "expected a finite number >= 0",
        ),
    ] {
        rejected(
            tag,
            &["--lattice-size", "2", option, value],
            &format!("the command line: PETSc option {option} {value}: {expect}"),
        );
    }
    // The same from an options file, the environment and a scene's defaults, each named.
    let dir = scratch("su-file");
    let file = dir.join("opts.txt");
    std::fs::write(&file, "-get_total_flops bad\n").unwrap();
    rejected(
        "su5",
        &[
            "--lattice-size",
            "2",
            "-options_file",
            file.to_str().unwrap(),
        ],
        &format!(
            "-options_file {}: PETSc option -get_total_flops bad: expected a logical value",
            file.display()
        ),
    );
    let env_dir = dir.join("env-out");
    let out = mpirun_for(HANG_S)
        .env("PETSC_OPTIONS", "-malloc_debug maybe")
        .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par")])
        .args(["--lattice-size", "2", "--out", env_dir.to_str().unwrap()])
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("PETSC_OPTIONS: PETSc option -malloc_debug maybe: expected a logical value"),
        "{err}"
    );
    assert!(!env_dir.exists());
    // PETSc's start-up file in the working folder: a bad value, a bad line (which left
    // the other ranks waiting 20 s), and -skip_petscrc, which turns it off.
    let rc = scratch("su-petscrc");
    let in_rc = |rc_text: &str, extra: &[&str]| {
        std::fs::write(rc.join(".petscrc"), rc_text).unwrap();
        let out = mpirun_for(HANG_S)
            .current_dir(&*rc)
            .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par")])
            .args(["--lattice-size", "2", "--method", "fem", "--out", "out"])
            .args(extra)
            .output()
            .unwrap();
        (out.status.code(), text(&out.stderr))
    };
    for (rc_text, want) in [
        (
            "-malloc_debug maybe\n",
            ".petscrc: PETSc option -malloc_debug maybe: expected a logical value",
        ),
        (
            "-ksp_type cg -pc_type jacobi\n",
            ".petscrc: line 1: '-pc_type' after -ksp_type's value",
        ),
    ] {
        let (code, err) = in_rc(rc_text, &[]);
        assert_eq!(code, Some(2), "{rc_text}: {err}");
        assert!(err.contains(want), "{rc_text}: {err}");
        assert!(!rc.join("out").exists());
    }
    let (code, err) = in_rc("-malloc_debug maybe\n", &["-skip_petscrc"]);
    assert_eq!(code, Some(0), "{err}");
    // What PETSc would make nothing of, and a solver option's source.
    for (env, args, want) in [
        (
            "-ksp_rtol 1e-9 garbage",
            &[][..],
            "PETSC_OPTIONS: 'garbage' is no option and follows no option",
        ),
        (
            "",
            &["-ksp_max_it 3"],
            "the command line: '-ksp_max_it 3': an option and its value in one word",
        ),
        (
            "-ksp_rtol abc",
            &[],
            "PETSc option -ksp_rtol 'abc': expected a finite number >= 0 (given in PETSC_OPTIONS)",
        ),
        // A type the solver's set-up refuses: PETSc's message names no option, the list
        // of those it read says where each came from.
        (
            "-ksp_type foo",
            &[],
            "(the options PETSc read: -ksp_type foo); -ksp_type given in PETSC_OPTIONS",
        ),
    ] {
        let out = mpirun_for(HANG_S)
            .env("PETSC_OPTIONS", env)
            .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par")])
            .args(["--lattice-size", "2", "--out", env_dir.to_str().unwrap()])
            .args(args)
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{env} {args:?}: {err}");
        assert!(err.contains(want), "{env} {args:?}: {err}");
        assert!(!env_dir.exists());
    }
    let beam =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/beam.toml")).unwrap();
    let scene = dir.join("sleepy.toml");
    std::fs::write(
        &scene,
        format!("{beam}\n[defaults]\npetsc = [\"-petsc_sleep\", \"soon\"]\n"),
    )
    .unwrap();
    rejected(
        "su7",
        &[scene.to_str().unwrap(), "--lattice-size", "2"],
        &format!(
            "{}: defaults.petsc: PETSc option -petsc_sleep soon",
            scene.display()
        ),
    );
    // A line PETSc refuses, inside PetscInitialize on rank 0 alone: the other ranks
    // waited 20 s for it, then the job aborted with exit 1.
    let two = dir.join("two.opts");
    std::fs::write(&two, "-ksp_type cg -pc_type jacobi\n").unwrap();
    rejected(
        "su6",
        &[
            "--lattice-size",
            "2",
            "-options_file",
            two.to_str().unwrap(),
        ],
        "line 1: '-pc_type' after -ksp_type's value: one option per line",
    );
    // Start-up options named like viewers take their own values, not a viewer's.
    let out_dir = dir.join("out");
    for extra in [
        &["-options_view", "false"][..],
        &["-malloc_view_threshold", "0.5"],
        &["-options_left", "no"],
    ] {
        let out = small_fem(&out_dir, extra);
        assert!(out.status.success(), "{extra:?}: {}", text(&out.stderr));
    }
}

#[test]
fn mesh_and_inspect_refuse_flags_that_change_nothing_as_a_run_does() {
    for (args, expect) in [
        (
            &["mesh", "beam", "--seed", "5"][..],
            "--seed: no effect on this run (only structures b and d move particles at random; this run: the mesh command)",
        ),
        (
            &["mesh", "beam", "--calibration", "triangle"],
            "--calibration: no effect on the mesh",
        ),
        (
            &["inspect", "beam", "--method", "fem", "--layout", "b"],
            "--layout: no effect on this run (only hlsm has sub springs and strain DOFs; this run: methods fem)",
        ),
        (
            &["inspect", "beam", "--method", "auto"],
            "method auto chooses a method for a target error, which inspect does not run",
        ),
    ] {
        let out = hlsm(2, args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.matches(expect).count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn an_empty_result_folder_and_a_draw_viewer_with_no_display_are_bad_input() {
    // It wrote the results into the working folder without a word.
    let out = hlsm(2, &["--lattice-size", "2", "--out", ""]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--out '': no folder named"), "{err}");
    assert!(!std::path::Path::new("beam_summary.json").exists());
    // PETSc printed an error on every rank and went on, exit 0.
    let dir = scratch_out("draw");
    let out = mpirun()
        .env_remove("DISPLAY")
        .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par")])
        .args(["--lattice-size", "2", "--out", dir.to_str().unwrap()])
        .args(["-ksp_monitor", "draw"])
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("PETSc option -ksp_monitor draw: a draw viewer opens an X window, and DISPLAY is not set"),
        "{err}"
    );
    assert!(!dir.exists());
}

/// A fracture run of fracture_3pb's small lattice into `out` (20 steps), with `extra`.
fn small_fracture(out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let o = out.to_str().unwrap();
    let args = [
        "fracture_3pb",
        "--lattice-size",
        "16",
        "--steps",
        "20",
        "--out",
        o,
    ];
    hlsm(2, &[&args[..], extra].concat())
}

#[test]
fn a_checkpoint_folder_by_another_name_or_through_a_link_takes_no_results() {
    // The check read the folder's name only (`*_checkpoint`): results, their own
    // checkpoint and a summary went into a renamed checkpoint folder, exit 0.
    let dir = scratch("renamed-checkpoint");
    let ran = small_fracture(&dir.join("run"), &["--method", "lsm"]);
    assert!(ran.status.success(), "{}", text(&ran.stderr));
    let renamed = dir.join("kept");
    std::fs::rename(dir.join("run/fracture_3pb_lsm_checkpoint"), &renamed).unwrap();
    let link = dir.join("link");
    std::os::unix::fs::symlink(&renamed, &link).unwrap();
    let before: Vec<_> = std::fs::read_dir(&renamed).unwrap().collect();
    for (out, expect) in [
        (renamed.clone(), "a fracture checkpoint's folder"),
        (link.clone(), "a fracture checkpoint's folder"),
        (link.join("sub"), "inside the fracture checkpoint's folder"),
    ] {
        let r = small_fracture(&out, &["--method", "fem"]);
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{out:?}: {err}");
        assert!(err.contains(expect), "{out:?}: {err}");
    }
    let json = renamed.join("mine.json");
    let r = hlsm(
        2,
        &[
            "--lattice-size",
            "2",
            "--out",
            dir.join("beam").to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("in a fracture checkpoint's folder"), "{err}");
    assert_eq!(std::fs::read_dir(&renamed).unwrap().count(), before.len());
    // A path through the checkpoint that leads out of it is not inside it.
    let beside = renamed.join("..").join("beside");
    let r = hlsm(
        2,
        &[
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "--out",
            beside.to_str().unwrap(),
        ],
    );
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert!(dir.join("beside/beam_fem.h5").is_file());
    // Another tool's MANIFEST.json makes no checkpoint of a folder.
    let other = dir.join("project");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("MANIFEST.json"), "{\"format\": \"npm\"}").unwrap();
    let ok = hlsm(
        2,
        &[
            "--lattice-size",
            "2",
            "--method",
            "fem",
            "--out",
            other.join("r").to_str().unwrap(),
        ],
    );
    assert!(ok.status.success(), "{}", text(&ok.stderr));
}

#[test]
fn a_folder_where_a_result_file_goes_is_refused_before_solving() {
    // It failed the run at its end: "cannot remove: Is a directory", after solving.
    let dir = scratch("result-in-the-way");
    let fracture = dir.join("fracture");
    std::fs::create_dir_all(fracture.join("fracture_3pb_fem_crack.png")).unwrap();
    let r = small_fracture(&fracture, &["--method", "fem"]);
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("fracture_3pb_fem_crack.png is a folder where a result file goes"),
        "{err}"
    );
    assert!(!text(&r.stdout).contains("step"), "{}", text(&r.stdout));
    let left: Vec<_> = std::fs::read_dir(&fracture).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
    let single = dir.join("single");
    let solve = || {
        hlsm(
            2,
            &["--lattice-size", "2", "--out", single.to_str().unwrap()],
        )
    };
    std::fs::create_dir_all(single.join("beam_lsm.xmf")).unwrap();
    let r = solve();
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("beam_lsm.xmf is a folder where a result file goes"),
        "{err}"
    );
    assert!(!single.join("beam_fem.h5").exists() && !single.join("beam_summary.json").exists());
    // A probe's CSV too (it failed after every method had solved, with exit 1).
    std::fs::remove_dir(single.join("beam_lsm.xmf")).unwrap();
    std::fs::create_dir(single.join("beam_hlsm_uy_axis.csv")).unwrap();
    let r = solve();
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("beam_hlsm_uy_axis.csv is a folder where a result file goes"),
        "{err}"
    );
}

#[test]
fn a_checkpoint_folder_that_takes_no_files_is_refused_before_solving() {
    // Found at the first checkpoint (exit 1, a summary written), after solving to it.
    let dir = scratch("immutable-checkpoint");
    let run = |out: &std::path::Path, extra: &[&str], abort: Option<&str>| {
        let mut c = mpirun();
        if let Some(n) = abort {
            c.env("HLSM_PAR_ABORT_AFTER_CHECKPOINT", n);
        }
        let o = out.to_str().unwrap();
        c.args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par"), "fracture_3pb"])
            .args(["--lattice-size", "16", "--steps", "20", "--method", "lsm"])
            .args(["--checkpoint-every", "5", "--out", o])
            .args(extra)
            .output()
            .unwrap()
    };
    // An unfinished checkpoint (stopped after its first) and a finished one.
    let (unfinished, finished) = (dir.join("unfinished"), dir.join("finished"));
    let _ = run(&unfinished, &[], Some("1"));
    assert!(run(&finished, &[], None).status.success());
    let folders = [&unfinished, &finished].map(|d| d.join("fracture_3pb_lsm_checkpoint"));
    let chattr = |flag: &str| {
        folders.iter().all(|f| {
            std::process::Command::new("chattr")
                .arg(flag)
                .arg(f)
                .status()
                .is_ok_and(|s| s.success())
        })
    };
    if !chattr("+i") {
        chattr("-i");
        eprintln!("skipped: chattr +i failed here");
        return;
    }
    let fresh = run(&unfinished, &[], None);
    let resume = |f: &std::path::Path, out: &std::path::Path| {
        run(out, &["--resume", f.to_str().unwrap()], None)
    };
    let (out_a, out_b) = (dir.join("continued"), dir.join("again"));
    let continued = resume(&folders[0], &out_a);
    let again = resume(&folders[1], &out_b);
    chattr("-i");
    let err = text(&fresh.stderr);
    assert_eq!(fresh.status.code(), Some(2), "{err}");
    assert!(
        err.contains("fracture_3pb_lsm_checkpoint: the checkpoint folder takes no new file"),
        "{err}"
    );
    let err = text(&continued.stderr);
    assert_eq!(continued.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--resume ") && err.contains(": cannot write there ("),
        "{err}"
    );
    assert!(!out_a.exists(), "nothing written");
    // A finished run writes its results again into --out alone: its folder may be kept
    // read-only.
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert!(out_b.join("fracture_3pb_lsm_fracture.h5").is_file());
}
