//! Files: URDF import/export ([`urdf`]), the planecal model file in TOML or JSON
//! ([`model_file`]), and all-or-nothing output ([`atomic`]: [`write_atomic`], which every
//! writer of the crate uses, and [`write_all_atomic`] for a set of files written as one).

pub mod atomic;
pub mod conventions;
pub mod logs; pub use logs::*;
pub mod model_file;
pub mod urdf;
mod xml_scan;

pub use model_file::{
    load_model_file, model_from_json_str, model_from_toml_str, model_to_json_string, model_to_toml_string,
    save_model_file, ModelFormat,
};
pub use atomic::{same_file, write_all_atomic, write_atomic};
pub use urdf::{export_urdf, export_urdf_file, load_urdf, rotation_to_rpy, rpy_to_rotation, urdf_from_str, TOOL_LINK};

use std::fs;
use std::path::Path;

use crate::error::{Error, Result};

/// Reads a whole text file, mapping failures to [`Error::Io`].
pub(crate) fn read_text(path: &Path) -> Result<String> {
    fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })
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
    fn lines_of_offsets() {
        let t = "a\nbc\nd";
        assert_eq!(line_of_offset(t, 0), 1);
        assert_eq!(line_of_offset(t, 2), 2);
        assert_eq!(line_of_offset(t, 5), 3);
        assert_eq!(line_of_offset(t, 100), 3);
    }
}
