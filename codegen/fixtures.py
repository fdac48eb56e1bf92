"""IPOPT fixtures of a model: sampled instances, solved and checked, written one per line."""

import json

import casadi as ca
import numpy as np

IPOPT_OPTIONS = {
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.acceptable_iter": 0,
    "ipopt.max_iter": 3000,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "record_time": True,
}
INFEASIBLE = "Infeasible_Problem_Detected"
# Bounds on a successful solution's constraint violation and KKT stationarity.
MAX_VIOLATION = 1e-7
MAX_STATIONARITY = 1e-6


def initial_guess(nlp, x_init):
    """`x_k = x_init` for every k, `u = 0`, `zeta = 0`."""
    L = nlp.L
    z0 = np.zeros(L.n)
    for k in range(L.N + 1):
        z0[L.x_off(k):L.x_off(k) + L.nx] = x_init
    return z0


class Solver:
    """IPOPT on a model's NLP, with the functions that judge its answer."""

    def __init__(self, nlp, extra_options=None):
        self.nlp = nlp
        z, P, f, g = nlp.z, nlp.P, nlp.objective(), nlp.g
        opts = dict(IPOPT_OPTIONS)
        opts.update(extra_options or {})
        self.solver = ca.nlpsol(nlp.L.name, "ipopt", {"x": z, "p": P, "f": f, "g": g}, opts)
        kinds = nlp.kinds()
        self.eq = np.array([k == "eq" for k in kinds], dtype=bool)
        self.lbg = np.zeros(nlp.m)
        self.ubg = np.where(self.eq, 0.0, np.inf)
        self.g_fun = ca.Function("g", [z, P], [g])
        self.grad_f = ca.Function("gf", [z, P], [ca.gradient(f, z)])
        self.jac_g = ca.Function("jg", [z, P], [ca.jacobian(g, z)])

    def pack(self, inst):
        return self.nlp.pack(inst["x_init"], inst["p"], inst["s"], inst["obstacles"])

    def solve(self, inst, z0=None, lam_g0=None, lam_x0=None):
        P = self.pack(inst)
        lbx, ubx = self.nlp.numeric_bounds(inst["p"])
        if z0 is None:
            z0 = initial_guess(self.nlp, inst["x_init"])
        args = dict(x0=z0, p=P, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        sol = self.solver(**args)
        return P, (lbx, ubx), sol, self.solver.stats()

    def violation(self, z, P, lbx, ubx):
        g = np.array(self.g_fun(z, P).full()).ravel()
        parts = [np.abs(g[self.eq]), -g[~self.eq], np.array(lbx) - z, z - np.array(ubx)]
        return max([0.0] + [float(np.max(a)) for a in parts if a.size])

    def stationarity(self, z, P, lam_g, lam_x):
        r = (np.array(self.grad_f(z, P).full()).ravel()
             + np.array(self.jac_g(z, P).full()).T @ lam_g + lam_x)
        return float(np.max(np.abs(r)))


def run_instance(solver, inst):
    L = solver.nlp.L
    P, (lbx, ubx), sol, st = solver.solve(inst)
    z = np.array(sol["x"].full()).ravel()
    out = dict(inst)
    out["status"] = st["return_status"]
    out["success"] = bool(st["success"])
    out["iter_count"] = int(st["iter_count"])
    out["t_wall_total"] = float(st["t_wall_total"])
    out["max_violation"] = solver.violation(z, P, lbx, ubx)
    if out["success"]:
        lam_g = np.array(sol["lam_g"].full()).ravel()
        lam_x = np.array(sol["lam_x"].full()).ravel()
        out["z"] = z.tolist()
        out["u"] = [z[L.u_off(k):L.u_off(k) + L.nu].tolist() for k in range(L.N)]
        out["x"] = [z[L.x_off(k):L.x_off(k) + L.nx].tolist() for k in range(L.N + 1)]
        out["zeta"] = z[L.slack_offset:].tolist()
        out["objective"] = float(sol["f"])
        out["lam_g"] = lam_g.tolist()
        out["lam_x"] = lam_x.tolist()
        out["kkt_stationarity"] = solver.stationarity(z, P, lam_g, lam_x)
    else:
        for k in ("z", "u", "x", "zeta", "objective", "lam_g", "lam_x", "kkt_stationarity"):
            out[k] = None
    return out


def build(sampler, nlp, top_up=None):
    """The instances of the model file's `classes`, then its `top_up`: up to `inside` starts
    inside an obstacle (kept only when IPOPT finds them infeasible), `collision` instances until
    `infeasible_share` of all are infeasible, and `near` / `open` ones until `solved` are
    solved (each top-up at most 200 instances)."""
    solver = Solver(nlp)
    insts = [run_instance(solver, sampler.sample(c)) for c in sampler.plan()]
    if top_up:
        kept = 0
        for _ in range(30):
            if kept >= int(top_up.get("inside", 0)):
                break
            r = run_instance(solver, sampler.sample("inside"))
            if r["status"] == INFEASIBLE:
                insts.append(r)
                kept += 1
        share = float(top_up.get("infeasible_share", 0.0))
        extra = 0
        while sum(r["status"] == INFEASIBLE for r in insts) < share * len(insts) and extra < 200:
            insts.append(run_instance(solver, sampler.sample("collision")))
            extra += 1
        extra = 0
        while sum(r["success"] for r in insts) < int(top_up.get("solved", 0)) and extra < 200:
            insts.append(run_instance(solver, sampler.sample("open" if extra % 2 else "near")))
            extra += 1
    for i, r in enumerate(insts):
        r["id"] = i
    return insts


def check(name, insts):
    """Every solved instance is feasible and stationary; only `inside` starts violate a
    barrier."""
    for r in insts:
        if r["success"]:
            if r["max_violation"] > MAX_VIOLATION:
                raise RuntimeError(f"{name} #{r['id']}: violation {r['max_violation']}")
            if r["kkt_stationarity"] > MAX_STATIONARITY:
                raise RuntimeError(f"{name} #{r['id']}: stationarity {r['kkt_stationarity']}")
        if r["category"] != "inside" and r["h0_min"] is not None and r["h0_min"] < 0:
            raise RuntimeError(f"{name} #{r['id']}: starts inside an obstacle")


def summarize(insts):
    def count(key):
        out = {}
        for r in insts:
            out[r[key]] = out.get(r[key], 0) + 1
        return out

    t = [r["t_wall_total"] for r in insts]
    solved = [r for r in insts if r["success"]]
    return {
        "total": len(insts),
        "success": len(solved),
        "status": count("status"),
        "category": count("category"),
        "t_wall_total_median_all": float(np.median(t)),
        "t_wall_total_median_success":
            float(np.median([r["t_wall_total"] for r in solved])) if solved else None,
        "iter_count_median_success":
            float(np.median([r["iter_count"] for r in solved])) if solved else None,
    }


KEY_ORDER = ["id", "category", "x_init", "p", "p_named", "s", "obstacles", "status", "success",
             "iter_count", "t_wall_total", "max_violation", "h0_min", "kkt_stationarity",
             "objective", "z", "u", "x", "zeta", "lam_g", "lam_x"]


def write(path, name, sampler, nlp, insts):
    """Writes the fixture file (a header, then one instance per line); returns its size."""
    L = nlp.L
    header = {
        "model": name,
        "nx": L.nx, "nu": L.nu, "np": L.np, "ns": L.ns, "no": L.no, "N": L.N, "M": L.M,
        "n": L.n, "m": nlp.m, "nP": L.nP,
        "param_names": sampler.param_names,
        "seed": sampler.seed,
        "ipopt_options": {k.replace("ipopt.", ""): v for k, v in IPOPT_OPTIONS.items()},
        "initial_guess": "x_k = x_init for k = 0..N, u_k = 0, zeta = 0",
        "conventions": {
            "z": "canonical order [x_0, u_0, ..., x_{N-1}, u_{N-1}, x_N, zeta]",
            "s": "(N+1) x ns stage parameters",
            "obstacles": "(N+1) x M x no, position fields o_k = o_0 + k*dt*v",
            "lam_g": "CasADi: grad f + jac_g^T lam_g + lam_x = 0; lam_g <= 0 at active c >= 0 "
                     "rows, free sign on equality rows",
            "lam_x": "CasADi: lam_x <= 0 at an active lower bound, >= 0 at an active upper bound",
            "max_violation": "max over |eq rows|, max(0, -ineq rows), bound violations, at "
                             "IPOPT's returned point",
            "h0_min": "the smallest barrier value over the obstacles at the initial state "
                      "(null without obstacles)",
            "t_wall_total": "IPOPT's t_wall_total in seconds (machine dependent, not "
                            "reproducible)",
        },
        "summary": summarize(insts),
    }
    lines = [json.dumps({k: r[k] for k in KEY_ORDER}, separators=(",", ":")) for r in insts]
    head = json.dumps(header, indent=1)
    text = head[:-1] + ',\n "instances": [\n' + ",\n".join(lines) + "\n]}\n"
    json.loads(text)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return len(text)
