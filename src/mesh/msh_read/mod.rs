//! gmsh MSH reader: versions 2.2 and 4.1, ASCII and binary, written for exact error
//! locations rather than leniency. The format is gmsh's own ("MSH file format", gmsh
//! reference manual §9.1); everything this reader accepts, gmsh 4.8 writes.
//!
//! # Lines
//! The ASCII parts (every section of an ASCII file; the `$MeshFormat` line and
//! `$PhysicalNames` of a binary one) are read line by line, as gmsh writes them. A line is
//! one record, and the format fixes its number of fields from the section's headers and the
//! fields before it: 4 for a 2.2 node, 3 + its tag count + its type's node count for a 2.2
//! element, 1 + the block's node count for a 4.1 element. A line with another count is an
//! error on that line. (A token reader that ignores line ends takes one token too many as the
//! start of the next record and shifts every record after it: the file reads as another
//! mesh.) The error names the first line that does not fit the lines before it.
//!
//! Fields are separated by spaces or tabs; a line may end in blanks (gmsh ends 4.1 element and
//! entity lines with a space) and `\r` (CRLF files). A blank line is an error, except at the
//! end of the file. Binary sections have no lines: they are read as a byte stream, and their
//! errors name a byte offset.
//!
//! # What a well-formed file may not say
//! In every encoding, each an error on the line (or at the offset) that says it: a second
//! name for one physical (dim, tag), which would silently replace the first; no node; a node
//! or element tag given twice (a 4.1 element in two physical groups is one tag, two element
//! records); a 4.1 header whose tag range [min, max] is inverted or too small for its count,
//! or a tag outside it; a 4.1 element block on an entity that `$Entities` does not define;
//! a second `$Nodes` or `$Elements` section.
//! Elements in no physical group (physical tag 0) are kept, as gmsh writes them for a
//! geometry without physical groups and with `-save_all`; [`Mesh::untagged_warning`] says
//! how many there are for a caller to print, and a field scene, which needs every triangle
//! in a region, refuses them.

mod ascii;
mod binary;
mod cursor;
#[cfg(test)]
mod tests;

use super::{ElementBlock, ElementKind, Mesh, MeshFormat, PhysicalGroup};
use crate::error::{Location, MeshError, MeshErrorKind as K};
use cursor::Cursor;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// Options for [`read_msh`].
#[derive(Clone, Copy, Debug)]
pub struct ReadOptions {
    /// Metres per mesh unit: every coordinate is multiplied by it (1e-3 for a mesh in mm).
    pub length_unit: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions { length_unit: 1.0 }
    }
}

/// Reads a gmsh mesh file. Errors name the file and the line (ASCII) or byte offset
/// (binary) where the reader stopped, and what it expected there.
pub fn read_msh(path: &Path, opts: ReadOptions) -> Result<Mesh, MeshError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| MeshError::new(&name, Location::File, K::Io(e.to_string())))?;
    read_msh_bytes(&bytes, &name, opts)
}

/// Reads a gmsh mesh from memory; `name` is used in error messages.
pub fn read_msh_bytes(bytes: &[u8], name: &str, opts: ReadOptions) -> Result<Mesh, MeshError> {
    if !(opts.length_unit.is_finite() && opts.length_unit > 0.0) {
        let kind = K::Invalid(format!("length_unit must be a positive finite number, got {}", opts.length_unit));
        return Err(MeshError::new(name, Location::File, kind));
    }
    let mut r = Reader { c: Cursor { buf: bytes, path: name, ..Default::default() }, ..Default::default() };
    r.parse()?;
    r.finish(opts)
}

/// Tag → index map for node and element tags: dense when tags are compact, hashed
/// otherwise.
enum TagIndex {
    Dense(Vec<u32>),
    Sparse(HashMap<u64, u32>),
}

impl TagIndex {
    /// For `n` tags, sized at once for tags 0..=n (gmsh numbers from 1, usually without gaps).
    fn with_capacity(n: usize) -> Self {
        TagIndex::Dense(vec![u32::MAX; n + 1])
    }

