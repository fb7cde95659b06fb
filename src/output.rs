//! Where a command may write: the rules every command that writes a file follows, so that no run
//! replaces its own input or a file the user did not ask to lose.
//!
//! - An output is never one of the command's inputs. The files themselves are compared (device
//!   and inode on Unix, canonical paths elsewhere), not the strings: `-o ./a.mcap` for input
//!   `a.mcap`, a hard link or a symbolic link to the input are all refused, even with `--force`.
//! - An output that exists is replaced only with `--force` ([`Overwrite::Force`]), or, when the
//!   command writes a derived MCAP file (`process`, [`OutputKind::DerivedMcap`]), when the
//!   existing file is *ours*: a derived MCAP file written by `biomcap process`, i.e. a regular
//!   file (not a symbolic link) that starts with the MCAP magic, whose header's library is
//!   `biomcap …` and that holds a `provenance` metadata record with `tool = biomcap`. Raw
//!   imports, C3D, CSV, SVG, HTML and every other file need `--force`, and so does any output of
//!   the other commands (a report never replaces a derived file unasked); a folder is never
//!   replaced. One exception: `import` replaces a raw import of exactly the same source files (by
//!   SHA-256, [`is_import_of`]), which the same files would give again.
//! - Writing goes to a temporary file in the output's folder, renamed over the output only when
//!   complete ([`crate::mcap_io::writer::write_bytes_atomically`]): an output appears only whole,
//!   and a symbolic link at the output path is itself replaced, never the file it points to.

use std::collections::BTreeSet;
use std::io::{Read as _, Seek as _, SeekFrom};
use std::path::{Path, PathBuf};

/// Whether an existing output may be replaced (`--force`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Overwrite {
    /// Replace nothing but, for a derived MCAP output, a derived MCAP file of ours.
    #[default]
    OnlyOurs,
    /// Replace any existing file (`--force`); never an input, never a folder.
    Force,
}

impl Overwrite {
    /// `--force` given or not.
    pub fn from_force(force: bool) -> Self {
        if force { Overwrite::Force } else { Overwrite::OnlyOurs }
    }
}

/// What a command writes, which decides whether an existing file of ours may be replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// A derived MCAP file (`process`): replaces a derived MCAP file of ours without `--force`.
    DerivedMcap,
    /// Anything else (raw MCAP, CSV, SVG, HTML): an existing file needs `--force`.
    Other,
}

/// Why an output may not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{output}: this is the input {input}; choose another output file (inputs are never replaced)")]
    IsInput { output: PathBuf, input: PathBuf },
    #[error(
        "{output}: exists and is not a derived file of `biomcap process`; pass --force to replace it, or choose another output"
    )]
    ExistsNotOurs { output: PathBuf },
    #[error("{output}: exists; pass --force to replace it, or choose another output")]
    Exists { output: PathBuf },
    #[error("{output}: is a folder, not a file")]
    IsFolder { output: PathBuf },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Whether `a` and `b` name the same file (both must exist).
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata, pa: &Path, pb: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let _ = (pa, pb);
        a.dev() == b.dev() && a.ino() == b.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (a, b);
        match (std::fs::canonicalize(pa), std::fs::canonicalize(pb)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// Checks that `output` may be written by a command reading `inputs` (see the module doc).
/// An output that does not exist yet is always fine.
pub fn check_output(
    output: &Path,
    inputs: &[&Path],
    kind: OutputKind,
    overwrite: Overwrite,
) -> Result<(), OutputError> {
    // Following links: an output that resolves to an input is refused (a link to the input).
    if let Ok(out_meta) = std::fs::metadata(output) {
        for input in inputs {
            if let Ok(in_meta) = std::fs::metadata(input)
                && same_file(&out_meta, &in_meta, output, input)
            {
                return Err(OutputError::IsInput { output: output.to_path_buf(), input: input.to_path_buf() });
            }
        }
    }
    let meta = match std::fs::symlink_metadata(output) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => return Err(OutputError::Io { path: output.to_path_buf(), source }),
    };
    if meta.is_dir() {
        return Err(OutputError::IsFolder { output: output.to_path_buf() });
    }
    match (overwrite, kind) {
        (Overwrite::Force, _) => Ok(()),
        (Overwrite::OnlyOurs, OutputKind::DerivedMcap) if meta.is_file() && is_ours(output) => Ok(()),
        (Overwrite::OnlyOurs, OutputKind::DerivedMcap) => {
            Err(OutputError::ExistsNotOurs { output: output.to_path_buf() })
        }
        (Overwrite::OnlyOurs, OutputKind::Other) => Err(OutputError::Exists { output: output.to_path_buf() }),
    }
}

