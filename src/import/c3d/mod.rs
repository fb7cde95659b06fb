//! C3D importer (placeholder until the reader lands).

use std::path::{Path, PathBuf};

use crate::import::ImportOptions;
use crate::session::Session;

#[derive(Debug, thiserror::Error)]
pub enum C3dError {
    #[error("{path}: C3D reading is not implemented yet")]
    NotImplemented { path: PathBuf },
}

pub fn import_bytes(_bytes: &[u8], path: &Path, _opts: &ImportOptions) -> Result<Session, C3dError> {
    Err(C3dError::NotImplemented { path: path.to_path_buf() })
}
