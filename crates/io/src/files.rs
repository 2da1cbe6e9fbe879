//! Reading the files a user names: bounded in size, checked as UTF-8 (an
//! invalid byte is reported with its line, column and offset), and only
//! where the caller's [`FileAccess`] allows.
//!
//! The command line reads any path its user gives ([`FileAccess::Any`]).
//! The local server reads none ([`FileAccess::None`]): a scenario posted to
//! it names bundled cycles, presets, batteries and machines, or carries its
//! data inline. `tractive serve --data-dir DIR` opens one folder
//! ([`FileAccess::Within`]): paths are resolved against it, links and `..`
//! followed to their real place, and anything outside it or not a regular
//! file is refused before it is opened.

use std::io::Read;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why an input file (or inline data) could not be read: a problem with the
/// whole file, or with one cell of a table.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FileError {
    /// A problem with the whole file (it cannot be read, a column is missing).
    #[error("{file}: {message}")]
    File {
        /// The file (or the inline cycle's key).
        file: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A problem at a line and column of a text file (1-based; the column
    /// in bytes).
    #[error("{file}:{line}:{column}: {message}")]
    At {
        /// The file.
        file: String,
        /// The line.
        line: usize,
        /// The column, in bytes.
        column: usize,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A problem in one cell of the table.
    /// `line` counts from 1 at the header, so the data row is `line - 1`.
    #[error("{file}, {}", cell_text(*line, column, message))]
    Cell {
        /// The file (or the inline cycle's key).
        file: String,
        /// The line, 1 at the header.
        line: u64,
        /// The column's name.
        column: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

/// A table cell's place and what is wrong there.
fn cell_text(line: u64, column: &str, message: &str) -> String {
    format!(
        "line {line} (data row {}), column '{column}': {message}",
        line.saturating_sub(1)
    )
}

impl FileError {
    /// A problem with the whole of `file`.
    pub fn file(file: &str, message: impl Into<String>) -> FileError {
        FileError::File {
            file: file.to_string(),
            message: message.into(),
        }
    }

    /// A problem in the cell of `file` at `line` (1 at the header) and `column` (its name).
    pub fn cell(file: &str, line: u64, column: &str, message: impl Into<String>) -> FileError {
        FileError::Cell {
            file: file.to_string(),
            line,
            column: column.to_string(),
            message: message.into(),
        }
    }

    /// The file (or label) the error is in.
    pub fn file_name(&self) -> &str {
        match self {
            FileError::File { file, .. }
            | FileError::At { file, .. }
            | FileError::Cell { file, .. } => file,
        }
    }

    /// What is wrong, with the place within the file where it is a table's
    /// cell (the file itself left out).
    pub fn message_in_file(&self) -> String {
        match self {
            FileError::Cell {
                line,
                column,
                message,
                ..
            } => cell_text(*line, column, message),
            FileError::File { message, .. } | FileError::At { message, .. } => message.clone(),
        }
    }

    /// What is wrong, without the location.
    pub fn message(&self) -> &str {
        match self {
            FileError::File { message, .. }
            | FileError::At { message, .. }
            | FileError::Cell { message, .. } => message,
        }
    }
}

/// The largest input file read, bytes (512 MiB: a 1 kHz log of ten
/// columns over several hours). Larger files are refused before they are
/// held in memory, so a device such as `/dev/zero` cannot exhaust it.
pub const MAX_FILE_BYTES: u64 = 512 << 20;

/// Which files a load may read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum FileAccess {
    /// Any path (the command line: its user chose the files).
    #[default]
    Any,
    /// None: only bundled names and inline data (the server).
    None,
    /// Regular files inside this folder (canonical), and nothing else.
    Within(PathBuf),
}

impl FileAccess {
    /// Files inside `dir` only; `dir` must exist.
    pub fn within(dir: &Path) -> Result<FileAccess, FileError> {
        let name = dir.display().to_string();
        let canonical = dir
            .canonicalize()
            .map_err(|e| FileError::file(&name, format!("cannot open the data folder: {e}")))?;
        if !canonical.is_dir() {
            return Err(FileError::file(&name, "not a folder"));
        }
        Ok(FileAccess::Within(canonical))
    }

    /// Whether any file may be read at all.
    pub fn reads_files(&self) -> bool {
        !matches!(self, FileAccess::None)
    }

    /// The folder relative paths are resolved against: `base` for the
    /// command line, the data folder for the server.
    pub fn base<'a>(&'a self, base: &'a Path) -> &'a Path {
        match self {
            FileAccess::Within(dir) => dir,
            _ => base,
        }
    }

    /// The text of the file at `path` (`what` names it in the refusal:
    /// "cycle", "vehicle file", ...). Errors never quote the file.
    pub fn read(&self, path: &Path, what: &str) -> Result<String, FileError> {
        let name = path.display().to_string();
        let path = match self {
            FileAccess::Any => path.to_path_buf(),
            FileAccess::None => return Err(FileError::file(&name, refusal(what))),
            FileAccess::Within(dir) => {
                let real = dir.join(path).canonicalize().map_err(|e| {
                    FileError::file(&name, format!("cannot read it in the data folder: {e}"))
                })?;
                if !real.starts_with(dir) {
                    return Err(FileError::file(
                        &name,
                        format!("outside the server's data folder; {what}s are read from it only"),
                    ));
                }
                // A FIFO or a device would block or never end: regular files only.
                if !real.is_file() {
                    return Err(FileError::file(&name, "not a regular file"));
                }
                real
            }
        };
        read_text(&path)
    }
}

/// The refusal of a file on a server that reads none.
fn refusal(what: &str) -> String {
    format!(
        "the server reads no files: send the {what} inline (see docs/web.md); \
         `tractive serve --data-dir DIR` serves the files of one folder"
    )
}

/// The text of the file at `path`, at most [`MAX_FILE_BYTES`], as UTF-8;
/// errors start with the path.
pub fn read_text(path: &Path) -> Result<String, FileError> {
    let name = path.display().to_string();
    let cannot = |e: std::io::Error| FileError::file(&name, format!("cannot read: {e}"));
    let file = std::fs::File::open(path).map_err(cannot)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(FileError::file(
            &name,
            format!(
                "larger than the {} MiB an input file may be",
                MAX_FILE_BYTES >> 20
            ),
        ));
    }
    utf8(&name, bytes)
}

/// `bytes` as text, or where the first byte that is not UTF-8 stands.
pub fn utf8(file: &str, bytes: Vec<u8>) -> Result<String, FileError> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let (line, column) = line_col_of_byte(bytes, at);
        FileError::At {
            file: file.to_string(),
            line,
            column,
            message: format!("byte {at} is not UTF-8 text (give the file as UTF-8)"),
        }
    })
}

