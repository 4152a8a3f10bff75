//! The four intent classes of the paper (Table 2), shared by the recogniser
//! and the arbiter.

use core::fmt;

/// What the operator is trying to do; the class order is the paper's
/// (Table 2): following, aligning, avoiding, stopping.
///
/// The index ([`Intent::index`]) is the row of a class in the classifier and
/// in confusion matrices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Intent {
    /// Following the path (assistance: the path fixture, paper §4.1).
    Following,
    /// Aligning with (positioning at) a target (assistance: the attractive
    /// field, paper eq. 12).
    Aligning,
    /// Going around an obstacle (assistance: the repulsive field, paper eq. 13).
    Avoiding,
    /// Stopped or stopping (assistance: none, or light damping).
    Stopping,
}

impl Intent {
    /// Number of classes (4).
    pub const COUNT: usize = 4;

    /// Every class, in index order.
    pub const ALL: [Intent; Intent::COUNT] = [
        Intent::Following,
        Intent::Aligning,
        Intent::Avoiding,
        Intent::Stopping,
    ];

    /// Position of the class in [`Intent::ALL`] (0 for following … 3 for stopping).
    pub const fn index(self) -> usize {
        match self {
            Intent::Following => 0,
            Intent::Aligning => 1,
            Intent::Avoiding => 2,
            Intent::Stopping => 3,
        }
    }

    /// The class at `index`, or `None` when `index >= 4`.
    pub const fn from_index(index: usize) -> Option<Intent> {
        match index {
            0 => Some(Intent::Following),
            1 => Some(Intent::Aligning),
            2 => Some(Intent::Avoiding),
            3 => Some(Intent::Stopping),
            _ => None,
        }
    }

    /// Lower-case name: "following", "aligning", "avoiding" or "stopping".
    pub const fn name(self) -> &'static str {
        match self {
            Intent::Following => "following",
            Intent::Aligning => "aligning",
            Intent::Avoiding => "avoiding",
            Intent::Stopping => "stopping",
        }
    }

    /// The class named `name` (as [`Intent::name`] spells it, ASCII case
    /// ignored), or `None`.
    pub fn from_name(name: &str) -> Option<Intent> {
        Intent::ALL
            .iter()
            .copied()
            .find(|i| i.name().eq_ignore_ascii_case(name))
    }
}

impl fmt::Display for Intent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
