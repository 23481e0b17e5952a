//! Figures: stacked line-plot panels and time–frequency tilings, saved as PNG and SVG.
//!
//! A [`Figure`] is one or more [`Panel`]s stacked vertically. A panel holds line
//! series, point markers (detected events), vertical marker lines with labels
//! (e.g. the crack angles 67°, 427°, 787° of DESIGN.md §2) and rectangles (the
//! mrDMD time–frequency tiling of the paper's Fig. 1). [`Figure::save`] writes
//! `stem.png` and `stem.svg`, each atomically (see [`crate::io`]).
//!
//! # Conventions
//!
//! - x is in whatever unit the caller gives (samples, seconds, degrees); the
//!   axis label says which ([`XUnit`] has the usual ones).
//! - Long series are decimated before drawing by keeping the minimum and the
//!   maximum of each group of consecutive samples, about two groups per pixel
//!   column ([`decimate_minmax`]), so a one-sample spike is still drawn and a
//!   40 201-sample signal draws as ~4 000 points.
//! - Log-y panels plot `log10(y)` on a linear axis and label the ticks with
//!   `10^k`; samples with `y ≤ 0` are left out of log panels.
//! - Text uses the DejaVu Sans font embedded in the binary
//!   (`assets/DejaVuSans.ttf`, registered once with plotters as `sans-serif`),
//!   so rendering does not depend on system fonts.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::io::{write_atomic, IoError};

static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static FONT_OK: OnceLock<bool> = OnceLock::new();

