//! The built-in mesher: a 2D triangle mesh of a domain painted with axis-aligned rectangles,
//! graded by a size function, with the physical groups a gmsh mesh of the same geometry
//! carries, so that the field solver needs nothing but Rust (gmsh, when installed, is the
//! other mesher of the valve designs).
//!
//! The triangulation and its quality are spade's (a constrained Delaunay triangulation and
//! its Ruppert-style refinement, exact predicates); this module decides where the points go:
//!
//! 1. **Interfaces.** The rectangles' coordinates cut the plane into a grid of cells; each
//!    cell takes the tag of the last rectangle that holds its centre ([`Layout::tag_at`]), and
//!    every cell edge with different tags on its two sides is an interface. The interfaces and
//!    the outline are joined into straight runs between corners (a point where the runs turn,
//!    meet a third run, or change group), so a run is split only where the geometry asks.
//! 2. **Boundary points.** Each run gets N = round(∫ ds / h(s)) pieces, spaced at equal steps
//!    of ∫ ds / h: a graded edge whose pieces are h long where h is the local size.
//! 3. **Interior points.** A quadtree over the domain splits a cell while its side exceeds
//!    [`BuiltinParams::cell_over_h`] × h(centre); each leaf's centre is a point, unless it lies
//!    within [`BuiltinParams::clearance`] × h of a run (it would make a sliver with the
//!    boundary points).
//! 4. **Triangulation.** spade triangulates the points with every boundary piece as a
//!    constraint edge, then refines until no angle is below [`BuiltinParams::min_angle_deg`]
//!    (constraint edges split where encroached, so they stay in the mesh).
//! 5. **Groups.** A triangle takes the tag of its centroid; a triangle edge without a
//!    neighbour across it is a line element of the outline edge it lies on.

use super::{ElementBlock, ElementKind, Mesh, MeshFormat, PhysicalGroup};
use spade::{AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation};
use std::collections::BTreeMap;
use std::time::Instant;

/// An axis-aligned rectangle of one region, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// The physical tag of the region it paints.
    pub tag: i32,
    pub lo: [f64; 2],
    pub hi: [f64; 2],
}

impl Rect {
    fn holds(&self, p: [f64; 2]) -> bool {
        p[0] >= self.lo[0] && p[0] <= self.hi[0] && p[1] >= self.lo[1] && p[1] <= self.hi[1]
    }
}

/// The geometry to mesh: a convex outline and the regions painted inside it.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The domain's boundary, counter-clockwise; edge k runs from vertex k to vertex k + 1
    /// (the last back to the first).
    pub outline: Vec<[f64; 2]>,
    /// The physical tag of the line group each outline edge belongs to.
    pub outline_groups: Vec<i32>,
    /// Regions painted in order: a point takes the tag of the last rectangle holding it.
    pub rects: Vec<Rect>,
    /// The tag of the points inside the outline that no rectangle holds.
    pub background: i32,
    /// The physical groups (2D regions and 1D lines), with their names.
    pub groups: Vec<PhysicalGroup>,
    /// Outline groups whose edges are chords of a circle: their nodes are moved onto it after
    /// meshing (a refined chord's midpoint lies a sagitta inside), (group, centre, radius).
    pub circles: Vec<(i32, [f64; 2], f64)>,
}

impl Layout {
    /// The region tag at `p`.
    pub fn tag_at(&self, p: [f64; 2]) -> i32 {
        self.rects.iter().rev().find(|r| r.holds(p)).map_or(self.background, |r| r.tag)
    }

    /// Whether `p` lies inside the outline (or on it).
    fn inside(&self, p: [f64; 2]) -> bool {
        let n = self.outline.len();
        (0..n).all(|k| cross(self.outline[k], self.outline[(k + 1) % n], p) >= 0.0)
    }
}

