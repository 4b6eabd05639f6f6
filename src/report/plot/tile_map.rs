//! A map of categories over two log axes (the design map: the model chosen at each gap/width
//! and Bingham number): every point gets a tile reaching halfway to its neighbours in log
//! space (columns by x, rows by y within a column), tinted with its category's colour, a
//! black line wherever two touching tiles differ (the boundaries), the point itself as a dot
//! on top; points at y = 0, which a log axis cannot hold, go in a strip of their own below
//! the map, on the same x axis. The legend column on the right names each category.

use super::layout::TickLabels;
use super::{Draw, PALETTE, fmt_log_tick, pad};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One point: x > 0; y > 0 on the map, y = 0 in the strip below.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tile {
    pub x: f64,
    pub y: f64,
    /// Index into [`TileMap::categories`].
    pub category: usize,
    /// Drawn as a ring (a point the caller marks, [`TileMap::hollow_label`] says why).
    pub hollow: bool,
}

/// The map ([module doc](self)). Axis labels carry units.
#[derive(Clone, Debug)]
pub struct TileMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Name and [`PALETTE`] colour of each category, in legend order.
    pub categories: Vec<(String, usize)>,
    pub tiles: Vec<Tile>,
    /// What the strip of y = 0 is, beside it ("Bi = 0").
    pub zero_label: String,
    /// The legend's line for hollow points (shown where any point is hollow).
    pub hollow_label: String,
    pub size: (u32, u32),
}

/// Half the extent of a lone column or row, decades.
const LONE: f64 = 0.15;
/// Width of the legend column, px.
const LEGEND: u32 = 300;
/// Height of the y = 0 strip with the x axis below it, px.
const STRIP: u32 = 110;

/// The cells of sorted distinct values `v` (log10): from halfway to the previous to halfway
/// to the next, the ends as far out as the inside half, or [`LONE`] for a single value.
fn cells(v: &[f64]) -> Vec<(f64, f64)> {
    (0..v.len())
        .map(|i| {
            let lo = if i > 0 {
                0.5 * (v[i - 1] + v[i])
            } else if v.len() > 1 {
                v[0] - 0.5 * (v[1] - v[0])
            } else {
                v[0] - LONE
            };
            let n = v.len();
            let hi = if i + 1 < n {
                0.5 * (v[i] + v[i + 1])
            } else if n > 1 {
                v[n - 1] + 0.5 * (v[n - 1] - v[n - 2])
            } else {
                v[0] + LONE
            };
            (lo, hi)
        })
        .collect()
}

/// Distinct values of `v` (sorted, equal within 1e-9 relative taken once).
fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    v
}

/// A tile in log10 coordinates: [x0, x1] × [y0, y1] about its point's x, and its category.
#[derive(Clone, Copy, Debug)]
struct Cell {
    at: f64,
    hollow: bool,
    x: (f64, f64),
    y: (f64, f64),
    category: usize,
}

impl TileMap {
    /// The columns (log10 x) and, per column, the cells of the map and of the strip.
    fn layout(&self) -> (Vec<Cell>, Vec<Cell>) {
        let xs = distinct(self.tiles.iter().map(|t| t.x.log10()).collect());
        let columns = cells(&xs);
        let (mut map, mut strip) = (Vec::new(), Vec::new());
        for (c, &x) in xs.iter().enumerate() {
            let here: Vec<&Tile> = self.tiles.iter().filter(|t| (t.x.log10() - x).abs() <= 1e-9 * x.abs().max(1.0)).collect();
            let mut up: Vec<(f64, usize)> = here.iter().filter(|t| t.y > 0.0).map(|t| (t.y.log10(), t.category)).collect();
            up.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            up.dedup();
            let rows = cells(&up.iter().map(|p| p.0).collect::<Vec<_>>());
            map.extend(up.iter().zip(rows).map(|(p, y)| Cell { at: x, hollow: false, x: columns[c], y, category: p.1 }));
            let mut zero: Vec<usize> = here.iter().filter(|t| t.y == 0.0).map(|t| t.category).collect();
            zero.sort();
            zero.dedup();
            let n = zero.len() as f64;
            strip.extend(zero.iter().enumerate().map(|(k, &category)| Cell {
                at: x,
                hollow: here.iter().any(|t| t.y == 0.0 && t.category == category && t.hollow),
                x: columns[c],
                y: (k as f64 / n, (k + 1) as f64 / n),
                category,
            }));
        }
        (map, strip)
    }

    fn colour(&self, category: usize) -> RGBColor {
        PALETTE[self.categories.get(category).map_or(category, |c| c.1) % PALETTE.len()]
    }

