//! PNG figures (plotters, bitmap backend, with the DejaVu Sans font shipped in `data/fonts/` and
//! registered through plotters' ab_glyph backend — no system fonts are used).
//!
//! [`map_png`] draws an image map with a colour bar, mask contours, circles and arrows;
//! [`line_png`] draws lines/points on linear or log axes with the legend beside the plot;
//! [`hist2d_png`] a log–log density plot.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// Font family name under which the shipped font is registered.
pub const FONT: &str = "sans-serif";

static FONT_BYTES: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");

/// Register the shipped TTF with plotters (idempotent).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the font is compiled in; failure would be a broken repository file
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

type PResult = Result<(), String>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("plot: {e:?}")
}

/// Colour maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Colormap {
    /// Blue–white–red, symmetric about zero (signed quantities such as RM).
    Diverging,
    /// Black to white.
    Grey,
    /// Dark blue → yellow (positive quantities).
    Heat,
}

fn lerp(a: (f64, f64, f64), b: (f64, f64, f64), t: f64) -> RGBColor {
    let c = |x: f64, y: f64| (255.0 * (x + (y - x) * t)).round().clamp(0.0, 255.0) as u8;
    RGBColor(c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

impl Colormap {
    /// Colour of t ∈ [0, 1].
    pub fn color(&self, t: f64) -> RGBColor {
        let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 };
        match self {
            Colormap::Grey => lerp((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), t),
            Colormap::Diverging => {
                if t < 0.5 {
                    lerp((0.02, 0.19, 0.38), (0.97, 0.97, 0.97), t / 0.5)
                } else {
                    lerp((0.97, 0.97, 0.97), (0.4, 0.0, 0.12), (t - 0.5) / 0.5)
                }
            }
            Colormap::Heat => {
                let stops = [(0.05, 0.03, 0.2), (0.45, 0.05, 0.45), (0.9, 0.3, 0.2), (1.0, 0.95, 0.3)];
                let x = t * 3.0;
                let i = (x.floor() as usize).min(2);
                lerp(stops[i], stops[i + 1], x - i as f64)
            }
        }
    }
}

/// How map values are turned into colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// Linear between the bounds.
    Linear(f64, f64),
    /// log10 between the (positive) bounds.
    Log(f64, f64),
}

impl Scale {
    fn t(&self, v: f64) -> f64 {
        match *self {
            Scale::Linear(a, b) => (v - a) / (b - a),
            Scale::Log(a, b) => (v.max(a).log10() - a.log10()) / (b.log10() - a.log10()),
        }
    }
    fn bounds(&self) -> (f64, f64) {
        match *self {
            Scale::Linear(a, b) | Scale::Log(a, b) => (a, b),
        }
    }
}

/// Something drawn on top of a map (coordinates in the map's axis units after `axis_scale`).
#[derive(Debug, Clone)]
pub enum Overlay {
    /// Outline of a pixel mask (same layout as the map data).
    Contour(Vec<bool>, RGBColor),
    /// Circle: centre (u, v), radius.
    Circle((f64, f64), f64, RGBColor),
    /// Arrows: (u, v, du, dv) in axis units.
    Arrows(Vec<[f64; 4]>, RGBColor),
    /// Polyline through (u, v) points.
    Line(Vec<(f64, f64)>, RGBColor),
    /// Filled markers at (u, v) of a size (pixels).
    Points(Vec<(f64, f64)>, u32, RGBColor),
}

/// A map image to draw.
pub struct MapImage<'a> {
    /// Pixel values, row-major, `n × n`, row 0 at the bottom.
    pub data: &'a [f64],
    /// Pixels per side.
    pub n: usize,
    /// Axis range (lo, hi) of u and v, already in the unit to show.
    pub extent: ((f64, f64), (f64, f64)),
    /// Title; lines after the first are a key printed under the map (what the contours mean).
    pub title: String,
    /// Axis labels.
    pub labels: (String, String),
    /// Colour-bar label.
    pub bar_label: String,
    /// Colours.
    pub cmap: Colormap,
    /// Value → colour.
    pub scale: Scale,
    /// Overlays.
    pub overlays: Vec<Overlay>,
}

