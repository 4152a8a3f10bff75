//! A prepared (sorted, structure-of-arrays) codebook for fast exact
//! nearest-codeword search.
//!
//! The codewords are sorted by Euclidean norm and stored in blocks of
//! [`LANES`] codewords, component-major inside a block, so that one input is
//! compared against [`LANES`] codewords per pass in f32 lanes (the compiler
//! vectorises the per-lane loop with plain SSE2). Each lane still evaluates
//! [`squared_distance`](super::squared_distance) in its exact order, so
//! every distance is bit-identical to the row-major scan.
//!
//! Blocks are skipped with the reverse triangle inequality
//! ‖x − c‖ ≥ |‖x‖ − ‖c‖| (the classic sorted-norm test; e.g. Ra & Kim, "A
//! fast mean-distance-ordered partial codebook search algorithm for image
//! vector quantization", IEEE Trans. Circuits Syst. II 40(9), 1993, use the
//! same ordering idea with the mean). The bound is evaluated in f64 and
//! inflated by the worst-case f32 rounding of the exact distance, so a block
//! is skipped only when every codeword in it has an exact f32 distance
//! strictly greater than the best one found: the result equals the
//! brute-force argmin (ties to the lowest original index) bit for bit.

use super::codebook::{Codebook, Nearest};
use crate::Error;

/// Codewords per block: two SSE2 vectors of f32 per component (measured
/// faster than 16 on the PSD-like bench: 21 vs 17 M vectors/s at 256
/// codewords).
pub const LANES: usize = 8;

/// Unit roundoff of f32 (2⁻²⁴).
const F32_UNIT: f64 = 1.0 / 16_777_216.0;

/// Smallest positive subnormal f32 (2⁻¹⁴⁹), as f64.
const F32_TINY: f64 = 1.401_298_464_324_817e-45;

/// A codebook sorted by norm and laid out for the block search, stored in a
/// caller-provided f32 buffer of [`required_len`](Self::required_len)
/// elements.
///
/// Results ([`nearest`](Self::nearest), [`encode`](Self::encode),
/// [`distortion`](Self::distortion)) are identical to those of the
/// [`Codebook`] it was prepared from, bit for bit: the same indices (ties to
/// the lowest original index) and the same f32 distances.
///
/// Buffer layout for `B = ⌈size / LANES⌉` blocks: `B·LANES` original indices
/// (as exact f32 integers, sorted by codeword norm; the last block is padded
/// with copies of the last codeword), then `B` lower and `B` upper norm
/// bounds, then for each block `dim` rows of `LANES` components.
#[derive(Clone, Copy, Debug)]
pub struct PreparedCodebook<'a> {
    indices: &'a [f32],
    lows: &'a [f32],
    highs: &'a [f32],
    rows: &'a [f32],
    dim: usize,
    size: usize,
    /// (1 − (dim + 2)·u)⁻¹ bound, inflated; +∞ disables pruning.
    grow: f64,
    /// Absolute underflow allowance of one exact distance.
    eta: f64,
    /// Relative error allowance of the f64 norms.
    rel: f64,
}

/// Number of blocks for `size` codewords.
fn block_count(size: usize) -> usize {
    size.div_ceil(LANES)
}

/// The index, low, high and component regions of a buffer.
type Regions<'b> = (&'b mut [f32], &'b mut [f32], &'b mut [f32], &'b mut [f32]);

/// [`Regions`] to read.
type ReadRegions<'b> = (&'b [f32], &'b [f32], &'b [f32], &'b [f32]);

/// Splits a buffer of at least `required_len(size, dim)` elements into its
/// regions.
fn split_mut(buffer: &mut [f32], blocks: usize, dim: usize) -> Option<Regions<'_>> {
    let (indices, rest) = buffer.split_at_mut_checked(blocks.checked_mul(LANES)?)?;
    let (lows, rest) = rest.split_at_mut_checked(blocks)?;
    let (highs, rest) = rest.split_at_mut_checked(blocks)?;
    let rows = rest.get_mut(..blocks.checked_mul(dim)?.checked_mul(LANES)?)?;
    Some((indices, lows, highs, rows))
}

