//! Open documents: their text, version and line index, full and incremental sync, and
//! the conversion between byte offsets and LSP positions (UTF-16 code units).
//!
//! Edits are applied robustly: positions past the end of a line or of the document are
//! clamped, a reversed range is swapped, a position inside a multi-byte character is
//! moved to the character's start. No edit, however stale or out of order, can panic.

use std::collections::HashMap;
use std::path::PathBuf;

use lsp_types::{Position, Range, TextDocumentContentChangeEvent, Uri};

use super::analysis::Analysis;

/// Line starts of a text, for offset ↔ position conversion. Lines end at `\n`, `\r\n`
/// or a lone `\r`, as the protocol defines them. Non-ASCII characters are recorded per
/// line, so converting an offset costs a binary search, not a walk along the line (a
/// document may be one very long line).
#[derive(Debug, Clone)]
pub struct LineIndex {
    /// Byte offset where each line starts.
    starts: Vec<usize>,
    len: usize,
    /// For lines with non-ASCII characters: each such character's byte offset, and the
    /// running total of (UTF-8 bytes − UTF-16 units) up to and including it.
    wide: std::collections::HashMap<usize, Vec<(usize, usize)>>,
}

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        let bytes = text.as_bytes();
        let mut starts = vec![0];
        let mut wide: std::collections::HashMap<usize, Vec<(usize, usize)>> =
            std::collections::HashMap::new();
        let mut i = 0;
        while i < bytes.len() {
            match bytes[i] {
                b'\n' => starts.push(i + 1),
                b'\r' => {
                    if bytes.get(i + 1) == Some(&b'\n') {
                        i += 1;
                    }
                    starts.push(i + 1);
                }
                b if b >= 0x80 => {
                    let c = text[i..].chars().next().expect("char boundary");
                    let extra = c.len_utf8() - c.len_utf16();
                    let line = wide.entry(starts.len() - 1).or_default();
                    let total = line.last().map_or(0, |w| w.1) + extra;
                    line.push((i, total));
                    i += c.len_utf8();
                    continue;
                }
                _ => {}
            }
            i += 1;
        }
        LineIndex {
            starts,
            len: text.len(),
            wide,
        }
    }

    pub fn line_count(&self) -> usize {
        self.starts.len()
    }

    /// The end of line `line`'s content (before its line break), in bytes.
    fn line_end(&self, text: &str, line: usize) -> usize {
        let next = self.starts.get(line + 1).copied().unwrap_or(self.len);
        let bytes = text.as_bytes();
        let mut end = next;
        if end > self.starts[line] && end <= bytes.len() && bytes.get(end - 1) == Some(&b'\n') {
            end -= 1;
        }
        if end > self.starts[line] && end <= bytes.len() && bytes.get(end - 1) == Some(&b'\r') {
            end -= 1;
        }
        end.max(self.starts[line])
    }

    /// The LSP position of a byte offset (clamped to the text, moved back to a
    /// character boundary).
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = match self.starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        // An offset between `\r` and `\n` belongs to the end of the line.
        let start = self.starts[line];
        let adjust = self.wide.get(&line).map_or(0, |w| {
            let k = w.partition_point(|(o, _)| *o < offset);
            if k == 0 {
                0
            } else {
                w[k - 1].1
            }
        });
        Position::new(line as u32, (offset - start - adjust) as u32)
    }

    pub fn range(&self, text: &str, span: stlc_grammar::Span) -> Range {
        let start = self.position(text, span.start as usize);
        let end = self.position(text, (span.end as usize).max(span.start as usize));
        Range::new(start, end)
    }

    /// The byte offset of an LSP position. A line past the end gives the end of the
    /// text; a character past the end of its line gives the end of the line; a position
    /// inside a surrogate pair gives the start of that character.
    pub fn offset(&self, text: &str, pos: Position) -> usize {
        let line = pos.line as usize;
        if line >= self.starts.len() {
            return text.len();
        }
        let start = self.starts[line];
        let end = self.line_end(text, line);
        let want = pos.character as usize;
        if !self.wide.contains_key(&line) {
            return (start + want).min(end);
        }
        let mut units = 0usize;
        for (i, c) in text[start..end].char_indices() {
            if units >= want {
                return start + i;
            }
            units += c.len_utf16();
            if units > want {
                // Inside a surrogate pair: the start of the character.
                return start + i;
            }
        }
        end
    }
}

