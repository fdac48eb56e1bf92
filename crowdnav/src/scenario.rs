//! Test-case generation as CrowdNav's `crowd_sim` does it: the robot crosses a circle from
//! `(0, -R)` to `(0, R)` while humans start on the circle (circle crossing) or on the sides of a
//! square (square crossing), all placed by numpy's legacy generator seeded per case.

use crate::rng::Mt19937;

/// Which seed block a case comes from (CrowdNav's `counter_offset`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Training cases: seed `2000 + k`.
    Train,
    /// Validation cases: seed `k`.
    Val,
    /// Test cases: seed `1000 + k`, `k < 500` in CrowdNav's test set.
    Test,
}

impl Phase {
    /// The numpy seed of case `k` in this phase, `None` past the 32-bit seed range.
    pub fn seed(self, k: u32) -> Option<u32> {
        let offset = match self {
            Phase::Val => 0u32,
            Phase::Test => 1000,
            Phase::Train => 2000,
        };
        offset.checked_add(k)
    }

    /// Number of cases the phase holds in CrowdNav's default configuration, when bounded.
    pub fn size(self) -> Option<u32> {
        match self {
            Phase::Test => Some(500),
            Phase::Val => Some(100),
            Phase::Train => None,
        }
    }
}

/// How humans are placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Crossing {
    /// Start on a circle (with noise), goal diametrically opposite.
    Circle,
    /// Start on one side of the y axis in a square, goal on the other side.
    Square,
}

/// Geometry and agent attributes of the scenario (CrowdNav's `env.config` defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioConfig {
    /// How humans are placed.
    pub crossing: Crossing,
    /// Number of humans.
    pub human_num: usize,
    /// Circle radius (m); also fixes the robot's start and goal.
    pub circle_radius: f64,
    /// Square width (m) for square crossing.
    pub square_width: f64,
    /// Extra spacing between placed agents (m).
    pub discomfort_dist: f64,
    /// Human radius when attributes are not randomised (m).
    pub human_radius: f64,
    /// Human preferred speed when attributes are not randomised (m/s).
    pub human_v_pref: f64,
    /// Robot radius (m).
    pub robot_radius: f64,
    /// Robot preferred speed (m/s).
    pub robot_v_pref: f64,
    /// Draw each human's `v_pref ~ U(0.5, 1.5)` and `radius ~ U(0.3, 0.5)`.
    pub randomize_attributes: bool,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            crossing: Crossing::Circle,
            human_num: 5,
            circle_radius: 4.0,
            square_width: 10.0,
            discomfort_dist: 0.2,
            human_radius: 0.3,
            human_v_pref: 1.0,
            robot_radius: 0.3,
            robot_v_pref: 1.0,
            randomize_attributes: false,
        }
    }
}

/// A placed agent: start, goal and attributes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentSpec {
    /// Start position.
    pub start: [f64; 2],
    /// Goal position.
    pub goal: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// Preferred (and maximum) speed.
    pub v_pref: f64,
}

/// One generated case: the robot and the humans in placement order.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The robot.
    pub robot: AgentSpec,
    /// The humans.
    pub humans: Vec<AgentSpec>,
}

fn norm(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// Placement attempts allowed per position before giving up (CrowdNav retries forever; a
/// feasible crowd needs only a handful).
pub const MAX_ATTEMPTS: usize = 100_000;

/// A crowd that does not fit: human `index` found no free position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot place human {index} of {count}: the scenario is too crowded")]
pub struct PlacementError {
    /// The human that found no place.
    pub index: usize,
    /// Humans requested.
    pub count: usize,
}

impl Scenario {
    /// Generates the case whose numpy seed is `seed`.
    pub fn generate(config: &ScenarioConfig, seed: u32) -> Result<Scenario, PlacementError> {
        let mut rng = Mt19937::new(seed);
        let r = config.circle_radius;
        let robot = AgentSpec {
            start: [0.0, -r],
            goal: [0.0, r],
            radius: config.robot_radius,
            v_pref: config.robot_v_pref,
        };
        let mut humans: Vec<AgentSpec> = Vec::with_capacity(config.human_num);
        for _ in 0..config.human_num {
            let (radius, v_pref) = if config.randomize_attributes {
                let v_pref = rng.uniform(0.5, 1.5);
                let radius = rng.uniform(0.3, 0.5);
                (radius, v_pref)
            } else {
                (config.human_radius, config.human_v_pref)
            };
            let human = match config.crossing {
                Crossing::Circle => circle_human(config, &mut rng, &robot, &humans, radius, v_pref),
                Crossing::Square => square_human(config, &mut rng, &robot, &humans, radius, v_pref),
            };
            humans.push(human.ok_or(PlacementError {
                index: humans.len(),
                count: config.human_num,
            })?);
        }
        Ok(Scenario { robot, humans })
    }
}

fn circle_human(
    config: &ScenarioConfig,
    rng: &mut Mt19937,
    robot: &AgentSpec,
    placed: &[AgentSpec],
    radius: f64,
    v_pref: f64,
) -> Option<AgentSpec> {
    for _ in 0..MAX_ATTEMPTS {
        let angle = rng.random() * std::f64::consts::PI * 2.0;
        let px_noise = (rng.random() - 0.5) * v_pref;
        let py_noise = (rng.random() - 0.5) * v_pref;
        let px = config.circle_radius * angle.cos() + px_noise;
        let py = config.circle_radius * angle.sin() + py_noise;
        let collide = std::iter::once(robot).chain(placed).any(|a| {
            let min_dist = radius + a.radius + config.discomfort_dist;
            norm(px - a.start[0], py - a.start[1]) < min_dist
                || norm(px - a.goal[0], py - a.goal[1]) < min_dist
        });
        if !collide {
            return Some(AgentSpec {
                start: [px, py],
                goal: [-px, -py],
                radius,
                v_pref,
            });
        }
    }
    None
}

fn square_human(
    config: &ScenarioConfig,
    rng: &mut Mt19937,
    robot: &AgentSpec,
    placed: &[AgentSpec],
    radius: f64,
    v_pref: f64,
) -> Option<AgentSpec> {
    let sign = if rng.random() > 0.5 { -1.0 } else { 1.0 };
    let w = config.square_width;
    let spaced = |x: f64, y: f64, pick: fn(&AgentSpec) -> [f64; 2]| {
        !std::iter::once(robot).chain(placed).any(|a| {
            let p = pick(a);
            norm(x - p[0], y - p[1]) < radius + a.radius + config.discomfort_dist
        })
    };
    let start = (0..MAX_ATTEMPTS).find_map(|_| {
        let px = rng.random() * w * 0.5 * sign;
        let py = (rng.random() - 0.5) * w;
        spaced(px, py, |a| a.start).then_some([px, py])
    })?;
    let goal = (0..MAX_ATTEMPTS).find_map(|_| {
        let gx = rng.random() * w * 0.5 * -sign;
        let gy = (rng.random() - 0.5) * w;
        spaced(gx, gy, |a| a.goal).then_some([gx, gy])
    })?;
    Some(AgentSpec {
        start,
        goal,
        radius,
        v_pref,
    })
}
