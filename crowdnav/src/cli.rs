//! Command-line arguments of the `crowdnav` binary and their validation.

use crate::controllers::{check_gamma, ControllerKind};
use crate::env::EnvConfig;
use crate::scenario::{Crossing, Phase, ScenarioConfig};
use crate::shard::Shard;
use crate::table::DEFAULT_GAMMAS;
use clap::{Args, Parser, Subcommand, ValueEnum};
use ocp_runtime::{Multistart, SqpMode, SqpSettings};
use problems::registry::{self, Robot};
use std::path::PathBuf;
use std::time::Duration;

/// An error for the user: a message and the process exit code.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct CliError {
    /// Exit code: 2 for bad input, 1 for failures while running.
    pub code: i32,
    /// What went wrong.
    pub message: String,
}

impl CliError {
    /// Bad input (exit code 2).
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            code: 2,
            message: message.into(),
        }
    }

    /// A failure while running (exit code 1).
    pub fn failure(message: impl Into<String>) -> Self {
        CliError {
            code: 1,
            message: message.into(),
        }
    }
}

/// The CrowdNav benchmark: ORCA and the paper's MPC controllers in CrowdNav's circle crossing.
#[derive(Debug, Parser)]
#[command(name = "crowdnav", version)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the paper's table rows over the test cases; write cases.jsonl, summary.csv and
    /// settings.json (or, with --shard K/N, one share of the episodes for `merge`).
    Table(TableArgs),
    /// Merge the shards of a table (`table --shard K/N`, every K of 1..=N) into the table.
    Merge(MergeArgs),
    /// Run one episode and print its outcome.
    Run(RunArgs),
    /// Draw every controller's trajectory for one case (SVG and PNG).
    Plot(PlotArgs),
    /// Write a self-contained HTML animation of one case.
    Animate(AnimateArgs),
    /// Compare the rows of a table case for case along the paper's order of success.
    Compare(CompareArgs),
}

/// The robot model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RobotArg {
    /// Point mass with acceleration input.
    DoubleIntegrator,
    /// Unicycle with speed and turn-rate input.
    Unicycle,
}

impl RobotArg {
    /// The registry's robot.
    pub fn robot(self) -> Robot {
        match self {
            RobotArg::DoubleIntegrator => Robot::DoubleIntegrator,
            RobotArg::Unicycle => Robot::Unicycle,
        }
    }

    /// Short name for file names.
    pub fn slug(self) -> &'static str {
        match self {
            RobotArg::DoubleIntegrator => "di",
            RobotArg::Unicycle => "unicycle",
        }
    }
}

/// Case phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PhaseArg {
    /// Test cases (seed 1000 + k, k < 500).
    Test,
    /// Validation cases (seed k, k < 100).
    Val,
    /// Training cases (seed 2000 + k).
    Train,
}

/// Human placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CrossingArg {
    /// Circle crossing (the paper's scenario).
    Circle,
    /// Square crossing.
    Square,
}

/// Environment options shared by every subcommand.
#[derive(Debug, Clone, Args)]
pub struct EnvArgs {
    /// Robot model of the MPC controllers.
    #[arg(long, value_enum, default_value = "double-integrator")]
    pub robot: RobotArg,
    /// Simulation and control time step (s): at most the time limit, and long enough that an
    /// episode takes at most 10^6 steps (time limit / time step).
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true)]
    pub time_step: f64,
    /// Make the robot visible to the humans.
    #[arg(long)]
    pub visible: bool,
    /// Case phase.
    #[arg(long, value_enum, default_value = "test")]
    pub phase: PhaseArg,
    /// Human placement rule.
    #[arg(long, value_enum, default_value = "circle")]
    pub crossing: CrossingArg,
    /// Number of humans.
    #[arg(long, default_value_t = 5, allow_negative_numbers = true)]
    pub humans: i64,
    /// Radius of the crossing circle (m), which also places the robot's start `(0, -R)` and
    /// goal `(0, R)`: CrowdNav's 4 m by default; positive, at most 100. A larger circle makes
    /// room for more humans (CrowdNav++ runs 20 humans on one of 6 m).
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub circle_radius: Option<f64>,
    /// Randomise human radius and preferred speed.
    #[arg(long)]
    pub randomize_attributes: bool,
    /// Override one parameter of the MPC controllers' tuning, `NAME=VALUE` (repeatable),
    /// e.g. `--set a_max=2 --set alpha=1000`. Names and valid ranges are those of
    /// docs/controllers.md; `gamma` replaces `--gamma`/`--gammas`, `dt` is `--time-step`.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_override)]
    pub overrides: Vec<(String, f64)>,
    /// How the MPC controllers solve their problem at each control step.
    #[arg(long, value_enum, default_value = "sqp")]
    pub solver: SolverArg,
    /// When a failed MPC solve is repeated from other starting points before the robot
    /// brakes (`SqpSettings::multistart`; off in the paper's tables).
    #[arg(long, value_enum, default_value = "off")]
    pub multistart: MultistartArg,
    /// Wall-clock budget of one MPC control step in milliseconds (0 < MS <= 60000), as a
    /// robot runs (`registry::SOLVE_BUDGET` is 100): a step whose solve runs out brakes, a
    /// solver failure. Without it no step has a time limit, and an outcome is the same on
    /// every machine (the paper's tables).
    #[arg(long, value_name = "MS", value_parser = parse_budget)]
    pub budget_ms: Option<f64>,
}

