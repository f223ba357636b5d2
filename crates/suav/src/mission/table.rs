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

/// Reads a whole file as UTF-8 text, mapping failures to [`Error::Input`].
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes =
        std::fs::read(path).map_err(|e| input_error(path, None, format!("cannot read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| input_error(path, None, format!("not UTF-8 text: {e}")))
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
        let headers: Vec<String> = rdr
            .headers()
            .map_err(|e| input_error(file, Some(1), format!("cannot read the header: {e}")))?
            .iter()
            .map(|h| h.trim().to_ascii_lowercase())
            .collect();
        let mut records = Vec::new();
        for rec in rdr.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                input_error(file, line, format!("malformed CSV record: {e}"))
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
        self.headers.join(",")
    }

    /// The numbers of column `col` (named `name` in errors), each with its line.
    pub(crate) fn column(&self, col: usize, name: &str) -> Result<Vec<(usize, f64)>> {
        self.records
            .iter()
            .map(|(line, rec)| {
                let field = rec.get(col).unwrap_or("");
                let v: f64 = field.parse().map_err(|_| {
                    input_error(
                        &self.file,
                        Some(*line),
                        format!("field `{name}` = {field:?} is not a number"),
                    )
                })?;
                if !v.is_finite() {
                    return Err(input_error(
                        &self.file,
                        Some(*line),
                        format!("field `{name}` = {field:?} is not a finite number"),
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
                        format!("field `{name}` = {field:?} is not a number or NaN"),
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
