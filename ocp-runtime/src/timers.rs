//! Per-phase timers of a solve ([`SqpSettings::timers`](crate::SqpSettings::timers)).
//!
//! The solver's work is split into exclusive [`Phase`]s. A [`PhaseClock`] knows the phase
//! under way; every change of phase reads the clock once and charges the time since the last
//! change to the phase that is left, so the phases of a solve add up to the time between its
//! first and its last reading, which lie inside the solve. Phases nest (a second-order
//! correction's QP inside the line search): the inner phase's time is not counted again in the
//! outer one. The body of a phase is written as in Clarabel's `timeit!`:
//!
//! ```ignore
//! timed!(self.clock => Phase::Hessian; self.nlp.hessian(z, 1.0, lam, &mut self.hess));
//! ```
//!
//! Off (the default), a change of phase is one test of a flag: no clock is read, nothing is
//! counted, and the result's [`PhaseTimes`] stay zero.

use std::time::{Duration, Instant};

/// One exclusive part of a solve's work.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Objective, gradient and constraint values at a new iterate.
    Functions,
    /// The constraint Jacobian at a new iterate.
    Jacobian,
    /// The Lagrangian Hessian.
    Hessian,
    /// Convexification of the Hessian and the normal QP's data.
    Assembly,
    /// Normal QPs answered from the guessed active set (the attempt that answered).
    GuessedQp,
    /// Attempts of the guessed active set that did not answer (the QP then goes to the
    /// backend).
    FailedGuess,
    /// Normal QPs solved by the QP backend: steps, second-order corrections and the tighter
    /// QP of a second line search.
    BackendQp,
    /// The elastic phase: the elastic QP's assembly, its solve by the QP backend and the
    /// judgement of the elastic iteration.
    ElasticQp,
    /// The line search: trial points, their objective and constraint values, the merit test.
    LineSearch,
    /// Everything done in the restarts of the multistart, whatever it is.
    Restarts,
    /// The rest: starting point, residuals, bookkeeping.
    Other,
}

impl Phase {
    /// Every phase, in the order of [`PhaseTimes`]' arrays.
    pub const ALL: [Phase; 11] = [
        Phase::Functions,
        Phase::Jacobian,
        Phase::Hessian,
        Phase::Assembly,
        Phase::GuessedQp,
        Phase::FailedGuess,
        Phase::BackendQp,
        Phase::ElasticQp,
        Phase::LineSearch,
        Phase::Restarts,
        Phase::Other,
    ];

    /// A short name in snake case (`"backend_qp"`), e.g. for a JSON field.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Functions => "functions",
            Phase::Jacobian => "jacobian",
            Phase::Hessian => "hessian",
            Phase::Assembly => "assembly",
            Phase::GuessedQp => "guessed_qp",
            Phase::FailedGuess => "failed_guess",
            Phase::BackendQp => "backend_qp",
            Phase::ElasticQp => "elastic_qp",
            Phase::LineSearch => "line_search",
            Phase::Restarts => "restarts",
            Phase::Other => "other",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Wall time and number of entries of each [`Phase`] of one solve; all zero unless
/// [`SqpSettings::timers`](crate::SqpSettings::timers) is on. The times add up to at most the
/// solve's [`solve_time`](crate::SolveResult::solve_time).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PhaseTimes {
    times: [Duration; 11],
    counts: [usize; 11],
}

impl PhaseTimes {
    /// Time spent in `phase`.
    pub fn time(&self, phase: Phase) -> Duration {
        self.times[phase.index()]
    }
    /// How often `phase` was entered (for a QP phase: the QPs it solved or attempted; for
    /// [`Phase::Restarts`]: the restarts; for [`Phase::Other`]: always 0).
    pub fn count(&self, phase: Phase) -> usize {
        self.counts[phase.index()]
    }
    /// The sum of all phases' times.
    pub fn total(&self) -> Duration {
        self.times.iter().sum()
    }
    /// `(phase, time, count)` of every phase, in the order of [`Phase::ALL`].
    pub fn iter(&self) -> impl Iterator<Item = (Phase, Duration, usize)> + '_ {
        Phase::ALL
            .into_iter()
            .map(|p| (p, self.time(p), self.count(p)))
    }
}

/// The phase under way and the times so far; inert when off.
#[derive(Clone, Debug)]
pub(crate) struct PhaseClock {
    on: bool,
    /// Inside the multistart: every phase change is ignored, all goes to [`Phase::Restarts`].
    held: bool,
    current: Phase,
    since: Option<Instant>,
    times: PhaseTimes,
}

impl PhaseClock {
    pub(crate) fn new(on: bool) -> Self {
        PhaseClock {
            on,
            held: false,
            current: Phase::Other,
            since: None,
            times: PhaseTimes::default(),
        }
    }

    /// Starts a solve's accounting at `t0` (the solve's own start), in [`Phase::Other`].
    pub(crate) fn start(&mut self, t0: Instant) {
        self.times = PhaseTimes::default();
        self.held = false;
        self.current = Phase::Other;
        self.since = self.on.then_some(t0);
    }

