//! A picture of a scene's lattice: bonds, particles, supports (blue), and loads and
//! prescribed displacements (red arrows ending at the particle they act on).

use crate::scenes::Scene;
use plotters::prelude::*;
use std::path::Path;

const WIDTH: u32 = 1600;
const MARGIN: f64 = 40.0;
/// Length of a load's arrow in pixels; a mesh drawing's margin holds it.
const ARROW: f64 = 60.0;
/// A mesh drawing's margin: it holds an arrow on the bounding box's edge, whichever way
/// it points.
const MESH_MARGIN: f64 = ARROW + 20.0;

/// Draws a fractured lattice into the PNG file `path` (atomically): the intact bonds in
/// grey, the `broken` bonds (segments) and the `deleted` triangles in red (paper Fig. 20).
pub fn crack_png(
    path: &Path,
    lattice: &crate::lattice::Lattice,
    broken: &[[[f64; 2]; 2]],
    deleted: &[usize],
) -> Result<(), String> {
    super::write_atomically(path, |tmp| {
        draw_crack(tmp, lattice, broken, deleted).map_err(|e| super::drawing_error(path, e))
    })
}

/// One panel of [`cracks_png`]: a title, a lattice, its broken bonds and deleted triangles.
pub struct CrackPanel<'a> {
    /// Title drawn above the panel.
    pub title: String,
    /// The lattice.
    pub lattice: &'a crate::lattice::Lattice,
    /// Broken bonds.
    pub broken: Vec<[[f64; 2]; 2]>,
    /// Deleted triangles.
    pub deleted: Vec<usize>,
}

