//! Outputs written to a temporary file beside the target and renamed when complete, so an
//! interrupted run never leaves a half-written file under the asked-for name.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// A file being written; renamed into place by [`AtomicFile::commit`], removed if dropped.
pub struct AtomicFile {
    target: PathBuf,
    temporary: PathBuf,
    file: File,
    committed: bool,
}

impl AtomicFile {
    /// Creates `.<name>.tmp<pid>` beside `target`.
    pub fn create(target: &Path) -> Result<AtomicFile> {
        let dir = target
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = target
            .file_name()
            .with_context(|| format!("{} is not a file name", target.display()))?;
        let prefix = format!(".{}.tmp", name.to_string_lossy());
        remove_stale_temporaries(dir, &prefix);
        let temporary = dir.join(format!("{prefix}{}", std::process::id()));
        let file = File::create(&temporary)
            .with_context(|| format!("cannot write {}", target.display()))?;
        Ok(AtomicFile {
            target: target.to_owned(),
            temporary,
            file,
            committed: false,
        })
    }

    /// The open file (seekable, for MCAP writers).
    pub fn file(&mut self) -> &mut File {
        &mut self.file
    }

    /// Flushes, syncs and renames into place.
    pub fn commit(mut self) -> Result<()> {
        let result = (|| -> std::io::Result<()> {
            self.file.flush()?;
            self.file.sync_all()?;
            std::fs::rename(&self.temporary, &self.target)
        })();
        result.with_context(|| format!("cannot write {}", self.target.display()))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Removes `<prefix><pid>` files of processes that no longer run: what a run killed before it
/// could clean up (SIGKILL, power loss) left behind. Best effort; where `/proc` is missing,
/// nothing is removed.
fn remove_stale_temporaries(dir: &Path, prefix: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut out = AtomicFile::create(path)?;
    out.file()
        .write_all(bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    out.commit()
}
