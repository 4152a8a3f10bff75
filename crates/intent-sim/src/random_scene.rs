//! Random task scenes: 2–4 targets and 0–3 obstacles drawn, seeded, from
//! documented ranges scaled on the paper's scene, keeping only scenes the
//! synthetic operator can complete.
//!
//! # Ranges ([`SceneRanges::default`])
//! The paper's scene (§5.1, [`Scene::paper_default`]) has its targets of
//! 8 mm radius 94 mm from the origin, an obstacle of 15 mm and an
//! end-effector of 5 mm. Drawn scenes keep the end-effector, the home zone
//! (8 mm) and the dwell times ([`PAPER_DWELL`], [`PAPER_HOME_DWELL`]): they
//! are the device and the task's rules, not the layout.
//! - **Counts**: 2–4 targets, 0–3 obstacles, each count uniform, drawn once
//!   per seed (a redraw of the layout keeps them, so the counts stay
//!   uniform whatever the rejection rate of each count).
//! - **Targets**: at a distance from the origin uniform in 50–100 mm (the
//!   paper's 94 mm near the top; 50 mm the smaller scene of the
//!   out-of-sample issue), in a direction uniform over the circle, with a
//!   radius uniform in 6–10 mm (the paper's 8 mm ± 25 %). Every two goals
//!   (targets and the home zone) are at least [`SceneRanges::goal_spacing`]
//!   = 40 mm apart, centre to centre: with the operator's 15 mm approach
//!   ([`Subject::align_distance`]) and 15 mm path tolerance, a segment of
//!   40 mm still has a transport reach of 25 mm before the homing reach,
//!   so every segment has a following phase; and two goal discs never
//!   overlap.
//! - **Obstacles**: radius uniform in 10–18 mm (the paper's 15 mm, down to
//!   the 10 mm of the smaller scene). Each is drawn beside a path
//!   segment chosen uniformly (the nominal path of [`Scene::nominal_path`]):
//!   at a distance along it uniform over the part at least one clearance c
//!   from either end, and at a lateral offset uniform within ±(c +
//!   [`SceneRanges::obstacle_offset_beyond`]), with c the operator's
//!   detour clearance (obstacle radius + end-effector radius +
//!   [`Subject::obstacle_margin`]; [`plan_segment`]). Three in four drawn
//!   obstacles lie on the path (the straight path enters their clearance),
//!   fewer of those kept (183 of 293 over seeds 0–199): rule 3 below rejects
//!   more of the obstacles on the line near its ends. Those on the path
//!   must be gone round, as the paper's obstacle 5 mm off the
//!   object–destination line; the others lie beside it.
//! - **Workspace**: every disc, and every point of the operator's planned
//!   route (with the end-effector's radius), lies within
//!   [`SceneRanges::workspace_radius`] = 120 mm of the origin. The paper's
//!   scene reaches 102 mm (a target's edge) and its detour 80 mm, on the
//!   paper's PHANToM; a Geomagic Touch's workspace radius is about 75 mm,
//!   so the largest drawn scenes need a device with the PHANToM's reach
//!   (or a position scaling).
//!
//! # Completable
//! The operator plans every segment as [`plan_segment`] does: a transport
//! reach, a detour through three via-points on the clearance circle of
//! each obstacle within one clearance of the segment, and a homing reach.
//! A drawn layout is kept only if ([`SceneRanges::check`]):
//! 1. [`Scene::validate`] passes;
//! 2. goals are at least the goal spacing apart;
//! 3. each obstacle's clearance circle stays off every goal disc
//!    (|obstacle − goal| ≥ c + goal radius): the homing and the dwell,
//!    where the hand wanders within the goal, never need a detour, and an
//!    obstacle is never the reason a goal cannot be held;
//! 4. the clearance circles of two obstacles do not overlap (|o₁ − o₂| ≥
//!    c₁ + c₂): there is room for the operator's margin on both sides of
//!    the end-effector between them, and one detour's arc stays off the
//!    other obstacle;
//! 5. every straight leg of the operator's planned route (from
//!    [`plan_segment`] with the margins of [`Subject::base`], which the
//!    [`crate::population`] does not vary) keeps the end-effector at least
//!    half the operator's margin clear of every obstacle: the chords of a
//!    detour's own arc keep cos 22.5° ≈ 0.92 of the clearance, i.e. more
//!    than half the margin for any obstacle radius up to 47 mm, so this
//!    rejects only routes that cut another obstacle's clearance, e.g. two
//!    detours on one segment whose ranges overlap;
//! 6. the route and every disc lie within the workspace radius.
//!
//! A layout that fails is redrawn from the same generator (deterministic for
//! the seed), up to [`SceneRanges::attempts`] times;
//! [`RandomSceneError::Exhausted`] if none is kept.

