//! The generated observations of the fuzz campaign, one generator per [`Scene`].

use super::Rng;
use crate::controller::{Action, BrakeReason, Human, Observation, RobotState};
use crate::registry::{Robot, ROBOT_RADIUS, SPEED_LIMIT};
use std::f64::consts::PI;

/// The kinds of scene the campaign generates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scene {
    /// A CrowdNav-like scene: robot, goal and up to 8 walking humans in a 10 m square.
    Normal,
    /// Humans inside the robot's disc (some exactly at its centre) or on top of each other.
    Overlapping,
    /// One field of one human NaN or infinite, with few or more humans than obstacle slots.
    NonFiniteHuman,
    /// One field of the robot's state, of the goal or the time step NaN or infinite.
    NonFiniteRobot,
    /// Coordinates or speeds of order 1e6: the whole scene moved there, the goal or one human
    /// that far away, a human or the robot that fast.
    Huge,
    /// 20 to 200 humans around the robot.
    Crowd,
    /// Zero, negative, tiny and huge human radii; zero and negative robot radii.
    Radii,
    /// Time steps from 1e-9 s to 100 s, and zero or negative ones (refused).
    TimeStep,
    /// One controller on a drifting scene (warm starts), then one spoiled observation, then
    /// the drifting scene again.
    Sequence,
}

impl Scene {
    /// Every scene kind, in the order of the campaign's table.
    pub const ALL: [Scene; 9] = [
        Scene::Normal,
        Scene::Overlapping,
        Scene::NonFiniteHuman,
        Scene::NonFiniteRobot,
        Scene::Huge,
        Scene::Crowd,
        Scene::Radii,
        Scene::TimeStep,
        Scene::Sequence,
    ];

    /// Name as printed in the table.
    pub fn name(self) -> &'static str {
        match self {
            Scene::Normal => "normal",
            Scene::Overlapping => "overlapping",
            Scene::NonFiniteHuman => "non-finite human",
            Scene::NonFiniteRobot => "non-finite robot",
            Scene::Huge => "huge values",
            Scene::Crowd => "crowd",
            Scene::Radii => "odd radii",
            Scene::TimeStep => "odd time step",
            Scene::Sequence => "sequence",
        }
    }
}

/// One generated observation, owned, with the answer a correct controller gives.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The robot's state.
    pub robot: RobotState,
    /// The goal.
    pub goal: [f64; 2],
    /// The humans.
    pub humans: Vec<Human>,
    /// The time step.
    pub time_step: f64,
    /// For a spoiled observation, the brake reason it must be answered with; `None` for an
    /// observation with only finite values.
    pub expect: Option<BrakeReason>,
}

impl Scenario {
    /// The observation the controller reads.
    pub fn observation(&self) -> Observation<'_> {
        Observation {
            robot: self.robot,
            goal: self.goal,
            humans: &self.humans,
            time_step: self.time_step,
        }
    }

    /// Moves the scene on by one time step: the humans at their velocities, the robot by
    /// `action` through its own model (a brake stops it where it is).
    pub fn drift(&mut self, action: Action) {
        let dt = self.time_step;
        for h in &mut self.humans {
            h.position[0] += dt * h.velocity[0];
            h.position[1] += dt * h.velocity[1];
        }
        let r = &mut self.robot;
        match action {
            Action::Acceleration(a) => {
                for i in 0..2 {
                    r.position[i] += dt * r.velocity[i] + 0.5 * dt * dt * a[i];
                    r.velocity[i] += dt * a[i];
                }
                r.speed = r.velocity[0].hypot(r.velocity[1]);
                if r.speed > 0.0 {
                    r.heading = r.velocity[1].atan2(r.velocity[0]);
                }
            }
            Action::Unicycle { v, omega } => {
                r.position[0] += dt * v * r.heading.cos();
                r.position[1] += dt * v * r.heading.sin();
                r.heading += dt * omega;
                r.speed = v;
                r.velocity = [v * r.heading.cos(), v * r.heading.sin()];
            }
            Action::Velocity(v) => {
                r.position[0] += dt * v[0];
                r.position[1] += dt * v[1];
                r.velocity = v;
                r.speed = v[0].hypot(v[1]);
            }
            Action::Brake => {
                r.velocity = [0.0, 0.0];
                r.speed = 0.0;
            }
        }
    }
}

/// A scenario of kind `scene` for a controller of `robot` (a [`Scene::Sequence`] starts from
/// a normal scene, which [`normal`] gives).
pub fn generate(scene: Scene, rng: &mut Rng, robot: Robot) -> Scenario {
    match scene {
        Scene::Normal | Scene::Sequence => normal(rng, robot),
        Scene::Overlapping => overlapping(rng, robot),
        Scene::NonFiniteHuman => non_finite_human(rng, robot),
        Scene::NonFiniteRobot => {
            let mut s = normal(rng, robot);
            spoil_robot(rng, &mut s);
            s
        }
        Scene::Huge => huge(rng, robot),
        Scene::Crowd => crowd(rng, robot),
        Scene::Radii => radii(rng, robot),
        Scene::TimeStep => time_step(rng, robot),
    }
}

