//! Importers: each turns one export format into a [`Session`]. Nothing is computed here but unit
//! conversion to SI, force-plate calibration to lab-frame wrenches, and the centre of pressure.

pub mod c3d;

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::session::{Session, SourceFile};
use crate::units::{Newtons, Seconds};

/// Options shared by the importers.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// Below this vertical force the centre of pressure (and free moment) is marked invalid.
    pub cop_threshold: Newtons,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self { cop_threshold: Newtons(20.0) }
    }
}

/// Why an import failed.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: unsupported input format (expected .c3d)")]
    UnknownFormat { path: PathBuf },
    #[error(transparent)]
    C3d(#[from] c3d::C3dError),
}

/// SHA-256 of `bytes` as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The [`SourceFile`] record for an input file's bytes.
pub fn source_file(path: &Path, bytes: &[u8], format: &str, software: Option<String>) -> SourceFile {
    SourceFile {
        name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        sha256: sha256_hex(bytes),
        size: bytes.len() as u64,
        format: format.to_string(),
        software,
        time_offset: Seconds(0.0),
    }
}

/// Reads a file whole, with the path in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>, ImportError> {
    std::fs::read(path).map_err(|source| ImportError::Io { path: path.to_path_buf(), source })
}

/// Imports one file, choosing the importer from the extension.
pub fn import_path(path: &Path, opts: &ImportOptions) -> Result<Session, ImportError> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "c3d" => {
            let bytes = read_file(path)?;
            Ok(c3d::import_bytes(&bytes, path, opts)?)
        }
        _ => Err(ImportError::UnknownFormat { path: path.to_path_buf() }),
    }
}
