"""CasADi twin of an `ocp!` spec export (schema v1, codegen/README.md "Spec export").

`load(path)` reads and checks an export; `stage_functions(export)` rebuilds every stage
function in SX from its DAG, node by node, and returns its value, dense Jacobian and dense
weighted Hessian as `casadi.Function`s with inputs `x, u, p, s, o` (and `w` for the Hessian);
`Nlp(export)` transcribes the whole NLP as ocp-runtime does (codegen/README.md "The twin NLP").
"""

import json
import struct

import casadi as ca

SCHEMA = "ocp-spec"
VERSION = 1

UNARY = {
    "neg": lambda a: -a,
    "sqrt": ca.sqrt,
    "exp": ca.exp,
    "ln": ca.log,
    "sin": ca.sin,
    "cos": ca.cos,
    "tan": ca.tan,
    "tanh": ca.tanh,
}
BINARY = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b,
    "atan2": ca.atan2,  # atan2(y, x), the ordinate first, as in the export
    "hypot": ca.hypot,
    "powf": lambda a, b: a ** b,
}
LEAVES = ("x", "u", "p", "s", "o")


class ExportError(ValueError):
    """An export this module cannot read (wrong schema, version or a malformed DAG)."""


def constant(node):
    """The exact double of a `const` node, from its bit pattern (checked against `value`)."""
    bits = int(node["bits"], 16)
    value = struct.unpack("<d", struct.pack("<Q", bits))[0]
    if value != float(node["value"]):
        raise ExportError(f"const {node}: value and bits differ")
    return value


def load(path):
    """The export at `path` as a dict, after checking its schema and version."""
    with open(path, encoding="utf-8") as f:
        export = json.load(f)
    if export.get("schema") != SCHEMA or export.get("version") != VERSION:
        raise ExportError(
            f"{path}: schema {export.get('schema')!r} version {export.get('version')!r}, "
            f"expected {SCHEMA!r} version {VERSION}")
    return export


def symbols(export):
    """Fresh SX symbols `x, u, p, s, o` sized by the export's layout."""
    sizes = {
        "x": len(export["states"]),
        "u": len(export["inputs"]),
        "p": len(export["params"]),
        "s": len(export["stage_params"]),
        "o": len(export["obstacle_fields"]),
    }
    return {k: ca.SX.sym(k, n) for k, n in sizes.items()}


def leaf_names(export):
    """Name lists of the leaf kinds, to check each leaf's index and name."""
    return {
        "x": export["states"],
        "u": export["inputs"],
        "p": [q["name"] for q in export["params"]],
        "s": export["stage_params"],
        "o": export["obstacle_fields"],
    }


def build(function, sym, names):
    """The outputs of one exported function as a column SX, from its nodes in order."""
    values = []
    for k, node in enumerate(function["nodes"]):
        op = node["op"]
        args = node.get("args", [])
        if any(not 0 <= a < k for a in args):
            raise ExportError(f"node {k} reads a node that is not before it: {node}")
        a = [values[i] for i in args]
        if op == "const":
            v = ca.SX(constant(node))
        elif op in LEAVES:
            i = node["index"]
            if names[op][i] != node["name"]:
                raise ExportError(f"node {k}: {op}[{i}] is {names[op][i]}, not {node['name']}")
            v = sym[op][i]
        elif op == "powi":
            v = a[0] ** int(node["exponent"])
        elif op in UNARY and len(a) == 1:
            v = UNARY[op](a[0])
        elif op in BINARY and len(a) == 2:
            v = BINARY[op](a[0], a[1])
        else:
            raise ExportError(f"node {k}: unknown operation {node}")
        values.append(v)
    outs = [values[i] for i in function["outputs"]]
    return ca.vertcat(*outs) if outs else ca.SX(0, 1)


def function_key(function):
    """`dynamics`, `stage_cost`, ..., or `barrier:<name>` for a barrier."""
    if function["function"] == "barrier":
        return f"barrier:{function['name']}"
    return function["function"]


