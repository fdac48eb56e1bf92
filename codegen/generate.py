"""Generates the C code, the manifest and the IPOPT fixtures of codegen/.

    python codegen/generate.py                 # everything (what regenerate.sh runs)
    python codegen/generate.py --no-fixtures   # C code, manifest and the C self-check only
    python codegen/generate.py --specs di_ours uni_dc   # fixtures for some specs only

Outputs (relative to codegen/):
    generated/<spec>.c, generated/<spec>.h   one translation unit per spec
    generated/manifest.json                  sizes, index ranges, bounds, C function table
    fixtures/<spec>.json                     sampled instances solved with IPOPT
"""

import os

# Single-threaded linear algebra: set before casadi (and its BLAS) is loaded.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import ctypes
import json
import math
import shutil
import subprocess
import sys
import tempfile
import zlib

import casadi as ca
import numpy as np

import specs as S
from specs import M, N, NO

HERE = os.path.dirname(os.path.abspath(__file__))
GEN_DIR = os.path.join(HERE, "generated")
FIX_DIR = os.path.join(HERE, "fixtures")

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

CFLAGS = ["-O2", "-std=c99"]


def log(*a):
    print(*a, flush=True)


# ------------------------------------------------------------------------------------------
# C code
# ------------------------------------------------------------------------------------------

def nlp_functions(spec):
    z, P, f, g, blocks = spec.build_nlp()
    pre = spec.name
    fns = {
        pre + "_nlp_f": ca.Function(pre + "_nlp_f", [z, P], [f], ["z", "P"], ["f"]),
        pre + "_nlp_grad_f": ca.Function(pre + "_nlp_grad_f", [z, P],
                                         [ca.densify(ca.gradient(f, z))], ["z", "P"], ["grad_f"]),
        pre + "_nlp_g": ca.Function(pre + "_nlp_g", [z, P], [ca.densify(g)], ["z", "P"], ["g"]),
        pre + "_nlp_jac_g": ca.Function(pre + "_nlp_jac_g", [z, P],
                                        [ca.densify(ca.jacobian(g, z))], ["z", "P"], ["jac_g"]),
    }
    return fns, blocks, (z, P, f, g)


def all_functions(spec):
    fns = spec.stage_functions()
    nfns, blocks, nlp = nlp_functions(spec)
    fns.update(nfns)
    return fns, blocks, nlp


def function_entry(F):
    return {
        "name": F.name(),
        "inputs": [{"name": F.name_in(i), "size": int(F.size1_in(i))} for i in range(F.n_in())],
        "output": {"name": F.name_out(0), "shape": [int(F.size1_out(0)), int(F.size2_out(0))],
                   "dense": bool(F.sparsity_out(0).is_dense()), "order": "column-major"},
    }


def generate_c(spec, fns):
    cg = ca.CodeGenerator(spec.name + ".c", {"with_header": True})
    for F in fns.values():
        cg.add(F)
    cg.generate(GEN_DIR + os.sep)