/// Squared norm of a codeword in f64.
fn norm2(c: &[f32]) -> f64 {
    c.iter().map(|v| f64::from(*v) * f64::from(*v)).sum()
}

/// `v` rounded to an f32 not above it (`v ≥ 0`).
fn f32_down(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) > v && f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f
    }
}

/// `v` rounded to an f32 not below it (`v ≥ 0`; may give +∞).
fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) < v {
        f32::from_bits(f.to_bits() + 1)
    } else {
        f
    }
}

/// Splits a laid-out buffer (as [`split_mut`] did) into its index, low,
/// high and component regions.
fn split(buffer: &[f32], blocks: usize, dim: usize) -> Option<ReadRegions<'_>> {
    let (indices, rest) = buffer.split_at_checked(blocks * LANES)?;
    let (lows, rest) = rest.split_at(blocks.min(rest.len()));
    let (highs, rest) = rest.split_at(blocks.min(rest.len()));
    let rows = rest.get(..blocks * dim * LANES).unwrap_or(&[]);
    Some((indices, lows, highs, rows))
}

/// Codeword `i` of `codebook` (empty past the end).
fn codeword<'c>(codebook: &Codebook<'c>, i: usize) -> &'c [f32] {
    let dim = codebook.dim();
    codebook
        .as_slice()
        .get(i * dim..(i + 1) * dim)
        .unwrap_or(&[])
}

/// Fills `indices` (one block-padded slot per codeword) with the original
/// indices (exact in f32 up to 2²⁴ ≥ MAX_CODEWORDS) sorted by norm, then
/// index: a total, deterministic order. The padding repeats the last.
fn sort_by_norm(codebook: &Codebook<'_>, indices: &mut [f32]) {
    let (sorted, padding) = indices.split_at_mut(codebook.size());
    for (i, slot) in sorted.iter_mut().enumerate() {
        *slot = i as f32;
    }
    sorted.sort_unstable_by(|a, b| {
        let (a, b) = (*a as usize, *b as usize);
        norm2(codeword(codebook, a))
            .total_cmp(&norm2(codeword(codebook, b)))
            .then(a.cmp(&b))
    });
    let last = sorted.last().copied().unwrap_or(0.0);
    padding.fill(last);
}

/// Writes each block's components (component-major, in the order of
/// `indices`) into `rows` and its norm bounds, rounded outward to f32, into
/// `lows` and `highs`.
fn fill_blocks(
    codebook: &Codebook<'_>,
    indices: &[f32],
    lows: &mut [f32],
    highs: &mut [f32],
    rows: &mut [f32],
) {
    let dim = codebook.dim();
    for (b, lanes) in indices.chunks_exact(LANES).enumerate() {
        let mut low = f64::INFINITY;
        let mut high = 0.0f64;
        for (l, &index) in lanes.iter().enumerate() {
            let c = codeword(codebook, index as usize);
            let n = crate::math::sqrt(norm2(c));
            low = low.min(n);
            high = high.max(n);
            for (k, v) in c.iter().enumerate() {
                if let Some(slot) = rows.get_mut((b * dim + k) * LANES + l) {
                    *slot = *v;
                }
            }
        }
        if let (Some(lo), Some(hi)) = (lows.get_mut(b), highs.get_mut(b)) {
            *lo = f32_down(low);
            *hi = f32_up(high);
        }
    }
}

/// The factor by which the best exact distance is grown into a bound on the
/// true squared distance of a skipped block, for `dim` components (+∞,
/// which disables pruning, when `dim` is too large for the bound).
///
/// Exact distance d̂ ≥ D·(1 − u)^(dim+2) − dim·2⁻¹⁴⁹ for the true squared
/// distance D (one rounding for the difference, one for the square, dim − 1
/// for the sum; subnormal products lose at most 2⁻¹⁵⁰ each). So
/// D > (best + η)/(1 − (dim+2)u) implies d̂ > best.
fn distance_growth(dim: usize) -> f64 {
    let a = (dim as f64 + 2.0) * F32_UNIT;
    if a < 0.25 {
        (1.0 + 2.0 * a) * (1.0 + 1e-12)
    } else {
        f64::INFINITY
    }
}

