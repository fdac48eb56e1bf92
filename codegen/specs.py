"""The eight controller specs of docs/controllers.md as CasADi SX expressions.

Everything here follows docs/controllers.md: models, parameter order, costs, bounds, barrier,
safety rows, the canonical NLP ordering and the NLP parameter vector
P = [x_init (nx), p (np), obstacles ((N+1)*M*3)].
"""

import casadi as ca

N = 10  # horizon, every spec
M = 5  # obstacles in the single obstacle group
NO = 3  # obstacle fields: ox, oy, orad
OBSTACLE_FIELDS = ["ox", "oy", "orad"]
HUMAN_RADIUS = 0.3

SPEC_NAMES = [
    "di_dc", "di_dcbf", "di_scmpc", "di_ours",
    "uni_dc", "uni_dcbf", "uni_scmpc", "uni_ours",
]

BASE_PARAMS = {
    "di": ["dt", "gx", "gy", "w_pos", "w_u", "w_term", "r_robot", "v_max", "a_max"],
    "uni": ["dt", "gx", "gy", "w_pos", "w_u", "w_term", "r_robot", "v_min", "v_max", "w_max"],
}
TAIL_PARAMS = {
    "dc": ["margin"],
    "dcbf": ["gamma"],
    "scmpc": ["gamma", "alpha"],
    "ours": ["gamma", "eta", "alpha"],
}
# Defaults of docs/controllers.md; the goal (gx, gy) = (0, 4) is the end of the benchmark path.
DEFAULTS = {
    "dt": 0.2, "gx": 0.0, "gy": 4.0, "w_pos": 1.0, "w_u": 0.1, "w_term": 10.0, "r_robot": 0.3,
    "v_min": 0.0, "v_max": 1.0, "a_max": 1.0, "w_max": 2.0,
    "margin": 0.2, "gamma": 0.1, "eta": 0.3, "alpha": 100.0,
}
GAMMAS = [0.08, 0.10, 0.12]

STAGE_FUNCTIONS = ["dynamics", "stage_cost", "terminal_cost", "state_path", "barrier"]