/// How the points are placed (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuiltinParams {
    /// A quadtree leaf's side over the local size: 1.2 makes the right triangles of the leaf
    /// centres as many per area as gmsh's frontal-Delaunay triangles of edge h (gmsh/valve.geo
    /// meshed both ways: 5526 nodes against 5.6k here).
    pub cell_over_h: f64,
    /// The closest an interior point may come to a boundary run, in sizes h.
    pub clearance: f64,
    /// spade's refinement lifts every angle above this, degrees (spade guarantees up to 30°,
    /// and terminates reliably at 25°).
    pub min_angle_deg: f64,
    /// The most points a mesh may have: sizes that ask for more are refused before the
    /// triangulation (4·10^6 points are about 8·10^6 triangles, a field solve of minutes and
    /// gigabytes).
    pub max_points: usize,
}

impl Default for BuiltinParams {
    fn default() -> Self {
        BuiltinParams { cell_over_h: 1.2, clearance: 0.5, min_angle_deg: 25.0, max_points: 4_000_000 }
    }
}

/// What a built-in meshing made and cost.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BuiltinInfo {
    pub nodes: usize,
    pub triangles: usize,
    pub boundary_points: usize,
    pub interior_points: usize,
    /// Points spade's refinement added for the angle bound.
    pub refinement_points: usize,
    /// Whether the refinement met the angle bound everywhere within its point budget.
    pub refinement_complete: bool,
    /// The smallest angle of the mesh, degrees.
    pub min_angle_deg: f64,
    pub seconds: f64,
}

/// A straight run of the boundary graph between two corners, with the line group it belongs
/// to when it lies on the outline.
#[derive(Clone, Copy, Debug)]
struct Run {
    a: [f64; 2],
    b: [f64; 2],
}

