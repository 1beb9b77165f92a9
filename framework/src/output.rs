//! Run folders, written atomically.
//!
//! Everything goes into a hidden staging folder next to the target
//! (`.NAME.staging-PID`); [`RunDir::commit`] renames it into place. A run that
//! fails (or is interrupted) leaves no half-written run folder behind: the
//! staging folder is removed when the [`RunDir`] is dropped uncommitted.

use crate::error::{ConfigError, Error};
use std::path::{Path, PathBuf};

/// A run folder being written.
#[derive(Debug)]
pub struct RunDir {
    target: PathBuf,
    staging: PathBuf,
    force: bool,
    committed: bool,
}

impl RunDir {
    /// Starts a run folder at `target`. An existing folder is an error unless `force`.
    pub fn create(target: &Path, force: bool) -> Result<Self, Error> {
        if target.exists() && !force {
            return Err(Error::Config(ConfigError::Usage(format!(
                "run folder {} already exists; choose another --out or pass --force to replace it",
                target.display()
            ))));
        }
        let name = target.file_name().map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned());
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let staging = parent.join(format!(".{name}.staging-{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(|e| Error::io(&staging, e))?;
        }
        std::fs::create_dir_all(&staging).map_err(|e| Error::io(&staging, e))?;
        Ok(Self { target: target.to_path_buf(), staging, force, committed: false })
    }

    /// Where the folder is being written (the hidden staging folder) until
    /// [`RunDir::commit`] moves it into place.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Writes `bytes` to `relative` inside the run folder (parents created).
    pub fn write(&self, relative: &str, bytes: &[u8]) -> Result<(), Error> {
        let path = self.staging.join(relative);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        std::fs::write(&path, bytes).map_err(|e| Error::io(self.target.join(relative), e))
    }

    /// Moves the finished folder into place (replacing an old one if forced).
    pub fn commit(mut self) -> Result<PathBuf, Error> {
        if self.target.exists() {
            if !self.force {
                return Err(Error::Config(ConfigError::Usage(format!(
                    "run folder {} appeared while running; pass --force to replace it",
                    self.target.display()
                ))));
            }
            std::fs::remove_dir_all(&self.target).map_err(|e| Error::io(&self.target, e))?;
        }
        std::fs::rename(&self.staging, &self.target).map_err(|e| Error::io(&self.target, e))?;
        self.committed = true;
        Ok(self.target.clone())
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: a staging folder we cannot remove is only litter,
            // and the run already reports its own error.
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let name = path.file_name().map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_run_leaves_nothing() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        {
            let r = RunDir::create(&target, false).unwrap();
            r.write("a/b.txt", b"x").unwrap();
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }

    #[test]
    fn existing_folder_needs_force() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        let r = RunDir::create(&target, false).unwrap();
        r.write("x.txt", b"1").unwrap();
        r.commit().unwrap();
        assert!(matches!(RunDir::create(&target, false), Err(Error::Config(ConfigError::Usage(_)))));
        let r = RunDir::create(&target, true).unwrap();
        r.write("y.txt", b"2").unwrap();
        r.commit().unwrap();
        assert!(target.join("y.txt").exists());
        assert!(!target.join("x.txt").exists());
    }
}
