//! The map parser on any text: a map or a one-line error, never a panic; a map that parses
//! derives at a coarse resolution (or refuses the grid) without panicking either.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roc_core::{DeriveOptions, Map, QualitativeMap};

fuzz_target!(|text: &str| {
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
});
