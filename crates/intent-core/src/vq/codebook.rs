//! Codebook views and nearest-codeword encoding.
//!
//! The distance is the squared Euclidean distance [`squared_distance`],
//! evaluated in f32 in one fixed order, and the nearest codeword is its exact
//! argmin with ties broken toward the lowest index. The one-vector search
//! and the batched (tiled) search compute every distance with the same f32
//! operations in the same order, so they return identical indices and
//! distances bit for bit; no approximate score (such as ‖c‖² − 2x·c) ever
//! decides between codewords.

use crate::error::check_finite_f32;
use crate::Error;

/// Largest codebook size: symbols are stored as `u16`.
pub const MAX_CODEWORDS: usize = 1 << 16;

/// Squared Euclidean distance Σₖ (aₖ − bₖ)² between two vectors of equal
/// length, summed in f32 from k = 0 upward starting at 0.
///
/// This evaluation order is the definition of "exact distance" in this
/// module: every encoder reproduces it bit for bit. Extra elements of the
/// longer slice are ignored.
///
/// # Examples
/// ```
/// use intent_core::vq::squared_distance;
/// assert_eq!(squared_distance(&[1.0, 2.0], &[4.0, 6.0]), 25.0);
/// ```
#[inline]
pub fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
    let mut sum = 0.0f32;
    for (x, c) in a.iter().zip(b) {
        let t = x - c;
        sum += t * t;
    }
    sum
}

/// The nearest codeword of one vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// Index of the codeword (the lowest one among equally near codewords).
    pub index: usize,
    /// Its [`squared_distance`] to the vector, in squared vector units.
    pub distance: f32,
}

/// A validated, read-only view of `size` codewords of `dim` f32 components
/// each, stored row-major (codeword `i` is `codewords[i*dim..(i+1)*dim]`).
///
/// [`nearest`](Self::nearest) scans the rows for one vector;
/// [`encode`](Self::encode) and [`distortion`](Self::distortion) encode 16
/// vectors per pass over the codebook with identical results.
#[derive(Clone, Copy, Debug)]
pub struct Codebook<'a> {
    codewords: &'a [f32],
    dim: usize,
    size: usize,
}

impl<'a> Codebook<'a> {
    /// Wraps `codewords` (row-major, `dim` components per codeword).
    ///
    /// # Errors
    /// [`Error::ZeroSize`] for `dim == 0`; [`Error::Empty`] for no codewords;
    /// [`Error::LengthMismatch`] when the length is not a multiple of `dim`;
    /// [`Error::OutOfRange`] for more than [`MAX_CODEWORDS`] codewords;
    /// [`Error::NonFinite`] for a NaN or infinite component.
    ///
    /// # Examples
    /// ```
    /// use intent_core::vq::Codebook;
    /// let cb = Codebook::new(&[0.0, 0.0, 10.0, 10.0], 2)?;
    /// assert_eq!(cb.size(), 2);
    /// assert_eq!(cb.nearest(&[9.0, 8.0])?.index, 1);
    /// # Ok::<(), intent_core::Error>(())
    /// ```
    pub fn new(codewords: &'a [f32], dim: usize) -> Result<Self, Error> {
        let size = check_rows("codewords", codewords.len(), dim)?;
        if size == 0 {
            return Err(Error::Empty { what: "codewords" });
        }
        if size > MAX_CODEWORDS {
            return Err(Error::OutOfRange {
                what: "codebook size",
            });
        }
        check_finite_f32("codewords", codewords)?;
        Ok(Self {
            codewords,
            dim,
            size,
        })
    }

    /// A view without validation, for training buffers the caller of this
    /// module already checked (finite, `codewords.len() == size * dim`).
    pub(crate) fn trusted(codewords: &'a [f32], dim: usize) -> Self {
        Self {
            codewords,
            dim,
            size: codewords.len() / dim.max(1),
        }
    }

