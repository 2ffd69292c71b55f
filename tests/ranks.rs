//! The beam gives the same displacements on 1, 2 and 3 ranks for every method.
mod common;
use common::*;

#[test]
fn beam_is_independent_of_the_number_of_ranks() {
    let mut first: Option<Vec<(String, Vec<f64>)>> = None;
    for ranks in [1, 2, 3] {
        let dir = scratch(&format!("ranks{ranks}"));
        let d = dir.to_str().unwrap();
        hlsm_ok(
            ranks,
            &["--lattice-size", "0.5", "--out", d, "-ksp_rtol", "1e-12"],
        );
        let fields: Vec<(String, Vec<f64>)> = ["fem", "lsm", "hlsm"]
            .iter()
            .map(|m| {
                let file = dir.join(format!("beam_{m}.h5"));
                (m.to_string(), dataset(&file, "fields/displacement"))
            })
            .collect();
        for run in summary(&dir.join("beam_summary.json")).runs {
            assert_eq!(run.ranks, ranks);
        }
        match &first {
            None => first = Some(fields),
            Some(reference) => {
                for ((m, a), (_, b)) in reference.iter().zip(&fields) {
                    let d = rel_diff(a, b);
                    assert!(d < 1e-8, "{m} on {ranks} ranks differs by {d:e}");
                }
            }
        }
    }
}
