//! The CrowdNav circle-crossing benchmark in Rust: numpy's legacy generator, CrowdNav's
//! `crowd_sim` environment with ORCA humans (after RVO2), robot models, the ORCA robot policy,
//! episode running, metrics and the table runner behind the `crowdnav` command.
#![warn(missing_docs)]

pub mod env;
pub mod episode;
pub mod geometry;
pub mod metrics;
pub mod orca;
pub mod orca_policy;
pub mod rng;
pub mod robot;
pub mod scenario;
