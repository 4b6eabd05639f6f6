//! The binary sections: little-endian values with no line structure; errors name the byte
//! offset. The 2.2 count lines before them are ASCII lines.

use super::{ELEMENT_HEADER, NODE_HEADER, Reader, TagHeader};
use crate::error::{MeshError, MeshErrorKind as K};

impl Reader<'_> {
    /// MSH 2.2 `$Nodes`: an ASCII count line, then per node an int tag and three doubles.
    pub(super) fn nodes_v2_binary(&mut self) -> Result<(), MeshError> {
        let (header, n) = self.count_line("number of nodes")?;
        self.some_nodes(n, header)?;
        self.reserve_nodes(n);
        for _ in 0..n {
            let at = self.c.here();
            let tag = self.c.bin_i32("node tag")?;
            let xyz = [self.c.bin_f64("node x")?, self.c.bin_f64("node y")?, self.c.bin_f64("node z")?];
            let tag = u64::try_from(tag).map_err(|_| {
                self.c.err_at(at, K::Expected { what: "node tag", expected: "a tag ≥ 0", found: tag.to_string() })
            })?;
            self.push_node(tag, xyz, at, n)?;
        }
        self.c.expect_end("$EndNodes")
    }

    /// MSH 2.2 `$Elements`: an ASCII count line, then blocks of one type, each a header
    /// (type, count, number of tags) and per element its tag, tags and nodes as ints.
    pub(super) fn elements_v2_binary(&mut self) -> Result<(), MeshError> {
        let (_, n) = self.count_line("number of elements")?;
        let mut nodes = Vec::with_capacity(6);
        let mut read = 0;
        while read < n {
            let at = self.c.here();
            let code = self.c.bin_i32("element type")? as i64;
            let follow = self.c.bin_i32("number of elements following")?;
            let ntags = self.c.bin_i32("number of element tags")?;
            let kind = self.kind_of(code, at)?;
            if follow < 0 || ntags < 0 || read + follow as usize > n {
                return Err(self.c.err_at(at, K::Invalid(format!("bad element block header ({follow} elements, {ntags} tags)"))));
            }
            for _ in 0..follow {
                let at = self.c.here();
                let tag = self.c.bin_i32("element tag")?;
                let tag = u64::try_from(tag).map_err(|_| {
                    self.c.err_at(at, K::Expected { what: "element tag", expected: "a tag ≥ 0", found: tag.to_string() })
                })?;
                self.add_element_tag(tag, at, n)?;
                let mut first = [0i32; 3];
                for k in 0..ntags as usize {
                    let v = self.c.bin_i32("element tag list")?;
                    if k < 3 {
                        first[k] = v;
                    }
                }
                let (physical, entity) = self.tags_v2(ntags as usize, first, at)?;
                nodes.clear();
                for _ in 0..kind.nodes() {
                    let nt = self.c.bin_i32("element node")?;
                    nodes.push(self.node_index(i64::from(nt), tag, at)?);
                }
                self.distinct_nodes(tag, &nodes, at)?;
                self.push_element(kind, tag, physical, entity, &nodes);
            }
            read += follow as usize;
        }
        self.c.expect_end("$EndElements")
    }

    /// MSH 4.1 `$Entities`: four size_t counts, then per entity its int tag, bounding box
    /// (3 doubles for a point, 6 otherwise), physical tags and bounding entities.
    pub(super) fn entities_binary(&mut self) -> Result<(), MeshError> {
        let counts = [
            self.c.bin_count("number of points")?,
            self.c.bin_count("number of curves")?,
            self.c.bin_count("number of surfaces")?,
            self.c.bin_count("number of volumes")?,
        ];
        for (dim, &n) in counts.iter().enumerate() {
            for _ in 0..n {
                let at = self.c.here();
                let tag = self.c.bin_i32("entity tag")?;
                let nbox = if dim == 0 { 3 } else { 6 };
                for _ in 0..nbox {
                    self.c.bin_f64("entity bounding box")?;
                }
                let np = self.c.bin_count("number of physical tags")?;
                let mut phys = Vec::with_capacity(np);
                for _ in 0..np {
                    phys.push(self.c.bin_i32("physical tag")?);
                }
                let mut bounds = Vec::new();
                if dim > 0 {
                    let nb = self.c.bin_count("number of bounding entities")?;
                    for _ in 0..nb {
                        bounds.push(self.c.bin_i32("bounding entity tag")?);
                    }
                }
                self.add_entity(dim, tag, phys, &bounds, at)?;
            }
        }
        self.c.expect_end("$EndEntities")
    }

    /// MSH 4.1 `$Nodes`: a header of four size_t, then per block its header (three ints and
    /// a size_t), its size_t tags and its coordinates.
    pub(super) fn nodes_v4_binary(&mut self) -> Result<(), MeshError> {
        let h = self.tag_header(&NODE_HEADER)?;
        let TagHeader { at: header, blocks: nblocks, n, .. } = h;
        self.some_nodes(n, header)?;
        self.reserve_nodes(n);
        for _ in 0..nblocks {
            let at = self.c.here();
            let dim = self.c.bin_i32("entity dimension")?;
            self.c.bin_i32("entity tag")?;
            let parametric = self.c.bin_i32("parametric flag")?;
            let m = self.c.bin_count("number of nodes in block")?;
            self.block_fits("node", m, self.nodes.len(), n, header, at)?;
            let extra = if parametric != 0 { dim.clamp(0, 3) as usize } else { 0 };
            for _ in 0..m {
                let at = self.c.here();
                let tag = self.c.bin_size("node tag")?;
                self.in_range(&h, "node", tag, at)?;
                self.add_node_tag(tag, at, n)?;
            }
            for _ in 0..m {
                let at = self.c.here();
                let xyz = [self.c.bin_f64("node x")?, self.c.bin_f64("node y")?, self.c.bin_f64("node z")?];
                for _ in 0..extra {
                    self.c.bin_f64("parametric coordinate")?;
                }
                self.add_coordinates(xyz, at)?;
            }
        }
        self.c.expect_end("$EndNodes")?;
        self.node_total(n, header)
    }

    /// MSH 4.1 `$Elements`: a header of four size_t, then per block its header (three ints
    /// and a size_t) and per element a size_t tag and its size_t nodes.
    pub(super) fn elements_v4_binary(&mut self) -> Result<(), MeshError> {
        let h = self.tag_header(&ELEMENT_HEADER)?;
        let TagHeader { at: header, blocks: nblocks, n, .. } = h;
        let mut nodes = Vec::with_capacity(6);
        let mut total = 0usize;
        for _ in 0..nblocks {
            let at = self.c.here();
            let dim = self.c.bin_i32("entity dimension")?;
            let entity = self.c.bin_i32("entity tag")?;
            let code = self.c.bin_i32("element type")?;
            let m = self.c.bin_count("number of elements in block")?;
            self.block_fits("element", m, total, n, header, at)?;
            let kind = self.kind_of(i64::from(code), at)?;
            if dim != i32::from(kind.dim()) {
                return Err(self.c.err_at(at, K::Invalid(format!("element block of dimension {dim} holds {kind} elements"))));
            }
            let phys = self.block_physicals(kind.dim(), entity, at)?;
            self.reserve_elements(kind, m.saturating_mul(phys.len()));
            for _ in 0..m {
                let at = self.c.here();
                let tag = self.c.bin_size("element tag")?;
                self.in_range(&h, "element", tag, at)?;
                self.add_element_tag(tag, at, n)?;
                nodes.clear();
                for _ in 0..kind.nodes() {
                    let nt = self.c.bin_size("element node")?;
                    nodes.push(self.node_index(i64::try_from(nt).unwrap_or(i64::MAX), tag, at)?);
                }
                self.distinct_nodes(tag, &nodes, at)?;
                for &p in &phys {
                    self.push_element(kind, tag, p, entity, &nodes);
                }
            }
            total += m;
        }
        self.c.expect_end("$EndElements")?;
        self.element_total(n, total, header)
    }
}
