//! Plot helpers on plotters with an embedded font (DejaVu Sans, `assets/`), so PNG and SVG
//! output needs no system fonts: line and scatter charts with linear or log axes, legends,
//! axis labels with units and error bands; maps of a scalar or of regions on a triangle
//! mesh with a colour bar. Every plot renders to a PNG file and to an SVG string.

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

mod layout;
mod mesh_map;
mod tile_map;

pub use mesh_map::{LengthUnit, MeshColour, MeshMap};
pub use tile_map::{Tile, TileMap};

static FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded font as "sans-serif" (all styles used here). Idempotent.
pub fn register_fonts() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic, FontStyle::Oblique] {
            // the bytes are a valid TrueType font, checked by the plot tests
            let _ = plotters::style::register_font("sans-serif", style, FONT);
        }
    });
}

/// Widest legend column beside the plot, px, or 45 % of a wider chart ([`Legend::Right`], or
/// where no corner is free); a column is as wide as its longest name needs, up to this.
const LEGEND_WIDTH: u32 = 330;

/// Colours for series and regions, distinguishable and print-safe (Tableau 10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// What draws itself onto any plotters backend at a fixed size: [`Chart`], [`MeshMap`] and
/// [`SphereMap`] render through [`render_png`] and [`render_svg`].
trait Draw {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String>;
}

/// A plot of a page: [`Chart`], [`MeshMap`] or [`SphereMap`], as an inline SVG and as a PNG
/// file beside the page (the report's `figure` shows both).
pub trait Figure {
    /// Writes the plot as PNG.
    fn png(&self, path: &Path) -> Result<()>;
    /// Renders the plot as an SVG document.
    fn svg(&self) -> Result<String>;
}

impl<D: Draw> Figure for D {
    fn png(&self, path: &Path) -> Result<()> {
        render_png(self, path)
    }

    fn svg(&self) -> Result<String> {
        render_svg(self)
    }
}

/// Render `d` as a PNG file (written beside the target, then renamed over it).
fn render_png<D: Draw>(d: &D, path: &Path) -> Result<()> {
    register_fonts();
    let tmp = tmp_png(path);
    {
        let root = BitMapBackend::new(&tmp, d.size()).into_drawing_area();
        let what = || path.display().to_string();
        d.draw(&root).map_err(|e| Error::encode(what(), e))?;
        root.present().map_err(|e| Error::encode(what(), e))?;
    }
    finish_png(&tmp, path)
}

/// Render `d` as an SVG document.
fn render_svg<D: Draw>(d: &D) -> Result<String> {
    register_fonts();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, d.size()).into_drawing_area();
        d.draw(&root).map_err(|e| Error::encode("svg", e))?;
        root.present().map_err(|e| Error::encode("svg", e))?;
    }
    Ok(s)
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Line,
    /// A dashed line, to tell a second model apart from a solid one in the same colour.
    Dashed,
    Points,
    LinePoints,
}

/// Where the legend box goes inside the plot area.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legend {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
    /// In a column right of the plot, for charts whose curves fill the plot area.
    Right,
}

/// One data series, with an optional band (x, low, high) drawn shaded behind it.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    pub band: Option<Vec<(f64, f64, f64)>>,
    /// Index into [`PALETTE`]; `None` takes the series' position.
    pub colour: Option<usize>,
}

/// An x–y chart. Axis labels must carry units, e.g. `"flow rate Q (m³/s)"`.
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    pub size: (u32, u32),
    pub legend: Legend,
}