/// Registers the embedded DejaVu Sans font with plotters (once per process)
/// under the families `sans-serif`, `serif` and `monospace`.
///
/// Returns `false` if the font could not be parsed (then no text could be
/// drawn and [`Figure::save`] reports an error).
pub fn register_fonts() -> bool {
    *FONT_OK.get_or_init(|| {
        ["sans-serif", "serif", "monospace"]
            .iter()
            .all(|fam| plotters::style::register_font(fam, FontStyle::Normal, FONT_BYTES).is_ok())
    })
}

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Blue (the first palette colour).
    pub const BLUE: Rgb = Rgb(31, 119, 180);
    /// Orange.
    pub const ORANGE: Rgb = Rgb(255, 127, 14);
    /// Green.
    pub const GREEN: Rgb = Rgb(44, 160, 44);
    /// Red.
    pub const RED: Rgb = Rgb(214, 39, 40);
    /// Purple.
    pub const PURPLE: Rgb = Rgb(148, 103, 189);
    /// Grey.
    pub const GREY: Rgb = Rgb(127, 127, 127);
    /// Black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);

    /// The `i`-th colour of the Tableau-10 palette (matplotlib's default cycle), cycling.
    pub fn palette(i: usize) -> Rgb {
        const P: [Rgb; 10] = [
            Rgb(31, 119, 180),
            Rgb(255, 127, 14),
            Rgb(44, 160, 44),
            Rgb(214, 39, 40),
            Rgb(148, 103, 189),
            Rgb(140, 86, 75),
            Rgb(227, 119, 194),
            Rgb(127, 127, 127),
            Rgb(188, 189, 34),
            Rgb(23, 190, 207),
        ];
        P[i % P.len()]
    }

    fn rgb(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// The unit of a panel's x axis; gives the axis label.
#[derive(Debug, Clone, PartialEq)]
pub enum XUnit {
    /// Sample index.
    Samples,
    /// Time in seconds.
    Seconds,
    /// Dimensionless time of the gear model (`t = ω_n t̄`).
    ModelTime,
    /// Angle of the damaged gear in degrees.
    Degrees,
    /// Frequency in Hz.
    Hertz,
    /// Any other label.
    Custom(String),
}

impl XUnit {
    /// The axis label.
    pub fn label(&self) -> String {
        match self {
            XUnit::Samples => "sample".into(),
            XUnit::Seconds => "time [s]".into(),
            XUnit::ModelTime => "dimensionless time t".into(),
            XUnit::Degrees => "angle of the damaged gear [°]".into(),
            XUnit::Hertz => "frequency [Hz]".into(),
            XUnit::Custom(s) => s.clone(),
        }
    }
}

/// A line series.
#[derive(Debug, Clone)]
pub struct Series {
    /// x values (same length as `y`).
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Legend label (`None`: not in the legend).
    pub label: Option<String>,
    /// Line colour.
    pub color: Rgb,
    /// Line width in pixels.
    pub width: u32,
}

/// A set of point markers (e.g. detected events), drawn as filled circles.
#[derive(Debug, Clone)]
pub struct Points {
    /// x values.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Legend label.
    pub label: Option<String>,
    /// Marker colour.
    pub color: Rgb,
    /// Marker radius in pixels.
    pub radius: u32,
}

/// A vertical marker line across the whole panel, with an optional label at its top.
#[derive(Debug, Clone)]
pub struct VLine {
    /// Position on the x axis.
    pub x: f64,
    /// Label drawn next to the top of the line.
    pub label: Option<String>,
    /// Colour.
    pub color: Rgb,
}

/// A filled rectangle with an optional centred label (one tile of a time–frequency tiling).
#[derive(Debug, Clone)]
pub struct Rect {
    /// Left edge.
    pub x0: f64,
    /// Right edge.
    pub x1: f64,
    /// Bottom edge.
    pub y0: f64,
    /// Top edge.
    pub y1: f64,
    /// Label drawn at the centre when it fits.
    pub label: Option<String>,
    /// Fill colour (drawn 60 % opaque, with a black border).
    pub fill: Rgb,
}

/// One panel (a pair of axes) of a [`Figure`].
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Line series, drawn in order.
    pub series: Vec<Series>,
    /// Point markers, drawn over the lines.
    pub points: Vec<Points>,
    /// Vertical marker lines.
    pub vlines: Vec<VLine>,
    /// Rectangles, drawn under everything else.
    pub rects: Vec<Rect>,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Fixed x range (default: the data's extent).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (default: the data's extent plus 5 %).
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    /// A panel with a title and no content.
    pub fn new(title: impl Into<String>) -> Panel {
        Panel {
            title: title.into(),
            ..Panel::default()
        }
    }

    /// Sets the x-axis label.
    pub fn x_label(mut self, label: impl Into<String>) -> Panel {
        self.x_label = label.into();
        self
    }

    /// Sets the x-axis label from a unit.
    pub fn x_unit(mut self, unit: XUnit) -> Panel {
        self.x_label = unit.label();
        self
    }

    /// Sets the y-axis label.
    pub fn y_label(mut self, label: impl Into<String>) -> Panel {
        self.y_label = label.into();
        self
    }

    /// Adds a line series; the colour is the next palette colour.
    pub fn line(self, x: Vec<f64>, y: Vec<f64>, label: impl Into<String>) -> Panel {
        let c = Rgb::palette(self.series.len());
        self.line_color(x, y, label, c)
    }

    /// Adds a line series with a given colour (an empty label keeps it out of the legend).
    pub fn line_color(
        mut self,
        x: Vec<f64>,
        y: Vec<f64>,
        label: impl Into<String>,
        color: Rgb,
    ) -> Panel {
        let label = label.into();
        self.series.push(Series {
            x,
            y,
            label: (!label.is_empty()).then_some(label),
            color,
            width: 1,
        });
        self
    }

    /// Adds a line series over the sample index `0, 1, …, n−1`.
    pub fn line_y(self, y: Vec<f64>, label: impl Into<String>) -> Panel {
        let x = (0..y.len()).map(|i| i as f64).collect();
        self.line(x, y, label)
    }

    /// Adds point markers (an empty label keeps them out of the legend).
    pub fn points(
        mut self,
        x: Vec<f64>,
        y: Vec<f64>,
        label: impl Into<String>,
        color: Rgb,
    ) -> Panel {
        let label = label.into();
        self.points.push(Points {
            x,
            y,
            label: (!label.is_empty()).then_some(label),
            color,
            radius: 4,
        });
        self
    }

    /// Adds a vertical marker line (an empty label draws no text).
    pub fn vline(mut self, x: f64, label: impl Into<String>, color: Rgb) -> Panel {
        let label = label.into();
        self.vlines.push(VLine {
            x,
            label: (!label.is_empty()).then_some(label),
            color,
        });
        self
    }

    /// Adds a rectangle.
    pub fn rect(mut self, rect: Rect) -> Panel {
        self.rects.push(rect);
        self
    }

    /// Sets a logarithmic y axis.
    pub fn log_y(mut self, on: bool) -> Panel {
        self.log_y = on;
        self
    }

    /// Fixes the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Panel {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the y range (in data units, also for log panels).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Panel {
        self.y_range = Some((lo, hi));
        self
    }
}

