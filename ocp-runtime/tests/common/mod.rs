//! Hand-written double-integrator models of `docs/controllers.md` (`di_dc`, `di_dcbf`,
//! `di_scmpc`, `di_ours`), implementing [`OcpModel`] without the macro, plus closed-loop helpers.
#![allow(dead_code)]

use ocp_runtime::{
    Bound, FnInfo, ModelLayout, OcpModel, OcpSolver, Pattern, QpBackend, Safety, SafetyKind,
    Scalar, SlackNorm, SqpSettings, StageArgs, StageFn,
};

pub const N: usize = 10;
pub const M: usize = 5;

// Global parameter indices.
const DT: usize = 0;
const GX: usize = 1;
const GY: usize = 2;
const W_POS: usize = 3;
const W_U: usize = 4;
const W_TERM: usize = 5;
const R_ROBOT: usize = 6;
const V_MAX: usize = 7;
const A_MAX: usize = 8;
const TAIL: usize = 9;

const STATES: &[&str] = &["px", "py", "vx", "vy"];
const INPUTS: &[&str] = &["ax", "ay"];
const FIELDS: &[&str] = &["ox", "oy", "orad"];
const A_BOUNDS: &[Bound] = &[
    Bound {
        index: 0,
        lower: Some(Scalar::Param {
            index: A_MAX,
            scale: -1.0,
        }),
        upper: Some(Scalar::Param {
            index: A_MAX,
            scale: 1.0,
        }),
    },
    Bound {
        index: 1,
        lower: Some(Scalar::Param {
            index: A_MAX,
            scale: -1.0,
        }),
        upper: Some(Scalar::Param {
            index: A_MAX,
            scale: 1.0,
        }),
    },
];
const fn pat(nrows: usize, rows: &'static [usize], cols: &'static [usize]) -> Pattern {
    Pattern {
        nrows,
        ncols: 6,
        rows,
        cols,
    }
}
const EMPTY: Pattern = pat(6, &[], &[]);

static DYN: FnInfo = FnInfo {
    name: "dynamics",
    outputs: 4,
    jacobian: pat(
        4,
        &[0, 1, 0, 2, 1, 3, 0, 2, 1, 3],
        &[0, 1, 2, 2, 3, 3, 4, 4, 5, 5],
    ),
    hessian: EMPTY,
};
static COST: FnInfo = FnInfo {
    name: "stage_cost",
    outputs: 1,
    jacobian: pat(1, &[0, 0, 0, 0], &[0, 1, 4, 5]),
    hessian: pat(6, &[0, 1, 4, 5], &[0, 1, 4, 5]),
};
static TERM: FnInfo = FnInfo {
    name: "terminal_cost",
    outputs: 1,
    jacobian: pat(1, &[0, 0], &[0, 1]),
    hessian: pat(6, &[0, 1], &[0, 1]),
};
static PATH: FnInfo = FnInfo {
    name: "path",
    outputs: 0,
    jacobian: pat(0, &[], &[]),
    hessian: EMPTY,
};
static SPEED: FnInfo = FnInfo {
    name: "speed_limit",
    outputs: 1,
    jacobian: pat(1, &[0, 0], &[2, 3]),
    hessian: pat(6, &[2, 3], &[2, 3]),
};
static BARRIER: FnInfo = FnInfo {
    name: "h",
    outputs: 1,
    jacobian: pat(1, &[0, 0], &[0, 1]),
    hessian: pat(6, &[0, 1, 1], &[0, 0, 1]),
};

/// Which controller of the double-integrator family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Dc,
    Dcbf,
    Scmpc,
    Ours,
}

const GAMMA: Scalar = Scalar::Param {
    index: TAIL,
    scale: 1.0,
};
static DC: ModelLayout = layout_const(
    "DiMpcDc",
    &[
        "dt", "gx", "gy", "w_pos", "w_u", "w_term", "r_robot", "v_max", "a_max", "margin",
    ],
    &[Safety {
        barrier: 0,
        kind: SafetyKind::Distance,
    }],
);
static DCBF: ModelLayout = layout_const(
    "DiMpcDcbf",
    &[
        "dt", "gx", "gy", "w_pos", "w_u", "w_term", "r_robot", "v_max", "a_max", "gamma",
    ],
    &[Safety {
        barrier: 0,
        kind: SafetyKind::Dcbf { gamma: GAMMA },
    }],
);
static SCMPC: ModelLayout = layout_const(
    "DiScmpcCbf",
    &[
        "dt", "gx", "gy", "w_pos", "w_u", "w_term", "r_robot", "v_max", "a_max", "gamma", "alpha",
    ],
    &[Safety {
        barrier: 0,
        kind: SafetyKind::SoftDcbf {
            gamma: GAMMA,
            penalty: Scalar::Param {
                index: TAIL + 1,
                scale: 1.0,
            },
            norm: SlackNorm::L1,
        },
    }],
);
static OURS: ModelLayout = layout_const(
    "DiOurs",
    &[
        "dt", "gx", "gy", "w_pos", "w_u", "w_term", "r_robot", "v_max", "a_max", "gamma", "eta",
        "alpha",
    ],
    &[
        Safety {
            barrier: 0,
            kind: SafetyKind::SoftDcbf {
                gamma: GAMMA,
                penalty: Scalar::Param {
                    index: TAIL + 2,
                    scale: 1.0,
                },
                norm: SlackNorm::L1,
            },
        },
        Safety {
            barrier: 0,
            kind: SafetyKind::Gcbf {
                eta: Scalar::Param {
                    index: TAIL + 1,
                    scale: 1.0,
                },
                degree: 1,
            },
        },
    ],
);

