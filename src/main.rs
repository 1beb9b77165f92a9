//! `alfd` binary.
fn main() {}
