//! Camera model and Direct Depth (work in progress: see issue 3).
#![deny(missing_docs)]