/// Draw a map with a colour bar to a PNG.
pub fn map_png(path: &Path, m: &MapImage) -> PResult {
    register_font();
    // the title's first line is the caption, further lines a key printed under the map
    let mut title_lines = m.title.lines();
    let caption = title_lines.next().unwrap_or("").to_string();
    let key: Vec<&str> = title_lines.collect();
    let full = BitMapBackend::new(path, (760, 640 + 20 * key.len() as u32)).into_drawing_area();
    full.fill(&WHITE).map_err(err)?;
    let (root, key_area) = full.split_vertically(640);
    for (k, line) in key.iter().enumerate() {
        key_area.draw(&Text::new(line.to_string(), (12, 2 + 20 * k as i32), (FONT, 13))).map_err(err)?;
    }
    let (main, bar) = root.split_horizontally(640);
    let ((u0, u1), (v0, v1)) = m.extent;
    let mut chart = ChartBuilder::on(&main)
        .caption(&caption, (FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(u0..u1, v0..v1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(m.labels.0.as_str())
        .y_desc(m.labels.1.as_str())
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    let n = m.n;
    let du = (u1 - u0) / n as f64;
    let dv = (v1 - v0) / n as f64;
    let pa = chart.plotting_area();
    let (px, py) = pa.get_pixel_range();
    // paint every screen pixel from the map pixel under it
    for sy in py.clone() {
        for sx in px.clone() {
            let (u, v) = (
                u0 + (sx - px.start) as f64 / (px.end - px.start) as f64 * (u1 - u0),
                v1 - (sy - py.start) as f64 / (py.end - py.start) as f64 * (v1 - v0),
            );
            let i = (((u - u0) / du) as usize).min(n - 1);
            let j = (((v - v0) / dv) as usize).min(n - 1);
            let c = m.cmap.color(m.scale.t(m.data[j * n + i]));
            root.draw_pixel((sx, sy), &c).map_err(err)?;
        }
    }
    for o in &m.overlays {
        match o {
            Overlay::Contour(mask, col) => {
                let mut segs = Vec::new();
                for j in 0..n {
                    for i in 0..n {
                        if !mask[j * n + i] {
                            continue;
                        }
                        let (a, b) = (u0 + i as f64 * du, v0 + j as f64 * dv);
                        if i == 0 || !mask[j * n + i - 1] {
                            segs.push(vec![(a, b), (a, b + dv)]);
                        }
                        if i + 1 == n || !mask[j * n + i + 1] {
                            segs.push(vec![(a + du, b), (a + du, b + dv)]);
                        }
                        if j == 0 || !mask[(j - 1) * n + i] {
                            segs.push(vec![(a, b), (a + du, b)]);
                        }
                        if j + 1 == n || !mask[(j + 1) * n + i] {
                            segs.push(vec![(a, b + dv), (a + du, b + dv)]);
                        }
                    }
                }
                for s in segs {
                    chart.draw_series(std::iter::once(PathElement::new(s, col.stroke_width(2)))).map_err(err)?;
                }
            }
            Overlay::Circle((cu, cv), r, col) => {
                let pts: Vec<(f64, f64)> = (0..=180)
                    .map(|k| {
                        let t = k as f64 / 180.0 * std::f64::consts::TAU;
                        (cu + r * t.cos(), cv + r * t.sin())
                    })
                    .filter(|(a, b)| *a >= u0 && *a <= u1 && *b >= v0 && *b <= v1)
                    .collect();
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 1, col.filled()))).map_err(err)?;
            }
            Overlay::Arrows(list, col) => {
                for a in list {
                    let (x, y, dx, dy) = (a[0], a[1], a[2], a[3]);
                    let tip = (x + dx, y + dy);
                    let head = |s: f64| (tip.0 - 0.35 * dx + s * 0.2 * dy, tip.1 - 0.35 * dy - s * 0.2 * dx);
                    let shaft = PathElement::new(vec![(x, y), tip], col.stroke_width(2));
                    let barbs = PathElement::new(vec![head(1.0), tip, head(-1.0)], col.stroke_width(2));
                    chart.draw_series([shaft, barbs]).map_err(err)?;
                }
            }
            Overlay::Line(pts, col) => {
                chart.draw_series(std::iter::once(PathElement::new(pts.clone(), col.stroke_width(2)))).map_err(err)?;
            }
            Overlay::Points(list, size, col) => {
                chart.draw_series(list.iter().map(|&p| Circle::new(p, *size, col.stroke_width(2)))).map_err(err)?;
            }
        }
    }
    // colour bar, on the scale's own axis (log10 of the value for a log map, so that every
    // decade gets its share of the bar and its label)
    let (lo, hi) = m.scale.bounds();
    let log = matches!(m.scale, Scale::Log(..));
    let (a0, a1) = if log { (lo.log10(), hi.log10()) } else { (lo, hi) };
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(5)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, a0..a1)
        .map_err(err)?;
    let fy = |v: &f64| if log { log_tick(*v, a1 - a0) } else { linear_tick(*v, a1 - a0) };
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(m.bar_label.as_str())
        .y_label_formatter(&fy)
        .label_style((FONT, 12))
        .draw()
        .map_err(err)?;
    let steps = 200;
    cb.draw_series((0..steps).map(|k| {
        let a = a0 + (a1 - a0) * k as f64 / steps as f64;
        let b = a0 + (a1 - a0) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], m.cmap.color(k as f64 / steps as f64).filled())
    }))
    .map_err(err)?;
    full.present().map_err(err)
}