/// `--multistart`: which solver failures are retried from other rollouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MultistartArg {
    /// Never: a failed solve brakes at once.
    Off,
    /// Before an infeasibility verdict.
    Infeasible,
    /// After every failure (infeasible, numerical error, iteration limit).
    Failure,
}

/// `--solver`: the iteration scheme of the MPC controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Full SQP, iterated to the KKT tolerances (the paper's tables).
    Sqp,
    /// One real-time iteration (a single QP and a full step) per control step.
    Rti,
}

impl EnvArgs {
    /// The MPC controllers' solver settings: `registry::settings_for(--solver)` with the
    /// `--multistart` choice.
    pub fn settings(&self) -> SqpSettings {
        let multistart = match self.multistart {
            MultistartArg::Off => Multistart::Off,
            MultistartArg::Infeasible => Multistart::Infeasible,
            MultistartArg::Failure => Multistart::Failure,
        };
        SqpSettings {
            multistart,
            max_time: self
                .budget_ms
                .map(|ms| Duration::from_secs_f64(ms / 1000.0)),
            ..registry::settings_for(self.solver.mode())
        }
    }
}

impl SolverArg {
    /// The runtime's iteration scheme.
    pub fn mode(self) -> SqpMode {
        match self {
            SolverArg::Sqp => SqpMode::Full,
            SolverArg::Rti => SqpMode::Rti,
        }
    }
}

fn parse_override(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("'{s}' is not NAME=VALUE"))?;
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("'{value}' is not a number"))?;
    if !value.is_finite() {
        return Err(format!("'{value}' is not finite"));
    }
    Ok((name.trim().to_string(), value))
}

/// `crowdnav table`.
#[derive(Debug, Clone, Args)]
pub struct TableArgs {
    /// Environment options.
    #[command(flatten)]
    pub env: EnvArgs,
    /// Comma-separated controllers (default: the paper's rows for the robot).
    #[arg(long)]
    pub controllers: Option<String>,
    /// Comma-separated gammas for the CBF controllers.
    #[arg(long, allow_negative_numbers = true)]
    pub gammas: Option<String>,
    /// Number of cases (0..N).
    #[arg(long, default_value_t = 500, allow_negative_numbers = true)]
    pub cases: i64,
    /// Worker threads, at most 1024 (default: all cores).
    #[arg(long, allow_negative_numbers = true)]
    pub jobs: Option<i64>,
    /// Output directory (default: `results/table-<robot>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Run only shard K of N (K in 1..=N): of the table's episodes, numbered row by row with
    /// cases ascending, every N-th from the K-th; write shard.json and episodes.jsonl for
    /// `crowdnav merge` (default directory: `results/table-<robot>-shard-K-of-N`).
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
}

/// `crowdnav merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// The directories of the shards (`table --shard K/N`), each K of 1..=N once.
    #[arg(required = true, value_name = "DIR")]
    pub shards: Vec<PathBuf>,
    /// Output directory of the merged table.
    #[arg(long)]
    pub out: PathBuf,
}

/// `crowdnav compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// A `cases.jsonl` written by `crowdnav table`, or the directory holding it.
    pub cases: PathBuf,
}

/// `crowdnav run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// Environment options.
    #[command(flatten)]
    pub env: EnvArgs,
    /// Controller name.
    #[arg(long)]
    pub controller: String,
    /// CBF decay rate (default 0.10 for the CBF controllers).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Case index.
    #[arg(long, allow_negative_numbers = true)]
    pub case: i64,
    /// Also write the per-step states to this CSV file: `time`, the robot's `px, py, vx, vy,
    /// heading`, `px, py, vx, vy` of each human, and `solver_failed` (1 where the robot braked
    /// after a failed solve).
    #[arg(long)]
    pub trajectory: Option<std::path::PathBuf>,
}

