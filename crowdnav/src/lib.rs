//! The CrowdNav circle-crossing benchmark in Rust: numpy's legacy generator, CrowdNav's
//! `crowd_sim` environment with ORCA humans (after RVO2), robot models, the ORCA robot policy,
//! episode running, metrics, the table runner and the `crowdnav` command line.
#![warn(missing_docs)]

pub mod animate;
pub mod cli;
pub mod commands;
pub mod controllers;
pub mod env;
pub mod episode;
pub mod geometry;
pub mod metrics;
pub mod orca;
pub mod orca_policy;
pub mod output;
pub mod paired;
pub mod paired_metrics;
pub mod plot;
pub mod raster;
pub mod report;
pub mod rng;
pub mod robot;
pub mod runs;
pub mod scenario;
pub mod settings;
pub mod shard;
pub mod signed_rank;
pub mod stdout;
pub mod svg;
pub mod table;