def c_name(key, prefix=""):
    """The C name of stage function `key`: `dynamics`, ..., `barrier_<name>`, after `prefix`."""
    return prefix + key.replace(":", "_")


def functions_with_outputs(export):
    """`(key, symbols, outputs)` of every exported function with at least one output, each
    built on fresh symbols `x, u, p, s, o`."""
    names = leaf_names(export)
    for function in export["functions"]:
        sym = symbols(export)
        val = build(function, sym, names)
        if val.shape[0]:
            yield function_key(function), sym, val


def stage_functions(export, prefix=""):
    """Dict: function key -> (value, jac, hess) `casadi.Function`s, for every function with
    at least one output, named `c_name(key, prefix)` and that name plus `_jac` and `_hess`.
    Inputs `x, u, p, s, o`; the Hessian also takes `w`."""
    out = {}
    for key, sym, val in functions_with_outputs(export):
        nout = val.shape[0]
        x, u = sym["x"], sym["u"]
        xu = ca.vertcat(x, u)
        w = ca.SX.sym("w", nout)
        jac = ca.densify(ca.jacobian(val, xu))
        hess = ca.densify(ca.hessian(ca.dot(w, val), xu)[0])
        ins = [sym[k] for k in LEAVES]
        base = c_name(key, prefix)
        out[key] = (
            ca.Function(base, ins, [val], list(LEAVES), ["value"]),
            ca.Function(base + "_jac", ins, [jac], list(LEAVES), ["jac"]),
            ca.Function(base + "_hess", ins + [w], [hess], list(LEAVES) + ["w"], ["hess"]),
        )
    return out


# ------------------------------------------------------------------------------------------
# The whole NLP, transcribed as ocp-runtime transcribes it
# ------------------------------------------------------------------------------------------

def scalar(side, p):
    """A rate, penalty or bound side of the export as SX (or a float): `{"const": v}` or
    `{"param": i, "scale": c}` meaning `c * p[i]`."""
    if "const" in side:
        return float(side["const"])
    return float(side["scale"]) * p[int(side["param"])]


class Layout:
    """Sizes and offsets of the canonical NLP of an export (see `Nlp`)."""

    def __init__(self, export):
        self.name = export["name"]
        self.N = int(export["horizon"])
        self.M = int(export["obstacles"])
        self.nx = len(export["states"])
        self.nu = len(export["inputs"])
        self.np = len(export["params"])
        self.ns = len(export["stage_params"])
        self.no = len(export["obstacle_fields"])
        self.nxu = self.nx + self.nu
        self.soft = [i for i, s in enumerate(export["safety"]) if s["kind"] == "soft_dcbf"]
        self.n_slack = len(self.soft) * self.N * self.M
        self.slack_offset = self.N * self.nxu + self.nx
        self.n = self.slack_offset + self.n_slack
        self.nP = self.nx + self.np + (self.N + 1) * (self.ns + self.M * self.no)

    def x_off(self, k):
        return k * self.nxu

    def u_off(self, k):
        return k * self.nxu + self.nx

    def p_layout(self):
        """The blocks of `P = [x_init, p, s_0..s_N, o_0^0..o_N^{M-1}]` as (name, start, end)."""
        a = self.nx
        b = a + self.np
        c = b + (self.N + 1) * self.ns
        return [("x_init", 0, a), ("p", a, b), ("stage_params", b, c),
                ("obstacles", c, self.nP)]


