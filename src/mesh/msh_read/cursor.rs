//! The byte cursor under the reader: lines split into fields for the ASCII parts,
//! little-endian values for the binary parts, and the parsing of one field.

use crate::error::{Location, MeshError, MeshErrorKind as K};

/// Position in the file. Line numbers are counted over ASCII text only; in a binary file
/// every error names a byte offset.
pub(super) struct Cursor<'a> {
    pub(super) buf: &'a [u8],
    pub(super) pos: usize,
    /// Number of the line that starts at `pos`.
    pub(super) line: usize,
    pub(super) path: &'a str,
    pub(super) binary: bool,
    /// Bytes of a size_t in a binary MSH 4.1 file.
    pub(super) size_t: usize,
    /// The fields of the line last read by [`Cursor::read_line`].
    pub(super) fields: Vec<&'a [u8]>,
    /// That line without its line end and trailing blanks.
    pub(super) text: &'a [u8],
}

impl Default for Cursor<'_> {
    fn default() -> Self {
        Cursor { buf: &[], pos: 0, line: 1, path: "", binary: false, size_t: 8, fields: Vec::new(), text: &[] }
    }
}

/// A field separator inside a line: gmsh writes single spaces; tabs and the `\r` of a CRLF
/// line end are taken as blanks too.
fn blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r')
}

impl<'a> Cursor<'a> {
    pub(super) fn here(&self) -> Location {
        if self.binary { Location::Byte(self.pos) } else { Location::Line(self.line) }
    }

    pub(super) fn err(&self, kind: K) -> MeshError {
        MeshError::new(self.path, self.here(), kind)
    }

    pub(super) fn err_at(&self, at: Location, kind: K) -> MeshError {
        MeshError::new(self.path, at, kind)
    }

    /// Skips blanks and line ends; used between the parts of a binary file only, whose
    /// sections are not lines.
    pub(super) fn skip_ws(&mut self) {
        while let Some(&b) = self.buf.get(self.pos) {
            match b {
                b'\n' => self.line += 1,
                b if blank(b) => {}
                _ => break,
            }
            self.pos += 1;
        }
    }

    /// Whether nothing but blanks and line ends is left.
    pub(super) fn rest_is_blank(&self) -> bool {
        self.buf[self.pos..].iter().all(|&b| b == b'\n' || blank(b))
    }

    /// Reads the next line into [`Cursor::fields`] and [`Cursor::text`] and returns where
    /// it starts, or `None` at the end of the file. With `QUOTED`, a field that opens with
    /// `"` runs to the next `"` and may hold blanks (`$PhysicalNames`); without a closing
    /// quote it runs to the end of the line.
    pub(super) fn read_line<const QUOTED: bool>(&mut self) -> Option<Location> {
        let buf = self.buf;
        if self.pos >= buf.len() {
            return None;
        }
        let at = self.here();
        let start = self.pos;
        self.fields.clear();
        let mut i = start;
        let mut end = start;
        loop {
            while i < buf.len() && blank(buf[i]) {
                i += 1;
            }
            if i >= buf.len() || buf[i] == b'\n' {
                break;
            }
            let s = i;
            if QUOTED && buf[i] == b'"' {
                i += 1;
                while i < buf.len() && buf[i] != b'"' && buf[i] != b'\n' {
                    i += 1;
                }
                if i < buf.len() && buf[i] == b'"' {
                    i += 1;
                }
            } else {
                while i < buf.len() && !blank(buf[i]) && buf[i] != b'\n' {
                    i += 1;
                }
            }
            self.fields.push(&buf[s..i]);
            end = i;
        }
        self.text = &buf[start..end];
        self.pos = if i < buf.len() { i + 1 } else { i };
        self.line += 1;
        Some(at)
    }

    /// What a line that is not the expected one holds, for a message.
    pub(super) fn found(&self) -> String {
        if self.fields.is_empty() { "an empty line".into() } else { show(self.text) }
    }

    /// Reads the line of record `index` (from 1) of the `count` that the header at
    /// `header` announces. A section marker, an empty line or the end of the file where a
    /// record belongs is an error on that line.
    pub(super) fn record(
        &mut self,
        what: &'static str,
        index: usize,
        count: usize,
        header: Location,
    ) -> Result<Location, MeshError> {
        self.record_line::<false>(what, index, count, header)
    }

