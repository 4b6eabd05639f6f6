//! The ASCII sections, one line per record; every line's field count is checked before its
//! fields are used (see the module doc of `msh_read`).

use super::{ELEMENT_HEADER, ELEMENT_V2_LAYOUT, NODE_HEADER, Reader, TagHeader};
use crate::error::{Location, MeshError, MeshErrorKind as K};

impl Reader<'_> {
    /// MSH 2.2 `$Nodes`: a count line, then one line "tag x y z" per node.
    pub(super) fn nodes_v2_ascii(&mut self) -> Result<(), MeshError> {
        let (header, n) = self.count_line("number of nodes")?;
        self.some_nodes(n, header)?;
        self.reserve_nodes(n);
        for i in 1..=n {
            let at = self.c.record("node", i, n, header)?;
            let l = self.c.line_at(at);
            l.fields_exactly(4, "node line", || "node tag, x, y, z".into())?;
            let tag = l.tag(0, "node tag")?;
            let xyz = [l.float(1, "node x")?, l.float(2, "node y")?, l.float(3, "node z")?];
            self.push_node(tag, xyz, at, n)?;
        }
        self.c.end_after("$EndNodes", "nodes", n, header)
    }

    /// MSH 2.2 `$Elements`: a count line, then one line per element, "tag type ntags
    /// tag… node…". Its type and tag count fix its length.
    pub(super) fn elements_v2_ascii(&mut self) -> Result<(), MeshError> {
        let (header, n) = self.count_line("number of elements")?;
        let mut nodes = Vec::with_capacity(6);
        for i in 1..=n {
            let at = self.c.record("element", i, n, header)?;
            let l = self.c.line_at(at);
            l.fields_at_least(3, "element line", ELEMENT_V2_LAYOUT)?;
            let tag = l.tag(0, "element tag")?;
            let code = l.int(1, "element type")?;
            let kind = self.kind_of(code, at)?;
            let ntags = l.count(2, "number of element tags", usize::MAX)?;
            let nn = kind.nodes();
            let expected = ntags.saturating_add(3 + nn);
            l.fields_exactly(expected, "element line", || {
                format!("tag, type, number of tags, {ntags} tags, the {nn} nodes of a {kind}")
            })?;
            let mut first = [0i32; 3];
            for k in 0..ntags {
                let v = l.int32(3 + k, "element tag list")?;
                if k < 3 {
                    first[k] = v;
                }
            }
            let (physical, entity) = self.tags_v2(ntags, first, at)?;
            nodes.clear();
            for k in 0..nn {
                let nt = l.tag(3 + ntags + k, "element node")?;
                nodes.push(self.node_index(i64::try_from(nt).unwrap_or(i64::MAX), tag, at)?);
            }
            self.add_element_tag(tag, at, n)?;
            self.distinct_nodes(tag, &nodes, at)?;
            self.push_element(kind, tag, physical, entity, &nodes);
        }
        self.c.end_after("$EndElements", "elements", n, header)
    }

    /// MSH 4.1 `$Entities`: a line of four counts, then one line per point ("tag x y z
    /// nphys phys…") and per curve, surface and volume ("tag box×6 nphys phys… nbound
    /// bound…").
    pub(super) fn entities_ascii(&mut self) -> Result<(), MeshError> {
        let header = self.c.header("$Entities header", 4, "number of points, curves, surfaces, volumes")?;
        let l = self.c.line_at(header);
        let limit = self.c.buf.len();
        let counts = [
            l.count(0, "number of points", limit)?,
            l.count(1, "number of curves", limit)?,
            l.count(2, "number of surfaces", limit)?,
            l.count(3, "number of volumes", limit)?,
        ];
        for (dim, &n) in counts.iter().enumerate() {
            let what = ["point", "curve", "surface", "volume"][dim];
            for i in 1..=n {
                let at = self.c.record(what, i, n, header)?;
                let l = self.c.line_at(at);
                let nbox = if dim == 0 { 3 } else { 6 };
                let layout = if dim == 0 {
                    "tag, x, y, z, number of physical tags, the tags"
                } else {
                    "tag, 6 bounding-box values, number of physical tags, the tags, number of bounding entities, their tags"
                };
                l.fields_at_least(2 + nbox, "entity line", layout)?;
                let tag = l.int32(0, "entity tag")?;
                for k in 0..nbox {
                    l.float(1 + k, "entity bounding box")?;
                }
                let np = l.count(1 + nbox, "number of physical tags", limit)?;
                let nb = if dim == 0 {
                    0
                } else {
                    l.fields_at_least(3 + nbox + np, "entity line", layout)?;
                    l.count(2 + nbox + np, "number of bounding entities", limit)?
                };
                let expected = if dim == 0 { 2 + nbox + np } else { 3 + nbox + np + nb };
                l.fields_exactly(expected, "entity line", || match dim {
                    0 => format!("tag, x, y, z, number of physical tags, {np} tags"),
                    _ => format!(
                        "tag, 6 bounding-box values, number of physical tags, {np} tags, number of bounding entities, {nb} tags"
                    ),
                })?;
                let phys = (0..np).map(|k| l.int32(2 + nbox + k, "physical tag")).collect::<Result<Vec<_>, _>>()?;
                let bounds = (0..nb).map(|k| l.int32(3 + nbox + np + k, "bounding entity tag")).collect::<Result<Vec<_>, _>>()?;
                self.add_entity(dim, tag, phys, &bounds, at)?;
            }
        }
        self.c.end_after("$EndEntities", "entities", counts.iter().sum(), header)
    }

    /// MSH 4.1 `$Nodes`: a header line, then per block a line "dim entity parametric n", n
    /// lines of one tag and n lines of coordinates (x y z, then u and v for a parametric block).
    pub(super) fn nodes_v4_ascii(&mut self) -> Result<(), MeshError> {
        let h = self.tag_header(&NODE_HEADER)?;
        let TagHeader { at: header, blocks: nblocks, n, .. } = h;
        self.some_nodes(n, header)?;
        let limit = self.c.buf.len();
        self.reserve_nodes(n);
        for b in 1..=nblocks {
            let at = self.c.record("node block", b, nblocks, header)?;
            let l = self.c.line_at(at);
            l.fields_exactly(4, "node block header", || {
                "entity dimension, entity tag, parametric (0 or 1), number of nodes".into()
            })?;
            let dim = l.int32(0, "entity dimension")?;
            l.int32(1, "entity tag")?;
            let parametric = l.int32(2, "parametric flag")?;
            let m = l.count(3, "number of nodes in block", limit)?;
            self.block_fits("node", m, self.nodes.len(), n, header, at)?;
            let extra = if parametric != 0 { dim.clamp(0, 3) as usize } else { 0 };
            for i in 1..=m {
                let at = self.c.record("node tag", i, m, at)?;
                let l = self.c.line_at(at);
                l.fields_exactly(1, "node tag line", || "one node tag".into())?;
                let tag = l.tag(0, "node tag")?;
                self.in_range(&h, "node", tag, at)?;
                self.add_node_tag(tag, at, n)?;
            }
            for i in 1..=m {
                let at = self.c.record("node coordinate line", i, m, at)?;
                let l = self.c.line_at(at);
                l.fields_exactly(3 + extra, "node coordinate line", || match extra {
                    0 => "x, y, z".into(),
                    _ => format!("x, y, z and {extra} parametric coordinates"),
                })?;
                for k in 0..extra {
                    l.float(3 + k, "parametric coordinate")?;
                }
                let xyz = [l.float(0, "node x")?, l.float(1, "node y")?, l.float(2, "node z")?];
                self.add_coordinates(xyz, at)?;
            }
        }
        self.c.end_after("$EndNodes", "node blocks", nblocks, header)?;
        self.node_total(n, header)
    }

    /// MSH 4.1 `$Elements`: a header line, then per block a line "dim entity type n" and n
    /// lines "tag node…".
    pub(super) fn elements_v4_ascii(&mut self) -> Result<(), MeshError> {
        let h = self.tag_header(&ELEMENT_HEADER)?;
        let TagHeader { at: header, blocks: nblocks, n, .. } = h;
        let limit = self.c.buf.len();
        let mut nodes = Vec::with_capacity(6);
        let mut total = 0usize;
        for b in 1..=nblocks {
            let block = self.c.record("element block", b, nblocks, header)?;
            let l = self.c.line_at(block);
            l.fields_exactly(4, "element block header", || {
                "entity dimension, entity tag, element type, number of elements".into()
            })?;
            let dim = l.int32(0, "entity dimension")?;
            let entity = l.int32(1, "entity tag")?;
            let code = l.int(2, "element type")?;
            let m = l.count(3, "number of elements in block", limit)?;
            self.block_fits("element", m, total, n, header, block)?;
            let kind = self.kind_of(code, block)?;
            if dim != i32::from(kind.dim()) {
                return Err(l.err(K::Invalid(format!("element block of dimension {dim} holds {kind} elements"))));
            }
            let phys = self.block_physicals(kind.dim(), entity, block)?;
            self.reserve_elements(kind, m.saturating_mul(phys.len()));
            let nn = kind.nodes();
            for i in 1..=m {
                let at = self.c.record("element", i, m, block)?;
                let l = self.c.line_at(at);
                l.fields_exactly(1 + nn, "element line", || format!("tag and the {nn} nodes of a {kind}"))?;
                let tag = l.tag(0, "element tag")?;
                nodes.clear();
                for k in 0..nn {
                    let nt = l.tag(1 + k, "element node")?;
                    nodes.push(self.node_index(i64::try_from(nt).unwrap_or(i64::MAX), tag, at)?);
                }
                self.in_range(&h, "element", tag, at)?;
                self.add_element_tag(tag, at, n)?;
                self.distinct_nodes(tag, &nodes, at)?;
                for &p in &phys {
                    self.push_element(kind, tag, p, entity, &nodes);
                }
            }
            total += m;
        }
        self.c.end_after("$EndElements", "element blocks", nblocks, header)?;
        self.element_total(n, total, header)
    }
}

