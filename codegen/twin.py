"""CasADi twin of an `ocp!` spec export (schema v1, codegen/README.md "Spec export").

`load(path)` reads and checks an export; `stage_functions(export)` rebuilds every stage
function in SX from its DAG, node by node, and returns its value, dense Jacobian and dense
weighted Hessian as `casadi.Function`s with inputs `x, u, p, s, o` (and `w` for the Hessian),
the same conventions as the hand-written twins of `specs.py` (plus the stage parameters `s`).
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


def stage_functions(export):
    """Dict: function key -> (value, jac, hess) `casadi.Function`s, for every function with
    at least one output. Inputs `x, u, p, s, o`; the Hessian also takes `w`."""
    names = leaf_names(export)
    out = {}
    for function in export["functions"]:
        sym = symbols(export)
        val = build(function, sym, names)
        nout = val.shape[0]
        if nout == 0:
            continue
        x, u = sym["x"], sym["u"]
        xu = ca.vertcat(x, u)
        w = ca.SX.sym("w", nout)
        jac = ca.densify(ca.jacobian(val, xu))
        hess = ca.densify(ca.hessian(ca.dot(w, val), xu)[0])
        ins = [sym[k] for k in LEAVES]
        key = function_key(function)
        base = key.replace(":", "_")
        out[key] = (
            ca.Function(base, ins, [val], list(LEAVES), ["value"]),
            ca.Function(base + "_jac", ins, [jac], list(LEAVES), ["jac"]),
            ca.Function(base + "_hess", ins + [w], [hess], list(LEAVES) + ["w"], ["hess"]),
        )
    return out
