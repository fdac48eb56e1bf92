//! Optimal Reciprocal Collision Avoidance, one agent's velocity query, after RVO2.
//!
//! This module follows the algorithm of the RVO2 library (version 2.0, Apache License 2.0,
//! copyright University of North Carolina at Chapel Hill; authors Jur van den Berg,
//! Stephen J. Guy, Jamie Snape, Ming C. Lin and Dinesh Manocha), as driven by Python-RVO2 inside
//! CrowdNav: agent neighbours only (no static obstacles), computed in `f32` with RVO2's numeric
//! conventions so that results agree bit for bit:
//!
//! - neighbours are scanned in insertion order and kept when their squared distance is strictly
//!   below the range, sorted by squared distance with earlier agents winning ties, capped at
//!   `max_neighbors` (the range shrinking to the last kept distance once the list is full);
//! - each neighbour contributes the half-plane through `v + 0.5 u` (reciprocal responsibility);
//!   when the two agents already overlap the simulation time step replaces the time horizon;
//! - the velocity is the solution of the incremental linear programs in [`lp`].

pub mod lp;
pub mod vec2;

use lp::{linear_program2, linear_program3, Line};
use vec2::{det, V2};

/// The querying agent of one ORCA step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agent {
    /// Position.
    pub position: V2,
    /// Current velocity.
    pub velocity: V2,
    /// Radius (already including any safety margin).
    pub radius: f32,
    /// Maximum speed.
    pub max_speed: f32,
    /// Preferred velocity.
    pub pref_velocity: V2,
}

impl Agent {
    /// The querying agent as CrowdNav builds it: the environment's f64 state converted per
    /// query, radius padded by `pad`, and the preferred velocity `goal - position`, scaled to unit
    /// length when longer (computed in f64, as CrowdNav does before handing it to RVO2).
    pub fn towards_goal(
        position: [f64; 2],
        velocity: [f64; 2],
        radius: f64,
        pad: f64,
        max_speed: f64,
        goal: [f64; 2],
    ) -> Agent {
        let (dx, dy) = (goal[0] - position[0], goal[1] - position[1]);
        let speed = crate::geometry::norm(dx, dy);
        let pref = if speed > 1.0 {
            [dx / speed, dy / speed]
        } else {
            [dx, dy]
        };
        Agent {
            position: V2::from_f64(position),
            velocity: V2::from_f64(velocity),
            radius: (radius + pad) as f32,
            max_speed: max_speed as f32,
            pref_velocity: V2::from_f64(pref),
        }
    }
}

/// Another agent as the querying agent sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbor {
    /// Position.
    pub position: V2,
    /// Current velocity.
    pub velocity: V2,
    /// Radius (already including any safety margin).
    pub radius: f32,
}

/// Simulator-wide ORCA parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Simulation time step (used when agents overlap).
    pub time_step: f32,
    /// Neighbour search radius.
    pub neighbor_dist: f32,
    /// Maximum number of neighbours considered.
    pub max_neighbors: usize,
    /// Time horizon for agent avoidance.
    pub time_horizon: f32,
}

impl Params {
    /// CrowdNav's settings (neighbour distance 10, 10 neighbours, horizon 5) for a time step.
    pub fn crowdnav(time_step: f64) -> Self {
        Params {
            time_step: time_step as f32,
            neighbor_dist: 10.0,
            max_neighbors: 10,
            time_horizon: 5.0,
        }
    }
}

/// The neighbours `agent` considers, as `(squared distance, index)` in RVO2's order.
pub fn neighbors(agent: &Agent, others: &[Neighbor], params: &Params) -> Vec<(f32, usize)> {
    let mut range_sq = params.neighbor_dist * params.neighbor_dist;
    let mut list: Vec<(f32, usize)> = Vec::with_capacity(others.len().min(params.max_neighbors));
    if params.max_neighbors == 0 {
        return list;
    }
    for (idx, other) in others.iter().enumerate() {
        let dist_sq = (agent.position - other.position).abs_sq();
        if dist_sq < range_sq {
            if list.len() < params.max_neighbors {
                list.push((dist_sq, idx));
            }
            let mut i = list.len() - 1;
            while i != 0 && dist_sq < list[i - 1].0 {
                list[i] = list[i - 1];
                i -= 1;
            }
            list[i] = (dist_sq, idx);
            if list.len() == params.max_neighbors {
                range_sq = list[list.len() - 1].0;
            }
        }
    }
    list
}