/// Meshes `layout` with element size `size(p)` (m, > 0 everywhere in the domain).
pub fn mesh(layout: &Layout, size: &dyn Fn([f64; 2]) -> f64, params: &BuiltinParams) -> Result<(Mesh, BuiltinInfo), String> {
    let t0 = Instant::now();
    check_layout(layout)?;
    let runs = runs(layout);
    let (points, edges, boundary_points) = place_points(layout, &runs, size, params)?;
    let interior_points = points.len() - boundary_points;
    // 4. the constrained triangulation and its refinement
    let vertices: Vec<Point2<f64>> = points.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let mut conflicts = Vec::new();
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(vertices, edges, |e| conflicts.push(e))
        .map_err(|e| format!("spade could not triangulate the points: {e:?}"))?;
    if let Some([a, b]) = conflicts.first() {
        return Err(format!(
            "{} boundary pieces cross another, the first from ({:e}, {:e}) to ({:e}, {:e}) m: the regions' rectangles overlap the outline",
            conflicts.len(),
            points[*a][0],
            points[*a][1],
            points[*b][0],
            points[*b][1]
        ));
    }
    let before = cdt.num_vertices();
    // every face refined: the outline is convex, so the triangulation's hull is the domain
    // (spade's exclusion of outer faces counts constraint loops, and would take a region
    // inside two loops, the core inside the air box, for outside)
    let refinement = cdt.refine(
        RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(params.min_angle_deg))
            .with_max_additional_vertices(10 * before),
    );
    let refinement_points = cdt.num_vertices() - before;
    // 5. triangles by their centroid's region, line elements on the outline
    let mut nodes = vec![usize::MAX; cdt.num_vertices()];
    let mut mesh = Mesh {
        format: MeshFormat { version: "built-in".into(), binary: false },
        nodes: Vec::new(),
        node_tags: Vec::new(),
        blocks: Vec::new(),
        groups: layout.groups.clone(),
    };
    let mut node = |v: usize, p: Point2<f64>, mesh: &mut Mesh| -> u32 {
        if nodes[v] == usize::MAX {
            nodes[v] = mesh.nodes.len();
            mesh.nodes.push([p.x, p.y, 0.0]);
            mesh.node_tags.push(mesh.nodes.len() as u64);
        }
        nodes[v] as u32
    };
    let mut kept = vec![false; cdt.num_all_faces()];
    for f in cdt.inner_faces() {
        let [a, b, c] = f.positions();
        let g = [(a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0];
        kept[f.fix().index()] = layout.inside(g);
    }
    let (mut tri, mut lines) = (ElementBlock::new(ElementKind::Tri3), ElementBlock::new(ElementKind::Line2));
    for f in cdt.inner_faces().filter(|f| kept[f.fix().index()]) {
        let [a, b, c] = f.positions();
        let g = [(a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0];
        let tag = layout.tag_at(g);
        let conn: Vec<u32> = f.vertices().iter().map(|v| node(v.fix().index(), v.position(), &mut mesh)).collect();
        push(&mut tri, tag, &conn);
        for e in f.adjacent_edges() {
            let across = e.rev().face();
            if across.as_inner().is_some_and(|o| kept[o.fix().index()]) {
                continue;
            }
            let (p, q) = (e.from().position(), e.to().position());
            let mid = [0.5 * (p.x + q.x), 0.5 * (p.y + q.y)];
            let group = outline_edge_of(layout, mid).map(|k| layout.outline_groups[k]).ok_or_else(|| {
                format!("a triangle edge at ({:e}, {:e}) m has no triangle across it but lies on no outline edge", mid[0], mid[1])
            })?;
            let conn = [node(e.from().fix().index(), p, &mut mesh), node(e.to().fix().index(), q, &mut mesh)];
            push(&mut lines, group, &conn);
        }
    }
    for &(group, c, radius) in &layout.circles {
        for e in (0..lines.len()).filter(|&e| lines.physical[e] == group) {
            for &n in lines.element(e) {
                let p = &mut mesh.nodes[n as usize];
                let r = (p[0] - c[0]).hypot(p[1] - c[1]);
                (p[0], p[1]) = (c[0] + (p[0] - c[0]) * radius / r, c[1] + (p[1] - c[1]) * radius / r);
            }
        }
    }
    let min_angle = (0..tri.len())
        .map(|e| {
            let p = |k: usize| {
                let n = mesh.nodes[tri.element(e)[k] as usize];
                Point2::new(n[0], n[1])
            };
            smallest_angle([p(0), p(1), p(2)])
        })
        .fold(f64::INFINITY, f64::min);
    mesh.blocks = vec![lines, tri];
    let info = BuiltinInfo {
        nodes: mesh.nodes.len(),
        triangles: mesh.blocks[1].len(),
        boundary_points,
        interior_points,
        refinement_points,
        refinement_complete: refinement.refinement_complete,
        min_angle_deg: min_angle.to_degrees(),
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok((mesh, info))
}

/// The boundary points (graded along each run) and the interior ones (the quadtree's leaf
/// centres), the boundary pieces as index pairs, and how many of the points are on the
/// boundary (module doc, steps 2 and 3).
#[allow(clippy::type_complexity)]
fn place_points(
    layout: &Layout,
    runs: &[Run],
    size: &dyn Fn([f64; 2]) -> f64,
    params: &BuiltinParams,
) -> Result<(Vec<[f64; 2]>, Vec<[usize; 2]>, usize), String> {
    // 2. boundary points, each run from corner to corner (corners shared by key)
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut index: BTreeMap<[u64; 2], usize> = BTreeMap::new();
    let mut id = |p: [f64; 2], points: &mut Vec<[f64; 2]>| -> usize {
        *index.entry([p[0].to_bits(), p[1].to_bits()]).or_insert_with(|| {
            points.push(p);
            points.len() - 1
        })
    };
    let mut edges = Vec::new();
    for r in runs {
        let ts = graded_steps(r, size, params.max_points)?;
        let mut last = id(r.a, &mut points);
        for &t in &ts[1..ts.len() - 1] {
            let p = [r.a[0] + t * (r.b[0] - r.a[0]), r.a[1] + t * (r.b[1] - r.a[1])];
            let k = id(p, &mut points);
            edges.push([last, k]);
            last = k;
        }
        let end = id(r.b, &mut points);
        edges.push([last, end]);
    }
    let boundary_points = points.len();
    // 3. interior points from the quadtree
    let (lo, hi) = bounds(&layout.outline);
    let side = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let mut stack = vec![([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])], 0.5 * side)];
    while let Some((c, half)) = stack.pop() {
        if outside_by(layout, c) > half * std::f64::consts::SQRT_2 {
            continue;
        }
        let h = size(c);
        if !(h > 0.0 && h.is_finite()) {
            return Err(format!("the element size at ({:e}, {:e}) m is {h}: expected a positive number of metres", c[0], c[1]));
        }
        if points.len() + stack.len() > params.max_points {
            return Err(format!(
                "the element sizes ask for more than {} points (the size is {h:e} m at ({:e}, {:e}) m): larger sizes or fewer divisions",
                params.max_points, c[0], c[1]
            ));
        }
        if 2.0 * half > params.cell_over_h * h {
            let q = 0.5 * half;
            for (dx, dy) in [(-q, -q), (q, -q), (-q, q), (q, q)] {
                stack.push(([c[0] + dx, c[1] + dy], q));
            }
        } else if layout.inside(c) && runs.iter().all(|r| distance(r, c) >= params.clearance * h) {
            points.push(c);
        }
    }
    Ok((points, edges, boundary_points))
}

