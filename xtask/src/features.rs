//! `cargo xtask features` (work in progress: see issue 5).
