//! Fuzz target (run/fuzz petsc): PETSc arguments (separated by NUL bytes) through the
//! checks made before PETSc starts: stray words, start-up options' values and the files
//! they name (relative to the fuzz folder; a run's result folder `fuzz-out`).
#![no_main]
use hlsm_par::solve::startup;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let tokens: Vec<String> = text.split('\0').map(String::from).collect();
    let _ = startup::stray(&tokens);
    let _ = startup::skips_petscrc(&tokens);
    let _ = startup::pairs(&tokens);
    let _ = startup::check(&tokens, Some(std::path::Path::new("fuzz-out")));
});
