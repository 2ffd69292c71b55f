//! Fuzz target (run/fuzz state): a fracture checkpoint's state file, read and checked as a
//! continued run checks it beyond the checksums (`State::defect`, for load steps and for
//! events).
#![no_main]
use hlsm_par::fracture::checkpoint::Saved;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(saved) = serde_json::from_slice::<Saved>(data) else {
        return;
    };
    let st = &saved.state;
    for steps in [Some(20), Some(st.steps_done), None] {
        if st.defect(steps).is_none() {
            let _ = st.peak();
            let _ = st.broken();
        }
    }
});