/// A point in the square `[-half, half]^2` around `centre`.
fn point(rng: &mut Rng, centre: [f64; 2], half: f64) -> [f64; 2] {
    [
        centre[0] + rng.uniform(-half, half),
        centre[1] + rng.uniform(-half, half),
    ]
}

/// A velocity of speed up to `max` in any direction.
fn velocity(rng: &mut Rng, max: f64) -> [f64; 2] {
    let (speed, a) = (rng.uniform(0.0, max), rng.uniform(-PI, PI));
    [speed * a.cos(), speed * a.sin()]
}

/// The robot at `position`, moving at up to its speed limit. The unicycle's velocity is along
/// its heading, the double integrator's heading along its velocity.
fn robot_state(rng: &mut Rng, robot: Robot, position: [f64; 2]) -> RobotState {
    let heading = rng.uniform(-PI, PI);
    let speed = rng.uniform(0.0, SPEED_LIMIT);
    let velocity = [speed * heading.cos(), speed * heading.sin()];
    let heading = match robot {
        // A double integrator's heading is not part of its state: any value will do.
        Robot::DoubleIntegrator if rng.chance(0.5) => rng.uniform(-PI, PI),
        _ => heading,
    };
    RobotState {
        position,
        velocity,
        heading,
        speed,
        radius: ROBOT_RADIUS,
        v_pref: 1.0,
    }
}

/// A human somewhere in the square of half-width `half` around `centre`, walking at up to
/// 1 m/s, of radius 0.2-0.5 m.
fn walker(rng: &mut Rng, centre: [f64; 2], half: f64) -> Human {
    Human {
        position: point(rng, centre, half),
        velocity: velocity(rng, 1.0),
        radius: rng.uniform(0.2, 0.5),
    }
}

/// A normal scene with `n` humans.
fn normal_with(rng: &mut Rng, robot: Robot, n: usize) -> Scenario {
    let position = point(rng, [0.0, 0.0], 4.0);
    Scenario {
        robot: robot_state(rng, robot, position),
        goal: point(rng, [0.0, 0.0], 4.0),
        humans: (0..n).map(|_| walker(rng, [0.0, 0.0], 5.0)).collect(),
        time_step: if rng.chance(0.5) { 0.2 } else { 0.25 },
        expect: None,
    }
}

/// A normal scene with up to 8 humans.
pub fn normal(rng: &mut Rng, robot: Robot) -> Scenario {
    let n = rng.below(9);
    normal_with(rng, robot, n)
}

/// Humans inside the robot's disc, some at its very centre, and humans on top of each other.
fn overlapping(rng: &mut Rng, robot: Robot) -> Scenario {
    let mut s = normal(rng, robot);
    let p = s.robot.position;
    for _ in 0..1 + rng.below(3) {
        let mut h = walker(rng, p, 0.0);
        if !rng.chance(0.2) {
            // Anywhere inside the two discs' contact distance.
            let (d, a) = (
                rng.uniform(0.0, ROBOT_RADIUS + h.radius),
                rng.uniform(-PI, PI),
            );
            h.position = [p[0] + d * a.cos(), p[1] + d * a.sin()];
        }
        if rng.chance(0.3) {
            h.velocity = [0.0, 0.0];
        }
        s.humans.push(h);
    }
    if rng.chance(0.5) {
        let twin = s.humans[rng.below(s.humans.len())];
        for _ in 0..1 + rng.below(4) {
            let mut h = twin;
            if rng.chance(0.5) {
                h.position = point(rng, twin.position, 0.1);
            }
            s.humans.push(h);
        }
    }
    s
}

/// A non-finite value: NaN, +inf or -inf.
fn non_finite(rng: &mut Rng) -> f64 {
    rng.pick(&[f64::NAN, f64::INFINITY, f64::NEG_INFINITY])
}

/// Sets one field of human `i` (position, velocity or radius) to a non-finite value.
fn spoil_human(rng: &mut Rng, s: &mut Scenario, i: usize) {
    let v = non_finite(rng);
    let h = &mut s.humans[i];
    match rng.below(5) {
        0 => h.position[0] = v,
        1 => h.position[1] = v,
        2 => h.velocity[0] = v,
        3 => h.velocity[1] = v,
        _ => h.radius = v,
    }
    s.expect = Some(BrakeReason::NonFiniteHuman(i));
}

/// The scalar fields of an observation other than its humans: the robot's position (0, 1),
/// velocity (2, 3), heading (4), speed (5), radius (6) and preferred speed (7), the goal
/// (8, 9) and the time step (10).
pub const OBSERVATION_FIELDS: usize = 11;

