//! The fuzz campaign of the MPC controllers ([`problems::fuzz`]), long form.
//!
//! ```text
//! cargo run --release -p problems --bin fuzz -- --calls 100000 --seed 1
//! cargo run --release -p problems --bin fuzz -- --seed 1 --case 1234
//! ```
//!
//! Prints one row per scene kind and one per controller: calls, panics, non-finite actions,
//! bound violations, budget overruns, the mean and the longest solve, spoiled observations and wrong
//! answers, recovery checks and failed recoveries; then the first findings, each with the
//! case that replays it. `--case N` runs that case alone and prints every observation and
//! decision. Exits with status 1 when a check failed (budget overruns excepted).

use problems::fuzz::{Campaign, Finding, Report, Tally, CALLS_PER_CASE, OVERRUN};
use problems::registry::{Robot, SOLVE_BUDGET};
use std::process::ExitCode;
use std::time::Instant;

struct Args {
    calls: usize,
    seed: u64,
    case: Option<u64>,
    robots: Vec<Robot>,
}

fn parse() -> Result<Args, String> {
    let mut args = Args {
        calls: 100_000,
        seed: 1,
        case: None,
        robots: vec![Robot::DoubleIntegrator, Robot::Unicycle],
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        let number = |v: String| v.parse::<u64>().map_err(|e| format!("{flag} {v}: {e}"));
        match flag.as_str() {
            "--calls" => args.calls = number(value()?)? as usize,
            "--seed" => args.seed = number(value()?)?,
            "--case" => args.case = Some(number(value()?)?),
            "--robot" => {
                args.robots = match value()?.as_str() {
                    "double-integrator" => vec![Robot::DoubleIntegrator],
                    "unicycle" => vec![Robot::Unicycle],
                    "both" => args.robots,
                    other => return Err(format!("unknown robot `{other}`")),
                }
            }
            "--help" | "-h" => {
                return Err("usage: fuzz [--calls N] [--seed S] [--case N] \
                            [--robot double-integrator|unicycle|both]"
                    .into())
            }
            other => return Err(format!("unknown argument `{other}` (try --help)")),
        }
    }
    Ok(args)
}

fn header(first: &str) {
    println!(
        "| {first} | calls | panics | non-finite actions | bound violations | budget overruns | \
         mean ms | max ms | spoiled | wrong answers | recovery checks | not recovered |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
}

fn row(name: &str, t: &Tally) {
    println!(
        "| {name} | {} | {} | {} | {} | {} | {:.2} | {:.1} | {} | {} | {} | {} |",
        t.calls,
        t.panics,
        t.non_finite,
        t.bound_violations,
        t.overruns,
        t.total_time.as_secs_f64() * 1e3 / t.calls.max(1) as f64,
        t.max_time.as_secs_f64() * 1e3,
        t.spoiled,
        t.wrong_answers,
        t.recovery_checks,
        t.not_recovered
    );
}

fn print_report(r: &Report) {
    header("scene");
    for (scene, t) in &r.by_scene {
        row(scene.name(), t);
    }
    row("**all**", &r.total());
    println!();
    header("controller");
    for (robot, kind, t) in &r.by_controller {
        let robot = match robot {
            Robot::DoubleIntegrator => "double integrator",
            Robot::Unicycle => "unicycle",
        };
        row(&format!("{robot} {}", kind.name()), t);
    }
    println!();
    println!(
        "budget overrun: a solve longer than {OVERRUN} x {} ms",
        SOLVE_BUDGET.as_millis()
    );
    for f in &r.findings {
        print_finding(f);
    }
}

fn print_finding(f: &Finding) {
    println!(
        "finding: case {} call {}: {} on {:?} {}: {} -> {:?}",
        f.case,
        f.call,
        f.scene.name(),
        f.robot,
        f.kind.name(),
        f.failed.join(", "),
        f.decision
    );
    if let Some(r) = f.reference {
        println!("  a reset controller: {r:?}");
    }
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let campaign = match Campaign::new(args.seed, &args.robots) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("cannot build the controllers: {e}");
            return ExitCode::from(2);
        }
    };
    let start = Instant::now();
    let run = match args.case {
        Some(case) => {
            let mut report = campaign.report();
            println!("case {case}: {:?}", campaign.case_of(case));
            campaign.run_case(case, &mut report).map(|()| report)
        }
        None => campaign.run(args.calls),
    };
    let report = match run {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cannot build a controller: {e}");
            return ExitCode::from(2);
        }
    };
    if args.case.is_some() {
        for f in &report.findings {
            println!("{:#?}", f.scenario);
        }
    }
    println!(
        "seed {}, {} cases of {CALLS_PER_CASE} calls, {:.0} s",
        args.seed,
        report.cases,
        start.elapsed().as_secs_f64()
    );
    println!();
    print_report(&report);
    if report.total().clean() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
