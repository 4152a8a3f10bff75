//! The arbiter: decided intent → active law → one safe device force per
//! servo tick (paper §4 and §5.3, plus what mature haptics libraries add:
//! blending on every switch, viscous damping, saturation, a force-rate limit).

use super::{
    check_non_negative, check_positive, ActiveLaw, Damping, EffectorState, FieldParams, Intent,
    Law, LawOutput, ObstacleField, PathFixture, Scene, TargetField, DEFAULT_BLEND_TIME,
    DEFAULT_FIXTURE_STIFFNESS, DEFAULT_FORCE_LIMIT,
};
use crate::geometry::{Vec2, Vector};
use crate::Error;

/// The norm clamp aims this much below the limit (relative 2⁻⁴⁹ ≈ 1.8·10⁻¹⁵,
/// eight units in the last place) so that rounding in the scaling, in a later
/// convex combination (blend, rate limit) or in the caller's own norm never
/// lands above the limit.
const SATURATION_SHRINK: f64 = 1.0 - 1.0 / (1u64 << 49) as f64;

/// Scales `force` (N) down to norm `limit` (N) when it is longer, keeping its
/// direction; returns the force and whether it was scaled.
///
/// The result's norm is at most `limit`·(1 − 2⁻⁴⁹), so it stays ≤ `limit`
/// after rounding. A non-finite force (or one whose norm overflows) gives
/// zero and `true`; a non-finite or negative `limit` is treated as 0.
#[inline]
pub fn saturate<V: Vector>(force: V, limit: f64) -> (V, bool) {
    let limit = if limit.is_finite() {
        limit.max(0.0)
    } else {
        0.0
    };
    match saturate_finite(force, limit) {
        Some(out) => out,
        None => (V::ZERO, true),
    }
}

/// The step's inputs are usable: `dt` > 0, a finite position and
/// velocity, a valid scene.
#[inline]
fn check_inputs<V: Vector>(
    state: &EffectorState<V>,
    scene: &Scene<'_, V>,
    dt: f64,
) -> Result<(), Error> {
    check_positive("dt", dt)?;
    if !state.position.is_finite() {
        return Err(Error::NonFinite {
            what: "position",
            index: 0,
        });
    }
    if !state.velocity.is_finite() {
        return Err(Error::NonFinite {
            what: "velocity",
            index: 0,
        });
    }
    scene.validate()
}

/// `wanted` (N) moved from `last` by at most `max_step` N; whether the
/// limit acted. Always inlined, as [`saturate_finite`] is.
#[inline(always)]
fn rate_limit<V: Vector>(last: V, wanted: V, max_step: f64) -> (V, bool) {
    let delta = wanted - last;
    let n2 = delta.norm_squared();
    // As in `saturate_finite`: the squares decide only for a normal
    // bound; otherwise (and when limiting) the overflow-safe norm.
    let max2 = max_step * max_step;
    if n2 <= max2 && max2.is_normal() {
        return (wanted, false);
    }
    let n = delta.norm();
    if !n.is_finite() {
        // The change overflowed (a limit near f64::MAX): halve it.
        let half = wanted * 0.5 - last * 0.5;
        return (last + half * (max_step / half.norm()), true);
    }
    if n <= max_step {
        return (wanted, false);
    }
    let mut total = last + delta * (max_step / n);
    // Steps below ~1e-154 N round coarsely (subnormal products): if the
    // rounded step still exceeds the bound there, hold the force.
    if !max2.is_normal() && (total - last).norm() > max_step {
        total = last;
    }
    (total, true)
}

/// [`saturate`] for a valid `limit`; `None` when the norm of `force` is not
/// finite. The common case (inside the limit) costs one dot product.
/// Always inlined: called out of line, its (vector, flag) result goes back
/// through memory, and the reload stalled the servo step (a tenth of it).
#[inline(always)]
fn saturate_finite<V: Vector>(force: V, limit: f64) -> Option<(V, bool)> {
    let cap = limit * SATURATION_SHRINK;
    let cap2 = cap * cap;
    let n2 = force.norm_squared();
    // The squares decide only where cap² is a normal number: for a limit
    // below about 1e-154 N both squares underflow and would compare 0 ≤ 0,
    // above about 1e154 N they overflow and an infinite force passed ∞ ≤ ∞.
    if n2 <= cap2 && cap2.is_normal() {
        return Some((force, false));
    }
    // Outside (or NaN, or a square over- or underflowed): the safe norm.
    let n = force.norm();
    if !n.is_finite() {
        return None;
    }
    if n <= cap {
        return Some((force, false));
    }
    let scaled = force * (cap / n);
    // With a subnormal limit the scaling can round above it: then zero.
    if scaled.norm() <= limit {
        Some((scaled, true))
    } else {
        Some((V::ZERO, true))
    }
}