/// A figure: panels stacked vertically, with an optional overall title.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Overall title (drawn above the first panel).
    pub title: Option<String>,
    /// Width in pixels.
    pub width: u32,
    /// Height of each panel in pixels.
    pub panel_height: u32,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl Default for Figure {
    fn default() -> Self {
        Figure {
            title: None,
            width: 1200,
            panel_height: 360,
            panels: Vec::new(),
        }
    }
}

const TITLE_HEIGHT: u32 = 40;
const Y_LABEL_AREA: u32 = 80;
const RIGHT_MARGIN: u32 = 20;

impl Figure {
    /// An empty figure of the default size (1200 px wide, 360 px per panel).
    pub fn new() -> Figure {
        Figure::default()
    }

    /// Sets the overall title.
    pub fn title(mut self, title: impl Into<String>) -> Figure {
        self.title = Some(title.into());
        self
    }

    /// Sets the width and the height of each panel, in pixels.
    pub fn size(mut self, width: u32, panel_height: u32) -> Figure {
        self.width = width;
        self.panel_height = panel_height;
        self
    }

    /// Appends a panel.
    pub fn panel(mut self, panel: Panel) -> Figure {
        self.panels.push(panel);
        self
    }

    /// Total size in pixels `(width, height)`.
    pub fn dimensions(&self) -> (u32, u32) {
        let title = if self.title.is_some() {
            TITLE_HEIGHT
        } else {
            0
        };
        (
            self.width,
            title + self.panel_height * self.panels.len().max(1) as u32,
        )
    }

    /// Writes `dir/stem.png` and `dir/stem.svg` (each atomically) and returns their paths.
    pub fn save(&self, dir: impl AsRef<Path>, stem: &str) -> Result<Vec<PathBuf>, IoError> {
        let dir = dir.as_ref();
        let png = dir.join(format!("{stem}.png"));
        let svg = dir.join(format!("{stem}.svg"));
        self.save_png(&png)?;
        self.save_svg(&svg)?;
        Ok(vec![png, svg])
    }

    fn check(&self, path: &Path) -> Result<(), IoError> {
        let fig_err = |reason: String| IoError::Figure {
            path: path.to_path_buf(),
            reason,
        };
        if !register_fonts() {
            return Err(fig_err("the embedded font could not be loaded".into()));
        }
        if self.panels.is_empty() {
            return Err(fig_err("the figure has no panels".into()));
        }
        if self.width < 200 || self.panel_height < 120 {
            return Err(fig_err(format!(
                "a {} × {} px panel is too small (at least 200 × 120)",
                self.width, self.panel_height
            )));
        }
        for p in &self.panels {
            for s in &p.series {
                if s.x.len() != s.y.len() {
                    return Err(fig_err(format!(
                        "series {:?} of panel \"{}\" has {} x values and {} y values",
                        s.label.as_deref().unwrap_or(""),
                        p.title,
                        s.x.len(),
                        s.y.len()
                    )));
                }
            }
            for s in &p.points {
                if s.x.len() != s.y.len() {
                    return Err(fig_err(format!(
                        "markers {:?} of panel \"{}\" have {} x values and {} y values",
                        s.label.as_deref().unwrap_or(""),
                        p.title,
                        s.x.len(),
                        s.y.len()
                    )));
                }
            }
        }
        Ok(())
    }

