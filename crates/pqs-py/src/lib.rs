//! Python bindings of PQS. A placeholder until the Python issue: the crate links against the
//! library so the workspace builds as it will ship.

pub use roc_core::Map;