    /// Ends the accounting and returns the times (all zero when off).
    pub(crate) fn stop(&mut self) -> PhaseTimes {
        if self.on {
            self.charge(self.current);
            self.since = None;
        }
        self.times
    }

    /// Enters `phase`; returns the phase to go back to with [`leave`](Self::leave).
    #[inline]
    pub(crate) fn enter(&mut self, phase: Phase) -> Phase {
        if !self.on || self.held {
            return self.current;
        }
        self.charge(self.current);
        std::mem::replace(&mut self.current, phase)
    }

    /// Leaves the current phase, counting it, for `back`.
    #[inline]
    pub(crate) fn leave(&mut self, back: Phase) {
        let phase = self.current;
        self.leave_as(phase, back);
    }

    /// Leaves the current phase for `back`, charging its time (and one entry) to `phase`:
    /// for work whose phase is known only at its end (a guess that answered or did not).
    #[inline]
    pub(crate) fn leave_as(&mut self, phase: Phase, back: Phase) {
        if !self.on || self.held {
            return;
        }
        self.charge(phase);
        self.times.counts[phase.index()] += 1;
        self.current = back;
    }

    /// From here on, until [`release`](Self::release), everything is charged to
    /// [`Phase::Restarts`].
    pub(crate) fn hold_for_restarts(&mut self) {
        if self.on {
            self.enter(Phase::Restarts);
            self.held = true;
        }
    }

    /// Ends [`hold_for_restarts`](Self::hold_for_restarts), counting `restarts`.
    pub(crate) fn release(&mut self, restarts: usize) {
        if self.on {
            self.held = false;
            self.charge(Phase::Restarts);
            self.times.counts[Phase::Restarts.index()] += restarts;
            self.current = Phase::Other;
        }
    }

    /// Charges the time since the last reading to `phase`.
    fn charge(&mut self, phase: Phase) {
        let now = read_clock();
        if let Some(since) = self.since.replace(now) {
            self.times.times[phase.index()] += now.saturating_duration_since(since);
        }
    }
}

/// The one place the timers read the clock (counted in unit tests).
fn read_clock() -> Instant {
    #[cfg(test)]
    tests::READS.with(|r| r.set(r.get() + 1));
    Instant::now()
}

/// Runs the statements in a phase of `$clock` and gives their value, as Clarabel's `timeit!`.
macro_rules! timed {
    ($clock:expr => $phase:expr; $($body:tt)+) => {{
        let back = $clock.enter($phase);
        let value = { $($body)+ };
        $clock.leave(back);
        value
    }};
}
pub(crate) use timed;

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::cell::Cell;

    thread_local! {
        /// Clock readings of the timers on this thread.
        pub(crate) static READS: Cell<usize> = const { Cell::new(0) };
    }

    pub(crate) fn reads() -> usize {
        READS.with(|r| r.get())
    }

    fn spin(d: Duration) {
        let t = Instant::now();
        while t.elapsed() < d {}
    }

    #[test]
    fn an_inner_phase_is_not_counted_in_the_outer_one_and_the_sum_is_the_span() {
        let t0 = Instant::now();
        let mut c = PhaseClock::new(true);
        c.start(t0);
        timed!(c => Phase::LineSearch;
            spin(Duration::from_millis(2));
            timed!(c => Phase::BackendQp; spin(Duration::from_millis(3)));
        );
        let t = c.stop();
        let span = t0.elapsed();
        assert!(
            t.time(Phase::BackendQp) >= Duration::from_millis(3),
            "{t:?}"
        );
        assert!(
            t.time(Phase::LineSearch) >= Duration::from_millis(2),
            "{t:?}"
        );
        assert_eq!(
            (t.count(Phase::LineSearch), t.count(Phase::BackendQp)),
            (1, 1)
        );
        // Counted in both, the inner 3 ms would make the sum exceed the span.
        assert!(t.total() <= span, "{:?} > {span:?}", t.total());
    }

    #[test]
    fn held_for_restarts_everything_goes_to_restarts() {
        let mut c = PhaseClock::new(true);
        c.start(Instant::now());
        c.hold_for_restarts();
        timed!(c => Phase::Hessian; spin(Duration::from_millis(1)));
        c.release(2);
        let t = c.stop();
        assert_eq!(t.time(Phase::Hessian), Duration::ZERO);
        assert_eq!(t.count(Phase::Hessian), 0);
        assert!(t.time(Phase::Restarts) >= Duration::from_millis(1));
        assert_eq!(t.count(Phase::Restarts), 2);
    }

    #[test]
    fn off_the_clock_is_never_read_and_nothing_is_counted() {
        let before = reads();
        let mut c = PhaseClock::new(false);
        c.start(Instant::now());
        timed!(c => Phase::Hessian; spin(Duration::from_micros(100)));
        c.hold_for_restarts();
        c.release(1);
        assert_eq!(c.stop(), PhaseTimes::default());
        assert_eq!(reads(), before);
    }
}