/// Settings of the [`Arbiter`]; every field is SI and documented with its
/// default ([`ArbiterConfig::default`]); [`ArbiterConfig::paper`] is the
/// paper-faithful variant.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArbiterConfig {
    /// Path-fixture stiffness k_o orthogonal to the path, N/m (default 500,
    /// paper §4.1).
    pub fixture_stiffness: f64,
    /// The target field, used while aligning (default [`FieldParams::TARGET`]).
    pub target_field: FieldParams,
    /// The obstacle field, used while avoiding (default
    /// [`FieldParams::OBSTACLE`]). Its radius is also the radius within which
    /// the fixture is off (paper eq. 11).
    pub obstacle_field: FieldParams,
    /// Damping of the stopping law, N·s/m (default 0: no force while
    /// stopping, as in the paper).
    pub stopping_damping: f64,
    /// Viscous damping added to every law's force, N·s/m (default 0: off).
    pub damping: f64,
    /// Time over which the force blends linearly from the old to the new law
    /// after every switch (and from zero at start-up and after a fault), s
    /// (default 0.05; 0 switches instantly, as in the paper).
    pub blend_time: f64,
    /// Limit on the norm of the output force, N (default 3.3, a Geomagic
    /// Touch's peak).
    pub force_limit: f64,
    /// Limit on the rate of change of the output force, N/s (default `None`:
    /// off). When set, ‖F_k − F_(k−1)‖ ≤ rate_limit·dt on every tick that is
    /// not a fault (see [`Arbiter`]).
    pub rate_limit: Option<f64>,
}

impl Default for ArbiterConfig {
    fn default() -> Self {
        Self {
            fixture_stiffness: DEFAULT_FIXTURE_STIFFNESS,
            target_field: FieldParams::TARGET,
            obstacle_field: FieldParams::OBSTACLE,
            stopping_damping: 0.0,
            damping: 0.0,
            blend_time: DEFAULT_BLEND_TIME,
            force_limit: DEFAULT_FORCE_LIMIT,
            rate_limit: None,
        }
    }
}

impl ArbiterConfig {
    /// The paper's assistance (§4, §5.3) for the comparison in the
    /// experiment: the default laws, switched instantly (no blending, no
    /// start-up ramp), no damping, no rate limit.
    ///
    /// Two things stay that the paper does not mention: the norm clamp (the
    /// device saturates at its peak force anyway, and the output must never
    /// exceed it) and the fields' central ramp (eq. 12 has no direction at
    /// the centre; without it the output would be NaN there).
    pub fn paper() -> Self {
        Self {
            blend_time: 0.0,
            ..Self::default()
        }
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN or infinite setting and
    /// [`Error::OutOfRange`] for one outside its range, naming it:
    /// `fixture stiffness`, `field stiffness`, `field margin`, `core radius`
    /// (≥ 0, > 0, > 0 as [`FieldParams::validate`]), `stopping damping`,
    /// `damping`, `blend time` (≥ 0), `force limit`, `rate limit` (> 0).
    pub fn validate(&self) -> Result<(), Error> {
        check_non_negative("fixture stiffness", self.fixture_stiffness)?;
        self.target_field.validate()?;
        self.obstacle_field.validate()?;
        check_non_negative("stopping damping", self.stopping_damping)?;
        check_non_negative("damping", self.damping)?;
        check_non_negative("blend time", self.blend_time)?;
        check_positive("force limit", self.force_limit)?;
        if let Some(rate) = self.rate_limit {
            check_positive("rate limit", rate)?;
        }
        Ok(())
    }

    /// The following law of this configuration.
    #[inline]
    pub fn path_fixture(&self) -> PathFixture {
        PathFixture {
            stiffness: self.fixture_stiffness,
            obstacle_margin: self.obstacle_field.margin,
        }
    }

    /// The aligning law of this configuration.
    #[inline]
    pub fn target_field_law(&self) -> TargetField {
        TargetField {
            params: self.target_field,
        }
    }

    /// The avoiding law of this configuration.
    #[inline]
    pub fn obstacle_field_law(&self) -> ObstacleField {
        ObstacleField {
            params: self.obstacle_field,
        }
    }

    /// The stopping law of this configuration.
    #[inline]
    pub fn stopping_law(&self) -> Damping {
        Damping {
            coefficient: self.stopping_damping,
        }
    }
}

/// One law per intent, for [`Arbiter::update_with`]; borrowed, so a user law
/// can live anywhere (stack, static) without allocation.
#[derive(Clone, Copy)]
pub struct LawSet<'a, V: Vector = Vec2> {
    /// The law while following.
    pub following: &'a dyn Law<V>,
    /// The law while aligning.
    pub aligning: &'a dyn Law<V>,
    /// The law while avoiding.
    pub avoiding: &'a dyn Law<V>,
    /// The law while stopping.
    pub stopping: &'a dyn Law<V>,
}

