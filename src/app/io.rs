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

    /// The bytes of the file `name`, if added.
    pub fn get(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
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
                write_synced(&stage.join(name), bytes)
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
    write_synced(&tmp, bytes).with_context(|| format!("{}: cannot write", path.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::anyhow!("{}: cannot write: {e}", path.display())
    })
}

/// Size limits of the inputs that are necessarily read whole (docs/EXIT_CODES.md): anything
/// larger is refused from its size before a byte is read. Large inputs that can be streamed
/// (`.osm.pbf`, GeoTIFF terrain, the `.npy` data after its header) are not read this way.
pub mod limits {
    const MIB: u64 = 1024 * 1024;
    /// GeoJSON city and no-fly files (a JSON document parses whole): 2 GiB.
    pub const GEOJSON_BYTES: u64 = 2048 * MIB;
    /// Scenario TOML files: 16 MiB.
    pub const SCENARIO_BYTES: u64 = 16 * MIB;
    /// QGroundControl `.plan` files for `check`: 256 MiB.
    pub const PLAN_BYTES: u64 = 256 * MIB;
    /// Small JSON sidecars (`.npy` cell sizes): 16 MiB.
    pub const SIDECAR_BYTES: u64 = 16 * MIB;
}

fn human(bytes: u64) -> String {
    const MIB: u64 = 1024 * 1024;
    if bytes >= 1024 * MIB && bytes % (1024 * MIB) == 0 {
        format!("{} GiB", bytes / (1024 * MIB))
    } else {
        format!("{} MiB", bytes / MIB)
    }
}

/// Read a whole input file of at most `max_bytes` (`what` names the kind of input in the error),
/// naming the file in every error. The size is checked before reading, and again while reading
/// (a file that grows, or a device, cannot slip past the limit).
pub fn read_file_limited(path: &Path, max_bytes: u64, what: &str) -> Result<Vec<u8>> {
    use std::io::Read;
    let f =
        std::fs::File::open(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let len = f
        .metadata()
        .with_context(|| format!("{}: cannot read", path.display()))?
        .len();
    let too_big = |n: u64| {
        anyhow::anyhow!(
            "{}: {what} file is {n} bytes, over the {} limit for {what} input",
            path.display(),
            human(max_bytes)
        )
    };
    if len > max_bytes {
        return Err(too_big(len));
    }
    let mut buf = Vec::with_capacity(len as usize);
    f.take(max_bytes + 1)
        .read_to_end(&mut buf)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    if buf.len() as u64 > max_bytes {
        return Err(too_big(buf.len() as u64));
    }
    Ok(buf)
}

/// Read a text input file of at most `max_bytes`, naming it in the error.
pub fn read_text_limited(path: &Path, max_bytes: u64, what: &str) -> Result<String> {
    let bytes = read_file_limited(path, max_bytes, what)?;
    String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{}: not valid UTF-8 text", path.display()))
}

/// Write and flush to disk, so a rename that follows never exposes a half-written file.
fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_the_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.plan");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