impl<'a> PreparedCodebook<'a> {
    /// Buffer length (f32 elements) for `size` codewords of `dim`
    /// components: `⌈size/8⌉·(8·(dim + 1) + 2)`; saturates at `usize::MAX`.
    pub fn required_len(size: usize, dim: usize) -> usize {
        let blocks = block_count(size);
        dim.saturating_add(1)
            .saturating_mul(LANES)
            .saturating_add(2)
            .saturating_mul(blocks)
    }

    /// Sorts and lays out `codebook` into `buffer` (no allocation; an
    /// O(size·log size) sort whose comparisons recompute norms).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] when `buffer` is shorter than
    /// [`required_len`](Self::required_len).
    ///
    /// # Examples
    /// ```
    /// use intent_core::vq::{Codebook, PreparedCodebook};
    /// let words = [0.0, 0.0, 10.0, 10.0, 1.0, 1.0];
    /// let cb = Codebook::new(&words, 2)?;
    /// let mut buf = vec![0.0; PreparedCodebook::required_len(3, 2)];
    /// let fast = PreparedCodebook::prepare(&cb, &mut buf)?;
    /// assert_eq!(fast.nearest(&[9.0, 8.0])?, cb.nearest(&[9.0, 8.0])?);
    /// # Ok::<(), intent_core::Error>(())
    /// ```
    pub fn prepare(codebook: &Codebook<'_>, buffer: &'a mut [f32]) -> Result<Self, Error> {
        let (size, dim) = (codebook.size(), codebook.dim());
        let required = Self::required_len(size, dim);
        if buffer.len() < required {
            return Err(Error::BufferTooSmall {
                what: "prepared codebook buffer",
                required,
                actual: buffer.len(),
            });
        }
        // The regions always fit after the length check; this error stands
        // in for a panic.
        let unsplittable = Error::BufferTooSmall {
            what: "prepared codebook buffer",
            required,
            actual: required,
        };
        let blocks = block_count(size);
        let Some((indices, lows, highs, rows)) = split_mut(buffer, blocks, dim) else {
            return Err(unsplittable);
        };
        sort_by_norm(codebook, indices);
        fill_blocks(codebook, indices, lows, highs, rows);
        let frozen: &'a [f32] = buffer;
        let Some((indices, lows, highs, rows)) = split(frozen, blocks, dim) else {
            return Err(unsplittable);
        };
        Ok(Self {
            indices,
            lows,
            highs,
            rows,
            dim,
            size,
            grow: distance_growth(dim),
            eta: dim as f64 * F32_TINY,
            // f64 norms: ≤ (dim + 2) roundings of 2⁻⁵³ each, doubled.
            rel: (dim as f64 + 4.0) * f64::EPSILON,
        })
    }

    /// Number of codewords.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Components per codeword.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The nearest codeword of one `vector` (length `dim`); equal to
    /// [`Codebook::nearest`] on the codebook it was prepared from.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] for a wrong length, [`Error::NonFinite`] for
    /// a NaN or infinite component.
    pub fn nearest(&self, vector: &[f32]) -> Result<Nearest, Error> {
        if vector.len() != self.dim {
            return Err(Error::LengthMismatch {
                what: "vector",
                expected: self.dim,
                actual: vector.len(),
            });
        }
        let mut out = None;
        self.for_each_nearest(vector, "vector", |_, n| out = Some(n))?;
        out.ok_or(Error::Empty { what: "vector" })
    }

    /// Encodes `vectors` (row-major, `dim` each) into `symbols`; equal to
    /// [`Codebook::encode`].
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when `vectors` is not a whole number of
    /// vectors or `symbols` has another count; [`Error::NonFinite`] for a NaN
    /// or infinite component (then `symbols` holds unspecified values).
    pub fn encode(&self, vectors: &[f32], symbols: &mut [u16]) -> Result<(), Error> {
        let n = rows_of(vectors.len(), self.dim)?;
        if n != symbols.len() {
            return Err(Error::LengthMismatch {
                what: "symbols",
                expected: n,
                actual: symbols.len(),
            });
        }
        self.for_each_nearest(vectors, "vectors", |i, nearest| {
            if let Some(s) = symbols.get_mut(i) {
                *s = nearest.index as u16;
            }
        })
    }

