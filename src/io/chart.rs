//! Charts drawn in Rust (plotters): PNG and SVG with labelled axes, a legend and log
//! scales, plus the CSV of the data behind each chart. Line charts use the Okabe-Ito
//! colours (distinct for colour-blind readers, yellow left out: it vanishes on white) and
//! a marker shape per series, so they stay apart in grey; [`Grid`] draws a labelled
//! table of coloured cells.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Coordinates past this magnitude are left out of a chart, like non-finite ones: the
/// axes' ticks of a range near `f64::MAX` overflow (plotters then never returns).
pub const LARGEST: f64 = 1e300;
/// A range narrower than this fraction of its magnitude is drawn as a flat one (its ticks
/// would not be apart).
const SMALLEST_SPAN: f64 = 1e-12;

/// The files a chart (or grid) named `NAME` writes are `NAME.EXT` for each of these.
pub const CHART_FILES: [&str; 3] = ["png", "svg", "csv"];

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points `(x, y)`; non-finite ones, those past [`LARGEST`] and, on a log axis,
    /// non-positive ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Draw markers only, no line.
    pub markers_only: bool,
    /// Palette colour (default: the series' position).
    pub color: Option<usize>,
    /// Marker shape (default: the colour's).
    pub shape: Option<usize>,
    /// Leave it out of the legend.
    pub unlabelled: bool,
}

impl Series {
    /// A line with markers.
    pub fn line(name: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.to_string(),
            points,
            markers_only: false,
            color: None,
            shape: None,
            unlabelled: false,
        }
    }

    /// Markers only.
    pub fn markers(name: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.to_string(),
            points,
            markers_only: true,
            color: None,
            shape: None,
            unlabelled: false,
        }
    }

    /// The same series in palette colour `c`.
    pub fn colored(mut self, c: usize) -> Self {
        self.color = Some(c);
        self
    }

    /// The same series with marker shape `k` (to tell apart series of one colour).
    pub fn shaped(mut self, k: usize) -> Self {
        self.shape = Some(k);
        self
    }

    /// The same series without a legend entry.
    pub fn unlabelled(mut self) -> Self {
        self.unlabelled = true;
        self
    }
}

/// A 2D chart.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The lines.
    pub series: Vec<Series>,
}

/// A log axis' tick: two significant digits, plain for ordinary magnitudes (`40`,
/// `0.05`), with an exponent beyond them (`2.0e-7`).
pub fn tick(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let s = format!("{:.*}", (1 - e).max(0) as usize, x);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.1e}")
    }
}

/// A linear axis' tick at `v` on an axis spanning `span`: as many digits as the span
/// resolves (a hundredth of it), plain for ordinary spans, with an exponent for small
/// or large ones (`-1.5e-4`), and rounding noise (`-0`) shown as 0. Three fixed decimals
/// showed every tick of an axis spanning 2e-7 as 0.
pub fn linear_tick(v: f64, span: f64) -> String {
    let span = span.abs();
    if !v.is_finite() || !span.is_finite() || span == 0.0 {
        return format!("{v}");
    }
    let e_span = span.log10().floor() as i32;
    let unit = 10f64.powi(e_span - 2);
    let v = (v / unit).round() * unit;
    if v == 0.0 {
        return "0".into();
    }
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (-3..5).contains(&e_span) {
        return trim(format!("{:.*}", (2 - e_span).max(0) as usize, v));
    }
    let digits = (v.abs().log10().floor() as i32 - e_span + 2).clamp(0, 6) as usize;
    let s = format!("{:.*e}", digits, v);
    let (mantissa, exponent) = s.split_once('e').expect("an exponent");
    format!("{}e{exponent}", trim(mantissa.to_string()))
}

/// Where a legend of `rows` entries hides the fewest of `points` (as fractions of the
/// plotting area, y up): the corner whose box, a third of the width wide and 6 % of the
/// height per entry tall, holds the fewest; the upper right on a tie. (Always upper
/// right, it hid a curve's peak.)
pub fn legend_corner(points: &[(f64, f64)], rows: usize) -> SeriesLabelPosition {
    use SeriesLabelPosition::{LowerLeft, LowerRight, UpperLeft, UpperRight};
    let (w, h) = (0.36, (0.06 * rows as f64 + 0.04).min(1.0));
    let covered = |c: &SeriesLabelPosition| {
        let (right, upper) = (
            matches!(c, UpperRight | LowerRight),
            matches!(c, UpperRight | UpperLeft),
        );
        points
            .iter()
            .filter(|&&(x, y)| {
                (if right { x >= 1.0 - w } else { x <= w })
                    && (if upper { y >= 1.0 - h } else { y <= h })
            })
            .count()
    };
    [UpperRight, UpperLeft, LowerRight, LowerLeft]
        .into_iter()
        .min_by_key(covered)
        .expect("four corners")
}