/// The ORCA half-plane that `other` imposes on `agent`.
fn orca_line(agent: &Agent, other: &Neighbor, params: &Params) -> Line {
    let inv_time_horizon = 1.0f32 / params.time_horizon;
    let relative_position = other.position - agent.position;
    let relative_velocity = agent.velocity - other.velocity;
    let dist_sq = relative_position.abs_sq();
    let combined_radius = agent.radius + other.radius;
    let combined_radius_sq = combined_radius * combined_radius;

    let direction;
    let u;
    if dist_sq > combined_radius_sq {
        // No collision: w goes from the cutoff centre to the relative velocity.
        let w = relative_velocity - inv_time_horizon * relative_position;
        let w_length_sq = w.abs_sq();
        let dot_product1 = w.dot(relative_position);
        if dot_product1 < 0.0 && dot_product1 * dot_product1 > combined_radius_sq * w_length_sq {
            // Project on the cutoff circle.
            let w_length = w_length_sq.sqrt();
            let unit_w = w / w_length;
            direction = V2::new(unit_w.y, -unit_w.x);
            u = (combined_radius * inv_time_horizon - w_length) * unit_w;
        } else {
            // Project on the nearer leg.
            let leg = (dist_sq - combined_radius_sq).sqrt();
            let rp = relative_position;
            direction = if det(rp, w) > 0.0 {
                V2::new(
                    rp.x * leg - rp.y * combined_radius,
                    rp.x * combined_radius + rp.y * leg,
                ) / dist_sq
            } else {
                -V2::new(
                    rp.x * leg + rp.y * combined_radius,
                    -rp.x * combined_radius + rp.y * leg,
                ) / dist_sq
            };
            let dot_product2 = relative_velocity.dot(direction);
            u = dot_product2 * direction - relative_velocity;
        }
    } else {
        // Already overlapping: project on the cutoff circle of one time step.
        let inv_time_step = 1.0f32 / params.time_step;
        let w = relative_velocity - inv_time_step * relative_position;
        let w_length = w.abs();
        let unit_w = w / w_length;
        direction = V2::new(unit_w.y, -unit_w.x);
        u = (combined_radius * inv_time_step - w_length) * unit_w;
    }
    Line {
        point: agent.velocity + 0.5f32 * u,
        direction,
    }
}

/// The ORCA half-planes of `agent`, one per considered neighbour, in neighbour order.
pub fn orca_lines(agent: &Agent, others: &[Neighbor], params: &Params) -> Vec<Line> {
    neighbors(agent, others, params)
        .into_iter()
        .map(|(_, idx)| orca_line(agent, &others[idx], params))
        .collect()
}

/// One ORCA query: the new velocity of `agent` among `others`.
pub fn new_velocity(agent: &Agent, others: &[Neighbor], params: &Params) -> V2 {
    let lines = orca_lines(agent, others, params);
    let mut result = V2::default();
    let fail = linear_program2(
        &lines,
        agent.max_speed,
        agent.pref_velocity,
        false,
        &mut result,
    );
    if fail < lines.len() {
        linear_program3(&lines, fail, agent.max_speed, &mut result);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agent(x: f32, y: f32) -> Agent {
        Agent {
            position: V2::new(x, y),
            velocity: V2::default(),
            radius: 0.31,
            max_speed: 1.0,
            pref_velocity: V2::new(1.0, 0.0),
        }
    }

    fn other(x: f32, y: f32) -> Neighbor {
        Neighbor {
            position: V2::new(x, y),
            velocity: V2::default(),
            radius: 0.31,
        }
    }

    #[test]
    fn free_agent_takes_its_preferred_velocity() {
        let a = agent(0.0, 0.0);
        let v = new_velocity(&a, &[other(0.0, 5.0)], &Params::crowdnav(0.2));
        assert_eq!(v, V2::new(1.0, 0.0));
    }

    #[test]
    fn neighbours_sorted_with_earlier_first_on_ties() {
        let a = agent(0.0, 0.0);
        let others = [
            other(2.0, 0.0),
            other(1.0, 0.0),
            other(-2.0, 0.0),
            other(20.0, 0.0),
        ];
        let n = neighbors(&a, &others, &Params::crowdnav(0.2));
        let idx: Vec<usize> = n.iter().map(|p| p.1).collect();
        assert_eq!(idx, vec![1, 0, 2]);
    }

    #[test]
    fn head_on_agent_deviates() {
        let a = agent(0.0, 0.0);
        let mut o = other(1.5, 0.0);
        o.velocity = V2::new(-1.0, 0.0);
        let v = new_velocity(&a, &[o], &Params::crowdnav(0.2));
        assert!(v.y.abs() > 1e-3 || v.x < 0.99, "{v:?}");
        assert!(v.abs() <= 1.0 + 1e-6);
    }
}
