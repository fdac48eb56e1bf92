//! Recording: closed-loop CrowdNav episodes of the registry's own controllers, with every
//! solve they make kept as an [`Instance`] through the controller's [`SolveHook`].

use crowdnav::env::{Env, EnvConfig};
use crowdnav::scenario::Phase;
use ocp_runtime::{Nlp, OcpModel, OcpNlp, OcpSolver, SolveResult, SolveStatus, SqpSettings};
use problems::controller::Controller;
use problems::mpc::SolveHook;
use problems::registry::{self, Kind, ModelOp, Robot, Setup};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

/// One solve met in closed loop, with the data and starting point it had.
pub struct Instance {
    pub spec: &'static str,
    pub robot: Robot,
    pub kind: Kind,
    pub case: u32,
    pub step: usize,
    pub x_init: Vec<f64>,
    pub p: Vec<f64>,
    pub param_names: &'static [&'static str],
    /// `(N+1) x M` obstacles, each in the order of the model's obstacle fields.
    pub obstacles: Vec<Vec<Vec<f64>>>,
    /// True when the solver started cold (first step of an episode, or after a brake).
    pub cold: bool,
    /// Primal starting point, with `x_0 = x_init` and projected on the bounds, as the solver
    /// starts from it (the NLP's initial guess when cold).
    pub z: Vec<f64>,
    /// Constraint multipliers of the starting point, our sign (`lambda >= 0` on `c >= 0`).
    pub lam: Vec<f64>,
    /// `mu_upper - mu_lower` per variable at the starting point.
    pub lam_x: Vec<f64>,
    pub status: SolveStatus,
    pub u0: Vec<f64>,
    pub closed_loop_time: f64,
}

/// Where the episode loop is: written by [`episode`], read by the [`Recorder`].
#[derive(Default)]
struct Log {
    case: u32,
    step: usize,
    instances: Vec<Instance>,
}

/// The [`SolveHook`] that turns each solve into an [`Instance`].
struct Recorder<M: OcpModel> {
    robot: Robot,
    kind: Kind,
    log: Arc<Mutex<Log>>,
    /// A copy of the controller's NLP, for the cold initial guess.
    nlp: OcpNlp<M>,
    /// The instance being solved, between the two calls of the hook.
    open: Option<Instance>,
}

impl<M: OcpModel + Send> SolveHook<M> for Recorder<M> {
    fn before_solve(&mut self, s: &OcpSolver<M>) {
        let lay = s.layout();
        let data = s.nlp();
        let obstacles: Vec<Vec<Vec<f64>>> = (0..=lay.horizon)
            .map(|k| {
                (0..lay.obstacles)
                    .map(|i| data.obstacle(k, i).to_vec())
                    .collect()
            })
            .collect();
        let (n, m) = (s.num_variables(), s.num_constraints());
        let (mut z, mut lam, mut lam_x) = (vec![0.0; n], vec![0.0; m], vec![0.0; n]);
        let cold = !s.is_warm();
        if cold {
            self.cold_guess(data, &obstacles, &mut z);
        } else {
            z.copy_from_slice(s.primal());
            z[..lay.nx()].copy_from_slice(data.initial_state());
            lam.copy_from_slice(s.multipliers());
            let (lower, upper) = (s.lower_bound_multipliers(), s.upper_bound_multipliers());
            for (l, (lo, up)) in lam_x.iter_mut().zip(lower.iter().zip(upper)) {
                *l = up - lo;
            }
        }
        project(data, &mut z);
        let log = self.log.lock().unwrap_or_else(PoisonError::into_inner);
        self.open = Some(Instance {
            spec: registry::spec_name(self.robot, self.kind),
            robot: self.robot,
            kind: self.kind,
            case: log.case,
            step: log.step,
            x_init: data.initial_state().to_vec(),
            p: data.params().to_vec(),
            param_names: lay.params,
            obstacles,
            cold,
            z,
            lam,
            lam_x,
            status: SolveStatus::InvalidInput,
            u0: Vec::new(),
            closed_loop_time: 0.0,
        });
    }

