//! Timed replays: every recorded [`Instance`] solved again from its recorded starting point,
//! with full SQP and with one real-time iteration.

use crate::record::{controller_settings, Instance};
use ocp_runtime::{OcpModel, OcpSolver, SolveStatus, SqpMode, SqpSettings};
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

/// The two timed solvers of one model (full SQP and RTI, closed-loop settings otherwise).
struct Timed<M: OcpModel> {
    sqp: OcpSolver<M>,
    rti: OcpSolver<M>,
}

/// Timed replays of the instances of one model, whichever it is.
pub trait Replay {
    /// Replays the instances `idx` of `all` once in both modes.
    fn replay(&mut self, all: &[Instance], idx: &[usize], sqp: &mut [Timing], rti: &mut [Timing]);
}

impl<M: OcpModel> Replay for Timed<M> {
    fn replay(&mut self, all: &[Instance], idx: &[usize], sqp: &mut [Timing], rti: &mut [Timing]) {
        for &i in idx {
            replay_one(&mut self.sqp, &all[i], &mut sqp[i]);
            replay_one(&mut self.rti, &all[i], &mut rti[i]);
        }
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
        Ok(Box::new(Timed::<M> {
            sqp: solver(full)?,
            rti: solver(rti)?,
        }))
    }
}

/// Loads `inst` into `s`, sets its starting point and times one solve.
fn replay_one<M: OcpModel>(s: &mut OcpSolver<M>, inst: &Instance, t: &mut Timing) {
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
    let t0 = Instant::now();
    let r = s.solve();
    t.times.push(t0.elapsed().as_secs_f64());
    t.status = Some(r.status);
    t.sqp_iterations = r.sqp_iterations;
    t.qp_iterations = r.qp_iterations;
    t.u0 = s.input(0).to_vec();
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
