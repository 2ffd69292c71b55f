//! The PETSc layer on its own: its smoke example runs under mpirun on 1, 2 and 3 ranks,
//! and with BAIJ matrices on 2.
mod common;
use common::*;

#[test]
fn the_petsc_smoke_example_passes_on_1_2_and_3_ranks_and_with_baij_matrices() {
    let example = example("petsc_smoke");
    for (ranks, options) in [
        ("1", &[][..]),
        ("2", &[]),
        ("3", &[]),
        ("2", &["-mat_type", "baij"]),
    ] {
        let out = mpirun()
            .args(["-n", ranks])
            .arg(&example)
            .args(options)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}\n{}",
            text(&out.stdout),
            text(&out.stderr)
        );
        assert!(
            text(&out.stdout).contains(&format!("petsc smoke: {ranks} ranks")),
            "{}",
            text(&out.stdout)
        );
    }
}
