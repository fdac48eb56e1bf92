//! The ORCA robot policy of CrowdNav: the robot runs the same ORCA query as a human, with no
//! safety space, its own preferred speed as maximum speed, and every human as a neighbour.

use crate::orca::{self, vec2::V2};
use problems::controller::{Action, Controller, Decision, Observation};

/// CrowdNav's ORCA robot policy.
#[derive(Clone, Debug, Default)]
pub struct OrcaPolicy {
    /// Extra radius added to every agent in the query (CrowdNav's `safety_space`, 0).
    pub safety_space: f64,
}

impl OrcaPolicy {
    /// The policy with CrowdNav's settings.
    pub fn new() -> Self {
        OrcaPolicy { safety_space: 0.0 }
    }
}

impl Controller for OrcaPolicy {
    fn name(&self) -> &str {
        "ORCA"
    }

    fn reset(&mut self) {}

    fn act(&mut self, obs: &Observation<'_>) -> Decision {
        let r = &obs.robot;
        let pad = 0.01 + self.safety_space;
        let agent =
            orca::Agent::towards_goal(r.position, r.velocity, r.radius, pad, r.v_pref, obs.goal);
        let others: Vec<orca::Neighbor> = obs
            .humans
            .iter()
            .map(|h| orca::Neighbor {
                position: V2::from_f64(h.position),
                velocity: V2::from_f64(h.velocity),
                radius: (h.radius + pad) as f32,
            })
            .collect();
        let v = orca::new_velocity(&agent, &others, &orca::Params::crowdnav(obs.time_step));
        Decision {
            action: Action::Velocity(v.to_f64()),
            solver_failed: false,
            brake_reason: None,
            solve_time: None,
        }
    }
}
