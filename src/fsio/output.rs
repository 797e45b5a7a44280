//! Output that is never half-written: every output is computed first (in memory, or, for a map's
//! f64 arrays, borrowed and encoded as they are written), then the whole set is committed. A new folder is staged beside the target (`.NAME.partial-PID`) and
//! renamed into place in one step; into an existing folder each file is written to a temporary
//! name (`.FILE.tmp-PID`) and renamed. A run killed while writing leaves its staging folder or
//! temporary file behind; the next commit into the same place removes those whose process is
//! gone ([`remove_debris`]).

use super::FsError;
use crate::pipeline::{Contents, NamedFile, OutputFile};
use std::path::{Path, PathBuf};

/// A set of files to write into one folder. A file's contents may borrow a map's array
/// ([`Contents::F64Npy`]), encoded as it is written.
#[derive(Debug, Default)]
pub struct OutputSet<'a> {
    files: Vec<OutputFile<'a>>,
}

impl<'a> OutputSet<'a> {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a file (name relative to the folder, no subfolders).
    pub fn add(&mut self, name: impl Into<String>, bytes: impl Into<Vec<u8>>) {
        self.files.push(OutputFile {
            name: name.into(),
            contents: Contents::Bytes(bytes.into()),
        });
    }

    /// Names in the order they were added.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(|f| f.name.as_str())
    }

    /// Write everything into `dir`.
    pub fn commit(&self, dir: &Path) -> Result<(), FsError> {
        if dir.exists() {
            if !dir.is_dir() {
                return Err(FsError::NotAFolder(dir.to_path_buf()));
            }
            remove_debris(dir, Debris::TempFile);
            for f in &self.files {
                write_atomic_contents(&dir.join(&f.name), &f.contents)?;
            }
            return Ok(());
        }
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|source| FsError::CreateFolder {
            path: parent.clone(),
            what: "folder",
            source,
        })?;
        remove_debris(&parent, Debris::StagingFolder);
        let stage = parent.join(format!(
            ".{}.partial-{}",
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "out".into()),
            std::process::id()
        ));
        let result = (|| -> Result<(), FsError> {
            std::fs::create_dir(&stage).map_err(|source| FsError::CreateFolder {
                path: stage.clone(),
                what: "folder",
                source,
            })?;
            for f in &self.files {
                write_synced(&stage.join(&f.name), &f.contents)
                    .map_err(FsError::write(&dir.join(&f.name)))?;
            }
            std::fs::rename(&stage, dir).map_err(|source| FsError::Commit {
                path: dir.to_path_buf(),
                source,
            })
        })();
        if result.is_err() {
            let _ = std::fs::remove_dir_all(&stage);
        }
        result
    }
}

impl<'a> Extend<NamedFile> for OutputSet<'a> {
    fn extend<I: IntoIterator<Item = NamedFile>>(&mut self, files: I) {
        self.files.extend(files.into_iter().map(OutputFile::from));
    }
}

impl<'a> FromIterator<NamedFile> for OutputSet<'a> {
    fn from_iter<I: IntoIterator<Item = NamedFile>>(files: I) -> Self {
        files.into_iter().map(OutputFile::from).collect()
    }
}

impl<'a> Extend<OutputFile<'a>> for OutputSet<'a> {
    fn extend<I: IntoIterator<Item = OutputFile<'a>>>(&mut self, files: I) {
        self.files.extend(files);
    }
}

impl<'a> FromIterator<OutputFile<'a>> for OutputSet<'a> {
    fn from_iter<I: IntoIterator<Item = OutputFile<'a>>>(files: I) -> Self {
        OutputSet {
            files: files.into_iter().collect(),
        }
    }
}

/// What a killed run leaves behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Debris {
    /// `.NAME.partial-PID`, a folder beside the output folder.
    StagingFolder,
    /// `.FILE.tmp-PID`, a file inside the output folder.
    TempFile,
}

impl Debris {
    fn marker(self) -> &'static str {
        match self {
            Debris::StagingFolder => ".partial-",
            Debris::TempFile => ".tmp-",
        }
    }
}

/// The process id in a debris name `.NAME<marker>PID` (NAME non-empty, PID all digits), if the
/// name is one.
fn debris_pid(name: &str, kind: Debris) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (stem, pid) = rest.rsplit_once(kind.marker())?;
    if stem.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// True when process `pid` is known to be gone: `/proc` is there (Linux) and `/proc/PID` is not.
/// Where it cannot be told, a process counts as alive.
fn process_is_gone(pid: u32) -> bool {
    Path::new("/proc/self").exists() && !Path::new(&format!("/proc/{pid}")).exists()
}

