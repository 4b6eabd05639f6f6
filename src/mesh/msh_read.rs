//! gmsh MSH reader: versions 2.2 and 4.1, ASCII and binary, written for exact error
//! locations rather than leniency. The format is gmsh's own ("MSH file format", gmsh
//! reference manual §9.1); everything this reader accepts, gmsh 4.8 writes.

use super::{ElementBlock, ElementKind, Mesh, MeshFormat, PhysicalGroup};
use crate::error::{Location, MeshError, MeshErrorKind as K};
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
    let bytes =
        std::fs::read(path).map_err(|e| MeshError { path: name.clone(), at: Location::File, kind: K::Io(e.to_string()) })?;
    read_msh_bytes(&bytes, &name, opts)
}

/// Reads a gmsh mesh from memory; `name` is used in error messages.
pub fn read_msh_bytes(bytes: &[u8], name: &str, opts: ReadOptions) -> Result<Mesh, MeshError> {
    if !(opts.length_unit.is_finite() && opts.length_unit > 0.0) {
        return Err(MeshError {
            path: name.into(),
            at: Location::File,
            kind: K::Invalid(format!("length_unit must be a positive finite number, got {}", opts.length_unit)),
        });
    }
    let mut r = Reader { c: Cursor { buf: bytes, pos: 0, line: 1, path: name, binary: false, size_t: 8 }, ..Default::default() };
    r.parse()?;
    r.finish(opts)
}

/// Byte cursor over the file: whitespace-separated tokens for ASCII parts, little-endian
/// reads for binary parts. Line numbers are counted only over ASCII text.
struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    line: usize,
    path: &'a str,
    binary: bool,
    size_t: usize,
}

impl Default for Cursor<'_> {
    fn default() -> Self {
        Cursor { buf: &[], pos: 0, line: 1, path: "", binary: false, size_t: 8 }
    }
}

impl<'a> Cursor<'a> {
    fn here(&self) -> Location {
        if self.binary { Location::Byte(self.pos) } else { Location::Line(self.line) }
    }

    fn err(&self, kind: K) -> MeshError {
        MeshError { path: self.path.to_string(), at: self.here(), kind }
    }

    fn err_at(&self, at: Location, kind: K) -> MeshError {
        MeshError { path: self.path.to_string(), at, kind }
    }

    fn skip_ws(&mut self) {
        while let Some(&b) = self.buf.get(self.pos) {
            match b {
                b'\n' => self.line += 1,
                b' ' | b'\t' | b'\r' => {}
                _ => break,
            }
            self.pos += 1;
        }
    }

