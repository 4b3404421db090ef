//! The simulated world: rapier2d holds the robot (a dynamic body) and every part (static,
//! kinematic for walkers, inserted when they appear); the sensors look at the same parts
//! through their analytic footprints ([`Geom`]).
//!
//! Height bands decide collisions: a part collides with the robot iff its band overlaps
//! [0, robot height] (collision groups). Each collider's `user_data` carries the part index
//! and its band (`[index:32 | z_min:f32 | z_max:f32]`).

use crate::camera::{Camera, CameraReading};
use crate::footprint::{Geom, Shape};
use crate::lidar::{Lidar, LidarReading};
use crate::odometry::{Odometry, OdometryConfig};
use crate::robot::{DriveState, RobotConfig};
use crate::scenario::{PathMotion, Scenario};
use crate::setups::SensorSetup;
use egm_core::geometry::normalize_angle;
use egm_core::{EgmError, Pose2, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier2d::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;
use std::sync::Mutex;

/// Everything about the world that is not in the scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WorldConfig {
    pub robot: RobotConfig,
    pub odometry: OdometryConfig,
    /// Largest physics step (s); `step(dt)` is split into equal substeps no longer than this.
    pub physics_dt: f64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            robot: RobotConfig::default(),
            odometry: OdometryConfig::default(),
            physics_dt: 0.01,
        }
    }
}

/// A sensor output, stamped.
#[derive(Debug, Clone, PartialEq)]
pub enum Reading {
    Lidar(LidarReading),
    Camera(CameraReading),
}

impl Reading {
    pub fn stamp(&self) -> f64 {
        match self {
            Reading::Lidar(r) => r.scan.stamp,
            Reading::Camera(r) => r.stamp,
        }
    }
    pub fn sensor(&self) -> &str {
        match self {
            Reading::Lidar(r) => &r.sensor,
            Reading::Camera(r) => &r.sensor,
        }
    }
}

/// The robot started touching something.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Simulated time (s).
    pub time: f64,
    pub object: String,
    /// The object's type (`desk`, `wall`, …).
    pub kind: String,
    pub part: String,
    /// The robot's speed toward the part when the contact started (m/s): its forward
    /// velocity along the direction to the part's nearest point; 0 or less when the robot
    /// stood or moved away, and a walker closed the gap.
    pub approach: f64,
}

struct PartRef {
    object: usize,
    name: String,
    shape: Shape,
    offset: Pose2,
    z_min: f64,
    z_max: f64,
}

struct ObjState {
    name: String,
    kind: String,
    pose: Pose2,
    motion: Option<PathMotion>,
    appear_at: Option<f64>,
    /// How long (s) a walker has walked along its path (backwards counts negative): its
    /// clock stops while it waits for the robot.
    walked: f64,
    /// +1 along the path, -1 after turning back.
    heading: f64,
    /// How long (s) the walker has been waiting for the robot.
    waited: f64,
    parts: std::ops::Range<usize>,
    body: Option<RigidBodyHandle>,
    active: bool,
}

/// An object due to appear (`appear_at`) waits while it would land this near (m) the
/// robot's base: a suitcase put down 2 cm from the robot would count as the robot's
/// collision.
const APPEAR_CLEARANCE: f64 = 0.3;
/// A yielding walker does not step towards the robot's centre when nearer than the robot's
/// radius plus this (m): the person's half-width (0.23 m) and a step of margin.
const WALKER_REACH: f64 = 0.45;
/// A yielding walker blocked this long (s) by the robot turns back, as people do.
const WALKER_PATIENCE: f64 = 4.0;

/// Collects collision events during a physics step.
#[derive(Default)]
struct Collector {
    events: Mutex<Vec<CollisionEvent>>,
}

impl EventHandler for Collector {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if let Ok(mut v) = self.events.lock() {
            v.push(event);
        }
    }
    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }
}

const ROBOT_GROUP: Group = Group::GROUP_1;
const SOLID_GROUP: Group = Group::GROUP_2;
const PASSIVE_GROUP: Group = Group::GROUP_3;

