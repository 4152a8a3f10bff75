//! Viscous damping: a force against the velocity.

use super::{check_non_negative, ActiveLaw, EffectorState, Law, LawOutput, Scene};
use crate::geometry::Vector;
use crate::Error;

/// Viscous damping force −b·v (N) for velocity `velocity` (m/s) and
/// coefficient `coefficient` b (N·s/m).
///
/// At a 1 kHz servo rate a desk device renders only a few N·s/m stably;
/// keep b small (a "light" damping) unless the device's limit is known.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite velocity (`velocity`) or
/// coefficient; [`Error::OutOfRange`] for a negative coefficient
/// (`damping`).
pub fn damping_force<V: Vector>(velocity: V, coefficient: f64) -> Result<V, Error> {
    if !velocity.is_finite() {
        return Err(Error::NonFinite {
            what: "velocity",
            index: 0,
        });
    }
    check_non_negative("damping", coefficient)?;
    Ok(velocity * -coefficient)
}

/// Damping as a [`Law`] (the arbiter's stopping law): [`damping_force`],
/// reported as [`ActiveLaw::Damping`]; with a zero coefficient it is no law
/// at all ([`ActiveLaw::None`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Damping {
    /// Coefficient b, N·s/m (≥ 0).
    pub coefficient: f64,
}

impl<V: Vector> Law<V> for Damping {
    fn evaluate(&self, state: &EffectorState<V>, _: &Scene<'_, V>) -> Result<LawOutput<V>, Error> {
        let force = damping_force(state.velocity, self.coefficient)?;
        Ok(if self.coefficient > 0.0 {
            LawOutput {
                force,
                active: ActiveLaw::Damping,
            }
        } else {
            LawOutput::NONE
        })
    }
}
