//! Metrics of one episode's motion ([`MotionMeter`]) and aggregate metrics over a row's
//! episodes ([`Summary`]), as CrowdNav and the paper report them.
//!
//! The motion metrics of an episode of `N` steps of length `dt`, from the robot's positions
//! `p_0 .. p_N` and velocities `v_0 .. v_N` (the state the environment stores, at the start and
//! after every step; for the unicycle the planar velocity `v (cos th, sin th)` of the last step):
//! - path length: `sum |p_{k+1} - p_k|`, `k = 0 .. N-1`;
//! - jerk: with `a_k = (v_{k+1} - v_k) / dt` (`k = 0 .. N-1`) and
//!   `j_k = (a_{k+1} - a_k) / dt` (`k = 0 .. N-2`), the mean of `|j_k|^2` over the `N - 1`
//!   terms (m^2/s^6), undefined for an episode of fewer than 2 steps;
//! - braking time: the steps whose executed action was [`Action::Brake`] times `dt`.
//!
//! [`Action::Brake`]: problems::controller::Action::Brake

use crate::episode::{EpisodeOutcome, EpisodeResult, EpisodeStats};

/// The motion metrics of one episode, as [`MotionMeter`] adds them up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Length of the robot's path (m): the sum of its displacements, step by step.
    pub path_length: f64,
    /// Sum of the squared jerks `|j_k|^2` (m^2/s^6), in step order.
    pub jerk_sq_sum: f64,
    /// Number of jerk terms: the steps less one, 0 for fewer than 2 steps.
    pub jerk_terms: usize,
    /// Steps whose executed action was a brake.
    pub brake_steps: usize,
    /// `brake_steps` times the time step (s).
    pub brake_time: f64,
}

impl Motion {
    /// Mean squared jerk (m^2/s^6), `None` for an episode of fewer than 2 steps.
    pub fn mean_squared_jerk(&self) -> Option<f64> {
        (self.jerk_terms > 0).then(|| self.jerk_sq_sum / self.jerk_terms as f64)
    }
}

/// Adds up the [`Motion`] of an episode one step at a time.
#[derive(Clone, Debug)]
pub struct MotionMeter {
    dt: f64,
    position: [f64; 2],
    velocity: [f64; 2],
    acceleration: Option<[f64; 2]>,
    motion: Motion,
}

impl MotionMeter {
    /// A meter for steps of length `dt` from the robot's initial `position` and `velocity`.
    pub fn new(position: [f64; 2], velocity: [f64; 2], dt: f64) -> Self {
        MotionMeter {
            dt,
            position,
            velocity,
            acceleration: None,
            motion: Motion::default(),
        }
    }

    /// Records one step: the robot's `position` and `velocity` after it, and whether its
    /// executed action was a brake.
    pub fn step(&mut self, position: [f64; 2], velocity: [f64; 2], braked: bool) {
        let dt = self.dt;
        let m = &mut self.motion;
        m.path_length += (position[0] - self.position[0]).hypot(position[1] - self.position[1]);
        let a = [
            (velocity[0] - self.velocity[0]) / dt,
            (velocity[1] - self.velocity[1]) / dt,
        ];
        if let Some(before) = self.acceleration {
            let j = [(a[0] - before[0]) / dt, (a[1] - before[1]) / dt];
            m.jerk_sq_sum += j[0] * j[0] + j[1] * j[1];
            m.jerk_terms += 1;
        }
        m.brake_steps += usize::from(braked);
        self.position = position;
        self.velocity = velocity;
        self.acceleration = Some(a);
    }

    /// The metrics of the steps recorded so far.
    pub fn motion(&self) -> Motion {
        Motion {
            brake_time: self.motion.brake_steps as f64 * self.dt,
            ..self.motion
        }
    }
}