/// Okabe-Ito colours without yellow, the darkest first.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(0, 0, 0),       // black
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
];

/// The colour of palette position `i`.
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A marker of shape `i` (circle, triangle, square, diamond) at `at`.
fn marker<DB: DrawingBackend>(
    i: usize,
    at: (i32, i32),
    size: i32,
    style: ShapeStyle,
) -> DynElement<'static, DB, (i32, i32)> {
    let (x, y) = at;
    match i % 4 {
        0 => Circle::new((x, y), size, style).into_dyn(),
        1 => Polygon::new(
            vec![
                (x, y - size - 1),
                (x - size - 1, y + size),
                (x + size + 1, y + size),
            ],
            style,
        )
        .into_dyn(),
        2 => Rectangle::new([(x - size, y - size), (x + size, y + size)], style).into_dyn(),
        _ => Polygon::new(
            vec![
                (x, y - size - 2),
                (x + size + 1, y),
                (x, y + size + 2),
                (x - size - 1, y),
            ],
            style,
        )
        .into_dyn(),
    }
}

fn font() -> Result<(), String> {
    static FONT: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    FONT.get_or_init(|| {
        let path = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
        let bytes =
            std::fs::read(path).map_err(|e| format!("{path}: {e} (install fonts-dejavu-core)"))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{path}: not a usable font"))
    })
    .clone()
}

impl Chart {
    fn transform(&self, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        let tx = if self.log_x {
            (x > 0.0).then(|| x.log10())?
        } else {
            x
        };
        let ty = if self.log_y {
            (y > 0.0).then(|| y.log10())?
        } else {
            y
        };
        let drawable = |v: f64| v.abs() <= LARGEST;
        (drawable(tx) && drawable(ty)).then_some((tx, ty))
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().filter_map(|&p| self.transform(p)))
            .collect();
        let span = |v: Vec<f64>, log: bool| {
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            if !lo.is_finite() {
                return (0.0, 1.0);
            }
            // A range too narrow for its axis' ticks is drawn as a flat one.
            let narrow = hi - lo <= (SMALLEST_SPAN * lo.abs().max(hi.abs())).max(f64::MIN_POSITIVE);
            if !narrow {
                let pad = 0.05 * (hi - lo);
                return (lo - pad, hi + pad);
            }
            let mid = 0.5 * (lo + hi);
            let pad = if log { 0.5 } else { 0.5 * mid.abs().max(1e-12) };
            (mid - pad, mid + pad)
        };
        (
            span(pts.iter().map(|p| p.0).collect(), self.log_x),
            span(pts.iter().map(|p| p.1).collect(), self.log_y),
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 26))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(100)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        let fmt = |log: bool, span: f64| {
            move |v: &f64| {
                if log {
                    tick(10f64.powf(*v))
                } else {
                    linear_tick(*v, span)
                }
            }
        };
        let (fx, fy) = (fmt(self.log_x, x1 - x0), fmt(self.log_y, y1 - y0));
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(("sans-serif", 18))
            .axis_desc_style(("sans-serif", 20))
            .draw()
            .map_err(e)?;
        for (i, s) in self.series.iter().enumerate() {
            let k = s.color.unwrap_or(i);
            let shape = s.shape.unwrap_or(k);
            let style = color(k).filled();
            let pts: Vec<(f64, f64)> = s.points.iter().filter_map(|&p| self.transform(p)).collect();
            if !s.markers_only {
                chart
                    .draw_series(LineSeries::new(pts.clone(), color(k).stroke_width(2)))
                    .map_err(e)?;
            }
            let drawn = chart
                .draw_series(
                    pts.iter()
                        .map(|&p| EmptyElement::at(p) + marker::<DB>(shape, (0, 0), 5, style)),
                )
                .map_err(e)?;
            if !s.unlabelled {
                drawn
                    .label(&s.name)
                    .legend(move |(x, y)| marker::<DB>(shape, (x + 10, y), 5, style));
            }
        }
        let points: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().filter_map(|&p| self.transform(p)))
            .map(|(x, y)| ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0)))
            .collect();
        let labelled = self.series.iter().filter(|s| !s.unlabelled).count();
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(legend_corner(&points, labelled))
            .draw()
            .map_err(e)?;
        root.present().map_err(e)
    }

    /// Writes `DIR/NAME.png`, `DIR/NAME.svg` and `DIR/NAME.csv` (`series,x,y`).
    pub fn write(&self, dir: &Path, name: &str) -> Result<(), String> {
        font()?;
        let png = dir.join(format!("{name}.png"));
        crate::io::write_atomically(&png, |tmp| {
            self.draw(BitMapBackend::new(tmp, (1200, 800)).into_drawing_area())
                .map_err(|e| crate::io::drawing_error(&png, e))
        })?;
        let svg = dir.join(format!("{name}.svg"));
        crate::io::write_atomically(&svg, |tmp| {
            self.draw(SVGBackend::new(tmp, (1200, 800)).into_drawing_area())
                .map_err(|e| crate::io::drawing_error(&svg, e))
        })?;
        let mut csv = String::from("series,x,y\n");
        for s in &self.series {
            for (x, y) in &s.points {
                csv += &format!("{},{x:e},{y:e}\n", s.name.replace(',', ";"));
            }
        }
        crate::io::write_text(&dir.join(format!("{name}.csv")), &csv)
    }
}

