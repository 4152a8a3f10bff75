//! The planar task scene: where the trial starts and ends, the targets to
//! visit in order, the obstacles, and the nominal path through them.
//!
//! All lengths are SI metres inside. The built-in [`Scene::paper_default`] is
//! the scene of Yu, Dubey & Pernalete (ICRA 2005) §5.1.
//!
//! # File format (JSON)
//!
//! ```json
//! {
//!   "units": "mm",
//!   "origin": [0, 0],
//!   "home_radius": 8,
//!   "home_dwell": 0.5,
//!   "end_effector_radius": 5,
//!   "targets": [
//!     { "name": "object",      "center": [-80, 50], "radius": 8, "dwell": 0.5 },
//!     { "name": "destination", "center": [ 80, 50], "radius": 8, "dwell": 0.5 }
//!   ],
//!   "obstacles": [
//!     { "name": "obstacle", "center": [0, 45], "radius": 15 }
//!   ],
//!   "paths": [
//!     { "name": "arc", "points": [[0, 0], [-40, 35], [-80, 50]] }
//!   ]
//! }
//! ```
//!
//! - `units`: `"m"` or `"mm"`; every length in the file (points and radii) is
//!   in this unit. Optional, default `"m"`. Times are always seconds.
//! - `origin`: start point `[x, y]`; the trial starts here and ends back here.
//! - `home_radius` (> 0): the zone around the origin that counts as "back
//!   home"; `home_dwell` (s, ≥ 0): how long the end-effector must stay in it
//!   for the return to count (the final stop).
//! - `end_effector_radius` (> 0): radius of the end-effector sphere.
//! - `targets` (at least one): visited in the listed order. A target is
//!   acquired when the end-effector centre stays within `radius` of `center`
//!   for `dwell` seconds without a break (leaving resets the clock).
//! - `order` (optional): `"fixed"` (the default: the targets are goals one
//!   after another in the listed order, the paper's task) or `"any"` (the
//!   targets are candidate goals and the person chooses one: the reference
//!   direction points at the goal inferred from the motion so far,
//!   [`intent_core::goal`]; recordings are scored for which goal was
//!   reached). The simulator runs fixed-order scenes only.
//! - `obstacles` (may be empty): fixed discs the end-effector collides with.
//! - `paths` (optional, may be empty): named polylines in the file's units,
//!   each at least two points with no two consecutive points equal. A curve
//!   is given as a dense polyline. Paths say where the hand is meant to go
//!   when that is not the straight segments between targets; recordings are
//!   scored against them (the reference rule is [`Scene::path_reference`]).
//!   The simulator's operator and the path fixture of a simulated trial
//!   follow the nominal path and ignore `paths`.
//! - `name` fields are optional labels (default `target<i>` / `obstacle<i>` /
//!   `path<i>`). Target dwells may be 0 (a target acquired on entry).
//!
//! Unknown fields are rejected. Validation errors name the field, e.g.
//! `obstacles[0].radius must be > 0 (got -1)`.
//!
//! # Nominal path
//! Straight segments origin → targets (in order) → origin; see
//! [`Scene::nominal_path`].

use std::path::Path;

use intent_core::geometry::{closest_point_on_segment, Vector};
use intent_core::Vec2;
use serde::{Deserialize, Serialize};

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The file that failed.
        path: String,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The text is not valid JSON or does not match the schema.
    #[error("scene: {path}: {source}")]
    Parse {
        /// Where in the document, e.g. `targets[1].center[1]` (`.` for the root).
        path: String,
        /// What serde found there (with line and column).
        source: serde_json::Error,
    },
    /// A value is out of range or the geometry is impossible.
    #[error("{field} {message}")]
    Invalid {
        /// The offending field, e.g. `obstacles[0].radius`.
        field: String,
        /// What is wrong with it, e.g. `must be > 0 (got -1)`.
        message: String,
    },
}