fn pack_user_data(idx: usize, z_min: f64, z_max: f64) -> u128 {
    (idx as u32 as u128)
        | ((z_min as f32).to_bits() as u128) << 32
        | ((z_max as f32).to_bits() as u128) << 64
}

/// Part index and height band stored in a collider's `user_data`.
pub fn unpack_user_data(u: u128) -> (usize, f32, f32) {
    (
        (u & 0xffff_ffff) as usize,
        f32::from_bits((u >> 32) as u32),
        f32::from_bits((u >> 64) as u32),
    )
}

fn to_pose(p: &Pose2) -> Pose {
    Pose::new(Vector::new(p.x as Real, p.y as Real), p.theta as Real)
}

fn from_pose(p: &Pose) -> Pose2 {
    Pose2::new(
        p.translation.x as f64,
        p.translation.y as f64,
        p.rotation.angle() as f64,
    )
}

/// The simulated world.
pub struct World {
    scenario: Scenario,
    cfg: WorldConfig,
    setup: SensorSetup,
    phys: PhysicsWorld,
    collector: Collector,
    ground: RigidBodyHandle,
    robot_body: RigidBodyHandle,
    robot_collider: ColliderHandle,
    objects: Vec<ObjState>,
    parts: Vec<PartRef>,
    geoms: Vec<Geom>,
    geoms_dirty: bool,
    lidars: Vec<Lidar>,
    cameras: Vec<Camera>,
    pending: Vec<Reading>,
    drive: DriveState,
    odom: Odometry,
    true_pose: Pose2,
    time: f64,
    contacts: Vec<Contact>,
}

impl World {
    /// Loads a scenario file and equips the robot with a named setup (see [`crate::setups`]).
    pub fn from_file(path: impl AsRef<Path>, setup: &str, seed: u64) -> Result<World> {
        let sc = Scenario::from_file(path)?;
        World::new(
            sc,
            SensorSetup::by_name(setup)?,
            WorldConfig::default(),
            seed,
        )
    }

