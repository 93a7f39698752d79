//! Project chores: `cargo xtask <command>`.

mod features;
mod render;

fn main() {}