class Nlp:
    """The NLP of an export in the canonical ordering of ocp-runtime's transcription.

    Variables `z = [x_0, u_0, ..., x_{N-1}, u_{N-1}, x_N, zeta]`, the slacks of each soft
    D-CBF in declaration order with `zeta_k^i` at `k*M + i`. Parameters
    `P = [x_init, p, s_0, ..., s_N, o_0^0, ..., o_0^{M-1}, ..., o_N^{M-1}]`. Rows: equalities
    `x_0 - x_init`, `x_{k+1} - f(x_k, u_k, s_k)` (k = 0..N-1), then the inequalities `c >= 0`:
    path rows at k = 0..N-1, state path rows at k = 1..N, then every safety line in order,
    stage-major then obstacle-major. Bounds: input bounds at k = 0..N-1, state bounds at
    k = 1..N, `zeta >= 0`."""

    def __init__(self, export):
        self.export = export
        L = self.L = Layout(export)
        self.fn = {key: ca.Function(c_name(key), [sym[k] for k in LEAVES], [val])
                   for key, sym, val in functions_with_outputs(export)}
        self.z = ca.SX.sym("z", L.n)
        self.P = ca.SX.sym("P", L.nP)
        self.p = self.P[L.nx:L.nx + L.np]
        self.blocks = []
        self._rows = []
        self._build()
        self.g = ca.vertcat(*self._rows) if self._rows else ca.SX(0, 1)
        self.m = self.g.shape[0]

    # ---- pieces of z and P ---------------------------------------------------------------
    def X(self, k):
        L = self.L
        return self.z[L.x_off(k):L.x_off(k) + L.nx]

    def U(self, k):
        L = self.L
        if k == L.N:
            return ca.SX.zeros(L.nu)  # no u_N: a model's input columns are dropped there
        return self.z[L.u_off(k):L.u_off(k) + L.nu]

    def S(self, k):
        L = self.L
        s0 = L.nx + L.np + k * L.ns
        return self.P[s0:s0 + L.ns]

    def O(self, k, i):
        L = self.L
        o0 = L.nx + L.np + (L.N + 1) * L.ns + (k * L.M + i) * L.no
        return self.P[o0:o0 + L.no]

    def call(self, key, k, i=None):
        """Stage function `key` at stage `k` (obstacle `i`), as SX."""
        o = self.O(k, i) if i is not None else ca.SX.zeros(self.L.no)
        return self.fn[key](self.X(k), self.U(k), self.p, self.S(k), o)

    # ---- the transcription ---------------------------------------------------------------
    def _block(self, name, kind, exprs, **info):
        start = sum(r.shape[0] for r in self._rows)
        e = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
        self._rows.append(e)
        self.blocks.append(dict(name=name, kind=kind, start=start, end=start + e.shape[0],
                                **info))

    def _build(self):
        L, ex = self.L, self.export
        x_init = self.P[0:L.nx]
        self._block("initial_state", "eq", [self.X(0) - x_init], formula="x_0 - x_init = 0")
        self._block("dynamics", "eq",
                    [self.X(k + 1) - self.call("dynamics", k) for k in range(L.N)],
                    formula="x_{k+1} - f(x_k, u_k) = 0, k = 0..N-1")
        has = lambda key: key in self.fn
        self._block("path", "ineq",
                    [self.call("path", k) for k in range(L.N)] if has("path") else [],
                    formula="; ".join(ex["path_rows"]) + " (k = 0..N-1)" if has("path") else "none")
        self._block("state_path", "ineq",
                    [self.call("state_path", k) for k in range(1, L.N + 1)]
                    if has("state_path") else [],
                    formula="; ".join(ex["state_path_rows"]) + " (k = 1..N)"
                    if has("state_path") else "none")
        slack = L.slack_offset
        for j, line in enumerate(ex["safety"]):
            key = f"barrier:{line['barrier_name']}"
            h = lambda k, i: self.call(key, k, i)
            kind = line["kind"]
            if kind == "distance":
                rows = [h(k, i) for k in range(1, L.N + 1) for i in range(L.M)]
                formula = f"{line['barrier_name']}(x_k, o_k^i) >= 0, k = 1..N"
            elif kind in ("dcbf", "soft_dcbf"):
                decay = 1 - scalar(line["gamma"], self.p)
                rows = []
                for k in range(L.N):
                    for i in range(L.M):
                        r = h(k + 1, i) - decay * h(k, i)
                        if kind == "soft_dcbf":
                            r = r + self.z[slack + k * L.M + i]
                        rows.append(r)
                formula = (f"{line['barrier_name']}(x_{{k+1}}) - (1-gamma) "
                           f"{line['barrier_name']}(x_k)" + (" + zeta_k^i" if kind == "soft_dcbf"
                                                              else "") + " >= 0, k = 0..N-1")
            elif kind == "gcbf":
                d = int(line["degree"])
                decay = (1 - scalar(line["eta"], self.p)) ** d
                rows = [h(d, i) - decay * h(0, i) for i in range(L.M)]
                formula = (f"{line['barrier_name']}(x_{d}) - (1-eta)^{d} "
                           f"{line['barrier_name']}(x_0) >= 0")
            else:
                raise ExportError(f"unknown safety kind {kind!r}")
            info = {"safety": j, "kind_of_line": kind, "formula": formula,
                    "layout": "obstacle-major" if kind == "gcbf"
                    else "stage-major, obstacle-major"}
            if kind == "soft_dcbf":
                info["slacks"] = [slack, slack + L.N * L.M]
                slack += L.N * L.M
            self._block(f"safety_{j}_{kind}", "ineq", rows, **info)

    def objective(self):
        L, ex = self.L, self.export
        f = 0
        for k in range(L.N):
            f = f + self.call("stage_cost", k)
        f = f + self.call("terminal_cost", L.N)
        slack = L.slack_offset
        for line in ex["safety"]:
            if line["kind"] != "soft_dcbf":
                continue
            zs = self.z[slack:slack + L.N * L.M]
            w = scalar(line["penalty"], self.p)
            f = f + w * (ca.sum1(zs) if line["norm"] == "l1" else ca.sumsqr(zs))
            slack += L.N * L.M
        return f

    def bounds(self):
        """Per variable `(lower, upper)`, each None, `{"const": v}` or
        `{"param": name, "index": i, "scale": s}` (the manifest's encoding)."""
        L, ex = self.L, self.export
        lb = [None] * L.n
        ub = [None] * L.n

        def enc(side):
            if side is None or "const" in side:
                return side
            return {"param": side["name"], "index": side["param"], "scale": side["scale"]}

        for k in range(L.N + 1):
            lists = [(ex["input_bounds"], L.u_off(k), k < L.N),
                     (ex["state_bounds"], L.x_off(k), k >= 1)]
            for bounds, off, active in lists:
                if not active:
                    continue
                for b in bounds:
                    lb[off + b["index"]] = enc(b["lower"])
                    ub[off + b["index"]] = enc(b["upper"])
        for v in range(L.slack_offset, L.n):
            lb[v] = {"const": 0.0}
        return lb, ub

    def numeric_bounds(self, p):
        def val(b, default):
            if b is None:
                return default
            if "const" in b:
                return float(b["const"])
            return float(b["scale"]) * float(p[b["index"]])

        lb, ub = self.bounds()
        inf = float("inf")
        return [val(b, -inf) for b in lb], [val(b, inf) for b in ub]

    def pack(self, x_init, p, s, obstacles):
        """`P` from the initial state, params, `(N+1) x ns` stage params and
        `(N+1) x M x no` obstacles."""
        flat_s = [float(v) for stage in s for v in stage]
        flat_o = [float(v) for stage in obstacles for ob in stage for v in ob]
        P = [float(v) for v in x_init] + [float(v) for v in p] + flat_s + flat_o
        if len(P) != self.L.nP:
            raise ValueError(f"P has {len(P)} values, the NLP takes {self.L.nP}")
        return P

    def kinds(self):
        return [b["kind"] for b in self.blocks for _ in range(b["end"] - b["start"])]
