//! The reader on real gmsh 4.8.4 output (gmsh/*.msh), the writers' round trips, and point
//! location.

use mrbench::mesh::{DataLocation, ElementKind, Mesh, PointLocator, ReadOptions, ResultView, read_msh, write_msh22, write_vtu};
use std::path::{Path, PathBuf};

fn gmsh(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("gmsh").join(name)
}

fn read(name: &str) -> Mesh {
    read_msh(&gmsh(name), ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn all_encodings_are_one_mesh() {
    for name in ["square", "valve"] {
        let base = read(&format!("{name}.msh"));
        let ulp = base.max_abs_coordinate() * f64::EPSILON;
        for suffix in ["_bin", "_41", "_41_bin"] {
            let other = read(&format!("{name}{suffix}.msh"));
            let d = base.diff(&other);
            assert_eq!((d.count_mismatches, d.element_mismatches, d.group_mismatches), (0, 0, 0), "{name}{suffix}");
            assert!(d.max_coordinate_difference <= ulp, "{name}{suffix}: {}", d.max_coordinate_difference);
            assert_eq!(other.format.binary, suffix.ends_with("bin"));
            assert_eq!(other.format.version, if suffix.contains("41") { "4.1" } else { "2.2" });
        }
    }
}

#[test]
fn region_list_of_the_valve_mesh() {
    let m = read("valve.msh");
    let rows: Vec<String> = m
        .group_summaries()
        .iter()
        .map(|g| {
            format!(
                "{:<11} tag {} dim {} elements {:>5} measure {:.9e}",
                g.name.as_deref().unwrap_or(""),
                g.tag,
                g.dim,
                g.elements,
                g.measure
            )
        })
        .collect();
    insta::assert_snapshot!(rows.join("\n"));
}

#[test]
fn second_order_mesh_has_six_node_triangles_with_edge_midpoints() {
    let m = read("square_p2.msh");
    let t = m.triangles().unwrap();
    assert_eq!(t.kind, ElementKind::Tri6);
    let tol = 4.0 * f64::EPSILON;
    for e in 0..t.len() {
        let n = t.element(e);
        for (k, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
            let (pa, pb, pm) = (m.nodes[n[a] as usize], m.nodes[n[b] as usize], m.nodes[n[3 + k] as usize]);
            for d in 0..2 {
                assert!((0.5 * (pa[d] + pb[d]) - pm[d]).abs() <= tol * 2.0, "element {e} edge {k}");
            }
        }
    }
    assert!(m.block(ElementKind::Line3).is_some());
}

#[test]
fn length_unit_scales_coordinates_and_measures() {
    let m = read_msh(&gmsh("square.msh"), ReadOptions { length_unit: 1e-3 }).unwrap();
    let s = m.group_summaries();
    let left = s.iter().find(|g| g.name.as_deref() == Some("left")).unwrap();
    assert!((left.measure - 1e-6).abs() <= 1e-6 * 1e-12);
    assert!(read_msh(&gmsh("square.msh"), ReadOptions { length_unit: -1.0 }).is_err());
}

#[test]
fn msh22_writer_round_trips_exactly_with_views() {
    let m = read("valve_41_bin.msh");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.msh");
    let nodal: Vec<f64> = m.nodes.iter().map(|x| x[0] + 2.0 * x[1]).collect();
    let tri = m.triangles().unwrap().len();
    let per_el: Vec<f64> = (0..tri * 3).map(|i| i as f64).collect();
    write_msh22(
        &p,
        &m,
        &[
            ResultView { name: "phi", location: DataLocation::Node, components: 1, values: &nodal },
            ResultView { name: "b", location: DataLocation::Element, components: 3, values: &per_el },
        ],
    )
    .unwrap();
    let back = read_msh(&p, ReadOptions::default()).unwrap();
    let d = m.diff(&back);
    assert_eq!(d.max_coordinate_difference, 0.0, "shortest round-trip formatting is exact");
    assert_eq!((d.count_mismatches, d.element_mismatches, d.group_mismatches), (0, 0, 0));
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.matches("$NodeData").count(), 1);
    assert_eq!(text.matches("$ElementData").count(), 1);
    // a view of the wrong length is an error, and the good file stays
    let bad = [ResultView { name: "short", location: DataLocation::Node, components: 1, values: &nodal[..3] }];
    assert!(write_msh22(&p, &m, &bad).is_err());
    assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
}

#[test]
fn vtu_has_every_surface_cell() {
    let m = read("valve_p2.msh");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.vtu");
    let tri = m.triangles().unwrap();
    let area: Vec<f64> = (0..tri.len()).map(|e| m.element_measure(tri, e)).collect();
    write_vtu(&p, &m, &[ResultView { name: "area", location: DataLocation::Element, components: 1, values: &area }]).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains(&format!("NumberOfPoints=\"{}\" NumberOfCells=\"{}\"", m.nodes.len(), tri.len())));
    let types = text.split("Name=\"types\" format=\"ascii\">").nth(1).unwrap().split("</DataArray>").next().unwrap();
    assert_eq!(types.split_whitespace().filter(|t| *t == "22").count(), tri.len(), "VTK quadratic triangles");
}

