//! Linde–Buzo–Gray codebook training (Linde, Buzo & Gray, "An algorithm for
//! vector quantizer design", IEEE Trans. Commun. 28(1), 1980), in the
//! splitting form used by HTK and SPTK.
//!
//! 1. Start from one codeword: the global mean of the training vectors.
//! 2. Split: codeword c becomes c − p and c + p with
//!    pₖ = ε · max(|cₖ|, s), where ε = [`LbgParams::split_epsilon`] (relative)
//!    and s is an absolute floor, the root-mean-square deviation per
//!    component of the training set around its mean (so a zero component
//!    still splits, and the floor scales with the data). Which cells split is
//!    set by [`LbgParams::schedule`]: HTK/SPTK split every cell
//!    ([`SplitSchedule::Double`]); the default splits only the ⌈K/2⌉ cells
//!    with the largest total distortion per round
//!    ([`SplitSchedule::WorstHalf`]), so a size grows by about 1.5× and
//!    codewords go where the error is. Either way the last round splits only
//!    as many of the worst cells as are missing (ties to the lower index), so
//!    any size ≥ 1 is reached exactly.
//! 3. Lloyd iterations at that size: assign every vector to its nearest
//!    codeword, move every codeword to the centroid of its cell, until the
//!    relative improvement (D_prev − D)/D ≤ [`LbgParams::tol`] or
//!    [`LbgParams::max_iter`] iterations.
//!
//! Empty cells are never left dead: after every assignment an empty cell's
//! codeword is moved onto a training vector of the most populated cell (the
//! vector drawn with [`SplitMix64`] from those that differ from that cell's
//! codeword), which splits that cell, and the vectors are re-assigned.
//! Moving a codeword no vector uses cannot raise any vector's nearest
//! distance, so this never increases the distortion.
//!
//! **Monotonicity.** Within one codebook size the recorded distortion is
//! non-increasing, exactly (in the f64 values reported): an assignment never
//! raises it, the centroid step never raises it in exact arithmetic, and the
//! one place where f32 rounding of a centroid could raise it by a few ulps
//! (at the fixed point) is guarded: such a step is undone, the previous
//! codebook kept, and that size counts as converged. A split changes the
//! size and starts a new run of entries, which may be higher than the last
//! entry of the previous size.

use super::codebook::{squared_distance, Codebook, MAX_CODEWORDS};
use crate::error::check_finite_f32;
use crate::rng::SplitMix64;
use crate::Error;

/// Settings of [`train`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LbgParams {
    /// Codewords to train, 1 ..= [`MAX_CODEWORDS`] (any value, not only
    /// powers of two). Default 32.
    pub size: usize,
    /// Lloyd iterations allowed per codebook size. Default 100.
    pub max_iter: usize,
    /// Relative-improvement threshold: a size is converged when
    /// (D_prev − D)/D ≤ `tol` (dimensionless, ≥ 0). Default 1e-4.
    pub tol: f64,
    /// Relative split perturbation ε, in (0, 1) (dimensionless). Default 0.01.
    pub split_epsilon: f32,
    /// Seed of the [`SplitMix64`] that picks the vector an empty cell is
    /// refilled with.
    pub seed: u64,
    /// Which cells split in each round. Default [`SplitSchedule::WorstHalf`].
    pub schedule: SplitSchedule,
}

/// Which cells of a K-codeword codebook split in one LBG round.
///
/// On 20 000 vectors of a 24-cluster 9-D mixture (benches/vq.rs) `Double`
/// ended at a mean distortion of 0.0698 (32 codewords) and 0.0320 (256),
/// `WorstHalf` at 0.0447 and 0.0284: splitting every cell wastes codewords on
/// tight clusters that Lloyd iterations cannot move far enough.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SplitSchedule {
    /// Every cell splits (K → 2K), as in HTK and SPTK.
    Double,
    /// The ⌈K/2⌉ cells with the largest total distortion split (K → ≈1.5K).
    #[default]
    WorstHalf,
}

impl SplitSchedule {
    /// Cells to split at size `k` on the way to `size` (> k).
    fn splits(self, k: usize, size: usize) -> usize {
        let m = match self {
            SplitSchedule::Double => k,
            SplitSchedule::WorstHalf => k.div_ceil(2),
        };
        m.min(size - k)
    }
}

impl Default for LbgParams {
    fn default() -> Self {
        Self {
            size: 32,
            max_iter: 100,
            tol: 1e-4,
            split_epsilon: 0.01,
            seed: 0,
            schedule: SplitSchedule::WorstHalf,
        }
    }
}

