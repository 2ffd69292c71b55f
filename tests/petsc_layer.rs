//! The PETSc layer on its own: its smoke example runs under mpirun on 1 and 2 ranks.
mod common;
use common::*;

#[test]
fn the_petsc_smoke_example_solves_a_laplacian_on_1_and_2_ranks() {
    let example = example("petsc_smoke");
    for ranks in ["1", "2"] {
        let out = mpirun().args(["-n", ranks]).arg(&example).output().unwrap();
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
