//! CrowdNav's `crowd_sim` environment: humans driven by ORCA, one robot, and the step rules
//! (collision on the relative-motion segment, goal, outcome priority, time accumulation).
//!
//! One [`Env::step`] follows CrowdNav's order exactly:
//! 1. every human's new velocity is computed by ORCA from the pre-step state;
//! 2. for each human, the robot-human clearance is the distance from the origin to the segment
//!    `[p, p + w dt]` (`p` the pre-step relative position, `w` the human's current velocity minus
//!    the robot's step velocity) minus both radii; below zero is a collision;
//! 3. the goal is reached when the end-of-step robot position is within the robot radius;
//! 4. outcome: timeout if `global_time >= time_limit - 1` (pre-step time), else collision,
//!    else goal, else danger when the smallest clearance is below the discomfort distance;
//! 5. every agent moves and `global_time += dt` (repeated `f64` addition).

use crate::geometry::{norm, point_to_segment_dist};
use crate::orca::{self, vec2::V2};
use crate::robot::RobotBody;
use crate::scenario::{Phase, PlacementError, Scenario, ScenarioConfig};
use problems::controller::{Action, Human as HumanObs, Observation};

/// Environment settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvConfig {
    /// Scenario geometry and attributes.
    pub scenario: ScenarioConfig,
    /// Simulation and control time step (s).
    pub time_step: f64,
    /// Time limit (s); the episode times out once `global_time >= time_limit - 1`.
    pub time_limit: f64,
    /// Whether humans see (and avoid) the robot.
    pub robot_visible: bool,
    /// Clearance below which a step counts as dangerous (m).
    pub discomfort_dist: f64,
    /// Extra radius humans add in their ORCA queries (CrowdNav: 0).
    pub human_safety_space: f64,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            scenario: ScenarioConfig::default(),
            time_step: 0.25,
            time_limit: 25.0,
            robot_visible: false,
            discomfort_dist: 0.2,
            human_safety_space: 0.0,
        }
    }
}

/// Errors building an environment.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The time step must be positive and finite.
    #[error("time step must be positive and finite, got {0}")]
    BadTimeStep(f64),
    /// The case index has no seed in its phase.
    #[error("case {case} is out of range for the {phase:?} phase{}", .size.map(|s| format!(" (0..{s})")).unwrap_or_default())]
    CaseOutOfRange {
        /// The requested case.
        case: u32,
        /// Its phase.
        phase: Phase,
        /// The phase's size, when bounded.
        size: Option<u32>,
    },
    /// The humans do not fit in the scenario.
    #[error("{0}")]
    Placement(#[from] PlacementError),
}

/// A human's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanState {
    /// Position (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Goal (m).
    pub goal: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Preferred speed (m/s).
    pub v_pref: f64,
}

/// What a step ended in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// The episode goes on.
    Nothing,
    /// The episode goes on but the robot came closer than the discomfort distance.
    Danger,
    /// Time limit reached.
    Timeout,
    /// The robot hit a human.
    Collision,
    /// The robot reached its goal.
    ReachGoal,
}

impl Outcome {
    /// Whether the episode ends.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            Outcome::Timeout | Outcome::Collision | Outcome::ReachGoal
        )
    }
}

/// The result of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// Outcome of the step.
    pub outcome: Outcome,
    /// Smallest robot-human clearance over the step (m, negative on collision).
    pub min_clearance: f64,
}

/// The environment.
#[derive(Clone, Debug)]
pub struct Env {
    config: EnvConfig,
    goal: [f64; 2],
    /// The robot.
    pub robot: RobotBody,
    /// The humans, in placement order.
    pub humans: Vec<HumanState>,
    /// Elapsed simulated time (s).
    pub global_time: f64,
    /// Steps taken.
    pub steps: usize,
    orca: orca::Params,
}

impl Env {
    /// The environment of case `case` of `phase`.
    pub fn new(config: EnvConfig, phase: Phase, case: u32) -> Result<Env, EnvError> {
        if !(config.time_step.is_finite() && config.time_step > 0.0) {
            return Err(EnvError::BadTimeStep(config.time_step));
        }
        let size = phase.size();
        let out_of_range = EnvError::CaseOutOfRange { case, phase, size };
        if size.is_some_and(|s| case >= s) {
            return Err(out_of_range);
        }
        let seed = phase.seed(case).ok_or(out_of_range)?;
        let scenario = Scenario::generate(&config.scenario, seed)?;
        Ok(Env::from_scenario(config, &scenario))
    }