/// `crowdnav plot`.
#[derive(Debug, Clone, Args)]
pub struct PlotArgs {
    /// Environment options.
    #[command(flatten)]
    pub env: EnvArgs,
    /// Case index.
    #[arg(long, allow_negative_numbers = true)]
    pub case: i64,
    /// Comma-separated controllers (default: the paper's rows for the robot).
    #[arg(long)]
    pub controllers: Option<String>,
    /// Gamma of the CBF controllers (default 0.08).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Seconds between labelled positions.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub label_every: f64,
    /// Output directory.
    #[arg(long, default_value = "results/plots")]
    pub out: PathBuf,
}

/// `crowdnav animate`.
#[derive(Debug, Clone, Args)]
pub struct AnimateArgs {
    /// Environment options.
    #[command(flatten)]
    pub env: EnvArgs,
    /// Case index.
    #[arg(long, allow_negative_numbers = true)]
    pub case: i64,
    /// Comma-separated controllers (default: the paper's rows for the robot).
    #[arg(long)]
    pub controllers: Option<String>,
    /// Gamma of the CBF controllers (default 0.08).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Output file (default: `results/animations/case<K>-<robot>.html`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl EnvArgs {
    /// The phase.
    pub fn phase(&self) -> Phase {
        match self.phase {
            PhaseArg::Test => Phase::Test,
            PhaseArg::Val => Phase::Val,
            PhaseArg::Train => Phase::Train,
        }
    }

    /// The validated environment configuration.
    pub fn config(&self) -> Result<EnvConfig, CliError> {
        let time_limit = EnvConfig::default().time_limit;
        check_time_step(self.time_step, time_limit)?;
        let human_num = count("--humans", self.humans, 0)?;
        let default = ScenarioConfig::default();
        let circle_radius = match self.circle_radius {
            None => default.circle_radius,
            Some(r) if r.is_finite() && r > 0.0 && r <= MAX_CIRCLE_RADIUS => r,
            Some(r) => {
                return Err(CliError::input(format!(
                    "--circle-radius must be positive and at most {MAX_CIRCLE_RADIUS} m, got {r}"
                )))
            }
        };
        Ok(EnvConfig {
            scenario: ScenarioConfig {
                crossing: match self.crossing {
                    CrossingArg::Circle => Crossing::Circle,
                    CrossingArg::Square => Crossing::Square,
                },
                human_num: human_num as usize,
                randomize_attributes: self.randomize_attributes,
                circle_radius,
                ..default
            },
            time_step: self.time_step,
            robot_visible: self.visible,
            ..EnvConfig::default()
        })
    }

    /// The tuning overrides of `--set` but `gamma`, which sets the rows' gamma
    /// ([`EnvArgs::gamma_override`]). A name given twice, and `dt`, which is the simulation's
    /// time step (`--time-step`), are refused; the values are checked against their ranges when
    /// the controllers are built.
    pub fn tuning_overrides(&self) -> Result<Vec<(String, f64)>, CliError> {
        for (i, (name, _)) in self.overrides.iter().enumerate() {
            if self.overrides[..i].iter().any(|(n, _)| n == name) {
                return Err(CliError::input(format!("--set gives `{name}` twice")));
            }
            if name == "dt" {
                return Err(CliError::input(
                    "--set dt: the controllers run at the simulation's time step, which comes \
                     from --time-step",
                ));
            }
        }
        Ok(self
            .overrides
            .iter()
            .filter(|(n, _)| n != "gamma")
            .cloned()
            .collect())
    }

    /// The gamma of `--set gamma=G`, checked as `--gamma` is.
    pub fn gamma_override(&self) -> Result<Option<f64>, CliError> {
        self.overrides
            .iter()
            .find(|(n, _)| n == "gamma")
            .map(|&(_, g)| gamma(g))
            .transpose()
    }

    /// The gamma of a command with the gamma flag `flag` (`--gamma`), given as `value`: that
    /// or `--set gamma`, not both.
    pub fn chosen_gamma(&self, flag: &str, value: Option<f64>) -> Result<Option<f64>, CliError> {
        match (value, self.gamma_override()?) {
            (Some(_), Some(_)) => Err(CliError::input(format!(
                "give the gamma with {flag} or with --set gamma, not both"
            ))),
            (Some(g), None) => Ok(Some(gamma(g)?)),
            (None, g) => Ok(g),
        }
    }