    pub fn new(
        scenario: Scenario,
        setup: SensorSetup,
        cfg: WorldConfig,
        seed: u64,
    ) -> Result<World> {
        if !(cfg.physics_dt.is_finite() && cfg.physics_dt > 0.0 && cfg.physics_dt <= 0.1) {
            return Err(EgmError::invalid(
                "physics_dt",
                cfg.physics_dt,
                "must be in (0, 0.1] s",
            ));
        }
        let o = &cfg.odometry;
        for (n, v) in [
            ("odometry.alpha1", o.alpha1),
            ("odometry.alpha2", o.alpha2),
            ("odometry.alpha3", o.alpha3),
            ("odometry.alpha4", o.alpha4),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EgmError::invalid(n, v, "must be finite and >= 0"));
            }
        }
        for (n, v) in [
            ("odometry.scale_trans", o.scale_trans),
            ("odometry.scale_rot", o.scale_rot),
        ] {
            if !(v.is_finite() && v.abs() < 0.5) {
                return Err(EgmError::invalid(n, v, "must be finite, in (-0.5, 0.5)"));
            }
        }
        let r = &cfg.robot;
        for (n, v) in [
            ("robot.radius", r.radius),
            ("robot.height", r.height),
            ("robot.mass", r.mass),
            ("robot.max_v", r.max_v),
            ("robot.max_w", r.max_w),
            ("robot.max_acc_v", r.max_acc_v),
            ("robot.max_acc_w", r.max_acc_w),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EgmError::invalid(n, v, "must be finite and > 0"));
            }
        }
        scenario.validate(Path::new(&scenario.name), r.radius)?;
        // Every sensor and the odometry get their own stream, so adding a sensor does not
        // change the others' noise.
        let stream = |k: u64| {
            let mut g = ChaCha8Rng::seed_from_u64(seed);
            g.set_stream(k);
            g
        };
        let lidars = setup
            .lidars
            .iter()
            .enumerate()
            .map(|(i, c)| Lidar::new(c.clone(), stream(10 + i as u64)))
            .collect::<Result<Vec<_>>>()?;
        let cameras = setup
            .cameras
            .iter()
            .enumerate()
            .map(|(i, c)| Camera::new(c.clone(), stream(100 + i as u64)))
            .collect::<Result<Vec<_>>>()?;

        let mut phys = PhysicsWorld::new();
        phys.gravity = Vector::ZERO;
        phys.integration_parameters.dt = cfg.physics_dt as Real;
        let ground = phys.insert_body(RigidBodyBuilder::fixed());

        let mut objects = Vec::new();
        let mut parts = Vec::new();
        let mut geoms = Vec::new();
        for o in &scenario.objects {
            let first = parts.len();
            for p in &o.parts {
                let g = Geom::new(&p.shape, &o.pose.compose(&p.offset), p.z_min, p.z_max);
                geoms.push(Geom {
                    active: o.appear_at.is_none_or(|t| t <= 0.0),
                    ..g
                });
                parts.push(PartRef {
                    object: objects.len(),
                    name: p.name.clone(),
                    shape: p.shape.clone(),
                    offset: p.offset,
                    z_min: p.z_min,
                    z_max: p.z_max,
                });
            }
            objects.push(ObjState {
                name: o.name.clone(),
                kind: o.kind.clone(),
                pose: o.pose,
                motion: o.motion.clone(),
                appear_at: o.appear_at,
                walked: 0.0,
                heading: 1.0,
                waited: 0.0,
                parts: first..parts.len(),
                body: None,
                active: false,
            });
        }

        let home = scenario.home;
        let robot_body = phys.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(to_pose(&home))
                .ccd_enabled(true)
                .linear_damping(0.0),
        );
        let area = std::f64::consts::PI * r.radius * r.radius;
        let robot_collider = phys.insert_collider(
            ColliderBuilder::ball(r.radius as Real)
                .density((r.mass / area) as Real)
                .friction(0.2)
                .restitution(0.0)
                .active_events(ActiveEvents::COLLISION_EVENTS)
                .collision_groups(InteractionGroups::new(
                    ROBOT_GROUP,
                    SOLID_GROUP,
                    InteractionTestMode::And,
                )),
            Some(robot_body),
        );
        let odom = Odometry::new(cfg.odometry.clone(), home, stream(1));
        let mut w = World {
            scenario,
            cfg,
            setup,
            phys,
            collector: Collector::default(),
            ground,
            robot_body,
            robot_collider,
            objects,
            parts,
            geoms,
            geoms_dirty: false,
            lidars,
            cameras,
            pending: Vec::new(),
            drive: DriveState::default(),
            odom,
            true_pose: home,
            time: 0.0,
            contacts: Vec::new(),
        };
        for i in 0..w.objects.len() {
            if w.objects[i].appear_at.is_none_or(|t| t <= 0.0) {
                w.activate(i);
            }
        }
        // Fill the broad phase once so that the first queries and contacts see the statics.
        w.phys.integration_parameters.dt = 1e-6;
        w.phys.step_with_events(&(), &w.collector);
        if let Ok(mut v) = w.collector.events.lock() {
            v.clear();
        }
        Ok(w)
    }

    /// Puts an object's parts into the physics (fixed, or kinematic if it walks).
    fn activate(&mut self, i: usize) {
        let robot_h = self.cfg.robot.height;
        let o = &self.objects[i];
        let body = if let Some(m) = &o.motion {
            let start = o.appear_at.unwrap_or(0.0);
            let pose = m.pose_at((self.time - start).max(0.0));
            Some(
                self.phys
                    .insert_body(RigidBodyBuilder::kinematic_position_based().pose(to_pose(&pose))),
            )
        } else {
            None
        };
        let parent = body.unwrap_or(self.ground);
        let obj_pose = o.pose;
        for pi in o.parts.clone() {
            let p = &self.parts[pi];
            // Static parts hang off the ground body at their world pose; walkers' parts at
            // their offset in the walker's body.
            let rel = if body.is_some() {
                p.offset
            } else {
                obj_pose.compose(&p.offset)
            };
            let builder = match &p.shape {
                Shape::Circle { radius } => Some(ColliderBuilder::ball(*radius as Real)),
                Shape::Box { half_x, half_y } => {
                    Some(ColliderBuilder::cuboid(*half_x as Real, *half_y as Real))
                }
                Shape::Polygon { points } => {
                    let pts: Vec<Vector> = points
                        .iter()
                        .map(|q| Vector::new(q[0] as Real, q[1] as Real))
                        .collect();
                    ColliderBuilder::convex_hull(&pts)
                }
            };
            let Some(builder) = builder else { continue };
            let solid = p.z_min <= robot_h && p.z_max >= 0.0;
            let groups = if solid {
                InteractionGroups::new(SOLID_GROUP, ROBOT_GROUP, InteractionTestMode::And)
            } else {
                InteractionGroups::new(PASSIVE_GROUP, Group::NONE, InteractionTestMode::And)
            };
            self.phys.insert_collider(
                builder
                    .position(to_pose(&rel))
                    .friction(0.5)
                    .collision_groups(groups)
                    .user_data(pack_user_data(pi, p.z_min, p.z_max)),
                Some(parent),
            );
        }
        let time = self.time;
        let o = &mut self.objects[i];
        o.body = body;
        o.active = true;
        o.walked = (time - o.appear_at.unwrap_or(0.0)).max(0.0);
        for pi in o.parts.clone() {
            self.geoms[pi].active = true;
        }
        self.geoms_dirty = true;
    }

    /// Advances the world by `dt` seconds while commanding (v, ω); sensors fire on schedule
    /// inside, their readings queue up for [`World::read_sensors`].
    pub fn step(&mut self, v: f64, w: f64, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(EgmError::invalid("dt", dt, "must be finite and > 0"));
        }
        if !v.is_finite() {
            return Err(EgmError::invalid("v", v, "must be finite"));
        }
        if !w.is_finite() {
            return Err(EgmError::invalid("w", w, "must be finite"));
        }
        let n = (dt / self.cfg.physics_dt - 1e-9).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            self.substep(v, w, h);
        }
        Ok(())
    }

    fn substep(&mut self, v: f64, w: f64, dt: f64) {
        self.drive.advance(&self.cfg.robot, v, w, dt);
        let prev = self.true_pose;
        if let Some(b) = self.phys.bodies.get_mut(self.robot_body) {
            let th = b.rotation().angle();
            let (s, c) = th.sin_cos();
            let dv = self.drive.v as Real;
            b.set_linvel(Vector::new(dv * c, dv * s), true);
            b.set_angvel(self.drive.w as Real, true);
        }
        let t_next = self.time + dt;
        let reach = self.cfg.robot.radius + WALKER_REACH;
        for o in &mut self.objects {
            if let (true, Some(m), Some(bh)) = (o.active, &o.motion, o.body) {
                let step = |walked: f64, heading: f64| {
                    let mut p = m.pose_at(walked);
                    if heading < 0.0 {
                        p.theta = normalize_angle(p.theta + PI);
                    }
                    p
                };
                let d = |p: &Pose2| (p.x - prev.x).hypot(p.y - prev.y);
                let mut pose = step(o.walked + o.heading * dt, o.heading);
                if m.yields && d(&pose) < reach && d(&pose) < d(&o.pose) {
                    o.waited += dt;
                    if o.waited < WALKER_PATIENCE {
                        continue; // waits for the robot to move out of the way
                    }
                    o.heading = -o.heading;
                    pose = step(o.walked + o.heading * dt, o.heading);
                }
                o.waited = 0.0;
                o.walked += o.heading * dt;
                o.pose = pose;
                if let Some(b) = self.phys.bodies.get_mut(bh) {
                    b.set_next_kinematic_position(to_pose(&pose));
                }
                self.geoms_dirty = true;
            }
        }
        self.phys.integration_parameters.dt = dt as Real;
        self.phys.step_with_events(&(), &self.collector);
        self.time = t_next;
        self.record_contacts();
        if let Some(b) = self.phys.bodies.get(self.robot_body) {
            self.true_pose = from_pose(b.position());
        }
        self.odom.update(&prev, &self.true_pose);
        for i in 0..self.objects.len() {
            let o = &self.objects[i];
            if !o.active && o.appear_at.is_some_and(|t| t <= self.time) && self.room_to_appear(i) {
                self.activate(i);
            }
        }
        self.fire_sensors();
    }

    /// Nobody puts a thing down on the robot: an object due to appear waits until every
    /// part of it lies more than [`APPEAR_CLEARANCE`] from the robot's base.
    fn room_to_appear(&self, i: usize) -> bool {
        let reach = self.cfg.robot.radius + APPEAR_CLEARANCE;
        let (x, y) = (self.true_pose.x, self.true_pose.y);
        self.objects[i]
            .parts
            .clone()
            .all(|pi| self.geoms[pi].distance(x, y) > reach)
    }

    fn record_contacts(&mut self) {
        let events: Vec<CollisionEvent> = match self.collector.events.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(_) => return,
        };
        if !events.is_empty() {
            self.refresh_geoms();
        }
        for e in events {
            let CollisionEvent::Started(a, b, _) = e else {
                continue;
            };
            let other = if a == self.robot_collider {
                b
            } else if b == self.robot_collider {
                a
            } else {
                continue;
            };
            let Some(co) = self.phys.colliders.get(other) else {
                continue;
            };
            let (pi, _, _) = unpack_user_data(co.user_data);
            if let Some(p) = self.parts.get(pi) {
                let o = &self.objects[p.object];
                let approach = self.approach_speed(&self.geoms[pi]);
                self.contacts.push(Contact {
                    time: self.time,
                    object: o.name.clone(),
                    kind: o.kind.clone(),
                    part: p.name.clone(),
                    approach,
                });
            }
        }
    }

    /// The robot's forward velocity along the direction from its centre to the nearest
    /// point of `g` (the distance's gradient, by central differences).
    fn approach_speed(&self, g: &Geom) -> f64 {
        let (x, y, th) = (self.true_pose.x, self.true_pose.y, self.true_pose.theta);
        let h = 1e-4;
        let gx = g.distance(x + h, y) - g.distance(x - h, y);
        let gy = g.distance(x, y + h) - g.distance(x, y - h);
        let n = gx.hypot(gy);
        if n < 1e-12 {
            return self.drive.v.abs(); // centre inside the part: no direction to tell
        }
        -self.drive.v * (th.cos() * gx + th.sin() * gy) / n
    }

    fn refresh_geoms(&mut self) {
        if !self.geoms_dirty {
            return;
        }
        for o in &self.objects {
            if o.motion.is_none() {
                continue;
            }
            for pi in o.parts.clone() {
                let p = &self.parts[pi];
                let g = Geom::new(&p.shape, &o.pose.compose(&p.offset), p.z_min, p.z_max);
                self.geoms[pi] = Geom {
                    active: o.active,
                    ..g
                };
            }
        }
        self.geoms_dirty = false;
    }

    fn fire_sensors(&mut self) {
        let t = self.time;
        let due = self.lidars.iter().any(|l| t + 1e-9 >= l.next_due)
            || self.cameras.iter().any(|c| t + 1e-9 >= c.next_due);
        if !due {
            return;
        }
        self.refresh_geoms();
        let pose = self.true_pose;
        let odom = self.odom.pose();
        for l in &mut self.lidars {
            if t + 1e-9 < l.next_due {
                continue;
            }
            let scan = l.capture(&self.geoms, &pose, t);
            l.next_due = next_due(l.next_due, 1.0 / l.cfg.rate, t);
            self.pending.push(Reading::Lidar(LidarReading {
                sensor: l.cfg.name.clone(),
                mount: l.cfg.mount,
                scan,
                true_pose: pose,
                odom_pose: odom,
            }));
        }
        // Cameras are the hot path: render the due ones in parallel (each has its own noise
        // stream, so the result does not depend on the thread schedule).
        let geoms = &self.geoms;
        let frames: Vec<(usize, Vec<f32>)> = self
            .cameras
            .par_iter_mut()
            .enumerate()
            .filter(|(_, c)| t + 1e-9 >= c.next_due)
            .map(|(i, c)| (i, c.capture(geoms, &pose)))
            .collect();
        for (i, points) in frames {
            let c = &mut self.cameras[i];
            c.next_due = next_due(c.next_due, 1.0 / c.cfg.rate, t);
            self.pending.push(Reading::Camera(CameraReading {
                sensor: c.cfg.name.clone(),
                mount: c.cfg.mount,
                stamp: t,
                points,
                width: c.cfg.width,
                height: c.cfg.height,
                organized: c.cfg.organized,
                true_pose: pose,
                odom_pose: odom,
            }));
        }
    }

    /// The readings produced since the last call, in time order.
    pub fn read_sensors(&mut self) -> Vec<Reading> {
        std::mem::take(&mut self.pending)
    }

    /// Moves the robot (ground truth and odometry) to `pose`, at rest; for tests and resets.
    pub fn teleport(&mut self, pose: Pose2) -> Result<()> {
        if !pose.is_finite() {
            return Err(EgmError::invalid(
                "pose",
                format!("{pose:?}"),
                "must be finite",
            ));
        }
        if let Some(b) = self.phys.bodies.get_mut(self.robot_body) {
            b.set_position(to_pose(&pose), true);
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(0.0, true);
        }
        self.drive = DriveState::default();
        self.true_pose = pose;
        self.odom.reset(pose);
        Ok(())
    }

    pub fn true_pose(&self) -> Pose2 {
        self.true_pose
    }
    pub fn odom_pose(&self) -> Pose2 {
        self.odom.pose()
    }
    /// True distance driven (m) so far.
    pub fn distance_driven(&self) -> f64 {
        self.odom.distance
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    /// The driven (v, ω) after limits, as the motors run it.
    pub fn drive_velocity(&self) -> (f64, f64) {
        (self.drive.v, self.drive.w)
    }
    /// Every contact the robot started, in time order.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }
    pub fn setup(&self) -> &SensorSetup {
        &self.setup
    }
    /// Current world-frame footprints (same order as [`World::part_names`]).
    pub fn geoms(&mut self) -> &[Geom] {
        self.refresh_geoms();
        &self.geoms
    }
    /// (object name, object type, part name) for each footprint.
    pub fn part_names(&self) -> Vec<(String, String, String)> {
        self.parts
            .iter()
            .map(|p| {
                let o = &self.objects[p.object];
                (o.name.clone(), o.kind.clone(), p.name.clone())
            })
            .collect()
    }
    /// Whether each part's object walks / appears later.
    pub(crate) fn part_flags(&self) -> Vec<(bool, Option<f64>)> {
        self.parts
            .iter()
            .map(|p| {
                let o = &self.objects[p.object];
                (o.motion.is_some(), o.appear_at)
            })
            .collect()
    }
    /// First hit of a horizontal ray at height `z` from (x, y) along `angle`, through rapier's
    /// own query pipeline (the physics' view of the world), with the hit's object and part.
    /// The sensors use the analytic footprints instead; this cross-checks that both agree.
    pub fn physics_ray_cast(
        &self,
        x: f64,
        y: f64,
        angle: f64,
        z: f64,
        max_range: f64,
    ) -> Option<(f64, String, String)> {
        let in_band = |_h: ColliderHandle, c: &Collider| {
            let (_, lo, hi) = unpack_user_data(c.user_data);
            (lo as f64) <= z && z <= (hi as f64)
        };
        let filter = QueryFilter::default()
            .exclude_collider(self.robot_collider)
            .predicate(&in_band);
        let ray = Ray::new(
            Vector::new(x as Real, y as Real),
            Vector::new(angle.cos() as Real, angle.sin() as Real),
        );
        let (h, toi) = self.phys.cast_ray(&ray, max_range as Real, true, filter)?;
        let (pi, _, _) = unpack_user_data(self.phys.colliders.get(h)?.user_data);
        let p = self.parts.get(pi)?;
        Some((
            toi as f64,
            self.objects[p.object].name.clone(),
            p.name.clone(),
        ))
    }

    /// Number of colliders rapier holds (parts + robot).
    pub fn collider_count(&self) -> usize {
        self.phys.colliders.len()
    }
}

fn next_due(prev_due: f64, period: f64, now: f64) -> f64 {
    let n = prev_due + period;
    if n <= now {
        now + period
    } else {
        n
    }
}