    /// Inserts; returns false if the tag was already present.
    #[inline]
    fn insert(&mut self, tag: u64, index: u32, expected: usize) -> bool {
        if let TagIndex::Dense(v) = self
            && let Some(slot) = v.get_mut(tag as usize)
        {
            let new = *slot == u32::MAX;
            if new {
                *slot = index;
            }
            return new;
        }
        self.insert_beyond(tag, index, expected)
    }

    /// [`TagIndex::insert`] of a tag past the dense table: the table grows, up to 16 slots
    /// a tag; beyond, the tags are too sparse for a table and go to a hash map.
    #[cold]
    fn insert_beyond(&mut self, tag: u64, index: u32, expected: usize) -> bool {
        if let TagIndex::Dense(v) = self {
            let limit = 16 * expected as u64 + 1024;
            if tag < limit {
                let t = tag as usize;
                v.resize((t + 1).max(2 * v.len()).min(limit as usize), u32::MAX);
                v[t] = index;
                return true;
            }
            let map: HashMap<u64, u32> =
                v.iter().enumerate().filter(|(_, i)| **i != u32::MAX).map(|(t, i)| (t as u64, *i)).collect();
            *self = TagIndex::Sparse(map);
        }
        match self {
            TagIndex::Sparse(m) => m.insert(tag, index).is_none(),
            TagIndex::Dense(_) => unreachable!("converted above"),
        }
    }

    fn get(&self, tag: u64) -> Option<u32> {
        match self {
            TagIndex::Dense(v) => v.get(tag as usize).copied().filter(|&i| i != u32::MAX),
            TagIndex::Sparse(m) => m.get(&tag).copied(),
        }
    }
}

/// The element tags read so far, to find a repeat. While they increase, as gmsh writes
/// them, the last one is enough: one comparison an element. At the first that does not, a
/// table of them all, built from the blocks, where a 4.1 element in two physical groups is
/// two consecutive records of one tag.
enum ElementTags {
    Increasing(Option<u64>),
    Table(TagIndex),
}

impl Default for ElementTags {
    fn default() -> Self {
        ElementTags::Increasing(None)
    }
}

#[derive(Default)]
struct Reader<'a> {
    c: Cursor<'a>,
    version: Option<String>,
    nodes: Vec<[f64; 3]>,
    node_tags: Vec<u64>,
    /// node tag → node index
    index: Option<TagIndex>,
    /// element tags of the file, for repeats
    element_tags: ElementTags,
    /// (dim, tag) → (name, line of the $PhysicalNames entry)
    names: BTreeMap<(u8, i32), (String, Location)>,
    /// MSH 4.1: (dim, entity tag) → physical tags
    entities: HashMap<(u8, i32), Vec<i32>>,
    /// One block per kind, at `kind as usize` (the order of [`ElementKind::ALL`]).
    blocks: [Option<ElementBlock>; 6],
    seen_nodes: bool,
    seen_elements: bool,
}

/// The header of a 4.1 `$Nodes` or `$Elements` section: where it is, its block count, its
/// entry count and the range [min, max] of its tags.
#[derive(Clone, Copy)]
struct TagHeader {
    at: Location,
    blocks: usize,
    n: usize,
    min: u64,
    max: u64,
}

/// The names of a 4.1 section header's line, fields and entries, for messages.
struct HeaderNames {
    line: &'static str,
    fields: [&'static str; 4],
    entries: &'static str,
}

const NODE_HEADER: HeaderNames = HeaderNames {
    line: "$Nodes header",
    fields: ["number of node blocks", "number of nodes", "minimum node tag", "maximum node tag"],
    entries: "nodes",
};

const ELEMENT_HEADER: HeaderNames = HeaderNames {
    line: "$Elements header",
    fields: ["number of element blocks", "number of elements", "minimum element tag", "maximum element tag"],
    entries: "elements",
};

/// The fields of a 2.2 element line, for messages.
const ELEMENT_V2_LAYOUT: &str = "tag, type, number of tags, the tags, the nodes";

impl<'a> Reader<'a> {
    fn v4(&self) -> bool {
        self.version.as_deref() == Some("4.1")
    }

