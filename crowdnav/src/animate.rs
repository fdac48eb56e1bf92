//! `crowdnav animate`: a self-contained HTML page (inline SVG and script, no external files)
//! that replays every controller's episode in one case side by side.

use crate::cli::{AnimateArgs, CliError};
use crate::commands::print_output;
use crate::env::Env;
use crate::output;
use crate::plot::{row_title, scene};
use crate::runs::{plan_case_all, run_case_all};
use crate::svg::{escape, HUMAN_COLORS, ROBOT_COLOR};
use serde::Serialize;
use std::path::Path;

#[derive(Serialize)]
struct PanelData<'a> {
    title: String,
    outcome: &'a str,
    time: f64,
    robot: Vec<[f64; 2]>,
    humans: Vec<Vec<[f64; 2]>>,
}

#[derive(Serialize)]
struct Data<'a> {
    dt: f64,
    goal: [f64; 2],
    robot_radius: f64,
    human_radii: Vec<f64>,
    half: f64,
    human_colors: &'a [&'a str],
    robot_color: &'a str,
    panels: Vec<PanelData<'a>>,
}

const SCRIPT: &str = r#"
const D = JSON.parse(document.getElementById('data').textContent);
const NS = 'http://www.w3.org/2000/svg';
const S = 300, k = S / (2 * D.half);
const X = x => (x + D.half) * k, Y = y => (D.half - y) * k;
const el = (n, a, p) => { const e = document.createElementNS(NS, n); for (const q in a) e.setAttribute(q, a[q]); p.appendChild(e); return e; };
const views = D.panels.map(p => {
  const box = document.createElement('div'); box.className = 'panel';
  box.innerHTML = '<b></b><br><small></small>';
  box.querySelector('b').textContent = p.title;
  box.querySelector('small').textContent = p.outcome + ' at ' + p.time.toFixed(2) + ' s';
  document.getElementById('panels').appendChild(box);
  const svg = el('svg', {width: S, height: S, viewBox: '0 0 ' + S + ' ' + S}, box);
  el('rect', {width: S, height: S, fill: 'white', stroke: 'black'}, svg);
  el('circle', {cx: X(D.goal[0]), cy: Y(D.goal[1]), r: 4, fill: 'red'}, svg);
  const mk = (color, r) => ({
    trail: el('polyline', {fill: 'none', stroke: color, 'stroke-width': 1.2}, svg),
    body: el('circle', {r: r * k, fill: color, 'fill-opacity': 0.5, stroke: color}, svg)});
  return {p, humans: p.humans.map((_, j) => mk(D.human_colors[j % D.human_colors.length], D.human_radii[j])),
          robot: mk(D.robot_color, D.robot_radius)};
});
const steps = Math.max(...D.panels.map(p => p.robot.length));
const slider = document.getElementById('t'); slider.max = steps - 1;
const label = document.getElementById('time');
function place(a, path, i) {
  const j = Math.min(i, path.length - 1);
  a.body.setAttribute('cx', X(path[j][0])); a.body.setAttribute('cy', Y(path[j][1]));
  a.trail.setAttribute('points', path.slice(0, j + 1).map(q => X(q[0]) + ',' + Y(q[1])).join(' '));
}
function draw(i) {
  label.textContent = (i * D.dt).toFixed(2) + ' s';
  for (const v of views) { place(v.robot, v.p.robot, i); v.humans.forEach((h, j) => place(h, v.p.humans[j], i)); }
}
let timer = null;
document.getElementById('play').onclick = () => {
  if (timer) { clearInterval(timer); timer = null; return; }
  if (+slider.value >= steps - 1) slider.value = 0;
  timer = setInterval(() => {
    if (+slider.value >= steps - 1) { clearInterval(timer); timer = null; return; }
    slider.value = +slider.value + 1; draw(+slider.value);
  }, 1000 * D.dt);
};
slider.oninput = () => draw(+slider.value);
draw(0);
"#;

/// The HTML page for the recorded episodes.
pub fn page(title: &str, data_json: &str) -> String {
    // A JSON string cannot contain a raw "</" once escaped this way, so the script tag holds.
    let data = data_json.replace("</", "<\\/");
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{t}</title>\n<style>body{{font-family:sans-serif}} .panel{{display:inline-block;margin:6px;text-align:center;vertical-align:top}}</style></head>\n<body><h3>{t}</h3>\n<button id=\"play\">play / pause</button> <input id=\"t\" type=\"range\" min=\"0\" value=\"0\" style=\"width:400px\"> <span id=\"time\"></span>\n<div id=\"panels\"></div>\n<script type=\"application/json\" id=\"data\">{data}</script>\n<script>{SCRIPT}</script>\n</body></html>\n",
        t = escape(title)
    )
}

/// Runs `crowdnav animate`.
pub fn animate_cmd(a: &AnimateArgs) -> Result<(), CliError> {
    let plan = plan_case_all(&a.env, a.controllers.as_deref(), a.gamma, a.case)?;
    let (config, case) = (&plan.config, plan.case);
    let out = a.out.clone().unwrap_or_else(|| {
        Path::new("results")
            .join("animations")
            .join(format!("case{case}-{}.html", a.env.robot.slug()))
    });
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => Path::new(".").to_path_buf(),
    };
    output::prepare_dir(&dir).map_err(|e| {
        CliError::input(format!(
            "cannot write to output directory {}: {e}",
            dir.display()
        ))
    })?;
    let runs = run_case_all(&plan)?;
    let env =
        Env::new(config.env, config.phase, case).map_err(|e| CliError::input(e.to_string()))?;
    let sc = scene(&env);
    let panels = runs
        .iter()
        .map(|(row, e)| PanelData {
            title: row_title(row),
            outcome: e.outcome.as_str(),
            time: e.global_time,
            robot: e
                .trajectory
                .iter()
                .map(|t| [t.robot[0], t.robot[1]])
                .collect(),
            humans: (0..sc.human_radii.len())
                .map(|j| {
                    e.trajectory
                        .iter()
                        .map(|t| [t.humans[j][0], t.humans[j][1]])
                        .collect()
                })
                .collect(),
        })
        .collect();
    let data = Data {
        dt: sc.time_step,
        goal: sc.goal,
        robot_radius: sc.robot_radius,
        human_radii: sc.human_radii.clone(),
        half: sc.half_extent,
        human_colors: &HUMAN_COLORS,
        robot_color: ROBOT_COLOR,
        panels,
    };
    let json = serde_json::to_string(&data).map_err(|e| CliError::failure(e.to_string()))?;
    let title = format!(
        "CrowdNav case {case}, {:?}, time step {}",
        config.robot, config.env.time_step
    );
    output::write_all_atomic(&[(out.clone(), page(&title, &json).into_bytes())])
        .map_err(|e| CliError::input(format!("cannot write {}: {e}", out.display())))?;
    print_output(&format!("wrote {}\n", out.display()))
}
