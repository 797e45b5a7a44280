//! The library's file I/O: the one module that reads and writes files by path, so that every
//! front end (the `riskroute` binary, batch planning, a service) loads inputs and commits
//! outputs the same way. Everything else takes values and returns values, except the readers
//! that stream a large file themselves (`city::osm`, `city::raster`, `city::osm_bounds`, the
//! saved-map reader of [`pipeline::load_map`](crate::pipeline::load_map)) and the link's
//! transport (`link::driver`, `link::udp`).
//!
//! - [`read`]: the inputs that are necessarily read whole, refused from their size
//!   ([`limits`]) before a byte is read.
//! - [`output`]: outputs that are never half-written ([`OutputSet`], [`write_atomic`]) and the
//!   removal of what a killed run left behind ([`remove_debris`]).
//! - [`inputs`]: a scenario and the files its city names ([`load_scenario`]), a raw cost grid
//!   and its sidecar ([`load_cost_grid_file`]), a route over an `.osm.pbf` extract as a scenario
//!   ([`extract_scenario`]), a mission file ([`read_mission`]), a plan folder as a report reads
//!   it ([`FolderSource`]).
//! - [`batch`]: many flights planned into one folder ([`plan_batch_into`]).
//!
//! Every error names the file; its `Display` is the context and the lower error is its
//! `#[source]` (print the chain, e.g. `{:#}` with anyhow, for the whole line).

pub mod batch;
pub mod inputs;
pub mod output;
pub mod read;

pub use batch::{plan_batch_into, BatchError, BatchWritten};
pub use inputs::{
    extract_scenario, load_city_files, load_cost_grid_file, load_scenario, load_scenario_text,
    read_mission, ExtractError, ExtractRoute, FolderSource, Generated, InputError, MissionFile,
};
pub use output::{
    create_output_folder, remove_debris, write_atomic, write_file, Debris, OutputSet,
};
pub use read::{limits, read_file_limited, read_text_limited};

use std::path::PathBuf;
use thiserror::Error;

/// A file that could not be read or written.
#[derive(Debug, Error)]
pub enum FsError {
    /// A file could not be opened or read.
    #[error("{}: cannot read", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file named as an input does not exist.
    #[error("{}: cannot read: no such file", .0.display())]
    Missing(PathBuf),
    /// An input read whole is larger than its limit.
    #[error("{}: {what} file is {bytes} bytes, over the {limit} limit for {what} input", .path.display())]
    TooBig {
        /// The file.
        path: PathBuf,
        /// The kind of input, e.g. `scenario`.
        what: String,
        /// Its size (or what was read of it before the limit).
        bytes: u64,
        /// The limit, e.g. `16 MiB`.
        limit: String,
    },
    /// A text input is not UTF-8.
    #[error("{}: not valid UTF-8 text", .0.display())]
    NotUtf8(PathBuf),
    /// A folder could not be created.
    #[error("{}: cannot create {what}", .path.display())]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// `folder`, or `the output folder` when it is one.
        what: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The output folder is a file.
    #[error("{}: exists and is not a folder", .0.display())]
    NotAFolder(PathBuf),
    /// A file could not be written (atomically).
    #[error("{}: cannot write", .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be written in place ([`write_file`]).
    #[error("writing {}", .path.display())]
    WriteInPlace {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The finished staging folder could not be renamed into place.
    #[error("{}: cannot move the finished output into place", .path.display())]
    Commit {
        /// The output folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A plan folder (`plan --out`) that is not a folder.
    #[error("{}: not a plan folder", .0.display())]
    NotAPlanFolder(PathBuf),
}

impl FsError {
    fn read(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> FsError + '_ {
        move |source| FsError::Read {
            path: path.to_path_buf(),
            source,
        }
    }

    fn write(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> FsError + '_ {
        move |source| FsError::Write {
            path: path.to_path_buf(),
            source,
        }
    }
}
