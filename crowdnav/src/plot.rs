//! `crowdnav plot`: every controller's trajectory in one case, like the paper's Figs. 3-4,
//! written as SVG and rasterised to PNG.

use crate::cli::{CliError, PlotArgs};
use crate::commands::print_lines;
use crate::env::Env;
use crate::output;
use crate::runs::{plan_case_all, run_case_all};
use crate::svg::{self, Panel, Scene};
use crate::table::Row;

/// The figure's title of a row.
pub fn row_title(row: &Row) -> String {
    match row.gamma {
        Some(g) => format!("{} (gamma {g:.2})", row.controller.name()),
        None => row.controller.name().to_string(),
    }
}

/// The scene of case `case` (radii and goal), from a fresh environment. The drawn square
/// reaches 1.5 m beyond the circle of the robot's start and goal, and at least 5.5 m from
/// the centre (CrowdNav's circle of 4 m, and the square crossing's 10 m).
pub fn scene(env: &Env) -> Scene {
    Scene {
        robot_radius: env.robot.state.radius,
        human_radii: env.humans.iter().map(|h| h.radius).collect(),
        goal: env.goal(),
        time_step: env.config().time_step,
        half_extent: (env.config().scenario.circle_radius + 1.5).max(5.5),
    }
}

/// Runs `crowdnav plot`.
pub fn plot_cmd(a: &PlotArgs) -> Result<(), CliError> {
    if !(a.label_every.is_finite() && a.label_every > 0.0) {
        return Err(CliError::input(format!(
            "--label-every must be positive, got {}",
            a.label_every
        )));
    }
    let plan = plan_case_all(&a.env, a.controllers.as_deref(), a.gamma, a.case)?;
    let (config, case) = (&plan.config, plan.case);
    output::prepare_dir(&a.out).map_err(|e| {
        CliError::input(format!(
            "cannot write to output directory {}: {e}",
            a.out.display()
        ))
    })?;
    let runs = run_case_all(&plan)?;
    let env =
        Env::new(config.env, config.phase, case).map_err(|e| CliError::input(e.to_string()))?;
    let scene = scene(&env);
    let panels: Vec<Panel<'_>> = runs
        .iter()
        .map(|(row, e)| Panel {
            title: row_title(row),
            episode: e,
        })
        .collect();
    let steps = (a.label_every / config.env.time_step).round().max(1.0) as usize;
    let text = svg::trajectories(&scene, &panels, steps);
    let stem = format!("case{case}-{}", a.env.robot.slug());
    let svg_path = a.out.join(format!("{stem}.svg"));
    let png_path = a.out.join(format!("{stem}.png"));
    let png = crate::raster::svg_to_png(&text).map_err(CliError::failure)?;
    output::write_all_atomic(&[
        (svg_path.clone(), text.into_bytes()),
        (png_path.clone(), png),
    ])
    .map_err(|e| CliError::input(format!("cannot write to {}: {e}", a.out.display())))?;
    let mut lines: Vec<String> = runs
        .iter()
        .map(|(row, e)| {
            format!(
                "{:<24} {:<9} {:>6.2} s",
                row_title(row),
                e.outcome.as_str(),
                e.global_time
            )
        })
        .collect();
    lines.push(format!(
        "wrote {} and {}",
        svg_path.display(),
        png_path.display()
    ));
    print_lines(&lines)
}
