//! Telling a file's kind by its first bytes: XML (a GPX file) or not. A leaf below the CSV
//! tables and the GPX reader, which both ask.

/// Whether `bytes` look like XML (a GPX file): after an optional UTF-8 byte-order mark and
/// white space, `<?xml` or `<gpx`.
pub(crate) fn looks_like_xml(bytes: &[u8]) -> bool {
    let b = &bytes[lead(bytes)..];
    let lower: Vec<u8> = b.iter().take(5).map(u8::to_ascii_lowercase).collect();
    lower.starts_with(b"<?xml") || lower.starts_with(b"<gpx")
}

/// The length of what precedes the document: a UTF-8 byte-order mark and white space (which
/// the XML reader refuses before the declaration; an editor or a concatenation leaves them).
pub(crate) fn lead(bytes: &[u8]) -> usize {
    let bom = if bytes.starts_with(b"\xEF\xBB\xBF") {
        3
    } else {
        0
    };
    bom + bytes[bom..]
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(bytes.len() - bom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_is_recognised_after_a_byte_order_mark_and_white_space() {
        assert!(looks_like_xml(
            b"\xEF\xBB\xBF  <?xml version=\"1.0\"?><gpx/>"
        ));
        assert!(looks_like_xml(b"\n<GPX version=\"1.1\">"));
        assert!(!looks_like_xml(b"distance_m,elevation_m\n0,1\n"));
        assert!(!looks_like_xml(b""));
        assert_eq!(lead(b"\xEF\xBB\xBF \n<gpx"), 5);
        assert_eq!(lead(b"   "), 3);
    }
}