/// Summary of a set of episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Number of episodes.
    pub cases: usize,
    /// Episodes that reached the goal.
    pub successes: usize,
    /// Episodes that ended in a collision.
    pub collisions: usize,
    /// Episodes that timed out.
    pub timeouts: usize,
    /// Mean final `global_time` over successful episodes (s), `None` without successes.
    pub nav_time: Option<f64>,
    /// Dangerous steps divided by all steps: CrowdNav's discomfort, the share of the steps of
    /// all episodes whose clearance was below the discomfort distance (0.2 m).
    pub danger_frequency: f64,
    /// Mean number of solver failures per episode (FS).
    pub failures_per_episode: f64,
    /// Mean solve time per control step (ms, ST), `None` when no step reported one.
    pub solve_ms_mean: Option<f64>,
    /// Smallest clearance over all episodes (m).
    pub min_dist: f64,
    /// Of the steps whose applied plan reported the exactness of its penalty, the share whose
    /// penalty was not exact; `None` when no step reported it (controllers without softened
    /// lines).
    pub inexact_penalty_share: Option<f64>,
    /// Mean path length over successful episodes (m), `None` without successes.
    pub path_length: Option<f64>,
    /// Mean over the episodes of each one's smallest clearance (m), over those with a finite
    /// one (every episode with a human); `None` when there is none.
    pub mean_min_dist: Option<f64>,
    /// Mean over the episodes of each one's mean squared jerk (m^2/s^6), over those of at
    /// least 2 steps; `None` when there is none.
    pub jerk: Option<f64>,
    /// Mean braking time per episode (s), over all episodes.
    pub brake_time: f64,
}

/// A running sum and count, for the means of [`Summary`].
#[derive(Default)]
struct Mean {
    sum: f64,
    n: usize,
}

impl Mean {
    fn add(&mut self, v: f64) {
        self.sum += v;
        self.n += 1;
    }

    fn value(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }
}

fn rate(n: usize, d: usize) -> f64 {
    if d == 0 {
        0.0
    } else {
        n as f64 / d as f64
    }
}