impl<'a, V: Vector> LawSet<'a, V> {
    /// The law for `intent`.
    pub fn law(&self, intent: Intent) -> &'a dyn Law<V> {
        match intent {
            Intent::Following => self.following,
            Intent::Aligning => self.aligning,
            Intent::Avoiding => self.avoiding,
            Intent::Stopping => self.stopping,
        }
    }
}

/// What happened on a tick besides the force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flags {
    /// Why the tick was a fault (zero force), if it was: the first NaN,
    /// infinity or out-of-range value found in dt, the state, the scene or a
    /// law's result.
    pub fault: Option<Error>,
    /// The norm clamp scaled the force (a law's force or the total).
    pub saturated: bool,
    /// The rate limit shortened the change of force.
    pub rate_limited: bool,
    /// A blend is still in progress after this tick.
    pub blending: bool,
}

/// The arbiter's answer for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArbiterOutput<V = Vec2> {
    /// Force to command, N: finite, norm ≤ the force limit.
    pub force: V,
    /// The law (or regime) in charge on this tick; [`ActiveLaw::None`] on a fault.
    pub active: ActiveLaw,
    /// Progress of the current blend, 0 to 1 (1: the law's force alone).
    pub blend: f64,
    /// Fault, saturation, rate-limit and blending flags.
    pub flags: Flags,
}

/// The stateful arbiter: call [`Arbiter::update`] once per servo tick.
///
/// Each tick: check dt, the state and the scene; evaluate the law of the
/// decided intent (following → [`PathFixture`], aligning → [`TargetField`]
/// of the nearest target, avoiding → [`ObstacleField`] of the nearest
/// obstacle, stopping → [`Damping`] with
/// [`stopping_damping`](ArbiterConfig::stopping_damping), no intent → no
/// force); clamp that force to the limit; blend; add viscous damping; clamp
/// the total; finally, rate-limit.
///
/// **Blending.** Whenever the [`ActiveLaw`] changes (a new intent, a new
/// nearest target or obstacle, the fixture switching off or on at an
/// obstacle's field radius), the arbiter freezes the force it was giving,
/// F_from, and outputs (1 − α)·F_from + α·F_law with α rising linearly from
/// dt/T to 1 over the blend time T. A switch in the middle of a blend starts
/// from the current blended force, so nothing steps. The arbiter also starts
/// (and restarts after a fault or [`reset`](Arbiter::reset)) from zero force,
/// which ramps assistance in.
///
/// **Bounds on the change of force per tick** (F_k the output of tick k,
/// dt_k its time step, L the force limit):
/// - always: F_k is finite and ‖F_k‖ ≤ L;
/// - with a rate limit R: ‖F_k − F_(k−1)‖ ≤ R·dt_k on every tick that is not
///   itself a fault, whatever the intent sequence, the scene or the motion.
///   The rate limit is the last stage and moves the output along the
///   straight line toward the clamped total, so it keeps ‖F_k‖ ≤ L too;
/// - with blending alone, the blend adds at most (dt_k/T)·‖F_law − F_from‖
///   ≤ 2L·dt_k/T per tick; the law's own change with the motion comes on top
///   (k·‖Δx‖ for a spring, b·‖Δv‖ for damping). For a hand at rest the bound
///   is exactly ‖F_k − F_(k−1)‖ ≤ 2L·dt_k/T, at every switch included.
///
/// **Faults.** A NaN or infinite dt, position, velocity or scene value, a
/// dt ≤ 0, a negative radius, or a law error gives zero force at once and
/// the error in [`Flags::fault`]. The zero bypasses the rate limit on
/// purpose: removing force cannot push the hand, and a force computed from
/// bad input (or held stale) can. The arbiter then restarts from zero, so on
/// the first good tick the force ramps in again (by the blend and the rate
/// limit, when set) instead of stepping.
///
/// The arbiter never panics and never allocates.
///
/// # Examples
/// ```
/// use intent_core::assist::{Arbiter, ArbiterConfig, EffectorState, Intent, Scene};
/// use intent_core::Vec2;
///
/// let path = [Vec2::new(0.0, 0.0), Vec2::new(0.1, 0.0)];
/// let scene = Scene::new(&path, &[], &[]);
/// let mut arbiter = Arbiter::new(ArbiterConfig::paper())?;
/// // 4 mm above the path: the fixture pulls down with 500 N/m · 4 mm = 2 N.
/// let state = EffectorState::new(Vec2::new(0.05, 0.004), Vec2::default());
/// let out = arbiter.update(Some(Intent::Following), &state, &scene, 0.001);
/// assert!((out.force.y + 2.0).abs() < 1e-12 && out.flags.fault.is_none());
/// // A NaN anywhere: zero force and a flag, never a NaN.
/// let bad = EffectorState::new(Vec2::new(f64::NAN, 0.0), Vec2::default());
/// let out = arbiter.update(Some(Intent::Following), &bad, &scene, 0.001);
/// assert_eq!(out.force, Vec2::default());
/// assert!(out.flags.fault.is_some());
/// # Ok::<(), intent_core::Error>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Arbiter<V: Vector = Vec2> {
    config: ArbiterConfig,
    /// The law in charge; `None` at start and after a fault or reset.
    active: Option<ActiveLaw>,
    /// Force the current blend starts from (after the per-law clamp), N.
    from: V,
    /// Blend progress α in [0, 1].
    progress: f64,
    /// Last blended law force (before damping), N.
    blended: V,
    /// Last output, N.
    output: V,
}

