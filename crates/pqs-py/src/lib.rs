//! # pqs-py: the `pqs` Python package
//!
//! Thin pyo3 bindings over `roc-core`, `pqs-filter` and `pqs-cli`: they convert arguments and
//! results between Python and Rust and release the GIL while Rust computes; every computation
//! is the library's. Built into a wheel by maturin (see `pyproject.toml`); the extension is
//! `pqs._pqs`, re-exported by `python/pqs/__init__.py`.

mod convert;
mod errors;
mod filter;
mod learn;
mod map;
mod replay;
mod simulate;

use pyo3::prelude::*;

/// The extension module `pqs._pqs`.
#[pymodule]
fn _pqs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<map::PyMap>()?;
    m.add_class::<map::PyRegion>()?;
    m.add_class::<filter::PyFilter>()?;
    m.add_class::<replay::PyReplay>()?;
    m.add_function(wrap_pyfunction!(replay::replay, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(learn::learn_map, m)?)?;
    m.add("MapError", py.get_type::<errors::MapError>())?;
    m.add("LogError", py.get_type::<errors::LogError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    Ok(())
}