/// A disc the end-effector must reach and dwell in.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Target {
    /// Label used in traces and logs.
    pub name: String,
    /// Centre, m.
    pub center: Vec2,
    /// Radius, m: the end-effector centre must be within it.
    pub radius: f64,
    /// Time the end-effector centre must stay inside without a break, s.
    pub dwell: f64,
}

/// A fixed disc the end-effector collides with.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Obstacle {
    /// Label used in traces and logs.
    pub name: String,
    /// Centre, m.
    pub center: Vec2,
    /// Radius, m.
    pub radius: f64,
}

/// A named polyline the hand is meant to follow.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenePath {
    /// Label.
    pub name: String,
    /// Vertices in order, m (at least two; consecutive ones distinct).
    pub points: Vec<Vec2>,
}

/// Farthest the hand may be from a path for its tangent to be the
/// reference direction, m ([`Scene::path_reference`]): the obstacle
/// field's reach in the deployed system (15 mm obstacle + 20 mm margin),
/// so a hand that leaves a path to avoid something is steered by the
/// pending goal instead.
pub const PATH_CAPTURE_RADIUS: f64 = 0.035;

/// A validated planar task scene, SI units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scene {
    /// Start and end point, m.
    pub origin: Vec2,
    /// Radius of the home zone around the origin, m.
    pub home_radius: f64,
    /// Time to stay in the home zone for the return to count, s.
    pub home_dwell: f64,
    /// Radius of the end-effector sphere, m.
    pub end_effector_radius: f64,
    /// Targets, visited in order.
    pub targets: Vec<Target>,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Explicit paths (may be empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paths: Vec<ScenePath>,
    /// Whether the targets are goals in order or candidates to choose from.
    #[serde(default, skip_serializing_if = "GoalOrder::is_fixed")]
    pub order: GoalOrder,
}

/// In which order a scene's targets are the goal (module docs, `order`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalOrder {
    /// One after another in the listed order (the paper's task).
    #[default]
    Fixed,
    /// Any one of them, the person's choice.
    Any,
}

impl GoalOrder {
    /// True for [`GoalOrder::Fixed`].
    pub fn is_fixed(&self) -> bool {
        *self == GoalOrder::Fixed
    }
}

/// Length unit of a scene file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Units {
    /// Metres.
    #[default]
    #[serde(rename = "m")]
    Metres,
    /// Millimetres.
    #[serde(rename = "mm")]
    Millimetres,
}

impl Units {
    /// Metres per file unit.
    pub fn scale(self) -> f64 {
        match self {
            Units::Metres => 1.0,
            Units::Millimetres => 1e-3,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    center: [f64; 2],
    radius: f64,
    dwell: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    center: [f64; 2],
    radius: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    points: Vec<[f64; 2]>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(default)]
    units: Units,
    origin: [f64; 2],
    home_radius: f64,
    home_dwell: f64,
    end_effector_radius: f64,
    targets: Vec<TargetFile>,
    #[serde(default)]
    obstacles: Vec<ObstacleFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    paths: Vec<PathFile>,
    #[serde(default, skip_serializing_if = "GoalOrder::is_fixed")]
    order: GoalOrder,
}

const MM: f64 = 1e-3;

/// Dwell inside the object and the destination, s. The paper only says "a
/// short time" (§5.1); half a second is our choice.
pub const PAPER_DWELL: f64 = 0.5;

/// Time the end-effector must rest in the home zone to end the trial, s
/// (our choice: long enough to tell a stop from a pass).
pub const PAPER_HOME_DWELL: f64 = 0.5;

fn invalid(field: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        field: field.into(),
        message: message.into(),
    }
}

fn check_point(field: &str, p: [f64; 2]) -> Result<(), SceneError> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be finite (got [{}, {}])", p[0], p[1]),
        ))
    }
}

fn check_positive(field: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be > 0 (got {v})")))
    }
}

fn check_non_negative(field: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be >= 0 (got {v})")))
    }
}

