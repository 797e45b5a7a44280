//! Reading the inputs that are necessarily read whole, within their [`limits`].

use super::FsError;
use std::path::Path;

/// Size limits of the inputs that are necessarily read whole (docs/EXIT_CODES.md): anything
/// larger is refused from its size before a byte is read. Large inputs that can be streamed
/// (`.osm.pbf`, GeoTIFF terrain, the `.npy` data after its header) are not read this way.
pub mod limits {
    const MIB: u64 = 1024 * 1024;
    /// GeoJSON city and no-fly files (a JSON document parses whole): 2 GiB.
    pub const GEOJSON_BYTES: u64 = 2048 * MIB;
    /// Scenario TOML files: 16 MiB.
    pub const SCENARIO_BYTES: u64 = 16 * MIB;
    /// QGroundControl `.plan` files (`check`, `upload --plan`) and mission JSON files
    /// (`upload --mission`): 256 MiB.
    pub const PLAN_BYTES: u64 = 256 * MIB;
    /// Small JSON sidecars (`.npy` cell sizes): 16 MiB.
    pub const SIDECAR_BYTES: u64 = 16 * MIB;
    /// Batch requests files (`plan --requests`): 64 MiB (about a million flights).
    pub const REQUESTS_BYTES: u64 = 64 * MIB;
}

fn human(bytes: u64) -> String {
    const MIB: u64 = 1024 * 1024;
    if bytes >= 1024 * MIB && bytes.is_multiple_of(1024 * MIB) {
        format!("{} GiB", bytes / (1024 * MIB))
    } else {
        format!("{} MiB", bytes / MIB)
    }
}

/// Read a whole input file of at most `max_bytes` (`what` names the kind of input in the error),
/// naming the file in every error. The size is checked before reading, and again while reading
/// (a file that grows, or a device, cannot slip past the limit).
pub fn read_file_limited(path: &Path, max_bytes: u64, what: &str) -> Result<Vec<u8>, FsError> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(FsError::read(path))?;
    let len = f.metadata().map_err(FsError::read(path))?.len();
    let too_big = |bytes: u64| FsError::TooBig {
        path: path.to_path_buf(),
        what: what.to_string(),
        bytes,
        limit: human(max_bytes),
    };
    if len > max_bytes {
        return Err(too_big(len));
    }
    let mut buf = Vec::with_capacity(len as usize);
    f.take(max_bytes + 1)
        .read_to_end(&mut buf)
        .map_err(FsError::read(path))?;
    if buf.len() as u64 > max_bytes {
        return Err(too_big(buf.len() as u64));
    }
    Ok(buf)
}

/// Read a text input file of at most `max_bytes`, naming it in the error.
pub fn read_text_limited(path: &Path, max_bytes: u64, what: &str) -> Result<String, FsError> {
    let bytes = read_file_limited(path, max_bytes, what)?;
    String::from_utf8(bytes).map_err(|_| FsError::NotUtf8(path.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The messages name the file first and say what is wrong (the chain as the CLI prints it).
    #[test]
    fn refusals_name_the_file_and_the_limit() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.toml");
        let dir = d.path().display().to_string();
        let chain = |e: FsError| crate::error_chain(&e).replace(&dir, "D");
        assert_eq!(
            chain(read_text_limited(&p, 10, "scenario").unwrap_err()),
            "D/x.toml: cannot read: No such file or directory (os error 2)"
        );
        std::fs::write(&p, b"0123456789\xff").unwrap();
        assert_eq!(
            chain(read_text_limited(&p, 1024, "scenario").unwrap_err()),
            "D/x.toml: not valid UTF-8 text"
        );
        assert_eq!(
            chain(read_file_limited(&p, 10, "scenario").unwrap_err()),
            "D/x.toml: scenario file is 11 bytes, over the 0 MiB limit for scenario input"
        );
        assert_eq!(read_file_limited(&p, 11, "scenario").unwrap().len(), 11);
        assert_eq!(human(limits::GEOJSON_BYTES), "2 GiB");
        assert_eq!(human(limits::SCENARIO_BYTES), "16 MiB");
    }
}
