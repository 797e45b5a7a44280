//! File output that is never half-written: every output is computed in memory first, then the
//! whole set is committed. A new folder is staged beside the target and renamed into place in
//! one step; into an existing folder each file is written to a temporary name and renamed.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A set of files to write into one folder.
#[derive(Debug, Default)]
pub struct OutputSet {
    files: Vec<(String, Vec<u8>)>,
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a file (name relative to the folder, no subfolders).
    pub fn add(&mut self, name: impl Into<String>, bytes: impl Into<Vec<u8>>) {
        self.files.push((name.into(), bytes.into()));
    }

    /// Names in the order they were added.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(|(n, _)| n.as_str())
    }

    /// Write everything into `dir`.
    pub fn commit(&self, dir: &Path) -> Result<()> {
        if dir.exists() {
            if !dir.is_dir() {
                anyhow::bail!("{}: exists and is not a folder", dir.display());
            }
            for (name, bytes) in &self.files {
                write_atomic(&dir.join(name), bytes)?;
            }
            return Ok(());
        }
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("{}: cannot create folder", parent.display()))?;
        let stage = parent.join(format!(
            ".{}.partial-{}",
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "out".into()),
            std::process::id()
        ));
        let result = (|| -> Result<()> {
            std::fs::create_dir(&stage)
                .with_context(|| format!("{}: cannot create folder", stage.display()))?;
            for (name, bytes) in &self.files {
                std::fs::write(stage.join(name), bytes)
                    .with_context(|| format!("{}: cannot write", dir.join(name).display()))?;
            }
            std::fs::rename(&stage, dir).with_context(|| {
                format!(
                    "{}: cannot move the finished output into place",
                    dir.display()
                )
            })
        })();
        if result.is_err() {
            let _ = std::fs::remove_dir_all(&stage);
        }
        result
    }
}

/// Write one file atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| format!("{}: cannot write", path.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::anyhow!("{}: cannot write: {e}", path.display())
    })
}

/// Read a whole input file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))
}

/// Read a text input file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = read_file(path)?;
    String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{}: not valid UTF-8 text", path.display()))
}