def manifest_entry(spec, fns, blocks):
    m = blocks[-1]["end"]
    lb, ub = spec.variable_bounds()
    var_blocks = []
    for k in range(N + 1):
        var_blocks.append({"name": f"x_{k}", "start": spec.x_off(k), "end": spec.x_off(k) + spec.nx})
        if k < N:
            var_blocks.append({"name": f"u_{k}", "start": spec.u_off(k),
                               "end": spec.u_off(k) + spec.nu})
    if spec.soft:
        var_blocks.append({"name": "zeta", "start": spec.slack_off, "end": spec.n,
                           "layout": "zeta_k^i at offset k*M + i"})
    stage = {}
    for fname in S.STAGE_FUNCTIONS:
        base = f"{spec.name}_{fname}"
        if base not in fns:
            stage[fname] = None
            continue
        stage[fname] = {
            "value": function_entry(fns[base]),
            "jac": function_entry(fns[base + "_jac"]),
            "hess": function_entry(fns[base + "_hess"]),
        }
    stage["path"] = None
    nlp = {k: function_entry(fns[f"{spec.name}_nlp_{k}"]) for k in ("f", "grad_f", "g", "jac_g")}
    safety = [dict(b) for b in blocks if b["name"].startswith("safety_")]
    for b in safety:
        b["rows"] = [b["start"], b["end"]]
    return {
        "robot": spec.robot,
        "kind": spec.kind,
        "nx": spec.nx,
        "nu": spec.nu,
        "np": spec.np,
        "param_names": spec.param_names,
        "param_defaults": {k: v for k, v in zip(spec.param_names, spec.default_params())},
        "horizon": N,
        "M": M,
        "obstacle_fields": S.OBSTACLE_FIELDS,
        "n": spec.n,
        "m": m,
        "nP": spec.nP,
        "P_layout": {
            "x_init": [0, spec.nx],
            "p": [spec.nx, spec.nx + spec.np],
            "obstacles": [spec.nx + spec.np, spec.nP],
            "obstacle_index": "nx + np + (k*M + i)*3 + j, k = 0..N, i = 0..M-1, j in (ox, oy, orad)",
        },
        "variables": var_blocks,
        "n_slack": spec.n_slack,
        "slack_offset": spec.slack_off if spec.soft else None,
        "variable_bounds": {
            "lower": lb,
            "upper": ub,
            "encoding": "null = none; {const: v}; {param: name, index: i, scale: s} = s * p[i]",
        },
        "constraints": {
            "blocks": blocks,
            "eq_rows": [0, blocks[1]["end"]],
            "path_rows": [blocks[2]["start"], blocks[2]["end"]],
            "safety": safety,
            "kinds": ["eq" if b["kind"] == "eq" else "ineq"
                      for b in blocks for _ in range(b["end"] - b["start"])],
            "ineq_sense": "c(z) >= 0",
        },
        "functions": {"stage": stage, "nlp": nlp},
        "c_file": f"{spec.name}.c",
        "h_file": f"{spec.name}.h",
    }


# ------------------------------------------------------------------------------------------
# C self-check: compile, look for duplicate symbols, compare against CasADi
# ------------------------------------------------------------------------------------------

def compile_check(spec_list, tmp):
    warnings = {}
    objs = []
    for spec in spec_list:
        src = os.path.join(GEN_DIR, spec.name + ".c")
        obj = os.path.join(tmp, spec.name + ".o")
        r = subprocess.run(["gcc", "-c", *CFLAGS, "-Wall", "-fPIC", src, "-o", obj],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"gcc failed on {src}:\n{r.stderr}")
        warnings[spec.name] = r.stderr.count("warning:")
        objs.append(obj)
    # Duplicate non-static symbols across the translation units.
    seen = {}
    for obj in objs:
        out = subprocess.run(["nm", "-g", "--defined-only", obj], capture_output=True,
                             text=True, check=True).stdout
        for line in out.splitlines():
            sym = line.split()[-1]
            if sym in seen:
                raise RuntimeError(f"duplicate symbol {sym} in {obj} and {seen[sym]}")
            seen[sym] = obj
    so = os.path.join(tmp, "libcodegen.so")
    subprocess.run(["gcc", "-shared", *objs, "-o", so, "-lm"], check=True)
    return so, warnings, len(seen)


class CFunction:
    def __init__(self, lib, name):
        self.f = getattr(lib, name)
        self.f.restype = ctypes.c_int
        wk = getattr(lib, name + "_work")
        wk.restype = ctypes.c_int
        sz = [ctypes.c_longlong() for _ in range(4)]
        wk(*[ctypes.byref(s) for s in sz])
        self.sz = [s.value for s in sz]
        nin = getattr(lib, name + "_n_in")
        nin.restype = ctypes.c_longlong
        nout = getattr(lib, name + "_n_out")
        nout.restype = ctypes.c_longlong
        self.n_in, self.n_out = nin(), nout()
        spo = getattr(lib, name + "_sparsity_out")
        spo.restype = ctypes.POINTER(ctypes.c_longlong)
        sp = spo(0)
        self.out_rows, self.out_cols = sp[0], sp[1]
        self.out_dense_compact = sp[2] == 1

    def __call__(self, *inputs):
        arrs = [np.ascontiguousarray(a, dtype=np.float64) for a in inputs]
        arg = (ctypes.POINTER(ctypes.c_double) * max(self.sz[0], 1))()
        for i, a in enumerate(arrs):
            arg[i] = a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        out = np.zeros(self.out_rows * self.out_cols)
        res = (ctypes.POINTER(ctypes.c_double) * max(self.sz[1], 1))()
        res[0] = out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        iw = (ctypes.c_longlong * max(self.sz[2], 1))()
        w = (ctypes.c_double * max(self.sz[3], 1))()
        rc = self.f(arg, res, iw, w, 0)
        if rc != 0:
            raise RuntimeError("C function returned %d" % rc)
        return out.reshape((self.out_rows, self.out_cols), order="F")


