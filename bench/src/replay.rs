//! Timed replays: every recorded [`Instance`] solved again from its recorded starting point,
//! with full SQP and with one real-time iteration; and one more replay of each with the
//! solver's per-phase timers on ([`Profile`]), apart from the timed ones so that the timers'
//! clock readings do not enter their times.

use crate::record::{controller_settings, Instance};
use ocp_runtime::{
    ClarabelQp, OcpModel, OcpSolver, PhaseTimes, QpBackend, SolveStatus, SqpMode, SqpSettings,
};
use problems::registry::{Kind, ModelOp};
use std::time::Instant;

/// The replays of one instance in one mode.
#[derive(Default, Clone)]
pub struct Timing {
    /// Wall time of each replay, seconds.
    pub times: Vec<f64>,
    pub status: Option<SolveStatus>,
    pub sqp_iterations: usize,
    pub qp_iterations: usize,
    pub u0: Vec<f64>,
}

/// Where the time of one full-SQP replay went, by the solver's own timers.
#[derive(Clone, Copy)]
pub struct Profile {
    /// `SolveResult::solve_time` of the solve with the timers.
    pub solve_time: f64,
    /// Wall time of `OcpSolver::solve()` with the timers on, and of the same solve with them
    /// off just before (the timers' overhead, measured side by side).
    pub wall_on: f64,
    pub wall_off: f64,
    pub sqp_iterations: usize,
    pub phases: PhaseTimes,
}

/// The solvers of one model: full SQP and RTI with the default QP backend, closed-loop
/// settings otherwise, full SQP with Clarabel alone ([`ClarabelQp`]), and full SQP with the
/// per-phase timers on, with either backend.
struct Timed<M: OcpModel> {
    sqp: OcpSolver<M>,
    rti: OcpSolver<M>,
    clarabel: OcpSolver<M, ClarabelQp>,
    profiled: OcpSolver<M>,
    profiled_clarabel: OcpSolver<M, ClarabelQp>,
}

/// The replays of one instance by each solver of [`Timed`].
pub struct Timings<'a> {
    pub sqp: &'a mut [Timing],
    pub rti: &'a mut [Timing],
    pub clarabel: &'a mut [Timing],
}

/// Timed replays of the instances of one model, whichever it is.
pub trait Replay {
    /// Replays the instances `idx` of `all` once with each solver.
    fn replay(&mut self, all: &[Instance], idx: &[usize], out: &mut Timings);
    /// Replays the instances `idx` of `all` once with full SQP and the timers on, with the
    /// default backend (`out[0]`) and Clarabel alone (`out[1]`).
    fn profile(&mut self, all: &[Instance], idx: &[usize], out: [&mut [Option<Profile>]; 2]);
}

impl<M: OcpModel> Replay for Timed<M> {
    fn replay(&mut self, all: &[Instance], idx: &[usize], out: &mut Timings) {
        for &i in idx {
            replay_one(&mut self.sqp, &all[i], &mut out.sqp[i]);
            replay_one(&mut self.rti, &all[i], &mut out.rti[i]);
            replay_one(&mut self.clarabel, &all[i], &mut out.clarabel[i]);
        }
    }

    fn profile(&mut self, all: &[Instance], idx: &[usize], out: [&mut [Option<Profile>]; 2]) {
        let [default, clarabel] = out;
        for &i in idx {
            default[i] = Some(profile_one(&mut self.sqp, &mut self.profiled, &all[i]));
            clarabel[i] = Some(profile_one(
                &mut self.clarabel,
                &mut self.profiled_clarabel,
                &all[i],
            ));
        }
    }
}

/// One solve of `inst` with the timers off (`plain`) and then on (`profiled`).
fn profile_one<M: OcpModel, B: QpBackend>(
    plain: &mut OcpSolver<M, B>,
    profiled: &mut OcpSolver<M, B>,
    inst: &Instance,
) -> Profile {
    let mut off = Timing::default();
    replay_one(plain, inst, &mut off);
    load(profiled, inst);
    let t0 = Instant::now();
    let r = profiled.solve();
    let wall_on = t0.elapsed().as_secs_f64();
    Profile {
        wall_on,
        wall_off: off.times[0],
        solve_time: r.solve_time.as_secs_f64(),
        sqp_iterations: r.sqp_iterations,
        phases: r.phases,
    }
}

/// The timed solvers of controller `kind` on its model.
pub struct NewTimed(pub Kind);

impl ModelOp for NewTimed {
    type Output = Result<Box<dyn Replay>, String>;

    fn apply<M: OcpModel + Default + Send + 'static>(self, _: M) -> Self::Output {
        let full = controller_settings(self.0);
        let rti = SqpSettings {
            mode: SqpMode::Rti,
            ..full
        };
        let solver = |s| OcpSolver::new(M::default(), s).map_err(|e| e.to_string());
        let clarabel = |s| {
            OcpSolver::with_backend(M::default(), s, &Default::default()).map_err(|e| e.to_string())
        };
        let profiled = SqpSettings {
            timers: true,
            ..full
        };
        Ok(Box::new(Timed::<M> {
            sqp: solver(full)?,
            rti: solver(rti)?,
            clarabel: clarabel(full)?,
            profiled: solver(profiled)?,
            profiled_clarabel: clarabel(profiled)?,
        }))
    }
}

/// Loads `inst` into `s`, sets its starting point and times one solve.
fn replay_one<M: OcpModel, B: QpBackend>(s: &mut OcpSolver<M, B>, inst: &Instance, t: &mut Timing) {
    load(s, inst);
    let t0 = Instant::now();
    let r = s.solve();
    t.times.push(t0.elapsed().as_secs_f64());
    t.status = Some(r.status);
    t.sqp_iterations = r.sqp_iterations;
    t.qp_iterations = r.qp_iterations;
    t.u0 = s.input(0).to_vec();
}

/// Loads `inst` into `s` and sets its starting point.
fn load<M: OcpModel, B: QpBackend>(s: &mut OcpSolver<M, B>, inst: &Instance) {
    // Every value was accepted by the same model in closed loop: the setters cannot refuse.
    let _ = s.set_initial_state(&inst.x_init);
    let _ = s.set_params(&inst.p);
    for (k, stage) in inst.obstacles.iter().enumerate() {
        for (i, o) in stage.iter().enumerate() {
            let _ = s.set_obstacle(k, i, o);
        }
    }
    if inst.cold {
        s.reset_warm_start();
    } else {
        let _ = s.set_warm_start(&inst.z, Some(&inst.lam));
        let lower: Vec<f64> = inst.lam_x.iter().map(|&l| (-l).max(0.0)).collect();
        let upper: Vec<f64> = inst.lam_x.iter().map(|&l| l.max(0.0)).collect();
        let _ = s.set_bound_multipliers(&lower, &upper);
    }
}

/// Median of `v` (NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    percentile(v, 50.0)
}

/// Percentile by linear interpolation between order statistics (numpy's default).
pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = q / 100.0 * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (pos - lo as f64)
}
