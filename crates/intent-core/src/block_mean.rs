//! Block means of a planar signal, the shared first stage of the
//! recogniser's running statistics ([`crate::progress`],
//! [`crate::stillness`]): the mean of every `block` consecutive samples,
//! fresh once per block. A block of one frame hop damps physiological
//! tremor (8–12 Hz: a 0.08 s mean keeps about 45 % of an 8 Hz tremor's
//! speed, 24 % at 10 Hz) while keeping motion that goes somewhere.

/// The running block mean. Fixed size, no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockMean {
    block: usize,
    in_block: usize,
    sum: [f64; 2],
}

impl BlockMean {
    /// Largest component summed (larger ones saturate, so sums stay
    /// finite): far above any hand's speed in m/s.
    const MAX_COMPONENT: f64 = 1e6;

    /// Means over blocks of `block_samples` samples (0 counts as 1).
    pub fn new(block_samples: usize) -> Self {
        Self {
            block: block_samples.max(1),
            in_block: 0,
            sum: [0.0; 2],
        }
    }

    /// Samples per block.
    pub fn block(&self) -> usize {
        self.block
    }

    /// Forgets the block in progress.
    pub fn reset(&mut self) {
        *self = Self::new(self.block);
    }

    /// Pushes one sample's two components (a non-finite one counts as 0);
    /// the block's mean of each when this sample completes a block.
    pub fn push(&mut self, a: f64, b: f64) -> Option<(f64, f64)> {
        self.sum[0] += saturate(a);
        self.sum[1] += saturate(b);
        self.in_block += 1;
        if self.in_block < self.block {
            return None;
        }
        let n = self.block as f64;
        let mean = (self.sum[0] / n, self.sum[1] / n);
        self.reset();
        Some(mean)
    }
}

/// `rate_hz` when it is finite and > 0, else the paper's 100 Hz.
pub fn rate_or_default(rate_hz: f64) -> f64 {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        rate_hz
    } else {
        100.0
    }
}

fn saturate(x: f64) -> f64 {
    if x.is_finite() {
        x.clamp(-BlockMean::MAX_COMPONENT, BlockMean::MAX_COMPONENT)
    } else {
        0.0
    }
}
