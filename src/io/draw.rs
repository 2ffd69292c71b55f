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

/// The grey of an intact bond in a crack drawing.
const BOND_GREY: u8 = 170;

/// The bonds of a lattice drawn in grey on white, a byte a pixel, without smoothing: a
/// pixel is grey when any bond crosses it, so layers each rank draws of its own bonds,
/// joined by the smallest value per pixel, are the layer of all the bonds, whatever the
/// ranks and the order.
#[derive(Clone, Debug, PartialEq)]
pub struct BondLayer {
    frame: Frame,
    /// The pixels, row by row from the top.
    pub pixels: Vec<u8>,
}

impl BondLayer {
    /// A white layer over the bounding box `lo`..`hi` of a lattice's particles.
    pub fn new(lo: [f64; 2], hi: [f64; 2]) -> Self {
        let frame = Frame::of_box(lo, hi, MARGIN);
        let pixels = vec![255; frame.width as usize * frame.height as usize];
        BondLayer { frame, pixels }
    }

    /// The layer of every bond of `lattice`.
    pub fn of(lattice: &crate::lattice::Lattice) -> Self {
        let (lo, hi) = bounding_box(&lattice.points);
        let mut layer = BondLayer::new(lo, hi);
        for (a, b, _) in lattice.edges() {
            layer.bond(lattice.points[a], lattice.points[b]);
        }
        layer
    }

    /// Draws the bond from `p` to `q` (the same pixels either way).
    pub fn bond(&mut self, p: [f64; 2], q: [f64; 2]) {
        let (a, b) = (self.frame.px(p), self.frame.px(q));
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        let (w, h) = (self.frame.width as i32, self.frame.height as i32);
        for (x, y) in line_pixels(a, b) {
            if (0..w).contains(&x) && (0..h).contains(&y) {
                let at = y as usize * w as usize + x as usize;
                self.pixels[at] = self.pixels[at].min(BOND_GREY);
            }
        }
    }

    fn rgb(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|&v| [v, v, v]).collect()
    }
}