impl Chart {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            size: (800, 520),
            legend: Legend::UpperLeft,
        }
    }

    pub fn series(mut self, name: &str, points: Vec<(f64, f64)>, style: Style) -> Chart {
        self.series.push(Series { name: name.into(), points, style, band: None, colour: None });
        self
    }

    /// A series in a chosen palette colour, so that curves of one case share a colour.
    pub fn series_in(mut self, name: &str, points: Vec<(f64, f64)>, style: Style, colour: usize) -> Chart {
        self.series.push(Series { name: name.into(), points, style, band: None, colour: Some(colour) });
        self
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter().copied().chain(s.band.iter().flatten().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])))
        };
        let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        for (px, py) in pts() {
            if ok(px, self.log_x) && ok(py, self.log_y) {
                x = (x.0.min(px), x.1.max(px));
                y = (y.0.min(py), y.1.max(py));
            }
        }
        (pad(x, self.log_x), pad(y, self.log_y))
    }

    /// Where the legend goes and which series coincide ([`layout`]), decided on a throwaway
    /// SVG of the same size before anything is drawn.
    fn plan(&self) -> std::result::Result<Plan, String> {
        let mut svg = String::new();
        let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(|e| e.to_string())?;
        self.draw_plot(&root, None)
    }

    fn draw_chart<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let plan = self.plan()?;
        // The title spans the whole chart, legend column included.
        let root = &root.titled(&self.title, ("sans-serif", 20)).map_err(|e| e.to_string())?;
        let named = self.series.iter().any(|s| !s.name.is_empty());
        if named && (self.legend == Legend::Right || plan.corner.is_none()) {
            let (w, _) = root.dim_in_pixel();
            let (plot, side) = root.split_horizontally(w.saturating_sub(plan.side_width.min(LEGEND_WIDTH.max(w * 45 / 100))));
            self.draw_side_legend(&side, &plan)?;
            return self.draw_plot(&plot, Some(&Plan { corner: None, ..plan })).map(|_| ());
        }
        self.draw_plot(root, Some(&plan)).map(|_| ())
    }

    /// The legend's entries: each drawn series' name, joined with the names of the series that
    /// coincide with it; (series index, text).
    fn legend_entries(&self, same: &[Option<usize>]) -> Vec<(usize, String)> {
        let mut entries = Vec::new();
        for (i, s) in self.series.iter().enumerate() {
            if same.get(i).copied().flatten().is_some() {
                continue;
            }
            let mut names: Vec<&str> = vec![s.name.as_str()];
            names.extend(
                (0..self.series.len())
                    .filter(|&j| same.get(j).copied().flatten() == Some(i))
                    .map(|j| self.series[j].name.as_str()),
            );
            names.retain(|n| !n.is_empty());
            if !names.is_empty() {
                entries.push((i, names.join(" = ")));
            }
        }
        entries
    }

    /// The style a series is drawn in: a line of three points or fewer gets its points shown.
    fn style_of(&self, s: &Series) -> Style {
        if s.style == Style::Line && s.points.len() <= 3 { Style::LinePoints } else { s.style }
    }

    /// The legend as a column: one sample and name per entry.
    fn draw_side_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        plan: &Plan,
    ) -> std::result::Result<(), String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let font = ("sans-serif", 14).into_font();
        for (row, (i, name)) in self.legend_entries(&plan.same).into_iter().enumerate() {
            let s = &self.series[i];
            let c = PALETTE[s.colour.unwrap_or(i) % PALETTE.len()];
            let y = 50 + 22 * row as i32;
            match self.style_of(s) {
                Style::Points => area.draw(&Circle::new((12, y), 3, c.filled())).map_err(|x| e(&x))?,
                Style::Dashed => {
                    for x in [0, 12] {
                        area.draw(&PathElement::new(vec![(x, y), (x + 7, y)], c.stroke_width(2))).map_err(|x| e(&x))?;
                    }
                }
                Style::Line => area.draw(&PathElement::new(vec![(0, y), (20, y)], c.stroke_width(2))).map_err(|x| e(&x))?,
                Style::LinePoints => {
                    area.draw(&PathElement::new(vec![(0, y), (20, y)], c.stroke_width(2))).map_err(|x| e(&x))?;
                    area.draw(&Circle::new((10, y), 3, c.filled())).map_err(|x| e(&x))?;
                }
            }
            area.draw(&Text::new(name, (28, y - 8), font.clone())).map_err(|x| e(&x))?;
        }
        Ok(())
    }

    /// Lays the chart out on `root`; with a `plan`, draws it (legend inset at the plan's corner,
    /// none when it has none), without one only plans it.
    fn draw_plot<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        plan: Option<&Plan>,
    ) -> std::result::Result<Plan, String> {
        let ((x0, x1), (y0, y1)) = self.ranges();
        match (self.log_x, self.log_y) {
            (false, false) => self.draw_in(root, x0..x1, y0..y1, plan),
            (true, false) => self.draw_in(root, (x0..x1).log_scale(), y0..y1, plan),
            (false, true) => self.draw_in(root, x0..x1, (y0..y1).log_scale(), plan),
            (true, true) => self.draw_in(root, (x0..x1).log_scale(), (y0..y1).log_scale(), plan),
        }
    }

    fn draw_in<DB, X, Y>(
        &self,
        root: &DrawingArea<DB, Shift>,
        xs: X,
        ys: Y,
        plan: Option<&Plan>,
    ) -> std::result::Result<Plan, String>
    where
        DB: DrawingBackend,
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(root)
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(xs, ys)
            .map_err(|x| e(&x))?;
        let keep = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite() && (!self.log_x || x > 0.0) && (!self.log_y || y > 0.0);
        let Some(plan) = plan else {
            let base = chart.plotting_area().get_base_pixel();
            let area = chart.plotting_area().dim_in_pixel();
            let pix: Vec<Vec<(f64, f64)>> = self
                .series
                .iter()
                .map(|s| {
                    s.points
                        .iter()
                        .copied()
                        .filter(keep)
                        .map(|p| {
                            let (x, y) = chart.backend_coord(&p);
                            ((x - base.0) as f64, (y - base.1) as f64)
                        })
                        .collect()
                })
                .collect();
            let same = layout::coinciding(&pix);
            let mut samples = Vec::new();
            for (i, s) in self.series.iter().enumerate() {
                let px: Vec<layout::Px> = pix[i].iter().map(|&(x, y)| (x as i32, y as i32)).collect();
                layout::samples(&px, self.style_of(s) != Style::Points, &mut samples);
            }
            let names: Vec<String> = self.legend_entries(&same).into_iter().map(|(_, n)| n).collect();
            let size = layout::legend_size(&names, &("sans-serif", 14).into_font().into());
            let prefer = if self.legend == Legend::Right { Legend::UpperRight } else { self.legend };
            let corner = if names.is_empty() { Some(prefer) } else { layout::free_corner(prefer, size, area, &samples) };
            #[cfg(test)]
            tests::record(layout::Placed {
                title: self.title.clone(),
                covered: corner.map_or(0, |c| layout::covered(c, size, area, &samples)),
            });
            // the column: sample (20 px) and gap, the longest name, a margin
            let side_width = (size.0 - 30 - 20 + 28 + 16).max(0) as u32;
            return Ok(Plan { corner, same, side_width });
        };
        let (xt, yt) = (layout::TickLabels::default(), layout::TickLabels::default());
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_labels(if self.log_x { 40 } else { 10 })
            .y_labels(if self.log_y { 40 } else { 10 })
            .x_max_light_lines(if self.log_x { 0 } else { 10 })
            .y_max_light_lines(if self.log_y { 0 } else { 10 })
            .x_label_formatter(&|v| xt.label(*v, if self.log_x { fmt_log_tick(*v) } else { fmt_tick(snap_zero(*v, x0, x1)) }))
            .y_label_formatter(&|v| yt.label(*v, if self.log_y { fmt_log_tick(*v) } else { fmt_tick(snap_zero(*v, y0, y1)) }))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|x| e(&x))?;
        #[cfg(test)]
        tests::record_ticks(&self.title, xt.written(), yt.written());
        let entries = self.legend_entries(&plan.same);
        for (i, s) in self.series.iter().enumerate() {
            if plan.same.get(i).copied().flatten().is_some() {
                continue;
            }
            let c = PALETTE[s.colour.unwrap_or(i) % PALETTE.len()];
            if let Some(band) = &s.band {
                let mut poly: Vec<(f64, f64)> = band.iter().map(|&(x, _, hi)| (x, hi)).collect();
                poly.extend(band.iter().rev().map(|&(x, lo, _)| (x, lo)));
                poly.retain(keep);
                chart.draw_series(std::iter::once(Polygon::new(poly, c.mix(0.18).filled()))).map_err(|x| e(&x))?;
            }
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(keep).collect();
            let style = self.style_of(s);
            if style == Style::LinePoints {
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(|x| e(&x))?;
            }
            let anno = match style {
                Style::Line | Style::LinePoints => {
                    chart.draw_series(LineSeries::new(pts.clone(), c.stroke_width(2))).map_err(|x| e(&x))?
                }
                Style::Dashed => {
                    chart.draw_series(DashedLineSeries::new(pts.clone(), 7, 5, c.stroke_width(2))).map_err(|x| e(&x))?
                }
                Style::Points => chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(|x| e(&x))?,
            };
            if let Some((_, name)) = entries.iter().find(|(k, _)| *k == i) {
                anno.label(name.clone()).legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                    match style {
                        Style::Points => Circle::new((x + 9, y), 3, c.filled()).into_dyn(),
                        Style::Dashed => PathElement::new(vec![(x, y), (x + 6, y)], c.stroke_width(2)).into_dyn(),
                        _ => PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)).into_dyn(),
                    }
                });
            }
        }
        if let Some(corner) = plan.corner
            && !entries.is_empty()
        {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 14))
                .border_style(BLACK.mix(0.4))
                .background_style(WHITE.mix(0.85))
                .position(match corner {
                    Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                    Legend::UpperRight => SeriesLabelPosition::UpperRight,
                    Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
                    Legend::LowerRight | Legend::Right => SeriesLabelPosition::LowerRight,
                })
                .draw()
                .map_err(|x| e(&x))?;
        }
        Ok(plan.clone())
    }
}

