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
    write_atomically(path, json_text(value)?.as_bytes())
}

/// The text [`write_json`] writes: pretty JSON with a final newline (what a script gets from
/// the Python package is byte for byte the file).
pub fn json_text(value: &impl serde::Serialize) -> Result<String> {
    let mut json = serde_json::to_string_pretty(value)?;
    json.push('\n');
    Ok(json)
}

/// What a staging folder's name says after `.NAME.`, before `-PID`.
const STAGING: &str = "partial";
/// Likewise for the previous output, moved aside while the new one is published.
const SET_ASIDE: &str = "old";

/// Removes the staging folders and set-aside outputs of `name` (`.NAME.partial-PID`,
/// `.NAME.old-PID`) whose process is gone: a run killed outright (SIGKILL, a node lost) runs no
/// destructor, so its folder stays until the next run for the same output removes it here. A
/// process is alive while `/proc/PID` exists; where there is no `/proc`, nothing is removed.
fn remove_abandoned(parent: &Path, name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file
            .to_str()
            .and_then(|f| f.strip_prefix(&format!(".{name}.")))
        else {
            continue;
        };
        let pid = [STAGING, SET_ASIDE].iter().find_map(|kind| {
            rest.strip_prefix(kind)?
                .strip_prefix('-')?
                .parse::<u32>()
                .ok()
        });
        if pid.is_some_and(|pid| !Path::new(&format!("/proc/{pid}")).exists()) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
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
        remove_abandoned(parent, &name);
        let staging = parent.join(format!(".{name}.{STAGING}-{}", std::process::id()));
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
        let name = self
            .target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned());
        let parent = self.staging.parent().unwrap_or(Path::new("."));
        let old = parent.join(format!(
            ".{}.{SET_ASIDE}-{}",
            name.unwrap_or_default(),
            std::process::id()
        ));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_staging_removes_the_folders_of_runs_that_are_gone_and_only_those() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out");
        // A process id no system hands out (Linux's largest is 2^22), one that runs (ours),
        // and a name that only looks like the pattern.
        let dead = dir.path().join(".out.partial-4294967295");
        let dead_old = dir.path().join(".out.old-4294967295");
        let alive = dir.path().join(format!(".out.old-{}", std::process::id()));
        let other = dir.path().join(".outer.partial-4294967295");
        for folder in [&dead, &dead_old, &alive, &other] {
            std::fs::create_dir(folder).unwrap();
            std::fs::write(folder.join("half.png"), b"x").unwrap();
        }
        let staged = StagedDir::new(&target, false).unwrap();
        assert!(
            !dead.exists() && !dead_old.exists(),
            "the killed run's folders stay"
        );
        assert!(alive.exists(), "a running process's folder was removed");
        assert!(other.exists(), "another output's folder was removed");
        std::fs::write(staged.path().join("done"), b"1").unwrap();
        staged.publish().unwrap();
        assert!(target.join("done").is_file());
    }
}
