//! Aggregate metrics over a row's episodes, as CrowdNav and the paper report them.

use crate::episode::{EpisodeOutcome, EpisodeResult, EpisodeStats};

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
    /// Dangerous steps divided by all steps.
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
        };
        let (mut success_time, mut steps, mut danger, mut failures) = (0.0, 0usize, 0usize, 0usize);
        let (mut solve_sum, mut solve_n) = (0.0, 0usize);
        let (mut penalty, mut inexact) = (0usize, 0usize);
        for e in episodes {
            s.cases += 1;
            match e.outcome {
                EpisodeOutcome::Success => {
                    s.successes += 1;
                    success_time += e.global_time;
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
}