/// One entry of the distortion history: the mean distortion after an
/// assignment at a given codebook size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LbgStep {
    /// Codebook size at this step.
    pub codewords: usize,
    /// Mean squared distance of the training vectors to their nearest
    /// codeword (per vector), in squared vector units.
    pub distortion: f64,
}

/// What [`train`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LbgReport {
    /// Entries written to the history buffer.
    pub history_len: usize,
    /// Entries produced (more than `history_len` when the buffer was short).
    pub history_total: usize,
    /// Lloyd iterations over all sizes.
    pub iterations: usize,
    /// Final mean distortion (per vector), in squared vector units.
    pub distortion: f64,
    /// Every size reached its tolerance within `max_iter` iterations.
    pub converged: bool,
    /// Codewords no training vector is nearest to. Zero unless the training
    /// set has fewer distinct vectors than `size`.
    pub dead_codewords: usize,
}

/// Element counts of the three workspace buffers of [`train`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkspaceLen {
    /// f64 elements: cell sums (`size × dim`), counts and cell distortions.
    pub f64s: usize,
    /// f32 elements: the previous codebook (`size × dim`).
    pub f32s: usize,
    /// u16 elements: one label per vector and one order slot per codeword.
    pub u16s: usize,
}

/// Caller-provided scratch memory of [`train`]; size it with
/// [`LbgWorkspace::required_len`]. Longer buffers are fine.
#[derive(Debug)]
pub struct LbgWorkspace<'a> {
    /// f64 scratch, at least [`WorkspaceLen::f64s`] elements.
    pub f64s: &'a mut [f64],
    /// f32 scratch, at least [`WorkspaceLen::f32s`] elements.
    pub f32s: &'a mut [f32],
    /// u16 scratch, at least [`WorkspaceLen::u16s`] elements.
    pub u16s: &'a mut [u16],
}

impl LbgWorkspace<'_> {
    /// Workspace needed to train `size` codewords of `dim` components on
    /// `n_vectors` vectors (saturating on overflow, which then fails the
    /// length check).
    pub fn required_len(n_vectors: usize, dim: usize, size: usize) -> WorkspaceLen {
        let cells = size.saturating_mul(dim);
        WorkspaceLen {
            f64s: cells.saturating_add(size.saturating_mul(2)),
            f32s: cells,
            u16s: n_vectors.saturating_add(size),
        }
    }
}

/// History entries [`train`] can produce at most with `params`: one for the
/// mean, then per split round one plus one per Lloyd iteration.
pub fn required_history_len(params: &LbgParams) -> usize {
    let mut rounds = 0usize;
    let mut k = 1usize;
    while k < params.size {
        k += params.schedule.splits(k, params.size);
        rounds += 1;
    }
    1usize.saturating_add(rounds.saturating_mul(params.max_iter.saturating_add(1)))
}

/// Trains a codebook of `params.size` codewords on `vectors` (row-major,
/// `dim` components each) by LBG splitting and Lloyd iterations, writing the
/// codewords row-major into `codebook` and the distortion after every
/// assignment into `history` (entries past its length are counted, not
/// stored).
///
/// The result depends only on the inputs and `params.seed`.
///
/// # Errors
/// [`Error::ZeroSize`] for `dim == 0` or `size == 0`; [`Error::OutOfRange`]
/// for `size` above [`MAX_CODEWORDS`], a negative or non-finite `tol`, or
/// `split_epsilon` outside (0, 1); [`Error::LengthMismatch`] when `vectors`
/// is not a whole number of vectors or `codebook.len() != size * dim`;
/// [`Error::TooFewVectors`] for fewer vectors than codewords;
/// [`Error::NonFinite`] for a NaN or infinite component;
/// [`Error::BufferTooSmall`] for a short workspace buffer.
///
/// # Examples
/// ```
/// use intent_core::vq::{lbg, Codebook, LbgParams, LbgStep, LbgWorkspace};
/// // Two clusters on a line, around 0 and around 10.
/// let vectors = [0.0f32, 0.2, -0.1, 10.0, 10.1, 9.9];
/// let params = LbgParams { size: 2, ..LbgParams::default() };
/// let len = LbgWorkspace::required_len(6, 1, 2);
/// let (mut f64s, mut f32s, mut u16s) = ([0.0; 8], [0.0f32; 4], [0u16; 16]);
/// assert!(f64s.len() >= len.f64s && f32s.len() >= len.f32s && u16s.len() >= len.u16s);
/// let workspace = LbgWorkspace { f64s: &mut f64s, f32s: &mut f32s, u16s: &mut u16s };
/// let mut codebook = [0.0f32; 2];
/// let mut history = [LbgStep::default(); 16];
/// let report = lbg::train(&vectors, 1, &params, &mut codebook, workspace, &mut history)?;
/// assert!(report.converged);
/// let cb = Codebook::new(&codebook, 1)?;
/// assert_ne!(cb.nearest(&[0.0])?.index, cb.nearest(&[10.0])?.index);
/// # Ok::<(), intent_core::Error>(())
/// ```
pub fn train(
    vectors: &[f32],
    dim: usize,
    params: &LbgParams,
    codebook: &mut [f32],
    workspace: LbgWorkspace<'_>,
    history: &mut [LbgStep],
) -> Result<LbgReport, Error> {
    check_params(dim, params)?;
    let n = count_vectors(vectors, dim, params.size)?;
    if codebook.len() != params.size * dim {
        return Err(Error::LengthMismatch {
            what: "codebook",
            expected: params.size * dim,
            actual: codebook.len(),
        });
    }
    let (mut state, order) = State::new(vectors, dim, n, params, codebook, workspace, history)?;
    Ok(state.run(params, order))
}