/// The pixels of the segment `a`..`b` (Bresenham's line, all octants).
fn line_pixels(a: (i32, i32), b: (i32, i32)) -> Vec<(i32, i32)> {
    let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
    let (sx, sy) = ((b.0 - a.0).signum(), (b.1 - a.1).signum());
    let (mut x, mut y, mut err) = (a.0, a.1, dx + dy);
    let mut out = Vec::with_capacity((dx - dy) as usize + 1);
    loop {
        out.push((x, y));
        if (x, y) == b {
            return out;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// The smallest and largest coordinates of `points`.
pub fn bounding_box(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    (lo, hi)
}

/// One drawing of a fractured lattice: a title, its bonds, the broken bonds (segments)
/// and the deleted triangles, in red (paper Fig. 20).
pub struct CrackPanel {
    /// Title drawn above the panel (none: no title row).
    pub title: Option<String>,
    /// The intact lattice's bonds.
    pub bonds: BondLayer,
    /// Broken bonds.
    pub broken: Vec<[[f64; 2]; 2]>,
    /// Deleted triangles.
    pub deleted: Vec<[[f64; 2]; 3]>,
}

/// Draws crack panels one above the other into the PNG file `path` (atomically).
pub fn cracks_png(path: &Path, panels: &[CrackPanel]) -> Result<(), String> {
    super::write_atomically(path, |tmp| {
        draw_panels(tmp, panels).map_err(|e| super::drawing_error(path, e))
    })
}

fn draw_panels(path: &Path, panels: &[CrackPanel]) -> Result<(), Box<dyn std::error::Error>> {
    let title_height = |p: &CrackPanel| if p.title.is_some() { 40 } else { 0 };
    let width = panels
        .iter()
        .map(|p| p.bonds.frame.width)
        .max()
        .unwrap_or(1);
    let height = panels
        .iter()
        .map(|p| p.bonds.frame.height + title_height(p))
        .sum::<u32>()
        .max(1);
    let mut backend = BitMapBackend::new(path, (width, height));
    let mut top = 0;
    let mut tops = Vec::new();
    backend.blit_bitmap(
        (0, 0),
        (width, height),
        &vec![255; width as usize * height as usize * 3],
    )?;
    for p in panels {
        let f = &p.bonds.frame;
        let at = top + title_height(p);
        backend.blit_bitmap((0, at as i32), (f.width, f.height), &p.bonds.rgb())?;
        tops.push(top);
        top = at + f.height;
    }
    let root = backend.into_drawing_area();
    for (p, &top) in panels.iter().zip(&tops) {
        let (_, rest) = root.split_vertically(top);
        let (area, _) = rest.split_vertically(p.bonds.frame.height + title_height(p));
        if let Some(title) = &p.title {
            area.draw_text(
                title,
                &("sans-serif", 28).into_font().color(&BLACK),
                (MARGIN as i32, 8),
            )?;
        }
        let (_, body) = area.split_vertically(title_height(p));
        draw_cracks_on(&body, &p.bonds.frame, &p.broken, &p.deleted)?;
    }
    root.present()?;
    Ok(())
}

/// The pixel frame of a lattice's bounding box.
#[derive(Clone, Debug, PartialEq)]
struct Frame {
    lo: [f64; 2],
    margin: f64,
    scale: f64,
    width: u32,
    height: u32,
}

impl Frame {
    fn of(points: &[[f64; 2]], margin: f64) -> Self {
        let (lo, hi) = bounding_box(points);
        Frame::of_box(lo, hi, margin)
    }

    fn of_box(lo: [f64; 2], hi: [f64; 2], margin: f64) -> Self {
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

/// The broken bonds and deleted triangles in red over a panel's bonds.
fn draw_cracks_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    f: &Frame,
    broken: &[[[f64; 2]; 2]],
    deleted: &[[[f64; 2]; 3]],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    for t in deleted {
        let v: Vec<(i32, i32)> = t.iter().map(|&p| f.px(p)).collect();
        root.draw(&Polygon::new(v, RED.filled()))?;
    }
    for [p, q] in broken {
        root.draw(&PathElement::new(
            vec![f.px(*p), f.px(*q)],
            RED.stroke_width(3),
        ))?;
    }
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
    fn a_line_runs_pixel_to_neighbouring_pixel_from_end_to_end() {
        for b in [(7, 3), (-5, 9), (0, -4), (6, 0), (-8, -8), (0, 0)] {
            let line = line_pixels((0, 0), b);
            assert_eq!((line[0], *line.last().unwrap()), ((0, 0), b));
            assert_eq!(line.len() as i32, b.0.abs().max(b.1.abs()) + 1, "{b:?}");
            for w in line.windows(2) {
                let step = ((w[1].0 - w[0].0).abs(), (w[1].1 - w[0].1).abs());
                assert!(step.0 <= 1 && step.1 <= 1 && step != (0, 0), "{b:?}");
            }
        }
    }

    /// The crack drawing of a run on several ranks joins layers each drew of its own
    /// triangles' bonds: they must give the whole lattice's layer, pixel for pixel.
    #[test]
    fn layers_of_parts_of_the_bonds_join_into_the_layer_of_all() {
        let mut points = Vec::new();
        for j in 0..5 {
            for i in 0..7 {
                points.push([i as f64 * 1.3 + 0.4 * (j % 2) as f64, j as f64 * 1.1]);
            }
        }
        let mut triangles = Vec::new();
        for j in 0..4 {
            for i in 0..6 {
                let p = j * 7 + i;
                triangles.push([p, p + 1, p + 8]);
                triangles.push([p, p + 8, p + 7]);
            }
        }
        let lattice = crate::lattice::Lattice { points, triangles };
        let whole = BondLayer::of(&lattice);
        assert!(whole.pixels.contains(&BOND_GREY) && whole.pixels.contains(&255));
        let (lo, hi) = bounding_box(&lattice.points);
        // Three "ranks" with every third triangle each, its edges drawn backwards.
        let mut joined = vec![255u8; whole.pixels.len()];
        for rank in 0..3 {
            let mut part = BondLayer::new(lo, hi);
            for t in lattice.triangles.iter().skip(rank).step_by(3) {
                for e in 0..3 {
                    part.bond(lattice.points[t[(e + 1) % 3]], lattice.points[t[e]]);
                }
            }
            for (j, p) in joined.iter_mut().zip(&part.pixels) {
                *j = (*j).min(*p);
            }
        }
        assert!(joined == whole.pixels, "the joined layer differs");
    }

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
