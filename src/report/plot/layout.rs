//! The layout rules every [`Chart`](super::Chart) follows, decided here for all of them:
//!
//! - the inset legend goes in the corner of the plot where it covers no data — every point
//!   and every line segment sampled 2 px apart, with 3 px to spare — trying the corner the
//!   page asked for first; where every corner covers data it goes in a column beside the plot;
//! - a tick label is written once per axis (a log axis's 1-2-5 labels and rounded linear ticks
//!   can repeat a text; the repeat is left blank);
//! - curves that coincide on the plot (every point within a pixel of an earlier curve's) are
//!   drawn once, their names joined in one legend entry ("a = b");
//! - a line of three points or fewer is drawn with its points.

use super::Legend;
use plotters::prelude::*;
use std::cell::RefCell;

/// Pixels, relative to the plotting area's top-left corner.
pub(super) type Px = (i32, i32);

/// Gap between a legend box and the plot's edge, px (plotters' own).
const EDGE: i32 = 5;
/// What a legend box keeps clear of data beyond its border, px.
const CLEAR: i32 = 3;
/// Distance between the samples along a line segment, px.
const STEP: f64 = 2.0;

/// The samples a legend must not cover: the points, and for lines points along each segment.
pub(super) fn samples(pts: &[Px], line: bool, out: &mut Vec<Px>) {
    out.extend_from_slice(pts);
    if !line {
        return;
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (((b.0 - a.0) as f64).powi(2) + ((b.1 - a.1) as f64).powi(2)).sqrt();
        let n = (len / STEP).ceil().min(2000.0) as i32;
        for k in 1..n {
            let t = k as f64 / n as f64;
            out.push(((a.0 as f64 + t * (b.0 - a.0) as f64) as i32, (a.1 as f64 + t * (b.1 - a.1) as f64) as i32));
        }
    }
}

/// The legend box plotters draws for `names` in `font`: the text block plus a 30 px sample
/// column and a 10 px margin all round.
pub(super) fn legend_size(names: &[String], font: &TextStyle) -> Px {
    let mut text = MultiLineText::<_, &str>::new((0, 0), font);
    for n in names {
        text.push_line(n.as_str());
    }
    let (w, h) = text
        .estimate_dimension()
        .unwrap_or((8 * names.iter().map(|n| n.chars().count()).max().unwrap_or(0) as i32, 18 * names.len() as i32));
    (w + 30 + 20, h + 20)
}

/// The top-left pixel of a legend of `size` in `corner` of a plotting area of `area`.
pub(super) fn corner_at(corner: Legend, size: Px, area: (u32, u32)) -> Px {
    let (aw, ah) = (area.0 as i32, area.1 as i32);
    match corner {
        Legend::UpperLeft => (EDGE, EDGE),
        Legend::UpperRight => (aw - size.0 - EDGE, EDGE),
        Legend::LowerLeft => (EDGE, ah - size.1 - EDGE),
        Legend::LowerRight | Legend::Right => (aw - size.0 - EDGE, ah - size.1 - EDGE),
    }
}

/// How many samples a legend of `size` in `corner` covers.
pub(super) fn covered(corner: Legend, size: Px, area: (u32, u32), samples: &[Px]) -> usize {
    let (x, y) = corner_at(corner, size, area);
    let (x0, y0, x1, y1) = (x - CLEAR, y - CLEAR, x + size.0 + CLEAR, y + size.1 + CLEAR);
    samples.iter().filter(|&&(px, py)| px >= x0 && px <= x1 && py >= y0 && py <= y1).count()
}

/// The first corner, `prefer` first, where a legend of `size` covers no sample and fits; `None`
/// when there is none (the legend then goes beside the plot).
pub(super) fn free_corner(prefer: Legend, size: Px, area: (u32, u32), samples: &[Px]) -> Option<Legend> {
    if size.0 + 2 * EDGE > area.0 as i32 || size.1 + 2 * EDGE > area.1 as i32 {
        return None;
    }
    let order = [prefer, Legend::UpperRight, Legend::UpperLeft, Legend::LowerRight, Legend::LowerLeft];
    order.into_iter().filter(|c| *c != Legend::Right).find(|&c| covered(c, size, area, samples) == 0)
}

