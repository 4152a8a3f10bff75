//! Point-to-point reaches of the synthetic operator beside the GoFitts
//! person's (docs/operator-vs-human.md): five statistics, each defined
//! here once and applied to both.
//!
//! A reach is a 100 Hz sequence of positions (m) and velocities (m/s)
//! from its start to its end (GoFitts: the trial, from the previous
//! click to this click; simulator: from the trial's start until the
//! target is acquired), with the start and target centre and the target
//! width W (diameter). Speeds are smoothed by a centred 5-sample (50 ms)
//! moving average first: the mouse moves in whole pixels (0.25 mm), which
//! at 100 Hz quantises speed in steps of 25 mm/s.
//!
//! 1. **Peak speed against distance**: the peak of the smoothed speed,
//!    m/s, and the least-squares line of peak speed on the distance A.
//! 2. **Time to peak as a share of the movement time**: (time of the peak
//!    − onset) / (offset − onset), onset and offset being the first and
//!    the last sample whose smoothed speed exceeds 10 % of the peak.
//! 3. **Orthogonal to parallel velocity in the fast phase**: RMS of v_o
//!    over RMS of v_p, against the direction from the hand to the target
//!    centre, over the samples whose smoothed speed exceeds half the peak.
//! 4. **Endpoint spread against target width**: the standard deviation of
//!    the end positions along the start→target axis (relative to the
//!    target centre), over the reaches of one condition, divided by W.
//! 5. **Corrective sub-movements**: the speed peaks after the primary
//!    one, counting a local maximum of the smoothed speed above 10 % of
//!    the peak when the minimum since the previous counted maximum is
//!    below 70 % of the smaller of the two.

use intent::core::decompose::decompose_planar;
use intent::core::{Vec2, Vector};

/// One reach (module docs).
#[derive(Debug, Clone)]
pub struct Reach {
    /// Positions at 100 Hz, m.
    pub position: Vec<Vec2>,
    /// Velocities at 100 Hz, m/s.
    pub velocity: Vec<Vec2>,
    /// Start point, m.
    pub start: Vec2,
    /// Target centre, m.
    pub target: Vec2,
    /// Target width (diameter), m.
    pub width: f64,
}

/// The per-reach statistics 1, 2, 3 and 5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachStats {
    /// Distance start → target, m.
    pub distance: f64,
    /// Peak smoothed speed, m/s.
    pub peak_speed: f64,
    /// Time to peak over movement time.
    pub time_to_peak_share: f64,
    /// RMS v_o / RMS v_p in the fast phase.
    pub ortho_over_parallel: f64,
    /// Sub-movements after the primary one.
    pub corrections: usize,
}

/// Sample spacing, s.
const DT: f64 = 0.01;