    fn parse(&mut self) -> Result<(), MeshError> {
        loop {
            if self.c.binary {
                self.c.skip_ws();
            }
            if self.c.rest_is_blank() {
                break;
            }
            let at = self.c.read_line::<false>().expect("a line is left");
            let tok = match self.c.fields[..] {
                [t] => t,
                _ if self.version.is_none() => {
                    return Err(self
                        .c
                        .err_at(at, K::Expected { what: "file header", expected: "$MeshFormat", found: self.c.found() }));
                }
                _ => {
                    let found = self.c.found();
                    let expected = "a section header such as $Nodes, alone on its line";
                    return Err(self.c.err_at(at, K::Expected { what: "section", expected, found }));
                }
            };
            if self.version.is_none() && tok != b"$MeshFormat" {
                return Err(self
                    .c
                    .err_at(at, K::Expected { what: "file header", expected: "$MeshFormat", found: cursor::show(tok) }));
            }
            match tok {
                b"$MeshFormat" => self.mesh_format()?,
                b"$PhysicalNames" => self.physical_names()?,
                b"$Entities" if self.c.binary => self.entities_binary()?,
                b"$Entities" => self.entities_ascii()?,
                b"$Nodes" => self.nodes(at)?,
                b"$Elements" => self.elements(at)?,
                t if t.starts_with(b"$") && !t.starts_with(b"$End") => self.skip_section(t, at)?,
                t => {
                    return Err(self.c.err_at(
                        at,
                        K::Expected { what: "section", expected: "a section header such as $Nodes", found: cursor::show(t) },
                    ));
                }
            }
        }
        if self.version.is_none() {
            return Err(self.c.err(K::Expected { what: "file header", expected: "$MeshFormat", found: "an empty file".into() }));
        }
        if !self.seen_nodes {
            return Err(self.c.err(K::MissingSection("$Nodes")));
        }
        if !self.seen_elements {
            return Err(self.c.err(K::MissingSection("$Elements")));
        }
        Ok(())
    }

    fn mesh_format(&mut self) -> Result<(), MeshError> {
        let at = self.c.here();
        if self.c.read_line::<false>().is_none() {
            return Err(self.c.err_at(at, K::Truncated("format version")));
        }
        let l = self.c.line_at(at);
        let layout = || "version, file type (0 ASCII, 1 binary), data size".to_string();
        l.fields_at_least(1, "$MeshFormat line", &layout())?;
        let version = match l.fields[0] {
            b"2.2" | b"2.1" | b"2" => "2.2",
            b"4.1" => "4.1",
            other => return Err(l.err(K::UnsupportedVersion(cursor::show(other)))),
        };
        l.fields_exactly(3, "$MeshFormat line", layout)?;
        let file_type = l.int(1, "file type")?;
        let data_size = l.int(2, "data size")?;
        if !(file_type == 0 || file_type == 1) {
            return Err(l.err(K::Expected {
                what: "file type",
                expected: "0 (ASCII) or 1 (binary)",
                found: file_type.to_string(),
            }));
        }
        if version == "4.1" && !(data_size == 4 || data_size == 8) {
            return Err(l.err(K::Expected { what: "data size", expected: "4 or 8", found: data_size.to_string() }));
        }
        self.c.size_t = data_size as usize;
        self.version = Some(version.into());
        if file_type == 1 {
            // after the line, the int 1 written in the file's byte order
            self.c.binary = true;
            if self.c.array::<4>("byte-order check")? != 1i32.to_le_bytes() {
                return Err(self.c.err(K::Invalid("binary mesh is not little-endian (byte-order check is not 1)".into())));
            }
        }
        self.c.expect_end("$EndMeshFormat")
    }

