//! `hlsm-par` entry point: MPI start-up, job-wide failure handling, exit codes.

use hlsm_par::Error;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

fn main() {
    // PT-Scotch (`--partitioner ptscotch`) is threaded and needs MPI_THREAD_MULTIPLE.
    let Some((universe, _)) = mpi::initialize_with_threading(mpi::Threading::Multiple) else {
        eprintln!("hlsm-par: error: MPI could not be initialised");
        std::process::exit(1);
    };
    let world = universe.world();
    let rank = world.rank();
    // A panic on one rank must end the whole job, not leave the others waiting.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        default_hook(info);
        eprintln!("hlsm-par [rank {rank}]: fatal: aborting the MPI job");
        SimpleCommunicator::world().abort(101);
    }));
    let args: Vec<String> = std::env::args().collect();
    // Every error reaches here on every rank (the phases agree on failures, see
    // `hlsm_par::error::agree`): the rank that has it prints it, all exit with its code.
    let code = match hlsm_par::app::run(&world, &args) {
        Ok(()) => 0,
        Err(Error::Elsewhere(code)) => code,
        Err(e) => {
            let who = if world.size() > 1 {
                format!(" [rank {rank}]")
            } else {
                String::new()
            };
            eprintln!("hlsm-par{who}: {e}");
            e.exit_code()
        }
    };
    drop(universe);
    std::process::exit(code);
}
