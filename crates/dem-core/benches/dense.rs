//! Placeholder replaced by the dense-packing benchmark in the next commit.
fn main() {}
