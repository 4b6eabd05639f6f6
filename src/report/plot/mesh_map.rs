//! Maps of a triangle mesh coloured per element (a scalar with its colour bar, or the
//! physical regions with their names), in the page's length unit and at the true aspect ratio
//! or with the stretch said in the title.

use super::{Draw, PALETTE, colormap, fmt_tick, snap_zero};
use crate::mesh::{ElementBlock, Mesh};
use plotters::coord::Shift;
use plotters::prelude::*;

/// What a mesh map colours each triangle by.
#[derive(Clone, Debug)]
pub enum MeshColour<'a> {
    /// One scalar per triangle, on a continuous colour bar labelled with the given text.
    Scalar { values: &'a [f64], label: &'a str, log: bool },
    /// The physical group of each triangle, with a legend of group names.
    Regions,
}

/// A map of a triangle mesh, coloured per element, in true aspect ratio.
pub struct MeshMap<'a> {
    pub mesh: &'a Mesh,
    pub block: &'a ElementBlock,
    pub title: String,
    pub colour: MeshColour<'a>,
    /// Part of the plane to show, metres: [x0, x1, y0, y1]; the bounding box by default.
    pub view: Option<[f64; 4]>,
    /// Draw element edges.
    pub edges: bool,
    /// Width of the plot in pixels; the height follows the view's aspect ratio.
    pub width: u32,
    /// The unit the axes are labelled in (the mesh is in metres).
    pub unit: LengthUnit,
}

/// A length unit for map axes: the page's one unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LengthUnit {
    Metre,
    Millimetre,
}

impl LengthUnit {
    fn per_metre(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Millimetre => 1e3,
        }
    }
    fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Metre => "m",
            LengthUnit::Millimetre => "mm",
        }
    }
}

/// Height over width a map may be drawn at; a view outside is stretched to the nearest bound
/// and its title says by how much.
const MAP_ASPECT: (f64, f64) = (0.2, 3.0);