class Spec:
    """One controller spec: stage functions and the canonical NLP."""

    def __init__(self, name):
        robot, kind = name.split("_")
        self.name = name
        self.robot = robot
        self.kind = kind
        self.nx = 4 if robot == "di" else 3
        self.nu = 2
        self.param_names = BASE_PARAMS[robot] + TAIL_PARAMS[kind]
        self.np = len(self.param_names)
        self.soft = kind in ("scmpc", "ours")
        self.has_gcbf = kind == "ours"
        self.hard = kind in ("dc", "dcbf")
        self.n_slack = N * M if self.soft else 0
        self.n_path = N if robot == "di" else 0  # DI speed limit at k = 1..N
        self.nP = self.nx + self.np + (N + 1) * M * NO

    # ---- parameters ----------------------------------------------------------------------
    def pi(self, name):
        return self.param_names.index(name)

    def default_params(self, gamma=None):
        vals = dict(DEFAULTS)
        if gamma is not None:
            vals["gamma"] = gamma
        return [float(vals[k]) for k in self.param_names]

    # ---- stage functions as expressions ------------------------------------------------------
    def dynamics(self, x, u, p):
        dt = p[self.pi("dt")]
        if self.robot == "di":
            return ca.vertcat(
                x[0] + dt * x[2] + 0.5 * dt * dt * u[0],
                x[1] + dt * x[3] + 0.5 * dt * dt * u[1],
                x[2] + dt * u[0],
                x[3] + dt * u[1],
            )
        return ca.vertcat(
            x[0] + dt * u[0] * ca.cos(x[2]),
            x[1] + dt * u[0] * ca.sin(x[2]),
            x[2] + dt * u[1],
        )

    def stage_cost(self, x, u, p):
        gx, gy = p[self.pi("gx")], p[self.pi("gy")]
        return (p[self.pi("w_pos")] * ((x[0] - gx) ** 2 + (x[1] - gy) ** 2)
                + p[self.pi("w_u")] * (u[0] ** 2 + u[1] ** 2))

    def terminal_cost(self, x, p):
        gx, gy = p[self.pi("gx")], p[self.pi("gy")]
        return p[self.pi("w_term")] * ((x[0] - gx) ** 2 + (x[1] - gy) ** 2)

    def state_path(self, x, p):
        """DI speed limit, one row; None for the unicycle."""
        if self.robot != "di":
            return None
        return p[self.pi("v_max")] ** 2 - x[2] ** 2 - x[3] ** 2

    def barrier(self, x, p, o):
        r = p[self.pi("r_robot")] + o[2]
        if self.kind == "dc":
            r = r + p[self.pi("margin")]
        return ca.sqrt((x[0] - o[0]) ** 2 + (x[1] - o[1]) ** 2) - r

    def input_bounds(self):
        """Per input component: (lower, upper), each {"param": name, "index": i, "scale": s}."""
        def par(name, scale):
            return {"param": name, "index": self.pi(name), "scale": scale}

        if self.robot == "di":
            b = (par("a_max", -1.0), par("a_max", 1.0))
            return [b, b]
        return [
            (par("v_min", 1.0), par("v_max", 1.0)),
            (par("w_max", -1.0), par("w_max", 1.0)),
        ]

    # ---- stage functions as CasADi Functions -----------------------------------------------
    def stage_symbols(self):
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        p = ca.SX.sym("p", self.np)
        o = ca.SX.sym("o", NO)
        return x, u, p, o

    def stage_expr(self, fname, x, u, p, o):
        if fname == "dynamics":
            return self.dynamics(x, u, p)
        if fname == "stage_cost":
            return self.stage_cost(x, u, p)
        if fname == "terminal_cost":
            return self.terminal_cost(x, p)
        if fname == "state_path":
            return self.state_path(x, p)
        if fname == "barrier":
            return self.barrier(x, p, o)
        raise ValueError(fname)

    def stage_function_names(self):
        return [f for f in STAGE_FUNCTIONS if not (f == "state_path" and self.robot != "di")]

    def stage_functions(self):
        """Dict: C name -> casadi.Function, for value, dense Jacobian and dense Hessian."""
        out = {}
        for fname in self.stage_function_names():
            x, u, p, o = self.stage_symbols()
            val = ca.vertcat(self.stage_expr(fname, x, u, p, o))
            nout = val.shape[0]
            w = ca.SX.sym("w", nout)
            xu = ca.vertcat(x, u)
            jac = ca.densify(ca.jacobian(val, xu))
            hess = ca.densify(ca.hessian(ca.dot(w, val), xu)[0])
            base = f"{self.name}_{fname}"
            ins = [x, u, p, o]
            names = ["x", "u", "p", "o"]
            out[base] = ca.Function(base, ins, [val], names, ["value"])
            out[base + "_jac"] = ca.Function(base + "_jac", ins, [jac], names, ["jac"])
            out[base + "_hess"] = ca.Function(
                base + "_hess", ins + [w], [hess], names + ["w"], ["hess"])
        return out

    # ---- the NLP -------------------------------------------------------------------------------
    def nlp_symbols(self):
        return ca.SX.sym("z", self.n), ca.SX.sym("P", self.nP)

    @property
    def n(self):
        return (N + 1) * self.nx + N * self.nu + self.n_slack

    def x_off(self, k):
        return k * (self.nx + self.nu)

    def u_off(self, k):
        return k * (self.nx + self.nu) + self.nx

    @property
    def slack_off(self):
        return (N + 1) * self.nx + N * self.nu

    def build_nlp(self):
        """Returns (z, P, f, g, blocks) for the canonical NLP."""
        nx, nu = self.nx, self.nu
        z, P = self.nlp_symbols()
        x_init = P[0:nx]
        p = P[nx:nx + self.np]
        obs0 = nx + self.np

        def X(k):
            return z[self.x_off(k):self.x_off(k) + nx]

        def U(k):
            return z[self.u_off(k):self.u_off(k) + nu]

        def O(k, i):
            s = obs0 + (k * M + i) * NO
            return P[s:s + NO]

        def zeta(k, i):
            return z[self.slack_off + k * M + i]

        f = 0
        for k in range(N):
            f = f + self.stage_cost(X(k), U(k), p)
        f = f + self.terminal_cost(X(N), p)
        if self.soft:
            f = f + p[self.pi("alpha")] * ca.sum1(z[self.slack_off:])

        rows = []
        blocks = []

        def add_block(name, kind, exprs, **info):
            start = sum(r.shape[0] for r in rows)
            e = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
            rows.append(e)
            blocks.append(dict(name=name, kind=kind, start=start, end=start + e.shape[0], **info))

        add_block("initial_state", "eq", [X(0) - x_init],
                  formula="x_0 - x_init = 0", layout="component")
        add_block("dynamics", "eq", [X(k + 1) - self.dynamics(X(k), U(k), p) for k in range(N)],
                  formula="x_{k+1} - f(x_k, u_k) = 0, k = 0..N-1", layout="stage-major, component")
        path = []
        if self.robot == "di":
            path = [self.state_path(X(k), p) for k in range(1, N + 1)]
        add_block("path", "ineq", path,
                  formula="v_max^2 - vx_k^2 - vy_k^2 >= 0, k = 1..N" if path else "none",
                  layout="stage-major")

        def h(k, i):
            return self.barrier(X(k), p, O(k, i))

        safety = []
        if self.kind == "dc":
            add_block("safety_dc", "ineq", [h(k, i) for k in range(1, N + 1) for i in range(M)],
                      formula="h(x_k, o_k^i) >= 0, k = 1..N", layout="stage-major, obstacle-major")
            safety.append(blocks[-1])
        else:
            g = p[self.pi("gamma")]
            ex = []
            for k in range(N):
                for i in range(M):
                    e = h(k + 1, i) - (1 - g) * h(k, i)
                    if self.soft:
                        e = e + zeta(k, i)
                    ex.append(e)
            if self.soft:
                add_block("safety_soft_dcbf", "ineq", ex,
                          formula="h(x_{k+1}, o_{k+1}^i) - (1-gamma) h(x_k, o_k^i) + zeta_k^i >= 0, "
                                  "k = 0..N-1",
                          layout="stage-major, obstacle-major")
            else:
                add_block("safety_dcbf", "ineq", ex,
                          formula="h(x_{k+1}, o_{k+1}^i) - (1-gamma) h(x_k, o_k^i) >= 0, k = 0..N-1",
                          layout="stage-major, obstacle-major")
            safety.append(blocks[-1])
            if self.has_gcbf:
                eta = p[self.pi("eta")]
                d = 1
                add_block("safety_dgcbf", "ineq",
                          [h(d, i) - (1 - eta) ** d * h(0, i) for i in range(M)],
                          formula="h(x_1, o_1^i) - (1-eta) h(x_0, o_0^i) >= 0 (d = 1)",
                          layout="obstacle-major")
                safety.append(blocks[-1])
        g_all = ca.vertcat(*rows)
        return z, P, f, g_all, blocks

    def variable_bounds(self):
        """Per variable: (lower, upper), each None, {"const": v} or {"param": name, "scale": s}."""
        lb = [None] * self.n
        ub = [None] * self.n
        ib = self.input_bounds()
        for k in range(N):
            for j in range(self.nu):
                lb[self.u_off(k) + j] = ib[j][0]
                ub[self.u_off(k) + j] = ib[j][1]
        for s in range(self.n_slack):
            lb[self.slack_off + s] = {"const": 0.0}
        return lb, ub

    def numeric_bounds(self, p):
        inf = float("inf")
        lb, ub = self.variable_bounds()

        def val(b, default):
            if b is None:
                return default
            if "const" in b:
                return b["const"]
            return b["scale"] * p[self.pi(b["param"])]

        return [val(b, -inf) for b in lb], [val(b, inf) for b in ub]

    def pack_P(self, x_init, p, obstacles):
        flat = [float(v) for stage in obstacles for ob in stage for v in ob]
        assert len(flat) == (N + 1) * M * NO
        return [float(v) for v in x_init] + [float(v) for v in p] + flat


def all_specs():
    return [Spec(s) for s in SPEC_NAMES]
