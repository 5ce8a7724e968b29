//! Cutting the client's byte stream into message bodies (`Content-Length` framing),
//! whatever arrives.
//!
//! Nothing the client sends can make the reader allocate more than the message bound
//! ([`MAX_MESSAGE`]) or lose its place for good:
//!
//! - a body announced larger than the bound is read and dropped chunk by chunk, never
//!   held in memory;
//! - a body is collected as it arrives, so a large `Content-Length` followed by the end
//!   of the input costs nothing;
//! - bytes that are not a header (junk, the tail of a body whose `Content-Length` was too
//!   short) are skipped up to the next `Content-Length:` header;
//! - a body that is cut short by the next header (its `Content-Length` was too long) ends
//!   there.
//!
//! The last two rules are safe because a header line — `Content-Length:`, digits and a raw
//! line break — can never occur inside a well-formed JSON body: JSON has no bare words
//! outside strings, and no raw line breaks inside them. Finding one therefore proves that
//! the announced length was wrong.

use std::io::{self, Read};

/// The largest message body the server accepts: 64 MiB (a 60 000-line task file is
/// under 1 MiB). A larger announced body is discarded without being stored.
pub const MAX_MESSAGE: usize = 64 << 20;

/// The longest header line; the protocol's headers are a few dozen bytes.
const MAX_HEADER_LINE: usize = 8 << 10;
/// The most header lines in one message (the protocol defines two).
const MAX_HEADER_LINES: usize = 32;
/// Leading bytes of skipped input kept to tell harmless extra headers from junk.
const JUNK_SAMPLE: usize = 4 << 10;
/// How far past `Content-Length:` a header line may go (spaces, 20 digits, line break).
const HEADER_LOOKAHEAD: usize = 64;
/// The read buffer: several header look-aheads and a comfortable chunk of body.
const BUFFER: usize = 64 << 10;

const NAME: &[u8] = b"content-length:";

/// What the reader found next in the input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// A body exactly as long as its `Content-Length`.
    Body(Vec<u8>),
    /// A framing mistake, already skipped past: the reader is at the next header or the
    /// end of the input. `reply` is whether the client deserves an error reply (it sent
    /// something meant as a message), `body` what was kept of it (to find its id).
    Bad {
        why: String,
        reply: bool,
        body: Option<Vec<u8>>,
    },
    /// Bytes that are not part of any message, skipped (one log line, no reply).
    Skipped { bytes: u64 },
    /// The end of the input; `why` says what was cut off, if anything.
    End { why: Option<String> },
}

/// Reads [`Event`]s from a byte stream.
pub struct FrameReader<R> {
    inner: R,
    buf: Box<[u8]>,
    start: usize,
    end: usize,
    eof: bool,
    max_message: usize,
}

/// Whether a header line starts at the current position.
enum HeaderMatch {
    /// The line is `bytes` long and announces `length` (saturated at `u64::MAX`).
    Yes {
        bytes: usize,
        length: u64,
    },
    No,
}

impl<R: Read> FrameReader<R> {
    pub fn new(inner: R) -> FrameReader<R> {
        FrameReader::with_limit(inner, MAX_MESSAGE)
    }

    /// A reader with another message bound (tests use a small one).
    pub fn with_limit(inner: R, max_message: usize) -> FrameReader<R> {
        FrameReader {
            inner,
            buf: vec![0; BUFFER].into_boxed_slice(),
            start: 0,
            end: 0,
            eof: false,
            max_message,
        }
    }

    fn available(&self) -> &[u8] {
        &self.buf[self.start..self.end]
    }

    fn consume(&mut self, n: usize) {
        debug_assert!(n <= self.end - self.start);
        self.start += n;
    }

