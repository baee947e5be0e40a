//! Error types of each layer. Each carries what a user needs to fix the input: the file, the
//! element, and what is wrong.

use std::path::PathBuf;

/// A vehicle description that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum VehicleError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {reason}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the reader reported.
        reason: String,
    },
    /// The file is not well-formed XML.
    #[error("{}: malformed XML: {reason}", path.display())]
    Xml {
        /// The file.
        path: PathBuf,
        /// What the XML parser reported.
        reason: String,
    },
    /// The XML is not a URDF the parser accepts.
    #[error("{}: not a URDF that urdf-rs can read: {reason}", path.display())]
    Urdf {
        /// The file.
        path: PathBuf,
        /// What the URDF parser reported.
        reason: String,
    },
    /// The URDF parses but an element is unusable.
    #[error("{}: {element}: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The offending element.
        element: String,
        /// What is wrong with it.
        problem: String,
    },
}
