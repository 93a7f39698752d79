//! `cargo xtask render` (work in progress: see issue 4).
