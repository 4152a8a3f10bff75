//! Model shape, topology, validated parameter views and seeded initialisation.
//!
//! A multi-stream discrete HMM (paper §3.2; Rabiner 1989 §II–III) with N
//! states and S independent observation streams, stream s having M_s symbols,
//! is held in three caller-owned `f64` slices:
//!
//! - `start`: π, N entries, π_i = P(q_0 = i);
//! - `transition`: A, N×N row-major, `transition[i * N + j]` = a_ij = P(q_{t+1} = j | q_t = i);
//! - `emission`: the S emission matrices B^s (each N×M_s row-major) stored one
//!   after the other: `emission[offset(s) + j * M_s + k]` = b_j^s(k), with
//!   offset(s) = N · (M_0 + … + M_{s−1}) ([`Shape::emission_offset`]).
//!
//! The emission of a symbol tuple is the product over the streams,
//! b_j(O_t) = Π_s b_j^s(O_t^s) (paper eq. 7): the streams are independent given
//! the state.

use crate::error::check_finite_f64;
use crate::rng::SplitMix64;
use crate::Error;

/// Largest allowed |Σ row − 1| for a probability row (start vector, a row of
/// the transition matrix or of an emission matrix), absolute.
///
/// 1e-6 accepts rows that were normalised in `f32` (each entry carries a
/// relative rounding of 6e-8; a 256-symbol row sums to one within a few 1e-7)
/// and rows written to text with 7 significant digits, and still rejects every
/// real mistake (an unnormalised count row, a missing entry). Rows produced by
/// this crate sum to one within a few 1e-16.
pub const STOCHASTIC_TOLERANCE: f64 = 1e-6;

/// Largest alphabet of one stream: symbols are `u16`.
pub const MAX_SYMBOLS: usize = 1 << 16;

/// The sizes of a model: N states and, per stream, its alphabet size M_s.
///
/// A `Shape` borrows the per-stream alphabet sizes, so it is `Copy` and costs
/// nothing to pass around.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape<'a> {
    n_states: usize,
    n_symbols: &'a [usize],
    emission_len: usize,
}

impl<'a> Shape<'a> {
    /// A shape of `n_states` states and `n_symbols.len()` streams, stream s
    /// having `n_symbols[s]` symbols.
    ///
    /// # Errors
    /// [`Error::ZeroSize`] if `n_states` or an alphabet size is 0,
    /// [`Error::Empty`] if there is no stream, [`Error::OutOfRange`] if an
    /// alphabet is larger than [`MAX_SYMBOLS`] or the parameter count
    /// overflows `usize`.
    pub fn new(n_states: usize, n_symbols: &'a [usize]) -> Result<Self, Error> {
        if n_states == 0 {
            return Err(Error::ZeroSize { what: "n_states" });
        }
        if n_symbols.is_empty() {
            return Err(Error::Empty {
                what: "n_symbols (streams)",
            });
        }
        let mut total: usize = 0;
        for &m in n_symbols {
            if m == 0 {
                return Err(Error::ZeroSize {
                    what: "n_symbols[s]",
                });
            }
            if m > MAX_SYMBOLS {
                return Err(Error::OutOfRange {
                    what: "n_symbols[s] (at most 65536: symbols are u16)",
                });
            }
            total = total.checked_add(m).ok_or(Error::OutOfRange {
                what: "total symbol count",
            })?;
        }
        let emission_len = total.checked_mul(n_states).ok_or(Error::OutOfRange {
            what: "emission parameter count",
        })?;
        n_states.checked_mul(n_states).ok_or(Error::OutOfRange {
            what: "transition parameter count",
        })?;
        Ok(Self {
            n_states,
            n_symbols,
            emission_len,
        })
    }

    /// Number of hidden states N.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of observation streams S.
    pub fn n_streams(&self) -> usize {
        self.n_symbols.len()
    }

    /// Alphabet sizes M_s, one per stream.
    pub fn n_symbols(&self) -> &'a [usize] {
        self.n_symbols
    }

    /// Length of the start vector: N.
    pub fn start_len(&self) -> usize {
        self.n_states
    }

    /// Length of the row-major transition matrix: N².
    pub fn transition_len(&self) -> usize {
        self.n_states * self.n_states
    }

    /// Length of the concatenated emission matrices: N · Σ_s M_s.
    pub fn emission_len(&self) -> usize {
        self.emission_len
    }

    /// Offset of stream `s`'s N×M_s matrix inside the emission slice:
    /// N · (M_0 + … + M_{s−1}); `emission_len()` for `s >= S`.
    pub fn emission_offset(&self, s: usize) -> usize {
        let end = s.min(self.n_symbols.len());
        self.n_symbols[..end].iter().sum::<usize>() * self.n_states
    }

    /// Whether two shapes accept the same observations (same streams with the
    /// same alphabets); the state counts may differ.
    pub fn same_alphabets(&self, other: &Shape<'_>) -> bool {
        self.n_symbols == other.n_symbols
    }
}

