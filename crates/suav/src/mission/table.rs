//! A small CSV reader shared by the speed-trace and elevation-profile readers: named columns,
//! numbers checked to be finite, and every error naming the file, the line and the reason.

use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// A parsed CSV table: trimmed lower-case headers and the raw records with their line numbers.
pub(crate) struct Table {
    file: PathBuf,
    headers: Vec<String>,
    records: Vec<(usize, csv::StringRecord)>,
}

pub(crate) fn input_error(file: &Path, line: Option<usize>, reason: impl Into<String>) -> Error {
    Error::Input {
        file: file.to_path_buf(),
        line,
        reason: reason.into(),
    }
}

/// The largest mission data file read (a speed trace, an elevation profile, a power trace, a
/// GPX file, `mission.csv`) \[bytes\]: 1 GiB, several times what
/// [`super::MissionConfig::max_samples`] samples take as text. A larger file (or a device such
/// as `/dev/zero`) is refused after reading that much.
pub const MAX_DATA_FILE_BYTES: u64 = 1 << 30;

/// Reads a whole file, at most [`MAX_DATA_FILE_BYTES`], mapping failures to [`Error::Input`].
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let file = std::fs::File::open(path)
        .map_err(|e| input_error(path, None, format!("cannot read: {e}")))?;
    read_capped(file, path)
}

/// Why [`read_limited_text`] stopped.
#[derive(Debug)]
pub(crate) enum Stop {
    /// More than the limit.
    TooLarge,
    /// A NUL byte at this offset: binary data, not text.
    Nul(usize),
    /// The reader failed.
    Io(std::io::Error),
}

/// Reads `reader` to its end, in chunks, stopping at more than `limit` bytes or at the first
/// NUL byte (no text format of the tool holds one; `/dev/zero` stops at once).
pub(crate) fn read_limited_text<R: std::io::Read>(
    mut reader: R,
    limit: u64,
) -> std::result::Result<Vec<u8>, Stop> {
    let mut bytes = Vec::new();
    let mut chunk = vec![0u8; 64 * 1024];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => return Ok(bytes),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Stop::Io(e)),
        };
        if let Some(k) = chunk[..n].iter().position(|&b| b == 0) {
            return Err(Stop::Nul(bytes.len() + k));
        }
        bytes.extend_from_slice(&chunk[..n]);
        if bytes.len() as u64 > limit {
            return Err(Stop::TooLarge);
        }
    }
}

/// Reads `reader` to its end, at most [`MAX_DATA_FILE_BYTES`], refusing binary data; `file`
/// names it in errors.
pub(crate) fn read_capped<R: std::io::Read>(reader: R, file: &Path) -> Result<Vec<u8>> {
    read_limited_text(reader, MAX_DATA_FILE_BYTES).map_err(|stop| {
        let reason = match stop {
            Stop::TooLarge => format!(
                "larger than the {} MiB a mission data file may have (reading stopped there)",
                MAX_DATA_FILE_BYTES >> 20
            ),
            Stop::Nul(at) => {
                format!("binary data (a NUL byte at offset {at}), not a text file (CSV or GPX)")
            }
            Stop::Io(e) => format!("cannot read: {e}"),
        };
        input_error(file, None, reason)
    })
}

/// Reads a whole file as UTF-8 text (at most [`MAX_DATA_FILE_BYTES`]), mapping failures to
/// [`Error::Input`].
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| input_error(path, None, format!("not UTF-8 text: {e}")))
}

/// `field`, cut to 80 characters for a message.
fn excerpt(field: &str) -> String {
    crate::error::truncate_lines(field, 80)
}

/// Whether `field` is a number written with a decimal comma (`15,5`, `-0,25`).
fn decimal_comma(field: &str) -> bool {
    let f = field.trim().trim_start_matches(['-', '+']);
    match f.split_once(',') {
        Some((a, b)) => {
            !a.is_empty()
                && !b.is_empty()
                && a.bytes().all(|c| c.is_ascii_digit())
                && b.bytes().all(|c| c.is_ascii_digit())
        }
        None => false,
    }
}

/// Whether a line holds a number with a decimal comma, as `digit,digit` inside a field of
/// a line split on `delimiter`.
fn has_decimal_commas(line: &str, delimiter: char) -> bool {
    line.split(delimiter).any(decimal_comma)
}

/// A hint for a line that does not split into the expected columns: the delimiter it seems
/// to use (`;`, a tab) and decimal commas; empty when nothing stands out.
pub(crate) fn delimiter_hint(line: &str) -> String {
    delimiter_hint_with(line, line)
}

/// [`delimiter_hint`] with the delimiter seen in `line` and the decimal commas looked for in
/// `data` (a header's hint looks at the first data line).
fn delimiter_hint_with(line: &str, data: &str) -> String {
    let (name, delim) = if line.contains(';') {
        ("semicolon", ';')
    } else if line.contains('\t') {
        ("tab", '\t')
    } else {
        return String::new();
    };
    let commas = if has_decimal_commas(data, delim) {
        " with decimal commas; expected comma-separated columns and decimal points"
    } else {
        "; expected comma"
    };
    format!(" (looks {name}-delimited{commas})")
}

