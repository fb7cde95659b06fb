//! MCAP at the edges: writing a [`Session`] (and derived channels) to MCAP, reading one back.

pub(crate) mod activation_channels;
pub(crate) mod channels;
mod chunk_compress;
pub(crate) mod copy;
#[cfg(test)]
pub(crate) mod crate_writer;
pub(crate) mod cycle_channels;
pub(crate) mod derived;
mod derived_load;
pub mod export;
pub(crate) mod fatigue_channels;
#[cfg(any(test, feature = "cli"))]
pub(crate) mod inspect;
pub(crate) mod kind;
pub(crate) mod loader;
pub(crate) mod muscle_channels;
pub(crate) mod read;
mod read_fields;
mod record_writer;
pub(crate) mod schema;
mod wire;
pub(crate) mod writer;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use channels::RawChannels;
pub use derived::{DerivedFile, load_derived, load_derived_file};
pub use loader::{LoadedFile, load_bytes, load_file};
pub use writer::{Attachment, ChannelSource, FileContents, WriteSummary, write_file, write_to};

use crate::session::Session;

/// Why reading or writing an MCAP file failed.
#[derive(Debug, thiserror::Error)]
pub enum McapIoError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}MCAP: {source}", path = path_prefix(.path))]
    Mcap {
        path: Option<PathBuf>,
        #[source]
        source: mcap::McapError,
    },
    /// Writing the file's bytes failed (or compressing a chunk).
    #[error("{path}writing: {source}", path = path_prefix(.path))]
    Write {
        path: Option<PathBuf>,
        #[source]
        source: std::io::Error,
    },
    #[error("schema: {0}")]
    Schema(String),
    #[error("{path}topic {topic}, message {index}: {what}", path = path_prefix(.path))]
    Decode { path: Option<PathBuf>, topic: String, index: u64, what: String },
    #[error("{path}{what}", path = path_prefix(.path))]
    Invalid { path: Option<PathBuf>, what: String },
}

fn path_prefix(p: &Option<PathBuf>) -> String {
    p.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default()
}

impl From<mcap::McapError> for McapIoError {
    fn from(source: mcap::McapError) -> Self {
        McapIoError::Mcap { path: None, source }
    }
}

impl McapIoError {
    /// Adds the file path to an error that lacks it.
    pub fn with_path(self, p: &Path) -> Self {
        let some = Some(p.to_path_buf());
        match self {
            McapIoError::Mcap { path: None, source } => McapIoError::Mcap { path: some, source },
            McapIoError::Decode { path: None, topic, index, what } => {
                McapIoError::Decode { path: some, topic, index, what }
            }
            McapIoError::Invalid { path: None, what } => McapIoError::Invalid { path: some, what },
            McapIoError::Write { path: None, source } => McapIoError::Write { path: some, source },
            other => other,
        }
    }
}

/// Writes the raw channels of `session`, its `session` metadata record and the given attachments
/// to `path` (atomically).
pub fn write_session(
    session: &Session,
    path: &Path,
    attachments: Vec<Attachment>,
) -> Result<WriteSummary, McapIoError> {
    let raw = channels::RawChannels::new(session);
    let mut metadata = BTreeMap::new();
    metadata.insert("session".to_string(), channels::session_metadata(session));
    let contents = FileContents { start_time_ns: session.meta.start_time_ns, metadata, attachments };
    write_file(path, &raw.sources(), &contents)
}

/// Media type of an attached source file, from its format name.
pub fn media_type(format: &str) -> &'static str {
    match format {
        "c3d" => "application/x-c3d",
        "nexus-csv" | "dynamometer-csv" => "text/csv",
        "trc" | "mot" | "sto" | "anc" => "text/plain",
        _ => "application/octet-stream",
    }
}
