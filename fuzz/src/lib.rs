//! The fuzz targets' checks, shared with the corpus-replay test in the server's suite.
#![allow(clippy::missing_panics_doc)]

mod checks;
pub use checks::*;
