//! The one error type of the core.

use core::fmt;

/// Everything that can go wrong in `intent-core`.
///
/// Every public function checks its sizes and values at entry and returns one
/// of these instead of panicking. The type is `Copy` and carries only numbers
/// and static names, so it costs nothing to return from a servo loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// A buffer or slice named `what` holds `actual` elements where exactly
    /// `expected` are needed. Fix: size it with the matching `required_len` query.
    LengthMismatch {
        /// Name of the argument.
        what: &'static str,
        /// Elements needed.
        expected: usize,
        /// Elements given.
        actual: usize,
    },
    /// A caller buffer (workspace, output) named `what` is too small.
    BufferTooSmall {
        /// Name of the argument.
        what: &'static str,
        /// Minimum elements needed.
        required: usize,
        /// Elements given.
        actual: usize,
    },
    /// The input named `what` holds a NaN or an infinity at `index`.
    NonFinite {
        /// Name of the argument.
        what: &'static str,
        /// Flat index of the first offending value.
        index: usize,
    },
    /// The input named `what` is empty but at least one element is needed.
    Empty {
        /// Name of the argument.
        what: &'static str,
    },
    /// A size parameter named `what` is zero where it must be at least one.
    ZeroSize {
        /// Name of the parameter.
        what: &'static str,
    },
    /// The frame length is not a supported power of two (8, 16, 32, 64, 128 or 256).
    UnsupportedFrameLength {
        /// Frame length given, in samples.
        frame_len: usize,
    },
    /// The hop is zero or longer than the frame.
    InvalidHop {
        /// Hop given, in samples.
        hop: usize,
        /// Frame length, in samples.
        frame_len: usize,
    },
    /// Fewer training vectors than codewords were given.
    TooFewVectors {
        /// Training vectors given.
        vectors: usize,
        /// Codewords asked for.
        codewords: usize,
    },
    /// A symbol is outside its stream's alphabet.
    SymbolOutOfRange {
        /// Stream index.
        stream: usize,
        /// Time step (or flat position) of the symbol.
        position: usize,
        /// The symbol.
        symbol: usize,
        /// Alphabet size of that stream.
        n_symbols: usize,
    },
    /// A probability vector named `what` (row `row`) does not sum to one
    /// within the tolerance, or holds a negative entry.
    NotStochastic {
        /// Name of the parameter (start, transition, emission).
        what: &'static str,
        /// Row index (state), or 0 for a vector.
        row: usize,
    },
    /// A parameter that the topology fixes at zero is non-zero.
    StructuralZeroViolated {
        /// Name of the parameter.
        what: &'static str,
        /// Row index.
        row: usize,
        /// Column index.
        col: usize,
    },
    /// A scalar parameter named `what` is outside its allowed range.
    OutOfRange {
        /// Name of the parameter.
        what: &'static str,
    },
    /// Two inputs that must agree in a count disagree (for example the number
    /// of streams of a sequence and of a model).
    Mismatch {
        /// What disagrees.
        what: &'static str,
        /// Count the model or first input has.
        expected: usize,
        /// Count the other input has.
        actual: usize,
    },
    /// Training sequence number `index` has probability zero under the
    /// current model, so it has no posterior to learn from. Fix: give the
    /// initial model no zero emission probabilities (for example with
    /// `hmm::init_random`) or train with a positive emission pseudo-count.
    ImpossibleSequence {
        /// Index of the sequence in the training set.
        index: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::LengthMismatch { what, expected, actual } => {
                write!(f, "`{what}` has {actual} elements, expected {expected}")
            }
            Error::BufferTooSmall { what, required, actual } => {
                write!(f, "`{what}` has {actual} elements, needs at least {required}")
            }
            Error::NonFinite { what, index } => {
                write!(f, "`{what}` holds a NaN or infinite value at index {index}")
            }
            Error::Empty { what } => write!(f, "`{what}` is empty"),
            Error::ZeroSize { what } => write!(f, "`{what}` must be at least 1"),
            Error::UnsupportedFrameLength { frame_len } => write!(
                f,
                "frame length {frame_len} is not supported (use 8, 16, 32, 64, 128 or 256)"
            ),
            Error::InvalidHop { hop, frame_len } => {
                write!(f, "hop {hop} must be between 1 and the frame length {frame_len}")
            }
            Error::TooFewVectors { vectors, codewords } => write!(
                f,
                "{vectors} training vectors cannot train {codewords} codewords (need at least as many vectors)"
            ),
            Error::SymbolOutOfRange { stream, position, symbol, n_symbols } => write!(
                f,
                "symbol {symbol} at position {position} of stream {stream} is outside 0..{n_symbols}"
            ),
            Error::NotStochastic { what, row } => write!(
                f,
                "`{what}` row {row} is not a probability vector (negative entry or sum not 1)"
            ),
            Error::StructuralZeroViolated { what, row, col } => write!(
                f,
                "`{what}`[{row}][{col}] must be zero for this topology"
            ),
            Error::OutOfRange { what } => write!(f, "`{what}` is out of its allowed range"),
            Error::Mismatch { what, expected, actual } => {
                write!(f, "{what}: expected {expected}, got {actual}")
            }
            Error::ImpossibleSequence { index } => write!(
                f,
                "training sequence {index} has probability zero under the current model"
            ),
        }
    }
}

impl core::error::Error for Error {}

/// Returns the index of the first non-finite value of `values`, as an error
/// naming `what`.
#[allow(dead_code)] // used by the psd, vq and hmm modules
pub(crate) fn check_finite_f32(what: &'static str, values: &[f32]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Returns the index of the first non-finite value of `values`, as an error
/// naming `what`.
#[allow(dead_code)] // used by the psd, vq and hmm modules
pub(crate) fn check_finite_f64(what: &'static str, values: &[f64]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { what, index }),
        None => Ok(()),
    }
}