    /// Skips a section this reader has no use for, to the line `$End…` of its name.
    fn skip_section(&mut self, name: &[u8], at: Location) -> Result<(), MeshError> {
        let mut end = b"$End".to_vec();
        end.extend_from_slice(&name[1..]);
        while self.c.read_line::<false>().is_some() {
            if self.c.fields[..] == [end.as_slice()] {
                return Ok(());
            }
        }
        Err(self.c.err_at(at, K::MissingEnd { marker: "$End… for this section", found: "end of file".into() }))
    }

    /// The header of a 4.1 `$Nodes` or `$Elements` section: a line of four fields (ASCII)
    /// or four size_t (binary).
    fn tag_header(&mut self, names: &HeaderNames) -> Result<TagHeader, MeshError> {
        let [blocks, n, min, max] = names.fields;
        let h = if self.c.binary {
            let at = self.c.here();
            let (blocks, n) = (self.c.bin_count(blocks)?, self.c.bin_count(n)?);
            TagHeader { at, blocks, n, min: self.c.bin_size(min)?, max: self.c.bin_size(max)? }
        } else {
            let at = self.c.header(names.line, 4, "number of blocks, number of entries, minimum tag, maximum tag")?;
            let l = self.c.line_at(at);
            let limit = self.c.buf.len();
            TagHeader {
                at,
                blocks: l.count(0, blocks, limit)?,
                n: l.count(1, n, limit)?,
                min: l.tag(2, min)?,
                max: l.tag(3, max)?,
            }
        };
        // gmsh writes the range of no tags as [SIZE_MAX, 0]
        if h.n > 0 && (h.min > h.max || (h.n - 1) as u64 > h.max - h.min) {
            let (line, TagHeader { n, min, max, .. }) = (names.line, h);
            let wrong = if min > max {
                format!("{line}: minimum tag {min} is above the maximum {max}")
            } else {
                format!("{line}: {n} {} cannot have distinct tags in [{min}, {max}]", names.entries)
            };
            return Err(self.c.err_at(h.at, K::Invalid(wrong)));
        }
        Ok(h)
    }

    /// Tag `tag` of a 4.1 node or element (`what`) at `at` lies in its header's range.
    #[inline]
    fn in_range(&self, h: &TagHeader, what: &'static str, tag: u64, at: Location) -> Result<(), MeshError> {
        if !(h.min..=h.max).contains(&tag) {
            let (min, max, header) = (h.min, h.max, h.at);
            return Err(self.c.err_at(at, K::TagOutOfRange { what, tag, min, max, header }));
        }
        Ok(())
    }

    /// A mesh has nodes: `n`, the count at `at`, is not 0.
    fn some_nodes(&self, n: usize, at: Location) -> Result<(), MeshError> {
        if n == 0 {
            return Err(self.c.err_at(at, K::Invalid("$Nodes holds no node; a mesh has at least one".into())));
        }
        Ok(())
    }

    /// A line holding one count (2.2 `$Nodes` and `$Elements`, `$PhysicalNames`): where it
    /// is and the count.
    fn count_line(&mut self, what: &'static str) -> Result<(Location, usize), MeshError> {
        let at = self.c.header(what, 1, what)?;
        let n = self.c.line_at(at).count(0, what, self.c.buf.len())?;
        Ok((at, n))
    }

    fn physical_names(&mut self) -> Result<(), MeshError> {
        let (header, n) = self.count_line("number of physical names")?;
        for i in 1..=n {
            let at = self.c.record_line::<true>("physical name", i, n, header)?;
            let l = self.c.line_at(at);
            l.fields_exactly(3, "physical name line", || "dimension, tag, name in double quotes".into())?;
            let dim = l.int(0, "physical dimension")?;
            if !(0..=3).contains(&dim) {
                return Err(l.err(K::Expected { what: "physical dimension", expected: "0, 1, 2 or 3", found: dim.to_string() }));
            }
            let tag = l.int32(1, "physical tag")?;
            let name = match l.fields[2] {
                [b'"', inner @ .., b'"'] => String::from_utf8_lossy(inner).into_owned(),
                [b'"', ..] => {
                    return Err(l.err(K::Expected {
                        what: "physical name",
                        expected: "a closing quote on the same line",
                        found: "end of line".into(),
                    }));
                }
                other => {
                    return Err(l.err(K::Expected {
                        what: "physical name",
                        expected: "a double-quoted name",
                        found: cursor::show(other),
                    }));
                }
            };
            if let Some((first_name, first)) = self.names.get(&(dim as u8, tag)) {
                let (first_name, first) = (first_name.clone(), *first);
                return Err(l.err(K::DuplicatePhysicalName { dim: dim as u8, tag, first_name, first }));
            }
            self.names.insert((dim as u8, tag), (name, at));
        }
        self.c.end_after("$EndPhysicalNames", "physical names", n, header)
    }