    /// [`Cursor::record`], with `QUOTED` for a line with a double-quoted field
    /// (`$PhysicalNames`).
    pub(super) fn record_line<const QUOTED: bool>(
        &mut self,
        what: &'static str,
        index: usize,
        count: usize,
        header: Location,
    ) -> Result<Location, MeshError> {
        let at = self.here();
        let found = match self.read_line::<QUOTED>() {
            None => "end of file".to_string(),
            Some(_) if self.fields.first().is_none_or(|f| f.starts_with(b"$")) => self.found(),
            Some(at) => return Ok(at),
        };
        Err(self.err_at(at, K::MissingRecord { what, index, count, header, found }))
    }

    /// Reads a line that must hold `n` fields: a section header line.
    pub(super) fn header(&mut self, what: &'static str, n: usize, layout: &str) -> Result<Location, MeshError> {
        let at = self.here();
        if self.read_line::<false>().is_none() {
            return Err(self.err_at(at, K::Truncated(what)));
        }
        self.line_at(at).fields_exactly(n, what, || layout.into())?;
        Ok(at)
    }

    /// The line just read, located at `at`.
    pub(super) fn line_at<'c>(&'c self, at: Location) -> Line<'c, 'a> {
        Line { at, fields: &self.fields, path: self.path }
    }

    /// The next line must be `marker` alone (a section end). In a binary file the marker
    /// follows the section's binary data after one line end.
    pub(super) fn expect_end(&mut self, marker: &'static str) -> Result<(), MeshError> {
        if self.binary {
            self.skip_ws();
        }
        let at = self.here();
        let found = match self.read_line::<false>() {
            None => "end of file".to_string(),
            Some(_) if self.fields[..] == [marker.as_bytes()] => return Ok(()),
            Some(_) => self.found(),
        };
        Err(self.err_at(at, K::MissingEnd { marker, found }))
    }

    /// As [`Cursor::expect_end`], after the `count` records of `what` that the header at
    /// `header` announces: a further record in place of the marker says so.
    pub(super) fn end_after(
        &mut self,
        marker: &'static str,
        what: &'static str,
        count: usize,
        header: Location,
    ) -> Result<(), MeshError> {
        let (pos, line) = (self.pos, self.line);
        let at = self.here();
        if self.binary || self.read_line::<false>().is_none() || self.fields.first().is_none_or(|f| f.starts_with(b"$")) {
            (self.pos, self.line) = (pos, line);
            return self.expect_end(marker);
        }
        Err(self.err_at(at, K::ExtraRecord { what, count, header, marker, found: show(self.text) }))
    }

    /// The next `N` bytes of a binary part.
    #[inline]
    pub(super) fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], MeshError> {
        match self.buf[self.pos..].first_chunk::<N>() {
            Some(&a) => {
                self.pos += N;
                Ok(a)
            }
            None => Err(self.err(K::Truncated(what))),
        }
    }

    #[inline]
    pub(super) fn bin_i32(&mut self, what: &'static str) -> Result<i32, MeshError> {
        self.array(what).map(i32::from_le_bytes)
    }

    #[inline]
    pub(super) fn bin_f64(&mut self, what: &'static str) -> Result<f64, MeshError> {
        self.array(what).map(f64::from_le_bytes)
    }

    #[inline]
    pub(super) fn bin_size(&mut self, what: &'static str) -> Result<u64, MeshError> {
        match self.size_t {
            4 => self.array(what).map(|a| u64::from(u32::from_le_bytes(a))),
            _ => self.array(what).map(u64::from_le_bytes),
        }
    }

    /// A binary size_t count (MSH 4.1), no larger than the file.
    pub(super) fn bin_count(&mut self, what: &'static str) -> Result<usize, MeshError> {
        let at = self.here();
        let v = self.bin_size(what)?;
        usize::try_from(v).ok().filter(|&v| v <= self.buf.len()).ok_or_else(|| {
            self.err_at(at, K::Expected { what, expected: "a count no larger than the file", found: v.to_string() })
        })
    }
}

/// The fields of one line, with where it starts, for parsing them with errors on that line.
pub(super) struct Line<'c, 'a> {
    pub(super) at: Location,
    pub(super) fields: &'c [&'a [u8]],
    path: &'c str,
}