    /// A point's dot: (fill, rim, radius px), filled in its category's colour with a dark rim,
    /// or a ring of that colour on white where `hollow`.
    fn dot(&self, category: usize, hollow: bool) -> (ShapeStyle, ShapeStyle, i32) {
        let c = self.colour(category);
        match hollow {
            false => (c.filled(), BLACK.mix(0.6).stroke_width(1), 3),
            true => (WHITE.filled(), c.stroke_width(2), 4),
        }
    }
}

/// The edges where two touching cells differ in category: (x0, y0, x1, y1), log10 x and the
/// cells' own y.
fn boundaries(cells: &[Cell]) -> Vec<(f64, f64, f64, f64)> {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    let mut edges = Vec::new();
    for (i, a) in cells.iter().enumerate() {
        for b in &cells[i + 1..] {
            if a.category == b.category {
                continue;
            }
            let (ylo, yhi) = (a.y.0.max(b.y.0), a.y.1.min(b.y.1));
            let (xlo, xhi) = (a.x.0.max(b.x.0), a.x.1.min(b.x.1));
            if (close(a.x.1, b.x.0) || close(b.x.1, a.x.0)) && yhi > ylo {
                let x = if close(a.x.1, b.x.0) { a.x.1 } else { a.x.0 };
                edges.push((x, ylo, x, yhi));
            } else if (close(a.y.1, b.y.0) || close(b.y.1, a.y.0)) && xhi > xlo {
                let y = if close(a.y.1, b.y.0) { a.y.1 } else { a.y.0 };
                edges.push((xlo, y, xhi, y));
            }
        }
    }
    edges
}

impl Draw for TileMap {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(|x| e(&x))?;
        let (w, h) = root.dim_in_pixel();
        let (plot, legend) = root.split_horizontally(w.saturating_sub(LEGEND));
        let (upper, lower) = plot.split_vertically(h.saturating_sub(STRIP));
        let (map, strip) = self.layout();
        let xs: Vec<f64> = self.tiles.iter().map(|t| t.x).filter(|x| *x > 0.0).collect();
        let ys: Vec<f64> = self.tiles.iter().map(|t| t.y).filter(|y| *y > 0.0).collect();
        let span =
            |v: &[f64]| pad((v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(0.0, f64::max)), true);
        let ((x0, x1), (y0, y1)) = (span(&xs), span(&ys));
        let p10 = |v: f64| 10f64.powf(v);
        let (xt, yt) = (TickLabels::default(), TickLabels::default());

        let mut chart = ChartBuilder::on(&upper)
            .margin(14)
            .margin_bottom(4)
            .x_label_area_size(0)
            .y_label_area_size(78)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_labels(40)
            .y_labels(40)
            .x_max_light_lines(0)
            .y_max_light_lines(0)
            .y_label_formatter(&|v| yt.label(*v, fmt_log_tick(*v)))
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()
            .map_err(|x| e(&x))?;
        let clamp = |(a, b): (f64, f64), (lo, hi): (f64, f64)| (p10(a).max(lo), p10(b).min(hi));
        for c in &map {
            let ((ax, bx), (ay, by)) = (clamp(c.x, (x0, x1)), clamp(c.y, (y0, y1)));
            let fill = self.colour(c.category).mix(0.35).filled();
            chart.draw_series(std::iter::once(Rectangle::new([(ax, ay), (bx, by)], fill))).map_err(|x| e(&x))?;
        }
        for (ax, ay, bx, by) in boundaries(&map) {
            let ends = vec![(p10(ax).clamp(x0, x1), p10(ay).clamp(y0, y1)), (p10(bx).clamp(x0, x1), p10(by).clamp(y0, y1))];
            chart.draw_series(std::iter::once(PathElement::new(ends, BLACK.stroke_width(2)))).map_err(|x| e(&x))?;
        }
        chart
            .draw_series(self.tiles.iter().filter(|t| t.y > 0.0).map(|t| {
                let (fill, rim, r) = self.dot(t.category, t.hollow);
                EmptyElement::at((t.x, t.y)) + Circle::new((0, 0), r, fill) + Circle::new((0, 0), r, rim)
            }))
            .map_err(|x| e(&x))?;

