//! Goal inference: which of the scene's candidate goals the hand is heading
//! for, as a posterior updated from the position and velocity so far.
//!
//! # Definition
//! The maximum-entropy straight-line model of Dragan & Srinivasa ("A
//! policy-blending formalism for shared control", IJRR 2013): a person
//! heading for goal g from the movement's start S, now at x, is taken to
//! prefer short paths, P(path | g) ∝ exp(−β·length). With straight-line
//! costs the path-so-far term is the same for every goal and cancels, so
//!
//! ```text
//! P(g | S → x) ∝ P(g) · exp(−β·(|x̂ − g| − |S − g|)),    x̂ = x + τ·v,
//! β = ρ / D,   D = the mean over the goals of |S − g|
//! ```
//!
//! evaluated not at the current position but at the position x̂ the hand
//! reaches in τ at its current velocity v: the position alone answers only
//! "which side of the start is the hand on", and the velocity says where
//! it is going. τ (s) sets how far ahead the velocity counts. The
//! rationality ρ is dimensionless: path-length differences count relative
//! to the scale of the reach, because people's deviations from the
//! shortest path grow with the movement's amplitude (signal-dependent
//! noise: Harris & Wolpert 1998; a reach scaled down by half is as
//! decided half-way as the original). Before any motion (x = S, v = 0) the
//! posterior is the prior; with every goal at the start it stays there.
//!
//! τ = 0.3 s and ρ = 1.46 were chosen on the mousetrap tuning people
//! (subjects 1–30; docs/goals.md): τ by the share of samples whose most
//! probable goal is right at fixed fractions of each movement (flat from
//! 0.2 to 0.4 s), ρ by the log-loss of the two-button posterior over every
//! sample after movement onset (D ≈ 0.29 m there, so β ≈ 5 /m).
//!
//! # Examples
//! ```
//! use intent_core::goal::{GoalInference, GoalInferenceConfig};
//! use intent_core::{Vec2, Vector};
//!
//! let goals = [Vec2::new(-0.2, 0.2), Vec2::new(0.2, 0.2)];
//! let mut inference = GoalInference::uniform(GoalInferenceConfig::default(), goals.len())?;
//! inference.update(&goals, Vec2::new(0.0, 0.0), Vec2::ZERO)?;
//! assert_eq!(inference.posterior(), &[0.5, 0.5]);
//! inference.update(&goals, Vec2::new(0.02, 0.02), Vec2::new(0.3, 0.3))?;
//! assert_eq!(inference.most_probable().0, 1);
//! # Ok::<(), intent_core::Error>(())
//! ```

use crate::geometry::{Vec2, Vector};
use crate::math::{exp2, log2, sqrt};
use crate::Error;

/// Most candidate goals one inference holds.
pub const MAX_GOALS: usize = 8;

/// The model's two settings (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct GoalInferenceConfig {
    /// τ: how far ahead the current velocity moves the evaluated position, s (≥ 0).
    pub lookahead_s: f64,
    /// ρ: the rationality of the path-length model, dimensionless (> 0):
    /// the log-odds a path-length difference of the mean start-to-goal
    /// distance is worth (module docs).
    pub rationality: f64,
}

impl Default for GoalInferenceConfig {
    fn default() -> Self {
        Self {
            lookahead_s: 0.3,
            rationality: 1.46,
        }
    }
}

impl GoalInferenceConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for a lookahead that is not finite and ≥ 0, or a
    /// rationality that is not finite and > 0.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.lookahead_s.is_finite() && self.lookahead_s >= 0.0) {
            return Err(Error::OutOfRange {
                what: "goal inference lookahead_s (must be finite and >= 0)",
            });
        }
        if !(self.rationality.is_finite() && self.rationality > 0.0) {
            return Err(Error::OutOfRange {
                what: "goal inference rationality (must be finite and > 0)",
            });
        }
        Ok(())
    }
}

