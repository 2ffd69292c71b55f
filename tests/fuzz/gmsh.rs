//! Fuzz target (run/fuzz gmsh): the Gmsh reader on any bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = hlsm_par::lattice::gmsh::parse(data, 20_000);
});
