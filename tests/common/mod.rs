//! Helpers shared by the root integration tests.

use std::path::PathBuf;

/// The example binary of the same profile as the running test (`target/<profile>/examples/`),
/// built by `cargo test` beside the tests.
pub fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    dir.join("examples").join(name)
}