/// The running goal posterior of one movement. Fixed size, no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalInference {
    config: GoalInferenceConfig,
    goals: usize,
    /// The normalised prior.
    prior: [f64; MAX_GOALS],
    /// log₂ of the prior: the posterior is normalised in base 2, whose
    /// `exp2` is table-driven and needs no division (docs/goals.md).
    log2_prior: [f64; MAX_GOALS],
    /// |S − g| of every goal, m, and β·log₂e (1/m), once the movement's
    /// start is known.
    start: Option<([f64; MAX_GOALS], f64)>,
    posterior: [f64; MAX_GOALS],
}

impl GoalInference {
    /// Coordinates beyond this many metres saturate, so that every distance
    /// stays finite on absurd input.
    const MAX_COORDINATE_M: f64 = 1e9;
    /// β·log₂e saturates here (1/m), far beyond any reach's scale.
    const MAX_BETA_BITS: f64 = 1e290;

    /// An inference over `prior.len()` goals (1..=[`MAX_GOALS`]) with the
    /// given prior weights (non-negative, finite, not all zero; normalised
    /// here). A goal of prior 0 is never probable.
    ///
    /// # Errors
    /// The config's [`GoalInferenceConfig::validate`] errors;
    /// [`Error::Empty`] or [`Error::BufferTooSmall`] for no goal or more
    /// than [`MAX_GOALS`]; [`Error::NonFinite`] or [`Error::OutOfRange`]
    /// for a bad prior.
    pub fn new(config: GoalInferenceConfig, prior: &[f64]) -> Result<Self, Error> {
        config.validate()?;
        let goals = check_goal_count(prior.len())?;
        if let Some(index) = prior.iter().position(|p| !p.is_finite()) {
            return Err(Error::NonFinite {
                what: "goal prior",
                index,
            });
        }
        let total: f64 = prior.iter().sum();
        if prior.iter().any(|&p| p < 0.0) || total <= 0.0 || !total.is_finite() {
            return Err(Error::OutOfRange {
                what: "goal prior (weights must be >= 0 with a positive finite sum)",
            });
        }
        let mut log2_prior = [f64::NEG_INFINITY; MAX_GOALS];
        let mut normalised = [0.0; MAX_GOALS];
        for ((l, p), w) in log2_prior.iter_mut().zip(normalised.iter_mut()).zip(prior) {
            *p = w / total;
            *l = log2(*p);
        }
        Ok(Self {
            config,
            goals,
            prior: normalised,
            log2_prior,
            start: None,
            posterior: normalised,
        })
    }

    /// An inference over `goals` goals of equal prior.
    ///
    /// # Errors
    /// As [`GoalInference::new`].
    pub fn uniform(config: GoalInferenceConfig, goals: usize) -> Result<Self, Error> {
        check_goal_count(goals)?;
        Self::new(config, &[1.0; MAX_GOALS][..goals])
    }

    /// The settings.
    pub fn config(&self) -> GoalInferenceConfig {
        self.config
    }

    /// Number of candidate goals.
    pub fn goal_count(&self) -> usize {
        self.goals
    }

    /// Starts a new movement: the next update's position is its start S,
    /// and the posterior returns to the prior.
    pub fn reset(&mut self) {
        self.start = None;
        self.posterior = self.prior;
    }