/// 1-based line and column (in bytes) of byte `at`.
pub fn line_col_of_byte(bytes: &[u8], at: usize) -> (usize, usize) {
    let before = &bytes[..at.min(bytes.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |p| p + 1);
    (line, at - start + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_names_its_line_column_and_byte() {
        let e = utf8("f.csv", b"time_s,speed_kmh\n0,\xff\n".to_vec()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:2:3: byte 19 is not UTF-8 text (give the file as UTF-8)"
        );
    }

    #[test]
    fn a_server_without_a_data_folder_reads_nothing() {
        let e = FileAccess::None
            .read(Path::new("/etc/passwd"), "cycle")
            .unwrap_err();
        assert!(e.message().starts_with("the server reads no files"), "{e}");
        assert!(!e.to_string().contains("root"), "{e}");
    }

    #[test]
    fn a_data_folder_keeps_reads_inside_it() {
        let dir = std::env::temp_dir().join(format!("tractive-files-{}", std::process::id()));
        let inner = dir.join("data");
        std::fs::create_dir_all(&inner).unwrap();
        std::fs::write(inner.join("a.csv"), "time_s,speed_kmh\n0,0\n1,1\n").unwrap();
        std::fs::write(dir.join("secret.csv"), "no").unwrap();
        let access = FileAccess::within(&inner).unwrap();
        assert!(access.read(Path::new("a.csv"), "cycle").is_ok());
        let e = access
            .read(Path::new("../secret.csv"), "cycle")
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside the server's data folder"), "{e}");
        let e = access
            .read(&dir.join("secret.csv"), "cycle")
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside"), "{e}");
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(dir.join("secret.csv"), inner.join("link.csv")).unwrap();
            let e = access
                .read(Path::new("link.csv"), "cycle")
                .unwrap_err()
                .to_string();
            assert!(e.contains("outside"), "{e}");
            assert!(access.read(Path::new("."), "cycle").is_err());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
