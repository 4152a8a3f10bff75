//! A scene-context prior learned from labelled trials: how likely each
//! intent is at a given distance from the pending goal and the nearest
//! obstacle.
//!
//! The paper combines the recognised motion intention "with real-time
//! environment information" (Yu, Dubey & Pernalete 2005, abstract). The
//! HMMs read the velocity only; this table adds where the hand is. It is a
//! histogram over (distance to the pending target's centre — the goal the
//! task waits for, or the nearest target when that is unknown —, distance
//! to the nearest obstacle centre) in cells of [`LearnedTable::cell`] metres,
//! counted from the same labelled samples the deployed HMMs are trained on,
//! each cell's class shares shrunk toward the overall shares by
//! [`LearnedTable::shrinkage`] pseudo-samples (a cell with few samples
//! says little). The offset of class c in a cell is
//! ln P(c | cell) − ln P(c): the HMM posterior already carries the class
//! prior P(c), so only the cell's departure from it is added, times
//! [`LearnedTable::weight`].
//!
//! The weight is the frame length over the hop (16/8 = 2 for the paper's
//! framing): frames overlap, so every velocity sample is in k/hop frames and
//! the W-frame log-likelihood counts its evidence k/hop times. Scaling the
//! log-likelihood down by that factor, or the context up by it (the same
//! decision), weighs the two at the rate of independent evidence.

use intent_core::Vec2;
use intent_core::Vector;
use serde::{Deserialize, Serialize};

use crate::assist::{AssistGeometry, SceneContext};
use crate::classes::NUM_CLASSES;

/// The learned table (see the module docs), as the model file stores it:
/// SI units, no scene (the distances are measured in whatever scene
/// [`LearnedContext`] pairs it with).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnedTable {
    /// Cell size along both distances, m.
    pub cell: f64,
    /// Cells per distance; the last one is open-ended.
    pub cells: usize,
    /// Pseudo-samples of the overall shares added to every cell.
    pub shrinkage: f64,
    /// Factor on every offset (see the module docs).
    pub weight: f64,
    /// Offsets, `cells × cells` rows (target-distance cell major) of one
    /// natural-log offset per class.
    pub offsets: Vec<[f64; NUM_CLASSES]>,
}

impl LearnedTable {
    /// Checks the table: a cell size finite and > 0, at least one cell,
    /// `cells²` rows of finite offsets, a finite non-negative shrinkage and
    /// weight.
    ///
    /// # Errors
    /// A message naming the field (relative to the table).
    pub fn validate(&self) -> Result<(), String> {
        if !(self.cell.is_finite() && self.cell > 0.0) {
            return Err(format!("cell: {} m must be finite and > 0", self.cell));
        }
        if self.cells == 0 {
            return Err("cells: must be >= 1".into());
        }
        for (name, v) in [("shrinkage", self.shrinkage), ("weight", self.weight)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name}: {v} must be finite and >= 0"));
            }
        }
        let rows = self.cells.checked_mul(self.cells);
        if rows != Some(self.offsets.len()) {
            return Err(format!(
                "offsets: {} rows for {} cells per distance ({} expected)",
                self.offsets.len(),
                self.cells,
                self.cells.saturating_mul(self.cells)
            ));
        }
        if let Some(i) = self
            .offsets
            .iter()
            .position(|row| row.iter().any(|x| !x.is_finite()))
        {
            return Err(format!("offsets[{i}]: not finite"));
        }
        Ok(())
    }
}

/// A [`LearnedTable`] over a scene's geometry: the scene context it gives.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnedContext {
    /// The table.
    pub table: LearnedTable,
    /// Target and obstacle centres the distances are measured to.
    pub geometry: AssistGeometry,
}

/// Distance from `p` to the nearest of `centres`, m (+∞ without any).
fn nearest(p: Vec2, centres: impl Iterator<Item = Vec2>) -> f64 {
    centres
        .map(|c| (p - c).norm())
        .fold(f64::INFINITY, f64::min)
}

impl LearnedContext {
    /// Default cell size, m.
    pub const DEFAULT_CELL: f64 = 0.005;
    /// Default cells per distance (0–75 mm, then open-ended).
    pub const DEFAULT_CELLS: usize = 16;
    /// Default shrinkage, pseudo-samples.
    pub const DEFAULT_SHRINKAGE: f64 = 50.0;