    /// Mean distortion of `vectors` (squared distance per vector, f64 mean);
    /// equal to [`Codebook::distortion`].
    ///
    /// # Errors
    /// [`Error::Empty`] for no vectors, [`Error::LengthMismatch`] when
    /// `vectors` is not a whole number of vectors, [`Error::NonFinite`].
    pub fn distortion(&self, vectors: &[f32]) -> Result<f64, Error> {
        let n = rows_of(vectors.len(), self.dim)?;
        if n == 0 {
            return Err(Error::Empty { what: "vectors" });
        }
        let mut sum = 0.0f64;
        self.for_each_nearest(vectors, "vectors", |_, nearest| {
            sum += f64::from(nearest.distance)
        })?;
        Ok(sum / n as f64)
    }

    /// Calls `f(i, nearest)` for each vector of `vectors` (a multiple of
    /// `dim`, checked by callers), dispatching to a fixed-dimension kernel
    /// for the PSD sizes.
    fn for_each_nearest(
        &self,
        vectors: &[f32],
        what: &'static str,
        f: impl FnMut(usize, Nearest),
    ) -> Result<(), Error> {
        match self.dim {
            5 => self.run::<5>(vectors, what, f),
            9 => self.run::<9>(vectors, what, f),
            17 => self.run::<17>(vectors, what, f),
            _ => self.run_dyn(vectors, what, f),
        }
    }

    fn run<const D: usize>(
        &self,
        vectors: &[f32],
        what: &'static str,
        mut f: impl FnMut(usize, Nearest),
    ) -> Result<(), Error> {
        for (i, x) in vectors.chunks_exact(D).enumerate() {
            let Some(x) = x.first_chunk::<D>() else {
                break;
            };
            let r = input_norm(x, i, what)?;
            f(
                i,
                self.search(r, |b| {
                    let rows = self
                        .rows
                        .get(b * D * LANES..(b + 1) * D * LANES)
                        .unwrap_or(&[]);
                    block_distances(x, rows)
                }),
            );
        }
        Ok(())
    }

    fn run_dyn(
        &self,
        vectors: &[f32],
        what: &'static str,
        mut f: impl FnMut(usize, Nearest),
    ) -> Result<(), Error> {
        let dim = self.dim;
        for (i, x) in vectors.chunks_exact(dim).enumerate() {
            let r = input_norm(x, i, what)?;
            f(
                i,
                self.search(r, |b| {
                    let rows = self
                        .rows
                        .get(b * dim * LANES..(b + 1) * dim * LANES)
                        .unwrap_or(&[]);
                    block_distances(x, rows)
                }),
            );
        }
        Ok(())
    }

    /// Exact argmin for an input of norm `r`: the block nearest in norm
    /// first, then upward and downward until the norm bound excludes the
    /// next block. `block(b)` gives the exact distances of block `b`'s lanes.
    ///
    /// The best is kept per lane (distance, original index as f32) and
    /// updated without branches; the lanes are reduced at the end with the
    /// same rule (smaller distance, then lower index).
    #[inline(always)]
    fn search(&self, r: f64, mut block: impl FnMut(usize) -> [f32; LANES]) -> Nearest {
        let blocks = self.highs.len();
        let mut best_d = [f32::INFINITY; LANES];
        let mut best_i = [f32::INFINITY; LANES];
        let mut visit = |b: usize| -> f64 {
            let d = block(b);
            let idx = self
                .indices
                .get(b * LANES..(b + 1) * LANES)
                .and_then(|s| s.first_chunk::<LANES>())
                .unwrap_or(&[f32::INFINITY; LANES]);
            (best_d, best_i) = update(best_d, best_i, &d, idx);
            let m = lane_min(&best_d);
            if m == f32::INFINITY {
                f64::INFINITY
            } else {
                (f64::from(m) + self.eta) * self.grow
            }
        };
        // Block b is excluded when every codeword in it is farther in norm
        // than the bound allows.
        let excluded = |gap: f64, n: f64, bound: f64| {
            let g = gap - self.rel * (r + n);
            g > 0.0 && g * g > bound
        };
        // First block whose upper norm bound reaches r.
        // (A branch-free count for small codebooks: a binary search's
        // data-dependent branches mispredict about half the time.)
        let below = if blocks <= 64 {
            self.highs
                .iter()
                .map(|h| usize::from(f64::from(*h) < r))
                .sum()
        } else {
            self.highs.partition_point(|h| f64::from(*h) < r)
        };
        let start = below.min(blocks.saturating_sub(1));
        let mut bound = visit(start);
        for (b, low) in self.lows.iter().enumerate().skip(start + 1) {
            let n = f64::from(*low);
            if excluded(n - r, n, bound) {
                break;
            }
            bound = visit(b);
        }
        for (b, high) in self.highs.iter().enumerate().take(start).rev() {
            let n = f64::from(*high);
            if excluded(r - n, n, bound) {
                break;
            }
            bound = visit(b);
        }
        let mut best = (f32::INFINITY, f32::INFINITY);
        for (d, i) in best_d.iter().zip(&best_i) {
            if *d < best.0 || (*d == best.0 && *i < best.1) {
                best = (*d, *i);
            }
        }
        Nearest {
            index: best.1 as usize,
            distance: best.0,
        }
    }
}