    fn after_solve(&mut self, s: &OcpSolver<M>, r: &SolveResult, time: Duration) {
        if let Some(mut inst) = self.open.take() {
            inst.status = r.status;
            inst.u0 = s.input(0).to_vec();
            inst.closed_loop_time = time.as_secs_f64();
            let mut log = self.log.lock().unwrap_or_else(PoisonError::into_inner);
            log.instances.push(inst);
        }
    }
}

impl<M: OcpModel> Recorder<M> {
    /// The NLP's initial guess for the data of `data` (the solver's NLP, whose
    /// `initial_guess` needs it mutable), computed on the recorder's copy.
    fn cold_guess(&mut self, data: &OcpNlp<M>, obstacles: &[Vec<Vec<f64>>], z: &mut [f64]) {
        // Copies cannot fail: the sizes are the model's own and the values were accepted.
        let _ = self.nlp.set_initial_state(data.initial_state());
        let _ = self.nlp.set_params(data.params());
        for (k, stage) in obstacles.iter().enumerate() {
            for (i, o) in stage.iter().enumerate() {
                let _ = self.nlp.set_obstacle(k, i, o);
            }
        }
        self.nlp.initial_guess(z);
    }
}

/// Clips `z` onto the variable bounds of `nlp`, as the solver does before its first iteration.
fn project<M: OcpModel>(nlp: &OcpNlp<M>, z: &mut [f64]) {
    let sh = nlp.shape();
    let mut lo = vec![0.0; sh.lower_bounded.len()];
    let mut up = vec![0.0; sh.upper_bounded.len()];
    nlp.bounds(&mut lo, &mut up);
    for (&i, &l) in sh.lower_bounded.iter().zip(&lo) {
        z[i] = z[i].max(l);
    }
    for (&i, &u) in sh.upper_bounded.iter().zip(&up) {
        z[i] = z[i].min(u);
    }
}

/// The closed-loop episodes (test cases `0..cases`) of one registry controller, run on its
/// model: [`registry::build`]'s controller, with the [`Recorder`] as its hook.
pub struct ClosedLoop {
    pub robot: Robot,
    pub kind: Kind,
    pub gamma: f64,
    pub cases: u32,
}

impl ModelOp for ClosedLoop {
    type Output = Result<Vec<Instance>, String>;

    fn apply<M: OcpModel + Default + Send + 'static>(self, model: M) -> Self::Output {
        let log = Arc::new(Mutex::new(Log::default()));
        let recorder = Recorder {
            robot: self.robot,
            kind: self.kind,
            log: Arc::clone(&log),
            nlp: OcpNlp::new(M::default()).map_err(|e| e.to_string())?,
            open: None,
        };
        let gamma = self.kind.uses_gamma().then_some(self.gamma);
        let settings = controller_settings(self.kind);
        let setup = Setup::new(self.robot, self.kind, gamma, &[], settings);
        let setup = setup.map_err(|e| e.to_string())?;
        let controller = setup.controller(model).map_err(|e| e.to_string())?;
        let mut controller = controller.with_hook(Box::new(recorder));
        for case in 0..self.cases {
            episode(&mut controller, case, &log)?;
        }
        drop(controller);
        let log = Arc::try_unwrap(log).map_err(|_| "the recorder is still held".to_string())?;
        Ok(log
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner)
            .instances)
    }
}

/// One episode of test case `case` at the paper's time step, as `crowdnav::episode` runs it:
/// observe, act, step, until the episode ends.
fn episode(c: &mut dyn Controller, case: u32, log: &Mutex<Log>) -> Result<(), String> {
    // The paper's time step (CrowdNav's own default file says 0.25 s).
    let config = EnvConfig {
        time_step: 0.2,
        ..EnvConfig::default()
    };
    let mut env = Env::new(config, Phase::Test, case).map_err(|e| e.to_string())?;
    c.reset();
    loop {
        {
            let mut log = log.lock().unwrap_or_else(PoisonError::into_inner);
            (log.case, log.step) = (case, env.steps);
        }
        let humans = env.human_observations();
        let decision = c.act(&env.observation(&humans));
        if env.step(&decision.action).outcome.is_terminal() {
            return Ok(());
        }
    }
}

/// The settings of controller `kind` in closed loop and in the timed replays: full SQP, the
/// registry's closed-loop settings as `kind` runs them.
pub fn controller_settings(kind: Kind) -> SqpSettings {
    registry::settings_for_kind(kind, registry::settings())
}