/// Line style of a series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line.
    Dashed,
    /// Markers only.
    Points,
}

/// One data series of a line plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Style.
    pub style: Style,
}

/// A line plot on linear or log axes.
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// X label.
    pub xlabel: String,
    /// Y label.
    pub ylabel: String,
    /// Log x axis.
    pub logx: bool,
    /// Log y axis.
    pub logy: bool,
    /// Series.
    pub series: Vec<Series>,
}

fn range_of(v: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && (!log || *x > 0.0)) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (lo - 1.0, hi + 1.0)
    }
}

/// Tick label of a log10 axis at `v` (log10 of the value): decades as "10^k" when the axis
/// spans more than a decade and a half (other ticks unlabelled), else the value itself.
fn log_tick(v: f64, span: f64) -> String {
    if span > 1.5 {
        if (v - v.round()).abs() < 1e-6 {
            format!("10^{}", v.round() as i64)
        } else {
            String::new()
        }
    } else {
        format!("{:.3}", 10f64.powf(v)).trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Tick label of a linear axis spanning `span`: plain for values of ordinary size, scientific
/// otherwise, and "0" for a tick at zero up to round-off.
fn linear_tick(v: f64, span: f64) -> String {
    let a = v.abs();
    if a <= 1e-9 * span.abs() {
        "0".to_string()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}").trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Width of the legend panel right of a line plot [pixels].
const LEGEND_WIDTH: u32 = 230;

/// Draw the legend of `series` into its own panel (never over the data).
fn legend_panel<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, series: &[Series]) -> PResult {
    let mut y = 50;
    for s in series.iter().filter(|s| !s.label.is_empty()) {
        let c = s.color;
        match s.style {
            Style::Line => area.draw(&PathElement::new(vec![(8, y), (34, y)], c.stroke_width(2))).map_err(err)?,
            Style::Dashed => {
                for x0 in [8, 20, 32] {
                    area.draw(&PathElement::new(vec![(x0, y), (x0 + 7, y)], c.stroke_width(2))).map_err(err)?;
                }
            }
            Style::Points => area.draw(&Cross::new((21, y), 4, c.stroke_width(2))).map_err(err)?,
        }
        let label: String = s.label.chars().take(30).collect();
        area.draw(&Text::new(label, (42, y - 7), (FONT, 13))).map_err(err)?;
        y += 22;
    }
    Ok(())
}

/// Draw a line plot to PNG. Log axes are labelled with the values (decades), and the legend
/// sits in a panel right of the plot so it cannot cover data.
pub fn line_png(path: &Path, p: &LinePlot) -> PResult {
    register_font();
    let tx = |x: f64| if p.logx { x.log10() } else { x };
    let ty = |y: f64| if p.logy { y.log10() } else { y };
    let (x0, x1) = range_of(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)), p.logx);
    let (y0, y1) = range_of(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)), p.logy);
    let root = BitMapBackend::new(path, (760 + LEGEND_WIDTH, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (main, side) = root.split_horizontally(760);
    let mut chart = ChartBuilder::on(&main)
        .caption(&p.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(tx(x0)..tx(x1), ty(y0)..ty(y1))
        .map_err(err)?;
    let (sx, sy) = (tx(x1) - tx(x0), ty(y1) - ty(y0));
    let fx = |v: &f64| if p.logx { log_tick(*v, sx) } else { format!("{v}") };
    let fy = |v: &f64| if p.logy { log_tick(*v, sy) } else { format!("{v}") };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.xlabel.as_str()).y_desc(p.ylabel.as_str()).label_style((FONT, 13));
    if p.logx {
        mesh.x_label_formatter(&fx);
    }
    if p.logy {
        mesh.y_label_formatter(&fy);
    }
    mesh.draw().map_err(err)?;
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|q| q.0.is_finite() && q.1.is_finite() && (!p.logx || q.0 > 0.0) && (!p.logy || q.1 > 0.0))
            .map(|q| (tx(q.0), ty(q.1)))
            .collect();
        let col = s.color;
        match s.style {
            Style::Line => chart.draw_series(LineSeries::new(pts, col.stroke_width(2))).map_err(err)?,
            Style::Dashed => chart.draw_series(DashedLineSeries::new(pts, 8, 5, col.stroke_width(2))).map_err(err)?,
            Style::Points => chart.draw_series(pts.into_iter().map(|q| Cross::new(q, 3, col))).map_err(err)?,
        };
    }
    legend_panel(&side, &p.series)?;
    root.present().map_err(err)
}

