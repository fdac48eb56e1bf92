//! A seeded fuzz campaign of the registry's MPC controllers: generated observations of every
//! [`Scene`] kind, and the checks every answer must pass.
//!
//! Each case builds one controller anew (cycling through both robots and the four kinds, then
//! through the scene kinds) and calls it [`CALLS_PER_CASE`] times: on independent scenes of
//! its kind, one after the other (so that a warm start left by an unrelated scene is met
//! too), or, for [`Scene::Sequence`], on one drifting scene with one spoiled observation at
//! call [`SPOILED_CALL`]. A case draws its numbers from its own generator, seeded by the
//! campaign's seed and the case's index, so any case replayed alone ([`Campaign::run_case`])
//! gives what it gave within the campaign (unless a time limit cut a solve).
//!
//! Every call is checked for
//! - a panic (caught; the controller is built anew after one),
//! - a non-finite action,
//! - an action outside the controller's input bounds (the acceleration box `a_max` of the
//!   double integrator; `v_min <= v <= v_max` and `|omega| <= w_max` of the unicycle),
//! - a wrong answer: a spoiled observation that is not refused with the matching
//!   [`BrakeReason`] (a non-finite human with [`BrakeReason::NonFiniteHuman`] and its index;
//!   a non-finite robot state, goal or time step, or a time step that is not positive, with
//!   [`BrakeReason::InvalidObservation`]), a valid observation refused as if it were not, or a
//!   decision whose parts disagree (a brake without a reason, a reason without a brake, no
//!   solve time);
//! - a solve time beyond [`OVERRUN`] times [`SOLVE_BUDGET`] (counted, not a failure: it
//!   depends on the machine).
//!
//! A sequence also checks that a refused call leaves nothing behind: the controller has a
//! twin that gets the same calls, but a [`Controller::reset`] in place of the spoiled one, and
//! the call after it must be answered by both alike, bit for bit. The comparison is skipped
//! when either solve took more than half the budget, where the time limit may cut one solve
//! and not the other.

mod scenes;

pub use scenes::{
    generate, normal, set_observation_field, spoil, Scenario, Scene, OBSERVATION_FIELDS,
};

use crate::controller::{Action, BrakeReason, Controller, Decision};
use crate::registry::{self, Kind, RegistryError, Robot, SOLVE_BUDGET};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

/// Calls per case.
pub const CALLS_PER_CASE: usize = 8;

/// The index of the spoiled call in a [`Scene::Sequence`] case.
pub const SPOILED_CALL: usize = 5;

/// A solve longer than this multiple of [`SOLVE_BUDGET`] counts as a budget overrun.
pub const OVERRUN: f64 = 1.1;

/// The CBF decay rate of the fuzzed controllers that have one.
pub const GAMMA: f64 = 0.1;

/// A small deterministic generator (SplitMix64): the same seed gives the same numbers on
/// every platform and in every version.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator started at `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    /// The generator of case `case` of a campaign with seed `seed`.
    pub fn for_case(seed: u64, case: u64) -> Self {
        let mut r = Rng(seed ^ case.wrapping_add(1).wrapping_mul(0xd1b5_4a32_d192_ed03));
        r.next_u64();
        r
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Log-uniform in `[lo, hi)`, both positive.
    pub fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.uniform(lo.ln(), hi.ln()).exp()
    }

    /// Uniform in `0..n`; 0 when `n` is 0.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// One of `items` (not empty), uniformly.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
}

/// The input bounds of one controller, as its tuning sets them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InputBounds {
    /// Double integrator: each acceleration component within `[-a_max, a_max]`.
    Acceleration {
        /// Largest acceleration component.
        a_max: f64,
    },
    /// Unicycle: `v` within `[v_min, v_max]`, `|omega| <= w_max`.
    Unicycle {
        /// Lowest forward speed.
        v_min: f64,
        /// Highest forward speed.
        v_max: f64,
        /// Largest turn rate.
        w_max: f64,
    },
}

/// Relative slack of the bound check, far above the rounding of a step inside the bounds.
const BOUND_SLACK: f64 = 1e-9;