    fn cell_of(&self, position: Vec2, pending: Option<usize>) -> Option<usize> {
        if !position.is_finite() {
            return None;
        }
        let targets = pending
            .and_then(|k| self.geometry.targets.get(k..=k))
            .unwrap_or(&self.geometry.targets);
        // Public fields may hold anything: a zero cell count gives no cell
        // (no offsets), a zero or NaN cell size puts everything in one.
        let last = self.table.cells.checked_sub(1)?;
        let bin = |d: f64| -> usize {
            if d.is_finite() {
                ((d / self.table.cell).floor().max(0.0) as usize).min(last)
            } else {
                last
            }
        };
        let t = bin(nearest(position, targets.iter().map(|s| s.centre)));
        let o = bin(nearest(
            position,
            self.geometry.obstacles.iter().map(|s| s.centre),
        ));
        t.checked_mul(self.table.cells)?.checked_add(o)
    }

    /// Counts `samples` (end-effector position, m, ground-truth class, and
    /// the pending goal's index if known) over `geometry` with the default
    /// cell size, cell count and shrinkage, offsets scaled by `weight`
    /// ([`ContextCounts`]).
    pub fn fit(
        samples: impl Iterator<Item = (Vec2, usize, Option<usize>)>,
        geometry: &AssistGeometry,
        weight: f64,
    ) -> Self {
        let mut counts = ContextCounts::new(geometry);
        for (position, label, pending) in samples {
            counts.add(position, label, pending);
        }
        counts.fit(weight)
    }
}

/// The class counts per cell of labelled samples, added one at a time
/// (memory independent of the number of samples), from which
/// [`ContextCounts::fit`] makes the [`LearnedContext`] with the default
/// cell size, cell count and shrinkage.
#[derive(Clone, Debug, PartialEq)]
pub struct ContextCounts {
    /// The table's shape over the geometry, offsets empty until the fit.
    context: LearnedContext,
    counts: Vec<[f64; NUM_CLASSES]>,
    total: [f64; NUM_CLASSES],
}

impl ContextCounts {
    /// No samples yet, distances measured over `geometry`.
    pub fn new(geometry: &AssistGeometry) -> Self {
        let table = LearnedTable {
            cell: LearnedContext::DEFAULT_CELL,
            cells: LearnedContext::DEFAULT_CELLS,
            shrinkage: LearnedContext::DEFAULT_SHRINKAGE,
            weight: 1.0,
            offsets: Vec::new(),
        };
        let n_cells = table.cells * table.cells;
        Self {
            context: LearnedContext {
                table,
                geometry: geometry.clone(),
            },
            counts: vec![[0.0; NUM_CLASSES]; n_cells],
            total: [0.0; NUM_CLASSES],
        }
    }

    /// Counts one sample: end-effector `position`, m, ground-truth class
    /// `label`, and the `pending` goal's index if known. A class ≥
    /// [`NUM_CLASSES`] or a non-finite position is skipped.
    pub fn add(&mut self, position: Vec2, label: usize, pending: Option<usize>) {
        let (Some(cell), true) = (self.context.cell_of(position, pending), label < NUM_CLASSES)
        else {
            return;
        };
        self.counts[cell][label] += 1.0;
        self.total[label] += 1.0;
    }

    /// The learned context of the samples counted, offsets scaled by
    /// `weight` (non-finite or negative: 1); without any sample every
    /// offset is 0.
    pub fn fit(self, weight: f64) -> LearnedContext {
        let Self {
            mut context,
            counts,
            total,
        } = self;
        context.table.weight = if weight.is_finite() && weight >= 0.0 {
            weight
        } else {
            1.0
        };
        let all: f64 = total.iter().sum();
        let (shrinkage, weight) = (context.table.shrinkage, context.table.weight);
        context.table.offsets = if all == 0.0 {
            vec![[0.0; NUM_CLASSES]; counts.len()]
        } else {
            // Every class gets at least one pseudo-sample overall, so no
            // share (and no offset) is zero or −∞.
            let share: Vec<f64> = total
                .iter()
                .map(|&n| (n + 1.0) / (all + NUM_CLASSES as f64))
                .collect();
            counts
                .iter()
                .map(|c| {
                    let n: f64 = c.iter().sum();
                    let mut row = [0.0; NUM_CLASSES];
                    for (k, o) in row.iter_mut().enumerate() {
                        let p = (c[k] + shrinkage * share[k]) / (n + shrinkage);
                        *o = weight * (p.ln() - share[k].ln());
                    }
                    row
                })
                .collect()
        };
        context
    }
}

impl SceneContext for LearnedContext {
    fn log_offsets(&self, position: Vec2, pending: Option<usize>) -> [f64; NUM_CLASSES] {
        self.cell_of(position, pending)
            .and_then(|c| self.table.offsets.get(c).copied())
            .unwrap_or([0.0; NUM_CLASSES])
    }
}
