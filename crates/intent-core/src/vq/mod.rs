//! Vector quantisation: LBG codebooks and nearest-codeword encoding.
//!
//! - [`Codebook`]: a validated view of row-major codewords with exact
//!   nearest-codeword search ([`squared_distance`], ties to the lowest
//!   index) and fast batch encoding with identical results.
//! - [`PreparedCodebook`]: the same codewords sorted by norm in a caller
//!   buffer, searched one input against 8 codewords per pass with exact
//!   norm-bound pruning; identical results, faster on large codebooks.
//! - [`train`]: Linde–Buzo–Gray training (Linde, Buzo & Gray, "An algorithm
//!   for vector quantizer design", IEEE Trans. Commun. 28(1), 1980) into
//!   caller buffers.

mod codebook;
pub mod lbg;
mod prepared;

pub use codebook::{squared_distance, Codebook, Nearest, MAX_CODEWORDS};
pub use lbg::{
    required_history_len, train, LbgParams, LbgReport, LbgStep, LbgWorkspace, SplitSchedule,
    WorkspaceLen,
};
pub use prepared::{PreparedCodebook, LANES};
