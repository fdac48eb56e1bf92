//! The ORCA row over CrowdNav's 500 test cases against the rates measured with CrowdNav +
//! Python-RVO2 (REFERENCE section 1).

use crowdnav::env::{Env, EnvConfig};
use crowdnav::episode::run_episode;
use crowdnav::metrics::Summary;
use crowdnav::orca_policy::OrcaPolicy;
use crowdnav::scenario::Phase;
use rayon::prelude::*;

fn orca_row(time_step: f64, visible: bool) -> Summary {
    let config = EnvConfig {
        time_step,
        robot_visible: visible,
        ..EnvConfig::default()
    };
    let results: Vec<_> = (0..500u32)
        .into_par_iter()
        .map(|case| {
            let mut env = Env::new(config, Phase::Test, case).expect("env");
            run_episode(&mut env, &mut OrcaPolicy::new(), false)
        })
        .collect();
    Summary::of(&results)
}

fn check(time_step: f64, visible: bool, counts: (usize, usize, usize), nav_time: f64) {
    let s = orca_row(time_step, visible);
    assert_eq!(
        (s.successes, s.collisions, s.timeouts),
        counts,
        "dt {time_step} visible {visible}"
    );
    let t = s.nav_time.expect("successes");
    assert!(
        (t - nav_time).abs() < 1e-3,
        "dt {time_step} visible {visible}: T {t}"
    );
}

#[test]
fn invisible_dt_0_2() {
    check(0.2, false, (235, 263, 2), 11.0434);
}

#[test]
fn invisible_dt_0_25() {
    check(0.25, false, (213, 284, 3), 10.8627);
}

#[test]
fn visible_dt_0_2() {
    check(0.2, true, (499, 0, 1), 10.0661);
}

#[test]
fn visible_dt_0_25() {
    check(0.25, true, (500, 0, 0), 10.0185);
}
