//! What the commands that run episodes share: the run configuration of the environment
//! options, the mapping of run errors to user errors, and the plan and runs of every listed
//! controller on one case (`plot`, `animate`).

use crate::cli::{self, CliError, EnvArgs};
use crate::controllers::ControllerError;
use crate::episode::EpisodeResult;
use crate::table::{self, RunConfig, RunError};
use problems::registry::RegistryError;

/// Maps a run error to a user error: bad names, gammas, cases or time steps are bad input
/// (exit code 2); a controller that cannot be built, or anything else, is a failure (1).
pub fn run_error(e: RunError) -> CliError {
    match &e {
        RunError::Controller(ControllerError::Unknown(_))
        | RunError::Controller(ControllerError::BadGamma(_))
        | RunError::Controller(ControllerError::Registry(RegistryError::BadGamma(_)))
        | RunError::Controller(ControllerError::Registry(RegistryError::GammaNotUsed(_)))
        | RunError::Controller(ControllerError::Registry(RegistryError::BadOverride(..)))
        | RunError::Controller(ControllerError::Registry(RegistryError::BadSpread(_)))
        | RunError::Controller(ControllerError::Registry(RegistryError::BadSlots(_)))
        | RunError::Controller(ControllerError::Registry(RegistryError::OutOfRange { .. }))
        | RunError::Controller(ControllerError::Registry(RegistryError::FromObservation(_)))
        | RunError::Env(_) => CliError::input(e.to_string()),
        _ => CliError::failure(e.to_string()),
    }
}

/// The shared run configuration of `env`.
pub fn run_config(env: &EnvArgs) -> Result<RunConfig, CliError> {
    Ok(RunConfig {
        robot: env.robot.robot(),
        env: env.config()?,
        phase: env.phase(),
        overrides: env.tuning_overrides()?,
        settings: env.settings(),
    })
}

/// The gamma of `plot` and `animate` when neither `--gamma` nor `--set gamma` gives one.
pub const FIGURE_GAMMA: f64 = 0.08;

/// What `plot` and `animate` run: every listed controller on one case.
#[derive(Clone, Debug)]
pub struct CasePlan {
    /// The shared configuration.
    pub config: RunConfig,
    /// One row per controller, at the figure's gamma.
    pub rows: Vec<table::Row>,
    /// The case.
    pub case: u32,
}

/// Validates the arguments common to `plot` and `animate`, every controller built once, before
/// anything runs or is written.
pub fn plan_case_all(
    env: &EnvArgs,
    controllers: Option<&str>,
    gamma: Option<f64>,
    case: i64,
) -> Result<CasePlan, CliError> {
    let config = run_config(env)?;
    let kinds = cli::controllers(controllers, config.robot)?;
    let gamma = env.chosen_gamma("--gamma", gamma)?.unwrap_or(FIGURE_GAMMA);
    let case = env.case(case)?;
    let rows = table::rows(&kinds, &[gamma]);
    table::check_run(&config, &rows, case + 1).map_err(run_error)?;
    Ok(CasePlan { config, rows, case })
}

/// Runs every row of `plan`, recording the trajectories.
pub fn run_case_all(plan: &CasePlan) -> Result<Vec<(table::Row, EpisodeResult)>, CliError> {
    let mut out = Vec::new();
    for row in &plan.rows {
        let e = table::run_case(&plan.config, row, plan.case, true).map_err(run_error)?;
        out.push((*row, e));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use problems::registry::{Kind, Robot};

    #[test]
    fn unavailable_controller_is_a_failure_not_bad_input() {
        let e = RunError::Controller(ControllerError::Registry(RegistryError::Unavailable(
            Robot::Unicycle,
            Kind::Ours,
        )));
        let c = run_error(e);
        assert_eq!(c.code, 1);
        assert!(c.message.contains("not available"));
        let bad = run_error(RunError::Controller(ControllerError::BadGamma(2.0)));
        assert_eq!(bad.code, 2);
        let slots = RegistryError::BadSlots(7.0);
        let bad = run_error(RunError::Controller(ControllerError::Registry(slots)));
        assert_eq!(bad.code, 2);
    }
}