    /// Number of codewords.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Components per codeword.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The row-major codeword data.
    pub fn as_slice(&self) -> &'a [f32] {
        self.codewords
    }

    /// Codeword `index`, or `None` when out of range.
    pub fn codeword(&self, index: usize) -> Option<&'a [f32]> {
        let start = index.checked_mul(self.dim)?;
        self.codewords.get(start..start.checked_add(self.dim)?)
    }

    /// The nearest codeword of one `vector` (length `dim`).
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
        check_finite_f32("vector", vector)?;
        Ok(self.nearest_unchecked(vector))
    }

    /// Exact argmin over the rows; `vector` has length `dim`.
    fn nearest_unchecked(&self, vector: &[f32]) -> Nearest {
        let mut best = Nearest {
            index: 0,
            distance: f32::INFINITY,
        };
        for (index, c) in self.codewords.chunks_exact(self.dim).enumerate() {
            let distance = squared_distance(vector, c);
            if distance < best.distance {
                best = Nearest { index, distance };
            }
        }
        best
    }

    /// Encodes `vectors` (row-major, `dim` each) into `symbols`, one symbol
    /// per vector.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when `vectors` is not a whole number of
    /// vectors or `symbols` has another count; [`Error::NonFinite`] for a NaN
    /// or infinite component (then `symbols` holds unspecified values).
    pub fn encode(&self, vectors: &[f32], symbols: &mut [u16]) -> Result<(), Error> {
        check_vectors(vectors, self.dim, symbols.len())?;
        self.for_each_nearest(vectors, |i, nearest| {
            if let Some(s) = symbols.get_mut(i) {
                *s = nearest.index as u16;
            }
        })
    }

    /// Mean distortion of `vectors`: the mean over vectors of the squared
    /// distance to the nearest codeword (per vector, not per component),
    /// accumulated in f64.
    ///
    /// # Errors
    /// [`Error::Empty`] for no vectors, [`Error::LengthMismatch`] when
    /// `vectors` is not a whole number of vectors, [`Error::NonFinite`].
    pub fn distortion(&self, vectors: &[f32]) -> Result<f64, Error> {
        let n = check_rows("vectors", vectors.len(), self.dim)?;
        if n == 0 {
            return Err(Error::Empty { what: "vectors" });
        }
        let mut sum = 0.0f64;
        self.for_each_nearest(vectors, |_, nearest| sum += f64::from(nearest.distance))?;
        Ok(sum / n as f64)
    }
}

/// Inputs encoded together: one per SIMD lane (transposed into a tile).
const TILE: usize = 16;

/// Largest dimension handled by the tiled kernel (the tile lives on the
/// stack: `TILE × TILE_MAX_DIM` f32 = 2 KiB); larger vectors use the row scan.
const TILE_MAX_DIM: usize = 32;

impl Codebook<'_> {
    /// Calls `f(i, nearest)` for every vector `i` of `vectors`, in order.
    ///
    /// `vectors.len()` must be a multiple of `dim` (checked by callers).
    ///
    /// Fast path: 16 inputs are transposed into a stack tile (component-major,
    /// one input per lane) and scanned against the row-major codebook
    /// together, so each codeword is loaded once per 16 inputs and the
    /// per-lane arithmetic vectorises with plain SSE2. Per lane the distance
    /// is still [`squared_distance`] in its exact order and codewords are
    /// visited in index order with a strict `<`, so results equal
    /// [`nearest`](Self::nearest) bit for bit.
    ///
    /// Non-finite inputs are found without a separate pass: a NaN or infinite
    /// component makes every distance NaN or +∞, so the best stays +∞; only
    /// such vectors are then inspected.
    pub(crate) fn for_each_nearest(
        &self,
        vectors: &[f32],
        mut f: impl FnMut(usize, Nearest),
    ) -> Result<(), Error> {
        let dim = self.dim;
        let mut i = 0;
        let mut rest = vectors;
        if dim <= TILE_MAX_DIM {
            let mut tile = [[0.0f32; TILE]; TILE_MAX_DIM];
            let mut batches = vectors.chunks_exact(TILE * dim);
            for batch in batches.by_ref() {
                for (x, lane) in batch.chunks_exact(dim).zip(0..TILE) {
                    for (row, v) in tile.iter_mut().zip(x) {
                        row[lane] = *v;
                    }
                }
                let (best_d, best_i) = match dim {
                    5 => scan_tile_fixed::<5>(self.codewords, &tile),
                    9 => scan_tile_fixed::<9>(self.codewords, &tile),
                    17 => scan_tile_fixed::<17>(self.codewords, &tile),
                    _ => scan_tile(self.codewords, dim, tile.get(..dim).unwrap_or(&[])),
                };
                for (lane, x) in batch.chunks_exact(dim).enumerate() {
                    let nearest = Nearest {
                        index: best_i[lane] as usize,
                        distance: best_d[lane],
                    };
                    check_infinite(x, i, dim, nearest.distance)?;
                    f(i, nearest);
                    i += 1;
                }
            }
            rest = batches.remainder();
        }
        for x in rest.chunks_exact(dim) {
            let nearest = self.nearest_unchecked(x);
            check_infinite(x, i, dim, nearest.distance)?;
            f(i, nearest);
            i += 1;
        }
        Ok(())
    }
}