/// One open document.
#[derive(Debug)]
pub struct Document {
    pub text: String,
    pub version: i32,
    pub index: LineIndex,
    /// The folder of the file, for relative paths (demo files), when it is a `file:` URI.
    pub base_dir: Option<PathBuf>,
    analysis: Option<Analysis>,
}

impl Document {
    pub fn new(uri: &Uri, text: String, version: i32) -> Document {
        Document {
            index: LineIndex::new(&text),
            text,
            version,
            base_dir: base_dir(uri),
            analysis: None,
        }
    }

    /// Applies one change from `didChange`: a full replacement when it has no range,
    /// else a range edit with clamped positions.
    pub fn apply(&mut self, change: &TextDocumentContentChangeEvent) {
        match change.range {
            None => self.text = change.text.clone(),
            Some(range) => {
                let mut start = self.index.offset(&self.text, range.start);
                let mut end = self.index.offset(&self.text, range.end);
                if start > end {
                    std::mem::swap(&mut start, &mut end);
                }
                self.text.replace_range(start..end, &change.text);
            }
        }
        self.index = LineIndex::new(&self.text);
        self.analysis = None;
    }

    pub fn set_text(&mut self, text: String, version: i32) {
        self.text = text;
        self.version = version;
        self.index = LineIndex::new(&self.text);
        self.analysis = None;
    }

    /// Parse, check and index, computed once per version of the text.
    pub fn analysis(&mut self) -> &Analysis {
        if self.analysis.is_none() {
            self.analysis = Some(Analysis::new(&self.text, self.base_dir.as_deref()));
        }
        self.analysis.as_ref().expect("just computed")
    }

    /// The analysis, if [`Document::analysis`] computed it for the current text.
    pub fn analysis_ref(&self) -> Option<&Analysis> {
        self.analysis.as_ref()
    }

    pub fn offset(&self, pos: Position) -> usize {
        self.index.offset(&self.text, pos)
    }

    pub fn range(&self, span: stlc_grammar::Span) -> Range {
        self.index.range(&self.text, span)
    }
}

/// The folder of a `file:` URI, when it exists on disk.
pub fn base_dir(uri: &Uri) -> Option<PathBuf> {
    let path = file_path(uri)?;
    let dir = path.parent()?.to_path_buf();
    dir.is_dir().then_some(dir)
}

/// The path of a `file:` URI (percent-decoded).
pub fn file_path(uri: &Uri) -> Option<PathBuf> {
    let s = uri.as_str();
    let rest = s.strip_prefix("file://")?;
    // `file:///home/x` (empty authority) or `file://localhost/home/x`.
    let path = rest.strip_prefix("localhost").unwrap_or(rest);
    if !path.starts_with('/') {
        return None;
    }
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok();
            if let Some(b) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    let path = String::from_utf8(out).ok()?;
    // Windows drive paths come as `/C:/...`.
    let path = match path.as_bytes() {
        [b'/', d, b':', ..] if d.is_ascii_alphabetic() && cfg!(windows) => path[1..].to_string(),
        _ => path,
    };
    Some(PathBuf::from(path))
}

/// The open documents by URI.
#[derive(Debug, Default)]
pub struct DocumentStore {
    docs: HashMap<Uri, Document>,
}

impl DocumentStore {
    pub fn open(&mut self, uri: Uri, text: String, version: i32) {
        let doc = Document::new(&uri, text, version);
        self.docs.insert(uri, doc);
    }

    /// Applies `didChange`. Returns false when the document is not open and the
    /// changes hold no full text to open it with.
    pub fn change(
        &mut self,
        uri: &Uri,
        version: i32,
        changes: &[TextDocumentContentChangeEvent],
    ) -> bool {
        if !self.docs.contains_key(uri) {
            // A change for a document we never saw: only a full text can be trusted.
            let Some(full) = changes.iter().rposition(|c| c.range.is_none()) else {
                return false;
            };
            self.open(uri.clone(), changes[full].text.clone(), version);
            let doc = self.docs.get_mut(uri).expect("just opened");
            for c in &changes[full + 1..] {
                doc.apply(c);
            }
            return true;
        }
        let doc = self.docs.get_mut(uri).expect("checked above");
        for c in changes {
            doc.apply(c);
        }
        doc.version = version;
        true
    }