use intent_core::geometry::{closest_point_on_segment, Vector};
use intent_core::{math, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::operator::{plan_segment, Subject};
use crate::scene::{GoalOrder, Obstacle, Scene, SceneError, Target, PAPER_DWELL, PAPER_HOME_DWELL};

/// A closed interval a length is drawn from uniformly, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower bound, m.
    pub lo: f64,
    /// Upper bound (≥ `lo`), m.
    pub hi: f64,
}

impl Interval {
    fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        self.lo + (self.hi - self.lo) * rng.random::<f64>()
    }
}

/// Why a random scene could not be drawn, or why a scene is not one the
/// generator would keep.
#[derive(Debug, thiserror::Error)]
pub enum RandomSceneError {
    /// A range or setting is malformed.
    #[error("scene ranges: {field} {message}")]
    Range {
        /// The offending field, e.g. `target_radius`.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// No layout was kept within the allowed attempts: the ranges are too
    /// tight for the counts (fewer obstacles, a larger workspace or smaller
    /// radii help).
    #[error(
        "no completable scene for seed {seed} with {targets} targets and {obstacles} obstacles \
         in {attempts} attempts; last rejection: {last}"
    )]
    Exhausted {
        /// The seed.
        seed: u64,
        /// The drawn target count.
        targets: usize,
        /// The drawn obstacle count.
        obstacles: usize,
        /// Layouts tried.
        attempts: usize,
        /// Why the last layout was rejected.
        last: String,
    },
    /// The scene breaks a completability rule (module docs).
    #[error("scene not completable: {0}")]
    Unfit(String),
    /// The scene itself is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
}

/// The ranges random scenes are drawn from and the rules they must meet
/// (module docs: the defaults and why). Lengths in m, times in s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneRanges {
    /// Fewest targets (≥ 1).
    pub min_targets: usize,
    /// Most targets.
    pub max_targets: usize,
    /// Fewest obstacles.
    pub min_obstacles: usize,
    /// Most obstacles.
    pub max_obstacles: usize,
    /// Distance of a target centre from the origin, m.
    pub target_distance: Interval,
    /// Target radius, m.
    pub target_radius: Interval,
    /// Obstacle radius, m.
    pub obstacle_radius: Interval,
    /// How far beyond the detour clearance an obstacle's lateral offset
    /// from its segment may reach, m.
    pub obstacle_offset_beyond: f64,
    /// Least centre-to-centre distance between two goals (targets, home), m.
    pub goal_spacing: f64,
    /// Radius around the origin that holds every disc and the planned
    /// route, m.
    pub workspace_radius: f64,
    /// Home zone radius, m.
    pub home_radius: f64,
    /// End-effector radius, m.
    pub end_effector_radius: f64,
    /// Dwell in each target, s.
    pub dwell: f64,
    /// Dwell in the home zone at the end, s.
    pub home_dwell: f64,
    /// Layouts tried before giving up.
    pub attempts: usize,
}

/// Draws of one target or obstacle before its layout is abandoned and the
/// whole layout redrawn: enough that bad luck alone rarely abandons a
/// layout, few enough that a layout whose earlier items leave no room for
/// the next is given up on quickly.
const TRIES_PER_ITEM: usize = 100;