/// The errors of `dim` and `params` in [`train`].
fn check_params(dim: usize, params: &LbgParams) -> Result<(), Error> {
    if dim == 0 {
        return Err(Error::ZeroSize { what: "dim" });
    }
    if params.size == 0 {
        return Err(Error::ZeroSize { what: "size" });
    }
    if params.size > MAX_CODEWORDS {
        return Err(Error::OutOfRange { what: "size" });
    }
    if !(params.tol >= 0.0 && params.tol.is_finite()) {
        return Err(Error::OutOfRange { what: "tol" });
    }
    let eps = params.split_epsilon;
    if !(eps > 0.0 && eps < 1.0) {
        return Err(Error::OutOfRange {
            what: "split_epsilon",
        });
    }
    Ok(())
}

/// The number of training vectors of `dim` (> 0) components in `vectors`,
/// checked to be whole, at least `size` and finite.
fn count_vectors(vectors: &[f32], dim: usize, size: usize) -> Result<usize, Error> {
    if vectors.len() % dim != 0 {
        return Err(Error::LengthMismatch {
            what: "vectors",
            expected: vectors.len() - vectors.len() % dim,
            actual: vectors.len(),
        });
    }
    let n = vectors.len() / dim;
    if n < size {
        return Err(Error::TooFewVectors {
            vectors: n,
            codewords: size,
        });
    }
    check_finite_f32("vectors", vectors)?;
    Ok(n)
}

fn check_len(what: &'static str, actual: usize, required: usize) -> Result<(), Error> {
    if actual < required {
        return Err(Error::BufferTooSmall {
            what,
            required,
            actual,
        });
    }
    Ok(())
}

/// The buffers of one training run, their lengths checked by [`train`] and
/// [`State::new`]: `codebook`, `previous`, `sums` hold `size × dim`,
/// `counts` and `cell_dist` hold `size`, `labels` holds `n`.
struct State<'v, 'w, 'h> {
    vectors: &'v [f32],
    dim: usize,
    n: usize,
    codebook: &'w mut [f32],
    previous: &'w mut [f32],
    sums: &'w mut [f64],
    counts: &'w mut [f64],
    cell_dist: &'w mut [f64],
    labels: &'w mut [u16],
    rng: SplitMix64,
    history: &'h mut [LbgStep],
    history_total: usize,
}

impl<'v, 'w, 'h> State<'v, 'w, 'h> {
    /// The run's buffers for `n` vectors of `dim` components carved out of
    /// `workspace` (checked long enough), and the split-order scratch of one
    /// slot per codeword.
    fn new(
        vectors: &'v [f32],
        dim: usize,
        n: usize,
        params: &LbgParams,
        codebook: &'w mut [f32],
        workspace: LbgWorkspace<'w>,
        history: &'h mut [LbgStep],
    ) -> Result<(Self, &'w mut [u16]), Error> {
        let size = params.size;
        let need = LbgWorkspace::required_len(n, dim, size);
        let LbgWorkspace { f64s, f32s, u16s } = workspace;
        check_len("workspace.f64s", f64s.len(), need.f64s)?;
        check_len("workspace.f32s", f32s.len(), need.f32s)?;
        check_len("workspace.u16s", u16s.len(), need.u16s)?;

        let (sums, rest) = f64s.split_at_mut(size * dim);
        let (counts, rest) = rest.split_at_mut(size);
        let (cell_dist, _) = rest.split_at_mut(size);
        let (labels, rest) = u16s.split_at_mut(n);
        let (order, _) = rest.split_at_mut(size);
        let (previous, _) = f32s.split_at_mut(size * dim);
        let state = State {
            vectors,
            dim,
            n,
            codebook,
            previous,
            sums,
            counts,
            cell_dist,
            labels,
            rng: SplitMix64::new(params.seed),
            history,
            history_total: 0,
        };
        Ok((state, order))
    }