/// What the planning pass of a chart decided ([`layout`]).
#[derive(Clone, Debug)]
struct Plan {
    /// The corner of the inset legend; `None`: beside the plot.
    corner: Option<Legend>,
    /// Per series, the earlier series it coincides with.
    same: Vec<Option<usize>>,
    /// Width of the legend column beside the plot, px (at most [`LEGEND_WIDTH`]).
    side_width: u32,
}

impl Draw for Chart {
    fn size(&self) -> (u32, u32) {
        self.size
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        self.draw_chart(root)
    }
}

fn pad((lo, hi): (f64, f64), log: bool) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // whole decades, so that the axis starts and ends on a labelled power of ten
        let (a, b) = (lo.log10(), hi.log10());
        let m = ((b - a) * 0.05).max(0.05);
        // a hair below the decade: plotters starts its ticks at 10^ceil(log10(lo)), and
        // log10(1e-3) rounds to −2.9999999999999996, which would skip the first decade
        (10f64.powf((a - m).floor()) * (1.0 - 1e-9), 10f64.powf((b + m).ceil()) * (1.0 + 1e-9))
    } else {
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

/// Tick labels: plain for moderate magnitudes, scientific otherwise, 3 significant digits.
pub fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

/// A tick within round-off of zero (plotters steps ticks by adding) is zero.
pub(super) fn snap_zero(v: f64, lo: f64, hi: f64) -> f64 {
    if v.abs() < 1e-9 * (hi - lo).abs() { 0.0 } else { v }
}

/// Tick labels on a log axis: only mantissas 1, 2 and 5 are written, so that the labels of
/// the 1…9 ticks plotters places inside a decade do not run into each other.
pub fn fmt_log_tick(v: f64) -> String {
    if !(v > 0.0) {
        return String::new();
    }
    let mantissa = v / 10f64.powf(v.log10().floor());
    if [1.0, 2.0, 5.0, 10.0].iter().any(|m| (mantissa - m).abs() < 1e-6 * m) { fmt_tick(v) } else { String::new() }
}

/// One sphere of a [`SphereMap`]: centre in plot units, radius in the same units, colour
/// (`None`: grey) and depth (drawn far to near, so nearer spheres cover farther ones).
#[derive(Clone, Copy, Debug)]
pub struct Disc {
    pub x: f64,
    pub y: f64,
    pub r: f64,
    pub colour: Option<usize>,
    pub depth: f64,
}

/// A projection of spheres onto a plane in true aspect ratio, with labelled axes.
pub struct SphereMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// [x0, x1, y0, y1] in plot units.
    pub view: [f64; 4],
    pub discs: Vec<Disc>,
    pub width: u32,
}