/// How many points a mesh of `layout` at `size` would start from (boundary and interior,
/// before spade's refinement adds its few): a design's size checked before gmsh meshes it.
pub fn point_count(layout: &Layout, size: &dyn Fn([f64; 2]) -> f64, params: &BuiltinParams) -> Result<usize, String> {
    check_layout(layout)?;
    Ok(place_points(layout, &runs(layout), size, params)?.0.len())
}

fn push(b: &mut ElementBlock, tag: i32, conn: &[u32]) {
    b.tags.push(b.tags.len() as u64 + 1);
    b.physical.push(tag);
    b.entity.push(tag);
    b.connectivity.extend_from_slice(conn);
}

/// (b − a) × (p − a): positive where p is left of a → b.
fn cross(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

fn bounds(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// The outline must be convex and counter-clockwise with a group per edge, and every
/// rectangle inside it with a positive area: what the interface construction assumes.
fn check_layout(layout: &Layout) -> Result<(), String> {
    let n = layout.outline.len();
    if n < 3 || layout.outline_groups.len() != n {
        return Err(format!(
            "the outline has {n} vertices and {} edge groups: expected ≥ 3 and one per edge",
            layout.outline_groups.len()
        ));
    }
    for k in 0..n {
        let (a, b, c) = (layout.outline[k], layout.outline[(k + 1) % n], layout.outline[(k + 2) % n]);
        if !(cross(a, b, c) > 0.0) {
            return Err(format!(
                "the outline turns the wrong way at ({:e}, {:e}) m: expected a convex counter-clockwise polygon",
                b[0], b[1]
            ));
        }
    }
    for r in &layout.rects {
        if !(r.hi[0] > r.lo[0] && r.hi[1] > r.lo[1]) {
            return Err(format!(
                "region {}: a rectangle from ({:e}, {:e}) to ({:e}, {:e}) m has no area",
                r.tag, r.lo[0], r.lo[1], r.hi[0], r.hi[1]
            ));
        }
        for p in [r.lo, r.hi, [r.lo[0], r.hi[1]], [r.hi[0], r.lo[1]]] {
            if !layout.inside(p) {
                return Err(format!("region {}: the corner ({:e}, {:e}) m lies outside the outline", r.tag, p[0], p[1]));
            }
        }
    }
    Ok(())
}

/// The boundary graph (module doc, step 1) as straight runs between corners.
fn runs(layout: &Layout) -> Vec<Run> {
    let key = |p: [f64; 2]| [p[0].to_bits(), p[1].to_bits()];
    let mut xs: Vec<f64> = layout.rects.iter().flat_map(|r| [r.lo[0], r.hi[0]]).collect();
    let mut ys: Vec<f64> = layout.rects.iter().flat_map(|r| [r.lo[1], r.hi[1]]).collect();
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let tag = |i: isize, j: isize| -> i32 {
        let (nx, ny) = (xs.len() as isize - 1, ys.len() as isize - 1);
        if i < 0 || j < 0 || i >= nx || j >= ny {
            return layout.background;
        }
        let (i, j) = (i as usize, j as usize);
        layout.tag_at([0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1])])
    };
    // unit pieces of the interfaces, as (from, to, group): group −1 for an interface inside
    let mut pieces: Vec<([f64; 2], [f64; 2], i32)> = Vec::new();
    for i in 0..xs.len() {
        for j in 0..ys.len().saturating_sub(1) {
            if tag(i as isize - 1, j as isize) != tag(i as isize, j as isize) {
                pieces.push(([xs[i], ys[j]], [xs[i], ys[j + 1]], -1));
            }
        }
    }
    for j in 0..ys.len() {
        for i in 0..xs.len().saturating_sub(1) {
            if tag(i as isize, j as isize - 1) != tag(i as isize, j as isize) {
                pieces.push(([xs[i], ys[j]], [xs[i + 1], ys[j]], -1));
            }
        }
    }
    // a piece on the outline is the outline's; the outline is split at every piece's end on it
    let n = layout.outline.len();
    let on_edge = |k: usize, p: [f64; 2]| on_segment(layout.outline[k], layout.outline[(k + 1) % n], p);
    pieces.retain(|(a, b, _)| !(0..n).any(|k| on_edge(k, *a) && on_edge(k, *b)));
    for k in 0..n {
        let (a, b) = (layout.outline[k], layout.outline[(k + 1) % n]);
        let mut cuts: Vec<[f64; 2]> = pieces.iter().flat_map(|(p, q, _)| [*p, *q]).filter(|&p| on_edge(k, p)).collect();
        cuts.extend([a, b]);
        let d = [b[0] - a[0], b[1] - a[1]];
        cuts.sort_by(|p, q| {
            (d[0] * (p[0] - a[0]) + d[1] * (p[1] - a[1])).total_cmp(&(d[0] * (q[0] - a[0]) + d[1] * (q[1] - a[1])))
        });
        cuts.dedup_by_key(|p| key(*p));
        pieces.extend(cuts.windows(2).map(|w| (w[0], w[1], layout.outline_groups[k])));
    }
    // join pieces into runs through every point where exactly two collinear pieces of one group meet
    let mut at: BTreeMap<[u64; 2], Vec<usize>> = BTreeMap::new();
    for (k, (a, b, _)) in pieces.iter().enumerate() {
        at.entry(key(*a)).or_default().push(k);
        at.entry(key(*b)).or_default().push(k);
    }
    let corner = |p: [f64; 2]| -> bool {
        let ks = &at[&key(p)];
        if ks.len() != 2 {
            return true;
        }
        let ((a0, b0, g0), (a1, b1, g1)) = (pieces[ks[0]], pieces[ks[1]]);
        let other = |a: [f64; 2], b: [f64; 2]| if key(a) == key(p) { b } else { a };
        g0 != g1 || cross(other(a0, b0), p, other(a1, b1)).abs() > 0.0
    };
    let mut used = vec![false; pieces.len()];
    let mut runs = Vec::new();
    for start in 0..pieces.len() {
        if used[start] {
            continue;
        }
        // walk both ways from the piece to the corners
        used[start] = true;
        let (a, b, _) = pieces[start];
        let mut ends = [a, b];
        for side in 0..2 {
            let (mut p, mut from) = (ends[side], start);
            while !corner(p) {
                let next = at[&key(p)].iter().copied().find(|&k| k != from).expect("two pieces meet here");
                used[next] = true;
                let (a, b, _) = pieces[next];
                p = if key(a) == key(p) { b } else { a };
                from = next;
            }
            ends[side] = p;
        }
        runs.push(Run { a: ends[0], b: ends[1] });
    }
    runs
}

