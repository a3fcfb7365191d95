//! Scratch directories for the command-line tests: each test's files under the system's
//! temporary directory, removed when the test passes (a failing test keeps them to be read).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// `reentry-{kind}-{name}-{process id}` under the temporary directory, empty when made.
pub struct Scratch(PathBuf);

impl Scratch {
    /// The directory emptied, and made when `create` (some tests want a path that does not
    /// exist yet).
    pub fn new(kind: &str, name: &str, create: bool) -> Self {
        let d = std::env::temp_dir().join(format!("reentry-{kind}-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        if create {
            std::fs::create_dir_all(&d).expect("a scratch directory");
        }
        Self(d)
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<OsStr> for Scratch {
    fn as_ref(&self) -> &OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