    fn nodes(&mut self, at: Location) -> Result<(), MeshError> {
        if self.seen_nodes {
            return Err(self.c.err_at(at, K::Invalid("a second $Nodes section".into())));
        }
        self.seen_nodes = true;
        match (self.v4(), self.c.binary) {
            (false, false) => self.nodes_v2_ascii(),
            (false, true) => self.nodes_v2_binary(),
            (true, false) => self.nodes_v4_ascii(),
            (true, true) => self.nodes_v4_binary(),
        }
    }

    fn elements(&mut self, at: Location) -> Result<(), MeshError> {
        if !self.seen_nodes {
            return Err(self.c.err_at(at, K::Invalid("$Elements before $Nodes".into())));
        }
        if self.seen_elements {
            return Err(self.c.err_at(at, K::Invalid("a second $Elements section".into())));
        }
        self.seen_elements = true;
        match (self.v4(), self.c.binary) {
            (false, false) => self.elements_v2_ascii(),
            (false, true) => self.elements_v2_binary(),
            (true, false) => self.elements_v4_ascii(),
            (true, true) => self.elements_v4_binary(),
        }
    }

    fn reserve_nodes(&mut self, n: usize) {
        self.nodes.reserve(n);
        self.node_tags.reserve(n);
    }

    /// A node (2.2): its tag, then its coordinates.
    fn push_node(&mut self, tag: u64, xyz: [f64; 3], at: Location, expected: usize) -> Result<(), MeshError> {
        self.finite(tag, xyz, at)?;
        self.add_node_tag(tag, at, expected)?;
        self.nodes.push(xyz);
        Ok(())
    }

    /// The tag of the next node, whose coordinates [`Reader::add_coordinates`] adds
    /// (a 4.1 block lists its tags before its coordinates).
    #[inline]
    fn add_node_tag(&mut self, tag: u64, at: Location, expected: usize) -> Result<(), MeshError> {
        let idx = self.node_tags.len() as u32;
        let index = self.index.get_or_insert_with(|| TagIndex::with_capacity(expected));
        if !index.insert(tag, idx, expected) {
            return Err(self.c.err_at(at, K::DuplicateNode(tag)));
        }
        self.node_tags.push(tag);
        Ok(())
    }

    /// The coordinates of the first node whose tag has none yet.
    #[inline]
    fn add_coordinates(&mut self, xyz: [f64; 3], at: Location) -> Result<(), MeshError> {
        self.finite(self.node_tags[self.nodes.len()], xyz, at)?;
        self.nodes.push(xyz);
        Ok(())
    }

    #[inline]
    fn finite(&self, tag: u64, xyz: [f64; 3], at: Location) -> Result<(), MeshError> {
        match xyz.iter().position(|v| !v.is_finite()) {
            Some(k) => Err(self.c.err_at(at, K::NonFinite { node: tag, axis: ["x", "y", "z"][k], value: xyz[k] })),
            None => Ok(()),
        }
    }

    /// An element tag of the file, each given once; `expected` elements in all.
    #[inline]
    fn add_element_tag(&mut self, tag: u64, at: Location, expected: usize) -> Result<(), MeshError> {
        if let ElementTags::Increasing(last) = &mut self.element_tags
            && last.is_none_or(|l| tag > l)
        {
            *last = Some(tag);
            return Ok(());
        }
        self.add_element_tag_to_table(tag, at, expected)
    }

