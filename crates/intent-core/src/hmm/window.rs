//! Observation sequences: symbol tuples as a plain slice or a ring buffer.
//!
//! An observation sequence of T steps over S streams is `T × S` `u16`
//! symbols, row-major: step t's tuple is `symbols[t * S .. (t + 1) * S]`,
//! stream s's symbol at step t is `symbols[t * S + s]`.

use crate::Error;

/// A read-only sequence of symbol tuples, oldest first: either one contiguous
/// slice or the two pieces of a ring buffer.
///
/// Symbols are not range-checked here (the alphabet belongs to the model);
/// every scoring routine checks them against its model at entry.
#[derive(Clone, Copy, Debug)]
pub struct Window<'a> {
    head: &'a [u16],
    tail: &'a [u16],
    n_streams: usize,
}

fn whole_tuples(symbols: &[u16], n_streams: usize) -> Result<usize, Error> {
    if n_streams == 0 {
        return Err(Error::ZeroSize { what: "n_streams" });
    }
    if symbols.len() % n_streams != 0 {
        return Err(Error::Mismatch {
            what: "symbol count is not a whole number of tuples of n_streams (remainder shown)",
            expected: 0,
            actual: symbols.len() % n_streams,
        });
    }
    Ok(symbols.len() / n_streams)
}

impl<'a> Window<'a> {
    /// A window over a contiguous `T × n_streams` slice.
    ///
    /// # Errors
    /// [`Error::ZeroSize`] if `n_streams` is 0, [`Error::Mismatch`] if the
    /// slice length is not a multiple of `n_streams`.
    pub fn new(symbols: &'a [u16], n_streams: usize) -> Result<Self, Error> {
        whole_tuples(symbols, n_streams)?;
        Ok(Self {
            head: symbols,
            tail: &[],
            n_streams,
        })
    }

    /// A window over a ring buffer of `buffer.len() / n_streams` tuples whose
    /// oldest tuple is at tuple index `oldest` and which holds `len` tuples
    /// (wrapping around the end of the buffer).
    ///
    /// # Errors
    /// As [`Window::new`], and [`Error::OutOfRange`] if `len` exceeds the
    /// capacity or `oldest` is not below it (for a non-empty ring).
    pub fn ring(
        buffer: &'a [u16],
        n_streams: usize,
        oldest: usize,
        len: usize,
    ) -> Result<Self, Error> {
        let capacity = whole_tuples(buffer, n_streams)?;
        if len > capacity {
            return Err(Error::OutOfRange {
                what: "ring length (larger than the buffer's capacity)",
            });
        }
        if capacity == 0 {
            // An empty buffer holds the empty window wherever `oldest`
            // points (slicing from `oldest` would panic).
            return Ok(Self {
                head: &[],
                tail: &[],
                n_streams,
            });
        }
        if oldest >= capacity {
            return Err(Error::OutOfRange {
                what: "ring oldest index (not below the capacity)",
            });
        }
        let first_end = (oldest + len).min(capacity);
        let wrapped = oldest + len - first_end;
        Ok(Self {
            head: &buffer[oldest * n_streams..first_end * n_streams],
            tail: &buffer[..wrapped * n_streams],
            n_streams,
        })
    }

    /// Number of tuples T.
    pub fn len(&self) -> usize {
        (self.head.len() + self.tail.len()) / self.n_streams
    }

    /// Whether the window holds no tuple.
    pub fn is_empty(&self) -> bool {
        self.head.is_empty() && self.tail.is_empty()
    }

    /// Number of streams S (symbols per tuple).
    pub fn n_streams(&self) -> usize {
        self.n_streams
    }

    /// The tuples in order, as at most two contiguous pieces (oldest first);
    /// the second is empty unless the window wraps around a ring buffer.
    pub fn pieces(&self) -> (&'a [u16], &'a [u16]) {
        (self.head, self.tail)
    }