    /// Renders the figure to PNG bytes.
    pub fn render_png(&self) -> Result<Vec<u8>, IoError> {
        let path = PathBuf::from("<memory>.png");
        self.check(&path)?;
        let (w, h) = self.dimensions();
        let mut buf = vec![0u8; (w as usize) * (h as usize) * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(root).map_err(|reason| IoError::Figure {
                path: path.clone(),
                reason,
            })?;
        }
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&buf, w, h, image::ColorType::Rgb8)
            .map_err(|e| IoError::Figure {
                path,
                reason: format!("PNG encoding failed ({e})"),
            })?;
        Ok(out)
    }

    /// Renders the figure to an SVG document.
    pub fn render_svg(&self) -> Result<String, IoError> {
        let path = PathBuf::from("<memory>.svg");
        self.check(&path)?;
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, self.dimensions()).into_drawing_area();
            self.draw(root)
                .map_err(|reason| IoError::Figure { path, reason })?;
        }
        Ok(s)
    }

    /// Writes the PNG, atomically.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), IoError> {
        let path = path.as_ref();
        let bytes = self.render_png().map_err(|e| relocate(e, path))?;
        write_atomic(path, &bytes)
    }

    /// Writes the SVG, atomically.
    pub fn save_svg(&self, path: impl AsRef<Path>) -> Result<(), IoError> {
        let path = path.as_ref();
        let s = self.render_svg().map_err(|e| relocate(e, path))?;
        write_atomic(path, s.as_bytes())
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let area = match &self.title {
            Some(t) => root
                .titled(t, ("sans-serif", 24).into_font().color(&BLACK))
                .map_err(|e| e.to_string())?,
            None => root,
        };
        let areas = area.split_evenly((self.panels.len(), 1));
        let plot_px = self.width.saturating_sub(Y_LABEL_AREA + RIGHT_MARGIN + 10) as usize;
        for (panel, a) in self.panels.iter().zip(areas) {
            draw_panel(panel, &a, plot_px.max(50)).map_err(|e| e.to_string())?;
        }
        area.present().map_err(|e| e.to_string())?;
        Ok(())
    }
}

use image::ImageEncoder as _;

fn relocate(e: IoError, path: &Path) -> IoError {
    match e {
        IoError::Figure { reason, .. } => IoError::Figure {
            path: path.to_path_buf(),
            reason,
        },
        other => other,
    }
}

/// Reduces a long series to at most `2·buckets + 2` points for drawing, keeping
/// the first and last sample and, for each of `buckets` groups of consecutive
/// samples, its minimum and maximum in their original order (so spikes survive).
///
/// Non-finite samples are dropped. Series already short enough are returned as is.
pub fn decimate_minmax(x: &[f64], y: &[f64], buckets: usize) -> (Vec<f64>, Vec<f64>) {
    let n = x.len().min(y.len());
    let finite = |i: &usize| x[*i].is_finite() && y[*i].is_finite();
    if buckets == 0 || n <= 2 * buckets + 2 {
        let idx: Vec<usize> = (0..n).filter(finite).collect();
        return (
            idx.iter().map(|&i| x[i]).collect(),
            idx.iter().map(|&i| y[i]).collect(),
        );
    }
    let mut ox = Vec::with_capacity(2 * buckets + 2);
    let mut oy = Vec::with_capacity(2 * buckets + 2);
    let mut push = |i: usize| {
        if ox.last() != Some(&x[i]) || oy.last() != Some(&y[i]) {
            ox.push(x[i]);
            oy.push(y[i]);
        }
    };
    if finite(&0) {
        push(0);
    }
    for b in 0..buckets {
        let lo = b * n / buckets;
        let hi = ((b + 1) * n / buckets).max(lo + 1).min(n);
        let mut imin = None::<usize>;
        let mut imax = None::<usize>;
        for i in lo..hi {
            if !finite(&i) {
                continue;
            }
            if imin.is_none_or(|m| y[i] < y[m]) {
                imin = Some(i);
            }
            if imax.is_none_or(|m| y[i] > y[m]) {
                imax = Some(i);
            }
        }
        if let (Some(a), Some(c)) = (imin, imax) {
            let (first, second) = if a <= c { (a, c) } else { (c, a) };
            push(first);
            if second != first {
                push(second);
            }
        }
    }
    if finite(&(n - 1)) {
        push(n - 1);
    }
    (ox, oy)
}

/// `(min, max)` of the finite values, or `None`.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 0.5 } else { lo.abs() * 0.05 };
        (lo - d, hi + d)
    }
}

/// The y transform of a panel: identity, or log10 with non-positive values dropped.
fn ty(log: bool, v: f64) -> f64 {
    if log {
        if v > 0.0 {
            v.log10()
        } else {
            f64::NAN
        }
    } else {
        v
    }
}

