//! Bad input: a one-line message, exit code 2, and no output written.
mod common;
use common::*;

fn rejected(name: &str, args: &[&str], expect: &str) {
    let dir = scratch(name).join("out");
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
fn lattice_size_not_positive_or_larger_than_the_body() {
    rejected("l0", &["--lattice-size", "0"], "--lattice-size 0");
    rejected("l1", &["--lattice-size", "-2"], "--lattice-size -2");
    rejected("l2", &["--lattice-size", "7"], "larger than the body");
}

#[test]
fn unknown_flag_or_value() {
    rejected("f0", &["--methd", "fem"], "unknown option --methd");
    rejected("f1", &["--method", "xfem"], "--method xfem");
    rejected("f2", &["--layout", "e"], "--layout e");
    rejected("f3", &["stray"], "no scene 'stray'");
    rejected("f4", &["beam", "extra"], "unexpected argument extra");
}

#[test]
fn help_explains_both_kinds_of_options() {
    let out = hlsm_ok(1, &["--help"]);
    let s = text(&out.stdout);
    assert!(s.contains("--lattice-size") && s.contains("-pc_factor_mat_solver_type mumps"));
}

fn scene_file(name: &str, text: &str) -> std::path::PathBuf {
    let dir = scratch(name);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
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
    let p = scene_file(
        "free_body",
        &SCENE.replace("ux = 0.0\nuy = 0.0", "uy = 0.0"),
    );
    rejected(
        "sf",
        &[p.to_str().unwrap()],
        "not constrained against rigid motion",
    );
    let p = scene_file("big_lattice", &SCENE.replace("size = 1.0", "size = 3.0"));
    rejected("sl", &[p.to_str().unwrap()], "larger than the body");
    rejected("sm", &["meshes/nowhere.toml"], "meshes/nowhere.toml");
}
