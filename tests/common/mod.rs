//! Helpers shared by the root integration tests.

use std::ffi::OsStr;
use std::path::PathBuf;

/// The example binary of the same profile as the running test (`target/<profile>/examples/`),
/// built by `cargo test` beside the tests.
pub fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    dir.join("examples").join(name)
}

/// Runs the example `name` with `args`, asserts that it succeeded (its stderr in the message)
/// and returns its stdout.
#[allow(dead_code)] // not every test binary that includes this module runs an example
pub fn example_stdout<S: AsRef<OsStr>>(name: &str, args: &[S]) -> String {
    let run = std::process::Command::new(example(name))
        .args(args)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    String::from_utf8_lossy(&run.stdout).into_owned()
}