    /// Next whitespace-delimited token, or `None` at end of file.
    fn try_token(&mut self) -> Option<&'a [u8]> {
        self.skip_ws();
        let start = self.pos;
        while let Some(&b) = self.buf.get(self.pos) {
            if b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.buf[start..self.pos])
    }

    fn token(&mut self, what: &'static str) -> Result<&'a [u8], MeshError> {
        self.try_token().ok_or_else(|| self.err(K::Truncated(what)))
    }

    fn int(&mut self, what: &'static str) -> Result<i64, MeshError> {
        let t = self.token(what)?;
        std::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse::<i64>().ok())
            .ok_or_else(|| self.err(K::Expected { what, expected: "an integer", found: show(t) }))
    }

    fn count(&mut self, what: &'static str) -> Result<usize, MeshError> {
        let v = self.int(what)?;
        usize::try_from(v).map_err(|_| self.err(K::Expected { what, expected: "a count ≥ 0", found: v.to_string() }))
    }

    fn float(&mut self, what: &'static str) -> Result<f64, MeshError> {
        let t = self.token(what)?;
        std::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or_else(|| self.err(K::Expected { what, expected: "a number", found: show(t) }))
    }

    /// The next token must be `word` (a section end marker, usually).
    fn expect(&mut self, word: &'static str) -> Result<(), MeshError> {
        let at = {
            self.skip_ws();
            self.here()
        };
        match self.try_token() {
            Some(t) if t == word.as_bytes() => Ok(()),
            Some(t) => Err(self.err_at(at, K::MissingEnd { marker: word, found: show(t) })),
            None => Err(self.err_at(at, K::MissingEnd { marker: word, found: "end of file".into() })),
        }
    }

    /// A double-quoted string (physical names); may contain spaces.
    fn quoted(&mut self, what: &'static str) -> Result<String, MeshError> {
        self.skip_ws();
        if self.buf.get(self.pos) != Some(&b'"') {
            let t = self.token(what)?;
            return Err(self.err(K::Expected { what, expected: "a double-quoted name", found: show(t) }));
        }
        let start = self.pos + 1;
        let Some(len) = self.buf[start..].iter().position(|&b| b == b'"' || b == b'\n') else {
            return Err(self.err(K::Truncated(what)));
        };
        if self.buf[start + len] != b'"' {
            return Err(self.err(K::Expected {
                what,
                expected: "a closing quote on the same line",
                found: "end of line".into(),
            }));
        }
        self.pos = start + len + 1;
        Ok(String::from_utf8_lossy(&self.buf[start..start + len]).into_owned())
    }

    fn bytes(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], MeshError> {
        if self.buf.len() - self.pos < n {
            return Err(self.err(K::Truncated(what)));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn bin_i32(&mut self, what: &'static str) -> Result<i32, MeshError> {
        Ok(i32::from_le_bytes(self.bytes(4, what)?.try_into().unwrap()))
    }

    fn bin_f64(&mut self, what: &'static str) -> Result<f64, MeshError> {
        Ok(f64::from_le_bytes(self.bytes(8, what)?.try_into().unwrap()))
    }

    fn bin_size(&mut self, what: &'static str) -> Result<u64, MeshError> {
        Ok(match self.size_t {
            4 => u32::from_le_bytes(self.bytes(4, what)?.try_into().unwrap()) as u64,
            _ => u64::from_le_bytes(self.bytes(8, what)?.try_into().unwrap()),
        })
    }

    /// A size_t count (MSH 4.1): binary or ASCII depending on the file.
    fn size(&mut self, what: &'static str) -> Result<usize, MeshError> {
        if self.binary {
            let at = self.here();
            let v = self.bin_size(what)?;
            usize::try_from(v).ok().filter(|&v| v <= self.buf.len()).ok_or_else(|| {
                self.err_at(at, K::Expected { what, expected: "a count no larger than the file", found: v.to_string() })
            })
        } else {
            let v = self.count(what)?;
            if v > self.buf.len() {
                return Err(self.err(K::Expected { what, expected: "a count no larger than the file", found: v.to_string() }));
            }
            Ok(v)
        }
    }

    /// An int (MSH 4.1 entity dims, tags, types): binary or ASCII.
    fn int4(&mut self, what: &'static str) -> Result<i64, MeshError> {
        if self.binary { self.bin_i32(what).map(i64::from) } else { self.int(what) }
    }

    fn tag_size(&mut self, what: &'static str) -> Result<u64, MeshError> {
        if self.binary {
            self.bin_size(what)
        } else {
            self.skip_ws();
            let at = self.here();
            let v = self.int(what)?;
            u64::try_from(v).map_err(|_| self.err_at(at, K::Expected { what, expected: "a tag ≥ 0", found: v.to_string() }))
        }
    }

    fn f64_any(&mut self, what: &'static str) -> Result<f64, MeshError> {
        if self.binary { self.bin_f64(what) } else { self.float(what) }
    }
}

fn show(t: &[u8]) -> String {
    let s = String::from_utf8_lossy(&t[..t.len().min(40)]).into_owned();
    if t.len() > 40 { format!("{s}…") } else { s }
}

/// Tag → index map for nodes: dense when tags are compact, hashed otherwise.
enum NodeIndex {
    Dense(Vec<u32>),
    Sparse(HashMap<u64, u32>),
}

impl NodeIndex {
    fn with_capacity(n: usize) -> Self {
        NodeIndex::Dense(Vec::with_capacity(n + 1))
    }

    /// Inserts; returns false if the tag was already present.
    fn insert(&mut self, tag: u64, index: u32, expected: usize) -> bool {
        if let NodeIndex::Dense(v) = self {
            let limit = 16 * expected as u64 + 1024;
            if tag < limit {
                let t = tag as usize;
                if t >= v.len() {
                    v.resize(t + 1, u32::MAX);
                }
                if v[t] != u32::MAX {
                    return false;
                }
                v[t] = index;
                return true;
            }
            let map: HashMap<u64, u32> =
                v.iter().enumerate().filter(|(_, i)| **i != u32::MAX).map(|(t, i)| (t as u64, *i)).collect();
            *self = NodeIndex::Sparse(map);
        }
        match self {
            NodeIndex::Sparse(m) => m.insert(tag, index).is_none(),
            NodeIndex::Dense(_) => unreachable!("converted above"),
        }
    }

    fn get(&self, tag: u64) -> Option<u32> {
        match self {
            NodeIndex::Dense(v) => v.get(tag as usize).copied().filter(|&i| i != u32::MAX),
            NodeIndex::Sparse(m) => m.get(&tag).copied(),
        }
    }
}

#[derive(Default)]
struct Reader<'a> {
    c: Cursor<'a>,
    version: Option<String>,
    nodes: Vec<[f64; 3]>,
    node_tags: Vec<u64>,
    index: Option<NodeIndex>,
    /// (dim, tag) → (name, line of the $PhysicalNames entry)
    names: BTreeMap<(u8, i32), (String, Location)>,
    /// MSH 4.1: (dim, entity tag) → physical tags
    entities: HashMap<(u8, i32), Vec<i32>>,
    blocks: BTreeMap<ElementKind, ElementBlock>,
    seen_nodes: bool,
    seen_elements: bool,
}

