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
            // Each file under its temporary name, flushed to disk (on a thread of its own, while
            // the next one is written) and only then renamed into place.
            return synced_in_parallel(dir, &self.files, |f| {
                let path = dir.join(&f.name);
                let tmp = temporary_name(&path);
                let file = write_unsynced(&tmp, &f.contents).map_err(|e| {
                    let _ = std::fs::remove_file(&tmp);
                    FsError::write(&path)(e)
                })?;
                Ok(move || {
                    file.sync_all()
                        .and_then(|()| std::fs::rename(&tmp, &path))
                        .map_err(|e| {
                            let _ = std::fs::remove_file(&tmp);
                            FsError::write(&path)(e)
                        })
                })
            });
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
            // Every file flushed to disk before the folder is renamed into place; each flush on
            // a thread of its own, while the next file is written.
            synced_in_parallel(dir, &self.files, |f| {
                let target = dir.join(&f.name);
                let file = write_unsynced(&stage.join(&f.name), &f.contents)
                    .map_err(FsError::write(&target))?;
                Ok(move || file.sync_all().map_err(FsError::write(&target)))
            })?;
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

/// Write each of `files` with `write`, which returns the rest of its work (the flush to disk,
/// a rename), run on a thread of its own so that the disk takes one file while the next is
/// encoded and several flushes are in flight at once. Waits for all of them; the first error in
/// file order wins (a thread that cannot be started is an error of its file in `dir`).
fn synced_in_parallel<'f, W, R>(
    dir: &Path,
    files: &'f [OutputFile<'_>],
    write: W,
) -> Result<(), FsError>
where
    W: Fn(&'f OutputFile<'_>) -> Result<R, FsError>,
    R: FnOnce() -> Result<(), FsError> + Send,
{
    std::thread::scope(|s| {
        let mut pending = Vec::with_capacity(files.len());
        let mut first_error = None;
        for f in files {
            let started = write(f).and_then(|rest| {
                std::thread::Builder::new()
                    .name("riskroute-flush".into())
                    .spawn_scoped(s, rest)
                    .map_err(FsError::write(&dir.join(&f.name)))
            });
            match started {
                Ok(h) => pending.push(h),
                Err(e) => {
                    first_error = Some(e);
                    break;
                }
            }
        }
        // Wait for every flush already started, even after an error.
        let mut flushed = Ok(());
        for h in pending {
            let r = h.join().expect("a flush thread does not panic");
            if flushed.is_ok() {
                flushed = r;
            }
        }
        match first_error {
            Some(e) if flushed.is_ok() => Err(e),
            _ => flushed,
        }
    })
}

/// The temporary name beside `path` that [`write_atomic`] writes first.
fn temporary_name(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    dir.join(format!(".{name}.tmp-{}", std::process::id()))
}

/// `write` the file under a temporary name beside `path`, then rename it into place.
fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&Path) -> std::io::Result<()>,
) -> Result<(), FsError> {
    let tmp = temporary_name(path);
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

/// Write `contents` to a new file at `path`, not yet flushed to disk; the open file is returned
/// for its `sync_all`.
fn write_unsynced(path: &Path, contents: &Contents<'_>) -> std::io::Result<std::fs::File> {
    use std::io::Write;
    let mut f = std::fs::File::create(path)?;
    match contents {
        Contents::Bytes(b) => f.write_all(b)?,
        // An array is encoded into the file 1 MiB at a time.
        Contents::F64Npy { .. } => {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
            contents.write_to(&mut w)?;
            f = w.into_inner().map_err(|e| e.into_error())?;
        }
    }
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names in `dir`, sorted.
    fn sorted_names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        v.sort();
        v
    }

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

    /// Files are flushed on threads of their own: a set of many files arrives whole, and a file
    /// that cannot be written (here: its name points into a missing subfolder) fails the
    /// commit with its own name, leaves no folder when the folder was new, and leaves neither
    /// a temporary file nor the failed file in an existing folder (the files before it are in).
    #[test]
    fn parallel_flushes_commit_every_file_or_name_the_one_that_failed() {
        let d = tempfile::tempdir().unwrap();
        let many: OutputSet = (0..40)
            .map(|n| NamedFile::new(format!("f{n}.txt"), format!("{n}")))
            .collect();
        let out = d.path().join("many");
        many.commit(&out).unwrap();
        for n in 0..40 {
            assert_eq!(
                std::fs::read_to_string(out.join(format!("f{n}.txt"))).unwrap(),
                n.to_string()
            );
        }
        let bad: OutputSet = ["a.txt", "missing/b.txt", "c.txt"]
            .into_iter()
            .map(|n| NamedFile::new(n, "x"))
            .collect();
        let fresh = d.path().join("fresh");
        let e = bad.commit(&fresh).unwrap_err();
        assert!(e.to_string().contains("missing/b.txt"), "{e}");
        assert!(!fresh.exists());
        assert_eq!(sorted_names(d.path()), ["many"], "no staging folder left");
        let e = bad.commit(&out).unwrap_err();
        assert!(e.to_string().contains("missing/b.txt"), "{e}");
        assert!(out.join("a.txt").exists() && !out.join("c.txt").exists());
        assert_eq!(sorted_names(&out).len(), 41, "no temporary file left");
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
        let left = sorted_names(d.path());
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