def random_stage_point(spec, rng):
    x = rng.uniform(-2, 2, spec.nx)
    u = rng.uniform(-1, 1, spec.nu)
    p = np.array(spec.default_params()) * rng.uniform(0.8, 1.2, spec.np)
    o = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), 0.3])
    return x, u, p, o


def c_self_check(spec_list, so):
    lib = ctypes.CDLL(so)
    rng = np.random.default_rng(7)
    worst = 0.0
    count = 0
    for spec in spec_list:
        fns, _, _ = all_functions(spec)
        for name, F in fns.items():
            cf = CFunction(lib, name)
            assert cf.out_dense_compact, name
            assert (cf.out_rows, cf.out_cols) == F.size_out(0), name
            for _ in range(4):
                if "_nlp_" in name:
                    z = rng.uniform(-1.5, 1.5, spec.n)
                    inputs = [z, rng.uniform(-1.5, 1.5, spec.nP)]
                    # keep the parameters physical: defaults with noise
                    inputs[1][spec.nx:spec.nx + spec.np] = spec.default_params()
                else:
                    inputs = list(random_stage_point(spec, rng))
                    if F.n_in() == 5:
                        inputs.append(rng.uniform(-1, 1, F.size1_in(4)))
                ref = np.array(F(*inputs).full())
                got = cf(*inputs)
                err = np.max(np.abs(ref - got) / (1 + np.abs(ref))) if ref.size else 0.0
                worst = max(worst, err)
                if err > 1e-12:
                    raise RuntimeError(f"C/CasADi mismatch in {name}: {err}")
                count += 1
    return worst, count


# ------------------------------------------------------------------------------------------
# Fixtures
# ------------------------------------------------------------------------------------------

WORLD = 5.0  # the world is [-5, 5] x [-5, 5]


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


class Sampler:
    """Seeded instance sampler for one spec."""

    def __init__(self, spec):
        self.spec = spec
        self.seed = zlib.crc32(spec.name.encode()) & 0x7FFFFFFF
        self.rng = np.random.default_rng(self.seed)
        self.r_robot = S.DEFAULTS["r_robot"]
        self.contact = self.r_robot + S.HUMAN_RADIUS  # centre distance at h = 0

    def robot(self, fast=False):
        rng, sp = self.rng, self.spec
        px = rng.uniform(-0.6, 0.6)
        py = rng.uniform(-4.0, 3.0)
        goal_dir = math.atan2(S.DEFAULTS["gy"] - py, S.DEFAULTS["gx"] - px)
        if sp.robot == "di":
            ang = goal_dir + rng.uniform(-0.6, 0.6)
            speed = rng.uniform(0.5, 1.0) if fast else rng.uniform(0.0, 1.0)
            speed = min(speed, S.DEFAULTS["v_max"])
            x = [px, py, speed * math.cos(ang), speed * math.sin(ang)]
            heading = ang
        else:
            heading = wrap(goal_dir + rng.uniform(-0.5, 0.5))
            x = [px, py, heading]
        return x, heading

    def place(self, rp, dmin, dmax, ang=None, ang_spread=math.pi):
        rng = self.rng
        for _ in range(1000):
            a = (ang if ang is not None else 0.0) + rng.uniform(-ang_spread, ang_spread)
            d = rng.uniform(dmin, dmax)
            q = [rp[0] + d * math.cos(a), rp[1] + d * math.sin(a)]
            if abs(q[0]) <= WORLD and abs(q[1]) <= WORLD:
                return q
        raise RuntimeError("could not place a human")

    def velocity(self, pos, rp, toward):
        rng = self.rng
        if toward:
            a = math.atan2(rp[1] - pos[1], rp[0] - pos[0]) + rng.uniform(-0.3, 0.3)
            s = rng.uniform(0.5, 1.0)
        else:
            a = rng.uniform(-math.pi, math.pi)
            s = rng.uniform(0.0, 1.0)
        return [s * math.cos(a), s * math.sin(a)]

    def sample(self, category):
        """category: open | near | collision | inside."""
        rng = self.rng
        x, heading = self.robot(fast=category in ("collision", "inside"))
        rp = x[:2]
        pos, vel = [], []
        c = self.contact
        if category == "open":
            for _ in range(M):
                q = self.place(rp, c + 1.0, 4.5)
                pos.append(q)
                vel.append(self.velocity(q, rp, rng.uniform() < 0.2))
        else:
            if category == "near":
                # barrier h(x_0) = clearance between the two discs in [0.3, 1.0]
                q = self.place(rp, c + 0.3, c + 1.0)
                toward = rng.uniform() < 0.5
            elif category == "collision":
                q = self.place(rp, c + 0.0, c + 0.4, ang=heading, ang_spread=0.8)
                toward = True
            else:  # inside: h(x_0) < 0
                q = self.place(rp, c - 0.15, c - 0.02, ang=heading, ang_spread=0.8)
                toward = True
            pos.append(q)
            vel.append(self.velocity(q, rp, toward))
            for _ in range(M - 1):
                q = self.place(rp, c + 0.3, 4.5)
                pos.append(q)
                vel.append(self.velocity(q, rp, rng.uniform() < 0.2))
        gamma = None
        if self.spec.kind != "dc":
            gamma = S.GAMMAS[int(rng.integers(len(S.GAMMAS)))]
        p = self.spec.default_params(gamma)
        dt = p[self.spec.pi("dt")]
        obstacles = [[[pos[i][0] + k * dt * vel[i][0], pos[i][1] + k * dt * vel[i][1],
                       S.HUMAN_RADIUS] for i in range(M)] for k in range(N + 1)]
        return {
            "category": category,
            "x_init": [float(v) for v in x],
            "p": p,
            "p_named": dict(zip(self.spec.param_names, p)),
            "humans": {"position": pos, "velocity": vel, "radius": S.HUMAN_RADIUS},
            "obstacles": obstacles,
        }