    pub fn close(&mut self, uri: &Uri) {
        self.docs.remove(uri);
    }

    pub fn get(&self, uri: &Uri) -> Option<&Document> {
        self.docs.get(uri)
    }

    pub fn get_mut(&mut self, uri: &Uri) -> Option<&mut Document> {
        self.docs.get_mut(uri)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_positions_round_trip() {
        let text = "a // φ ≤ 𝄞 x\nbc\r\nd\re";
        let idx = LineIndex::new(text);
        assert_eq!(idx.line_count(), 4);
        // `x` after φ (1 unit), ≤ (1 unit), 𝄞 (2 units).
        let x = text.find('x').unwrap();
        let p = idx.position(text, x);
        assert_eq!(p, Position::new(0, 12));
        assert_eq!(idx.offset(text, p), x);
        // Inside the surrogate pair: the start of 𝄞.
        let clef = text.find('𝄞').unwrap();
        assert_eq!(idx.offset(text, Position::new(0, 10)), clef);
        // Past the end of a line: the end of its content, before `\r\n`.
        assert_eq!(
            idx.offset(text, Position::new(1, 99)),
            text.find("\r\n").unwrap()
        );
        assert_eq!(idx.offset(text, Position::new(3, 0)), text.len() - 1);
        assert_eq!(idx.offset(text, Position::new(9, 9)), text.len());
        // Offsets inside a character move back to its start.
        let phi = text.find('φ').unwrap();
        assert_eq!(idx.position(text, phi + 1), idx.position(text, phi));
    }

    #[test]
    fn positions_agree_with_a_walk_along_the_text() {
        let pieces = ["a", "φ", "𝄞", "\n", "\r\n", "\r", "≤", "bc"];
        let mut seed = 0x1234_5678_9abc_def1u64;
        for _ in 0..200 {
            let mut text = String::new();
            for _ in 0..(seed % 40) {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                text.push_str(pieces[(seed % pieces.len() as u64) as usize]);
            }
            let idx = LineIndex::new(&text);
            // The walk: line and UTF-16 column of every character boundary.
            let (mut line, mut col) = (0u32, 0u32);
            let mut chars = text.char_indices().peekable();
            let mut expect = vec![];
            while let Some((o, c)) = chars.next() {
                expect.push((o, Position::new(line, col)));
                if c == '\n' || (c == '\r' && chars.peek().map(|x| x.1) != Some('\n')) {
                    line += 1;
                    col = 0;
                } else if c != '\r' {
                    col += c.len_utf16() as u32;
                } else {
                    col += 1;
                }
            }
            expect.push((text.len(), Position::new(line, col)));
            for (o, p) in expect {
                assert_eq!(idx.position(&text, o), p, "{text:?} at {o}");
                let between_cr_lf = o > 0
                    && text.as_bytes()[o - 1] == b'\r'
                    && text.as_bytes().get(o) == Some(&b'\n');
                if !between_cr_lf {
                    assert_eq!(idx.offset(&text, p), o, "{text:?} at {p:?}");
                }
            }
        }
    }

    #[test]
    fn edits_are_clamped() {
        let uri: Uri = "file:///nowhere/a.task".parse().unwrap();
        let mut d = Document::new(&uri, "abc\ndef".into(), 1);
        d.apply(&TextDocumentContentChangeEvent {
            range: Some(Range::new(Position::new(1, 99), Position::new(0, 1))),
            range_length: None,
            text: "X".into(),
        });
        assert_eq!(d.text, "aX");
        d.apply(&TextDocumentContentChangeEvent {
            range: Some(Range::new(Position::new(50, 0), Position::new(60, 0))),
            range_length: None,
            text: "!".into(),
        });
        assert_eq!(d.text, "aX!");
    }

    #[test]
    fn file_uris() {
        let uri: Uri = "file:///tmp/a%20b/c.task".parse().unwrap();
        assert_eq!(file_path(&uri), Some(PathBuf::from("/tmp/a b/c.task")));
        let uri: Uri = "untitled:Untitled-1".parse().unwrap();
        assert_eq!(file_path(&uri), None);
    }
}
