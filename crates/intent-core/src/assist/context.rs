//! Scene context for the intent decision: where a law can act at all.
//!
//! The paper combines "user's motion intention with real-time environment
//! information" (Yu, Dubey & Pernalete 2005, abstract and §1): the HMMs read
//! the velocity, the scene says where the target and the obstacle are. This
//! module turns the second half into per-class log-prior offsets for the
//! recogniser ([`crate::recognizer::Recognizer::set_context`]):
//!
//! - *aligning* is plausible only near a target, *avoiding* only near an
//!   obstacle: within the radius where the arbiter's field for that intent
//!   acts ([`FieldParams::field_radius`]) plus a lead
//!   ([`ContextPrior::lead`]), so a decision may switch slightly before the
//!   hand reaches the field. Farther away their prior falls smoothly (a
//!   logistic edge of width [`ContextPrior::edge`]) to
//!   [`ContextPrior::outside`]: the velocity can still win there, but only
//!   by a large likelihood margin.
//! - *following* and *stopping* are plausible everywhere (offset 0).
//!
//! The targets are those of the [`Scene`] given: pass only the goal the task
//! waits for (as `intent-sim` does) so that the goal just reached does not
//! count while the hand leaves it.
//!
//! Outside the fields an *aligning* or *avoiding* decision gives no force at
//! all (the field is zero there) and switches the fixture off, so the gate
//! only removes decisions that would have cost the operator the fixture.
//! Units: m; offsets are natural logs.

use super::{ArbiterConfig, FieldParams, Intent, Scene, Sphere};
use crate::geometry::Vector;
use crate::math::{exp, ln};
use crate::Error;

/// How the scene shapes the class priors (see the module docs). SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContextPrior {
    /// Distance beyond a field's radius where its intent is still fully
    /// plausible, m (≥ 0; default 0: exactly where the field acts).
    pub lead: f64,
    /// Width of the logistic edge beyond the lead, m (> 0; default 0.002).
    pub edge: f64,
    /// Prior weight of an intent far from every object its law acts on
    /// (0 < outside ≤ 1; default 1e-6, a practical veto: an HMM
    /// log-likelihood lead of 14 nats is needed to overrule it; 1 turns
    /// the gate off).
    pub outside: f64,
}

impl Default for ContextPrior {
    fn default() -> Self {
        Self {
            lead: 0.0,
            edge: 0.002,
            outside: 1e-6,
        }
    }
}

impl ContextPrior {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::NonFinite`] / [`Error::OutOfRange`] naming `context lead`,
    /// `context edge` or `context outside`.
    pub fn validate(&self) -> Result<(), Error> {
        let checks: [(&'static str, f64, bool); 3] = [
            ("context lead", self.lead, self.lead >= 0.0),
            ("context edge", self.edge, self.edge > 0.0),
            (
                "context outside",
                self.outside,
                self.outside > 0.0 && self.outside <= 1.0,
            ),
        ];
        for (what, value, ok) in checks {
            if !value.is_finite() {
                return Err(Error::NonFinite { what, index: 0 });
            }
            if !ok {
                return Err(Error::OutOfRange { what });
            }
        }
        Ok(())
    }

    /// The weight in (outside, 1] of an intent whose nearest object is
    /// `beyond` m outside its field's radius (negative inside).
    fn weight(&self, beyond: f64) -> f64 {
        let z = (beyond - self.lead) / self.edge;
        // Logistic 1/(1 + e^z), computed without overflow for large |z|.
        let logistic = if z > 0.0 {
            let e = exp(-z);
            e / (1.0 + e)
        } else {
            1.0 / (1.0 + exp(z))
        };
        self.outside + (1.0 - self.outside) * logistic
    }

    /// Distance from `p` beyond the field radius of the nearest-by-field
    /// sphere, m (+∞ without spheres).
    fn beyond<V: Vector>(p: V, spheres: &[Sphere<V>], field: &FieldParams) -> f64 {
        spheres
            .iter()
            .map(|s| (p - s.centre).norm() - field.field_radius(s.radius))
            .fold(f64::INFINITY, f64::min)
    }

    /// Writes the per-class log-prior offsets for an end-effector at
    /// `position` (m) into `offsets`, in [`Intent`] index order (following,
    /// aligning, avoiding, stopping; more classes get 0).
    ///
    /// # Errors
    /// The settings' errors ([`ContextPrior::validate`]);
    /// [`Error::NonFinite`] for a non-finite `position`
    /// (`context position`); [`Error::LengthMismatch`] for fewer than 4
    /// offsets.
    pub fn log_offsets<V: Vector>(
        &self,
        position: V,
        scene: &Scene<'_, V>,
        arbiter: &ArbiterConfig,
        offsets: &mut [f64],
    ) -> Result<(), Error> {
        self.validate()?;
        if !position.is_finite() {
            return Err(Error::NonFinite {
                what: "context position",
                index: 0,
            });
        }
        if offsets.len() < 4 {
            return Err(Error::LengthMismatch {
                what: "context offsets",
                expected: 4,
                actual: offsets.len(),
            });
        }
        offsets.fill(0.0);
        let near_target = Self::beyond(position, scene.targets, &arbiter.target_field);
        let near_obstacle = Self::beyond(position, scene.obstacles, &arbiter.obstacle_field);
        if let Some(o) = offsets.get_mut(Intent::Aligning.index()) {
            *o = ln(self.weight(near_target));
        }
        if let Some(o) = offsets.get_mut(Intent::Avoiding.index()) {
            *o = ln(self.weight(near_obstacle));
        }
        Ok(())
    }
}