/// For each series, the earlier series it coincides with on the plot: the same number of
/// points, each within a pixel (`pix[i]` holds a series' points in pixels).
pub(super) fn coinciding(pix: &[Vec<(f64, f64)>]) -> Vec<Option<usize>> {
    let mut same = vec![None; pix.len()];
    for i in 0..pix.len() {
        if pix[i].is_empty() {
            continue;
        }
        same[i] = (0..i).find(|&j| {
            same[j].is_none()
                && pix[j].len() == pix[i].len()
                && pix[j].iter().zip(&pix[i]).all(|(a, b)| (a.0 - b.0).abs() <= 1.0 && (a.1 - b.1).abs() <= 1.0)
        });
    }
    same
}

/// Where a chart's legend went and how many data samples it covers there (for the tests).
#[cfg(test)]
pub(super) struct Placed {
    pub title: String,
    pub covered: usize,
}

/// One axis's tick labels: a text already written for another tick is left blank.
#[derive(Default)]
pub(super) struct TickLabels {
    seen: RefCell<Vec<(String, f64)>>,
}

impl TickLabels {
    /// `text` for the tick at `v`, or "" when an earlier tick wrote that text. Plotters formats
    /// each tick once per draw; a log axis can hold the same tick twice (10⁻¹ as a decade and
    /// as a 1-2-5 point), whose two texts on one spot read as a bold label, so any repeat is
    /// blank.
    pub(super) fn label(&self, v: f64, text: String) -> String {
        if text.is_empty() {
            return text;
        }
        let mut seen = self.seen.borrow_mut();
        match seen.iter().find(|(t, _)| *t == text) {
            Some(_) => String::new(),
            None => {
                seen.push((text.clone(), v));
                text
            }
        }
    }

    /// The texts written, in order.
    #[cfg(test)]
    pub(super) fn written(&self) -> Vec<String> {
        self.seen.borrow().iter().map(|(t, _)| t.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_legend_goes_where_it_covers_nothing() {
        let area = (600, 400);
        let size = (150, 60);
        // data in the upper left only: the page's upper-left legend moves to the upper right
        let mut s = Vec::new();
        samples(&[(0, 0), (100, 50)], true, &mut s);
        assert!(covered(Legend::UpperLeft, size, area, &s) > 0);
        assert_eq!(free_corner(Legend::UpperLeft, size, area, &s), Some(Legend::UpperRight));
        // a line across the whole top: a lower corner
        samples(&[(0, 10), (600, 10)], true, &mut s);
        assert_eq!(free_corner(Legend::UpperLeft, size, area, &s), Some(Legend::LowerRight));
        // the segment's samples count, not only its end points: a diagonal through every corner
        let mut d = Vec::new();
        samples(&[(0, 0), (600, 400)], true, &mut d);
        samples(&[(0, 400), (600, 0)], true, &mut d);
        assert!(d.iter().filter(|p| p.0 > 50 && p.0 < 550).count() > 400);
        assert_eq!(free_corner(Legend::UpperLeft, size, area, &d), None);
        // points only, no line between them: the corners between stay free
        let mut p = Vec::new();
        samples(&[(10, 10), (590, 390)], false, &mut p);
        assert_eq!(free_corner(Legend::UpperLeft, size, area, &p), Some(Legend::UpperRight));
        // a legend larger than the plot goes beside it
        assert_eq!(free_corner(Legend::UpperLeft, (700, 60), area, &[]), None);
    }

    #[test]
    fn a_repeated_tick_text_is_written_once() {
        let t = TickLabels::default();
        assert_eq!(t.label(1.0, "1".into()), "1");
        assert_eq!(t.label(1.0, "1".into()), "", "the same tick twice is written once");
        assert_eq!(t.label(1.0004, "1".into()), "", "another tick with that text is blank");
        assert_eq!(t.label(2.0, "2".into()), "2");
        assert_eq!(t.written(), ["1", "2"]);
    }

    #[test]
    fn curves_within_a_pixel_coincide() {
        let a = vec![(0.0, 0.0), (10.0, 10.0)];
        let b = vec![(1.0, 0.0), (10.0, 9.0)];
        let c = vec![(0.0, 0.0), (10.0, 12.0)];
        assert_eq!(coinciding(&[a.clone(), b, c, a]), [None, Some(0), None, Some(0)]);
    }
}
