//! Fuzz target (run/fuzz polygon): a polygon scene whose outer loop and holes come from the
//! bytes (after 4 that choose the lattice size, structure, angle, seed and whether points
//! lie on a 1/8 grid; two bytes 0xff end a loop; a point is two little-endian i16 / 8),
//! built into a lattice of at most 5000 particles.
#![no_main]
use hlsm_par::lattice::generate::Structure;
use hlsm_par::scenes::file::{Overrides, SceneSource};
use libfuzzer_sys::fuzz_target;

const SIZES: [f64; 8] = [0.5, 1.0, 2.0, 3.7, 0.3, 7.0, 0.9, 1.3];
const STRUCTURES: [Structure; 4] = [Structure::A, Structure::B, Structure::C, Structure::D];
const ANGLES: [f64; 4] = [0.0, 30.0, -90.0, 13.7];

fn loops(k: &[u8], rest: &[u8]) -> Vec<Vec<[f64; 2]>> {
    let on_grid = k[3] & 1 == 1;
    let coord = |b: &[u8]| {
        let v = i16::from_le_bytes([b[0], b[1]]) as f64 / 8.0;
        if on_grid {
            v
        } else {
            v + b[0] as f64 * 1e-7
        }
    };
    let mut loops = vec![vec![]];
    let mut i = 0;
    while i + 4 <= rest.len() {
        if rest[i] == 0xff && rest[i + 1] == 0xff {
            loops.push(vec![]);
            i += 2;
            continue;
        }
        let p = [coord(&rest[i..i + 2]), coord(&rest[i + 2..i + 4])];
        loops.last_mut().unwrap().push(p);
        i += 4;
    }
    loops
}

fn toml_loop(l: &[[f64; 2]]) -> String {
    let points: Vec<String> = l
        .iter()
        .map(|p| format!("[{:?}, {:?}]", p[0], p[1]))
        .collect();
    format!("[{}]", points.join(", "))
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let (k, rest) = data.split_at(4);
    let loops = loops(k, rest);
    let holes: Vec<String> = loops[1..].iter().map(|l| toml_loop(l)).collect();
    let text = format!(
        "name = \"fuzz\"\ndescription = \"fuzz\"\n[geometry]\nshape = \"polygon\"\n\
         outer = {}\nholes = [{}]\n[lattice]\nsize = {:?}\n\
         [material]\nE = 1000.0\nnu = 0.25\nplane = \"stress\"\n\
         [[fix]]\non = \"edge0\"\nux = 0.0\nuy = 0.0\n\
         [[load]]\non = \"edge1\"\ntraction = [1.0, 0.0]\n",
        toml_loop(&loops[0]),
        holes.join(", "),
        SIZES[(k[0] & 7) as usize],
    );
    let Ok(source) = SceneSource::parse(&text, "fuzz.toml", std::path::Path::new(".")) else {
        return;
    };
    let o = Overrides {
        max_particles: Some(5000),
        structure: Some(STRUCTURES[(k[1] % 4) as usize]),
        lattice_angle: Some(ANGLES[((k[1] >> 2) % 4) as usize]),
        seed: Some(k[2] as u64),
        ..Default::default()
    };
    if let Ok(scene) = source.build(&o) {
        let _ = hlsm_par::lattice::quality(&scene.lattice);
    }
});
