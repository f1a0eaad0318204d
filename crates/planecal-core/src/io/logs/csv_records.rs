//! The records of a planecal CSV log, streamed from any reader with the `csv` crate.
//!
//! A log is read one line at a time and never held whole: [`Lines`] hands each data line to the
//! `csv` parser and keeps blank lines and `#` comments (the `# units:` declaration among them) to
//! itself, noting the file line of every data line it passes on. A record must lie on one line —
//! a quoted field may hold commas and `""`, not a line break: a log holds one reading per line, and
//! an unclosed quote would otherwise swallow the rest of the file without a word. So the n-th
//! record is the n-th data line, and its line in the file is known exactly.

use std::collections::VecDeque;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

use super::{LogUnits, parse_units};
use super::{echo, input_err};
use crate::error::{Error, Result};

/// UTF-8 byte-order mark, which some spreadsheet programs write at the start of a CSV file.
const BOM: &[u8] = b"\xef\xbb\xbf";

/// A `Read` of the log's data lines, without comments and blank lines.
struct Lines<R> {
    inner: R,
    path: PathBuf,
    line: Vec<u8>,
    pos: usize,
    line_no: usize,
    /// File lines of the data lines passed on and not yet taken by [`Records`] (the parser
    /// reads ahead).
    data_lines: VecDeque<usize>,
    /// Whether a data line (the header first) has been passed on.
    data_seen: bool,
    units: Option<LogUnits>,
    /// The located error behind the `io::Error` last returned to the parser.
    error: Option<Error>,
}

impl<R: BufRead> Lines<R> {
    /// Reads the next line into `self.line`: `Ok(Some(true))` data, `Some(false)` a comment or
    /// blank line (dropped), `None` the end of the file.
    fn next_line(&mut self) -> Result<Option<bool>> {
        self.line.clear();
        self.pos = 0;
        let n = self
            .inner
            .read_until(b'\n', &mut self.line)
            .map_err(|source| Error::Io { path: self.path.clone(), source })?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        if self.line_no == 1 && self.line.starts_with(BOM) {
            self.line.drain(..BOM.len());
        }
        let text = std::str::from_utf8(&self.line).map_err(|e| {
            input_err(
                &self.path,
                self.line_no,
                "text",
                format!("not UTF-8 text (byte {} of the line); save the log as UTF-8", e.valid_up_to() + 1),
            )
        })?;
        let trimmed = text.trim();
        if let Some(comment) = trimmed.strip_prefix('#') {
            let c = comment.trim_start();
            if let Some(spec) = c.strip_prefix("units:").or_else(|| c.strip_prefix("units :")) {
                if self.data_seen {
                    return Err(input_err(
                        &self.path,
                        self.line_no,
                        "units",
                        "the units must be declared before the header",
                    ));
                }
                if let Some(prev) = self.units {
                    return Err(input_err(
                        &self.path,
                        self.line_no,
                        "units",
                        format!("units declared twice (first on line {})", prev.line),
                    ));
                }
                self.units = Some(parse_units(&self.path, self.line_no, spec)?);
            }
            return Ok(Some(false));
        }
        if trimmed.is_empty() {
            return Ok(Some(false));
        }
        self.data_seen = true;
        self.data_lines.push_back(self.line_no);
        if !self.line.ends_with(b"\n") {
            // The last line: a terminator lets an unclosed quote show as a line break.
            self.line.push(b'\n');
        }
        Ok(Some(true))
    }
}

impl<R: BufRead> Read for Lines<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        // One line per call: the parser then never sees a line before the lines above it were
        // checked, so errors come in file order.
        while self.pos >= self.line.len() {
            match self.next_line() {
                Ok(Some(true)) => {}
                Ok(Some(false)) => self.line.clear(),
                Ok(None) => return Ok(0),
                Err(e) => {
                    self.error = Some(e);
                    return Err(std::io::Error::other("a located input error"));
                }
            }
        }
        let n = buf.len().min(self.line.len() - self.pos);
        buf[..n].copy_from_slice(&self.line[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

/// The header and then the rows of a log, one record at a time.
pub(crate) struct Records<R> {
    path: PathBuf,
    reader: csv::Reader<Lines<R>>,
    record: csv::StringRecord,
    /// Column names, trimmed.
    pub header: Vec<String>,
    /// Line of the header (0 when the file has none yet, i.e. never after [`Records::new`]).
    pub header_line: usize,
    /// The units declared before the header.
    pub units: LogUnits,
}

impl<R: BufRead> Records<R> {
    /// Reads up to and including the header; `path` names the log in errors.
    pub(crate) fn new(source: R, path: &Path) -> Result<Self> {
        let lines = Lines {
            inner: source,
            path: path.to_path_buf(),
            line: Vec::new(),
            pos: 0,
            line_no: 0,
            data_lines: VecDeque::new(),
            data_seen: false,
            units: None,
            error: None,
        };
        let reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(lines);
        let mut records = Records {
            path: path.to_path_buf(),
            reader,
            record: csv::StringRecord::new(),
            header: vec![],
            header_line: 0,
            units: LogUnits::default(),
        };
        let Some(line) = records.advance()? else {
            return Err(input_err(path, 0, "header", "the file has no header line (and no data)"));
        };
        let header: Vec<String> = records.record.iter().map(|f| f.trim().to_string()).collect();
        for (k, f) in header.iter().enumerate() {
            if f.is_empty() {
                return Err(input_err(path, line, format!("column {}", k + 1), "the header has an empty column name"));
            }
            if header[..k].contains(f) {
                return Err(input_err(path, line, echo(f), "the column appears twice in the header"));
            }
        }
        records.header = header;
        records.header_line = line;
        records.units = records.reader.get_ref().units.unwrap_or_default();
        Ok(records)
    }

    /// The next row and its line, `None` at the end of the file. Fields are as in the file:
    /// callers trim them (trimming here would hide the line break of an unclosed last quote).
    pub(crate) fn next_row(&mut self) -> Result<Option<(usize, &csv::StringRecord)>> {
        Ok(self.advance()?.map(|line| (line, &self.record)))
    }

    fn advance(&mut self) -> Result<Option<usize>> {
        match self.reader.read_record(&mut self.record) {
            Ok(true) => {}
            Ok(false) => return Ok(None),
            Err(e) => {
                if let Some(located) = self.reader.get_mut().error.take() {
                    return Err(located);
                }
                let line = e.position().map_or(0, |p| p.line() as usize);
                return Err(input_err(&self.path, line, "row", format!("cannot read the CSV: {e}")));
            }
        }
        let line = self.reader.get_mut().data_lines.pop_front().unwrap_or(0);
        if self.record.iter().any(|f| f.contains(['\n', '\r'])) {
            return Err(input_err(&self.path, line, "row", "a quoted field is not closed on its line"));
        }
        Ok(Some(line))
    }
}