def initial_guess(spec, x_init):
    z0 = np.zeros(spec.n)
    for k in range(N + 1):
        z0[spec.x_off(k):spec.x_off(k) + spec.nx] = x_init
    return z0


class Solver:
    def __init__(self, spec, extra_options=None):
        self.spec = spec
        z, P, f, g, blocks = spec.build_nlp()
        self.blocks = blocks
        self.m = blocks[-1]["end"]
        opts = dict(IPOPT_OPTIONS)
        if extra_options:
            opts.update(extra_options)
        self.solver = ca.nlpsol(spec.name, "ipopt", {"x": z, "p": P, "f": f, "g": g}, opts)
        self.lbg = np.zeros(self.m)
        self.ubg = np.zeros(self.m)
        for b in blocks:
            if b["kind"] == "ineq":
                self.ubg[b["start"]:b["end"]] = np.inf
        self.g_fun = ca.Function("g", [z, P], [g])
        self.grad_f = ca.Function("gf", [z, P], [ca.gradient(f, z)])
        self.jac_g = ca.Function("jg", [z, P], [ca.jacobian(g, z)])

    def solve(self, inst, z0=None, lam_g0=None, lam_x0=None, options=None):
        spec = self.spec
        P = spec.pack_P(inst["x_init"], inst["p"], inst["obstacles"])
        lbx, ubx = spec.numeric_bounds(inst["p"])
        if z0 is None:
            z0 = initial_guess(spec, inst["x_init"])
        args = dict(x0=z0, p=P, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        sol = self.solver(**args)
        st = self.solver.stats()
        return P, (lbx, ubx), sol, st

    def violation(self, z, P, lbx, ubx):
        g = np.array(self.g_fun(z, P).full()).ravel()
        v = 0.0
        for b in self.blocks:
            r = g[b["start"]:b["end"]]
            if r.size == 0:
                continue
            v = max(v, float(np.max(np.abs(r))) if b["kind"] == "eq" else float(np.max(-r)))
        lbx, ubx = np.array(lbx), np.array(ubx)
        v = max(v, float(np.max(lbx - z)), float(np.max(z - ubx)), 0.0)
        return v

    def stationarity(self, z, P, lam_g, lam_x):
        r = (np.array(self.grad_f(z, P).full()).ravel()
             + np.array(self.jac_g(z, P).full()).T @ lam_g + lam_x)
        return float(np.max(np.abs(r)))


def run_instance(solver, inst):
    spec = solver.spec
    P, (lbx, ubx), sol, st = solver.solve(inst)
    z = np.array(sol["x"].full()).ravel()
    out = dict(inst)
    out["status"] = st["return_status"]
    out["success"] = bool(st["success"])
    out["iter_count"] = int(st["iter_count"])
    out["t_wall_total"] = float(st["t_wall_total"])
    out["max_violation"] = solver.violation(z, P, lbx, ubx)
    h0 = min(math.hypot(inst["x_init"][0] - o[0], inst["x_init"][1] - o[1]) - (0.3 + o[2])
             for o in inst["obstacles"][0])
    out["h0_min"] = h0
    if out["success"]:
        lam_g = np.array(sol["lam_g"].full()).ravel()
        lam_x = np.array(sol["lam_x"].full()).ravel()
        out["z"] = z.tolist()
        out["u"] = [z[spec.u_off(k):spec.u_off(k) + spec.nu].tolist() for k in range(N)]
        out["x"] = [z[spec.x_off(k):spec.x_off(k) + spec.nx].tolist() for k in range(N + 1)]
        out["zeta"] = z[spec.slack_off:].tolist() if spec.soft else []
        out["objective"] = float(sol["f"])
        out["lam_g"] = lam_g.tolist()
        out["lam_x"] = lam_x.tolist()
        out["kkt_stationarity"] = solver.stationarity(z, P, lam_g, lam_x)
    else:
        for k in ("z", "u", "x", "zeta", "objective", "lam_g", "lam_x", "kkt_stationarity"):
            out[k] = None
    return out


INFEASIBLE = "Infeasible_Problem_Detected"


def build_fixture(spec):
    sampler = Sampler(spec)
    solver = Solver(spec)
    insts = []
    if spec.hard:
        plan = ["open"] * 100 + ["near"] * 90 + ["collision"] * 25
    else:
        plan = ["open"] * 100 + ["near"] * 90 + ["collision"] * 30
    order = sampler.rng.permutation(len(plan))
    plan = [plan[i] for i in order]
    for cat in plan:
        insts.append(run_instance(solver, sampler.sample(cat)))
    if spec.hard:
        # a few deliberately infeasible starts inside a human's disc, kept only when infeasible
        kept = 0
        for _ in range(30):
            if kept >= 4:
                break
            r = run_instance(solver, sampler.sample("inside"))
            if r["status"] == INFEASIBLE:
                insts.append(r)
                kept += 1
        # top up with near-collision states until at least 12 % are infeasible
        extra = 0
        while (sum(r["status"] == INFEASIBLE for r in insts) < 0.12 * len(insts)
               and extra < 200):
            insts.append(run_instance(solver, sampler.sample("collision")))
            extra += 1
        # the hard D-CBF is often infeasible: top up with open / near states until at least
        # 150 instances are solved, so the KKT fixtures stay rich
        extra = 0
        while sum(r["success"] for r in insts) < 150 and extra < 200:
            insts.append(run_instance(solver, sampler.sample("open" if extra % 2 else "near")))
            extra += 1
    for i, r in enumerate(insts):
        r["id"] = i
    return sampler.seed, insts, solver.m


def check_fixture(spec, insts):
    for r in insts:
        if r["success"]:
            if r["max_violation"] > 1e-7:
                raise RuntimeError(f"{spec.name} #{r['id']}: violation {r['max_violation']}")
            if r["kkt_stationarity"] > 1e-6:
                raise RuntimeError(f"{spec.name} #{r['id']}: stationarity {r['kkt_stationarity']}")
        if r["category"] != "inside" and r["h0_min"] < 0:
            raise RuntimeError(f"{spec.name} #{r['id']}: starts inside a human's disc")


def summarize(insts):
    counts = {}
    for r in insts:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    cats = {}
    for r in insts:
        cats[r["category"]] = cats.get(r["category"], 0) + 1
    t = [r["t_wall_total"] for r in insts]
    ts = [r["t_wall_total"] for r in insts if r["success"]]
    return {
        "total": len(insts),
        "success": sum(r["success"] for r in insts),
        "status": counts,
        "category": cats,
        "t_wall_total_median_all": float(np.median(t)),
        "t_wall_total_median_success": float(np.median(ts)) if ts else None,
        "iter_count_median_success": float(np.median([r["iter_count"] for r in insts
                                                      if r["success"]])) if ts else None,
    }


KEY_ORDER = ["id", "category", "x_init", "p", "p_named", "humans", "obstacles", "status",
             "success", "iter_count", "t_wall_total", "max_violation", "h0_min",
             "kkt_stationarity", "objective", "z", "u", "x", "zeta", "lam_g", "lam_x"]


def write_fixture(spec, seed, insts, m):
    header = {
        "spec": spec.name,
        "nx": spec.nx, "nu": spec.nu, "np": spec.np, "N": N, "M": M, "n": spec.n, "m": m,
        "nP": spec.nP,
        "param_names": spec.param_names,
        "seed": seed,
        "ipopt_options": {k.replace("ipopt.", ""): v for k, v in IPOPT_OPTIONS.items()},
        "initial_guess": "x_k = x_init for k = 0..N, u_k = 0, zeta = 0",
        "conventions": {
            "z": "canonical order [x_0, u_0, ..., x_{N-1}, u_{N-1}, x_N, zeta]",
            "obstacles": "(N+1) x M x [ox, oy, orad], o_k = o_0 + k*dt*v_h",
            "lam_g": "CasADi: grad f + jac_g^T lam_g + lam_x = 0; lam_g <= 0 at active c >= 0 "
                     "rows, free sign on equality rows",
            "lam_x": "CasADi: lam_x <= 0 at an active lower bound, >= 0 at an active upper bound",
            "max_violation": "max over |eq rows|, max(0, -ineq rows), bound violations, at "
                             "IPOPT's returned point",
            "h0_min": "min_i sqrt(|p_0 - o_0^i|^2) - (r_robot + orad): physical clearance at "
                      "the initial state (no margin)",
            "t_wall_total": "IPOPT's t_wall_total in seconds (machine dependent, not "
                            "reproducible)",
        },
        "summary": summarize(insts),
    }
    path = os.path.join(FIX_DIR, spec.name + ".json")
    lines = []
    for r in insts:
        lines.append(json.dumps({k: r[k] for k in KEY_ORDER}, separators=(",", ":")))
    head = json.dumps(header, indent=1)
    assert head.endswith("}")
    text = head[:-1] + ',\n "instances": [\n' + ",\n".join(lines) + "\n]}\n"
    with open(path, "w") as fh:
        fh.write(text)
    json.loads(text)
    return path, len(text)


# ------------------------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-fixtures", action="store_true")
    ap.add_argument("--no-code", action="store_true")
    ap.add_argument("--specs", nargs="*", default=S.SPEC_NAMES)
    args = ap.parse_args()
    spec_list = S.all_specs()

    if not args.no_code:
        os.makedirs(GEN_DIR, exist_ok=True)
        manifest = {
            "casadi_version": ca.__version__,
            "casadi_int": "long long",
            "casadi_real": "double",
            "signature": "int f(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
                         "casadi_real* w, int mem)",
            "dense_sparsity_encoding": "f_sparsity_out(0) = [nrow, ncol, 1] (compact dense)",
            "stage_inputs": "x (nx), u (nu), p (np), o (3: ox, oy, orad); hess adds w (n_out)",
            "jacobian_columns": "[x; u], dense n_out x (nx+nu), column-major",
            "hessian": "dense (nx+nu) x (nx+nu) of sum_i w_i F_i, column-major",
            "horizon": N,
            "M": M,
            "specs": {},
        }
        for spec in spec_list:
            fns, blocks, _ = all_functions(spec)
            generate_c(spec, fns)
            manifest["specs"][spec.name] = manifest_entry(spec, fns, blocks)
            log(f"generated {spec.name}.c ({len(fns)} functions)")
        with open(os.path.join(GEN_DIR, "manifest.json"), "w") as fh:
            json.dump(manifest, fh, indent=1)
            fh.write("\n")
        tmp = tempfile.mkdtemp(prefix="codegen_check_")
        try:
            so, warns, nsym = compile_check(spec_list, tmp)
            log(f"gcc {' '.join(CFLAGS)} -Wall: warnings per file {warns}; "
                f"{nsym} exported symbols, no duplicates")
            worst, count = c_self_check(spec_list, so)
            log(f"C vs CasADi: {count} evaluations, worst relative error {worst:.3g}")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    if not args.no_fixtures:
        os.makedirs(FIX_DIR, exist_ok=True)
        for spec in spec_list:
            if spec.name not in args.specs:
                continue
            seed, insts, m = build_fixture(spec)
            check_fixture(spec, insts)
            path, size = write_fixture(spec, seed, insts, m)
            summ = summarize(insts)
            log(f"{spec.name}: {summ['total']} instances, {summ['success']} solved, "
                f"status {summ['status']}, median t_wall {summ['t_wall_total_median_all']:.4f} s "
                f"-> {os.path.relpath(path, HERE)} ({size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
