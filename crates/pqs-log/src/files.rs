//! The files around a log: map and model files read with errors that name them, the log
//! opened for streaming, and outputs written atomically (a temporary file beside the target,
//! renamed when complete, so an interrupted run never leaves a half-written file under the
//! asked-for name).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use pqs_filter::LearnedModels;
use roc_core::{DeriveOptions, Map, QualitativeMap};

use crate::LogError;

/// Opens a log for streaming; its size is for a progress bar (0 if unknown).
pub fn open_log(path: &Path) -> Result<(File, u64), LogError> {
    let file = File::open(path).map_err(|source| LogError::File {
        action: "open",
        path: path.to_owned(),
        source,
    })?;
    let metadata = file.metadata().ok();
    if metadata.as_ref().is_some_and(|m| m.is_dir()) {
        return Err(LogError::Directory {
            path: path.to_owned(),
        });
    }
    let size = metadata.map(|m| m.len()).unwrap_or(0);
    Ok((file, size))
}

/// Reads and validates a map file.
pub fn load_map(path: &Path) -> Result<Map, LogError> {
    let text = std::fs::read_to_string(path).map_err(|source| LogError::File {
        action: "read map",
        path: path.to_owned(),
        source,
    })?;
    Map::from_toml(&text).map_err(|source| LogError::MapFile {
        path: path.to_owned(),
        source,
    })
}

/// Reads a map file and derives its regions.
pub fn load_qualitative_map(
    path: &Path,
    options: DeriveOptions,
) -> Result<QualitativeMap, LogError> {
    let map = load_map(path)?;
    QualitativeMap::derive_with(map, options).map_err(|source| LogError::DeriveFile {
        path: path.to_owned(),
        source,
    })
}

/// Reads models saved by `pqs fit`.
pub fn load_models(path: &Path) -> Result<LearnedModels, LogError> {
    let text = std::fs::read_to_string(path).map_err(|source| LogError::File {
        action: "read models",
        path: path.to_owned(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| LogError::ModelsFile {
        path: path.to_owned(),
        source,
    })
}

/// A file being written; renamed into place by [`AtomicFile::commit`], removed if dropped.
pub struct AtomicFile {
    target: PathBuf,
    temporary: PathBuf,
    file: File,
    committed: bool,
}

/// A failure to write `target`.
fn write_error(target: &Path, source: std::io::Error) -> LogError {
    LogError::File {
        action: "write",
        path: target.to_owned(),
        source,
    }
}

/// Whether `path` can be written, checked by creating (and removing) its temporary: for
/// outputs written only after a long run.
pub fn check_writable(path: &Path) -> Result<(), LogError> {
    AtomicFile::create(path).map(drop)
}

impl AtomicFile {
    /// Creates `.<name>.tmp<pid>` beside `target`.
    pub fn create(target: &Path) -> Result<AtomicFile, LogError> {
        let dir = target
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = target.file_name().ok_or_else(|| LogError::NotAFileName {
            path: target.to_owned(),
        })?;
        let prefix = format!(".{}.tmp", name.to_string_lossy());
        remove_stale_temporaries(dir, &prefix);
        let temporary = dir.join(format!("{prefix}{}", std::process::id()));
        let file = File::create(&temporary).map_err(|e| write_error(target, e))?;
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
    pub fn commit(mut self) -> Result<(), LogError> {
        let result = (|| -> std::io::Result<()> {
            self.file.flush()?;
            self.file.sync_all()?;
            std::fs::rename(&self.temporary, &self.target)
        })();
        result.map_err(|e| write_error(&self.target, e))?;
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
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), LogError> {
    let mut out = AtomicFile::create(path)?;
    out.file()
        .write_all(bytes)
        .map_err(|e| write_error(path, e))?;
    out.commit()
}
