//! GPX reading shared by the elevation-profile and the track readers: the `gpx` crate parses,
//! and this module says where in the file a problem is (the line and the point), which the
//! crate's own errors do not ("error while casting to f64").
//!
//! The crate's XML reader takes the bytes one at a time, so the number of bytes it had taken
//! when it failed is the place of the failure (give or take the one XML event it looks ahead);
//! the point it was reading is the last `<trkpt`, `<rtept` or `<wpt` start tag before that
//! place that is not yet closed. A scan of the start tags (outside comments) also gives the
//! line of every point, for the checks made after parsing (a point without an elevation or a
//! time, a non-finite value).

use super::sniff::{lead, looks_like_xml};
use super::table::input_error;
use crate::Result;
use std::path::Path;

/// Where the points of a GPX document start: the line of every track point and route point.
#[derive(Debug, Default)]
pub(crate) struct PointLines {
    track: Vec<usize>,
    route: Vec<usize>,
}

impl PointLines {
    /// The line of track point `k` (0-based), if the scan found as many track points as the
    /// parser (`parsed`); otherwise (an unusual file the scan misreads) no line.
    pub(crate) fn track(&self, k: usize, parsed: usize) -> Option<usize> {
        (self.track.len() == parsed).then(|| self.track.get(k).copied())?
    }

    /// The line of route point `k` (0-based), as [`PointLines::track`].
    pub(crate) fn route(&self, k: usize, parsed: usize) -> Option<usize> {
        (self.route.len() == parsed).then(|| self.route.get(k).copied())?
    }
}

/// The kind of a point element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Track,
    Route,
    Waypoint,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Track => "track point",
            Kind::Route => "route point",
            Kind::Waypoint => "waypoint",
        }
    }
}

/// One point element's start (`<trkpt`) or end (`</trkpt`), at a byte offset.
#[derive(Debug, Clone, Copy)]
struct Tag {
    offset: usize,
    kind: Kind,
    start: bool,
}

/// The point tags of `bytes`, outside comments, in order.
fn scan(bytes: &[u8]) -> Vec<Tag> {
    const NAMES: [(&[u8], Kind); 3] = [
        (b"trkpt", Kind::Track),
        (b"rtept", Kind::Route),
        (b"wpt", Kind::Waypoint),
    ];
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &bytes[i + 1..];
        if rest.starts_with(b"!--") {
            i = find(bytes, i + 4, b"-->").map_or(bytes.len(), |e| e + 3);
            continue;
        }
        let (start, name_at) = match rest.first() {
            Some(b'/') => (false, &rest[1..]),
            _ => (true, rest),
        };
        for (name, kind) in NAMES {
            let ends = name_at
                .get(name.len())
                .is_none_or(|c| c.is_ascii_whitespace() || matches!(c, b'>' | b'/'));
            if name_at.starts_with(name) && ends {
                out.push(Tag {
                    offset: i,
                    kind,
                    start,
                });
            }
        }
        i += 1;
    }
    out
}

/// The first position of `needle` in `bytes` at or after `from`.
fn find(bytes: &[u8], from: usize, needle: &[u8]) -> Option<usize> {
    bytes
        .get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|p| p + from)
}