impl InputBounds {
    /// The bounds of controller `kind` for `robot` from [`registry::tuning`].
    pub fn of(robot: Robot, kind: Kind, gamma: Option<f64>) -> Result<Self, RegistryError> {
        let t = registry::tuning(robot, kind, gamma)?;
        let get = |name: &str| {
            t.iter()
                .find(|(n, _)| *n == name)
                .map(|p| p.1)
                .ok_or_else(|| RegistryError::Setup(format!("the tuning has no `{name}`")))
        };
        Ok(match robot {
            Robot::DoubleIntegrator => InputBounds::Acceleration {
                a_max: get("a_max")?,
            },
            Robot::Unicycle => InputBounds::Unicycle {
                v_min: get("v_min")?,
                v_max: get("v_max")?,
                w_max: get("w_max")?,
            },
        })
    }

    /// Whether `action` is a brake or an input of this robot within the bounds.
    pub fn admit(&self, action: &Action) -> bool {
        let within = |x: f64, lo: f64, hi: f64| {
            x >= lo - BOUND_SLACK * lo.abs().max(1.0) && x <= hi + BOUND_SLACK * hi.abs().max(1.0)
        };
        match (*self, *action) {
            (_, Action::Brake) => true,
            (InputBounds::Acceleration { a_max }, Action::Acceleration(a)) => {
                a.iter().all(|&x| within(x, -a_max, a_max))
            }
            (
                InputBounds::Unicycle {
                    v_min,
                    v_max,
                    w_max,
                },
                Action::Unicycle { v, omega },
            ) => within(v, v_min, v_max) && within(omega, -w_max, w_max),
            _ => false,
        }
    }
}

/// Whether every number in `action` is finite.
pub fn finite_action(action: &Action) -> bool {
    match *action {
        Action::Velocity(v) | Action::Acceleration(v) => v.iter().all(|x| x.is_finite()),
        Action::Unicycle { v, omega } => v.is_finite() && omega.is_finite(),
        Action::Brake => true,
    }
}

/// Whether `decision` is a correct answer to an observation whose expected brake reason is
/// `expect` (see the module docs): the reason when one is expected, never a reason for a
/// non-finite input otherwise, and a decision whose parts agree.
pub fn answered_as_expected(decision: &Decision, expect: Option<BrakeReason>) -> bool {
    let braked = decision.action == Action::Brake;
    let consistent = braked == decision.brake_reason.is_some()
        && decision.solver_failed == braked
        && decision.solve_time.is_some();
    let reason_ok = match expect {
        Some(reason) => decision.brake_reason == Some(reason),
        None => !matches!(
            decision.brake_reason,
            Some(BrakeReason::NonFiniteHuman(_) | BrakeReason::InvalidObservation)
        ),
    };
    consistent && reason_ok
}

/// Counts of one row of the campaign's table.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Controller calls.
    pub calls: usize,
    /// Calls that panicked.
    pub panics: usize,
    /// Calls whose action had a NaN or infinite number.
    pub non_finite: usize,
    /// Calls whose action broke the controller's input bounds.
    pub bound_violations: usize,
    /// Calls whose solve took longer than [`OVERRUN`] times [`SOLVE_BUDGET`].
    pub overruns: usize,
    /// The longest solve.
    pub max_time: Duration,
    /// The solve times summed.
    pub total_time: Duration,
    /// Calls on a spoiled observation.
    pub spoiled: usize,
    /// Calls with a wrong answer (module docs), on spoiled observations or finite ones.
    pub wrong_answers: usize,
    /// Calls after a spoiled one that were compared with a reset controller.
    pub recovery_checks: usize,
    /// Of those, calls answered otherwise than by the reset controller.
    pub not_recovered: usize,
}

impl Tally {
    /// Adds `other`'s counts (and the longer of the two solve times).
    pub fn add(&mut self, other: &Tally) {
        self.calls += other.calls;
        self.panics += other.panics;
        self.non_finite += other.non_finite;
        self.bound_violations += other.bound_violations;
        self.overruns += other.overruns;
        self.max_time = self.max_time.max(other.max_time);
        self.total_time += other.total_time;
        self.spoiled += other.spoiled;
        self.wrong_answers += other.wrong_answers;
        self.recovery_checks += other.recovery_checks;
        self.not_recovered += other.not_recovered;
    }

    /// True when no call panicked, returned a non-finite or out-of-bounds action, answered
    /// wrongly or failed to recover (budget overruns do not count).
    pub fn clean(&self) -> bool {
        self.panics == 0
            && self.non_finite == 0
            && self.bound_violations == 0
            && self.wrong_answers == 0
            && self.not_recovered == 0
    }
}

