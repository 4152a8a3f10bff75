//! Multi-stream discrete hidden Markov models (paper §3.2; Rabiner 1989).
//!
//! A model has N states and S independent observation streams, stream s
//! with an alphabet of M_s symbols; the emission of a symbol tuple is
//! b_j(O_t) = Π_s b_j^s(O_t^s) (paper eq. 7). All sizes are run-time values:
//! a model is a validated view ([`HmmView`], [`HmmMut`]) over caller slices
//! (layout in [`model`]), observations are `u16` symbol tuples given as a
//! slice or a ring buffer ([`Window`], [`SymbolRing`]), and every routine
//! takes its scratch memory from the caller (lengths from [`workspace`]).
//! Nothing here allocates or panics.
//!
//! - [`log_likelihood`]: scaled forward scoring, ln P(O | model), −∞ for an
//!   impossible sequence; [`log_likelihood_log_space`] its log-space twin.
//! - [`forward_scaled`], [`backward_scaled`], [`posteriors`]: the scaled
//!   lattices and state posteriors.
//! - [`baum_welch`]: training over many sequences of different lengths.
//! - [`accumulate_emission_counts`], [`map_emissions`]: MAP re-estimation
//!   of the emissions against a population model (adaptation to a person).
//! - [`viterbi`]: the most likely state path.
//! - [`Classifier`]: C class models, priors, posteriors, argmax;
//!   [`confusion_matrix`], [`accuracy`].
//! - [`init_random`]: a deterministic initial model from a seed.
//!
//! # Examples
//! Train a two-stream left-right model and score a window:
//! ```
//! use intent_core::hmm::*;
//! let symbols_per_stream = [4usize, 4];
//! let shape = Shape::new(3, &symbols_per_stream).unwrap();
//! let (mut start, mut trans, mut emis) = ([0.0; 3], [0.0; 9], [0.0; 24]);
//! init_random(&shape, Topology::default(), 7, &mut start, &mut trans, &mut emis).unwrap();
//! // Two sequences (lengths 3 and 2) of symbol pairs, back to back.
//! let symbols = [0u16, 1, 0, 1, 2, 3, 3, 3, 3, 2];
//! let lengths = [3usize, 2];
//! let data = Sequences::new(&symbols, &lengths, 2).unwrap();
//! let mut workspace = [0.0; 128];
//! assert!(workspace.len() >= baum_welch_workspace_len(&shape, data.max_len()));
//! let mut history = [0.0; 20];
//! let settings = BaumWelchSettings { max_iterations: 20, ..Default::default() };
//! let mut model = HmmMut::new(shape, &mut start, &mut trans, &mut emis).unwrap();
//! let report = baum_welch(&mut model, &data, &settings, &mut workspace, &mut history).unwrap();
//! assert!(report.iterations >= 1);
//! let view = model.view();
//! let mut work = [0.0; 6];
//! let ll = log_likelihood(&view, &Window::new(&symbols[..6], 2).unwrap(), &mut work).unwrap();
//! assert!(ll.is_finite() && ll < 0.0);
//! ```

pub mod adapt;
pub mod backward;
pub mod baum_welch;
pub mod classifier;
pub mod forward;
pub mod model;
pub mod viterbi;
pub mod window;
pub mod workspace;

pub use adapt::{accumulate_emission_counts, map_emissions};
pub use backward::{backward_scaled, forward_scaled, posteriors};
pub use baum_welch::{
    baum_welch, BaumWelchReport, BaumWelchSettings, Sequences, DEFAULT_EMISSION_PSEUDO_COUNT,
    DEFAULT_MAX_ITERATIONS, DEFAULT_TOL,
};
pub use classifier::{
    accuracy, check_log_weights, confusion_matrix, posteriors_from_log_likelihoods,
    uniform_log_priors, Classifier, DEFAULT_CLASS_COUNT, DEFAULT_CLASS_NAMES,
};
pub use forward::{log_likelihood, log_likelihood_log_space};
pub use model::{init_random, HmmMut, HmmView, Shape, Topology, MAX_SYMBOLS, STOCHASTIC_TOLERANCE};
pub use viterbi::viterbi;
pub use window::{SymbolRing, Window};
pub use workspace::{
    backward_workspace_len, baum_welch_workspace_len, emission_counts_workspace_len,
    forward_workspace_len, posteriors_workspace_len, viterbi_backpointers_len,
    viterbi_workspace_len,
};