    /// [`Reader::add_element_tag`] once the tags no longer increase.
    fn add_element_tag_to_table(&mut self, tag: u64, at: Location, expected: usize) -> Result<(), MeshError> {
        if let ElementTags::Increasing(_) = self.element_tags {
            let mut table = TagIndex::with_capacity(expected);
            for b in self.blocks.iter().flatten() {
                for (k, &t) in b.tags.iter().enumerate() {
                    if k == 0 || b.tags[k - 1] != t {
                        table.insert(t, 0, expected);
                    }
                }
            }
            self.element_tags = ElementTags::Table(table);
        }
        let ElementTags::Table(table) = &mut self.element_tags else { unreachable!("a table above") };
        if !table.insert(tag, 0, expected) {
            return Err(self.c.err_at(at, K::DuplicateElement(tag)));
        }
        Ok(())
    }

    fn node_index(&self, node: i64, elem: u64, at: Location) -> Result<u32, MeshError> {
        self.index
            .as_ref()
            .and_then(|m| u64::try_from(node).ok().and_then(|t| m.get(t)))
            .ok_or_else(|| self.c.err_at(at, K::NodeOutOfRange { element: elem, node }))
    }

    fn kind_of(&self, code: i64, at: Location) -> Result<ElementKind, MeshError> {
        match ElementKind::from_gmsh(code) {
            Ok(Some(k)) => Ok(k),
            Ok(None) => Err(self.c.err_at(at, K::UnknownElementType(code))),
            Err(name) => Err(self.c.err_at(at, K::UnsupportedElementType { code, name })),
        }
    }

    /// The physical tags of the elements of a 4.1 block on entity (`dim`, `entity`), its
    /// header at `at`: one element record per tag, or a single 0 for an entity in no
    /// physical group. An entity that `$Entities` does not define is an error, not tag 0: a
    /// partitioned mesh's blocks are on the entities of `$PartitionedEntities`, which this
    /// reader does not read, and their elements would be in no region.
    fn block_physicals(&self, dim: u8, entity: i32, at: Location) -> Result<Vec<i32>, MeshError> {
        match self.entities.get(&(dim, entity)) {
            Some(p) if !p.is_empty() => Ok(p.iter().map(|t| t.abs()).collect()),
            Some(_) => Ok(vec![0]),
            None => {
                let what = ["point", "curve", "surface", "volume"][dim as usize];
                Err(self.c.err_at(at, K::Invalid(format!("element block on {what} {entity}, which $Entities does not define"))))
            }
        }
    }

    /// The physical and elementary tag of a 2.2 element from its `ntags` tags, of which
    /// `first` holds the first three (0 past the end). gmsh writes 2 tags, or for a
    /// partitioned mesh 3 + k, the third being the count k of partition tags after it. A
    /// line with a token dropped or doubled before its nodes can still have the length that
    /// its type and tag count give, but then its tag count reads as 1 or its partition
    /// count does not match: both are errors.
    #[inline]
    fn tags_v2(&self, ntags: usize, first: [i32; 3], at: Location) -> Result<(i32, i32), MeshError> {
        if ntags == 2 || (ntags > 2 && i64::from(first[2]) == ntags as i64 - 3) {
            return Ok((first[0], first[1]));
        }
        let wrong = match ntags {
            0 | 1 => format!("element tag count {ntags}, expected at least 2 (physical, elementary)"),
            n => format!(
                "element tag count {n}: the third tag counts the partition tags after it, so it is {}, not {}",
                n - 3,
                first[2]
            ),
        };
        Err(self.c.err_at(at, K::Invalid(wrong)))
    }