    /// The whole training from the mean to `params.size` codewords, with
    /// `order` as the split-order scratch.
    fn run(&mut self, params: &LbgParams, order: &mut [u16]) -> LbgReport {
        let floor = self.init_mean();
        let mut k = 1usize;
        let mut distortion = self.assign_live(k);
        self.record(k, distortion);
        let mut iterations = 0usize;
        let mut converged = true;
        while k < params.size {
            let m = params.schedule.splits(k, params.size);
            self.split(k, m, params.split_epsilon, floor, order);
            k += m;
            let (d, iters, done) = self.lloyd(k, params.max_iter, params.tol);
            distortion = d;
            iterations += iters;
            converged &= done;
        }
        let dead = self.counts.iter().take(k).filter(|c| **c == 0.0).count();
        LbgReport {
            history_len: self.history_total.min(self.history.len()),
            history_total: self.history_total,
            iterations,
            distortion,
            converged,
            dead_codewords: dead,
        }
    }
}

impl State<'_, '_, '_> {
    fn record(&mut self, codewords: usize, distortion: f64) {
        if let Some(slot) = self.history.get_mut(self.history_total) {
            *slot = LbgStep {
                codewords,
                distortion,
            };
        }
        self.history_total += 1;
    }

    /// Writes the global mean into codeword 0 and returns the split floor s
    /// (root-mean-square deviation per component around the mean).
    fn init_mean(&mut self) -> f32 {
        let dim = self.dim;
        let sums = &mut self.sums[..dim];
        sums.fill(0.0);
        for x in self.vectors.chunks_exact(dim) {
            for (s, v) in sums.iter_mut().zip(x) {
                *s += f64::from(*v);
            }
        }
        let n = self.n as f64;
        for (c, s) in self.codebook[..dim].iter_mut().zip(sums.iter()) {
            *c = (*s / n) as f32;
        }
        let mut spread = 0.0f64;
        for x in self.vectors.chunks_exact(dim) {
            for (v, s) in x.iter().zip(sums.iter()) {
                let t = f64::from(*v) - *s / n;
                spread += t * t;
            }
        }
        clamp_f32(crate::math::sqrt(spread / (n * dim as f64)))
    }

    /// Assigns every vector to its nearest codeword among the first `k`,
    /// filling labels, counts, cell sums and cell distortions; returns the
    /// mean distortion.
    fn assign(&mut self, k: usize) -> f64 {
        let dim = self.dim;
        self.sums[..k * dim].fill(0.0);
        self.counts[..k].fill(0.0);
        self.cell_dist[..k].fill(0.0);
        let codebook = Codebook::trusted(&self.codebook[..k * dim], dim);
        let (sums, counts, cell_dist, labels) = (
            &mut *self.sums,
            &mut *self.counts,
            &mut *self.cell_dist,
            &mut *self.labels,
        );
        let vectors = self.vectors;
        let mut total = 0.0f64;
        // The vectors were checked finite, so no error can come back.
        let _ = codebook.for_each_nearest(vectors, |i, nearest| {
            let j = nearest.index;
            let d = f64::from(nearest.distance);
            total += d;
            if let Some(l) = labels.get_mut(i) {
                *l = j as u16;
            }
            if let (Some(c), Some(cd)) = (counts.get_mut(j), cell_dist.get_mut(j)) {
                *c += 1.0;
                *cd += d;
            }
            let x = vectors.get(i * dim..(i + 1) * dim).unwrap_or(&[]);
            if let Some(s) = sums.get_mut(j * dim..(j + 1) * dim) {
                for (s, v) in s.iter_mut().zip(x) {
                    *s += f64::from(*v);
                }
            }
        });
        total / self.n as f64
    }

    /// [`assign`](Self::assign), then refill empty cells until none is left
    /// (or no refill is possible); returns the mean distortion, which each
    /// refill can only lower.
    fn assign_live(&mut self, k: usize) -> f64 {
        let mut d = self.assign(k);
        // Each round gives every empty cell a vector; a cell can only lose
        // its vector to an exactly equal codeword, so few rounds are needed.
        for _ in 0..k {
            if !self.refill(k) {
                break;
            }
            d = self.assign(k);
        }
        d
    }

    /// Moves each empty cell's codeword onto a vector of the most populated
    /// cell that has a vector away from its codeword (positive cell
    /// distortion), drawn with the seeded generator among those vectors.
    /// Returns whether any codeword moved.
    fn refill(&mut self, k: usize) -> bool {
        let dim = self.dim;
        let mut moved = false;
        for e in 0..k {
            if self.counts[e] != 0.0 {
                continue;
            }
            // Try cells from the most populated down; a cell whose vectors
            // all sit on its codeword cannot give one away usefully.
            let chosen = loop {
                let mut big = None;
                for j in 0..k {
                    let better = match big {
                        None => true,
                        Some(b) => self.counts[j] > self.counts[b],
                    };
                    if self.counts[j] >= 2.0 && self.cell_dist[j] > 0.0 && better {
                        big = Some(j);
                    }
                }
                let Some(big) = big else {
                    break None;
                };
                let centre = &self.codebook[big * dim..(big + 1) * dim];
                let differs = |x: &[f32]| x.iter().zip(centre).any(|(a, b)| a != b);
                let candidates = || {
                    self.vectors
                        .chunks_exact(dim)
                        .zip(self.labels.iter())
                        .enumerate()
                        .filter(|(_, (x, l))| usize::from(**l) == big && differs(x))
                };
                let members = candidates().count();
                if members == 0 {
                    self.cell_dist[big] = 0.0;
                    continue;
                }
                let pick = self.rng.next_below(members);
                if let Some((i, (x, _))) = candidates().nth(pick) {
                    let d = f64::from(squared_distance(x, centre));
                    break Some((i, big, d));
                }
                self.cell_dist[big] = 0.0;
            };
            let Some((i, big, d)) = chosen else {
                break;
            };
            for (c, v) in self.codebook[e * dim..(e + 1) * dim]
                .iter_mut()
                .zip(&self.vectors[i * dim..(i + 1) * dim])
            {
                *c = *v;
            }
            self.labels[i] = e as u16;
            self.counts[big] -= 1.0;
            self.cell_dist[big] = (self.cell_dist[big] - d).max(0.0);
            self.counts[e] = 1.0;
            moved = true;
        }
        moved
    }

    /// Splits `m` of the first `k` codewords into codewords `k..k + m`.
    fn split(&mut self, k: usize, m: usize, eps: f32, floor: f32, order: &mut [u16]) {
        let dim = self.dim;
        let order = &mut order[..k];
        for (j, o) in order.iter_mut().enumerate() {
            *o = j as u16;
        }
        if m < k {
            let cell_dist = &*self.cell_dist;
            order.sort_unstable_by(|a, b| {
                let (a, b) = (usize::from(*a), usize::from(*b));
                cell_dist[b].total_cmp(&cell_dist[a]).then(a.cmp(&b))
            });
        }
        for (r, j) in order.iter().take(m).enumerate() {
            let j = usize::from(*j);
            let new = k + r;
            for t in 0..dim {
                let c = self.codebook[j * dim + t];
                let p = f64::from(eps) * f64::from(c.abs().max(floor));
                self.codebook[j * dim + t] = clamp_f32(f64::from(c) - p);
                self.codebook[new * dim + t] = clamp_f32(f64::from(c) + p);
            }
        }
    }

    /// Lloyd iterations at size `k`; returns (final distortion, iterations,
    /// converged).
    fn lloyd(&mut self, k: usize, max_iter: usize, tol: f64) -> (f64, usize, bool) {
        let dim = self.dim;
        let mut d = self.assign_live(k);
        self.record(k, d);
        for it in 0..max_iter {
            self.previous[..k * dim].copy_from_slice(&self.codebook[..k * dim]);
            for j in 0..k {
                let count = self.counts[j];
                if count > 0.0 {
                    for t in 0..dim {
                        self.codebook[j * dim + t] = (self.sums[j * dim + t] / count) as f32;
                    }
                }
            }
            let d_new = self.assign_live(k);
            if d_new > d {
                // f32 rounding of a centroid at the fixed point: undo.
                self.codebook[..k * dim].copy_from_slice(&self.previous[..k * dim]);
                let _ = self.assign(k);
                return (d, it + 1, true);
            }
            self.record(k, d_new);
            // Written so that a NaN ratio (∞ − ∞ from overflowing but
            // finite inputs) also stops.
            let improved = d - d_new;
            d = d_new;
            let keep_going = improved > tol * d_new;
            if !keep_going {
                return (d, it + 1, true);
            }
        }
        (d, max_iter, false)
    }
}

/// Rounds to f32, saturating at ±`f32::MAX` so a codeword stays finite.
fn clamp_f32(v: f64) -> f32 {
    v.clamp(-f64::from(f32::MAX), f64::from(f32::MAX)) as f32
}
