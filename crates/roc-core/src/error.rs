//! The crate's one error type.

use thiserror::Error;

/// Why a map text could not become a [`crate::Map`].
///
/// Messages are one line and name the key at fault, so a caller can prefix the file name and
/// print them as they are.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapError {
    /// The text is not valid TOML for the map schema (syntax, a missing, unknown or mistyped key).
    #[error("{}{message}", location(*line, *column))]
    Parse {
        /// The parser's message, folded to one line.
        message: String,
        /// 1-based line of the offending text, when the parser gives a position.
        line: Option<usize>,
        /// 1-based column of the offending text, when the parser gives a position.
        column: Option<usize>,
    },
    /// A key parsed but its value breaks a rule of the map (overlap, non-convex, NaN, …).
    #[error("{}{key}: {problem}", location(*line, *column))]
    Invalid {
        /// The key at fault, as a TOML path such as `landmark[1].size`.
        key: String,
        /// What is wrong with it.
        problem: String,
        /// 1-based line of the key, when known.
        line: Option<usize>,
        /// 1-based column of the key, when known.
        column: Option<usize>,
    },
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("line {l}, column {c}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    }
}

impl MapError {
    /// An [`MapError::Invalid`] without a position.
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> Self {
        MapError::Invalid {
            key: key.into(),
            problem: problem.into(),
            line: None,
            column: None,
        }
    }
}