impl<'a> Reader<'a> {
    fn v4(&self) -> bool {
        self.version.as_deref() == Some("4.1")
    }

    fn parse(&mut self) -> Result<(), MeshError> {
        loop {
            self.c.skip_ws();
            let at = self.c.here();
            let Some(tok) = self.c.try_token() else { break };
            // in a binary file, the data of a section starts right after one '\n'
            if self.c.binary && self.c.buf.get(self.c.pos) == Some(&b'\n') {
                self.c.pos += 1;
            }
            if self.version.is_none() && tok != b"$MeshFormat" {
                return Err(self.c.err_at(at, K::Expected { what: "file header", expected: "$MeshFormat", found: show(tok) }));
            }
            match tok {
                b"$MeshFormat" => self.mesh_format()?,
                b"$PhysicalNames" => self.physical_names()?,
                b"$Entities" => self.entities()?,
                b"$Nodes" if self.v4() => self.nodes_v4()?,
                b"$Nodes" => self.nodes_v2()?,
                b"$Elements" if self.v4() => self.elements_v4()?,
                b"$Elements" => self.elements_v2()?,
                t if t.starts_with(b"$") && !t.starts_with(b"$End") => self.skip_section(t, at)?,
                t => {
                    return Err(self.c.err_at(
                        at,
                        K::Expected { what: "section", expected: "a section header such as $Nodes", found: show(t) },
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
        self.c.skip_ws();
        let at = self.c.here();
        let v = self.c.token("format version")?;
        let version = match v {
            b"2.2" | b"2.1" | b"2" => "2.2",
            b"4.1" => "4.1",
            other => return Err(self.c.err_at(at, K::UnsupportedVersion(show(other)))),
        };
        let file_type = self.c.int("file type")?;
        let data_size = self.c.int("data size")?;
        if !(file_type == 0 || file_type == 1) {
            return Err(self.c.err(K::Expected {
                what: "file type",
                expected: "0 (ASCII) or 1 (binary)",
                found: file_type.to_string(),
            }));
        }
        if version == "4.1" && !(data_size == 4 || data_size == 8) {
            return Err(self.c.err(K::Expected { what: "data size", expected: "4 or 8", found: data_size.to_string() }));
        }
        self.c.size_t = data_size as usize;
        self.version = Some(version.into());
        if file_type == 1 {
            // one '\n', then the int 1 written in the file's byte order
            if self.c.buf.get(self.c.pos) == Some(&b'\n') {
                self.c.pos += 1;
                self.c.line += 1;
            }
            self.c.binary = true;
            let one = self.c.bytes(4, "byte-order check")?;
            if one != 1i32.to_le_bytes() {
                return Err(self.c.err(K::Invalid("binary mesh is not little-endian (byte-order check is not 1)".into())));
            }
        }
        self.c.expect("$EndMeshFormat")
    }

    fn skip_section(&mut self, name: &[u8], at: Location) -> Result<(), MeshError> {
        let mut end = b"\n$End".to_vec();
        end.extend_from_slice(&name[1..]);
        let rest = &self.c.buf[self.c.pos..];
        match rest.windows(end.len()).position(|w| w == end.as_slice()) {
            Some(off) => {
                if !self.c.binary {
                    self.c.line += rest[..off + 1].iter().filter(|&&b| b == b'\n').count();
                }
                self.c.pos += off + end.len();
                Ok(())
            }
            None => Err(self.c.err_at(at, K::MissingEnd { marker: "$End… for this section", found: "end of file".into() })),
        }
    }

    fn physical_names(&mut self) -> Result<(), MeshError> {
        let n = self.c.count("number of physical names")?;
        for _ in 0..n {
            self.c.skip_ws();
            let at = self.c.here();
            let dim = self.c.int("physical dimension")?;
            if !(0..=3).contains(&dim) {
                return Err(self
                    .c
                    .err_at(at, K::Expected { what: "physical dimension", expected: "0, 1, 2 or 3", found: dim.to_string() }));
            }
            let tag = self.c.int("physical tag")? as i32;
            let name = self.c.quoted("physical name")?;
            self.names.insert((dim as u8, tag), (name, at));
        }
        self.c.expect("$EndPhysicalNames")
    }

    fn entities(&mut self) -> Result<(), MeshError> {
        let counts = [
            self.c.size("number of points")?,
            self.c.size("number of curves")?,
            self.c.size("number of surfaces")?,
            self.c.size("number of volumes")?,
        ];
        for (dim, &n) in counts.iter().enumerate() {
            for _ in 0..n {
                let tag = self.c.int4("entity tag")? as i32;
                let nbox = if dim == 0 { 3 } else { 6 };
                for _ in 0..nbox {
                    self.c.f64_any("entity bounding box")?;
                }
                let np = self.c.size("number of physical tags")?;
                let mut phys = Vec::with_capacity(np);
                for _ in 0..np {
                    phys.push(self.c.int4("physical tag")? as i32);
                }
                if dim > 0 {
                    let nb = self.c.size("number of bounding entities")?;
                    for _ in 0..nb {
                        self.c.int4("bounding entity tag")?;
                    }
                }
                self.entities.insert((dim as u8, tag), phys);
            }
        }
        self.c.expect("$EndEntities")
    }

    fn push_node(&mut self, tag: u64, xyz: [f64; 3], at: Location, expected: usize) -> Result<(), MeshError> {
        if let Some(k) = xyz.iter().position(|v| !v.is_finite()) {
            return Err(self.c.err_at(at, K::NonFinite { node: tag, axis: ["x", "y", "z"][k], value: xyz[k] }));
        }
        let idx = self.nodes.len() as u32;
        let index = self.index.get_or_insert_with(|| NodeIndex::with_capacity(expected));
        if !index.insert(tag, idx, expected) {
            return Err(self.c.err_at(at, K::DuplicateNode(tag)));
        }
        self.nodes.push(xyz);
        self.node_tags.push(tag);
        Ok(())
    }

    fn nodes_v2(&mut self) -> Result<(), MeshError> {
        if self.seen_nodes {
            return Err(self.c.err(K::Invalid("a second $Nodes section".into())));
        }
        self.seen_nodes = true;
        let n = self.c.count("number of nodes")?;
        if n > self.c.buf.len() {
            return Err(self.c.err(K::Expected {
                what: "number of nodes",
                expected: "a count no larger than the file",
                found: n.to_string(),
            }));
        }
        self.nodes.reserve(n);
        self.node_tags.reserve(n);
        if self.c.binary && self.c.buf.get(self.c.pos) == Some(&b'\n') {
            self.c.pos += 1;
        }
        for _ in 0..n {
            if self.c.binary {
                let at = self.c.here();
                let tag = self.c.bin_i32("node tag")?;
                let xyz = [self.c.bin_f64("node x")?, self.c.bin_f64("node y")?, self.c.bin_f64("node z")?];
                let tag = u64::try_from(tag).map_err(|_| {
                    self.c.err_at(at, K::Expected { what: "node tag", expected: "a tag ≥ 0", found: tag.to_string() })
                })?;
                self.push_node(tag, xyz, at, n)?;
            } else {
                self.c.skip_ws();
                let at = self.c.here();
                let tag = self.c.tag_size("node tag")?;
                let xyz = [self.c.float("node x")?, self.c.float("node y")?, self.c.float("node z")?];
                self.push_node(tag, xyz, at, n)?;
            }
        }
        self.c.expect("$EndNodes")
    }

    fn nodes_v4(&mut self) -> Result<(), MeshError> {
        if self.seen_nodes {
            return Err(self.c.err(K::Invalid("a second $Nodes section".into())));
        }
        self.seen_nodes = true;
        let nblocks = self.c.size("number of node blocks")?;
        let n = self.c.size("number of nodes")?;
        self.c.size("minimum node tag")?;
        self.c.size("maximum node tag")?;
        self.nodes.reserve(n);
        self.node_tags.reserve(n);
        let mut tags = Vec::new();
        for _ in 0..nblocks {
            let dim = self.c.int4("entity dimension")?;
            self.c.int4("entity tag")?;
            let parametric = self.c.int4("parametric flag")?;
            let m = self.c.size("number of nodes in block")?;
            let extra = if parametric != 0 { dim.clamp(0, 3) as usize } else { 0 };
            tags.clear();
            for _ in 0..m {
                tags.push(self.c.tag_size("node tag")?);
            }
            for &tag in &tags {
                self.c.skip_ws_if_ascii();
                let at = self.c.here();
                let xyz = [self.c.f64_any("node x")?, self.c.f64_any("node y")?, self.c.f64_any("node z")?];
                for _ in 0..extra {
                    self.c.f64_any("parametric coordinate")?;
                }
                self.push_node(tag, xyz, at, n)?;
            }
        }
        if self.nodes.len() != n {
            return Err(self.c.err(K::Invalid(format!("$Nodes header says {n} nodes, its blocks hold {}", self.nodes.len()))));
        }
        self.c.expect("$EndNodes")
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

    fn push_element(&mut self, kind: ElementKind, tag: u64, physical: i32, entity: i32, nodes: &[u32]) {
        let b = self.blocks.entry(kind).or_insert_with(|| ElementBlock::new(kind));
        b.tags.push(tag);
        b.physical.push(physical);
        b.entity.push(entity);
        b.connectivity.extend_from_slice(nodes);
    }

    fn elements_v2(&mut self) -> Result<(), MeshError> {
        if !self.seen_nodes {
            return Err(self.c.err(K::Invalid("$Elements before $Nodes".into())));
        }
        self.seen_elements = true;
        let n = self.c.count("number of elements")?;
        if n > self.c.buf.len() {
            return Err(self.c.err(K::Expected {
                what: "number of elements",
                expected: "a count no larger than the file",
                found: n.to_string(),
            }));
        }
        let mut nodes = Vec::with_capacity(6);
        if self.c.binary {
            if self.c.buf.get(self.c.pos) == Some(&b'\n') {
                self.c.pos += 1;
            }
            let mut read = 0;
            while read < n {
                let at = self.c.here();
                let code = self.c.bin_i32("element type")? as i64;
                let follow = self.c.bin_i32("number of elements following")?;
                let ntags = self.c.bin_i32("number of element tags")?;
                let kind = self.kind_of(code, at)?;
                if follow < 0 || ntags < 0 || read + follow as usize > n {
                    return Err(self
                        .c
                        .err_at(at, K::Invalid(format!("bad element block header ({follow} elements, {ntags} tags)"))));
                }
                for _ in 0..follow {
                    let at = self.c.here();
                    let tag = self.c.bin_i32("element tag")?.max(0) as u64;
                    let mut t = [0i32; 2];
                    for k in 0..ntags as usize {
                        let v = self.c.bin_i32("element tag list")?;
                        if k < 2 {
                            t[k] = v;
                        }
                    }
                    nodes.clear();
                    for _ in 0..kind.nodes() {
                        let nt = self.c.bin_i32("element node")?;
                        nodes.push(self.node_index(i64::from(nt), tag, at)?);
                    }
                    self.push_element(kind, tag, t[0], t[1], &nodes);
                }
                read += follow as usize;
            }
        } else {
            for _ in 0..n {
                self.c.skip_ws();
                let at = self.c.here();
                let tag = self.c.tag_size("element tag")?;
                let code = self.c.int("element type")?;
                let kind = self.kind_of(code, at)?;
                let ntags = self.c.count("number of element tags")?;
                let mut t = [0i32; 2];
                for k in 0..ntags {
                    let v = self.c.int("element tag list")? as i32;
                    if k < 2 {
                        t[k] = v;
                    }
                }
                nodes.clear();
                for _ in 0..kind.nodes() {
                    let nt = self.c.tag_size("element node")?;
                    nodes.push(self.node_index(i64::try_from(nt).unwrap_or(i64::MAX), tag, at)?);
                }
                self.push_element(kind, tag, t[0], t[1], &nodes);
            }
        }
        self.c.expect("$EndElements")
    }

    fn elements_v4(&mut self) -> Result<(), MeshError> {
        if !self.seen_nodes {
            return Err(self.c.err(K::Invalid("$Elements before $Nodes".into())));
        }
        self.seen_elements = true;
        let nblocks = self.c.size("number of element blocks")?;
        let n = self.c.size("number of elements")?;
        self.c.size("minimum element tag")?;
        self.c.size("maximum element tag")?;
        let mut nodes = Vec::with_capacity(6);
        let mut total = 0usize;
        for _ in 0..nblocks {
            self.c.skip_ws_if_ascii();
            let at = self.c.here();
            let dim = self.c.int4("entity dimension")?;
            let entity = self.c.int4("entity tag")? as i32;
            let code = self.c.int4("element type")?;
            let m = self.c.size("number of elements in block")?;
            let kind = self.kind_of(code, at)?;
            if dim != kind.dim() as i64 {
                return Err(self.c.err_at(at, K::Invalid(format!("element block of dimension {dim} holds {kind} elements"))));
            }
            let phys: Vec<i32> = match self.entities.get(&(kind.dim(), entity)) {
                Some(p) if !p.is_empty() => p.iter().map(|t| t.abs()).collect(),
                _ => vec![0],
            };
            for _ in 0..m {
                self.c.skip_ws_if_ascii();
                let at = self.c.here();
                let tag = self.c.tag_size("element tag")?;
                nodes.clear();
                for _ in 0..kind.nodes() {
                    let nt = self.c.tag_size("element node")?;
                    nodes.push(self.node_index(i64::try_from(nt).unwrap_or(i64::MAX), tag, at)?);
                }
                for &p in &phys {
                    self.push_element(kind, tag, p, entity, &nodes);
                }
            }
            total += m;
        }
        if total != n {
            return Err(self.c.err(K::Invalid(format!("$Elements header says {n} elements, its blocks hold {total}"))));
        }
        self.c.expect("$EndElements")
    }

    fn finish(self, opts: ReadOptions) -> Result<Mesh, MeshError> {
        let mut present: BTreeSet<(u8, i32)> = BTreeSet::new();
        for b in self.blocks.values() {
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
            blocks: self.blocks.into_values().collect(),
            groups,
        })
    }
}

impl Cursor<'_> {
    fn skip_ws_if_ascii(&mut self) {
        if !self.binary {
            self.skip_ws();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const V41: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"a\"\n2 2 \"b c\"\n$EndPhysicalNames\n\
$Entities\n0 0 1 0\n7 0 0 0 1 1 0 2 1 -2 0\n$EndEntities\n\
$Nodes\n1 4 1 40\n2 7 0 4\n10\n20\n30\n40\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n\
$Elements\n1 2 1 2\n2 7 2 2\n1 10 20 30\n2 10 30 40\n$EndElements\n";

    fn read(s: &str) -> Result<Mesh, MeshError> {
        read_msh_bytes(s.as_bytes(), "t.msh", ReadOptions::default())
    }

    #[test]
    fn entity_in_two_groups_gives_one_record_per_group() {
        let m = read(V41).unwrap();
        let t = m.block(ElementKind::Tri3).unwrap();
        assert_eq!(t.len(), 4);
        assert_eq!(t.physical, vec![1, 2, 1, 2]);
        assert_eq!(m.groups.len(), 2);
        assert_eq!(m.groups[1].name.as_deref(), Some("b c"), "names may hold spaces");
        assert_eq!(m.node_tags, vec![10, 20, 30, 40], "sparse tags map to dense indices");
        let s = m.group_summaries();
        assert!((s[0].measure - 1.0).abs() < 1e-15 && (s[1].measure - 1.0).abs() < 1e-15);
    }

    #[test]
    fn crlf_line_ends_read_the_same() {
        let a = read(V41).unwrap();
        let b = read(&V41.replace('\n', "\r\n")).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn unknown_sections_are_skipped_and_lines_still_counted() {
        // three comment lines before $Nodes move element 2 from line 29 to line 32
        let s = V41.replace("$Nodes\n", "$Comments\nanything $Nodes here\n$EndComments\n$Nodes\n");
        assert!(read(&s).is_ok());
        let broken = s.replace("10 30 40", "10 30 41");
        let e = read(&broken).unwrap_err();
        assert_eq!(e.to_string(), "t.msh:32: element 2 refers to node 41, which $Nodes does not define");
    }

    #[test]
    fn elements_without_physical_group_have_tag_zero_and_no_region() {
        let s = V41.replace("7 0 0 0 1 1 0 2 1 -2 0", "7 0 0 0 1 1 0 0 0").replace("2\n2 1 \"a\"\n2 2 \"b c\"\n", "0\n");
        let m = read(&s).unwrap();
        assert_eq!(m.block(ElementKind::Tri3).unwrap().physical, vec![0, 0]);
        assert!(m.groups.is_empty());
    }

    #[test]
    fn quads_are_read() {
        let s = V41.replace("1 2 1 2\n2 7 2 2\n1 10 20 30\n2 10 30 40\n", "1 1 1 1\n2 7 3 1\n1 10 20 30 40\n");
        let m = read(&s).unwrap();
        assert_eq!(m.block(ElementKind::Quad4).unwrap().len(), 2);
        assert!(m.triangles().unwrap_err().contains("quadrangles"));
        assert!((m.group_summaries()[0].measure - 1.0).abs() < 1e-15);
    }

    #[test]
    fn huge_counts_are_rejected_before_allocating() {
        let s = V41.replace("$Nodes\n1 4 1 40", "$Nodes\n1 99999999999999 1 40");
        let e = read(&s).unwrap_err();
        assert!(e.to_string().contains("no larger than the file"), "{e}");
    }
}