impl Line<'_, '_> {
    pub(super) fn err(&self, kind: K) -> MeshError {
        MeshError::new(self.path, self.at, kind)
    }

    /// The line holds exactly `n` fields; `layout` (built only for the message) names them.
    pub(super) fn fields_exactly(&self, n: usize, what: &'static str, layout: impl FnOnce() -> String) -> Result<(), MeshError> {
        if self.fields.len() == n {
            return Ok(());
        }
        Err(self.err(K::FieldCount { what, found: self.fields.len(), expected: n.to_string(), layout: layout() }))
    }

    /// The line holds at least `n` fields: enough to read the counts that fix its length.
    pub(super) fn fields_at_least(&self, n: usize, what: &'static str, layout: &str) -> Result<(), MeshError> {
        if self.fields.len() >= n {
            return Ok(());
        }
        Err(self.err(K::FieldCount { what, found: self.fields.len(), expected: format!("at least {n}"), layout: layout.into() }))
    }

    fn parsed<T: std::str::FromStr>(&self, i: usize, what: &'static str, expected: &'static str) -> Result<T, MeshError> {
        let t = self.fields[i];
        std::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse::<T>().ok())
            .ok_or_else(|| self.err(K::Expected { what, expected, found: show(t) }))
    }

    pub(super) fn int(&self, i: usize, what: &'static str) -> Result<i64, MeshError> {
        let t = self.fields[i];
        let v = match t.split_first() {
            Some((b'-', rest)) => digits(rest).and_then(|v| i64::try_from(v).ok()).map(|v| -v),
            _ => digits(t).and_then(|v| i64::try_from(v).ok()),
        };
        v.map_or_else(|| self.parsed(i, what, "an integer"), Ok)
    }

    /// An int of the format (dimensions, entity and physical tags, element types).
    pub(super) fn int32(&self, i: usize, what: &'static str) -> Result<i32, MeshError> {
        let v = self.int(i, what)?;
        i32::try_from(v).map_err(|_| self.err(K::Expected { what, expected: "a 32-bit integer", found: v.to_string() }))
    }

    pub(super) fn float(&self, i: usize, what: &'static str) -> Result<f64, MeshError> {
        self.parsed(i, what, "a number")
    }

    /// A node or element tag: an integer ≥ 0 (a size_t of the format).
    pub(super) fn tag(&self, i: usize, what: &'static str) -> Result<u64, MeshError> {
        let t = self.fields[i];
        match digits(t).or_else(|| std::str::from_utf8(t).ok().and_then(|s| s.parse::<u64>().ok())) {
            Some(v) => Ok(v),
            None => Err(self.err(match self.int(i, what) {
                Ok(v) => K::Expected { what, expected: "a tag ≥ 0", found: v.to_string() },
                Err(e) => *e.kind,
            })),
        }
    }

    /// A count ≥ 0 no larger than the file (`limit` bytes), so that nothing is allocated
    /// for a count the file cannot hold.
    pub(super) fn count(&self, i: usize, what: &'static str, limit: usize) -> Result<usize, MeshError> {
        let v = self.int(i, what)?;
        let n =
            usize::try_from(v).map_err(|_| self.err(K::Expected { what, expected: "a count ≥ 0", found: v.to_string() }))?;
        if n > limit {
            return Err(self.err(K::Expected { what, expected: "a count no larger than the file", found: n.to_string() }));
        }
        Ok(n)
    }
}

/// The value of a field of 1 to 19 decimal digits (which cannot overflow a u64), the form
/// gmsh writes integers in; `None` for any other field, which `str::parse` then reads or
/// rejects. Parsing digits here rather than through `str` reads the benchmark's generated
/// 200k-node MSH 2.2 mesh in 111 ms instead of 129 ms (one core, `benches/suite/mesh_io.rs`'s
/// file).
fn digits(t: &[u8]) -> Option<u64> {
    if t.is_empty() || t.len() > 19 {
        return None;
    }
    let mut v = 0u64;
    for &b in t {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        v = v * 10 + u64::from(d);
    }
    Some(v)
}

/// A field or line for a message: its first 40 bytes.
pub(super) fn show(t: &[u8]) -> String {
    let s = String::from_utf8_lossy(&t[..t.len().min(40)]).into_owned();
    if t.len() > 40 { format!("{s}…") } else { s }
}