/// One failed check, with what is needed to replay it.
#[derive(Clone, Debug)]
pub struct Finding {
    /// The case ([`Campaign::run_case`] replays it).
    pub case: u64,
    /// The call within the case.
    pub call: usize,
    /// The scene kind.
    pub scene: Scene,
    /// The controller's robot.
    pub robot: Robot,
    /// The controller's kind.
    pub kind: Kind,
    /// The checks that failed.
    pub failed: Vec<&'static str>,
    /// The decision (`None` after a panic).
    pub decision: Option<Decision>,
    /// For a failed recovery, the reset controller's decision.
    pub reference: Option<Decision>,
    /// The observation.
    pub scenario: Scenario,
}

/// The campaign's counts by scene kind and by controller, and its first findings.
#[derive(Clone, Debug)]
pub struct Report {
    /// One tally per scene kind, in the order of [`Scene::ALL`].
    pub by_scene: Vec<(Scene, Tally)>,
    /// One tally per controller, in the campaign's order.
    pub by_controller: Vec<(Robot, Kind, Tally)>,
    /// The first [`Report::MAX_FINDINGS`] failed checks.
    pub findings: Vec<Finding>,
    /// Cases run.
    pub cases: u64,
}

impl Report {
    /// How many findings a report keeps.
    pub const MAX_FINDINGS: usize = 50;

    fn new(subjects: &[Subject]) -> Self {
        Report {
            by_scene: Scene::ALL.iter().map(|&s| (s, Tally::default())).collect(),
            by_controller: subjects
                .iter()
                .map(|s| (s.robot, s.kind, Tally::default()))
                .collect(),
            findings: Vec::new(),
            cases: 0,
        }
    }

    /// The sum over every scene kind.
    pub fn total(&self) -> Tally {
        let mut t = Tally::default();
        for (_, s) in &self.by_scene {
            t.add(s);
        }
        t
    }
}

/// How the campaign builds a controller (anew for every case).
pub type Builder = fn(Robot, Kind) -> Result<Box<dyn Controller>, RegistryError>;

/// One fuzzed controller: its robot, kind, input bounds and how to build it.
#[derive(Clone, Copy, Debug)]
pub struct Subject {
    /// Robot.
    pub robot: Robot,
    /// Kind.
    pub kind: Kind,
    /// Its input bounds.
    pub bounds: InputBounds,
    /// Builds the controller.
    pub build: Builder,
}

/// The registry's controller `kind` for `robot`, with [`GAMMA`] where it has one, as a robot
/// runs it: within the real-time budget [`SOLVE_BUDGET`]
/// ([`registry::real_time_settings`]).
pub fn build_registry(robot: Robot, kind: Kind) -> Result<Box<dyn Controller>, RegistryError> {
    let settings = registry::settings_for_kind(kind, registry::real_time_settings());
    let gamma = kind.uses_gamma().then_some(GAMMA);
    registry::build_tuned(robot, kind, gamma, &[], settings)
}

impl Subject {
    /// The registry's controller `kind` for `robot` ([`build_registry`]), built once here to
    /// check that it can be.
    pub fn registry(robot: Robot, kind: Kind) -> Result<Self, RegistryError> {
        build_registry(robot, kind)?;
        Ok(Subject {
            robot,
            kind,
            bounds: InputBounds::of(robot, kind, kind.uses_gamma().then_some(GAMMA))?,
            build: build_registry,
        })
    }
}

/// What one call gave: its decision (`None` after a panic), its counts and failed checks.
struct Call {
    decision: Option<Decision>,
    reference: Option<Decision>,
    tally: Tally,
    failed: Vec<&'static str>,
}

/// The controllers of one case: the one under test and, for a sequence, its twin, which gets
/// the same calls but is reset where the other gets the spoiled observation.
struct Pair {
    controller: Box<dyn Controller>,
    twin: Option<Box<dyn Controller>>,
}

/// The campaign: a seed and the controllers it drives.
pub struct Campaign {
    seed: u64,
    subjects: Vec<Subject>,
}