/// Log–log 2D histogram of (x, y) > 0 with optional reference lines (in data units), e.g. Fig. 2.
pub fn hist2d_png(path: &Path, title: &str, labels: (&str, &str), x: &[f64], y: &[f64], lines: &[Series]) -> PResult {
    let pts: Vec<(f64, f64)> =
        x.iter().zip(y).filter(|(a, b)| **a > 0.0 && **b > 0.0).map(|(a, b)| (a.log10(), b.log10())).collect();
    let (x0, x1) = range_of(pts.iter().map(|p| p.0), false);
    let (y0, y1) = range_of(pts.iter().map(|p| p.1), false);
    let nb = 120;
    let mut h = vec![0.0; nb * nb];
    for (a, b) in &pts {
        let i = (((a - x0) / (x1 - x0) * nb as f64) as usize).min(nb - 1);
        let j = (((b - y0) / (y1 - y0) * nb as f64) as usize).min(nb - 1);
        h[j * nb + i] += 1.0;
    }
    let hmax = h.iter().cloned().fold(1.0, f64::max);
    let data: Vec<f64> = h.iter().map(|&c| if c > 0.0 { c } else { 0.5 }).collect();
    let mut overlays = Vec::new();
    for s in lines {
        let line: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|q| q.0 > 0.0 && q.1 > 0.0)
            .map(|q| (q.0.log10(), q.1.log10()))
            .filter(|q| q.0 >= x0 && q.0 <= x1 && q.1 >= y0 && q.1 <= y1)
            .collect();
        overlays.push(Overlay::Line(line, s.color));
    }
    map_png(
        path,
        &MapImage {
            data: &data,
            n: nb,
            extent: ((x0, x1), (y0, y1)),
            title: title.into(),
            labels: (format!("log10 {}", labels.0), format!("log10 {}", labels.1)),
            bar_label: "particles per bin".into(),
            cmap: Colormap::Heat,
            scale: Scale::Log(0.5, hmax),
            overlays,
        },
    )
}
