//! The arbiter fed arbitrary settings, scenes and state sequences.
//!
//! Properties on every tick: the force is finite and its norm ≤ the force
//! limit; a tick that is not a fault and follows no settings change moves
//! the force by at most rate_limit·dt (when the rate limit is on); a fault
//! gives exactly zero force. Settings are accepted iff they validate.
#![no_main]

use intent_core::assist::{Arbiter, ArbiterConfig, EffectorState, FieldParams, Scene, Sphere};
use intent_core::geometry::Vector;
use intent_core::{Intent, Vec2};
use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;

#[derive(Arbitrary, Debug, Clone, Copy)]
struct Field {
    stiffness: f64,
    margin: f64,
    core_radius: f64,
}

#[derive(Arbitrary, Debug, Clone, Copy)]
struct Config {
    fixture_stiffness: f64,
    target_field: Field,
    obstacle_field: Field,
    stopping_damping: f64,
    damping: f64,
    blend_time: f64,
    force_limit: f64,
    rate_limit: Option<f64>,
}

impl Config {
    fn get(self) -> ArbiterConfig {
        let f = |x: Field| FieldParams {
            stiffness: x.stiffness,
            margin: x.margin,
            core_radius: x.core_radius,
        };
        ArbiterConfig {
            fixture_stiffness: self.fixture_stiffness,
            target_field: f(self.target_field),
            obstacle_field: f(self.obstacle_field),
            stopping_damping: self.stopping_damping,
            damping: self.damping,
            blend_time: self.blend_time,
            force_limit: self.force_limit,
            rate_limit: self.rate_limit,
        }
    }
}

#[derive(Arbitrary, Debug)]
enum Op {
    Tick {
        intent: u8,
        position: [f64; 2],
        velocity: [f64; 2],
        dt: f64,
    },
    Reset,
    SetConfig(Config),
}

#[derive(Arbitrary, Debug)]
struct Input {
    /// Use the default settings (most ticks then exercise the laws) or the
    /// fuzzed ones.
    default_config: bool,
    config: Config,
    path: Vec<[f64; 2]>,
    targets: Vec<([f64; 2], f64)>,
    obstacles: Vec<([f64; 2], f64)>,
    ops: Vec<Op>,
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fuzz_target!(|input: Input| {
    let mut config = if input.default_config {
        ArbiterConfig {
            rate_limit: input.config.rate_limit,
            ..ArbiterConfig::default()
        }
    } else {
        input.config.get()
    };
    let mut arbiter = match Arbiter::<Vec2>::new(config) {
        Ok(a) => a,
        Err(_) => {
            assert!(config.validate().is_err());
            return;
        }
    };
    let path: Vec<Vec2> = input.path.iter().copied().map(v).collect();
    let targets: Vec<Sphere> = input
        .targets
        .iter()
        .map(|&(c, r)| Sphere::new(v(c), r))
        .collect();
    let obstacles: Vec<Sphere> = input
        .obstacles
        .iter()
        .map(|&(c, r)| Sphere::new(v(c), r))
        .collect();
    let scene = Scene::new(&path, &targets, &obstacles);
    let mut previous = Vec2::ZERO;
    let mut settings_changed = false;
    for op in input.ops.iter().take(4096) {
        match *op {
            Op::Reset => {
                arbiter.reset();
                assert_eq!(arbiter.force(), Vec2::ZERO);
                previous = Vec2::ZERO;
            }
            Op::SetConfig(c) => {
                let new = c.get();
                match arbiter.set_config(new) {
                    Ok(()) => {
                        config = new;
                        settings_changed = true;
                        assert!(arbiter.force().norm() <= config.force_limit);
                    }
                    Err(_) => assert!(new.validate().is_err()),
                }
            }
            Op::Tick {
                intent,
                position,
                velocity,
                dt,
            } => {
                let intent = Intent::from_index(usize::from(intent % 5));
                let state = EffectorState::new(v(position), v(velocity));
                let out = arbiter.update(intent, &state, &scene, dt);
                let f = out.force;
                assert!(f.is_finite(), "non-finite force {f:?}");
                let limit = config.force_limit;
                assert!(f.norm() <= limit, "|F| = {} > limit {limit}", f.norm());
                assert_eq!(arbiter.force(), f);
                if out.flags.fault.is_some() {
                    assert_eq!(f, Vec2::ZERO);
                } else if let (Some(rate), false) = (config.rate_limit, settings_changed) {
                    let step = (f - previous).norm();
                    let bound = rate * dt;
                    // Rounding: a few ulps of the step and of the forces.
                    let slack = bound * 1e-12 + 8.0 * f64::EPSILON * limit;
                    assert!(
                        step <= bound + slack,
                        "step {step} > {bound} (rate {rate}, dt {dt})"
                    );
                }
                settings_changed = false;
                previous = f;
            }
        }
    }
});