/// Sets field `field` (see [`OBSERVATION_FIELDS`]; past the last, the time step) of an
/// observation's robot state, goal and time step to `value`.
pub fn set_observation_field(
    robot: &mut RobotState,
    goal: &mut [f64; 2],
    time_step: &mut f64,
    field: usize,
    value: f64,
) {
    let r = robot;
    match field {
        0 => r.position[0] = value,
        1 => r.position[1] = value,
        2 => r.velocity[0] = value,
        3 => r.velocity[1] = value,
        4 => r.heading = value,
        5 => r.speed = value,
        6 => r.radius = value,
        7 => r.v_pref = value,
        8 => goal[0] = value,
        9 => goal[1] = value,
        _ => *time_step = value,
    }
}

/// Sets one field of the robot's state, of the goal or the time step to a non-finite value.
fn spoil_robot(rng: &mut Rng, s: &mut Scenario) {
    let v = non_finite(rng);
    let field = rng.below(OBSERVATION_FIELDS);
    set_observation_field(&mut s.robot, &mut s.goal, &mut s.time_step, field, v);
    s.expect = Some(BrakeReason::InvalidObservation);
}

/// Spoils one human (when there is one, in half the cases) or the robot's side of `s`.
pub fn spoil(rng: &mut Rng, s: &mut Scenario) {
    if !s.humans.is_empty() && rng.chance(0.5) {
        let i = rng.below(s.humans.len());
        spoil_human(rng, s, i);
    } else {
        spoil_robot(rng, s);
    }
}

/// One non-finite human among 1 to 8, or among 6 to 12 (more than the obstacle slots).
fn non_finite_human(rng: &mut Rng, robot: Robot) -> Scenario {
    let n = if rng.chance(0.5) {
        1 + rng.below(8)
    } else {
        6 + rng.below(7)
    };
    let mut s = normal_with(rng, robot, n);
    let i = rng.below(n);
    spoil_human(rng, &mut s, i);
    s
}

/// Values of order 1e6 (module docs of [`Scene::Huge`]).
fn huge(rng: &mut Rng, robot: Robot) -> Scenario {
    let mut s = normal(rng, robot);
    let far = |rng: &mut Rng| rng.pick(&[1.0, -1.0]) * rng.uniform(1e5, 1e6);
    match rng.below(5) {
        0 => {
            let offset = [far(rng), far(rng)];
            for p in std::iter::once(&mut s.robot.position)
                .chain(std::iter::once(&mut s.goal))
                .chain(s.humans.iter_mut().map(|h| &mut h.position))
            {
                p[0] += offset[0];
                p[1] += offset[1];
            }
        }
        1 => s.goal = [far(rng), far(rng)],
        2 => s.humans.push(Human {
            position: [far(rng), far(rng)],
            velocity: velocity(rng, 1.0),
            radius: 0.3,
        }),
        3 => {
            let p = point(rng, s.robot.position, 3.0);
            s.humans.push(Human {
                position: p,
                velocity: [far(rng), far(rng)],
                radius: 0.3,
            });
        }
        _ => {
            let v = [far(rng), far(rng)];
            s.robot.velocity = v;
            s.robot.speed = v[0].hypot(v[1]);
        }
    }
    s
}

/// 20 to 200 humans in a square around the robot that grows with their number.
fn crowd(rng: &mut Rng, robot: Robot) -> Scenario {
    let n = 20 + rng.below(181);
    let mut s = normal_with(rng, robot, 0);
    let (p, half) = (s.robot.position, 2.0 + n as f64 / 10.0);
    s.humans = (0..n).map(|_| walker(rng, p, half)).collect();
    s
}

/// Zero, negative, tiny and huge human radii; now and then a robot of radius zero or below.
fn radii(rng: &mut Rng, robot: Robot) -> Scenario {
    let n = 1 + rng.below(8);
    let mut s = normal_with(rng, robot, n);
    for h in &mut s.humans {
        h.radius = match rng.below(6) {
            0 => 0.0,
            1 => -0.3,
            2 => -rng.uniform(0.0, 5.0),
            3 => rng.pick(&[1e-300, -1e-300, f64::MIN_POSITIVE]),
            4 => rng.uniform(5.0, 100.0),
            _ => h.radius,
        };
    }
    if rng.chance(0.3) {
        s.robot.radius = rng.pick(&[0.0, -0.3, -5.0]);
    }
    s
}

/// A tiny (1e-9 to 1e-2 s) or large (1 to 100 s) time step, which the controllers accept, or
/// a zero or negative one, which they refuse ([`crate::mpc::describes_a_step`]).
fn time_step(rng: &mut Rng, robot: Robot) -> Scenario {
    let mut s = normal(rng, robot);
    s.time_step = match rng.below(4) {
        0 => rng.log_uniform(1e-9, 1e-2),
        1 => rng.log_uniform(1.0, 100.0),
        2 => rng.pick(&[0.0, -0.0]),
        _ => -rng.log_uniform(1e-6, 1.0),
    };
    if s.time_step <= 0.0 {
        s.expect = Some(BrakeReason::InvalidObservation);
    }
    s
}
