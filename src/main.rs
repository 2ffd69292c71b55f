//! `hlsm-par` entry point: MPI start-up, job-wide failure handling, exit codes.

use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

fn main() {
    let Some(universe) = mpi::initialize() else {
        eprintln!("error: MPI could not be initialised");
        std::process::exit(1);
    };
    let world = universe.world();
    let rank = world.rank();
    // A panic on one rank must end the whole job, not leave the others waiting.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        default_hook(info);
        eprintln!("[rank {rank}] fatal: aborting the MPI job");
        SimpleCommunicator::world().abort(101);
    }));
    let args: Vec<String> = std::env::args().collect();
    let code = match hlsm_par::app::run(&world, &args) {
        Ok(()) => 0,
        Err(e) if e.is_collective() => {
            if rank == 0 {
                eprintln!("hlsm-par: {e}");
            }
            e.exit_code()
        }
        Err(e) => {
            eprintln!("hlsm-par [rank {rank}]: {e}");
            world.abort(e.exit_code());
        }
    };
    drop(universe);
    std::process::exit(code);
}