const fn layout_const(
    name: &'static str,
    params: &'static [&'static str],
    safety: &'static [Safety],
) -> ModelLayout {
    ModelLayout {
        name,
        horizon: N,
        states: STATES,
        inputs: INPUTS,
        params,
        stage_params: &[],
        obstacles: M,
        obstacle_fields: FIELDS,
        input_bounds: A_BOUNDS,
        state_bounds: &[],
        barriers: &["h"],
        barrier_degrees: &[1],
        safety,
        path_rows: &[],
        state_path_rows: &["vx * vx + vy * vy <= v_max * v_max"],
    }
}

/// A double-integrator controller of `docs/controllers.md`.
#[derive(Clone, Copy, Debug)]
pub struct Di(pub Kind);

impl OcpModel for Di {
    fn layout(&self) -> &'static ModelLayout {
        match self.0 {
            Kind::Dc => &DC,
            Kind::Dcbf => &DCBF,
            Kind::Scmpc => &SCMPC,
            Kind::Ours => &OURS,
        }
    }

    fn info(&self, f: StageFn) -> &'static FnInfo {
        match f {
            StageFn::Dynamics => &DYN,
            StageFn::StageCost => &COST,
            StageFn::TerminalCost => &TERM,
            StageFn::Path => &PATH,
            StageFn::StatePath => &SPEED,
            StageFn::Barrier(_) => &BARRIER,
        }
    }

    fn value(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]) {
        let (x, u, p) = (a.x, a.u, a.p);
        let dt = p[DT];
        match f {
            StageFn::Dynamics => {
                out[0] = x[0] + dt * x[2] + 0.5 * dt * dt * u[0];
                out[1] = x[1] + dt * x[3] + 0.5 * dt * dt * u[1];
                out[2] = x[2] + dt * u[0];
                out[3] = x[3] + dt * u[1];
            }
            StageFn::StageCost => {
                let (ex, ey) = (x[0] - p[GX], x[1] - p[GY]);
                out[0] = p[W_POS] * (ex * ex + ey * ey) + p[W_U] * (u[0] * u[0] + u[1] * u[1]);
            }
            StageFn::TerminalCost => {
                let (ex, ey) = (x[0] - p[GX], x[1] - p[GY]);
                out[0] = p[W_TERM] * (ex * ex + ey * ey);
            }
            StageFn::Path => {}
            StageFn::StatePath => out[0] = p[V_MAX] * p[V_MAX] - x[2] * x[2] - x[3] * x[3],
            StageFn::Barrier(_) => {
                let (dx, dy) = (x[0] - a.o[0], x[1] - a.o[1]);
                out[0] = (dx * dx + dy * dy).sqrt() - (p[R_ROBOT] + a.o[2] + self.margin(p));
            }
        }
    }

    fn jacobian(&self, f: StageFn, a: &StageArgs<'_>, out: &mut [f64]) {
        let (x, u, p) = (a.x, a.u, a.p);
        let dt = p[DT];
        match f {
            StageFn::Dynamics => {
                out.copy_from_slice(&[
                    1.0,
                    1.0,
                    dt,
                    1.0,
                    dt,
                    1.0,
                    0.5 * dt * dt,
                    dt,
                    0.5 * dt * dt,
                    dt,
                ]);
            }
            StageFn::StageCost => {
                out[0] = 2.0 * p[W_POS] * (x[0] - p[GX]);
                out[1] = 2.0 * p[W_POS] * (x[1] - p[GY]);
                out[2] = 2.0 * p[W_U] * u[0];
                out[3] = 2.0 * p[W_U] * u[1];
            }
            StageFn::TerminalCost => {
                out[0] = 2.0 * p[W_TERM] * (x[0] - p[GX]);
                out[1] = 2.0 * p[W_TERM] * (x[1] - p[GY]);
            }
            StageFn::Path => {}
            StageFn::StatePath => {
                out[0] = -2.0 * x[2];
                out[1] = -2.0 * x[3];
            }
            StageFn::Barrier(_) => {
                let (dx, dy) = (x[0] - a.o[0], x[1] - a.o[1]);
                let r = (dx * dx + dy * dy).sqrt();
                out[0] = dx / r;
                out[1] = dy / r;
            }
        }
    }

    fn hessian(&self, f: StageFn, a: &StageArgs<'_>, w: &[f64], out: &mut [f64]) {
        let p = a.p;
        match f {
            StageFn::Dynamics | StageFn::Path => {}
            StageFn::StageCost => {
                let (cp, cu) = (2.0 * p[W_POS] * w[0], 2.0 * p[W_U] * w[0]);
                out.copy_from_slice(&[cp, cp, cu, cu]);
            }
            StageFn::TerminalCost => {
                let c = 2.0 * p[W_TERM] * w[0];
                out.copy_from_slice(&[c, c]);
            }
            StageFn::StatePath => out.copy_from_slice(&[-2.0 * w[0], -2.0 * w[0]]),
            StageFn::Barrier(_) => {
                let (dx, dy) = (a.x[0] - a.o[0], a.x[1] - a.o[1]);
                let r2 = dx * dx + dy * dy;
                let r3 = r2 * r2.sqrt();
                out[0] = w[0] * dy * dy / r3;
                out[1] = -w[0] * dx * dy / r3;
                out[2] = w[0] * dx * dx / r3;
            }
        }
    }
}