/// Draws crack panels one above the other into the PNG file `path` (paper Fig. 20).
pub fn cracks_png(path: &Path, panels: &[CrackPanel<'_>]) -> Result<(), String> {
    super::write_atomically(path, |tmp| {
        draw_panels(tmp, panels).map_err(|e| super::drawing_error(path, e))
    })
}

fn draw_panels(path: &Path, panels: &[CrackPanel<'_>]) -> Result<(), Box<dyn std::error::Error>> {
    const TITLE: u32 = 40;
    let frames: Vec<Frame> = panels
        .iter()
        .map(|p| Frame::of(&p.lattice.points, MARGIN))
        .collect();
    let width = frames.iter().map(|f| f.width).max().unwrap_or(1);
    let height: u32 = frames.iter().map(|f| f.height + TITLE).sum::<u32>().max(1);
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut top = 0;
    for (p, f) in panels.iter().zip(&frames) {
        let (_, rest) = root.split_vertically(top);
        let (area, _) = rest.split_vertically(f.height + TITLE);
        area.draw_text(
            &p.title,
            &("sans-serif", 28).into_font().color(&BLACK),
            (MARGIN as i32, 8),
        )?;
        let (_, body) = area.split_vertically(TITLE);
        draw_crack_on(&body, f, p.lattice, &p.broken, &p.deleted)?;
        top += f.height + TITLE;
    }
    root.present()?;
    Ok(())
}

/// The pixel frame of a lattice's bounding box.
struct Frame {
    lo: [f64; 2],
    margin: f64,
    scale: f64,
    width: u32,
    height: u32,
}

impl Frame {
    fn of(points: &[[f64; 2]], margin: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let (w, h) = ((hi[0] - lo[0]).max(1e-300), (hi[1] - lo[1]).max(1e-300));
        let scale = ((WIDTH as f64 - 2.0 * margin) / w).min((WIDTH as f64 - 2.0 * margin) / h);
        Frame {
            lo,
            margin,
            scale,
            width: (w * scale + 2.0 * margin).ceil() as u32,
            height: (h * scale + 2.0 * margin).ceil() as u32,
        }
    }

    fn px(&self, p: [f64; 2]) -> (i32, i32) {
        (
            (self.margin + (p[0] - self.lo[0]) * self.scale) as i32,
            (self.height as f64 - self.margin - (p[1] - self.lo[1]) * self.scale) as i32,
        )
    }
}

fn draw_crack(
    path: &Path,
    l: &crate::lattice::Lattice,
    broken: &[[[f64; 2]; 2]],
    deleted: &[usize],
) -> Result<(), Box<dyn std::error::Error>> {
    let f = Frame::of(&l.points, MARGIN);
    let root = BitMapBackend::new(path, (f.width, f.height)).into_drawing_area();
    root.fill(&WHITE)?;
    draw_crack_on(&root, &f, l, broken, deleted)?;
    root.present()?;
    Ok(())
}

fn draw_crack_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    f: &Frame,
    l: &crate::lattice::Lattice,
    broken: &[[[f64; 2]; 2]],
    deleted: &[usize],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let bond = RGBColor(170, 170, 170).stroke_width(1);
    for (a, b, _) in l.edges() {
        root.draw(&PathElement::new(
            vec![f.px(l.points[a]), f.px(l.points[b])],
            bond,
        ))?;
    }
    for &t in deleted {
        let v: Vec<(i32, i32)> = l.triangles[t].iter().map(|&p| f.px(l.points[p])).collect();
        root.draw(&Polygon::new(v, RED.filled()))?;
    }
    for [p, q] in broken {
        root.draw(&PathElement::new(
            vec![f.px(*p), f.px(*q)],
            RED.stroke_width(3),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Draws `scene` into the PNG file `path` (atomically).
pub fn mesh_png(path: &Path, scene: &Scene) -> Result<(), String> {
    super::write_atomically(path, |tmp| {
        draw(tmp, scene).map_err(|e| super::drawing_error(path, e))
    })
}

fn draw(path: &Path, scene: &Scene) -> Result<(), Box<dyn std::error::Error>> {
    let l = &scene.lattice;
    let frame = Frame::of(&l.points, MESH_MARGIN);
    let px = |p: [f64; 2]| frame.px(p);
    let root = BitMapBackend::new(path, (frame.width, frame.height)).into_drawing_area();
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
    let mut moved = std::collections::BTreeMap::<usize, [f64; 2]>::new();
    for f in scene.fixed.iter().filter(|f| f.value != 0.0) {
        moved.entry(f.particle).or_default()[f.component.index()] = f.value;
    }
    let loads = scene.forces.iter().map(|f| (f.particle, f.force));
    for (particle, direction) in loads.chain(moved) {
        draw_arrow(&root, px(l.points[particle]), direction)?;
    }
    root.present()?;
    Ok(())
}

/// A red arrow along `direction` (in the scene's axes) ending at the pixel `at`.
fn draw_arrow<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    (x, y): (i32, i32),
    direction: [f64; 2],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let n = direction[0].hypot(direction[1]).max(1e-300);
    let (dx, dy) = (direction[0] / n, -direction[1] / n);
    let tail = (x - (ARROW * dx) as i32, y - (ARROW * dy) as i32);
    root.draw(&PathElement::new(vec![tail, (x, y)], RED.stroke_width(3)))?;
    for side in [-1.0, 1.0] {
        let (hx, hy) = (-dx * 0.866 - side * dy * 0.5, -dy * 0.866 + side * dx * 0.5);
        root.draw(&PathElement::new(
            vec![(x, y), (x + (14.0 * hx) as i32, y + (14.0 * hy) as i32)],
            RED.stroke_width(3),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arrow_onto_any_corner_of_the_body_lies_inside_the_picture() {
        let body = [[0.0, 0.0], [3.0, 1.0]];
        let f = Frame::of(&body, MESH_MARGIN);
        for corner in [[0.0, 0.0], [3.0, 0.0], [0.0, 1.0], [3.0, 1.0]] {
            let (x, y) = f.px(corner);
            for tail in [(x - ARROW as i32, y), (x + ARROW as i32, y)] {
                assert!(
                    tail.0 >= 0 && tail.0 < f.width as i32,
                    "{corner:?}: {tail:?}"
                );
            }
            for tail in [(x, y - ARROW as i32), (x, y + ARROW as i32)] {
                assert!(
                    tail.1 >= 0 && tail.1 < f.height as i32,
                    "{corner:?}: {tail:?}"
                );
            }
        }
    }
}
