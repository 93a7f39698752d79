//! Procedural planetary scenes (work in progress: see issue 4).
#![deny(missing_docs)]