/// Which transitions a model may have; the others are structural zeros that
/// training never makes non-zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Topology {
    /// Left-right (Bakis) model: a_ij = 0 unless i ≤ j ≤ i + `max_jump`; the
    /// paper's model is left-right with `max_jump` = 1 (Fig. 5).
    LeftRight {
        /// Largest forward jump in states per step (1: stay or go to the next state).
        max_jump: usize,
    },
    /// Every transition allowed.
    Ergodic,
}

impl Default for Topology {
    /// The paper's topology: left-right with a maximum jump of one state.
    fn default() -> Self {
        Topology::LeftRight { max_jump: 1 }
    }
}

impl Topology {
    /// Whether the transition i → j is allowed.
    pub fn allows(&self, i: usize, j: usize) -> bool {
        match *self {
            Topology::LeftRight { max_jump } => j >= i && j - i <= max_jump,
            Topology::Ergodic => true,
        }
    }

    /// Checks that `model` has no non-zero transition this topology forbids.
    ///
    /// # Errors
    /// [`Error::StructuralZeroViolated`] naming the first offending entry.
    pub fn check(&self, model: &HmmView<'_>) -> Result<(), Error> {
        let n = model.shape.n_states;
        for i in 0..n {
            for j in 0..n {
                if !self.allows(i, j) && model.transition[i * n + j] != 0.0 {
                    return Err(Error::StructuralZeroViolated {
                        what: "transition",
                        row: i,
                        col: j,
                    });
                }
            }
        }
        Ok(())
    }
}

fn check_len(what: &'static str, expected: usize, actual: usize) -> Result<(), Error> {
    if expected == actual {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            what,
            expected,
            actual,
        })
    }
}

/// Checks that `values` holds probability rows of length `cols`, numbering
/// them from `first_row` in errors.
fn check_rows(
    what: &'static str,
    values: &[f64],
    cols: usize,
    first_row: usize,
) -> Result<(), Error> {
    for (k, r) in values.chunks_exact(cols).enumerate() {
        let row = first_row + k;
        let mut sum = 0.0;
        for &p in r {
            if p < 0.0 {
                return Err(Error::NotStochastic { what, row });
            }
            sum += p;
        }
        if (sum - 1.0).abs() > STOCHASTIC_TOLERANCE {
            return Err(Error::NotStochastic { what, row });
        }
    }
    Ok(())
}

fn validate(
    shape: &Shape<'_>,
    start: &[f64],
    transition: &[f64],
    emission: &[f64],
) -> Result<(), Error> {
    check_len("start", shape.start_len(), start.len())?;
    check_len("transition", shape.transition_len(), transition.len())?;
    check_len("emission", shape.emission_len(), emission.len())?;
    check_finite_f64("start", start)?;
    check_finite_f64("transition", transition)?;
    check_finite_f64("emission", emission)?;
    check_rows("start", start, shape.n_states, 0)?;
    check_rows("transition", transition, shape.n_states, 0)?;
    let mut offset = 0;
    for (s, &m) in shape.n_symbols.iter().enumerate() {
        let len = shape.n_states * m;
        check_rows(
            "emission",
            &emission[offset..offset + len],
            m,
            s * shape.n_states,
        )?;
        offset += len;
    }
    Ok(())
}

/// A validated, read-only model over caller slices (layout in the [module
/// docs](self)).
///
/// Construction checks sizes, finiteness, non-negativity and that every row
/// sums to one within [`STOCHASTIC_TOLERANCE`]; every scoring routine can then
/// index without further checks.
#[derive(Clone, Copy, Debug)]
pub struct HmmView<'a> {
    pub(crate) shape: Shape<'a>,
    pub(crate) start: &'a [f64],
    pub(crate) transition: &'a [f64],
    pub(crate) emission: &'a [f64],
}

impl<'a> HmmView<'a> {
    /// A view of the model (π, A, B) of `shape`.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] for a slice of the wrong length,
    /// [`Error::NonFinite`] for a NaN or infinity (flat index into the
    /// slice), [`Error::NotStochastic`] for a negative entry or a row whose
    /// sum is not one; for emissions its `row` counts the rows of all streams
    /// in order (stream s, state j → N·s + j).
    ///
    /// # Examples
    /// ```
    /// use intent_core::hmm::{HmmView, Shape};
    /// let m = [2usize];
    /// let shape = Shape::new(2, &m).unwrap();
    /// let model = HmmView::new(shape, &[1.0, 0.0], &[0.9, 0.1, 0.0, 1.0], &[0.8, 0.2, 0.3, 0.7]);
    /// assert!(model.is_ok());
    /// ```
    pub fn new(
        shape: Shape<'a>,
        start: &'a [f64],
        transition: &'a [f64],
        emission: &'a [f64],
    ) -> Result<Self, Error> {
        validate(&shape, start, transition, emission)?;
        Ok(Self {
            shape,
            start,
            transition,
            emission,
        })
    }