impl<V: Vector> Default for Arbiter<V> {
    fn default() -> Self {
        Self::with_valid_config(ArbiterConfig::default())
    }
}

impl<V: Vector> Arbiter<V> {
    /// An arbiter with the given settings, starting from zero force.
    ///
    /// # Errors
    /// As [`ArbiterConfig::validate`].
    pub fn new(config: ArbiterConfig) -> Result<Self, Error> {
        config.validate()?;
        Ok(Self::with_valid_config(config))
    }

    fn with_valid_config(config: ArbiterConfig) -> Self {
        Self {
            config,
            active: None,
            from: V::ZERO,
            progress: 0.0,
            blended: V::ZERO,
            output: V::ZERO,
        }
    }

    /// The settings.
    pub fn config(&self) -> &ArbiterConfig {
        &self.config
    }

    /// Replaces the settings, keeping the current force and blend.
    ///
    /// A lower force limit takes effect at once: the remembered forces are
    /// clamped to it, so the next output is within it even when the rate
    /// limit would otherwise move it down slowly (this is the one way the
    /// output can change by more than the rate bound between two ticks).
    ///
    /// # Errors
    /// As [`ArbiterConfig::validate`]; the old settings stay on error.
    pub fn set_config(&mut self, config: ArbiterConfig) -> Result<(), Error> {
        config.validate()?;
        self.config = config;
        let limit = config.force_limit;
        self.output = saturate(self.output, limit).0;
        self.blended = saturate(self.blended, limit).0;
        self.from = saturate(self.from, limit).0;
        Ok(())
    }

    /// Back to the start: zero force, no law, the next force ramps in.
    pub fn reset(&mut self) {
        *self = Self::with_valid_config(self.config);
    }

    /// The scene the laws act in has changed (a new path segment for the
    /// fixture, a new target): the next ticks blend from the present force
    /// to the law's over [`ArbiterConfig::blend_time`], as on a switch of
    /// law. The arbiter cannot tell a changed scene from a moved hand, so
    /// the caller says so; without it, a law whose geometry jumps (the
    /// fixture moving from one segment to the next at a corner) steps.
    pub fn restart_blend(&mut self) {
        self.from = self.blended;
        self.progress = 0.0;
    }

    /// The force output by the last tick, N.
    pub fn force(&self) -> V {
        self.output
    }

    /// The law in charge after the last tick (`None` before the first good
    /// tick and after a fault).
    pub fn active(&self) -> Option<ActiveLaw> {
        self.active
    }

