//! Writing to standard output without `println!`'s panic when the reader has gone away
//! (`pqs map info big.toml | head`): a closed pipe becomes [`Closed`], which `main` turns into
//! a quiet exit 0, as `cat` and ripgrep end when their reader stops reading.

use std::fmt;
use std::io::{self, Write};

/// Standard output was closed by its reader (a broken pipe): not a failure of the command.
#[derive(Debug, thiserror::Error)]
#[error("standard output was closed")]
pub struct Closed;

/// Writes `args` to standard output; a broken pipe is [`Closed`], any other error is reported.
pub fn write(args: fmt::Arguments<'_>) -> anyhow::Result<()> {
    let mut out = io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.flush())
        .map_err(from_io)
}

/// A write error on standard output as the command's error: [`Closed`] for a broken pipe.
pub fn from_io(e: io::Error) -> anyhow::Error {
    if e.kind() == io::ErrorKind::BrokenPipe {
        anyhow::Error::new(Closed)
    } else {
        anyhow::Error::new(e).context("cannot write to stdout")
    }
}

/// `print!` that returns the error (use with `?`).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!($($arg)*))
    };
}

/// `println!` that returns the error (use with `?`).
macro_rules! outln {
    () => {
        $crate::stdout::write(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, outln};