impl Summary {
    /// Summarises `episodes`.
    pub fn of<'a>(episodes: impl IntoIterator<Item = &'a EpisodeResult>) -> Summary {
        Summary::of_stats(episodes.into_iter().map(EpisodeResult::stats))
    }

    /// Summarises episodes from what a table keeps of them, in the given order.
    pub fn of_stats(episodes: impl IntoIterator<Item = EpisodeStats>) -> Summary {
        let mut s = Summary {
            cases: 0,
            successes: 0,
            collisions: 0,
            timeouts: 0,
            nav_time: None,
            danger_frequency: 0.0,
            failures_per_episode: 0.0,
            solve_ms_mean: None,
            min_dist: f64::INFINITY,
            inexact_penalty_share: None,
            path_length: None,
            mean_min_dist: None,
            jerk: None,
            brake_time: 0.0,
        };
        let (mut success_time, mut steps, mut danger, mut failures) = (0.0, 0usize, 0usize, 0usize);
        let (mut solve_sum, mut solve_n) = (0.0, 0usize);
        let (mut penalty, mut inexact) = (0usize, 0usize);
        let (mut path, mut min_dist, mut jerk) =
            (Mean::default(), Mean::default(), Mean::default());
        let mut brake = Mean::default();
        for e in episodes {
            s.cases += 1;
            match e.outcome {
                EpisodeOutcome::Success => {
                    s.successes += 1;
                    success_time += e.global_time;
                    path.add(e.motion.path_length);
                }
                EpisodeOutcome::Collision => s.collisions += 1,
                EpisodeOutcome::Timeout => s.timeouts += 1,
            }
            steps += e.steps;
            danger += e.danger_steps;
            failures += e.failures;
            solve_sum += e.solve_ms_sum;
            solve_n += e.solve_steps;
            penalty += e.penalty_steps;
            inexact += e.inexact_penalty_steps;
            s.min_dist = s.min_dist.min(e.min_dist);
            if e.min_dist.is_finite() {
                min_dist.add(e.min_dist);
            }
            if let Some(j) = e.motion.mean_squared_jerk() {
                jerk.add(j);
            }
            brake.add(e.motion.brake_time);
        }
        if s.successes > 0 {
            s.nav_time = Some(success_time / s.successes as f64);
        }
        s.danger_frequency = rate(danger, steps);
        s.failures_per_episode = rate(failures, s.cases);
        if solve_n > 0 {
            s.solve_ms_mean = Some(solve_sum / solve_n as f64);
        }
        if penalty > 0 {
            s.inexact_penalty_share = Some(rate(inexact, penalty));
        }
        s.path_length = path.value();
        s.mean_min_dist = min_dist.value();
        s.jerk = jerk.value();
        s.brake_time = brake.value().unwrap_or(0.0);
        s
    }

    /// Success rate.
    pub fn success_rate(&self) -> f64 {
        rate(self.successes, self.cases)
    }

    /// Collision rate.
    pub fn collision_rate(&self) -> f64 {
        rate(self.collisions, self.cases)
    }

    /// Timeout rate.
    pub fn timeout_rate(&self) -> f64 {
        rate(self.timeouts, self.cases)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(
        outcome: EpisodeOutcome,
        t: f64,
        steps: usize,
        danger: usize,
        fails: usize,
    ) -> EpisodeResult {
        EpisodeResult {
            outcome,
            global_time: t,
            steps,
            danger_steps: danger,
            failures: fails,
            failed_steps: vec![],
            penalty_steps: steps - fails,
            inexact_penalty_steps: danger,
            solve_ms: vec![1.0; steps],
            min_dist: t / 100.0,
            motion: Motion::default(),
            trajectory: vec![],
        }
    }

    #[test]
    fn rates_and_means() {
        let eps = [
            ep(EpisodeOutcome::Success, 10.0, 50, 5, 0),
            ep(EpisodeOutcome::Success, 12.0, 60, 0, 2),
            ep(EpisodeOutcome::Collision, 3.0, 15, 5, 1),
            ep(EpisodeOutcome::Timeout, 24.2, 121, 0, 0),
        ];
        let s = Summary::of(&eps);
        assert_eq!(
            (s.cases, s.successes, s.collisions, s.timeouts),
            (4, 2, 1, 1)
        );
        assert_eq!(s.nav_time, Some(11.0));
        assert_eq!(s.danger_frequency, 10.0 / 246.0);
        assert_eq!(s.failures_per_episode, 0.75);
        assert_eq!(s.solve_ms_mean, Some(1.0));
        assert_eq!(s.min_dist, 0.03);
        // 10 inexact of the 246 - 3 steps without a failure.
        assert_eq!(s.inexact_penalty_share, Some(10.0 / 243.0));
        assert_eq!(s.success_rate(), 0.5);
    }

    #[test]
    fn no_share_without_penalty_steps() {
        let mut e = ep(EpisodeOutcome::Success, 10.0, 50, 5, 0);
        e.penalty_steps = 0;
        e.inexact_penalty_steps = 0;
        assert_eq!(Summary::of([&e]).inexact_penalty_share, None);
        e.penalty_steps = 4;
        assert_eq!(Summary::of([&e]).inexact_penalty_share, Some(0.0));
    }

    /// A hand-made episode of 4 steps of `dt = 0.5` s; the third step (to `k = 3`) brakes.
    ///
    /// | k | p_k         | v_k    | a_k = (v_{k+1} - v_k) / dt | j_k = (a_{k+1} - a_k) / dt | brake |
    /// |---|-------------|--------|----------------------------|----------------------------|-------|
    /// | 0 | (0, 0)      | (0, 0) | (2, 0)                     | (-4, 4): 32                |       |
    /// | 1 | (0.75, 1)   | (1, 0) | (0, 2)                     | (-4, -8): 80               |       |
    /// | 2 | (0.75, 1.5) | (1, 1) | (-2, -2)                   | (4, 8): 80                 |       |
    /// | 3 | (0.75, 1.5) | (0, 0) | (0, 2)                     |                            | yes   |
    /// | 4 | (2.25, -0.5)| (0, 1) |                            |                            |       |
    ///
    /// Path: |(0.75, 1)| + |(0, 0.5)| + 0 + |(1.5, -2)| = 1.25 + 0.5 + 0 + 2.5 = 4.25 m.
    /// Jerk: (32 + 80 + 80) / 3 = 64 m^2/s^6. Braking: 1 step of 0.5 s. Every number is a
    /// dyadic fraction, so each result is exact.
    #[test]
    fn motion_of_a_hand_made_episode() {
        let steps = [
            ([0.75, 1.0], [1.0, 0.0], false),
            ([0.75, 1.5], [1.0, 1.0], false),
            ([0.75, 1.5], [0.0, 0.0], true),
            ([2.25, -0.5], [0.0, 1.0], false),
        ];
        let mut meter = MotionMeter::new([0.0, 0.0], [0.0, 0.0], 0.5);
        assert_eq!(meter.motion(), Motion::default());
        assert_eq!(meter.motion().mean_squared_jerk(), None);
        let mut after = Vec::new();
        for (p, v, braked) in steps {
            meter.step(p, v, braked);
            after.push(meter.motion());
        }
        // One step: one acceleration, no jerk yet.
        assert_eq!(after[0].path_length, 1.25);
        assert_eq!(after[0].mean_squared_jerk(), None);
        // Two steps: j_0 = (-4, 4).
        assert_eq!(after[1].mean_squared_jerk(), Some(32.0));
        let m = after[3];
        assert_eq!(m.path_length, 4.25);
        assert_eq!((m.jerk_sq_sum, m.jerk_terms), (192.0, 3));
        assert_eq!(m.mean_squared_jerk(), Some(64.0));
        assert_eq!((m.brake_steps, m.brake_time), (1, 0.5));
    }

    fn stats(outcome: EpisodeOutcome, min_dist: f64, motion: Motion) -> EpisodeStats {
        EpisodeStats {
            outcome,
            global_time: 10.0,
            steps: 40,
            danger_steps: 0,
            failures: motion.brake_steps,
            penalty_steps: 0,
            inexact_penalty_steps: 0,
            solve_ms_sum: 0.0,
            solve_steps: 0,
            solve_ms_max: 0.0,
            min_dist,
            motion,
        }
    }

    fn motion(path: f64, jerk: (f64, usize), brakes: usize) -> Motion {
        Motion {
            path_length: path,
            jerk_sq_sum: jerk.0,
            jerk_terms: jerk.1,
            brake_steps: brakes,
            brake_time: brakes as f64 * 0.25,
        }
    }

    #[test]
    fn extended_means_by_hand() {
        let eps = [
            stats(EpisodeOutcome::Success, 0.5, motion(8.0, (12.0, 3), 0)),
            stats(EpisodeOutcome::Success, 0.25, motion(9.0, (10.0, 5), 2)),
            stats(EpisodeOutcome::Collision, -0.25, motion(3.0, (0.0, 0), 1)),
            stats(
                EpisodeOutcome::Timeout,
                f64::INFINITY,
                motion(20.0, (0.0, 1), 4),
            ),
        ];
        let s = Summary::of_stats(eps);
        // Path length over the two successes: (8 + 9) / 2.
        assert_eq!(s.path_length, Some(8.5));
        // Clearance over the three finite ones: (0.5 + 0.25 - 0.25) / 3.
        assert_eq!(s.mean_min_dist, Some(0.5 / 3.0));
        assert_eq!(s.min_dist, -0.25);
        // Jerk over the three episodes that have one: (12/3 + 10/5 + 0/1) / 3.
        assert_eq!(s.jerk, Some(2.0));
        // Braking over all four: (0 + 0.5 + 0.25 + 1) / 4.
        assert_eq!(s.brake_time, 0.4375);
        // Without successes, finite clearances or jerk terms, those means are absent.
        let s = Summary::of_stats([eps[2]]);
        assert_eq!((s.path_length, s.jerk), (None, None));
        assert_eq!(s.mean_min_dist, Some(-0.25));
        let s = Summary::of_stats([eps[3]]);
        assert_eq!((s.mean_min_dist, s.brake_time), (None, 1.0));
        let s = Summary::of_stats([]);
        assert_eq!((s.path_length, s.mean_min_dist, s.jerk), (None, None, None));
        assert_eq!(s.brake_time, 0.0);
    }
}