impl Table {
    /// Parses `text`; `file` names it in errors.
    pub(crate) fn parse(text: &str, file: &Path) -> Result<Self> {
        if text.trim().is_empty() {
            return Err(input_error(file, None, "the file is empty"));
        }
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        if super::sniff::looks_like_xml(text.as_bytes()) {
            return Err(input_error(
                file,
                Some(1),
                "looks like XML (a GPX file?), not CSV: an elevation profile may be GPX, and a \
                 GPX track with times is a source of its own (kind = \"gpx_track\")",
            ));
        }
        let headers: Vec<String> = rdr
            .headers()
            .map_err(|e| input_error(file, Some(1), format!("cannot read the header: {e}")))?
            .iter()
            .map(|h| h.trim().to_ascii_lowercase())
            .collect();
        if let [only] = headers.as_slice() {
            let first_data = text
                .lines()
                .skip(1)
                .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
                .unwrap_or("");
            let hint = delimiter_hint_with(only, first_data);
            if !hint.is_empty() {
                return Err(input_error(
                    file,
                    Some(1),
                    format!("the header `{}` is one column{hint}", excerpt(only)),
                ));
            }
        }
        let mut records = Vec::new();
        for rec in rdr.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                let text_line = line
                    .and_then(|l| text.lines().nth(l.saturating_sub(1)))
                    .unwrap_or("");
                let mut hint = delimiter_hint(text_line);
                let more_fields = text_line.split(',').count() > headers.len();
                let digit_comma_digit = text_line
                    .as_bytes()
                    .windows(3)
                    .any(|w| w[0].is_ascii_digit() && w[1] == b',' && w[2].is_ascii_digit());
                if hint.is_empty() && more_fields && digit_comma_digit {
                    hint = " (decimal commas? expected a decimal point: 15.5, not 15,5)".into();
                }
                input_error(file, line, format!("malformed CSV record: {e}{hint}"))
            })?;
            let line = rec.position().map_or(0, |p| p.line() as usize);
            if rec.iter().all(|f| f.is_empty()) {
                continue;
            }
            records.push((line, rec));
        }
        if records.is_empty() {
            return Err(input_error(
                file,
                None,
                "the file has a header but no data rows",
            ));
        }
        Ok(Self {
            file: file.to_path_buf(),
            headers,
            records,
        })
    }

    /// The index of the first header among `names`, if any.
    pub(crate) fn find(&self, names: &[&str]) -> Option<(usize, String)> {
        names.iter().find_map(|n| {
            self.headers
                .iter()
                .position(|h| h == n)
                .map(|i| (i, (*n).to_string()))
        })
    }

    /// The header line, for error messages.
    pub(crate) fn headers(&self) -> String {
        crate::error::truncate_lines(&self.headers.join(","), 200)
    }

    /// The numbers of column `col` (named `name` in errors), each with its line.
    pub(crate) fn column(&self, col: usize, name: &str) -> Result<Vec<(usize, f64)>> {
        self.records
            .iter()
            .map(|(line, rec)| {
                let field = rec.get(col).unwrap_or("");
                let v: f64 = field.parse().map_err(|_| {
                    let hint = if decimal_comma(field) {
                        " (a decimal comma? expected a decimal point)".to_string()
                    } else {
                        delimiter_hint(field)
                    };
                    input_error(
                        &self.file,
                        Some(*line),
                        format!(
                            "field `{name}` = {:?} is not a number{hint}",
                            excerpt(field)
                        ),
                    )
                })?;
                if !v.is_finite() {
                    return Err(input_error(
                        &self.file,
                        Some(*line),
                        format!(
                            "field `{name}` = {:?} is not a finite number",
                            excerpt(field)
                        ),
                    ));
                }
                Ok((*line, v))
            })
            .collect()
    }

    /// The numbers of column `col` where `NaN` is allowed (a quantity a source does not give);
    /// infinities and text are refused like in [`Table::column`].
    pub(crate) fn column_or_nan(&self, col: usize, name: &str) -> Result<Vec<f64>> {
        self.records
            .iter()
            .map(|(line, rec)| {
                let field = rec.get(col).unwrap_or("");
                match field.parse::<f64>() {
                    Ok(v) if v.is_finite() || v.is_nan() => Ok(v),
                    _ => Err(input_error(
                        &self.file,
                        Some(*line),
                        format!(
                            "field `{name}` = {:?} is not a number or NaN",
                            excerpt(field)
                        ),
                    )),
                }
            })
            .collect()
    }

    /// The file name.
    pub(crate) fn file(&self) -> &Path {
        &self.file
    }
}

/// Checks that `xs` increases strictly, naming the first offending line.
pub(crate) fn check_increasing(file: &Path, name: &str, xs: &[(usize, f64)]) -> Result<()> {
    for w in xs.windows(2) {
        if w[1].1 <= w[0].1 {
            return Err(input_error(
                file,
                Some(w[1].0),
                format!(
                    "`{name}` does not increase: {} after {} (line {})",
                    w[1].1, w[0].1, w[0].0
                ),
            ));
        }
    }
    Ok(())
}
