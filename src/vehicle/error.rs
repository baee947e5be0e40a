//! Error types of each layer. Each carries what a user needs to fix the input: the file, the
//! element, and what is wrong.

use std::path::PathBuf;

/// A vehicle description that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum VehicleError {
    #[error("{}: cannot read the file: {reason}", path.display())]
    Read { path: PathBuf, reason: String },
    #[error("{}: malformed XML: {reason}", path.display())]
    Xml { path: PathBuf, reason: String },
    #[error("{}: not a URDF that urdf-rs can read: {reason}", path.display())]
    Urdf { path: PathBuf, reason: String },
    #[error("{}: {element}: {problem}", path.display())]
    Invalid {
        path: PathBuf,
        element: String,
        problem: String,
    },
}