impl Di {
    fn margin(&self, p: &[f64]) -> f64 {
        if self.0 == Kind::Dc {
            p[TAIL]
        } else {
            0.0
        }
    }

    /// Default parameters of `docs/controllers.md` with goal `(gx, gy)`.
    pub fn params(&self, goal: [f64; 2], gamma: f64) -> Vec<f64> {
        let mut p = vec![0.2, goal[0], goal[1], 1.0, 0.1, 10.0, 0.3, 1.0, 1.0];
        match self.0 {
            Kind::Dc => p.push(0.2),
            Kind::Dcbf => p.push(gamma),
            Kind::Scmpc => p.extend([gamma, 100.0]),
            Kind::Ours => p.extend([gamma, 0.3, 100.0]),
        }
        p
    }
}

/// A human moving at constant velocity.
#[derive(Clone, Copy, Debug)]
pub struct Walker {
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    pub radius: f64,
}

/// Five walkers crossing the path from the origin to (6, 0).
pub fn crowd() -> Vec<Walker> {
    let w = |x: f64, y: f64, vx: f64, vy: f64| Walker {
        pos: [x, y],
        vel: [vx, vy],
        radius: 0.3,
    };
    vec![
        w(2.0, 2.0, 0.0, -0.5),
        w(3.5, -2.5, 0.0, 0.6),
        w(5.0, 0.5, -0.4, 0.0),
        w(1.5, -1.0, 0.3, 0.3),
        w(7.0, 2.0, -0.3, -0.3),
    ]
}

/// Predicts every walker over the horizon from time `t` (constant velocity) into the solver.
pub fn set_crowd<Mo: OcpModel, B: QpBackend>(
    s: &mut OcpSolver<Mo, B>,
    crowd: &[Walker],
    t: f64,
    dt: f64,
) {
    for k in 0..=N {
        for (i, w) in crowd.iter().enumerate() {
            let tk = t + k as f64 * dt;
            let o = [w.pos[0] + w.vel[0] * tk, w.pos[1] + w.vel[1] * tk, w.radius];
            s.set_obstacle(k, i, &o).unwrap();
        }
    }
}

/// A robot at 1 m/s with one human 0.9 m right ahead (the hard D-CBF cannot hold) and the
/// other obstacles far off, in a solver of model `kind` with `settings`.
pub fn human_ahead(kind: Kind, settings: SqpSettings) -> OcpSolver<Di> {
    human_ahead_with(kind, settings, &Default::default())
}

/// [`human_ahead`] with the QP backend `B` at the settings `backend`.
pub fn human_ahead_with<B: QpBackend>(
    kind: Kind,
    settings: SqpSettings,
    backend: &B::Settings,
) -> OcpSolver<Di, B> {
    let mut s = OcpSolver::with_backend(Di(kind), settings, backend).unwrap();
    s.set_initial_state(&[0.0, 0.0, 1.0, 0.0]).unwrap();
    s.set_params(&Di(kind).params([6.0, 0.0], 0.1)).unwrap();
    for k in 0..=N {
        for i in 0..M {
            let o = if i == 0 {
                [0.9, 0.0, 0.3]
            } else {
                [-20.0, 10.0 * i as f64, 0.3]
            };
            s.set_obstacle(k, i, &o).unwrap();
        }
    }
    s
}

/// Exact double-integrator step.
pub fn step(x: &[f64], u: &[f64], dt: f64) -> [f64; 4] {
    [
        x[0] + dt * x[2] + 0.5 * dt * dt * u[0],
        x[1] + dt * x[3] + 0.5 * dt * dt * u[1],
        x[2] + dt * u[0],
        x[3] + dt * u[1],
    ]
}
