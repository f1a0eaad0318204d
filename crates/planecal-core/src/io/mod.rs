//! Files, one module per format: URDF import and export ([`urdf`]: roxmltree and urdf-rs), the
//! planecal model file in TOML or JSON ([`model_file`]), recorded logs in CSV ([`logs`]: touch,
//! point and target logs, and the data set they make with a planes file), the planes file with
//! its gauge blocks ([`planes`]), joint conventions ([`conventions`]), ROS 2 recordings ([`rosbag`]: MCAP and sqlite3 bags),
//! touch programs ([`touch_program`]), and all-or-nothing output (`atomic`: [`write_atomic`], which every writer
//! of the crate uses, and [`write_all_atomic`] for a set of files written as one).

mod atomic;
pub mod conventions;
pub(crate) mod exact;
pub mod logs;
pub use logs::*;
pub mod model_file;
pub mod planes;
pub use planes::*;
pub mod rosbag;
pub mod touch_program;
pub mod urdf;

pub use atomic::{same_file, write_all_atomic, write_atomic};
pub use model_file::{
    ModelFormat, load_model_file, model_from_json_str, model_from_toml_str, model_to_json_string,
    model_to_json_string_with_run_id, model_to_toml_string, save_model_file,
};
pub use touch_program::{ProgramUnits, TouchProgram, read_touch_program, touch_program_to_string, write_touch_program};
pub use urdf::{TOOL_LINK, export_urdf, export_urdf_file, load_urdf, rotation_to_rpy, rpy_to_rotation, urdf_from_str};

use std::fs;
use std::path::Path;

use crate::error::{Error, Result};

/// Reads a whole text file, mapping failures to [`Error::Io`]; text that is not UTF-8 is an
/// [`Error::Input`] at the line of the first bad byte (a bare "invalid UTF-8" leaves the user to
/// search the file).
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..good].iter().filter(|&&b| b == b'\n').count() + 1;
        let column = good - bytes[..good].iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1) + 1;
        input_err(path, line, "text", format!("not UTF-8 text (byte {column} of the line); save the file as UTF-8"))
    })
}

/// An [`Error::Input`]: the file, the 1-based line (0 when unknown), the field and the message.
pub(crate) fn input_err(path: &Path, line: usize, field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Input { path: path.to_path_buf(), line, field: field.into(), message: message.into() }
}

/// Longest piece of the user's input (in characters) quoted back in a message: enough to
/// recognise a value, short enough that a corrupt megabyte-long field does not flood the terminal.
pub(crate) const ECHO_CHARS: usize = 40;

/// Longest message of a library (urdf-rs, toml) passed on to the user, in characters: such
/// messages can quote the offending input whole.
pub(crate) const MESSAGE_CHARS: usize = 200;

/// Shortest joint axis (m, or any unit: only the direction is used) that is not read as a
/// zero vector: far below any written axis (unit or `2 0 0`), far above what rounding leaves of
/// a zero one.
pub(crate) const MIN_AXIS_LENGTH: f64 = 1e-9;

/// `s` for quoting in a message: cut to [`ECHO_CHARS`] characters, with its full size said.
pub(crate) fn echo(s: &str) -> String {
    cut(s, ECHO_CHARS)
}

/// `s` cut to `max` characters, with its full size said when cut.
pub(crate) fn cut(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        None => s.to_string(),
        Some((at, _)) => format!("{}… ({} bytes)", &s[..at], s.len()),
    }
}

/// The line starts of a text, for the 1-based line of any byte offset in O(log lines): a loader
/// that locates every element with [`line_of_offset`] would scan the text once per element.
pub(crate) struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    pub(crate) fn new(text: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.bytes().enumerate().filter(|&(_, b)| b == b'\n').map(|(i, _)| i + 1))
            .collect();
        LineIndex { starts }
    }

    /// 1-based line of byte `offset` (clamped to the text); the same as [`line_of_offset`].
    pub(crate) fn line(&self, offset: usize) -> usize {
        self.starts.partition_point(|&s| s <= offset)
    }
}

/// 1-based line of byte offset `offset` in `text` (clamped to the text).
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    text[..end].bytes().filter(|&b| b == b'\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echo_cuts_long_input_at_a_character() {
        assert_eq!(echo("12.5"), "12.5");
        let long = "é".repeat(1000);
        let e = echo(&long);
        assert!(e.starts_with(&"é".repeat(ECHO_CHARS)) && e.ends_with("… (2000 bytes)"), "{e}");
    }

    #[test]
    fn lines_of_offsets() {
        let t = "a\nbc\nd";
        assert_eq!(line_of_offset(t, 0), 1);
        assert_eq!(line_of_offset(t, 2), 2);
        assert_eq!(line_of_offset(t, 5), 3);
        assert_eq!(line_of_offset(t, 100), 3);
        let index = LineIndex::new(t);
        for offset in 0..=t.len() + 2 {
            assert_eq!(index.line(offset), line_of_offset(t, offset), "{offset}");
        }
    }
}