impl Scene {
    /// The paper's scene (§5.1): origin (0, 0); object at (−80, 50) mm and
    /// destination at (80, 50) mm, both 8 mm radius; obstacle at (0, 45) mm,
    /// 15 mm radius; end-effector 5 mm radius; home zone 8 mm (our choice,
    /// the size of the targets). Dwell times [`PAPER_DWELL`] and
    /// [`PAPER_HOME_DWELL`].
    pub fn paper_default() -> Self {
        Scene {
            origin: Vec2::new(0.0, 0.0),
            home_radius: 8.0 * MM,
            home_dwell: PAPER_HOME_DWELL,
            end_effector_radius: 5.0 * MM,
            targets: vec![
                Target {
                    name: "object".into(),
                    center: Vec2::new(-80.0 * MM, 50.0 * MM),
                    radius: 8.0 * MM,
                    dwell: PAPER_DWELL,
                },
                Target {
                    name: "destination".into(),
                    center: Vec2::new(80.0 * MM, 50.0 * MM),
                    radius: 8.0 * MM,
                    dwell: PAPER_DWELL,
                },
            ],
            obstacles: vec![Obstacle {
                name: "obstacle".into(),
                center: Vec2::new(0.0, 45.0 * MM),
                radius: 15.0 * MM,
            }],
            paths: Vec::new(),
            order: GoalOrder::Fixed,
        }
    }