/// The 1-based line of byte `offset`.
fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset.min(bytes.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// A reader that counts the bytes taken from it.
struct Counting<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl std::io::Read for Counting<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = buf.len().min(self.bytes.len() - self.pos);
        buf[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

/// What a `gpx` crate error means, in words that point at the fix.
fn explain(e: &gpx::errors::GpxError) -> String {
    use gpx::errors::GpxError as G;
    match e {
        G::ParseFloatError(_) => {
            "a number (lat, lon or ele) that is not a number (a decimal point is expected)".into()
        }
        G::Iso8601Error(_) => "a time that is not ISO 8601 (2026-01-01T12:00:00Z)".into(),
        G::XmlParseError(x) => format!("not well-formed XML: {x}"),
        other => other.to_string(),
    }
}

/// Parses GPX `bytes`; `file` names it in errors, which give the line and, inside a point,
/// which point (`track point 3`).
pub(crate) fn parse(bytes: &[u8], file: &Path) -> Result<(gpx::Gpx, PointLines)> {
    let tags = scan(bytes);
    let skip = lead(bytes);
    let mut reader = Counting { bytes, pos: skip };
    match gpx::read(&mut reader) {
        Ok(g) => {
            let mut lines = PointLines::default();
            for t in tags.iter().filter(|t| t.start) {
                let line = line_of(bytes, t.offset);
                match t.kind {
                    Kind::Track => lines.track.push(line),
                    Kind::Route => lines.route.push(line),
                    Kind::Waypoint => {}
                }
            }
            Ok((g, lines))
        }
        Err(e) => {
            let at = reader.pos;
            // The point being read: the last point start before `at` not closed before `at`.
            let open = tags
                .iter()
                .take_while(|t| t.offset < at)
                .fold(None, |open, t| {
                    if t.start {
                        Some(*t)
                    } else {
                        open.filter(|o: &Tag| o.kind != t.kind)
                    }
                });
            let (line, place) = match open {
                Some(t) => {
                    let index = tags
                        .iter()
                        .filter(|u| u.start && u.kind == t.kind && u.offset <= t.offset)
                        .count();
                    (
                        line_of(bytes, t.offset),
                        format!(" in {} {index}", t.kind.name()),
                    )
                }
                None => (line_of(bytes, at.saturating_sub(1)), String::new()),
            };
            let hint = if looks_like_xml(bytes) {
                ""
            } else {
                " (the file does not start like GPX, `<?xml` or `<gpx`: is it a CSV?)"
            };
            Err(input_error(
                file,
                Some(line),
                format!("not valid GPX{place}: {}{hint}", explain(&e)),
            ))
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn doc(points: &[&str]) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"t\">\n<trk><trkseg>\n",
        );
        for p in points {
            s.push_str(p);
            s.push('\n');
        }
        s.push_str("</trkseg></trk>\n</gpx>\n");
        s
    }

    const GOOD: &str = "<trkpt lat=\"0\" lon=\"0\"><ele>1</ele></trkpt>";

    #[test]
    fn errors_name_the_line_and_the_point() {
        let text = doc(&[
            GOOD,
            GOOD,
            "<trkpt lat=\"abc\" lon=\"0\"><ele>1</ele></trkpt>",
        ]);
        let e = parse(text.as_bytes(), Path::new("t.gpx"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.gpx:6") && e.contains("track point 3"), "{e}");
        // a bad elevation on its own line
        let text = doc(&[
            GOOD,
            "<trkpt lat=\"0\" lon=\"1\">\n  <ele>1,5</ele>\n</trkpt>",
        ]);
        let e = parse(text.as_bytes(), Path::new("t.gpx"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.gpx:5") && e.contains("track point 2"), "{e}");
        assert!(e.contains("decimal point"), "{e}");
        // latitude out of range, the crate's bound named
        let text = doc(&[GOOD, GOOD, GOOD, "<trkpt lat=\"91\" lon=\"0\"></trkpt>"]);
        let e = parse(text.as_bytes(), Path::new("t.gpx"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.gpx:7") && e.contains("track point 4") && e.contains("91"),
            "{e}"
        );
        // a bad time
        let text = doc(&["<trkpt lat=\"0\" lon=\"0\"><time>yesterday</time></trkpt>"]);
        let e = parse(text.as_bytes(), Path::new("t.gpx"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("track point 1") && e.contains("ISO 8601"), "{e}");
    }

    #[test]
    fn point_lines_skip_comments() {
        let text = doc(&["<!-- <trkpt lat=\"5\" lon=\"5\"></trkpt> -->", GOOD, GOOD]);
        let (g, lines) = parse(text.as_bytes(), Path::new("t.gpx")).unwrap();
        let n = g.tracks[0].segments[0].points.len();
        assert_eq!(n, 2);
        assert_eq!(lines.track(0, n), Some(5));
        assert_eq!(lines.track(1, n), Some(6));
        assert_eq!(lines.track(0, 3), None);
    }

    #[test]
    fn xml_is_recognised() {
        assert!(looks_like_xml(
            b"\xEF\xBB\xBF  <?xml version=\"1.0\"?><gpx/>"
        ));
        assert!(looks_like_xml(b"\n<GPX version=\"1.1\">"));
        assert!(!looks_like_xml(b"distance_m,elevation_m\n0,1\n"));
        assert!(!looks_like_xml(b""));
        let e = parse(b"distance_m,elevation_m\n0,1\n", Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is it a CSV"), "{e}");
    }
}
