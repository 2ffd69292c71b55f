//! A picture of a scene's lattice: bonds, particles, supports (blue) and loads (red).

use crate::scenes::Scene;
use plotters::prelude::*;
use std::path::Path;

const WIDTH: u32 = 1600;
const MARGIN: f64 = 40.0;

/// Draws `scene` into the PNG file `path` (atomically).
pub fn mesh_png(path: &Path, scene: &Scene) -> Result<(), String> {
    super::write_atomically(path, |tmp| {
        draw(tmp, scene).map_err(|e| format!("{}: {e}", path.display()))
    })
}

fn draw(path: &Path, scene: &Scene) -> Result<(), Box<dyn std::error::Error>> {
    let l = &scene.lattice;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &l.points {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let (w, h) = ((hi[0] - lo[0]).max(1e-300), (hi[1] - lo[1]).max(1e-300));
    let scale = ((WIDTH as f64 - 2.0 * MARGIN) / w).min((WIDTH as f64 - 2.0 * MARGIN) / h);
    let height = (h * scale + 2.0 * MARGIN).ceil() as u32;
    let width = (w * scale + 2.0 * MARGIN).ceil() as u32;
    let px = |p: [f64; 2]| {
        (
            (MARGIN + (p[0] - lo[0]) * scale) as i32,
            (height as f64 - MARGIN - (p[1] - lo[1]) * scale) as i32,
        )
    };
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let bond = RGBColor(150, 150, 150).stroke_width(1);
    for (a, b, _) in l.edges() {
        root.draw(&PathElement::new(
            vec![px(l.points[a]), px(l.points[b])],
            bond,
        ))?;
    }
    if l.points.len() <= 20_000 {
        for p in &l.points {
            root.draw(&Circle::new(px(*p), 1, BLACK.filled()))?;
        }
    }
    for t in &scene.tractions {
        for &[a, b] in &t.edges {
            root.draw(&PathElement::new(
                vec![px(l.points[a]), px(l.points[b])],
                RED.stroke_width(4),
            ))?;
        }
    }
    for f in &scene.fixed {
        root.draw(&Circle::new(px(l.points[f.particle]), 4, BLUE.filled()))?;
    }
    for f in &scene.forces {
        let (x, y) = px(l.points[f.particle]);
        let n = (f.force[0].hypot(f.force[1])).max(1e-300);
        let (dx, dy) = (f.force[0] / n, -f.force[1] / n);
        // The arrow ends at the particle.
        let tail = (x - (60.0 * dx) as i32, y - (60.0 * dy) as i32);
        root.draw(&PathElement::new(vec![tail, (x, y)], RED.stroke_width(3)))?;
        for side in [-1.0, 1.0] {
            let (hx, hy) = (-dx * 0.866 - side * dy * 0.5, -dy * 0.866 + side * dx * 0.5);
            root.draw(&PathElement::new(
                vec![(x, y), (x + (14.0 * hx) as i32, y + (14.0 * hy) as i32)],
                RED.stroke_width(3),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}