impl Campaign {
    /// Every registry controller of `robots` (all four kinds each), fuzzed with `seed`.
    pub fn new(seed: u64, robots: &[Robot]) -> Result<Self, RegistryError> {
        let subjects = robots
            .iter()
            .flat_map(|&r| Kind::ALL.map(|k| (r, k)))
            .map(|(r, k)| Subject::registry(r, k))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::with_subjects(seed, subjects))
    }

    /// A campaign over the given controllers.
    pub fn with_subjects(seed: u64, subjects: Vec<Subject>) -> Self {
        Campaign { seed, subjects }
    }

    /// The controller and scene kind of case `case`: the controllers cycle fastest.
    pub fn case_of(&self, case: u64) -> (usize, Scene) {
        let n = self.subjects.len().max(1) as u64;
        let scene = Scene::ALL[((case / n) % Scene::ALL.len() as u64) as usize];
        ((case % n) as usize, scene)
    }

    /// An empty report for this campaign's controllers.
    pub fn report(&self) -> Report {
        Report::new(&self.subjects)
    }

    /// Runs cases `0, 1, ...` until at least `calls` calls are made (none without
    /// controllers).
    pub fn run(&self, calls: usize) -> Result<Report, RegistryError> {
        let mut report = self.report();
        if !self.subjects.is_empty() {
            for case in 0..calls.div_ceil(CALLS_PER_CASE) as u64 {
                self.run_case(case, &mut report)?;
            }
        }
        Ok(report)
    }

    /// Runs case `case` alone into `report` (from [`Campaign::report`]) with newly built
    /// controllers, so that it gives what it gives within a whole campaign.
    pub fn run_case(&self, case: u64, report: &mut Report) -> Result<(), RegistryError> {
        let (i, scene) = self.case_of(case);
        let Some(&subject) = self.subjects.get(i) else {
            return Ok(());
        };
        let mut rng = Rng::for_case(self.seed, case);
        let build = || (subject.build)(subject.robot, subject.kind);
        let sequence = scene == Scene::Sequence;
        let mut pair = Pair {
            controller: build()?,
            twin: if sequence { Some(build()?) } else { None },
        };
        let mut drifting = normal(&mut rng, subject.robot);
        for call in 0..CALLS_PER_CASE {
            let scenario = match scene {
                Scene::Sequence if call == SPOILED_CALL => {
                    let mut s = drifting.clone();
                    spoil(&mut rng, &mut s);
                    s
                }
                Scene::Sequence => drifting.clone(),
                _ => generate(scene, &mut rng, subject.robot),
            };
            let mut c = call_checked(&subject, &mut pair.controller, &scenario)?;
            if let Some(twin) = &mut pair.twin {
                follow(twin, call, &scenario, &mut c);
            }
            if sequence {
                // A non-finite action moves the robot nowhere: its checks have failed already,
                // and the next observations stay valid.
                let applied = c.decision.map(|d| d.action).filter(finite_action);
                drifting.drift(applied.unwrap_or(Action::Brake));
            }
            record(report, case, call, scene, i, &subject, c, scenario);
        }
        report.cases += 1;
        Ok(())
    }
}

/// Calls `controller` on `scenario` and checks the answer; after a panic the controller is
/// built anew, since it may be left in any state.
fn call_checked(
    subject: &Subject,
    controller: &mut Box<dyn Controller>,
    scenario: &Scenario,
) -> Result<Call, RegistryError> {
    let obs = scenario.observation();
    let decision = catch_unwind(AssertUnwindSafe(|| controller.act(&obs))).ok();
    let mut tally = Tally {
        calls: 1,
        spoiled: usize::from(scenario.expect.is_some()),
        ..Tally::default()
    };
    let mut failed = Vec::new();
    let mut fail = |count: &mut usize, what: &'static str| {
        *count += 1;
        failed.push(what);
    };
    match decision {
        None => {
            fail(&mut tally.panics, "panic");
            *controller = (subject.build)(subject.robot, subject.kind)?;
        }
        Some(d) => {
            if !finite_action(&d.action) {
                fail(&mut tally.non_finite, "non-finite action");
            }
            if !subject.bounds.admit(&d.action) {
                fail(&mut tally.bound_violations, "bound violation");
            }
            if !answered_as_expected(&d, scenario.expect) {
                fail(&mut tally.wrong_answers, "wrong answer");
            }
            let t = d.solve_time.unwrap_or_default();
            tally.max_time = t;
            tally.total_time = t;
            tally.overruns = usize::from(t.as_secs_f64() > OVERRUN * SOLVE_BUDGET.as_secs_f64());
        }
    }
    Ok(Call {
        decision,
        reference: None,
        tally,
        failed,
    })
}