fn log_tick(v: f64) -> String {
    let r = v.round();
    if (v - r).abs() < 1e-9 {
        match r as i64 {
            0 => "1".into(),
            1 => "10".into(),
            k => format!("1e{k}"),
        }
    } else {
        lin_tick(10f64.powf(v), 0.0)
    }
}

/// A tick label; values within `1e-9` of the axis span of zero are rounding
/// noise of the tick arithmetic and print as `0`.
fn lin_tick(v: f64, span: f64) -> String {
    let a = v.abs();
    if v == 0.0 || a <= 1e-9 * span.abs() {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        // Up to 4 significant digits, trailing zeros removed.
        let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    area: &DrawingArea<DB, Shift>,
    plot_px: usize,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let log = p.log_y;
    // Decimated, transformed series.
    let series: Vec<(Vec<f64>, Vec<f64>, &Series)> = p
        .series
        .iter()
        .map(|s| {
            let y: Vec<f64> = s.y.iter().map(|&v| ty(log, v)).collect();
            let (dx, dy) = decimate_minmax(&s.x, &y, plot_px);
            (dx, dy, s)
        })
        .collect();
    let points: Vec<(Vec<(f64, f64)>, &Points)> = p
        .points
        .iter()
        .map(|s| {
            let pts =
                s.x.iter()
                    .zip(&s.y)
                    .map(|(&x, &y)| (x, ty(log, y)))
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
            (pts, s)
        })
        .collect();

    let xr = p.x_range.or_else(|| {
        extent(
            series
                .iter()
                .flat_map(|(x, _, _)| x.iter().copied())
                .chain(points.iter().flat_map(|(v, _)| v.iter().map(|q| q.0)))
                .chain(p.rects.iter().flat_map(|r| [r.x0, r.x1]))
                .chain(p.vlines.iter().map(|v| v.x)),
        )
    });
    let (x0, x1) = widen(xr.map_or(0.0, |r| r.0), xr.map_or(1.0, |r| r.1));
    let (y0, y1) = match p.y_range {
        Some((a, b)) => widen(ty(log, a), ty(log, b)),
        None => {
            let yr = extent(
                series
                    .iter()
                    .flat_map(|(_, y, _)| y.iter().copied())
                    .chain(points.iter().flat_map(|(v, _)| v.iter().map(|q| q.1)))
                    .chain(p.rects.iter().flat_map(|r| [ty(log, r.y0), ty(log, r.y1)])),
            );
            let (a, b) = widen(yr.map_or(0.0, |r| r.0), yr.map_or(1.0, |r| r.1));
            let pad = if p.rects.is_empty() {
                0.05 * (b - a)
            } else {
                0.0
            };
            (a - pad, b + pad)
        }
    };

    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 18).into_font())
        .margin_top(6)
        .margin_left(6)
        .margin_right(RIGHT_MARGIN)
        .margin_bottom(4)
        .x_label_area_size(44)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    // Log panels spanning two decades or more label only the decades.
    let decades_only = log && (y1 - y0) >= 2.0;
    let (x_span, y_span) = (x1 - x0, y1 - y0);
    let ylab = move |v: &f64| {
        if !log {
            lin_tick(*v, y_span)
        } else if decades_only && (*v - v.round()).abs() > 1e-9 {
            String::new()
        } else {
            log_tick(*v)
        }
    };
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .axis_desc_style(("sans-serif", 15))
        .label_style(("sans-serif", 13))
        .x_label_formatter(&|v| lin_tick(*v, x_span))
        .y_label_formatter(&ylab)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;

    let mut any_legend = false;
    for r in &p.rects {
        let (ry0, ry1) = (ty(log, r.y0), ty(log, r.y1));
        if !(ry0.is_finite() && ry1.is_finite()) {
            continue;
        }
        let c = r.fill.rgb();
        chart.draw_series(std::iter::once(Rectangle::new(
            [(r.x0, ry0), (r.x1, ry1)],
            c.mix(0.6).filled(),
        )))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(r.x0, ry0), (r.x1, ry1)],
            BLACK.stroke_width(1),
        )))?;
        if let Some(label) = &r.label {
            let a = chart.backend_coord(&(r.x0, ry0));
            let b = chart.backend_coord(&(r.x1, ry1));
            let (wpx, hpx) = ((b.0 - a.0).abs(), (b.1 - a.1).abs());
            let size = 12.0;
            let text_w = label.chars().count() as f64 * size * 0.6;
            if wpx as f64 > text_w + 4.0 && hpx as f64 > size + 2.0 {
                let style = ("sans-serif", size)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                chart.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (0.5 * (r.x0 + r.x1), 0.5 * (ry0 + ry1)),
                    style,
                )))?;
            }
        }
    }

    for (x, y, s) in &series {
        let c = s.color.rgb();
        let style = c.stroke_width(s.width);
        let drawn = chart.draw_series(LineSeries::new(
            x.iter().copied().zip(y.iter().copied()),
            style,
        ))?;
        if let Some(l) = &s.label {
            any_legend = true;
            drawn.label(l.as_str()).legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], c.stroke_width(2))
            });
        }
    }

    for v in &p.vlines {
        let c = v.color.rgb();
        chart.draw_series(DashedLineSeries::new(
            [(v.x, y0), (v.x, y1)],
            6,
            4,
            c.stroke_width(1),
        ))?;
        if let Some(l) = &v.label {
            let style = ("sans-serif", 13).into_font().color(&c);
            chart.draw_series(std::iter::once(
                EmptyElement::at((v.x, y1)) + Text::new(l.clone(), (4, 4), style),
            ))?;
        }
    }

    for (pts, s) in &points {
        let c = s.color.rgb();
        let r = s.radius;
        let drawn = chart.draw_series(pts.iter().map(|&q| Circle::new(q, r, c.filled())))?;
        if let Some(l) = &s.label {
            any_legend = true;
            drawn
                .label(l.as_str())
                .legend(move |(px, py)| Circle::new((px + 10, py), r, c.filled()));
        }
    }

    if any_legend {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    Ok(())
}

