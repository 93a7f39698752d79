//! fuzzy-mamdani (in progress)
#![deny(missing_docs)]