/// One cell of a [`Grid`].
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// A measured value, coloured on the grid's log scale.
    Value(f64),
    /// Did not work, with a short reason.
    Failed(String),
    /// Not run.
    Empty,
}

/// A labelled table of cells: rows and columns named, a value's colour on a log scale
/// (viridis: its lightness grows monotonically, so it reads in grey too) and its number
/// written in the cell; failed cells marked with an `x` and their reason.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Title.
    pub title: String,
    /// Row labels, top to bottom.
    pub rows: Vec<String>,
    /// Column labels, left to right.
    pub columns: Vec<String>,
    /// What the columns are, with units.
    pub column_label: String,
    /// What a value is, with units.
    pub value_label: String,
    /// `cells[row][column]`.
    pub cells: Vec<Vec<Cell>>,
    /// How a value is written in its cell.
    pub format: fn(f64) -> String,
}

/// Viridis at `t` in [0, 1] (dark blue to yellow), by linear interpolation of 5 anchors.
pub fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let k = (t.floor() as usize).min(3);
    let f = t - k as f64;
    let (a, b) = (ANCHORS[k], ANCHORS[k + 1]);
    let mix = |x: f64, y: f64| (x + f * (y - x)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl Grid {
    fn value_range(&self) -> (f64, f64) {
        let logs = self.cells.iter().flatten().filter_map(|c| match c {
            Cell::Value(v) if *v > 0.0 && v.is_finite() => Some(v.log10()),
            _ => None,
        });
        let (lo, hi) = logs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        if lo.is_finite() {
            (lo, hi.max(lo + 1e-9))
        } else {
            (0.0, 1.0)
        }
    }

    fn size(&self) -> (u32, u32) {
        (1400, 70 + 44 * self.rows.len() as u32 + 150)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (w, _) = self.size();
        let (left, top, cell_h) = (250i32, 70i32, 44i32);
        let cols = self.columns.len().max(1) as i32;
        let cell_w = (w as i32 - left - 30) / cols;
        let centred = |size: u32| {
            ("sans-serif", size)
                .into_font()
                .into_text_style(&root)
                .pos(Pos::new(HPos::Center, VPos::Center))
        };
        root.draw(&Text::new(
            self.title.clone(),
            (w as i32 / 2, 30),
            centred(26),
        ))
        .map_err(e)?;
        let (lo, hi) = self.value_range();
        for (r, row) in self.cells.iter().enumerate() {
            let y = top + r as i32 * cell_h;
            let label = ("sans-serif", 18)
                .into_font()
                .into_text_style(&root)
                .pos(Pos::new(HPos::Right, VPos::Center));
            root.draw(&Text::new(
                self.rows[r].clone(),
                (left - 10, y + cell_h / 2),
                label,
            ))
            .map_err(e)?;
            for (c, cell) in row.iter().enumerate() {
                let x = left + c as i32 * cell_w;
                let (fill, text, dark) = match cell {
                    Cell::Value(v) => {
                        let t = (v.max(1e-300).log10() - lo) / (hi - lo);
                        (viridis(t), (self.format)(*v), t < 0.6)
                    }
                    Cell::Failed(why) => (RGBColor(225, 225, 225), format!("x {why}"), false),
                    Cell::Empty => (WHITE, String::new(), false),
                };
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell_w, y + cell_h)],
                    fill.filled(),
                ))
                .map_err(e)?;
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell_w, y + cell_h)],
                    WHITE.stroke_width(2),
                ))
                .map_err(e)?;
                let ink = if dark { WHITE } else { BLACK };
                root.draw(&Text::new(
                    text,
                    (x + cell_w / 2, y + cell_h / 2),
                    centred(14).color(&ink),
                ))
                .map_err(e)?;
            }
        }
        let bottom = top + self.rows.len() as i32 * cell_h;
        for (c, name) in self.columns.iter().enumerate() {
            let x = left + c as i32 * cell_w + cell_w / 2;
            root.draw(&Text::new(name.clone(), (x, bottom + 18), centred(18)))
                .map_err(e)?;
        }
        root.draw(&Text::new(
            self.column_label.clone(),
            (left + cols * cell_w / 2, bottom + 48),
            centred(20),
        ))
        .map_err(e)?;
        // The colour scale, and what the grey cells mean.
        let (bar_x, bar_y, bar_w) = (left, bottom + 75, 400);
        for k in 0..bar_w {
            let t = k as f64 / (bar_w - 1) as f64;
            root.draw(&Rectangle::new(
                [(bar_x + k, bar_y), (bar_x + k + 1, bar_y + 16)],
                viridis(t).filled(),
            ))
            .map_err(e)?;
        }
        let ends = format!(
            "{}: {} to {} (log scale)",
            self.value_label,
            (self.format)(10f64.powf(lo)),
            (self.format)(10f64.powf(hi))
        );
        let note = ("sans-serif", 16)
            .into_font()
            .into_text_style(&root)
            .pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(
            ends,
            (bar_x + bar_w + 15, bar_y + 8),
            note.clone(),
        ))
        .map_err(e)?;
        if self
            .cells
            .iter()
            .flatten()
            .any(|c| matches!(c, Cell::Failed(_)))
        {
            root.draw(&Text::new(
                "x (grey): did not converge, with PETSc's reason".to_string(),
                (bar_x, bar_y + 34),
                note,
            ))
            .map_err(e)?;
        }
        root.present().map_err(e)
    }

    /// Writes `DIR/NAME.png`, `DIR/NAME.svg` and `DIR/NAME.csv` (`row,column,value,failed`).
    pub fn write(&self, dir: &Path, name: &str) -> Result<(), String> {
        font()?;
        let size = self.size();
        let png = dir.join(format!("{name}.png"));
        crate::io::write_atomically(&png, |tmp| {
            self.draw(BitMapBackend::new(tmp, size).into_drawing_area())
                .map_err(|e| crate::io::drawing_error(&png, e))
        })?;
        let svg = dir.join(format!("{name}.svg"));
        crate::io::write_atomically(&svg, |tmp| {
            self.draw(SVGBackend::new(tmp, size).into_drawing_area())
                .map_err(|e| crate::io::drawing_error(&svg, e))
        })?;
        let mut csv = String::from("row,column,value,failed\n");
        for (r, row) in self.cells.iter().enumerate() {
            for (c, cell) in row.iter().enumerate() {
                let (v, f) = match cell {
                    Cell::Value(v) => (format!("{v:e}"), String::new()),
                    Cell::Failed(why) => (String::new(), why.replace(',', ";")),
                    Cell::Empty => continue,
                };
                csv += &format!("{},{},{v},{f}\n", self.rows[r], self.columns[c]);
            }
        }
        crate::io::write_text(&dir.join(format!("{name}.csv")), &csv)
    }
}