impl Draw for SphereMap {
    fn size(&self) -> (u32, u32) {
        let v = self.view;
        let aspect = ((v[3] - v[2]) / (v[1] - v[0]).max(f64::MIN_POSITIVE)).clamp(0.2, 3.0);
        let plot_w = self.width.saturating_sub(100).max(200) as f64;
        (self.width, (plot_w * aspect) as u32 + 100)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let v = self.view;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(v[0]..v[1], v[2]..v[3])
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .x_label_formatter(&|v| fmt_tick(*v))
            .y_label_formatter(&|v| fmt_tick(*v))
            .draw()
            .map_err(|x| e(&x))?;
        let (pw, _) = chart.plotting_area().dim_in_pixel();
        let scale = pw as f64 / (v[1] - v[0]);
        let mut discs = self.discs.clone();
        discs.sort_by(|a, b| a.depth.total_cmp(&b.depth));
        chart
            .draw_series(discs.iter().map(|d| {
                let c = d.colour.map_or(RGBColor(190, 190, 190), |k| PALETTE[k % PALETTE.len()]);
                let r = ((d.r * scale).round() as i32).max(1);
                EmptyElement::at((d.x, d.y))
                    + Circle::new((0, 0), r, c.filled())
                    + Circle::new((0, 0), r, BLACK.mix(0.4).stroke_width(1))
            }))
            .map_err(|x| e(&x))?;
        Ok(())
    }
}

/// Viridis, linearly interpolated between 9 stops; t in [0, 1].
pub fn colormap(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn tmp_png(path: &Path) -> std::path::PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}.png", std::process::id()))
}

fn finish_png(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        Error::io(path, e)
    })?;
    crate::io::record_write(path);
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests;