/// Share of the operator's obstacle margin a planned route must keep clear
/// of every obstacle (module docs, rule 5).
pub const ROUTE_MARGIN_SHARE: f64 = 0.5;

impl Default for SceneRanges {
    /// The documented ranges of the module docs.
    fn default() -> Self {
        SceneRanges {
            min_targets: 2,
            max_targets: 4,
            min_obstacles: 0,
            max_obstacles: 3,
            target_distance: Interval {
                lo: 0.050,
                hi: 0.100,
            },
            target_radius: Interval {
                lo: 0.006,
                hi: 0.010,
            },
            obstacle_radius: Interval {
                lo: 0.010,
                hi: 0.018,
            },
            obstacle_offset_beyond: 0.010,
            goal_spacing: 0.040,
            workspace_radius: 0.120,
            home_radius: 0.008,
            end_effector_radius: 0.005,
            dwell: PAPER_DWELL,
            home_dwell: PAPER_HOME_DWELL,
            attempts: 1000,
        }
    }
}

/// The subject whose plan the completability rules are checked against:
/// [`Subject::base`], whose margins every paper and population subject
/// shares.
fn planner() -> Subject {
    Subject::base("planner")
}

fn clearance(obstacle_radius: f64, end_effector_radius: f64, planner: &Subject) -> f64 {
    obstacle_radius + end_effector_radius + planner.obstacle_margin
}

