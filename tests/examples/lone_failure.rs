//! The end of a job on 2 ranks, run under `mpirun` by `tests/bad_input.rs`: with the
//! argument `alone`, rank 1 fails while rank 0 waits in a collective that rank 1 never
//! joins (a failure no other rank saw); with `together`, both ranks fail at one point
//! (one error, the other rank told); with `astray`, rank 1 fails and meets the others at
//! another agreement than theirs (as after a PETSc call that failed on one rank only).
//! All go through `hlsm_par::error::end_job` as the program does, with a grace of 2 s:
//! `alone` and `astray` must end the whole job, `together` must end normally with the
//! error's exit code.

use hlsm_par::error::{end_job, Error};
use hlsm_par::petsc::Petsc;
use mpi::traits::*;
use std::time::Duration;

fn main() {
    let universe = mpi::initialize().expect("MPI starts");
    let world = universe.world();
    let exits = world.duplicate();
    let mode = std::env::args().nth(1).unwrap_or_default();
    let rank = world.rank();
    let result = {
        let _petsc = Petsc::init(&world, &["lone_failure".to_string()]).expect("PETSc starts");
        match (mode.as_str(), rank) {
            ("alone", 1) => Err(Error::Output("rank 1 could not write its part".into())),
            ("alone", _) => {
                world.barrier();
                Ok(())
            }
            ("together", _) => {
                let mine = if rank == 1 {
                    Err(Error::Output("rank 1 could not write its part".into()))
                } else {
                    Ok(())
                };
                hlsm_par::error::agree(&world, mine)
            }
            ("astray", 1) => hlsm_par::error::agree(
                &world,
                Err::<(), _>(Error::Output("rank 1 could not write its part".into())),
            ),
            ("astray", _) => hlsm_par::error::agree(&world, Ok(())),
            _ => panic!("mode: alone, together or astray"),
        }
    };
    let code = end_job(&world, &exits, result, Duration::from_secs(2));
    drop(universe);
    std::process::exit(code);
}