/// The twin's part of call `call` of a sequence: the same observation before the spoiled
/// call, a reset in its place, and after it the recovery check (module docs).
fn follow(twin: &mut Box<dyn Controller>, call: usize, scenario: &Scenario, c: &mut Call) {
    if call == SPOILED_CALL {
        twin.reset();
        return;
    }
    let obs = scenario.observation();
    let Ok(r) = catch_unwind(AssertUnwindSafe(|| twin.act(&obs))) else {
        // The twin's calls are the controller's own: a panic there is the call's finding.
        return;
    };
    let Some(d) = c.decision else {
        return;
    };
    let half = SOLVE_BUDGET / 2;
    let slow = |d: &Decision| d.solve_time.is_none_or(|t| t > half);
    if call != SPOILED_CALL + 1 || slow(&d) || slow(&r) {
        return;
    }
    c.tally.recovery_checks = 1;
    if d.action != r.action || d.brake_reason != r.brake_reason {
        c.tally.not_recovered = 1;
        c.failed.push("not recovered");
        c.reference = Some(r);
    }
}

/// Adds call `c` to the report's tallies, and to its findings if a check failed.
#[allow(clippy::too_many_arguments)]
fn record(
    report: &mut Report,
    case: u64,
    call: usize,
    scene: Scene,
    i: usize,
    subject: &Subject,
    c: Call,
    scenario: Scenario,
) {
    let k = Scene::ALL.iter().position(|&s| s == scene).unwrap_or(0);
    report.by_scene[k].1.add(&c.tally);
    if let Some(row) = report.by_controller.get_mut(i) {
        row.2.add(&c.tally);
    }
    if !c.failed.is_empty() && report.findings.len() < Report::MAX_FINDINGS {
        report.findings.push(Finding {
            case,
            call,
            scene,
            robot: subject.robot,
            kind: subject.kind,
            failed: c.failed,
            decision: c.decision,
            reference: c.reference,
            scenario,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Observation;
    use crate::mpc::describes_a_step;

    /// What a [`Faulty`] controller gets wrong.
    #[derive(Clone, Copy, PartialEq)]
    enum Fault {
        Nothing,
        NonFinite,
        OutOfBounds,
        Panics,
        IgnoresSpoiled,
        /// Its answer depends on every call since it was built, resets included.
        Remembers,
        RefusesValid,
    }

    /// A stand-in controller with one fault.
    struct Faulty {
        fault: Fault,
        calls: usize,
    }

    impl Controller for Faulty {
        fn name(&self) -> &str {
            "faulty"
        }

        fn reset(&mut self) {
            if self.fault != Fault::Remembers {
                self.calls = 0;
            }
        }

        fn act(&mut self, obs: &Observation<'_>) -> Decision {
            self.calls += 1;
            let brake = |reason| Decision {
                action: Action::Brake,
                solver_failed: true,
                brake_reason: Some(reason),
                solve_time: Some(Duration::ZERO),
            };
            if self.fault != Fault::IgnoresSpoiled {
                if let Some(i) = obs.humans.iter().position(|h| !h.is_finite()) {
                    return brake(BrakeReason::NonFiniteHuman(i));
                }
                if !describes_a_step(obs) || self.fault == Fault::RefusesValid {
                    return brake(BrakeReason::InvalidObservation);
                }
            }
            let a = match self.fault {
                Fault::NonFinite => [f64::NAN, 0.0],
                Fault::OutOfBounds => [0.0, -1.5],
                // Without the panic hook, so that the test's output stays clean.
                Fault::Panics => std::panic::resume_unwind(Box::new("fault")),
                Fault::Remembers => [1e-3 * self.calls as f64, 0.0],
                _ => [0.5, -0.5],
            };
            Decision {
                action: Action::Acceleration(a),
                solver_failed: false,
                brake_reason: None,
                solve_time: Some(Duration::from_micros(10)),
            }
        }
    }

    fn subject(build: Builder) -> Subject {
        Subject {
            robot: Robot::DoubleIntegrator,
            kind: Kind::MpcDc,
            bounds: InputBounds::Acceleration { a_max: 1.0 },
            build,
        }
    }

    macro_rules! builder {
        ($fault:expr) => {{
            fn build(_: Robot, _: Kind) -> Result<Box<dyn Controller>, RegistryError> {
                Ok(Box::new(Faulty {
                    fault: $fault,
                    calls: 0,
                }))
            }
            build as Builder
        }};
    }

    /// One pass over every scene kind, twice.
    const CALLS: usize = 2 * 9 * CALLS_PER_CASE;

    fn run(build: Builder) -> Report {
        Campaign::with_subjects(7, vec![subject(build)])
            .run(CALLS)
            .expect("the stand-ins build")
    }

    #[test]
    fn a_sound_controller_passes_every_check_on_every_scene_kind() {
        let r = run(builder!(Fault::Nothing));
        let t = r.total();
        assert!(t.clean(), "{t:?}");
        assert_eq!(t.calls, CALLS);
        assert!(r.findings.is_empty());
        for (scene, t) in &r.by_scene {
            assert_eq!(t.calls, 2 * CALLS_PER_CASE, "{}", scene.name());
        }
        assert!(t.spoiled > 0 && t.recovery_checks == 2, "{t:?}");
    }

    #[test]
    fn a_non_finite_action_does_not_spoil_the_rest_of_a_sequence() {
        // Only the calls with the non-finite action fail, none for a wrong answer.
        let t = run(builder!(Fault::NonFinite)).total();
        assert_eq!(t.wrong_answers, 0, "{t:?}");
        assert_eq!(t.non_finite, t.calls - t.spoiled, "{t:?}");
    }

    #[test]
    fn each_fault_fails_its_check() {
        type Count = fn(&Tally) -> usize;
        let cases: [(Builder, Count, &str); 6] = [
            (
                builder!(Fault::NonFinite),
                |t| t.non_finite,
                "non-finite action",
            ),
            (
                builder!(Fault::OutOfBounds),
                |t| t.bound_violations,
                "bound violation",
            ),
            (builder!(Fault::Panics), |t| t.panics, "panic"),
            (
                builder!(Fault::IgnoresSpoiled),
                |t| t.wrong_answers,
                "wrong answer",
            ),
            (
                builder!(Fault::RefusesValid),
                |t| t.wrong_answers,
                "wrong answer",
            ),
            (
                builder!(Fault::Remembers),
                |t| t.not_recovered,
                "not recovered",
            ),
        ];
        for (build, count, what) in cases {
            let r = run(build);
            let t = r.total();
            assert!(count(&t) > 0 && !t.clean(), "{what}: {t:?}");
            assert!(
                r.findings.iter().any(|f| f.failed.contains(&what)),
                "{what}"
            );
        }
    }

    #[test]
    fn a_case_replayed_alone_gives_what_it_gave_in_the_campaign() {
        let c = Campaign::with_subjects(7, vec![subject(builder!(Fault::NonFinite))]);
        let whole = c.run(CALLS).expect("builds");
        let f = &whole.findings[whole.findings.len() - 1];
        let mut alone = c.report();
        c.run_case(f.case, &mut alone).expect("builds");
        // Compared as printed, where NaN equals NaN.
        let text = |s: &Scenario| format!("{s:?}");
        let g = alone.findings.iter().find(|g| g.call == f.call);
        assert_eq!(g.map(|g| text(&g.scenario)), Some(text(&f.scenario)));
        // Another seed gives other scenes.
        let other = Campaign::with_subjects(8, vec![subject(builder!(Fault::NonFinite))]);
        let mut o = other.report();
        other.run_case(f.case, &mut o).expect("builds");
        assert!(o
            .findings
            .iter()
            .all(|g| text(&g.scenario) != text(&f.scenario)));
    }

    #[test]
    fn the_bounds_are_the_tuning_s() {
        let di = InputBounds::of(Robot::DoubleIntegrator, Kind::Ours, Some(0.1));
        assert_eq!(di, Ok(InputBounds::Acceleration { a_max: 1.0 }));
        let uni = InputBounds::of(Robot::Unicycle, Kind::MpcDc, None).expect("bounds");
        assert!(uni.admit(&Action::Unicycle { v: 0.0, omega: 2.0 }));
        assert!(uni.admit(&Action::Brake));
        for bad in [
            Action::Unicycle {
                v: -0.01,
                omega: 0.0,
            },
            Action::Unicycle {
                v: 0.81,
                omega: 0.0,
            },
            Action::Unicycle {
                v: 0.5,
                omega: -2.01,
            },
            Action::Unicycle {
                v: f64::NAN,
                omega: 0.0,
            },
            Action::Acceleration([0.0, 0.0]),
        ] {
            assert!(!uni.admit(&bad), "{bad:?}");
        }
    }
}