/// Largest derived file we read to decide whether it is ours; a bigger file needs `--force`.
const MAX_OURS_BYTES: u64 = 1 << 31;

/// Whether `path` is a derived MCAP file written by `biomcap process` (see the module doc).
/// Anything unreadable or malformed is not ours.
pub fn is_ours(path: &Path) -> bool {
    let Ok(mut f) = std::fs::File::open(path) else { return false };
    let mut head = [0u8; 8];
    if f.read_exact(&mut head).is_err() || head[..] != *mcap::MAGIC {
        return false;
    }
    let Ok(len) = f.seek(SeekFrom::End(0)) else { return false };
    if len > MAX_OURS_BYTES || f.seek(SeekFrom::Start(0)).is_err() {
        return false;
    }
    let mut bytes = Vec::new();
    if f.read_to_end(&mut bytes).is_err() {
        return false;
    }
    bytes_are_ours(&bytes)
}

/// [`is_ours`] on a file's bytes.
pub fn bytes_are_ours(bytes: &[u8]) -> bool {
    if !library_is_ours(bytes) {
        return false;
    }
    let Ok(Some(summary)) = mcap::Summary::read(bytes) else { return false };
    summary.metadata_indexes.iter().filter(|m| m.name == "provenance").any(|index| {
        crate::mcap_io::read::metadata(bytes, index)
            .is_ok_and(|m| m.metadata.get("tool").is_some_and(|t| t == "biomcap"))
    })
}

/// Whether `path` is an MCAP file written by `biomcap import` from exactly the files whose
/// SHA-256 are `sources` (the `source.N.sha256` entries of its `session` metadata record): the
/// same files imported again give the same session, so `import` may replace it without
/// `--force` and nothing is lost. A derived file, a link or anything unreadable is not.
pub fn is_import_of(path: &Path, sources: &BTreeSet<String>) -> bool {
    let Ok(meta) = std::fs::symlink_metadata(path) else { return false };
    if !meta.is_file() || meta.len() > MAX_OURS_BYTES {
        return false;
    }
    let Ok(bytes) = std::fs::read(path) else { return false };
    if bytes.len() < 8 || bytes[..8] != *mcap::MAGIC || !library_is_ours(&bytes) {
        return false;
    }
    let Ok(Some(summary)) = mcap::Summary::read(&bytes) else { return false };
    let record = |name: &str| {
        summary
            .metadata_indexes
            .iter()
            .filter(|m| m.name == name)
            .find_map(|index| crate::mcap_io::read::metadata(&bytes, index).ok())
    };
    if record("provenance").is_some() {
        return false;
    }
    let Some(session) = record("session") else { return false };
    let recorded: BTreeSet<String> = session
        .metadata
        .iter()
        .filter(|(k, _)| k.starts_with("source.") && k.ends_with(".sha256"))
        .map(|(_, v)| v.clone())
        .collect();
    !recorded.is_empty() && recorded == *sources
}

fn library_is_ours(bytes: &[u8]) -> bool {
    match mcap::read::LinearReader::new(bytes).and_then(|mut r| r.next().transpose()) {
        Ok(Some(mcap::records::Record::Header(h))) => h.library.starts_with("biomcap"),
        _ => false,
    }
}