/// Least-squares slope of `log y` against `log x` (a convergence rate).
pub fn loglog_slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The points not dominated by another (smaller x and smaller y), sorted by x.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for q in p {
        if front.last().is_none_or(|l| q.1 < l.1) {
            front.push(q);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law_and_the_pareto_front() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&h: &f64| (h, 3.0 * h.powi(2)))
            .collect();
        assert!((loglog_slope(&pts).unwrap() - 2.0).abs() < 1e-12);
        let front = pareto_front(&[(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0)]);
        assert_eq!(front, vec![(1.0, 5.0), (2.0, 3.0), (4.0, 1.0)]);
    }

    /// Relative luminance of a colour (sRGB weights, no gamma: enough to order greys).
    fn grey(c: RGBColor) -> f64 {
        0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64
    }

    #[test]
    fn viridis_is_monotone_in_grey_and_the_palette_has_no_yellow() {
        let greys: Vec<f64> = (0..=20).map(|k| grey(viridis(k as f64 / 20.0))).collect();
        assert!(greys.windows(2).all(|w| w[1] > w[0]), "{greys:?}");
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        // Every line colour stands out on white (yellow would not).
        assert!((0..7).all(|i| grey(color(i)) < 200.0));
    }

    #[test]
    fn log_ticks_read_as_numbers() {
        // The legend goes where it hides the fewest points.
        let rising: Vec<(f64, f64)> = (0..=20)
            .map(|i| (i as f64 / 20.0, i as f64 / 20.0))
            .collect();
        assert!(matches!(
            legend_corner(&rising, 3),
            SeriesLabelPosition::UpperLeft
        ));
        let falling: Vec<(f64, f64)> = rising.iter().map(|&(x, y)| (x, 1.0 - y)).collect();
        assert!(matches!(
            legend_corner(&falling, 3),
            SeriesLabelPosition::UpperRight
        ));
        assert!(matches!(
            legend_corner(&[], 3),
            SeriesLabelPosition::UpperRight
        ));
        // Linear ticks resolve their axis' span, whatever its size.
        assert_eq!(linear_tick(1e-7, 2.4e-7), "1e-7");
        assert_eq!(linear_tick(1.5e-7, 2.4e-7), "1.5e-7");
        assert_eq!(linear_tick(-1e-4, 5e-4), "-1e-4");
        assert_eq!(linear_tick(-1e-19, 5e-4), "0");
        assert_eq!(linear_tick(10.0, 50.0), "10");
        assert_eq!(linear_tick(0.25, 1.2), "0.25");
        assert_eq!(linear_tick(2.0e6, 3.0e6), "2e6");
        assert_eq!(linear_tick(2.5e6, 3.0e6), "2.5e6");
        assert_eq!(linear_tick(0.0, 1.0), "0");
        assert_eq!(tick(40.0), "40");
        assert_eq!(tick(35.0), "35");
        assert_eq!(tick(0.05), "0.05");
        assert_eq!(tick(1.0), "1");
        assert_eq!(tick(2e-7), "2.0e-7");
        assert_eq!(tick(3e6), "3.0e6");
    }

    #[test]
    fn a_chart_of_extreme_values_is_drawn() {
        let dir = std::env::temp_dir().join(format!("hlsm-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for points in [
            vec![(0.0, 0.0), (1.0, 1.7e308)],
            vec![(0.0, -1.7e308), (1.0, 1.7e308)],
            vec![(-1e308, 1.0), (1e308, 2.0)],
            vec![(0.0, 5e-324), (1.0, 1e-323)],
            vec![(0.0, 1.0), (1.0, 1.0 + 1e-15)],
            vec![(0.0, -1e300), (1.0, 1e300)],
            vec![(1e-300, 1.0), (2e-300, 2.0)],
        ] {
            let c = Chart {
                title: "t".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                log_x: false,
                log_y: false,
                series: vec![Series::line("s", points.clone())],
            };
            // A chart that never returns fails here instead of hanging the tests.
            let (done, wait) = std::sync::mpsc::channel();
            let d = dir.clone();
            std::thread::spawn(move || done.send(c.write(&d, "c")));
            let written = wait.recv_timeout(std::time::Duration::from_secs(60));
            assert_eq!(written, Ok(Ok(())), "{points:?}");
            assert!(std::fs::read(dir.join("c.png"))
                .unwrap()
                .starts_with(b"\x89PNG"));
            for e in CHART_FILES {
                assert!(dir.join(format!("c.{e}")).is_file(), "{e}");
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_grid_writes_its_picture_and_data() {
        let dir = std::env::temp_dir().join(format!("hlsm-grid-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = Grid {
            title: "t".into(),
            rows: vec!["fem CG".into(), "lsm CG".into()],
            columns: vec!["0.2".into(), "0.45".into()],
            column_label: "nu".into(),
            value_label: "error".into(),
            cells: vec![
                vec![Cell::Value(0.01), Cell::Value(0.02)],
                vec![Cell::Value(0.05), Cell::Failed("indefinite mat".into())],
            ],
            format: |v| format!("{:.1}%", 100.0 * v),
        };
        g.write(&dir, "g").unwrap();
        let csv = std::fs::read_to_string(dir.join("g.csv")).unwrap();
        assert_eq!(csv.lines().count(), 5);
        assert!(csv.contains("lsm CG,0.45,,indefinite mat"));
        assert!(std::fs::read(dir.join("g.png"))
            .unwrap()
            .starts_with(b"\x89PNG"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
