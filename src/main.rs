//! `hlsm-par` entry point: MPI start-up, job-wide failure handling, exit codes.

use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

fn main() {
    // PT-Scotch (`--partitioner ptscotch`) is threaded and needs MPI_THREAD_MULTIPLE.
    let Some((universe, _)) = mpi::initialize_with_threading(mpi::Threading::Multiple) else {
        hlsm_par::tell!("hlsm-par: error: MPI could not be initialised");
        std::process::exit(1);
    };
    let world = universe.world();
    let rank = world.rank();
    // A panic on one rank must end the whole job, not leave the others waiting.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        default_hook(info);
        hlsm_par::tell!("hlsm-par [rank {rank}]: fatal: aborting the MPI job");
        SimpleCommunicator::world().abort(101);
    }));
    // The phases agree on failures (`hlsm_par::error::agree`), so an error reaches every
    // rank; one that no other rank saw ends the job (`end_job`).
    let exits = world.duplicate();
    let result = utf8_args().and_then(|args| hlsm_par::app::run(&world, &args));
    let result = result.and_then(|()| match hlsm_par::stdout_failure() {
        Some(e) => Err(hlsm_par::error::Error::Output(format!(
            "standard output: {e} (what was printed is lost)"
        ))),
        None => Ok(()),
    });
    let code = hlsm_par::error::end_job(&world, &exits, result, hlsm_par::error::EXIT_GRACE);
    if hlsm_par::io::hdf5::holds_unclosed_file() {
        // HDF5's clean-up inside MPI_Finalize would crash on the file (the error is
        // printed): end without it.
        world.abort(code.max(1));
    }
    drop(universe);
    std::process::exit(code);
}

/// The command line, refused if an argument is not UTF-8 (its bytes shown escaped).
fn utf8_args() -> Result<Vec<String>, hlsm_par::error::Error> {
    std::env::args_os()
        .enumerate()
        .map(|(k, a)| {
            a.into_string().map_err(|a| {
                hlsm_par::error::Error::Input(format!(
                    "argument {k} ({a:?}) is not UTF-8 text: give names and values in UTF-8"
                ))
            })
        })
        .collect()
}