fn smoothed_speed(v: &[Vec2]) -> Vec<f64> {
    let s: Vec<f64> = v.iter().map(|v| v.norm()).collect();
    (0..s.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(2), (i + 3).min(s.len()));
            s[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

/// Sub-movements after the primary one (statistic 5).
fn corrections(speed: &[f64], floor: f64) -> usize {
    let mut peaks = 0usize;
    let (mut last_peak, mut low_since) = (None::<f64>, f64::INFINITY);
    for i in 1..speed.len().saturating_sub(1) {
        low_since = low_since.min(speed[i]);
        let is_max = speed[i] > speed[i - 1] && speed[i] >= speed[i + 1] && speed[i] > floor;
        if !is_max {
            continue;
        }
        match last_peak {
            None => {
                peaks = 1;
                last_peak = Some(speed[i]);
            }
            Some(p) if low_since < 0.7 * p.min(speed[i]) => {
                peaks += 1;
                last_peak = Some(speed[i]);
            }
            Some(p) => last_peak = Some(p.max(speed[i])),
        }
        low_since = f64::INFINITY;
    }
    peaks.saturating_sub(1)
}

impl Reach {
    /// Statistics 1, 2, 3 and 5 of this reach; `None` for a reach too
    /// short or without motion.
    pub fn stats(&self) -> Option<ReachStats> {
        let speed = smoothed_speed(&self.velocity);
        let (k_peak, &peak) = speed.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
        if speed.len() < 5 || peak <= 0.0 {
            return None;
        }
        let onset = speed.iter().position(|&s| s > 0.1 * peak)?;
        let end = speed.iter().rposition(|&s| s > 0.1 * peak)?;
        let (mut p2, mut o2, mut n) = (0.0, 0.0, 0usize);
        for ((p, v), s) in self.position.iter().zip(&self.velocity).zip(&speed) {
            if *s > 0.5 * peak {
                let c = decompose_planar(*v, self.target - *p);
                p2 += c.parallel * c.parallel;
                o2 += c.orthogonal * c.orthogonal;
                n += 1;
            }
        }
        Some(ReachStats {
            distance: (self.target - self.start).norm(),
            peak_speed: peak,
            time_to_peak_share: (k_peak - onset) as f64 * DT / ((end - onset).max(1) as f64 * DT),
            ortho_over_parallel: if n > 0 && p2 > 0.0 {
                (o2 / p2).sqrt()
            } else {
                f64::NAN
            },
            corrections: corrections(&speed[onset..=end], 0.1 * peak),
        })
    }

    /// Signed end position along the start → target axis, relative to the
    /// target centre, m (statistic 4 takes its spread).
    pub fn endpoint_along_axis(&self) -> Option<f64> {
        let axis = intent::core::geometry::normalize(self.target - self.start)?;
        Some((*self.position.last()? - self.target).dot(axis))
    }
}

/// Least-squares line `y = a + b x`: (a, b).
pub fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

/// Sample standard deviation.
pub fn std_dev(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// A minimum-jerk reach (Flash & Hogan 1985) of distance `a` m over `t` s:
/// the profile whose statistics are known in closed form.
fn minimum_jerk(a: f64, t: f64, lateral: f64) -> Reach {
    let n = (t / DT).round() as usize + 1;
    let (mut position, mut velocity) = (Vec::new(), Vec::new());
    for k in 0..n {
        let s = k as f64 * DT / t;
        let x = a * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
        let v = a / t * (30.0 * s * s - 60.0 * s.powi(3) + 30.0 * s.powi(4));
        position.push(Vec2::new(x, lateral * x));
        velocity.push(Vec2::new(v, lateral * v));
    }
    Reach {
        position,
        velocity,
        start: Vec2::ZERO,
        target: Vec2::new(a, 0.0),
        width: 0.01,
    }
}

#[test]
fn statistics_of_a_minimum_jerk_reach_are_its_closed_form() {
    // Peak speed 1.875 A / T at mid-movement; smoothing a 5-sample window
    // over a 1 s reach lowers the peak by well under 0.1 %.
    const PEAK_TOL: f64 = 2e-3;
    let r = minimum_jerk(0.1, 1.0, 0.0).stats().unwrap();
    assert!((r.peak_speed / 0.1875 - 1.0).abs() < PEAK_TOL, "{r:?}");
    // Symmetric profile: onset and offset at 10 % of the peak, peak midway.
    assert!((r.time_to_peak_share - 0.5).abs() < 0.02, "{r:?}");
    assert_eq!(r.corrections, 0);
    assert!(r.ortho_over_parallel.abs() < 1e-12);
    // Two reaches joined: one correction.
    let (a, b) = (minimum_jerk(0.1, 1.0, 0.0), minimum_jerk(0.01, 0.3, 0.0));
    let joined = Reach {
        velocity: a.velocity.iter().chain(&b.velocity).copied().collect(),
        position: a.position.iter().chain(&b.position).copied().collect(),
        ..a
    };
    assert_eq!(joined.stats().unwrap().corrections, 1);
}

#[test]
fn line_fit_and_spread_known_answers() {
    let (a, b) = line_fit(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]);
    assert!((a - 1.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12);
    assert!((std_dev(&[1.0, 2.0, 3.0, 4.0]) - 1.290_994_448_735_805_6).abs() < 1e-12);
}

/// The GoFitts person's reaches (the trials as `intent` reads their CSV).
fn human_reaches() -> Vec<Reach> {
    use super::gofitts::{read_trace, recording_options, trace_path, PX_M};
    let dir = tempfile::tempdir().unwrap();
    read_trace(&trace_path())
        .iter()
        .filter_map(|t| {
            let csv = dir.path().join(format!("{}.csv", t.stem()));
            std::fs::write(&csv, t.csv()).unwrap();
            let s = intent::log::read_csv_stream(&csv, &recording_options()).ok()?;
            let seg = s.segments.first()?;
            let m = |p: [f64; 2]| Vec2::new(p[0] * PX_M, p[1] * PX_M);
            Some(Reach {
                position: seg
                    .position
                    .as_ref()?
                    .iter()
                    .map(|&p| Vec2::new(p[0], p[1]))
                    .collect(),
                velocity: seg
                    .velocity
                    .iter()
                    .map(|&v| Vec2::new(v[0], v[1]))
                    .collect(),
                start: m(t.from),
                target: m(t.to),
                width: t.w * PX_M,
            })
        })
        .collect()
}

/// The synthetic operator's reaches: one target at the GoFitts distances
/// and widths (25, 50, 100 mm; 5, 10, 20 mm), the paper's dwell, no
/// obstacle; the four paper subjects on tuning seeds 0–2; a reach runs
/// from the start to the target's acquisition.
fn operator_reaches() -> Vec<Reach> {
    use intent::sim::operator::Subject;
    use intent::sim::trial::{run_trial, NoAssistance, TrialConfig};
    let mut out = Vec::new();
    for a_mm in [25.0, 50.0, 100.0] {
        for w_mm in [5.0, 10.0, 20.0] {
            let text = format!(
                r#"{{"units": "mm", "origin": [0, 0], "home_radius": {r}, "home_dwell": 0.5,
                "end_effector_radius": 2, "targets": [{{"center": [{a_mm}, 0], "radius": {r}, "dwell": 0.5}}]}}"#,
                r = w_mm / 2.0
            );
            let scene = intent::sim::scene::Scene::from_json_str(&text).unwrap();
            for (i, subject) in Subject::paper_subjects().iter().enumerate() {
                for seed in 0..3u64 {
                    let r = run_trial(
                        &scene,
                        subject,
                        &mut NoAssistance,
                        &TrialConfig::default(),
                        seed * 4 + i as u64,
                    )
                    .unwrap();
                    let reach: Vec<_> = r
                        .trace
                        .samples
                        .iter()
                        .take_while(|s| s.segment == 0)
                        .collect();
                    out.push(Reach {
                        position: reach.iter().map(|s| s.position).collect(),
                        velocity: reach.iter().map(|s| s.velocity).collect(),
                        start: scene.origin,
                        target: scene.targets[0].center,
                        width: w_mm * 1e-3,
                    });
                }
            }
        }
    }
    out
}

fn summarise(name: &str, reaches: &[Reach]) {
    let stats: Vec<(ReachStats, &Reach)> = reaches
        .iter()
        .filter_map(|r| r.stats().map(|s| (s, r)))
        .collect();
    let col =
        |f: &dyn Fn(&ReachStats) -> f64| -> Vec<f64> { stats.iter().map(|(s, _)| f(s)).collect() };
    let mean = |v: &[f64]| {
        v.iter().filter(|x| x.is_finite()).sum::<f64>()
            / v.iter().filter(|x| x.is_finite()).count() as f64
    };
    let (a, b) = line_fit(&col(&|s| s.distance), &col(&|s| s.peak_speed));
    println!("{name}: {} reaches", stats.len());
    println!("  1. peak speed = {a:.3} m/s + {b:.2} /s × A");
    for d in [0.025, 0.05, 0.1] {
        let v: Vec<f64> = stats
            .iter()
            .filter(|(s, _)| (s.distance - d).abs() < 0.2 * d)
            .map(|(s, _)| s.peak_speed)
            .collect();
        println!(
            "     A ≈ {:.0} mm: mean peak {:.3} m/s over {}",
            d * 1e3,
            mean(&v),
            v.len()
        );
    }
    println!(
        "  2. time to peak / movement time: mean {:.3}",
        mean(&col(&|s| s.time_to_peak_share))
    );
    println!(
        "  3. RMS v_o / RMS v_p, fast phase: mean {:.3}",
        mean(&col(&|s| s.ortho_over_parallel))
    );
    for w in [0.005, 0.01, 0.02] {
        let ends: Vec<f64> = stats
            .iter()
            .filter(|(_, r)| (r.width - w).abs() < 1e-4)
            .filter_map(|(_, r)| r.endpoint_along_axis())
            .collect();
        println!(
            "  4. W = {:.0} mm: endpoint SD / W = {:.3} over {}",
            w * 1e3,
            std_dev(&ends) / w,
            ends.len()
        );
    }
    let c = col(&|s| s.corrections as f64);
    println!(
        "  5. corrective sub-movements: mean {:.2}, share with none {:.2}",
        mean(&c),
        c.iter().filter(|&&x| x == 0.0).count() as f64 / c.len() as f64
    );
}

/// The table of docs/operator-vs-human.md: `cargo test --release --test
/// tests -- --ignored operator_beside_the_person --nocapture`.
#[test]
#[ignore]
fn operator_beside_the_person() {
    summarise("GoFitts person (mouse, 0.25 mm/px)", &human_reaches());
    summarise(
        "synthetic operator (4 subjects, tuning seeds)",
        &operator_reaches(),
    );
}