/// Nearest codeword of the 16 inputs held in `tile` (`tile[k][lane]` is
/// component `k` of input `lane`; `tile.len() == dim`).
#[inline(always)]
fn scan_tile(codewords: &[f32], dim: usize, tile: &[[f32; TILE]]) -> ([f32; TILE], [u32; TILE]) {
    let mut best_d = [f32::INFINITY; TILE];
    let mut best_i = [0u32; TILE];
    for (index, c) in codewords.chunks_exact(dim).enumerate() {
        let mut acc = [0.0f32; TILE];
        for (ck, xk) in c.iter().zip(tile) {
            #[allow(clippy::needless_range_loop)]
            for l in 0..TILE {
                let t = xk[l] - ck;
                acc[l] += t * t;
            }
        }
        #[allow(clippy::needless_range_loop)]
        for l in 0..TILE {
            if acc[l] < best_d[l] {
                best_d[l] = acc[l];
                best_i[l] = index as u32;
            }
        }
    }
    (best_d, best_i)
}

/// [`scan_tile`] for a dimension known at compile time: the PSD sizes of
/// frames of 8, 16 and 32 samples (5, 9, 17 bins). With the dimension fixed
/// the component loop unrolls and the tile rows stay in registers (measured
/// 52 → 95 M vectors/s at 32 codewords with AVX-512 enabled, 31 → 36 M with
/// the baseline SSE2).
#[inline(always)]
fn scan_tile_fixed<const D: usize>(
    codewords: &[f32],
    tile: &[[f32; TILE]; TILE_MAX_DIM],
) -> ([f32; TILE], [u32; TILE]) {
    let mut best_d = [f32::INFINITY; TILE];
    let mut best_i = [0u32; TILE];
    let Some(tile) = tile.first_chunk::<D>() else {
        return (best_d, best_i);
    };
    for (index, c) in codewords.chunks_exact(D).enumerate() {
        let mut acc = [0.0f32; TILE];
        for (ck, xk) in c.iter().zip(tile) {
            #[allow(clippy::needless_range_loop)]
            for l in 0..TILE {
                let t = xk[l] - ck;
                acc[l] += t * t;
            }
        }
        #[allow(clippy::needless_range_loop)]
        for l in 0..TILE {
            if acc[l] < best_d[l] {
                best_d[l] = acc[l];
                best_i[l] = index as u32;
            }
        }
    }
    (best_d, best_i)
}

/// Reports a non-finite component of vector `i` when its best distance is
/// +∞ (the only case in which one can hide).
#[inline]
fn check_infinite(x: &[f32], i: usize, dim: usize, distance: f32) -> Result<(), Error> {
    if distance == f32::INFINITY {
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "vectors",
                index: i * dim + k,
            });
        }
    }
    Ok(())
}

/// Number of rows of `len` elements of width `dim`.
fn check_rows(what: &'static str, len: usize, dim: usize) -> Result<usize, Error> {
    if dim == 0 {
        return Err(Error::ZeroSize { what: "dim" });
    }
    if len % dim != 0 {
        return Err(Error::LengthMismatch {
            what,
            expected: len - len % dim,
            actual: len,
        });
    }
    Ok(len / dim)
}

/// Checks that `vectors` holds exactly `count` vectors of `dim`.
fn check_vectors(vectors: &[f32], dim: usize, count: usize) -> Result<usize, Error> {
    let n = check_rows("vectors", vectors.len(), dim)?;
    if n != count {
        return Err(Error::LengthMismatch {
            what: "symbols",
            expected: n,
            actual: count,
        });
    }
    Ok(n)
}
