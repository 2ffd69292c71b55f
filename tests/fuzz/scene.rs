//! Fuzz target (run/fuzz scene): a scene file's text after 4 bytes that choose the
//! lattice options a command line could give (size, angle, structure, disturbance, seed,
//! row ends, calibration; all 0: the scene's own), built into a lattice of at most 5000
//! particles (a Gmsh scene's mesh is looked for in meshes/).
#![no_main]
use hlsm_par::lattice::generate::Structure;
use hlsm_par::lattice::regular::RowEnds;
use hlsm_par::methods::calibration::Calibration;
use hlsm_par::scenes::file::{Overrides, SceneSource};
use libfuzzer_sys::fuzz_target;

const SIZES: [Option<f64>; 8] = [
    None,
    Some(0.5),
    Some(1.0),
    Some(2.0),
    Some(3.7),
    Some(0.3),
    Some(7.0),
    Some(0.9),
];
const ANGLES: [Option<f64>; 8] = [
    None,
    Some(0.0),
    Some(-90.0),
    Some(30.0),
    Some(45.0),
    Some(17.3),
    Some(90.0),
    Some(-359.0),
];
const STRUCTURES: [Option<Structure>; 5] = [
    None,
    Some(Structure::A),
    Some(Structure::B),
    Some(Structure::C),
    Some(Structure::D),
];
const DISTURBANCES: [Option<f64>; 4] = [None, Some(0.0), Some(0.2), Some(0.49)];
const ROW_ENDS: [Option<RowEnds>; 3] = [None, Some(RowEnds::Half), Some(RowEnds::Obtuse)];
const CALIBRATIONS: [Option<Calibration>; 3] = [
    None,
    Some(Calibration::Lattice),
    Some(Calibration::Triangle),
];

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (k, rest) = data.split_at(4);
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let meshes = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../meshes"));
    let Ok(source) = SceneSource::parse(text, "fuzz.toml", meshes) else {
        return;
    };
    let o = Overrides {
        max_particles: Some(5000),
        lattice_size: SIZES[(k[0] & 7) as usize],
        lattice_angle: ANGLES[((k[0] >> 3) & 7) as usize],
        structure: STRUCTURES[(k[1] % 5) as usize],
        disturbance: DISTURBANCES[((k[1] >> 4) & 3) as usize],
        seed: (k[2] != 0).then_some(k[2] as u64),
        row_ends: ROW_ENDS[(k[3] % 3) as usize],
        calibration: CALIBRATIONS[((k[3] >> 2) % 3) as usize],
        ..Default::default()
    };
    let _ = source.defaults();
    let _ = source.methods(&o);
    let _ = source.lattice_estimate(&o);
    if let Ok(scene) = source.build(&o) {
        let _ = hlsm_par::lattice::quality(&scene.lattice);
    }
});
