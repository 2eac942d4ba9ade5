//! Writing outputs so that a failure never leaves a partial file behind.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// The folder `path` lies in (`.` for a bare name), created if missing: temporary siblings go
/// there, so the final rename never crosses file systems.
fn created_parent(path: &Path) -> Result<&Path> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."));
    std::fs::create_dir_all(parent)
        .with_context(|| format!("cannot create directory {}", parent.display()))?;
    Ok(parent)
}

/// Writes `bytes` to `path` through a temporary sibling file and a rename, so readers see either
/// the old file or the complete new one, never a truncated write.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let parent = created_parent(path)?;
    let file_name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = parent.join(format!(".{}.tmp", file_name.to_string_lossy()));
    let result = (|| -> std::io::Result<()> {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes `value` as pretty JSON with a final newline, atomically ([`write_atomically`]): every
/// JSON file lodplan writes (plans, manifests, fragments, reports).
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let mut json = serde_json::to_string_pretty(value)?;
    json.push('\n');
    write_atomically(path, json.as_bytes())
}

/// A directory that is filled under a temporary name and published by a rename, so that a
/// failed run leaves the previous output (or nothing) rather than half of a new one.
pub struct StagedDir {
    staging: std::path::PathBuf,
    target: std::path::PathBuf,
}

impl StagedDir {
    /// Refuses an existing, non-empty `target` unless `force`.
    pub fn new(target: &Path, force: bool) -> Result<Self> {
        let non_empty = std::fs::read_dir(target).is_ok_and(|mut d| d.next().is_some());
        if non_empty && !force {
            anyhow::bail!(
                "output directory {} exists and is not empty; pass --force to replace it",
                target.display()
            );
        }
        let name = target
            .file_name()
            .with_context(|| format!("{} is not a directory path", target.display()))?
            .to_string_lossy()
            .into_owned();
        let parent = created_parent(target)?;
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&staging);
        std::fs::create_dir(&staging)
            .with_context(|| format!("cannot create directory {}", staging.display()))?;
        Ok(Self {
            staging,
            target: target.to_path_buf(),
        })
    }

    /// Where files go until [`StagedDir::publish`].
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Replaces the target with the staged directory.
    pub fn publish(self) -> Result<()> {
        let old = self.staging.with_extension("old");
        let had_old = self.target.exists();
        if had_old {
            std::fs::rename(&self.target, &old)
                .with_context(|| format!("cannot move {} aside", self.target.display()))?;
        }
        std::fs::rename(&self.staging, &self.target)
            .with_context(|| format!("cannot publish {}", self.target.display()))?;
        if had_old {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("cannot remove {}", old.display()))?;
        }
        std::mem::forget(self);
        Ok(())
    }
}

impl Drop for StagedDir {
    /// An unpublished staging directory is removed: no partial output.
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}
