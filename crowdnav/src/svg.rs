//! Drawing trajectories as SVG, in the style of CrowdNav's trajectory figures: one panel per
//! controller, each agent's path as a line and its circle at labelled times.

use crate::episode::EpisodeResult;
use std::fmt::Write;

/// Colours of the humans (cycled), then the robot's.
pub const HUMAN_COLORS: [&str; 10] = [
    "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
    "#17becf", "#ff7f0e",
];
/// The robot's colour.
pub const ROBOT_COLOR: &str = "#f0b400";

/// What every panel of a figure shares.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Robot radius (m).
    pub robot_radius: f64,
    /// Human radii (m).
    pub human_radii: Vec<f64>,
    /// Robot goal.
    pub goal: [f64; 2],
    /// Time step (s).
    pub time_step: f64,
    /// Half the side of the square drawn (m).
    pub half_extent: f64,
}

/// One panel: a title and an episode with its trajectory.
pub struct Panel<'a> {
    /// Title (controller and gamma).
    pub title: String,
    /// The recorded episode.
    pub episode: &'a EpisodeResult,
}

/// Pixels per panel side.
pub const PANEL_PX: f64 = 360.0;
const TITLE_PX: f64 = 40.0;

/// Maps world coordinates into a panel whose top-left corner is `(x0, y0)`.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    x0: f64,
    y0: f64,
    scale: f64,
    half: f64,
}

impl Frame {
    /// The frame of panel `index`.
    pub fn new(index: usize, half_extent: f64) -> Frame {
        Frame {
            x0: index as f64 * PANEL_PX,
            y0: TITLE_PX,
            scale: PANEL_PX / (2.0 * half_extent),
            half: half_extent,
        }
    }

    /// Screen x of world x.
    pub fn x(&self, x: f64) -> f64 {
        self.x0 + (x + self.half) * self.scale
    }

    /// Screen y of world y (y up).
    pub fn y(&self, y: f64) -> f64 {
        self.y0 + (self.half - y) * self.scale
    }

    /// Screen length of a world length.
    pub fn len(&self, l: f64) -> f64 {
        l * self.scale
    }
}

/// The panel layout's total size in pixels.
pub fn size(panels: usize) -> (f64, f64) {
    (PANEL_PX * panels.max(1) as f64, PANEL_PX + TITLE_PX)
}

fn polyline(
    s: &mut String,
    f: &Frame,
    pts: impl Iterator<Item = [f64; 2]>,
    color: &str,
    width: f64,
) {
    let d: Vec<String> = pts
        .map(|p| format!("{:.1},{:.1}", f.x(p[0]), f.y(p[1])))
        .collect();
    let _ = writeln!(
        s,
        r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="{width}"/>"#,
        d.join(" ")
    );
}

/// An agent's circle; its opacity and stroke width come from the group of [`CIRCLE_STYLE`].
fn circle(s: &mut String, f: &Frame, p: [f64; 2], r: f64, color: &str) {
    let _ = writeln!(
        s,
        r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="{color}" stroke="{color}"/>"#,
        f.x(p[0]),
        f.y(p[1]),
        f.len(r)
    );
}

/// A time label centred on `p`; its font comes from the group of [`LABEL_STYLE`].
fn label(s: &mut String, f: &Frame, p: [f64; 2], text: &str) {
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" dominant-baseline="central">{text}</text>"#,
        f.x(p[0]),
        f.y(p[1])
    );
}

/// The group around a panel's circles.
const CIRCLE_STYLE: &str = r#"<g fill-opacity="0.35" stroke-width="1">"#;
/// The group around a panel's time labels, drawn over every circle.
const LABEL_STYLE: &str =
    r#"<g font-size="9" text-anchor="middle" font-family="DejaVu Sans, sans-serif">"#;

/// A star marking the goal.
pub fn star(s: &mut String, f: &Frame, p: [f64; 2]) {
    let (cx, cy) = (f.x(p[0]), f.y(p[1]));
    let mut pts = Vec::new();
    for i in 0..10 {
        let r = if i % 2 == 0 { 9.0 } else { 4.0 };
        let a = std::f64::consts::PI * (i as f64) / 5.0 - std::f64::consts::FRAC_PI_2;
        pts.push(format!("{:.2},{:.2}", cx + r * a.cos(), cy + r * a.sin()));
    }
    let _ = writeln!(s, r#"<polygon points="{}" fill="red"/>"#, pts.join(" "));
}

/// Escapes text for XML.
pub fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The static trajectory figure; circles are drawn every `label_steps` steps and at the end.
pub fn trajectories(scene: &Scene, panels: &[Panel<'_>], label_steps: usize) -> String {
    let (w, h) = size(panels.len());
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let every = label_steps.max(1);
    for (i, panel) in panels.iter().enumerate() {
        let f = Frame::new(i, scene.half_extent);
        let traj = &panel.episode.trajectory;
        let _ = writeln!(
            s,
            r#"<rect x="{:.1}" y="{TITLE_PX}" width="{PANEL_PX}" height="{PANEL_PX}" fill="none" stroke="black"/>"#,
            f.x0
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="16" font-size="14" text-anchor="middle" font-family="DejaVu Sans, sans-serif">{}</text>"#,
            f.x0 + PANEL_PX / 2.0,
            escape(&panel.title)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="32" font-size="11" text-anchor="middle" font-family="DejaVu Sans, sans-serif">{} at {:.2} s</text>"#,
            f.x0 + PANEL_PX / 2.0,
            panel.episode.outcome.as_str(),
            panel.episode.global_time
        );
        let nh = traj.first().map_or(0, |t| t.humans.len());
        for j in 0..nh {
            let color = HUMAN_COLORS[j % HUMAN_COLORS.len()];
            polyline(
                &mut s,
                &f,
                traj.iter().map(|t| [t.humans[j][0], t.humans[j][1]]),
                color,
                1.5,
            );
        }
        polyline(
            &mut s,
            &f,
            traj.iter().map(|t| [t.robot[0], t.robot[1]]),
            ROBOT_COLOR,
            3.0,
        );
        let last = traj.len().saturating_sub(1);
        let (mut circles, mut labels) = (String::new(), String::new());
        for (k, snap) in traj.iter().enumerate() {
            // Periodic labels, and the final state; a periodic label too close to the final
            // one gives way to it so that the circles do not pile up.
            let periodic = k % every == 0 && (k == 0 || last - k >= every.div_ceil(2));
            if !periodic && k != last {
                continue;
            }
            let text = format!("{:.1}", k as f64 * scene.time_step);
            for (j, hs) in snap.humans.iter().enumerate() {
                let r = scene.human_radii.get(j).copied().unwrap_or(0.3);
                let color = HUMAN_COLORS[j % HUMAN_COLORS.len()];
                circle(&mut circles, &f, [hs[0], hs[1]], r, color);
                label(&mut labels, &f, [hs[0], hs[1]], &text);
            }
            let rp = [snap.robot[0], snap.robot[1]];
            circle(&mut circles, &f, rp, scene.robot_radius, ROBOT_COLOR);
            label(&mut labels, &f, rp, &text);
        }
        for (style, items) in [(CIRCLE_STYLE, circles), (LABEL_STYLE, labels)] {
            let _ = write!(s, "{style}\n{items}</g>\n");
        }
        star(&mut s, &f, scene.goal);
    }
    s.push_str("</svg>\n");
    s
}