        let mut row = ChartBuilder::on(&lower)
            .margin(14)
            .margin_top(4)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d((x0..x1).log_scale(), 0f64..1f64)
            .map_err(|x| e(&x))?;
        row.configure_mesh()
            .x_desc(&self.x_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_labels(40)
            .y_labels(2)
            .x_max_light_lines(0)
            .y_max_light_lines(0)
            .x_label_formatter(&|v| xt.label(*v, fmt_log_tick(*v)))
            .y_label_formatter(&|_| String::new())
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()
            .map_err(|x| e(&x))?;
        for c in &strip {
            let (ax, bx) = clamp(c.x, (x0, x1));
            let fill = self.colour(c.category).mix(0.35).filled();
            row.draw_series(std::iter::once(Rectangle::new([(ax, c.y.0), (bx, c.y.1)], fill))).map_err(|x| e(&x))?;
        }
        for (ax, ay, bx, by) in boundaries(&strip) {
            let ends = vec![(p10(ax).clamp(x0, x1), ay), (p10(bx).clamp(x0, x1), by)];
            row.draw_series(std::iter::once(PathElement::new(ends, BLACK.stroke_width(2)))).map_err(|x| e(&x))?;
        }
        row.draw_series(strip.iter().map(|c| {
            let (fill, rim, r) = self.dot(c.category, c.hollow);
            EmptyElement::at((p10(c.at), 0.5 * (c.y.0 + c.y.1))) + Circle::new((0, 0), r, fill) + Circle::new((0, 0), r, rim)
        }))
        .map_err(|x| e(&x))?;
        let (_, strip_h) = lower.dim_in_pixel();
        let label_y = (strip_h as i32 - 48) / 2;
        lower.draw(&Text::new(self.zero_label.clone(), (8, label_y), ("sans-serif", 14).into_font())).map_err(|x| e(&x))?;

        let font = ("sans-serif", 14).into_font();
        let used: Vec<usize> = (0..self.categories.len()).filter(|&k| self.tiles.iter().any(|t| t.category == k)).collect();
        for (row, &k) in used.iter().enumerate() {
            let y = 40 + 24 * row as i32;
            let c = self.colour(k);
            legend.draw(&Rectangle::new([(4, y - 8), (24, y + 8)], c.mix(0.35).filled())).map_err(|x| e(&x))?;
            legend.draw(&Circle::new((14, y), 3, c.filled())).map_err(|x| e(&x))?;
            legend.draw(&Text::new(self.categories[k].0.clone(), (32, y - 8), font.clone())).map_err(|x| e(&x))?;
        }
        let note = "black lines: where the model changes";
        let y = 40 + 24 * used.len() as i32 + 8;
        legend.draw(&PathElement::new(vec![(4, y), (24, y)], BLACK.stroke_width(2))).map_err(|x| e(&x))?;
        legend.draw(&Text::new(note, (32, y - 8), font.clone())).map_err(|x| e(&x))?;
        if self.tiles.iter().any(|t| t.hollow) {
            let y = y + 24;
            legend.draw(&Circle::new((14, y), 4, BLACK.stroke_width(2))).map_err(|x| e(&x))?;
            // the legend column is narrow: the note wraps at its words
            for (k, line) in wrap(&self.hollow_label, 34).iter().enumerate() {
                legend.draw(&Text::new(line.clone(), (32, y - 8 + 18 * k as i32), font.clone())).map_err(|x| e(&x))?;
            }
        }
        Ok(())
    }
}

/// `text` in lines of at most `width` characters, broken at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= width => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_reach_halfway_to_their_neighbours_and_boundaries_lie_between_categories() {
        assert_eq!(cells(&[0.0, 1.0, 3.0]), vec![(-0.5, 0.5), (0.5, 2.0), (2.0, 4.0)]);
        assert_eq!(cells(&[2.0]), vec![(2.0 - LONE, 2.0 + LONE)]);
        let m = TileMap {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            categories: vec![("slit".into(), 0), ("duct".into(), 1)],
            // two columns; the left one slit below duct, the right one duct throughout
            tiles: vec![
                Tile { x: 1.0, y: 1.0, category: 0, hollow: false },
                Tile { x: 1.0, y: 100.0, category: 1, hollow: false },
                Tile { x: 10.0, y: 1.0, category: 1, hollow: false },
                Tile { x: 10.0, y: 0.0, category: 1, hollow: true },
            ],
            zero_label: String::new(),
            hollow_label: String::new(),
            size: (600, 400),
        };
        let (map, strip) = m.layout();
        assert_eq!(map.len(), 3);
        assert_eq!(strip.len(), 1);
        assert!(strip[0].hollow);
        let edges = boundaries(&map);
        // between the slit tile and the duct tile above it (y = 1 decade), and between the
        // slit tile and the right column's duct tile (x = 0.5 decade, over the slit tile's rows)
        assert_eq!(edges.len(), 2, "{edges:?}");
        assert!(edges.iter().any(|&(x0, y0, x1, y1)| y0 == 1.0 && y1 == 1.0 && x0 < x1), "{edges:?}");
        assert!(edges.iter().any(|&(x0, _, x1, _)| x0 == 0.5 && x1 == 0.5), "{edges:?}");
    }
}
