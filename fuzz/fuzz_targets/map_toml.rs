//! The map parser on any text: a map or a one-line error, never a panic; a map that parses
//! derives at a coarse resolution (or refuses the grid) without panicking either.
#![cfg_attr(not(test), no_main)]

use libfuzzer_sys::fuzz_target;
use roc_core::{DeriveOptions, Map, QualitativeMap};

fuzz_target!(|text: &str| check(text));

fn check(text: &str) {
    match Map::from_toml(text) {
        Ok(map) => {
            // Deriving is the slow part: only small maps, coarsely, so the fuzzer keeps its pace.
            if map.landmarks().len() <= 4 {
                let _ = QualitativeMap::derive_with(
                    map,
                    DeriveOptions {
                        resolution: 0.5,
                        ..Default::default()
                    },
                );
            }
        }
        Err(e) => assert!(!e.to_string().contains('\n'), "one-line errors: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// The seed corpus `scripts/fuzz.sh` starts from: the shipped maps and the bad ones.
    #[test]
    fn seed_maps_parse_or_fail_in_one_line() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut seen = 0;
        for dir in ["maps", "tests/bad/maps"] {
            for entry in std::fs::read_dir(root.join(dir)).expect("map directory") {
                let path = entry.expect("directory entry").path();
                if path.extension().is_some_and(|e| e == "toml") {
                    // Some bad maps are not UTF-8: the fuzzer hands the target only text.
                    let bytes = std::fs::read(&path).expect("map file");
                    super::check(&String::from_utf8_lossy(&bytes));
                    super::check(&String::from_utf8_lossy(&bytes[..bytes.len() / 2]));
                    seen += 1;
                }
            }
        }
        assert!(seen >= 5, "found {seen} maps");
    }
}
