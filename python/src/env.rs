//! CrowdNav's environment of the `crowdnav` crate, one step at a time.

use crate::controller::robot_name;
use crate::obs::{self, action};
use crate::options::{parse, EnvOptions};
use crate::{invalid, py_error, RunFailure};
use crowdnav::cli::EnvArgs;
use crowdnav::env::{Env, Outcome};
use crowdnav::episode::Snapshot;
use crowdnav::runs::{run_config, run_error};
use crowdnav::table::{RunConfig, RunError};
use pyo3::prelude::*;
use std::sync::{Mutex, MutexGuard};

/// One episode in progress.
struct Episode {
    env: Env,
    case: u32,
    /// Whether a step ended it.
    ended: bool,
    /// The states from the start, one per step plus the initial one.
    trajectory: Vec<Snapshot>,
}

/// The observation: the robot's full state and the humans' observable states.
type ObservationTuple = (Vec<f64>, Vec<Vec<f64>>);

/// What a step returns: its outcome (`nothing`, `danger`, `timeout`, `collision`,
/// `reach_goal`), the smallest clearance over the step (m), the time after it (s) and the
/// steps taken.
type StepTuple = (&'static str, f64, f64, usize);

/// The environment of `crowdnav`'s options, reset to one case at a time.
#[pyclass(module = "crowdnav_mpc._native", name = "NativeEnv")]
pub struct NativeEnv {
    args: EnvArgs,
    config: RunConfig,
    episode: Mutex<Option<Episode>>,
}

impl NativeEnv {
    fn lock(&self) -> PyResult<MutexGuard<'_, Option<Episode>>> {
        self.episode
            .lock()
            .map_err(|_| RunFailure::new_err("the environment failed in an earlier call"))
    }

    /// Runs `f` on the episode in progress.
    fn with_episode<T>(&self, f: impl FnOnce(&mut Episode) -> PyResult<T>) -> PyResult<T> {
        let mut guard = self.lock()?;
        match guard.as_mut() {
            Some(e) => f(e),
            None => Err(invalid("the environment has no episode: call reset first")),
        }
    }
}

/// The outcome's name.
fn outcome_name(outcome: Outcome) -> &'static str {
    match outcome {
        Outcome::Nothing => "nothing",
        Outcome::Danger => "danger",
        Outcome::Timeout => "timeout",
        Outcome::Collision => "collision",
        Outcome::ReachGoal => "reach_goal",
    }
}

#[pymethods]
impl NativeEnv {
    /// The environment of the options `args` that every `crowdnav` subcommand shares
    /// (`--robot`, `--time-step`, `--visible`, `--phase`, `--crossing`, `--humans`,
    /// `--randomize-attributes`), checked as the command line checks them.
    #[new]
    fn new(args: Vec<String>) -> PyResult<Self> {
        let o: EnvOptions = parse(&args).map_err(py_error)?;
        let config = run_config(&o.env).map_err(py_error)?;
        Ok(NativeEnv {
            args: o.env,
            config,
            episode: Mutex::new(None),
        })
    }

    /// Starts case `case` of the phase (checked as `crowdnav run --case` is) and returns its
    /// first observation.
    fn reset(&self, case: i64) -> PyResult<ObservationTuple> {
        let case = self.args.case(case).map_err(py_error)?;
        let env = Env::new(self.config.env, self.config.phase, case)
            .map_err(|e| py_error(run_error(RunError::Env(e))))?;
        let trajectory = vec![Snapshot::of(&env)];
        *self.lock()? = Some(Episode {
            env,
            case,
            ended: false,
            trajectory,
        });
        self.observation()
    }

    /// The current observation.
    fn observation(&self) -> PyResult<ObservationTuple> {
        self.with_episode(|e| {
            let robot = obs::full_state(&e.env.robot.state, e.env.goal());
            Ok((robot, obs::human_rows(&e.env.human_observations())))
        })
    }

    /// Advances one step with the action of kind `kind` (`velocity`, `acceleration`,
    /// `unicycle`, `brake`) and numbers `a`, `b`.
    fn step(&self, kind: &str, a: f64, b: f64) -> PyResult<StepTuple> {
        let action = action(kind, a, b)?;
        self.with_episode(|e| {
            if e.ended {
                return Err(invalid(
                    "the episode has ended: call reset to start another",
                ));
            }
            let info = e.env.step(&action);
            e.ended = info.outcome.is_terminal();
            e.trajectory.push(Snapshot::of(&e.env));
            Ok((
                outcome_name(info.outcome),
                info.min_clearance,
                e.env.global_time,
                e.env.steps,
            ))
        })
    }

    /// The states of the episode so far, one row per step plus the initial one: `time`, the
    /// robot's `px, py, vx, vy, heading`, then `px, py, vx, vy` of each human (the columns of
    /// `crowdnav run --trajectory` but its last, `solver_failed`).
    fn trajectory(&self) -> PyResult<Vec<Vec<f64>>> {
        self.with_episode(|e| {
            Ok(e.trajectory
                .iter()
                .map(|s| {
                    std::iter::once(s.time)
                        .chain(s.robot)
                        .chain(s.humans.iter().flatten().copied())
                        .collect()
                })
                .collect())
        })
    }

    /// The case of the episode.
    #[getter]
    fn case(&self) -> PyResult<u32> {
        self.with_episode(|e| Ok(e.case))
    }

    /// The robot model of the MPC controllers (`double-integrator` or `unicycle`).
    #[getter]
    fn robot(&self) -> &'static str {
        robot_name(self.args.robot)
    }

    /// The time step (s).
    #[getter]
    fn time_step(&self) -> f64 {
        self.config.env.time_step
    }

    /// The time limit (s): an episode times out once its time reaches it less one second.
    #[getter]
    fn time_limit(&self) -> f64 {
        self.config.env.time_limit
    }

    /// The clearance below which a step is dangerous (m).
    #[getter]
    fn discomfort_dist(&self) -> f64 {
        self.config.env.discomfort_dist
    }

    /// The number of cases of the phase, `None` for the unbounded training phase.
    #[getter]
    fn cases(&self) -> Option<u32> {
        self.config.phase.size()
    }
}