    /// One servo tick with the built-in laws of the configuration.
    ///
    /// `intent` is the recogniser's decision (`None`: no decision yet, no
    /// assistance), `state` the end-effector's position (m) and velocity
    /// (m/s), `scene` the path, targets and obstacles, `dt` the time since
    /// the previous tick (s, > 0; 0.001 at 1 kHz).
    pub fn update(
        &mut self,
        intent: Option<Intent>,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
        dt: f64,
    ) -> ArbiterOutput<V> {
        self.run(
            |config, s, sc| match intent {
                None => Ok(LawOutput::NONE),
                Some(Intent::Following) => config.path_fixture().evaluate(s, sc),
                Some(Intent::Aligning) => config.target_field_law().evaluate(s, sc),
                Some(Intent::Avoiding) => config.obstacle_field_law().evaluate(s, sc),
                Some(Intent::Stopping) => config.stopping_law().evaluate(s, sc),
            },
            state,
            scene,
            dt,
        )
    }

    /// One servo tick with the caller's laws: as [`update`](Arbiter::update),
    /// with `laws.law(intent)` in place of the built-in law. Blending,
    /// damping, saturation, the rate limit and the fault handling are the same.
    pub fn update_with(
        &mut self,
        laws: &LawSet<'_, V>,
        intent: Option<Intent>,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
        dt: f64,
    ) -> ArbiterOutput<V> {
        self.run(
            |_, s, sc| match intent {
                None => Ok(LawOutput::NONE),
                Some(i) => laws.law(i).evaluate(s, sc),
            },
            state,
            scene,
            dt,
        )
    }

    #[inline]
    fn run<E>(
        &mut self,
        evaluate: E,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
        dt: f64,
    ) -> ArbiterOutput<V>
    where
        E: FnOnce(&ArbiterConfig, &EffectorState<V>, &Scene<'_, V>) -> Result<LawOutput<V>, Error>,
    {
        match self.step(evaluate, state, scene, dt) {
            Ok(out) => out,
            Err(error) => self.fault(error),
        }
    }

    #[inline]
    fn step<E>(
        &mut self,
        evaluate: E,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
        dt: f64,
    ) -> Result<ArbiterOutput<V>, Error>
    where
        E: FnOnce(&ArbiterConfig, &EffectorState<V>, &Scene<'_, V>) -> Result<LawOutput<V>, Error>,
    {
        check_inputs(state, scene, dt)?;
        let law = evaluate(&self.config, state, scene)?;
        if !law.force.is_finite() {
            return Err(Error::NonFinite {
                what: "law force",
                index: 0,
            });
        }
        let limit = self.config.force_limit;
        let (law_force, law_saturated) = saturate(law.force, limit);

        let blended = self.blend(law.active, law_force, dt);

        let mut total = blended;
        if self.config.damping > 0.0 {
            total -= state.velocity * self.config.damping;
        }
        let Some((mut total, total_saturated)) = saturate_finite(total, limit) else {
            return Err(Error::NonFinite {
                what: "force",
                index: 0,
            });
        };

        let mut rate_limited = false;
        if let Some(rate) = self.config.rate_limit {
            (total, rate_limited) = rate_limit(self.output, total, rate * dt);
        }
        self.output = total;
        Ok(ArbiterOutput {
            force: total,
            active: law.active,
            blend: self.progress,
            flags: Flags {
                fault: None,
                saturated: law_saturated || total_saturated,
                rate_limited,
                blending: self.progress < 1.0,
            },
        })
    }

    /// The blend toward `law_force` of the `active` law over `dt` s: a
    /// change of law restarts it from the force in force.
    #[inline(always)]
    fn blend(&mut self, active: ActiveLaw, law_force: V, dt: f64) -> V {
        if self.active != Some(active) {
            self.active = Some(active);
            self.from = self.blended;
            self.progress = 0.0;
        }
        let t = self.config.blend_time;
        self.progress = if t > 0.0 {
            (self.progress + dt / t).min(1.0)
        } else {
            1.0
        };
        let blended = if self.progress >= 1.0 {
            law_force
        } else {
            self.from + (law_force - self.from) * self.progress
        };
        self.blended = blended;
        blended
    }

    fn fault(&mut self, error: Error) -> ArbiterOutput<V> {
        self.reset();
        ArbiterOutput {
            force: V::ZERO,
            active: ActiveLaw::None,
            blend: 0.0,
            flags: Flags {
                fault: Some(error),
                ..Flags::default()
            },
        }
    }
}
