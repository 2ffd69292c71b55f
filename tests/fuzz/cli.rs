//! Fuzz target (run/fuzz cli): the command line, its arguments separated by NUL bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut args = vec!["hlsm-par".to_string()];
    args.extend(text.split('\0').map(String::from));
    let _ = hlsm_par::cli::parse(&args);
});