    /// The tuple at step `t` (0 = oldest), or `None` past the end.
    pub fn tuple(&self, t: usize) -> Option<&'a [u16]> {
        let s = self.n_streams;
        let in_head = self.head.len() / s;
        if t < in_head {
            self.head.get(t * s..(t + 1) * s)
        } else {
            let u = t - in_head;
            self.tail.get(u * s..(u + 1) * s)
        }
    }

    /// The tuples in order, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &'a [u16]> + 'a {
        self.head
            .chunks_exact(self.n_streams)
            .chain(self.tail.chunks_exact(self.n_streams))
    }

    /// Checks every symbol against the alphabet sizes `n_symbols` (one per
    /// stream).
    ///
    /// # Errors
    /// [`Error::Mismatch`] if the stream counts differ,
    /// [`Error::SymbolOutOfRange`] (position = step) for the first bad symbol.
    pub fn check_symbols(&self, n_symbols: &[usize]) -> Result<(), Error> {
        if n_symbols.len() != self.n_streams {
            return Err(Error::Mismatch {
                what: "streams of the observation vs the model",
                expected: n_symbols.len(),
                actual: self.n_streams,
            });
        }
        for (t, tuple) in self.iter().enumerate() {
            for (s, (&o, &m)) in tuple.iter().zip(n_symbols).enumerate() {
                if usize::from(o) >= m {
                    return Err(Error::SymbolOutOfRange {
                        stream: s,
                        position: t,
                        symbol: usize::from(o),
                        n_symbols: m,
                    });
                }
            }
        }
        Ok(())
    }
}

/// A ring of the last W symbol tuples over a caller buffer of `W × S` symbols:
/// the sliding window that the streaming scorer reads.
///
/// Push one tuple per frame; once W tuples are held, each push drops the
/// oldest. [`SymbolRing::window`] gives them oldest first, for
/// [`crate::hmm::log_likelihood`] or [`crate::hmm::Classifier`].
#[derive(Debug)]
pub struct SymbolRing<'a> {
    buffer: &'a mut [u16],
    n_streams: usize,
    capacity: usize,
    oldest: usize,
    len: usize,
}

impl<'a> SymbolRing<'a> {
    /// An empty ring of `buffer.len() / n_streams` tuples.
    ///
    /// # Errors
    /// [`Error::ZeroSize`] if `n_streams` is 0, [`Error::Mismatch`] if the
    /// buffer length is not a multiple of it, [`Error::Empty`] if the buffer
    /// holds no tuple.
    pub fn new(buffer: &'a mut [u16], n_streams: usize) -> Result<Self, Error> {
        let capacity = whole_tuples(buffer, n_streams)?;
        if capacity == 0 {
            return Err(Error::Empty {
                what: "ring buffer",
            });
        }
        Ok(Self {
            buffer,
            n_streams,
            capacity,
            oldest: 0,
            len: 0,
        })
    }

    /// Appends one tuple, dropping the oldest if the ring is full.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `tuple` does not hold S symbols.
    pub fn push(&mut self, tuple: &[u16]) -> Result<(), Error> {
        if tuple.len() != self.n_streams {
            return Err(Error::LengthMismatch {
                what: "tuple",
                expected: self.n_streams,
                actual: tuple.len(),
            });
        }
        let slot = if self.len < self.capacity {
            let slot = (self.oldest + self.len) % self.capacity;
            self.len += 1;
            slot
        } else {
            let slot = self.oldest;
            self.oldest = (self.oldest + 1) % self.capacity;
            slot
        };
        let s = self.n_streams;
        self.buffer[slot * s..(slot + 1) * s].copy_from_slice(tuple);
        Ok(())
    }

    /// Forgets every tuple.
    pub fn clear(&mut self) {
        self.oldest = 0;
        self.len = 0;
    }

    /// Tuples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the ring holds no tuple.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether the ring holds W tuples.
    pub fn is_full(&self) -> bool {
        self.len == self.capacity
    }

    /// The window length W in tuples.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The held tuples, oldest first.
    pub fn window(&self) -> Window<'_> {
        let s = self.n_streams;
        let first_end = (self.oldest + self.len).min(self.capacity);
        let wrapped = self.oldest + self.len - first_end;
        Window {
            head: &self.buffer[self.oldest * s..first_end * s],
            tail: &self.buffer[..wrapped * s],
            n_streams: s,
        }
    }
}
