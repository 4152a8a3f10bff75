//! The four intent classes of the paper (§3), as indices into posteriors,
//! model files and recordings.

/// Class index: reaching along a path segment.
pub const FOLLOWING: usize = 0;
/// Class index: the final corrective approach into a goal.
pub const ALIGNING: usize = 1;
/// Class index: the detour around an obstacle.
pub const AVOIDING: usize = 2;
/// Class index: dwell and stop phases.
pub const STOPPING: usize = 3;
/// Number of intent classes.
pub const NUM_CLASSES: usize = 4;
/// Class names in index order.
pub const CLASS_NAMES: [&str; NUM_CLASSES] = ["following", "aligning", "avoiding", "stopping"];