    /// The model's sizes.
    pub fn shape(&self) -> Shape<'a> {
        self.shape
    }

    /// Number of states N.
    pub fn n_states(&self) -> usize {
        self.shape.n_states
    }

    /// Number of streams S.
    pub fn n_streams(&self) -> usize {
        self.shape.n_streams()
    }

    /// The start vector π (N).
    pub fn start(&self) -> &'a [f64] {
        self.start
    }

    /// The transition matrix A (N×N row-major).
    pub fn transition(&self) -> &'a [f64] {
        self.transition
    }

    /// All emission matrices, concatenated (N·Σ M_s).
    pub fn emission(&self) -> &'a [f64] {
        self.emission
    }

    /// Stream `s`'s emission matrix B^s (N×M_s row-major), or `None` if
    /// `s >= S`.
    pub fn emission_stream(&self, s: usize) -> Option<&'a [f64]> {
        let m = *self.shape.n_symbols.get(s)?;
        let off = self.shape.emission_offset(s);
        self.emission.get(off..off + self.shape.n_states * m)
    }
}

/// A validated model over mutable caller slices, for training.
///
/// Same layout and checks as [`HmmView`]; only the routines of this crate
/// write through it, and they keep it valid.
#[derive(Debug)]
pub struct HmmMut<'a> {
    pub(crate) shape: Shape<'a>,
    pub(crate) start: &'a mut [f64],
    pub(crate) transition: &'a mut [f64],
    pub(crate) emission: &'a mut [f64],
}

impl<'a> HmmMut<'a> {
    /// A mutable view of the model (π, A, B) of `shape`.
    ///
    /// # Errors
    /// As [`HmmView::new`].
    pub fn new(
        shape: Shape<'a>,
        start: &'a mut [f64],
        transition: &'a mut [f64],
        emission: &'a mut [f64],
    ) -> Result<Self, Error> {
        validate(&shape, start, transition, emission)?;
        Ok(Self {
            shape,
            start,
            transition,
            emission,
        })
    }

    /// The model's sizes.
    pub fn shape(&self) -> Shape<'a> {
        self.shape
    }

    /// A read-only view of the current parameters.
    pub fn view(&self) -> HmmView<'_> {
        HmmView {
            shape: self.shape,
            start: self.start,
            transition: self.transition,
            emission: self.emission,
        }
    }
}

/// Lower end of the uniform draw for every free parameter in
/// [`init_random`]: draws lie in [0.5, 1.5) before normalisation, so no free
/// entry starts near zero (an entry at zero would stay there under Baum–Welch).
const INIT_LOW: f64 = 0.5;

/// Writes `row[k] = draw` for the allowed entries (`allowed(k)`), 0 elsewhere,
/// then normalises the row.
fn random_row(rng: &mut SplitMix64, row: &mut [f64], allowed: impl Fn(usize) -> bool) {
    let mut sum = 0.0;
    for (k, v) in row.iter_mut().enumerate() {
        *v = if allowed(k) {
            INIT_LOW + rng.next_f64()
        } else {
            0.0
        };
        sum += *v;
    }
    // Every row of every topology has at least one allowed entry (the self
    // transition, or any symbol), so sum >= 0.5.
    for v in row.iter_mut() {
        *v /= sum;
    }
}

/// Fills `start`, `transition` and `emission` with a deterministic random
/// model of `shape` and `topology` drawn from `seed`.
///
/// The scheme (stable across versions and targets, SplitMix64 from
/// [`crate::rng`]): one generator seeded with `seed`; every free entry gets
/// 0.5 + U[0, 1) and each row is then divided by its sum; entries the topology
/// forbids are exactly 0 and consume no draw. Order of draws:
/// 1. start: left-right models start in state 0 (π = e_0, no draw); ergodic
///    models draw a random row;
/// 2. the transition rows 0..N in order;
/// 3. the emission matrices stream by stream, each row by row.
///
/// # Errors
/// [`Error::LengthMismatch`] if a slice does not match `shape`.
pub fn init_random(
    shape: &Shape<'_>,
    topology: Topology,
    seed: u64,
    start: &mut [f64],
    transition: &mut [f64],
    emission: &mut [f64],
) -> Result<(), Error> {
    check_len("start", shape.start_len(), start.len())?;
    check_len("transition", shape.transition_len(), transition.len())?;
    check_len("emission", shape.emission_len(), emission.len())?;
    let n = shape.n_states;
    let mut rng = SplitMix64::new(seed);
    match topology {
        Topology::LeftRight { .. } => {
            start.fill(0.0);
            start[0] = 1.0;
        }
        Topology::Ergodic => random_row(&mut rng, start, |_| true),
    }
    for (i, row) in transition.chunks_exact_mut(n).enumerate() {
        random_row(&mut rng, row, |j| topology.allows(i, j));
    }
    let mut offset = 0;
    for &m in shape.n_symbols {
        let len = n * m;
        for row in emission[offset..offset + len].chunks_exact_mut(m) {
            random_row(&mut rng, row, |_| true);
        }
        offset += len;
    }
    Ok(())
}