/// A figure of one panel showing a time–frequency tiling (paper Fig. 1): one
/// rectangle per mrDMD bin, x = time extent of the bin, y = frequency band
/// (or level), with labels such as `"L2 B1"`.
pub fn tiling_figure(
    title: impl Into<String>,
    x_label: impl Into<String>,
    y_label: impl Into<String>,
    rects: Vec<Rect>,
) -> Figure {
    let mut panel = Panel::new(title).x_label(x_label).y_label(y_label);
    panel.rects = rects;
    Figure::new().size(1200, 600).panel(panel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_spike_and_bounds_length() {
        let n = 40_201;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin()).collect();
        y[12_345] = 50.0;
        y[30_000] = -40.0;
        let (dx, dy) = decimate_minmax(&x, &y, 1000);
        assert!(dx.len() <= 2002, "{}", dx.len());
        assert!(dy.contains(&50.0) && dy.contains(&-40.0));
        assert_eq!(dx[0], 0.0);
        assert_eq!(*dx.last().unwrap(), (n - 1) as f64);
        // x stays in order.
        assert!(dx.windows(2).all(|w| w[1] > w[0]));
        // Short series pass through (minus non-finite values).
        let (sx, sy) = decimate_minmax(&[0.0, 1.0, 2.0], &[1.0, f64::NAN, 3.0], 1000);
        assert_eq!((sx, sy), (vec![0.0, 2.0], vec![1.0, 3.0]));
    }

    #[test]
    fn tick_formatting() {
        assert_eq!(log_tick(-3.0), "1e-3");
        assert_eq!(log_tick(0.0), "1");
        assert_eq!(lin_tick(0.0, 1.0), "0");
        assert_eq!(lin_tick(1250.0, 1.0), "1250");
        assert_eq!(lin_tick(0.015, 1.0), "0.015");
        assert_eq!(lin_tick(2.5e-6, 1e-5), "2.50e-6");
        assert_eq!(lin_tick(787.0, 1.0), "787");
        // rounding noise of a tick at zero on a ±0.025 axis
        assert_eq!(lin_tick(3.47e-18, 0.05), "0");
    }

    #[test]
    fn widen_degenerate_ranges() {
        assert_eq!(widen(0.0, 0.0), (-0.5, 0.5));
        assert_eq!(widen(10.0, 10.0), (9.5, 10.5));
        assert_eq!(widen(1.0, 2.0), (1.0, 2.0));
    }
}