/// Remove from `dir` the debris of `kind` (exact naming pattern only, folders for staging and
/// files for temporaries) whose process is gone; never one whose process is alive, nor our own.
/// Best effort: what cannot be removed stays, and is tried again next time.
pub fn remove_debris(dir: &Path, kind: Debris) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(|n| debris_pid(n, kind)) else {
            continue;
        };
        let Ok(ft) = e.file_type() else { continue };
        let right_type = match kind {
            Debris::StagingFolder => ft.is_dir(),
            Debris::TempFile => ft.is_file(),
        };
        if !right_type || pid == std::process::id() || !process_is_gone(pid) {
            continue;
        }
        let path = e.path();
        let removed = match kind {
            Debris::StagingFolder => std::fs::remove_dir_all(&path),
            Debris::TempFile => std::fs::remove_file(&path),
        };
        match removed {
            Ok(()) => tracing::info!(
                "removed {} left by process {pid}, which is gone",
                path.display()
            ),
            Err(e) => tracing::warn!("cannot remove {}: {e}", path.display()),
        }
    }
}

/// Write one file atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    write_atomic_with(path, |tmp| write_synced_bytes(tmp, bytes))
}

fn write_atomic_contents(path: &Path, contents: &Contents<'_>) -> Result<(), FsError> {
    write_atomic_with(path, |tmp| write_synced(tmp, contents))
}

/// `write` the file under a temporary name beside `path`, then rename it into place.
fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&Path) -> std::io::Result<()>,
) -> Result<(), FsError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    write(&tmp).map_err(FsError::write(path))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        FsError::write(path)(e)
    })
}

/// Create the output folder `dir` (and its parents) for outputs committed one by one into it.
pub fn create_output_folder(dir: &Path) -> Result<(), FsError> {
    std::fs::create_dir_all(dir).map_err(|source| FsError::CreateFolder {
        path: dir.to_path_buf(),
        what: "the output folder",
        source,
    })
}

/// Write one file in place, not atomically: for an output that may be a special file
/// (`/dev/stdout`, a pipe), which a rename cannot replace. A failed write may leave it partial.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    std::fs::write(path, bytes).map_err(|source| FsError::WriteInPlace {
        path: path.to_path_buf(),
        source,
    })
}

/// Write and flush to disk, so a rename that follows never exposes a half-written file.
fn write_synced_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

fn write_synced(path: &Path, contents: &Contents<'_>) -> std::io::Result<()> {
    match contents {
        Contents::Bytes(b) => write_synced_bytes(path, b),
        // An array is encoded into the file 1 MiB at a time.
        Contents::F64Npy { .. } => {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path)?);
            contents.write_to(&mut w)?;
            w.into_inner().map_err(|e| e.into_error())?.sync_all()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An array borrowed by the set is written as its `.npy` encoding, in a new folder and into
    /// an existing one.
    #[test]
    fn a_streamed_array_is_written_as_its_encoding() {
        let d = tempfile::tempdir().unwrap();
        let values: Vec<f64> = (0..3 * 4 * 70_000).map(|n| n as f64 * 0.25).collect();
        let shape = [3, 4, 70_000];
        let set: OutputSet = [
            OutputFile {
                name: "a.npy".into(),
                contents: Contents::F64Npy {
                    shape,
                    values: &values,
                },
            },
            OutputFile::from(NamedFile::new("b.txt", "b")),
        ]
        .into_iter()
        .collect();
        let out = d.path().join("out");
        set.commit(&out).unwrap();
        set.commit(&out).unwrap();
        let want = crate::npy::encode_f64(&shape, &values);
        assert_eq!(std::fs::read(out.join("a.npy")).unwrap(), want);
        assert_eq!(std::fs::read(out.join("b.txt")).unwrap(), b"b");
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
    }

    #[test]
    fn debris_names_follow_the_exact_pattern() {
        let s = Debris::StagingFolder;
        assert_eq!(debris_pid(".out.partial-123", s), Some(123));
        assert_eq!(debris_pid(".a.partial-b.partial-7", s), Some(7));
        for not in [
            "out.partial-123",
            "..partial-1",
            ".partial-1",
            ".out.partial-",
            ".out.partial-12x",
            ".out.partial--1",
            ".out.tmp-5",
        ] {
            assert_eq!(debris_pid(not, s), None, "{not}");
        }
        assert_eq!(debris_pid(".x.plan.tmp-42", Debris::TempFile), Some(42));
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn only_debris_of_gone_processes_is_removed() {
        let d = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let live = std::process::id();
        let mk = |n: &str| {
            std::fs::create_dir(d.path().join(n)).unwrap();
            std::fs::write(d.path().join(n).join("risk.npy"), b"x").unwrap();
        };
        mk(&format!(".out.partial-{dead}"));
        mk(&format!(".out.partial-{live}"));
        mk(&format!("out.partial-{dead}"));
        std::fs::write(d.path().join(format!(".f.partial-{dead}")), b"a file").unwrap();
        std::fs::write(d.path().join(format!(".f.tmp-{dead}")), b"tmp").unwrap();
        remove_debris(d.path(), Debris::StagingFolder);
        let mut left: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        let mut want = vec![
            format!(".f.partial-{dead}"),
            format!(".f.tmp-{dead}"),
            format!(".out.partial-{live}"),
            format!("out.partial-{dead}"),
        ];
        want.sort();
        assert_eq!(left, want);
        remove_debris(d.path(), Debris::TempFile);
        assert!(!d.path().join(format!(".f.tmp-{dead}")).exists());
    }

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
