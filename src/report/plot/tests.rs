use super::mesh_map::clip_to;
use super::*;
use std::cell::RefCell;

/// A chart's title and the tick texts it wrote on x and on y.
type Ticks = (String, Vec<String>, Vec<String>);

thread_local! {
    static PLACED: RefCell<Vec<layout::Placed>> = const { RefCell::new(Vec::new()) };
    static TICKS: RefCell<Vec<Ticks>> = const { RefCell::new(Vec::new()) };
}

/// Notes where a chart's legend went (the planning pass calls it).
pub(super) fn record(p: layout::Placed) {
    PLACED.with(|v| v.borrow_mut().push(p));
}

/// Notes the tick texts a chart wrote on each axis.
pub(super) fn record_ticks(title: &str, x: Vec<String>, y: Vec<String>) {
    TICKS.with(|v| v.borrow_mut().push((title.to_string(), x, y)));
}

/// The charts drawn on this thread since the last call that break a layout rule: a legend
/// covering data, a tick text written twice on one axis. Page tests call it after building a
/// page.
pub(crate) fn layout_faults() -> Vec<String> {
    let mut faults = Vec::new();
    PLACED.with(|v| {
        for p in v.borrow_mut().drain(..) {
            if p.covered > 0 {
                faults.push(format!("{}: the legend covers {} samples of data", p.title, p.covered));
            }
        }
    });
    TICKS.with(|v| {
        for (title, x, y) in v.borrow_mut().drain(..) {
            for (axis, t) in [("x", x), ("y", y)] {
                let mut u = t.clone();
                u.sort();
                u.dedup();
                if u.len() != t.len() {
                    faults.push(format!("{title}: {axis} tick texts repeat: {t:?}"));
                }
            }
        }
    });
    faults
}

/// A log axis over five decades and a linear one whose rounded ticks repeat write each tick
/// text once; a legend asked for where the data is goes elsewhere.
#[test]
fn charts_keep_their_layout_rules() {
    let _ = layout_faults();
    let xs: Vec<f64> = (0..50).map(|k| 1e-6 * 10f64.powf(k as f64 / 10.0)).collect();
    let mut c = Chart::new("log", "x (1)", "y (1)");
    c.log_x = true;
    c.log_y = true;
    c = c.series("a, a long name for a legend", xs.iter().map(|&x| (x, x)).collect(), Style::Line);
    c = c.series("b", xs.iter().map(|&x| (x, 2.0 * x)).collect(), Style::Line);
    c.svg().unwrap();
    // a narrow linear range: ticks 1.0001, 1.0002, … all print as "1"
    let mut l = Chart::new("narrow", "x (1)", "y (1)");
    l.legend = Legend::UpperLeft;
    l = l.series("upper left data", (0..20).map(|k| (k as f64, 1.0 + 1e-5 * k as f64)).rev().collect(), Style::Line);
    let svg = l.svg().unwrap();
    assert_eq!(layout_faults(), Vec::<String>::new());
    assert!(svg.contains("upper left data"));
}

/// Curves that coincide are drawn once, with one legend entry naming both.
#[test]
fn coinciding_curves_share_one_legend_entry() {
    let pts: Vec<(f64, f64)> = (0..10).map(|k| (k as f64, (k * k) as f64)).collect();
    let c =
        Chart::new("same", "x (1)", "y (1)").series("model a", pts.clone(), Style::Line).series("model b", pts, Style::Dashed);
    let svg = c.svg().unwrap();
    assert!(svg.contains("model a = model b"), "{svg}");
    let _ = layout_faults();
}

#[test]
fn ticks_are_short() {
    assert_eq!(fmt_tick(0.0), "0");
    assert_eq!(fmt_tick(0.25), "0.25");
    assert_eq!(fmt_tick(1500.0), "1500");
    assert_eq!(fmt_tick(2.5e-5), "2.5e-5");
    assert_eq!(fmt_tick(-3e6), "-3e6");
    assert_eq!(fmt_log_tick(0.02), "0.02");
    assert_eq!(fmt_log_tick(5e-7), "5e-7");
    assert_eq!(fmt_log_tick(0.07), "");
    assert_eq!(fmt_log_tick(300.0), "");
}

#[test]
fn clipping_keeps_inside_and_cuts_outside() {
    let tri = [(0.0, 0.0), (2.0, 0.0), (0.0, 2.0)];
    assert_eq!(clip_to(&tri, [-1.0, 3.0, -1.0, 3.0]).len(), 3);
    let c = clip_to(&tri, [0.0, 1.0, 0.0, 1.0]);
    assert!(c.iter().all(|p| p.0 <= 1.0 + 1e-15 && p.1 <= 1.0 + 1e-15));
    assert!(clip_to(&tri, [5.0, 6.0, 5.0, 6.0]).is_empty());
}

#[test]
fn colormap_ends() {
    assert_eq!(colormap(0.0), RGBColor(68, 1, 84));
    assert_eq!(colormap(1.0), RGBColor(253, 231, 37));
}

/// A mesh map's axes print a tick at zero as 0, not as the round-off of the tick step
/// (the valve's regions map showed "6.94e-18"), in metres and in millimetres.
#[test]
fn mesh_map_ticks_at_zero_print_as_zero() {
    let mesh = crate::mesh::read_msh(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("gmsh/valve.msh"),
        crate::mesh::ReadOptions::default(),
    )
    .unwrap();
    let tri = mesh.triangles().unwrap();
    for unit in [LengthUnit::Metre, LengthUnit::Millimetre] {
        let m = MeshMap {
            mesh: &mesh,
            block: tri,
            title: "valve".into(),
            colour: MeshColour::Regions,
            view: None,
            edges: false,
            width: 900,
            unit,
        };
        let svg = m.svg().unwrap();
        let texts: Vec<&str> = svg.split("<text").skip(1).filter_map(|t| t.split('>').nth(1)?.split('<').next()).collect();
        let ticks: Vec<f64> = texts.iter().filter_map(|t| t.trim().parse::<f64>().ok()).collect();
        assert!(ticks.contains(&0.0), "{unit:?}: a tick at zero: {texts:?}");
        assert!(ticks.iter().all(|&t| t == 0.0 || t.abs() > 1e-6), "{unit:?}: {ticks:?}");
    }
}
