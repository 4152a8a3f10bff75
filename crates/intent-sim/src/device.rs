//! The haptic device's end-effector as a rapier2d rigid body in the plane.
//!
//! One dynamic ball (the end-effector sphere of the scene) carries the
//! device's apparent mass at the tip plus the hand mass coupled to it, with
//! viscous damping; the obstacles are fixed ball colliders it collides with.
//! Gravity is zero (the paper constrains the device to a plane, §5.1). The
//! world is stepped at 1 kHz, the servo rate of desk haptic devices, and
//! rapier2d's `enhanced-determinism` makes the same forces give the same
//! trajectory on every platform.
//!
//! # Parameters and their sources
//! - Apparent mass at the tip 45 g: the Geomagic Touch (formerly Sensable
//!   PHANToM Omni) specification sheet gives "apparent mass at tip < 45 g".
//! - Viscous damping 0.5 N·s/m: the specification gives only back-drive
//!   friction (< 0.26 N); we use a small linear damping as a stand-in (0.05 N
//!   at 0.1 m/s) and do not model the Coulomb part.
//! - Obstacle contact: frictionless and inelastic (restitution 0), like a
//!   GHOST/OpenHaptics sphere primitive (the paper renders its scene with
//!   GHOST's `gstScene`).
//!
//! # Contacts
//! rapier2d resolves the contact. Counting is geometric, after each step:
//! the end-effector touches an obstacle when the distance between centres is
//! at most the sum of radii plus [`CONTACT_TOLERANCE`]. [`Device`] counts
//! contact *starts* (a step in contact after a step not in contact with that
//! obstacle) and *steps in contact* (any obstacle).

use intent_core::Vec2;
use intent_core::Vector;
use rapier2d::prelude::{
    ColliderBuilder, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, Vector as RVec,
};

use crate::scene::Scene;

/// Servo period, s (1 kHz).
pub const SERVO_DT: f64 = 1e-3;

/// Slack added to the sum of radii when testing for contact, m. Rapier keeps
/// resting contacts within its allowed linear error, a small fraction of
/// [`RAPIER_LENGTH_UNIT`] (0.05 mm here), so a 0.1 mm slack counts them.
pub const CONTACT_TOLERANCE: f64 = 1e-4;

/// Typical object size handed to rapier2d as `length_unit`, m: its contact
/// tolerances scale with it, and the scene is millimetre-sized.
pub const RAPIER_LENGTH_UNIT: f32 = 0.01;

/// Mechanical parameters of the device.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DeviceParams {
    /// Apparent mass of the device at its tip, kg (Geomagic Touch: 0.045).
    pub apparent_mass: f64,
    /// Viscous damping at the tip, N·s/m.
    pub damping: f64,
    /// Servo period, s.
    pub dt: f64,
}

impl Default for DeviceParams {
    /// A Geomagic Touch / PHANToM Omni-like device at 1 kHz (see module docs).
    fn default() -> Self {
        DeviceParams {
            apparent_mass: 0.045,
            damping: 0.5,
            dt: SERVO_DT,
        }
    }
}

/// Contact state after one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepContacts {
    /// The end-effector touches some obstacle after this step.
    pub in_contact: bool,
    /// Number of obstacles whose contact started at this step.
    pub started: usize,
}

/// The simulated end-effector in its rapier2d world.
pub struct Device {
    world: PhysicsWorld,
    body: RigidBodyHandle,
    obstacles: Vec<(Vec2, f64)>,
    touching: Vec<bool>,
    ee_radius: f64,
    mass: f64,
    contact_starts: usize,
    steps_in_contact: usize,
    dt: f64,
}

fn to_rapier(v: Vec2) -> RVec {
    RVec::new(v.x as f32, v.y as f32)
}

fn from_rapier(v: RVec) -> Vec2 {
    Vec2::new(f64::from(v.x), f64::from(v.y))
}

impl Device {
    /// Builds the world: the end-effector at `start` (m) at rest, with mass
    /// `params.apparent_mass + coupled_mass` (kg; the hand's effective mass
    /// held to the stylus), and every obstacle of `scene` as a fixed ball.
    pub fn new(scene: &Scene, params: &DeviceParams, coupled_mass: f64, start: Vec2) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = RVec::ZERO;
        world.integration_parameters.dt = params.dt as f32;
        world.integration_parameters.length_unit = RAPIER_LENGTH_UNIT;
        let mass = params.apparent_mass + coupled_mass.max(0.0);
        let body = RigidBodyBuilder::dynamic()
            .translation(to_rapier(start))
            .lock_rotations()
            .linear_damping((params.damping / mass) as f32)
            .can_sleep(false)
            .build();
        let collider = ColliderBuilder::ball(scene.end_effector_radius as f32)
            // Mass comes from the body's additional mass, not from density.
            .density(0.0)
            .friction(0.0)
            .restitution(0.0)
            .build();
        let body = world.insert_body(body);
        world.insert_collider(collider, Some(body));
        if let Some(b) = world.bodies.get_mut(body) {
            b.set_additional_mass(mass as f32, true);
        }
        for o in &scene.obstacles {
            let c = ColliderBuilder::ball(o.radius as f32)
                .translation(to_rapier(o.center))
                .friction(0.0)
                .restitution(0.0)
                .build();
            world.insert_collider(c, None);
        }
        Device {
            world,
            body,
            obstacles: scene
                .obstacles
                .iter()
                .map(|o| (o.center, o.radius))
                .collect(),
            touching: vec![false; scene.obstacles.len()],
            ee_radius: scene.end_effector_radius,
            mass,
            contact_starts: 0,
            steps_in_contact: 0,
            dt: params.dt,
        }
    }

    /// Applies `force` (N) for one servo period and advances the world.
    pub fn step(&mut self, force: Vec2) -> StepContacts {
        let f = if force.is_finite() { force } else { Vec2::ZERO };
        if let Some(b) = self.world.bodies.get_mut(self.body) {
            b.reset_forces(false);
            b.add_force(to_rapier(f), true);
        }
        self.world.step();
        let p = self.position();
        let mut out = StepContacts::default();
        for (touch, &(c, r)) in self.touching.iter_mut().zip(&self.obstacles) {
            let now = (p - c).norm() <= r + self.ee_radius + CONTACT_TOLERANCE;
            if now && !*touch {
                out.started += 1;
            }
            out.in_contact |= now;
            *touch = now;
        }
        self.contact_starts += out.started;
        if out.in_contact {
            self.steps_in_contact += 1;
        }
        out
    }

    /// End-effector centre, m.
    pub fn position(&self) -> Vec2 {
        self.world
            .bodies
            .get(self.body)
            .map_or(Vec2::ZERO, |b| from_rapier(b.translation()))
    }

    /// End-effector velocity, m/s.
    pub fn velocity(&self) -> Vec2 {
        self.world
            .bodies
            .get(self.body)
            .map_or(Vec2::ZERO, |b| from_rapier(b.linvel()))
    }

    /// Total moving mass (device + coupled hand), kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Servo period, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Contact starts counted so far.
    pub fn contact_starts(&self) -> usize {
        self.contact_starts
    }

    /// Steps spent touching an obstacle so far.
    pub fn steps_in_contact(&self) -> usize {
        self.steps_in_contact
    }
}
