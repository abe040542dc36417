//! Files the crate writes: always whole, through a temporary file renamed into place, so a
//! kill or a full disk while writing leaves the previous file (or none), never a truncated
//! one; and folders checked for writing before any work.

use crate::error::{io_err, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path`: parent folders created, the data written to a temporary file
/// beside it (`.<name>.tmp-<pid>`), synced, then renamed over `path` (atomic on POSIX).
///
/// Errors: [`crate::TriaxialError::Io`] naming the path.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(&tmp, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(path, e)
    })
}

/// Creates `dir` (and its parents) and checks that a file can be created in it, so a run
/// fails before its work, not after. The probe file is removed.
///
/// Errors: [`crate::TriaxialError::Io`] naming the folder and the OS error.
pub fn check_writable_dir(dir: &Path) -> Result<()> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let probe = dir.join(format!(".write-probe-{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|e| io_err(dir, e))?;
    std::fs::remove_file(&probe).map_err(|e| io_err(&probe, e))
}

/// [`check_writable_dir`] on the folder `path` will be written in.
pub(crate) fn check_writable_parent(path: &Path) -> Result<()> {
    match path.parent() {
        Some(d) => check_writable_dir(d),
        None => check_writable_dir(Path::new(".")),
    }
}