impl SceneRanges {
    /// Checks that the ranges are well formed.
    ///
    /// # Errors
    /// [`RandomSceneError::Range`] naming the first offending field.
    pub fn validate(&self) -> Result<(), RandomSceneError> {
        let range = |field, message: String| Err(RandomSceneError::Range { field, message });
        if self.min_targets == 0 || self.min_targets > self.max_targets {
            return range(
                "min_targets",
                format!(
                    "must be >= 1 and <= max_targets (got {}..={})",
                    self.min_targets, self.max_targets
                ),
            );
        }
        if self.min_obstacles > self.max_obstacles {
            return range(
                "min_obstacles",
                format!(
                    "must be <= max_obstacles (got {}..={})",
                    self.min_obstacles, self.max_obstacles
                ),
            );
        }
        for (field, i) in [
            ("target_distance", self.target_distance),
            ("target_radius", self.target_radius),
            ("obstacle_radius", self.obstacle_radius),
        ] {
            if !(i.lo.is_finite() && i.hi.is_finite() && i.lo > 0.0 && i.lo <= i.hi) {
                return range(
                    field,
                    format!("must have 0 < lo <= hi, finite (got [{}, {}])", i.lo, i.hi),
                );
            }
        }
        for (field, v, positive) in [
            ("obstacle_offset_beyond", self.obstacle_offset_beyond, false),
            ("goal_spacing", self.goal_spacing, true),
            ("workspace_radius", self.workspace_radius, true),
            ("home_radius", self.home_radius, true),
            ("end_effector_radius", self.end_effector_radius, true),
            ("dwell", self.dwell, false),
            ("home_dwell", self.home_dwell, false),
        ] {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                let bound = if positive { "> 0" } else { ">= 0" };
                return range(field, format!("must be {bound} (got {v})"));
            }
        }
        if self.attempts == 0 {
            return range("attempts", "must be >= 1".into());
        }
        Ok(())
    }

    /// Draws the scene of `seed` (module docs).
    ///
    /// # Errors
    /// [`RandomSceneError::Range`] for malformed ranges,
    /// [`RandomSceneError::Exhausted`] when no layout is kept within
    /// [`SceneRanges::attempts`].
    pub fn draw(&self, seed: u64) -> Result<Scene, RandomSceneError> {
        self.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let targets = rng.random_range(self.min_targets..=self.max_targets);
        let obstacles = rng.random_range(self.min_obstacles..=self.max_obstacles);
        let mut last = String::new();
        for _ in 0..self.attempts {
            match self.try_layout(&mut rng, targets, obstacles) {
                Ok(scene) => return Ok(scene),
                Err(reason) => last = reason,
            }
        }
        Err(RandomSceneError::Exhausted {
            seed,
            targets,
            obstacles,
            attempts: self.attempts,
            last,
        })
    }

    fn try_layout(
        &self,
        rng: &mut ChaCha8Rng,
        n_targets: usize,
        n_obstacles: usize,
    ) -> Result<Scene, String> {
        let mut scene = Scene {
            origin: Vec2::ZERO,
            home_radius: self.home_radius,
            home_dwell: self.home_dwell,
            end_effector_radius: self.end_effector_radius,
            targets: Vec::with_capacity(n_targets),
            obstacles: Vec::with_capacity(n_obstacles),
            paths: Vec::new(),
            order: GoalOrder::Fixed,
        };
        for i in 0..n_targets {
            let target = (0..TRIES_PER_ITEM)
                .map(|_| self.draw_target(rng, i))
                .find(|t| self.target_fits(&scene, t))
                .ok_or_else(|| format!("no room for target {i}"))?;
            scene.targets.push(target);
        }
        let planner = planner();
        for j in 0..n_obstacles {
            let obstacle = (0..TRIES_PER_ITEM)
                .filter_map(|_| self.draw_obstacle(rng, &scene, &planner, j))
                .find(|o| self.obstacle_fits(&scene, &planner, o))
                .ok_or_else(|| format!("no room for obstacle {j}"))?;
            scene.obstacles.push(obstacle);
        }
        self.check(&scene).map_err(|e| e.to_string())?;
        Ok(scene)
    }

    fn draw_target(&self, rng: &mut ChaCha8Rng, index: usize) -> Target {
        let distance = self.target_distance.draw(rng);
        let angle = core::f64::consts::TAU * rng.random::<f64>();
        let direction = Vec2::new(
            math::cos(angle),
            math::cos(angle - core::f64::consts::FRAC_PI_2),
        );
        Target {
            name: format!("target{index}"),
            center: direction * distance,
            radius: self.target_radius.draw(rng),
            dwell: self.dwell,
        }
    }

    fn target_fits(&self, scene: &Scene, t: &Target) -> bool {
        let inside = t.center.norm() + t.radius <= self.workspace_radius;
        let spaced = (t.center - scene.origin).norm() >= self.goal_spacing
            && scene
                .targets
                .iter()
                .all(|o| (t.center - o.center).norm() >= self.goal_spacing);
        inside && spaced
    }

    /// An obstacle beside a uniformly chosen segment (module docs), or
    /// `None` when the segment is too short to hold its detour.
    fn draw_obstacle(
        &self,
        rng: &mut ChaCha8Rng,
        scene: &Scene,
        planner: &Subject,
        index: usize,
    ) -> Option<Obstacle> {
        let path = scene.nominal_path();
        let k = rng.random_range(0..path.len() - 1);
        let radius = self.obstacle_radius.draw(rng);
        let along_u = rng.random::<f64>();
        let offset_u = rng.random::<f64>();
        let (a, b) = (path[k], path[k + 1]);
        let length = (b - a).norm();
        let c = clearance(radius, self.end_effector_radius, planner);
        if length <= 2.0 * c {
            return None;
        }
        let u = (b - a) * (1.0 / length);
        let along = c + (length - 2.0 * c) * along_u;
        let reach = c + self.obstacle_offset_beyond;
        let offset = reach * (2.0 * offset_u - 1.0);
        Some(Obstacle {
            name: format!("obstacle{index}"),
            center: a + u * along + u.perp() * offset,
            radius,
        })
    }

    fn obstacle_fits(&self, scene: &Scene, planner: &Subject, o: &Obstacle) -> bool {
        let c = clearance(o.radius, self.end_effector_radius, planner);
        let inside = o.center.norm() + o.radius <= self.workspace_radius;
        let off_goals = scene
            .goals()
            .iter()
            .all(|g| (o.center - g.center).norm() >= c + g.radius);
        let apart = scene.obstacles.iter().all(|p| {
            let cp = clearance(p.radius, self.end_effector_radius, planner);
            (o.center - p.center).norm() >= c + cp
        });
        inside && off_goals && apart
    }

    /// Checks the completability rules of the module docs on any scene
    /// (drawn or not); the paper's scene passes them.
    ///
    /// # Errors
    /// [`RandomSceneError::Scene`] when [`Scene::validate`] fails,
    /// [`RandomSceneError::Unfit`] naming the first broken rule.
    pub fn check(&self, scene: &Scene) -> Result<(), RandomSceneError> {
        scene.validate()?;
        let unfit = |m: String| Err(RandomSceneError::Unfit(m));
        let planner = planner();
        let ee = scene.end_effector_radius;
        let goals = scene.goals();
        for (i, g) in goals.iter().enumerate() {
            if g.center.norm() + g.radius > self.workspace_radius {
                return unfit(format!(
                    "goal {i} reaches beyond the workspace radius {} m",
                    self.workspace_radius
                ));
            }
            for (j, h) in goals.iter().enumerate().skip(i + 1) {
                if (g.center - h.center).norm() < self.goal_spacing {
                    return unfit(format!(
                        "goals {i} and {j} are closer than the goal spacing {} m",
                        self.goal_spacing
                    ));
                }
            }
        }
        for (i, o) in scene.obstacles.iter().enumerate() {
            let c = clearance(o.radius, ee, &planner);
            if o.center.norm() + o.radius > self.workspace_radius {
                return unfit(format!(
                    "obstacles[{i}] reaches beyond the workspace radius {} m",
                    self.workspace_radius
                ));
            }
            if let Some((j, _)) = goals
                .iter()
                .enumerate()
                .find(|(_, g)| (o.center - g.center).norm() < c + g.radius)
            {
                return unfit(format!(
                    "obstacles[{i}]'s detour clearance ({c} m) reaches into goal {j}"
                ));
            }
            for (j, p) in scene.obstacles.iter().enumerate().skip(i + 1) {
                let cp = clearance(p.radius, ee, &planner);
                if (o.center - p.center).norm() < c + cp {
                    return unfit(format!(
                        "obstacles[{i}] and obstacles[{j}]: detour clearances overlap"
                    ));
                }
            }
        }
        let path = scene.nominal_path();
        for (k, goal) in goals.iter().enumerate() {
            let mut route = vec![path[k]];
            route.extend(
                plan_segment(scene, &planner, path[k], goal)
                    .iter()
                    .map(|l| l.to),
            );
            if let Some(p) = route.iter().find(|p| p.norm() + ee > self.workspace_radius) {
                return unfit(format!(
                    "segment {k}: the planned route reaches ({}, {}) m, beyond the workspace",
                    p.x, p.y
                ));
            }
            for (i, o) in scene.obstacles.iter().enumerate() {
                let keep = o.radius + ee + ROUTE_MARGIN_SHARE * planner.obstacle_margin;
                let closest = route
                    .windows(2)
                    .map(|w| (o.center - closest_point_on_segment(o.center, w[0], w[1]).0).norm())
                    .fold(f64::INFINITY, f64::min);
                if closest < keep {
                    return unfit(format!(
                        "segment {k}: the planned route passes {closest} m from obstacles[{i}]'s \
                         centre, within {keep} m"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The random scene of `seed` from the default [`SceneRanges`] (module
/// docs).
///
/// # Errors
/// [`RandomSceneError::Exhausted`] when no layout is kept within the
/// default attempts (not seen for seeds 0–199, tested).
pub fn random_scene(seed: u64) -> Result<Scene, RandomSceneError> {
    SceneRanges::default().draw(seed)
}