    /// Parses and validates a scene from JSON text (format in the module docs).
    ///
    /// # Errors
    /// [`SceneError::Parse`] for bad JSON, missing or unknown fields;
    /// [`SceneError::Invalid`] naming the field for bad values.
    pub fn from_json_str(text: &str) -> Result<Self, SceneError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: SceneFile = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = e.path().to_string();
            SceneError::Parse {
                path,
                source: e.into_inner(),
            }
        })?;
        de.end().map_err(|source| SceneError::Parse {
            path: ".".into(),
            source,
        })?;
        Self::from_file_struct(file)
    }

    /// Reads, parses and validates a scene file.
    ///
    /// # Errors
    /// [`SceneError::Io`] when the file cannot be read, else as
    /// [`Scene::from_json_str`].
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json_str(&text)
    }

    /// The scene as JSON text in the given units (round-trips through
    /// [`Scene::from_json_str`] up to floating-point unit conversion).
    pub fn to_json_string(&self, units: Units) -> String {
        let s = 1.0 / units.scale();
        let p = |v: Vec2| [v.x * s, v.y * s];
        let file = SceneFile {
            units,
            origin: p(self.origin),
            home_radius: self.home_radius * s,
            home_dwell: self.home_dwell,
            end_effector_radius: self.end_effector_radius * s,
            targets: self
                .targets
                .iter()
                .map(|t| TargetFile {
                    name: Some(t.name.clone()),
                    center: p(t.center),
                    radius: t.radius * s,
                    dwell: t.dwell,
                })
                .collect(),
            obstacles: self
                .obstacles
                .iter()
                .map(|o| ObstacleFile {
                    name: Some(o.name.clone()),
                    center: p(o.center),
                    radius: o.radius * s,
                })
                .collect(),
            paths: self
                .paths
                .iter()
                .map(|q| PathFile {
                    name: Some(q.name.clone()),
                    points: q.points.iter().map(|&v| p(v)).collect(),
                })
                .collect(),
            order: self.order,
        };
        // Serialising plain numbers and strings to a String cannot fail.
        serde_json::to_string_pretty(&file).unwrap_or_default()
    }

    fn from_file_struct(f: SceneFile) -> Result<Self, SceneError> {
        let s = f.units.scale();
        let v = |p: [f64; 2]| Vec2::new(p[0] * s, p[1] * s);
        check_point("origin", f.origin)?;
        check_positive("home_radius", f.home_radius)?;
        check_non_negative("home_dwell", f.home_dwell)?;
        check_positive("end_effector_radius", f.end_effector_radius)?;
        let mut targets = Vec::with_capacity(f.targets.len());
        for (i, t) in f.targets.into_iter().enumerate() {
            check_point(&format!("targets[{i}].center"), t.center)?;
            check_positive(&format!("targets[{i}].radius"), t.radius)?;
            check_non_negative(&format!("targets[{i}].dwell"), t.dwell)?;
            targets.push(Target {
                name: t.name.unwrap_or_else(|| format!("target{i}")),
                center: v(t.center),
                radius: t.radius * s,
                dwell: t.dwell,
            });
        }
        let mut obstacles = Vec::with_capacity(f.obstacles.len());
        for (i, o) in f.obstacles.into_iter().enumerate() {
            check_point(&format!("obstacles[{i}].center"), o.center)?;
            check_positive(&format!("obstacles[{i}].radius"), o.radius)?;
            obstacles.push(Obstacle {
                name: o.name.unwrap_or_else(|| format!("obstacle{i}")),
                center: v(o.center),
                radius: o.radius * s,
            });
        }
        let mut paths = Vec::with_capacity(f.paths.len());
        for (i, q) in f.paths.into_iter().enumerate() {
            for (j, &pt) in q.points.iter().enumerate() {
                check_point(&format!("paths[{i}].points[{j}]"), pt)?;
            }
            paths.push(ScenePath {
                name: q.name.unwrap_or_else(|| format!("path{i}")),
                points: q.points.into_iter().map(v).collect(),
            });
        }
        let scene = Scene {
            origin: v(f.origin),
            home_radius: f.home_radius * s,
            home_dwell: f.home_dwell,
            end_effector_radius: f.end_effector_radius * s,
            targets,
            obstacles,
            paths,
            order: f.order,
        };
        scene.validate()?;
        Ok(scene)
    }

    /// Checks ranges and geometry: positive finite radii, non-negative
    /// dwells, at least one target, no target or the origin reachable only
    /// by overlapping an obstacle, no zero-length path segment.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SceneError> {
        let point = |field: &str, p: Vec2| check_point(field, [p.x, p.y]);
        point("origin", self.origin)?;
        check_positive("home_radius", self.home_radius)?;
        check_non_negative("home_dwell", self.home_dwell)?;
        check_positive("end_effector_radius", self.end_effector_radius)?;
        if self.targets.is_empty() {
            return Err(invalid("targets", "must hold at least one target"));
        }
        let most = intent_core::goal::MAX_GOALS;
        if self.order == GoalOrder::Any && self.targets.len() > most {
            return Err(invalid(
                "targets",
                format!(
                    "must hold at most {most} targets with order \"any\" (got {})",
                    self.targets.len()
                ),
            ));
        }
        for (i, t) in self.targets.iter().enumerate() {
            point(&format!("targets[{i}].center"), t.center)?;
            check_positive(&format!("targets[{i}].radius"), t.radius)?;
            check_non_negative(&format!("targets[{i}].dwell"), t.dwell)?;
        }
        let ee = self.end_effector_radius;
        for (i, o) in self.obstacles.iter().enumerate() {
            point(&format!("obstacles[{i}].center"), o.center)?;
            check_positive(&format!("obstacles[{i}].radius"), o.radius)?;
            // The end-effector centre cannot come closer than o.radius + ee.
            let blocked = o.radius + ee;
            if (self.origin - o.center).norm() <= blocked {
                return Err(invalid(
                    format!("obstacles[{i}]"),
                    "overlaps the origin: the end-effector would start inside it",
                ));
            }
            for (j, t) in self.targets.iter().enumerate() {
                if (t.center - o.center).norm() + t.radius <= blocked {
                    return Err(invalid(
                        format!("obstacles[{i}]"),
                        format!("covers the whole of targets[{j}]: it cannot be reached"),
                    ));
                }
            }
        }
        self.validate_paths()?;
        let path = self.nominal_path();
        for (k, pair) in path.windows(2).enumerate() {
            if (pair[1] - pair[0]).norm() <= intent_core::geometry::ZERO_LENGTH {
                let field = if k == 0 {
                    "targets[0].center".to_string()
                } else if k == self.targets.len() {
                    format!("targets[{}].center", k - 1)
                } else {
                    format!("targets[{k}].center")
                };
                return Err(invalid(
                    field,
                    "coincides with the previous point of the path: zero-length segment",
                ));
            }
        }
        Ok(())
    }

    fn validate_paths(&self) -> Result<(), SceneError> {
        for (i, q) in self.paths.iter().enumerate() {
            if q.points.len() < 2 {
                return Err(invalid(
                    format!("paths[{i}].points"),
                    format!("must hold at least 2 points (got {})", q.points.len()),
                ));
            }
            for (j, &p) in q.points.iter().enumerate() {
                check_point(&format!("paths[{i}].points[{j}]"), [p.x, p.y])?;
            }
            for (j, w) in q.points.windows(2).enumerate() {
                if (w[1] - w[0]).norm() <= intent_core::geometry::ZERO_LENGTH {
                    return Err(invalid(
                        format!("paths[{i}].points[{}]", j + 1),
                        "coincides with the previous point: zero-length segment",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The reference direction from the explicit paths at `position` (m):
    /// the unit tangent, in the direction the polyline is listed, of the
    /// segment of the nearest path closest to `position`, when that path
    /// is within [`PATH_CAPTURE_RADIUS`]; `None` otherwise (no paths, all
    /// farther away), when the reference is the direction toward the
    /// pending goal as without paths. Ties between paths go to the one
    /// listed first.
    pub fn path_reference(&self, position: Vec2) -> Option<Vec2> {
        let mut best: Option<(f64, Vec2)> = None;
        for q in &self.paths {
            for w in q.points.windows(2) {
                let (c, _) = closest_point_on_segment(position, w[0], w[1]);
                let d = (position - c).norm();
                if best.is_none_or(|(b, _)| d < b) {
                    best = intent_core::geometry::normalize(w[1] - w[0]).map(|t| (d, t));
                }
            }
        }
        best.filter(|(d, _)| *d <= PATH_CAPTURE_RADIUS)
            .map(|(_, t)| t)
    }

    /// Vertices of the nominal path: origin, each target centre in order,
    /// origin again (m).
    pub fn nominal_path(&self) -> Vec<Vec2> {
        let mut v = Vec::with_capacity(self.targets.len() + 2);
        v.push(self.origin);
        v.extend(self.targets.iter().map(|t| t.center));
        v.push(self.origin);
        v
    }

    /// The goals in visiting order: every target, then the home zone (centre,
    /// radius m, dwell s).
    pub fn goals(&self) -> Vec<Goal> {
        let mut g: Vec<Goal> = self
            .targets
            .iter()
            .map(|t| Goal {
                center: t.center,
                radius: t.radius,
                dwell: t.dwell,
                is_home: false,
            })
            .collect();
        g.push(Goal {
            center: self.origin,
            radius: self.home_radius,
            dwell: self.home_dwell,
            is_home: true,
        });
        g
    }

    /// Distance from `p` to the nominal path, m (the path-error measure).
    pub fn distance_to_path(&self, p: Vec2) -> f64 {
        distance_to_polyline(p, &self.nominal_path())
    }
}

/// Distance from `p` to the polyline through `vertices` (at least one), m.
pub fn distance_to_polyline(p: Vec2, vertices: &[Vec2]) -> f64 {
    match vertices {
        [] => f64::INFINITY,
        [only] => (p - *only).norm(),
        _ => vertices
            .windows(2)
            .map(|w| (p - closest_point_on_segment(p, w[0], w[1]).0).norm())
            .fold(f64::INFINITY, f64::min),
    }
}

/// One place to reach and dwell in: a target, or the home zone at the end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Goal {
    /// Centre, m.
    pub center: Vec2,
    /// Radius, m.
    pub radius: f64,
    /// Required uninterrupted stay, s.
    pub dwell: f64,
    /// True for the final return to the origin.
    pub is_home: bool,
}