/// Lane-wise update of the best (distance, original index) with a block's
/// distances `d` and indices `idx`: take the new lane when it is nearer, or
/// equally near with a lower index. Written with bit masks so that it
/// compiles to vector compares and selects.
#[inline(always)]
fn update(
    best_d: [f32; LANES],
    best_i: [f32; LANES],
    d: &[f32; LANES],
    idx: &[f32; LANES],
) -> ([f32; LANES], [f32; LANES]) {
    let mut mask = [0u32; LANES];
    for l in 0..LANES {
        let take = u32::from(d[l] < best_d[l])
            | (u32::from(d[l] == best_d[l]) & u32::from(idx[l] < best_i[l]));
        mask[l] = 0u32.wrapping_sub(take);
    }
    let mut out_d = [0.0f32; LANES];
    let mut out_i = [0.0f32; LANES];
    for l in 0..LANES {
        out_d[l] = f32::from_bits((d[l].to_bits() & mask[l]) | (best_d[l].to_bits() & !mask[l]));
        out_i[l] = f32::from_bits((idx[l].to_bits() & mask[l]) | (best_i[l].to_bits() & !mask[l]));
    }
    (out_d, out_i)
}

/// Smallest of the lanes (pairwise, so it maps to vector `min`).
#[inline(always)]
fn lane_min(v: &[f32; LANES]) -> f32 {
    let mut half = [0.0f32; LANES / 2];
    for (h, (a, b)) in half
        .iter_mut()
        .zip(v[..LANES / 2].iter().zip(&v[LANES / 2..]))
    {
        *h = if *b < *a { *b } else { *a };
    }
    let mut m = half[0];
    for h in &half[1..] {
        m = if *h < m { *h } else { m };
    }
    m
}

/// Exact distances of one input to the `LANES` codewords of a block
/// (`rows[k][l]` is component `k` of lane `l`).
#[inline(always)]
fn block_distances(x: &[f32], rows: &[f32]) -> [f32; LANES] {
    let mut acc = [0.0f32; LANES];
    for (xk, ck) in x.iter().zip(rows.chunks_exact(LANES)) {
        for (a, c) in acc.iter_mut().zip(ck) {
            let t = xk - c;
            *a += t * t;
        }
    }
    acc
}

/// Norm of input `i` in f64; an error names its first non-finite component.
#[inline(always)]
fn input_norm(x: &[f32], i: usize, what: &'static str) -> Result<f64, Error> {
    let n2: f64 = norm2(x);
    if n2.is_finite() {
        return Ok(crate::math::sqrt(n2));
    }
    let k = x.iter().position(|v| !v.is_finite()).unwrap_or(0);
    Err(Error::NonFinite {
        what,
        index: i * x.len() + k,
    })
}

/// Number of rows of `len` elements of width `dim` (`dim > 0`).
fn rows_of(len: usize, dim: usize) -> Result<usize, Error> {
    if dim == 0 || len % dim != 0 {
        return Err(Error::LengthMismatch {
            what: "vectors",
            expected: len - len % dim.max(1),
            actual: len,
        });
    }
    Ok(len / dim)
}