impl Reader<'_> {
    /// A 4.1 block of `m` entries (its header at `at`) fits in the `n` that the section
    /// header at `header` announces, after the `before` of the blocks ahead of it.
    pub(super) fn block_fits(
        &self,
        what: &str,
        m: usize,
        before: usize,
        n: usize,
        header: Location,
        at: Location,
    ) -> Result<(), MeshError> {
        if m > n - before {
            let place = header.place();
            return Err(self.c.err_at(
                at,
                K::Invalid(format!(
                    "a block of {m} {what}s, after {before} in the blocks before it, exceeds the {n} that {place} announces"
                )),
            ));
        }
        Ok(())
    }

    /// The nodes read match the count of the `$Nodes` header at `header`.
    pub(super) fn node_total(&self, n: usize, header: Location) -> Result<(), MeshError> {
        if self.nodes.len() != n {
            let held = self.nodes.len();
            return Err(self.c.err_at(header, K::Invalid(format!("$Nodes header says {n} nodes, its blocks hold {held}"))));
        }
        Ok(())
    }

    /// The elements read match the count of the `$Elements` header at `header`.
    pub(super) fn element_total(&self, n: usize, total: usize, header: Location) -> Result<(), MeshError> {
        if total != n {
            return Err(self
                .c
                .err_at(header, K::Invalid(format!("$Elements header says {n} elements, its blocks hold {total}"))));
        }
        Ok(())
    }
}