    /// An element lists each node once: gmsh writes no degenerate element, and a token
    /// doubled in a line can give one.
    #[inline]
    fn distinct_nodes(&self, tag: u64, nodes: &[u32], at: Location) -> Result<(), MeshError> {
        for (k, &n) in nodes.iter().enumerate().skip(1) {
            for &m in &nodes[..k] {
                if m == n {
                    return Err(self.c.err_at(at, K::RepeatedNode { element: tag, node: self.node_tags[n as usize] }));
                }
            }
        }
        Ok(())
    }

    /// Records entity `tag` of dimension `dim` from `$Entities` with its physical tags.
    /// Its bounding entities are of one dimension less and defined before it (the section
    /// lists points, then curves, then surfaces), and a curve has two ends at most: an
    /// entity line has two lists (physical tags, bounding entities), and a token dropped
    /// or doubled can move a value from one to the other without changing the line's
    /// length, which these rules then see.
    fn add_entity(&mut self, dim: usize, tag: i32, phys: Vec<i32>, bounds: &[i32], at: Location) -> Result<(), MeshError> {
        let names = ["point", "curve", "surface", "volume"];
        let what = names[dim];
        if dim == 1 && bounds.len() > 2 {
            let n = bounds.len();
            return Err(self.c.err_at(at, K::Invalid(format!("curve {tag} has {n} bounding points; a curve has 2 at most"))));
        }
        if let Some(b) = bounds.iter().find(|b| !self.entities.contains_key(&(dim as u8 - 1, b.saturating_abs()))) {
            let by = names[dim - 1];
            return Err(self.c.err_at(
                at,
                K::Invalid(format!("{what} {tag} is bounded by {by} {}, which $Entities does not define before it", b.abs())),
            ));
        }
        if self.entities.insert((dim as u8, tag), phys).is_some() {
            return Err(self.c.err_at(at, K::Invalid(format!("{what} {tag} is defined twice"))));
        }
        Ok(())
    }

    /// Room in the block of `kind` for `m` more element records, as many as the rest of
    /// the file has bytes at most: nothing is allocated for a count the file cannot hold.
    fn reserve_elements(&mut self, kind: ElementKind, m: usize) {
        let m = m.min(self.c.buf.len() - self.c.pos);
        let b = self.blocks[kind as usize].get_or_insert_with(|| ElementBlock::new(kind));
        b.tags.reserve(m);
        b.physical.reserve(m);
        b.entity.reserve(m);
        b.connectivity.reserve(m * kind.nodes());
    }

    fn push_element(&mut self, kind: ElementKind, tag: u64, physical: i32, entity: i32, nodes: &[u32]) {
        let b = self.blocks[kind as usize].get_or_insert_with(|| ElementBlock::new(kind));
        b.tags.push(tag);
        b.physical.push(physical);
        b.entity.push(entity);
        b.connectivity.extend_from_slice(nodes);
    }

    fn finish(self, opts: ReadOptions) -> Result<Mesh, MeshError> {
        let mut present: BTreeSet<(u8, i32)> = BTreeSet::new();
        for b in self.blocks.iter().flatten() {
            let d = b.kind.dim();
            let mut last = None;
            for &p in &b.physical {
                if p != 0 && last != Some(p) {
                    present.insert((d, p));
                    last = Some(p);
                }
            }
        }
        for ((dim, tag), (name, at)) in &self.names {
            if !present.contains(&(*dim, *tag)) {
                return Err(self.c.err_at(*at, K::UnusedPhysicalName { dim: *dim, tag: *tag, name: name.clone() }));
            }
        }
        let groups = present
            .into_iter()
            .map(|(dim, tag)| PhysicalGroup { dim, tag, name: self.names.get(&(dim, tag)).map(|(n, _)| n.clone()) })
            .collect();
        let s = opts.length_unit;
        let nodes = if s == 1.0 { self.nodes } else { self.nodes.into_iter().map(|p| [p[0] * s, p[1] * s, p[2] * s]).collect() };
        Ok(Mesh {
            format: MeshFormat { version: self.version.unwrap_or_default(), binary: self.c.binary },
            nodes,
            node_tags: self.node_tags,
            blocks: self.blocks.into_iter().flatten().collect(),
            groups,
        })
    }
}