    /// Validates a case index against the phase.
    pub fn case(&self, case: i64) -> Result<u32, CliError> {
        let phase = self.phase();
        let limit = phase
            .size()
            .map(i64::from)
            .unwrap_or(u32::MAX as i64 - 2000);
        if case < 0 || case >= limit {
            return Err(CliError::input(format!(
                "--case must be in 0..{limit} for the {:?} phase, got {case}",
                self.phase
            )));
        }
        Ok(case as u32)
    }
}

/// The most steps an episode may take: the time limit over the time step.
pub const MAX_EPISODE_STEPS: f64 = 1e6;

/// The most worker threads `--jobs` may ask for.
pub const MAX_JOBS: i64 = 1024;

/// The largest `--circle-radius` (m): beyond it an episode's time limit is far too short to
/// cross the circle.
pub const MAX_CIRCLE_RADIUS: f64 = 100.0;

/// Checks a time step: positive, at most the time limit, and long enough that an episode
/// takes at most [`MAX_EPISODE_STEPS`] steps.
pub fn check_time_step(time_step: f64, time_limit: f64) -> Result<(), CliError> {
    if !(time_step.is_finite() && time_step > 0.0) {
        return Err(CliError::input(format!(
            "--time-step must be positive, got {time_step}"
        )));
    }
    if time_step > time_limit {
        return Err(CliError::input(format!(
            "--time-step {time_step} is longer than the episode's time limit of {time_limit} s"
        )));
    }
    let steps = time_limit / time_step;
    if steps > MAX_EPISODE_STEPS {
        return Err(CliError::input(format!(
            "--time-step {time_step} would give episodes of up to {steps:.0} steps (time limit \
             {time_limit} s / time step); at most {MAX_EPISODE_STEPS:.0} are allowed, so the time \
             step must be at least {} s",
            time_limit / MAX_EPISODE_STEPS
        )));
    }
    Ok(())
}

/// The worker threads of `--jobs`: from 1 to [`MAX_JOBS`].
pub fn jobs(value: i64) -> Result<usize, CliError> {
    if !(1..=MAX_JOBS).contains(&value) {
        return Err(CliError::input(format!(
            "--jobs must be from 1 to {MAX_JOBS}, got {value}"
        )));
    }
    Ok(value as usize)
}

/// Validates a count that must be at least `min`.
pub fn count(flag: &str, value: i64, min: i64) -> Result<u32, CliError> {
    if value < min || value > u32::MAX as i64 {
        return Err(CliError::input(format!(
            "{flag} must be at least {min}, got {value}"
        )));
    }
    Ok(value as u32)
}

/// Parses a controller list, or the robot's defaults when absent.
pub fn controllers(list: Option<&str>, robot: Robot) -> Result<Vec<ControllerKind>, CliError> {
    let kinds = match list {
        Some(l) => ControllerKind::parse_list(l).map_err(|e| CliError::input(e.to_string()))?,
        None => ControllerKind::defaults(robot),
    };
    if kinds.is_empty() {
        return Err(CliError::input("--controllers lists no controller"));
    }
    for (i, k) in kinds.iter().enumerate() {
        if kinds[..i].contains(k) {
            return Err(CliError::input(format!(
                "--controllers lists {} twice",
                k.name()
            )));
        }
    }
    Ok(kinds)
}

/// Parses and checks a gamma list, or the paper's gammas when absent.
pub fn gammas(list: Option<&str>) -> Result<Vec<f64>, CliError> {
    let Some(list) = list else {
        return Ok(DEFAULT_GAMMAS.to_vec());
    };
    let mut out = Vec::new();
    for item in list.split(',').filter(|s| !s.trim().is_empty()) {
        let g: f64 = item
            .trim()
            .parse()
            .map_err(|_| CliError::input(format!("--gammas: '{item}' is not a number")))?;
        let g = gamma(g)?;
        if out.contains(&g) {
            return Err(CliError::input(format!("--gammas lists {g} twice")));
        }
        out.push(g);
    }
    if out.is_empty() {
        return Err(CliError::input("--gammas lists no value"));
    }
    Ok(out)
}

/// Checks one gamma.
pub fn gamma(g: f64) -> Result<f64, CliError> {
    check_gamma(g).map_err(|e| CliError::input(e.to_string()))
}

/// `--budget-ms`: a finite number of milliseconds in (0, 60000].
fn parse_budget(s: &str) -> Result<f64, String> {
    let ms: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of milliseconds"))?;
    if ms.is_finite() && ms > 0.0 && ms <= 60_000.0 {
        Ok(ms)
    } else {
        Err(format!("`{s}` is outside (0, 60000] milliseconds"))
    }
}
