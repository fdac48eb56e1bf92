//! A registry controller (or ORCA) built from `crowdnav run`'s options, called on
//! observations.

use crate::obs::{self, ActionTuple};
use crate::options::{parse, ControllerOptions};
use crate::{py_error, RunFailure};
use crowdnav::cli::{CliError, RobotArg};
use crowdnav::commands::effective_gamma;
use crowdnav::controllers::ControllerKind;
use crowdnav::runs::{run_config, run_error};
use crowdnav::table::RunError;
use problems::controller::{Controller, Observation};
use pyo3::prelude::*;
use std::sync::{Mutex, MutexGuard};

/// What one call of `act` returns: the action, whether the solver failed (the robot brakes),
/// the brake's reason, the solve's wall time (s), the worst-violated constraint after a failed
/// solve, and whether the exact penalty of an applied plan was exact.
type DecisionTuple = (
    ActionTuple,
    bool,
    Option<String>,
    Option<f64>,
    Option<String>,
    Option<bool>,
);

/// One controller: its name, robot and gamma as `crowdnav run` resolves them.
#[pyclass(module = "crowdnav_mpc._native", name = "NativeController")]
pub struct NativeController {
    inner: Mutex<Box<dyn Controller>>,
    kind: ControllerKind,
    robot: &'static str,
    gamma: Option<f64>,
}

impl NativeController {
    fn lock(&self) -> PyResult<MutexGuard<'_, Box<dyn Controller>>> {
        self.inner
            .lock()
            .map_err(|_| RunFailure::new_err("the controller failed in an earlier call"))
    }
}

/// The command line's name of a robot.
pub fn robot_name(robot: RobotArg) -> &'static str {
    match robot {
        RobotArg::DoubleIntegrator => "double-integrator",
        RobotArg::Unicycle => "unicycle",
    }
}

#[pymethods]
impl NativeController {
    /// Builds the controller of `crowdnav run`'s options `args` (`--controller NAME`,
    /// `--gamma G`, `--robot`, `--set NAME=VALUE`, `--solver`, `--multistart`, `--budget-ms`),
    /// checked as `run` checks them.
    #[new]
    fn new(args: Vec<String>) -> PyResult<Self> {
        let o: ControllerOptions = parse(&args).map_err(py_error)?;
        let config = run_config(&o.env).map_err(py_error)?;
        let kind = ControllerKind::parse(&o.controller)
            .map_err(|e| py_error(CliError::input(e.to_string())))?;
        let gamma = o
            .env
            .chosen_gamma("--gamma", o.gamma)
            .and_then(|g| effective_gamma(kind, g))
            .map_err(py_error)?;
        let controller = kind
            .build(config.robot, gamma, &config.overrides, config.settings)
            .map_err(|e| py_error(run_error(RunError::Controller(e))))?;
        Ok(NativeController {
            inner: Mutex::new(controller),
            kind,
            robot: robot_name(o.env.robot),
            gamma,
        })
    }

    /// The controller's name as the tables print it (`Ours`, `MPC-D-CBF`, `ORCA`).
    #[getter]
    fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// The robot model of the MPC controllers (`double-integrator` or `unicycle`).
    #[getter]
    fn robot(&self) -> &'static str {
        self.robot
    }

    /// The CBF decay rate, `None` for the controllers without one.
    #[getter]
    fn gamma(&self) -> Option<f64> {
        self.gamma
    }

    /// Forgets everything from an earlier episode (warm starts included).
    fn reset(&self) -> PyResult<()> {
        self.lock()?.reset();
        Ok(())
    }

    /// Decides one step from the robot's full state `robot` (9 numbers), the humans'
    /// observable states `humans` (5 numbers each) and the time step (s).
    fn act(
        &self,
        py: Python<'_>,
        robot: Vec<f64>,
        humans: Vec<Vec<f64>>,
        time_step: f64,
    ) -> PyResult<DecisionTuple> {
        let (state, goal) = obs::robot_state(&robot)?;
        let humans = obs::humans(&humans)?;
        py.detach(|| {
            let mut controller = self.lock()?;
            let observation = Observation {
                robot: state,
                goal,
                humans: &humans,
                time_step,
            };
            let d = controller.act(&observation);
            // Asked as an episode asks them: the constraint after a failed solve, the
            // penalty's exactness after an applied plan.
            let (failure, penalty_exact) = if d.solver_failed {
                (controller.failure(), None)
            } else {
                (None, controller.penalty_exact())
            };
            Ok((
                obs::action_tuple(d.action),
                d.solver_failed,
                d.brake_reason.map(|r| r.to_string()),
                d.solve_time.map(|t| t.as_secs_f64()),
                failure,
                penalty_exact,
            ))
        })
    }
}