    /// Makes at least `want` bytes available (fewer only at the end of the input).
    /// `want` must fit the buffer.
    fn fill(&mut self, want: usize) -> io::Result<()> {
        debug_assert!(want <= BUFFER);
        while self.end - self.start < want && !self.eof {
            if self.start == self.end {
                self.start = 0;
                self.end = 0;
            } else if BUFFER - self.start < want {
                self.buf.copy_within(self.start..self.end, 0);
                self.end -= self.start;
                self.start = 0;
            }
            if self.end == BUFFER {
                break; // `want` is never larger than the buffer; this is a guard
            }
            match self.inner.read(&mut self.buf[self.end..]) {
                Ok(0) => self.eof = true,
                Ok(n) => self.end += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// Reads more when nothing is buffered; false at the end of the input.
    fn more(&mut self) -> io::Result<bool> {
        self.fill(1)?;
        Ok(self.start < self.end)
    }

    /// Whether a `Content-Length` header line starts here. Looks at what is buffered
    /// first and reads more only while the bytes so far are a prefix of such a line, so
    /// a body that ends just after a `c` never waits for input that is not coming.
    fn header_here(&mut self) -> io::Result<HeaderMatch> {
        const LIMIT: usize = NAME.len() + HEADER_LOOKAHEAD;
        let mut want = 0;
        loop {
            if want > 0 {
                self.fill(want)?;
            }
            let b = self.available();
            let b = &b[..b.len().min(LIMIT)];
            match match_header(b) {
                Partial::Yes { bytes, length } => return Ok(HeaderMatch::Yes { bytes, length }),
                Partial::No => return Ok(HeaderMatch::No),
                // The input ended, or the line is too long to be a header.
                Partial::NeedMore if b.len() < want || b.len() >= LIMIT => {
                    return Ok(HeaderMatch::No)
                }
                Partial::NeedMore => want = b.len() + 1,
            }
        }
    }

    /// The next event. Errors are those of the underlying reader only.
    pub fn next_event(&mut self) -> io::Result<Event> {
        // Skip to the next header, remembering whether what was skipped was junk.
        let mut skipped: u64 = 0;
        let mut sample = Vec::new();
        let length = loop {
            if !self.more()? {
                return Ok(if skipped > 0 && !harmless(&sample, skipped) {
                    Event::Skipped { bytes: skipped }
                } else {
                    Event::End { why: None }
                });
            }
            let b = self.available();
            match b.iter().position(|&c| c | 0x20 == b'c') {
                Some(0) => match self.header_here()? {
                    HeaderMatch::Yes { bytes, length } => {
                        if skipped > 0 && !harmless(&sample, skipped) {
                            // Report the junk now; the header is read on the next call.
                            return Ok(Event::Skipped { bytes: skipped });
                        }
                        self.consume(bytes);
                        break length;
                    }
                    HeaderMatch::No => self.skip(1, &mut skipped, &mut sample),
                },
                Some(i) => self.skip(i, &mut skipped, &mut sample),
                None => self.skip(b.len(), &mut skipped, &mut sample),
            }
        };
        // The other header lines, up to the empty line.
        let mut length = length;
        let mut lines = 1;
        loop {
            match self.header_line()? {
                Line::Empty => break,
                Line::Text(raw) => {
                    lines += 1;
                    if lines > MAX_HEADER_LINES {
                        return Ok(bad(
                            format!("more than {MAX_HEADER_LINES} header lines"),
                            false,
                        ));
                    }
                    let text = raw.strip_suffix(b"\n").unwrap_or(&raw);
                    let text = text.strip_suffix(b"\r").unwrap_or(text);
                    if let Partial::Yes { length: l, .. } = match_header(&raw) {
                        length = l;
                    } else if !is_header(text) {
                        return Ok(bad(
                            format!(
                                "malformed header line {:?}",
                                String::from_utf8_lossy(&text[..text.len().min(80)])
                            ),
                            false,
                        ));
                    }
                    self.consume(raw.len());
                }
                Line::TooLong => {
                    return Ok(bad(
                        format!("a header line longer than {MAX_HEADER_LINE} bytes"),
                        false,
                    ))
                }
                Line::End => {
                    return Ok(Event::End {
                        why: Some("the input ended inside a message header".into()),
                    })
                }
            }
        }
        self.body(length)
    }

    fn skip(&mut self, n: usize, skipped: &mut u64, sample: &mut Vec<u8>) {
        let room = JUNK_SAMPLE.saturating_sub(sample.len()).min(n);
        sample.extend_from_slice(&self.available()[..room]);
        self.consume(n);
        *skipped += n as u64;
    }

    /// The next header line, with its line break. An empty line is consumed; any other
    /// is left for the caller to consume once it is known to be a header, so that a
    /// malformed line (say, a body and the next message's header, after a lost empty
    /// line) is skipped by the search for the next header instead of swallowing it.
    fn header_line(&mut self) -> io::Result<Line> {
        loop {
            let b = self.available();
            if let Some(i) = b.iter().position(|&c| c == b'\n') {
                if i > MAX_HEADER_LINE {
                    return Ok(Line::TooLong);
                }
                if b[..i].iter().all(|&c| c == b'\r') && i <= 1 {
                    self.consume(i + 1);
                    return Ok(Line::Empty);
                }
                return Ok(Line::Text(b[..=i].to_vec()));
            }
            if b.len() > MAX_HEADER_LINE {
                return Ok(Line::TooLong);
            }
            let have = b.len();
            self.fill(have + 1)?;
            if self.available().len() == have {
                return Ok(Line::End);
            }
        }
    }

    /// The body of a message announced as `length` bytes.
    fn body(&mut self, length: u64) -> io::Result<Event> {
        let keep = length <= self.max_message as u64;
        // Grown as bytes arrive: an announced length costs nothing until it is sent.
        let mut body = Vec::new();
        let mut read: u64 = 0;
        while read < length {
            if !self.more()? {
                let why = if keep {
                    format!("the input ended {read} bytes into a message of {length} bytes")
                } else {
                    format!(
                        "the input ended {read} bytes into a message of {length} bytes \
                         (over the {} limit, discarded)",
                        size(self.max_message)
                    )
                };
                return Ok(Event::End { why: Some(why) });
            }
            let b = self.available();
            let room = usize::try_from(length - read)
                .unwrap_or(usize::MAX)
                .min(b.len());
            // Stop at a header: the announced length was wrong (see the module comment).
            let candidate = b[..room].iter().position(|&c| c | 0x20 == b'c');
            let take = candidate.unwrap_or(room);
            if keep {
                body.extend_from_slice(&b[..take]);
            }
            self.consume(take);
            read += take as u64;
            if candidate.is_some() {
                if let HeaderMatch::Yes { .. } = self.header_here()? {
                    let why = format!(
                        "a message announced {length} bytes but the next header came after {read}"
                    );
                    return Ok(bad(why, true).with_body(keep.then_some(body)));
                }
                if keep {
                    body.push(self.available()[0]);
                }
                self.consume(1);
                read += 1;
            }
        }
        if keep {
            Ok(Event::Body(body))
        } else {
            Ok(bad(
                format!(
                    "a message of {length} bytes is over the {} limit; discarded",
                    size(self.max_message)
                ),
                true,
            ))
        }
    }
}

impl Event {
    fn with_body(self, kept: Option<Vec<u8>>) -> Event {
        match self {
            Event::Bad { why, reply, .. } => Event::Bad {
                why,
                reply,
                body: kept,
            },
            e => e,
        }
    }
}

fn bad(why: String, reply: bool) -> Event {
    Event::Bad {
        why,
        reply,
        body: None,
    }
}

enum Line {
    Empty,
    /// A line with its line break, not consumed yet.
    Text(Vec<u8>),
    TooLong,
    End,
}

enum Partial {
    Yes { bytes: usize, length: u64 },
    No,
    NeedMore,
}

/// Matches `Content-Length:[ \t]*DIGITS[ \t]*\r?\n` (name in any case) at the start of
/// `b`.
fn match_header(b: &[u8]) -> Partial {
    let n = NAME.len().min(b.len());
    if !b[..n].eq_ignore_ascii_case(&NAME[..n]) {
        return Partial::No;
    }
    if b.len() < NAME.len() {
        return Partial::NeedMore;
    }
    let mut i = NAME.len();
    let blank = |c: u8| c == b' ' || c == b'\t';
    while i < b.len() && blank(b[i]) {
        i += 1;
    }
    let digits = i;
    let mut length: u64 = 0;
    while i < b.len() && b[i].is_ascii_digit() {
        length = length
            .saturating_mul(10)
            .saturating_add(u64::from(b[i] - b'0'));
        i += 1;
    }
    if i == b.len() {
        return Partial::NeedMore;
    }
    if i == digits {
        return Partial::No;
    }
    while i < b.len() && blank(b[i]) {
        i += 1;
    }
    match b.get(i) {
        None => Partial::NeedMore,
        Some(b'\n') => Partial::Yes {
            bytes: i + 1,
            length,
        },
        Some(b'\r') => match b.get(i + 1) {
            None => Partial::NeedMore,
            Some(b'\n') => Partial::Yes {
                bytes: i + 2,
                length,
            },
            Some(_) => Partial::No,
        },
        Some(_) => Partial::No,
    }
}

/// `Name: value` with a token name: another header (`Content-Type`), ignored.
fn is_header(line: &[u8]) -> bool {
    match line.iter().position(|&c| c == b':') {
        Some(i) if i > 0 && !line[..i].eq_ignore_ascii_case(&NAME[..NAME.len() - 1]) => line[..i]
            .iter()
            .all(|c| c.is_ascii_alphanumeric() || *c == b'-' || *c == b'_'),
        _ => false,
    }
}

/// Whether skipped bytes were only blank lines and other headers (not worth a log line).
fn harmless(sample: &[u8], skipped: u64) -> bool {
    if skipped > sample.len() as u64 {
        return false;
    }
    let mut lines = sample.split(|&c| c == b'\n').peekable();
    while let Some(line) = lines.next() {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        let last = lines.peek().is_none();
        let blank = line.iter().all(|c| c.is_ascii_whitespace());
        // The last piece has no line break yet: it is the start of the header line.
        if !(blank || is_header(line) || last && line.is_empty()) {
            return false;
        }
    }
    true
}

/// `64 MiB`, `512 bytes`.
pub fn size(n: usize) -> String {
    if n >= 1 << 20 && n & ((1 << 20) - 1) == 0 {
        format!("{} MiB", n >> 20)
    } else if n >= 1 << 10 && n & ((1 << 10) - 1) == 0 {
        format!("{} KiB", n >> 10)
    } else {
        format!("{n} bytes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn events(input: &[u8], limit: usize) -> Vec<Event> {
        let mut r = FrameReader::with_limit(input, limit);
        let mut out = Vec::new();
        loop {
            let e = r.next_event().unwrap();
            let end = matches!(e, Event::End { .. });
            out.push(e);
            if end {
                return out;
            }
        }
    }

    fn body(s: &str) -> Event {
        Event::Body(s.as_bytes().to_vec())
    }

    #[test]
    fn well_formed_messages() {
        let e = events(
            b"Content-Length: 2\r\n\r\n{}content-length:3\r\nContent-Type: x\r\n\r\n[1]",
            100,
        );
        assert_eq!(e, vec![body("{}"), body("[1]"), Event::End { why: None }]);
    }

    #[test]
    fn extra_headers_before_the_length_are_not_junk() {
        let e = events(b"Content-Type: a\r\nContent-Length: 2\r\n\r\n{}", 100);
        assert_eq!(e, vec![body("{}"), Event::End { why: None }]);
    }

    #[test]
    fn junk_is_skipped_up_to_the_next_header() {
        let e = events(b"xyz\r\nContent-Length: 2\r\n\r\n{}", 100);
        assert_eq!(
            e,
            vec![
                Event::Skipped { bytes: 5 },
                body("{}"),
                Event::End { why: None }
            ]
        );
    }

    #[test]
    fn a_short_length_leaves_junk_that_is_skipped() {
        let e = events(
            b"Content-Length: 1\r\n\r\n{}Content-Length: 2\r\n\r\n{}",
            100,
        );
        assert_eq!(
            e,
            vec![
                body("{"),
                Event::Skipped { bytes: 1 },
                body("{}"),
                Event::End { why: None }
            ]
        );
    }

    #[test]
    fn a_long_length_stops_at_the_next_header() {
        let e = events(
            b"Content-Length: 50\r\n\r\n{}Content-Length: 2\r\n\r\n{}",
            100,
        );
        assert!(
            matches!(&e[0], Event::Bad { reply: true, body: Some(b), .. } if b == b"{}"),
            "{e:?}"
        );
        assert_eq!(e[1..], [body("{}"), Event::End { why: None }]);
    }

    #[test]
    fn a_header_inside_a_json_string_is_body() {
        let text = br#"{"a":"Content-Length: 2\r\n"}"#;
        let mut input = format!("Content-Length: {}\r\n\r\n", text.len()).into_bytes();
        input.extend_from_slice(text);
        assert_eq!(
            events(&input, 100),
            vec![Event::Body(text.to_vec()), Event::End { why: None }]
        );
    }

    #[test]
    fn an_oversized_body_is_discarded_and_the_next_message_read() {
        let mut input = b"Content-Length: 300\r\n\r\n".to_vec();
        input.extend(std::iter::repeat_n(b'x', 300));
        input.extend_from_slice(b"Content-Length: 2\r\n\r\n{}");
        let e = events(&input, 100);
        assert!(
            matches!(&e[0], Event::Bad { reply: true, body: None, why } if why.contains("over the 100 bytes limit")),
            "{e:?}"
        );
        assert_eq!(e[1..], [body("{}"), Event::End { why: None }]);
    }

    #[test]
    fn a_huge_length_then_the_end_costs_nothing() {
        let e = events(
            b"Content-Length: 99999999999999999999999\r\n\r\n{",
            MAX_MESSAGE,
        );
        assert!(
            matches!(&e[..], [Event::End { why: Some(w) }] if w.contains("1 bytes into")),
            "{e:?}"
        );
    }

    #[test]
    fn a_huge_length_then_a_message() {
        let e = events(
            b"Content-Length: 99999999999999\r\n\r\nContent-Length: 2\r\n\r\n{}",
            MAX_MESSAGE,
        );
        assert!(matches!(&e[0], Event::Bad { reply: true, .. }), "{e:?}");
        assert_eq!(e[1..], [body("{}"), Event::End { why: None }]);
    }

    #[test]
    fn malformed_headers() {
        let e = events(
            b"Content-Length: 2\r\nnonsense\r\n\r\n{}Content-Length: 2\r\n\r\n{}",
            100,
        );
        assert!(matches!(&e[0], Event::Bad { reply: false, .. }), "{e:?}");
        assert_eq!(
            e[1..],
            [
                Event::Skipped { bytes: 14 },
                body("{}"),
                Event::End { why: None }
            ]
        );
        // A lost empty line: the malformed line holds the next header, which survives.
        let e = events(b"Content-Length: 2\r\n\r{}Content-Length: 2\r\n\r\n{}", 100);
        assert!(matches!(&e[0], Event::Bad { reply: false, .. }), "{e:?}");
        assert_eq!(
            e[1..],
            [
                Event::Skipped { bytes: 3 },
                body("{}"),
                Event::End { why: None }
            ]
        );
        // A second, valid length wins; other headers are ignored.
        let e = events(
            b"Content-Length: 9\r\nContent-Length: 2\r\nX-A: b\r\n\r\n{}",
            100,
        );
        assert_eq!(e, vec![body("{}"), Event::End { why: None }]);
        let long = [b"Content-Length: 2\r\nX: ".as_slice(), &[b'a'; 9000]].concat();
        assert!(matches!(
            &events(&long, 100)[0],
            Event::Bad { reply: false, .. }
        ));
        let e = events(b"Content-Length: 2\r\n", 100);
        assert!(matches!(&e[..], [Event::End { why: Some(_) }]), "{e:?}");
    }

    #[test]
    fn junk_without_a_header_is_reported_at_the_end() {
        let e = events(b"Content-Length: x\r\n\r\n{}", 100);
        assert_eq!(
            e,
            vec![Event::Skipped { bytes: 23 }, Event::End { why: None }]
        );
        assert_eq!(events(b"\r\n\r\n", 100), vec![Event::End { why: None }]);
    }

    #[test]
    fn a_header_split_across_reads() {
        // One byte per read: every look-ahead crosses a read boundary.
        struct Trickle<'a>(&'a [u8]);
        impl Read for Trickle<'_> {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                if self.0.is_empty() || buf.is_empty() {
                    return Ok(0);
                }
                buf[0] = self.0[0];
                self.0 = &self.0[1..];
                Ok(1)
            }
        }
        let input = b"jContent-Length: 5\r\n\r\n{\"a\"}Content-Length: 2\r\n\r\n{}";
        let mut r = FrameReader::with_limit(Trickle(input), 100);
        assert_eq!(r.next_event().unwrap(), Event::Skipped { bytes: 1 });
        assert_eq!(r.next_event().unwrap(), body("{\"a\"}"));
        assert_eq!(r.next_event().unwrap(), body("{}"));
        assert_eq!(r.next_event().unwrap(), Event::End { why: None });
    }
}