    /// The environment for an already generated scenario (the time step must be positive).
    pub fn from_scenario(config: EnvConfig, scenario: &Scenario) -> Env {
        let r = scenario.robot;
        Env {
            config,
            goal: r.goal,
            robot: RobotBody::at_rest(r.start, std::f64::consts::FRAC_PI_2, r.radius, r.v_pref),
            humans: scenario
                .humans
                .iter()
                .map(|h| HumanState {
                    position: h.start,
                    velocity: [0.0, 0.0],
                    goal: h.goal,
                    radius: h.radius,
                    v_pref: h.v_pref,
                })
                .collect(),
            global_time: 0.0,
            steps: 0,
            orca: orca::Params::crowdnav(config.time_step),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The robot's goal.
    pub fn goal(&self) -> [f64; 2] {
        self.goal
    }

    /// The humans as the robot observes them.
    pub fn human_observations(&self) -> Vec<HumanObs> {
        self.humans
            .iter()
            .map(|h| HumanObs {
                position: h.position,
                velocity: h.velocity,
                radius: h.radius,
            })
            .collect()
    }

    /// The observation for the robot's controller; `humans` must come from
    /// [`Env::human_observations`].
    pub fn observation<'a>(&self, humans: &'a [HumanObs]) -> Observation<'a> {
        Observation {
            robot: self.robot.state(),
            goal: self.goal,
            humans,
            time_step: self.config.time_step,
        }
    }

    /// The ORCA velocity of human `i` from the current state.
    fn human_velocity(&self, i: usize) -> [f64; 2] {
        let h = &self.humans[i];
        let pad = 0.01 + self.config.human_safety_space;
        let agent =
            orca::Agent::towards_goal(h.position, h.velocity, h.radius, pad, h.v_pref, h.goal);
        let mut others: Vec<orca::Neighbor> = self
            .humans
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, o)| orca::Neighbor {
                position: V2::from_f64(o.position),
                velocity: V2::from_f64(o.velocity),
                radius: (o.radius + pad) as f32,
            })
            .collect();
        if self.config.robot_visible {
            others.push(orca::Neighbor {
                position: V2::from_f64(self.robot.state.position),
                velocity: V2::from_f64(self.robot.state.velocity),
                radius: (self.robot.state.radius + pad) as f32,
            });
        }
        orca::new_velocity(&agent, &others, &self.orca).to_f64()
    }

    /// Advances the world by one step with the robot's `action`.
    pub fn step(&mut self, action: &Action) -> StepInfo {
        let dt = self.config.time_step;
        let human_actions: Vec<[f64; 2]> = (0..self.humans.len())
            .map(|i| self.human_velocity(i))
            .collect();

        let rv = self.robot.step_velocity(action, dt);
        let rp = self.robot.state.position;
        let mut collision = false;
        let mut dmin = f64::INFINITY;
        for h in &self.humans {
            let px = h.position[0] - rp[0];
            let py = h.position[1] - rp[1];
            let vx = h.velocity[0] - rv[0];
            let vy = h.velocity[1] - rv[1];
            let ex = px + vx * dt;
            let ey = py + vy * dt;
            let clearance = point_to_segment_dist(px, py, ex, ey, 0.0, 0.0)
                - h.radius
                - self.robot.state.radius;
            if clearance < 0.0 {
                collision = true;
            }
            dmin = dmin.min(clearance);
        }

        let end = self.robot.next_position(action, dt);
        let reaching_goal =
            norm(end[0] - self.goal[0], end[1] - self.goal[1]) < self.robot.state.radius;

        let outcome = if self.global_time >= self.config.time_limit - 1.0 {
            Outcome::Timeout
        } else if collision {
            Outcome::Collision
        } else if reaching_goal {
            Outcome::ReachGoal
        } else if dmin < self.config.discomfort_dist {
            Outcome::Danger
        } else {
            Outcome::Nothing
        };

        self.robot.apply(action, dt);
        for (h, v) in self.humans.iter_mut().zip(human_actions) {
            h.position = [h.position[0] + v[0] * dt, h.position[1] + v[1] * dt];
            h.velocity = v;
        }
        self.global_time += dt;
        self.steps += 1;
        StepInfo {
            outcome,
            min_clearance: dmin,
        }
    }
}