    /// Updates the posterior from the hand's position (m) and velocity
    /// (m/s) with the goals' positions (m, in the prior's order). The first
    /// update after construction or [`GoalInference::reset`] fixes the
    /// movement's start at `position`.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] unless `goals` holds one position per goal;
    /// [`Error::NonFinite`] for a non-finite position, velocity or goal (the
    /// posterior is then unchanged).
    pub fn update(&mut self, goals: &[Vec2], position: Vec2, velocity: Vec2) -> Result<(), Error> {
        if goals.len() != self.goals {
            return Err(Error::LengthMismatch {
                what: "goals",
                expected: self.goals,
                actual: goals.len(),
            });
        }
        check_finite("goals", goals)?;
        check_finite("position and velocity", &[position, velocity])?;
        let position = saturate(position);
        let (rationality, n) = (self.config.rationality, self.goals);
        let (start, beta_bits) = self.start.get_or_insert_with(|| {
            let start = distances(goals, position);
            let scale = start[..n].iter().sum::<f64>() / n as f64;
            // Every goal at the start: no scale, no evidence.
            // Capped, so that β·(|x̂ − g| − |S − g|) stays finite for any
            // rationality and scale (distances stay below 3e9 m).
            let beta_bits = if scale > 0.0 {
                (rationality / scale * core::f64::consts::LOG2_E).min(Self::MAX_BETA_BITS)
            } else {
                0.0
            };
            (start, beta_bits)
        });
        let ahead = saturate(position + velocity * self.config.lookahead_s);
        let mut log2_posterior = [f64::NEG_INFINITY; MAX_GOALS];
        let mut top = f64::NEG_INFINITY;
        for (((l, goal), lp), s) in log2_posterior
            .iter_mut()
            .zip(goals)
            .zip(&self.log2_prior)
            .zip(start.iter())
        {
            *l = lp - *beta_bits * (distance(*goal, ahead) - s);
            top = top.max(*l);
        }
        softmax2(&log2_posterior[..n], top, &mut self.posterior[..n]);
        Ok(())
    }

    /// P(g | motion so far) of every goal, in the prior's order; sums to 1.
    pub fn posterior(&self) -> &[f64] {
        &self.posterior[..self.goals]
    }

    /// The most probable goal's index and its probability (the confidence);
    /// the first of equally probable goals.
    pub fn most_probable(&self) -> (usize, f64) {
        most_probable(self.posterior())
    }
}

/// The index and value of the largest entry of a posterior, the first of
/// equal ones; (0, 0) for an empty one.
pub fn most_probable(posterior: &[f64]) -> (usize, f64) {
    let mut best = (0, posterior.first().copied().unwrap_or(0.0));
    for (g, &p) in posterior.iter().enumerate().skip(1) {
        if p > best.1 {
            best = (g, p);
        }
    }
    best
}

fn check_goal_count(goals: usize) -> Result<usize, Error> {
    if goals == 0 {
        return Err(Error::Empty { what: "goals" });
    }
    if goals > MAX_GOALS {
        return Err(Error::BufferTooSmall {
            what: "goals (at most MAX_GOALS)",
            required: goals,
            actual: MAX_GOALS,
        });
    }
    Ok(goals)
}

fn check_finite(what: &'static str, points: &[Vec2]) -> Result<(), Error> {
    match points.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(Error::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn saturate(p: Vec2) -> Vec2 {
    let m = GoalInference::MAX_COORDINATE_M;
    Vec2::new(p.x.clamp(-m, m), p.y.clamp(-m, m))
}

fn distances(goals: &[Vec2], from: Vec2) -> [f64; MAX_GOALS] {
    let mut out = [0.0; MAX_GOALS];
    for (d, g) in out.iter_mut().zip(goals) {
        *d = distance(*g, from);
    }
    out
}

/// |g − from|, m; saturated coordinates keep the squares far from overflow.
fn distance(goal: Vec2, from: Vec2) -> f64 {
    let g = saturate(goal);
    let (dx, dy) = (g.x - from.x, g.y - from.y);
    sqrt(dx * dx + dy * dy)
}

/// Normalised 2^`log2_weights` (whose largest is `top`) into `out`; at
/// least one entry is finite (a goal of positive prior at a finite
/// distance), so the sum is ≥ 1.
fn softmax2(log2_weights: &[f64], top: f64, out: &mut [f64]) {
    let mut total = 0.0;
    for (o, l) in out.iter_mut().zip(log2_weights) {
        // 2^0 is exactly 1: the largest weights need none.
        *o = if *l == top { 1.0 } else { exp2(l - top) };
        total += *o;
    }
    let scale = 1.0 / total;
    for o in out.iter_mut() {
        *o *= scale;
    }
}