#[test]
fn every_centroid_locates_to_its_own_triangle() {
    let m = read("valve.msh");
    let t = m.triangles().unwrap();
    let loc = PointLocator::new(&m, t);
    for e in 0..t.len() {
        let n = t.element(e);
        let c = [0, 1].map(|d| n.iter().map(|&i| m.nodes[i as usize][d]).sum::<f64>() / 3.0);
        let l = loc.locate(c).unwrap_or_else(|| panic!("centroid of {e} not found"));
        assert_eq!(l.element, e);
        for k in 0..3 {
            assert!((l.barycentric[k] - 1.0 / 3.0).abs() < 1e-9);
        }
    }
    assert!(loc.locate([1.0, 1.0]).is_none(), "outside the air box");
    // nodes (shared by several triangles) and the box corners are found
    let bb = m.bounding_box();
    for p in [[bb.min[0], bb.min[1]], [bb.max[0], bb.max[1]], [0.0, 0.0]] {
        assert!(loc.locate(p).is_some(), "{p:?}");
    }
}

#[test]
fn gap_centre_lies_in_the_mr_channel() {
    let m = read("valve.msh");
    let t = m.triangles().unwrap();
    let l = PointLocator::new(&m, t).locate([0.0, 0.0]).unwrap();
    let g = m.groups.iter().find(|g| g.dim == 2 && g.tag == t.physical[l.element]).unwrap();
    assert_eq!(g.name.as_deref(), Some("mr"));
}

#[test]
fn structured_mesh_reads_back_after_writing() {
    let m = Mesh::structured_rectangle(2.0, 1.0, 20, 10);
    assert_eq!(m.nodes.len(), 21 * 11);
    let area: f64 = m.group_summaries().iter().filter(|g| g.dim == 2).map(|g| g.measure).sum();
    assert!((area - 2.0).abs() < 1e-13);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.msh");
    write_msh22(&p, &m, &[]).unwrap();
    let back = read_msh(&p, ReadOptions::default()).unwrap();
    assert_eq!(m.diff(&back), Default::default());
}

/// The mirrored rectangle is its own image under x → w − x and y → h − y (each triangle's
/// corner set, in exact integer cell units), covers the rectangle with positive orientation,
/// and differs from the one-diagonal mesh, which has neither mirror symmetry.
#[test]
fn the_mirrored_rectangle_is_its_own_mirror_image() {
    use std::collections::BTreeSet;
    let (nx, ny) = (6, 4);
    let cells = |m: &Mesh| -> BTreeSet<[(i64, i64); 3]> {
        let t = m.triangles().unwrap();
        (0..t.len())
            .map(|e| {
                let mut c: Vec<(i64, i64)> = t.element(e)[..3]
                    .iter()
                    .map(|&n| {
                        let p = m.nodes[n as usize];
                        ((p[0] / 3.0 * nx as f64).round() as i64, (p[1] / 2.0 * ny as f64).round() as i64)
                    })
                    .collect();
                c.sort_unstable();
                [c[0], c[1], c[2]]
            })
            .collect()
    };
    let flip = |s: &BTreeSet<[(i64, i64); 3]>, fx: bool, fy: bool| -> BTreeSet<[(i64, i64); 3]> {
        s.iter()
            .map(|t| {
                let mut c: Vec<(i64, i64)> =
                    t.iter().map(|&(i, j)| (if fx { nx as i64 - i } else { i }, if fy { ny as i64 - j } else { j })).collect();
                c.sort_unstable();
                [c[0], c[1], c[2]]
            })
            .collect()
    };
    let mirrored = Mesh::mirrored_rectangle(3.0, 2.0, nx, ny);
    let m = cells(&mirrored);
    assert_eq!(m.len(), 2 * nx * ny);
    assert_eq!(flip(&m, true, false), m, "not symmetric about x = w/2");
    assert_eq!(flip(&m, false, true), m, "not symmetric about y = h/2");
    let one_way = cells(&Mesh::structured_rectangle(3.0, 2.0, nx, ny));
    assert_ne!(flip(&one_way, true, false), one_way);
    let t = mirrored.triangles().unwrap();
    let area: f64 = (0..t.len()).map(|e| mirrored.element_measure(t, e)).sum();
    assert!((area - 6.0).abs() < 1e-13);
    for e in 0..t.len() {
        let n = t.element(e);
        let [a, b, c] = [0, 1, 2].map(|k| mirrored.nodes[n[k] as usize]);
        let twice_area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        assert!(twice_area > 0.0, "triangle {e} is clockwise");
    }
}
