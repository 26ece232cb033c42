//! Reading map files: the CLI's I/O around `roc_core::Map::from_toml`.

use std::path::Path;

use anyhow::{Context, Result};
use roc_core::{DeriveOptions, Map, QualitativeMap};

/// Reads and validates a map file; errors name the file.
pub fn load_map(path: &Path) -> Result<Map> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read map {}", path.display()))?;
    Map::from_toml(&text).with_context(|| path.display().to_string())
}

/// Reads a map file and derives its regions.
pub fn load_qualitative_map(path: &Path, options: DeriveOptions) -> Result<QualitativeMap> {
    let map = load_map(path)?;
    QualitativeMap::derive_with(map, options)
        .with_context(|| format!("{}: cannot derive regions", path.display()))
}