/// Whether `p` lies on the segment a–b (to round-off of the segment's length).
fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    let len2 = (b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2);
    let t = ((p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1])) / len2;
    (-1e-12..=1.0 + 1e-12).contains(&t) && cross(a, b, p).abs() <= 1e-12 * len2
}

/// The outline edge a point lies on.
fn outline_edge_of(layout: &Layout, p: [f64; 2]) -> Option<usize> {
    let n = layout.outline.len();
    (0..n).find(|&k| on_segment(layout.outline[k], layout.outline[(k + 1) % n], p))
}

/// How far `p` lies outside the outline (≤ 0 inside): the largest distance beyond an edge.
fn outside_by(layout: &Layout, p: [f64; 2]) -> f64 {
    let n = layout.outline.len();
    (0..n)
        .map(|k| {
            let (a, b) = (layout.outline[k], layout.outline[(k + 1) % n]);
            -cross(a, b, p) / (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The distance from `p` to a run.
fn distance(r: &Run, p: [f64; 2]) -> f64 {
    let d = [r.b[0] - r.a[0], r.b[1] - r.a[1]];
    let t = (((p[0] - r.a[0]) * d[0] + (p[1] - r.a[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1])).clamp(0.0, 1.0);
    (p[0] - r.a[0] - t * d[0]).hypot(p[1] - r.a[1] - t * d[1])
}

/// The fractions 0 = t0 < … < tN = 1 along a run at equal steps of ∫ ds / h (module doc,
/// step 2): the integral is summed in steps of a quarter of the local size, so a size that
/// doubles within a step is resolved.
fn graded_steps(r: &Run, size: &dyn Fn([f64; 2]) -> f64, max_points: usize) -> Result<Vec<f64>, String> {
    let len = (r.b[0] - r.a[0]).hypot(r.b[1] - r.a[1]);
    let at = |t: f64| [r.a[0] + t * (r.b[0] - r.a[0]), r.a[1] + t * (r.b[1] - r.a[1])];
    // (t, ∫ ds/h from 0 to t)
    let mut table = vec![(0.0, 0.0)];
    let (mut t, mut total) = (0.0, 0.0);
    while t < 1.0 {
        let h = size(at(t));
        if !(h > 0.0 && h.is_finite()) {
            let p = at(t);
            return Err(format!("the element size at ({:e}, {:e}) m is {h}: expected a positive number of metres", p[0], p[1]));
        }
        if table.len() > 4 * max_points {
            return Err(format!(
                "the element sizes ask for more than {max_points} points along one boundary run (the size is {h:e} m there): larger sizes or fewer divisions"
            ));
        }
        let dt = (0.25 * h / len).min(1.0 - t);
        let hm = size(at(t + 0.5 * dt));
        total += dt * len / hm;
        t += dt;
        table.push((t, total));
    }
    let n = total.round().max(1.0) as usize;
    let mut ts = Vec::with_capacity(n + 1);
    let mut k = 0;
    for i in 0..=n {
        let target = total * i as f64 / n as f64;
        while k + 1 < table.len() - 1 && table[k + 1].1 < target {
            k += 1;
        }
        let ((t0, s0), (t1, s1)) = (table[k], table[k + 1]);
        ts.push(if s1 > s0 { t0 + (t1 - t0) * (target - s0) / (s1 - s0) } else { t0 });
    }
    ts[0] = 0.0;
    ts[n] = 1.0;
    Ok(ts)
}

/// The smallest interior angle of a triangle, radians.
fn smallest_angle(p: [Point2<f64>; 3]) -> f64 {
    (0..3)
        .map(|k| {
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let (u, v) = ([b.x - a.x, b.y - a.y], [c.x - a.x, c.y - a.y]);
            (u[0] * v[1] - u[1] * v[0]).abs().atan2(u[0] * v[0] + u[1] * v[1])
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square of air with a 0.2 × 0.4 block in it, outline group 9.
    fn block() -> Layout {
        Layout {
            outline: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            outline_groups: vec![9; 4],
            rects: vec![Rect { tag: 2, lo: [0.4, 0.3], hi: [0.6, 0.7] }],
            background: 1,
            groups: vec![
                PhysicalGroup { dim: 1, tag: 9, name: Some("outer".into()) },
                PhysicalGroup { dim: 2, tag: 1, name: Some("air".into()) },
                PhysicalGroup { dim: 2, tag: 2, name: Some("block".into()) },
            ],
            circles: vec![],
        }
    }

    #[test]
    fn the_regions_tile_the_outline_and_the_block_has_its_exact_area() {
        let (m, info) = mesh(&block(), &|_| 0.05, &BuiltinParams::default()).unwrap();
        let s = m.group_summaries();
        let area = |n: &str| s.iter().find(|g| g.name.as_deref() == Some(n)).unwrap().measure;
        let tol = 2.0 * info.triangles as f64 * f64::EPSILON;
        assert!((area("block") - 0.08).abs() <= tol * 0.08, "{}", area("block"));
        assert!((area("air") + area("block") - 1.0).abs() <= tol, "{}", area("air") + area("block"));
        assert!((area("outer") - 4.0).abs() <= tol * 4.0, "{}", area("outer"));
        assert!(info.refinement_complete && info.min_angle_deg >= 25.0 - 1e-9, "{info:?}");
    }

    #[test]
    fn every_inner_edge_has_two_triangles_and_every_outline_edge_one() {
        let (m, _) = mesh(&block(), &|p| 0.02 + 0.2 * (p[0] - 0.5).abs(), &BuiltinParams::default()).unwrap();
        let tri = m.block(ElementKind::Tri3).unwrap();
        let mut count: BTreeMap<[u32; 2], usize> = BTreeMap::new();
        for e in 0..tri.len() {
            let c = tri.element(e);
            for k in 0..3 {
                let (a, b) = (c[k], c[(k + 1) % 3]);
                *count.entry([a.min(b), a.max(b)]).or_default() += 1;
            }
        }
        let lines = m.block(ElementKind::Line2).unwrap();
        let outer: std::collections::BTreeSet<[u32; 2]> =
            (0..lines.len()).map(|e| lines.element(e)).map(|c| [c[0].min(c[1]), c[0].max(c[1])]).collect();
        for (e, n) in &count {
            assert_eq!(*n, if outer.contains(e) { 1 } else { 2 }, "edge {e:?}");
        }
        assert!(tri.physical.iter().all(|&p| p == 1 || p == 2));
    }

    #[test]
    fn a_graded_run_has_pieces_of_the_local_size() {
        let r = Run { a: [0.0, 0.0], b: [1.0, 0.0] };
        let ts = graded_steps(&r, &|p| 0.01 + 0.1 * p[0], 1000).unwrap();
        // ∫ dx / (0.01 + 0.1 x) = 10 ln 11 ≈ 23.98 pieces
        assert_eq!(ts.len() - 1, 24);
        for w in ts.windows(2) {
            let (mid, len) = (0.5 * (w[0] + w[1]), w[1] - w[0]);
            assert!((len / (0.01 + 0.1 * mid) - 1.0).abs() < 0.02, "piece at {mid}: {len}");
        }
    }

    #[test]
    fn a_rectangle_outside_the_outline_is_refused() {
        let mut l = block();
        l.rects[0].hi = [1.2, 0.7];
        let e = mesh(&l, &|_| 0.1, &BuiltinParams::default()).unwrap_err();
        assert!(e.contains("outside the outline"), "{e}");
    }
}