impl MeshMap<'_> {
    fn view(&self) -> [f64; 4] {
        self.view.unwrap_or_else(|| {
            let b = self.mesh.bounding_box();
            [b.min[0], b.max[0], b.min[1], b.max[1]]
        })
    }

    /// The view's height over width, and the factor the drawing stretches y by to keep it
    /// within [`MAP_ASPECT`] (1 for a true aspect ratio).
    fn aspect(&self) -> (f64, f64) {
        let v = self.view();
        let truth = (v[3] - v[2]) / (v[1] - v[0]).max(f64::MIN_POSITIVE);
        let shown = truth.clamp(MAP_ASPECT.0, MAP_ASPECT.1);
        (shown, shown / truth)
    }

    /// The title with the stretch said, when the map is not at its true aspect ratio.
    fn full_title(&self) -> String {
        let (_, stretch) = self.aspect();
        if (stretch - 1.0).abs() < 0.01 {
            self.title.clone()
        } else {
            format!("{} (y stretched ×{})", self.title, fmt_tick(stretch))
        }
    }

    /// Plot area is placed left; 190 px on the right hold the colour bar or legend.
    fn pixels(&self) -> (u32, u32) {
        let plot_w = self.width.saturating_sub(190 + 90).max(200) as f64;
        (self.width, (plot_w * self.aspect().0) as u32 + 110)
    }

    fn draw_map<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (w, _) = root.dim_in_pixel();
        let (main, side) = root.split_horizontally(w.saturating_sub(190));
        let k = self.unit.per_metre();
        let v = self.view().map(|c| c * k);
        let (x_desc, y_desc) = (format!("x ({})", self.unit.symbol()), format!("y ({})", self.unit.symbol()));
        let mut chart = ChartBuilder::on(&main)
            .caption(self.full_title(), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(78)
            .build_cartesian_2d(v[0]..v[1], v[2]..v[3])
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_label_formatter(&|x| fmt_tick(snap_zero(*x, v[0], v[1])))
            .y_label_formatter(&|y| fmt_tick(snap_zero(*y, v[2], v[3])))
            // a label per ~70 px, at least 4 asked, so a narrow map still gets several nice ticks
            .x_labels(((w.saturating_sub(190 + 90)) / 70).clamp(4, 8) as usize)
            .draw()
            .map_err(|x| e(&x))?;
        let groups: Vec<i32> = {
            let mut g: Vec<i32> = self.block.physical.clone();
            g.sort_unstable();
            g.dedup();
            g
        };
        let scalar = match &self.colour {
            MeshColour::Scalar { values, log, .. } => Some((*values, scalar_range(values, *log), *log)),
            MeshColour::Regions => None,
        };
        let mut polys = Vec::with_capacity(self.block.len());
        for el in 0..self.block.len() {
            let n = self.block.element(el);
            let tri: Vec<(f64, f64)> =
                n[..3].iter().map(|&i| (k * self.mesh.nodes[i as usize][0], k * self.mesh.nodes[i as usize][1])).collect();
            let clipped = clip_to(&tri, v);
            if clipped.len() < 3 {
                continue;
            }
            let colour = match scalar {
                Some((vals, (lo, hi), log)) => colormap(normalise(vals[el], lo, hi, log)),
                None => {
                    let k = groups.iter().position(|&g| g == self.block.physical[el]).unwrap_or(0);
                    PALETTE[k % PALETTE.len()]
                }
            };
            polys.push((clipped, colour));
        }
        chart.draw_series(polys.iter().map(|(p, c)| Polygon::new(p.clone(), c.filled()))).map_err(|x| e(&x))?;
        if self.edges {
            chart
                .draw_series(polys.iter().map(|(p, _)| {
                    let mut q = p.clone();
                    q.push(p[0]);
                    PathElement::new(q, BLACK.mix(0.35).stroke_width(1))
                }))
                .map_err(|x| e(&x))?;
        }
        // side panel: colour bar or region legend
        let font = ("sans-serif", 14).into_font();
        match (&self.colour, scalar) {
            (MeshColour::Scalar { label, .. }, Some((_, (lo, hi), log))) => {
                let (x0, y0, bh) = (20, 60, 260);
                for k in 0..bh {
                    let t = 1.0 - k as f64 / (bh - 1) as f64;
                    side.draw(&Rectangle::new([(x0, y0 + k), (x0 + 22, y0 + k + 1)], colormap(t).filled())).map_err(|x| e(&x))?;
                }
                side.draw(&Rectangle::new([(x0, y0), (x0 + 22, y0 + bh)], BLACK.stroke_width(1))).map_err(|x| e(&x))?;
                for k in 0..=4 {
                    let t = k as f64 / 4.0;
                    let val = if log { 10f64.powf(lo.log10() + t * (hi.log10() - lo.log10())) } else { lo + t * (hi - lo) };
                    // a value within a millionth of the bar's span of zero is zero at the bar's
                    // resolution (a velocity's −8e-12 m/s round-off at a wall is not its minimum)
                    let val = if !log && val.abs() < 1e-6 * (hi - lo) { 0.0 } else { val };
                    let y = y0 + ((1.0 - t) * (bh - 1) as f64) as i32;
                    side.draw(&Text::new(fmt_tick(val), (x0 + 28, y - 7), font.clone())).map_err(|x| e(&x))?;
                }
                side.draw(&Text::new(label.to_string(), (8, 30), font.clone())).map_err(|x| e(&x))?;
            }
            _ => {
                for (k, g) in groups.iter().enumerate() {
                    let y = 60 + 24 * k as i32;
                    side.draw(&Rectangle::new([(16, y), (34, y + 16)], PALETTE[k % PALETTE.len()].filled()))
                        .map_err(|x| e(&x))?;
                    let name = self
                        .mesh
                        .groups
                        .iter()
                        .find(|p| p.dim == 2 && p.tag == *g)
                        .and_then(|p| p.name.clone())
                        .unwrap_or_else(|| format!("tag {g}"));
                    side.draw(&Text::new(name, (42, y + 1), font.clone())).map_err(|x| e(&x))?;
                }
                side.draw(&Text::new("region".to_string(), (16, 30), font.clone())).map_err(|x| e(&x))?;
            }
        }
        Ok(())
    }
}

impl Draw for MeshMap<'_> {
    fn size(&self) -> (u32, u32) {
        self.pixels()
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        self.draw_map(root)
    }
}

fn scalar_range(values: &[f64], log: bool) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for &v in values.iter().filter(|v| v.is_finite() && (!log || **v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi <= lo {
        hi = lo + lo.abs().max(1.0) * 1e-9;
    }
    (lo, hi)
}

fn normalise(v: f64, lo: f64, hi: f64, log: bool) -> f64 {
    let t = if log { (v.max(lo).log10() - lo.log10()) / (hi.log10() - lo.log10()) } else { (v - lo) / (hi - lo) };
    if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 }
}

/// Sutherland–Hodgman clipping of a convex polygon to the rectangle [x0, x1] × [y0, y1].
pub(super) fn clip_to(poly: &[(f64, f64)], v: [f64; 4]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = poly.to_vec();
    let edges: [(usize, f64, bool); 4] = [(0, v[0], true), (0, v[1], false), (1, v[2], true), (1, v[3], false)];
    for (axis, bound, keep_above) in edges {
        let inside = |p: &(f64, f64)| {
            let c = if axis == 0 { p.0 } else { p.1 };
            if keep_above { c >= bound } else { c <= bound }
        };
        let input = std::mem::take(&mut out);
        for i in 0..input.len() {
            let (a, b) = (input[i], input[(i + 1) % input.len()]);
            let (ia, ib) = (inside(&a), inside(&b));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let (ca, cb) = if axis == 0 { (a.0, b.0) } else { (a.1, b.1) };
                let t = (bound - ca) / (cb - ca);
                out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}
