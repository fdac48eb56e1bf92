"""The CasADi twins rebuilt from the spec exports (`twin.py`) against the hand-written ones of
`specs.py`, for the eight paper specs: the layout (sizes, parameter order, input bounds) and
every stage function's value, dense Jacobian and dense weighted Hessian at random points, and
the whole NLP (objective, constraints and their derivatives) of `twin.Nlp` against
`specs.Spec.build_nlp`.

    codegen/.venv/bin/python codegen/twin_check.py [--points K] [--report codegen/twin_report.md]

Writes the report (Markdown, deterministic for a given seed and CasADi version) and exits with
status 1 when a difference exceeds the tolerance or a layout differs.
"""

import argparse
import os
import sys
import zlib

import casadi as ca
import numpy as np

import specs
import twin

HERE = os.path.dirname(os.path.abspath(__file__))
# Relative tolerance |a - b| <= TOL * max(1, |b|), entry by entry.
TOL = 1e-12
# Random points of the whole-NLP comparison per spec.
NLP_POINTS = 100


def layout_problems(spec, export):
    """Differences between the hand-written spec's layout and the export's."""
    problems = []

    def same(what, a, b):
        if a != b:
            problems.append(f"{what}: specs.py {a!r}, export {b!r}")

    same("nx", spec.nx, len(export["states"]))
    same("nu", spec.nu, len(export["inputs"]))
    same("horizon", specs.N, export["horizon"])
    same("obstacles", specs.M, export["obstacles"])
    same("obstacle fields", specs.OBSTACLE_FIELDS, export["obstacle_fields"])
    same("params", spec.param_names, [q["name"] for q in export["params"]])
    same("stage params", [], export["stage_params"])
    hand = [
        [{"param": b["index"], "name": b["param"], "scale": b["scale"]} for b in pair]
        for pair in spec.input_bounds()
    ]
    ours = [[b["lower"], b["upper"]] for b in export["input_bounds"]]
    same("input bounds", hand, ours)
    same("input bound indices", list(range(spec.nu)), [b["index"] for b in export["input_bounds"]])
    same("state bounds", [], export["state_bounds"])
    return problems


def pairs(spec, export):
    """(name, hand-written value/jac/hess, twin value/jac/hess) per stage function, and the
    functions present on one side only."""
    hand = spec.stage_functions()
    ours = twin.stage_functions(export)
    barriers = [k for k in ours if k.startswith("barrier:")]
    key = {f: f for f in spec.stage_function_names()}
    if len(barriers) == 1:
        key["barrier"] = barriers[0]
    out, unmatched = [], []
    for f in spec.stage_function_names():
        base = f"{spec.name}_{f}"
        if key.get(f) not in ours:
            unmatched.append(f"{f} (specs.py only)")
            continue
        out.append((f, (hand[base], hand[base + "_jac"], hand[base + "_hess"]), ours[key[f]]))
    matched = {key[f] for f in spec.stage_function_names()}
    unmatched += [f"{k} (export only)" for k in ours if k not in matched]
    return out, unmatched


def sample(rng, spec, export):
    """One random point: x, u, p, o (and the empty s)."""
    x = rng.uniform(-3.0, 3.0, spec.nx)
    u = rng.uniform(-2.0, 2.0, spec.nu)
    # Positive parameters keep every division and root defined.
    p = rng.uniform(0.5, 1.5, spec.np)
    o = np.concatenate([rng.uniform(-3.0, 3.0, 2), rng.uniform(0.1, 0.5, 1)])
    s = np.zeros(len(export["stage_params"]))
    return x, u, p, s, o


def rel_err(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return float("inf")
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def compare(spec, export, points, rng):
    """Rows (function, value, jacobian, hessian max relative differences) and problems."""
    fns, unmatched = pairs(spec, export)
    worst = {f: [0.0, 0.0, 0.0] for f, _, _ in fns}
    for _ in range(points):
        x, u, p, s, o = sample(rng, spec, export)
        for f, (hv, hj, hh), (tv, tj, th) in fns:
            nout = hv.size1_out(0)
            w = rng.uniform(-1.0, 1.0, nout)
            errs = [
                rel_err(tv(x, u, p, s, o), hv(x, u, p, o)),
                rel_err(tj(x, u, p, s, o), hj(x, u, p, o)),
                rel_err(th(x, u, p, s, o, w), hh(x, u, p, o, w)),
            ]
            worst[f] = [max(a, b) for a, b in zip(worst[f], errs)]
    return [(f, *worst[f]) for f, _, _ in fns], unmatched


def nlp_functions(z, P, f, g):
    """f, grad f, g, dense jac g and the dense Hessian of f + lam . g, as one Function."""
    lam = ca.SX.sym("lam", g.shape[0])
    hess = ca.hessian(f + ca.dot(lam, g), z)[0]
    outs = [f, ca.gradient(f, z), g, ca.jacobian(g, z), hess]
    return ca.Function("nlp", [z, P, lam], [ca.densify(e) for e in outs])


NLP_PARTS = ["f", "grad f", "g", "jac g", "hess L"]


def compare_nlp(spec, export, points, rng):
    """Largest relative differences of the whole NLP, per part of `NLP_PARTS`, and the
    layout problems (sizes, row kinds, bounds)."""
    tw = twin.Nlp(export)
    z, P, f, g, blocks = spec.build_nlp()
    hand = nlp_functions(z, P, f, g)
    ours = nlp_functions(tw.z, tw.P, tw.objective(), tw.g)
    problems = []
    hand_kinds = [b["kind"] for b in blocks for _ in range(b["end"] - b["start"])]
    if (spec.n, len(hand_kinds), spec.nP) != (tw.L.n, tw.m, tw.L.nP):
        problems.append(f"sizes: specs.py {(spec.n, len(hand_kinds), spec.nP)}, "
                        f"twin {(tw.L.n, tw.m, tw.L.nP)}")
        return [float("inf")] * len(NLP_PARTS), problems
    if hand_kinds != tw.kinds():
        problems.append("row kinds differ")
    if list(spec.variable_bounds()) != list(tw.bounds()):
        problems.append("variable bounds differ")
    worst = [0.0] * len(NLP_PARTS)
    for _ in range(points):
        x_init, _, p, _, _ = sample(rng, spec, export)
        obs = [np.concatenate([rng.uniform(-3.0, 3.0, 2), rng.uniform(0.1, 0.5, 1)])
               for _ in range((specs.N + 1) * specs.M)]
        PP = np.concatenate([x_init, p, *obs])
        zz = rng.uniform(-2.0, 2.0, spec.n)
        lam = rng.uniform(-1.0, 1.0, tw.m)
        for j, (a, b) in enumerate(zip(ours(zz, PP, lam), hand(zz, PP, lam))):
            worst[j] = max(worst[j], rel_err(a, b))
    return worst, problems


def report(results, points):
    lines = [
        "# Twins from the spec exports against the hand-written twins",
        "",
        "Written by `codegen/.venv/bin/python codegen/twin_check.py` (do not edit). For each",
        "paper spec, the twin that `codegen/twin.py` rebuilds from `codegen/exports/<spec>.json`",
        "against the hand-written one of `codegen/specs.py`: the layout (sizes, parameter order,",
        "input bounds), then each stage function's value, dense Jacobian over `[x; u]` and dense",
        f"Hessian of `w . F` at {points} random points per spec (`x ~ U(-3, 3)`, `u ~ U(-2, 2)`,",
        "`p ~ U(0.5, 1.5)`, obstacle centre `U(-3, 3)`, radius `U(0.1, 0.5)`, `w ~ U(-1, 1)`),",
        "as the largest `|twin - hand| / max(1, |hand|)` over all entries and points.",
        f"Tolerance {TOL:.0e}.",
        "",
        "| spec | layout | function | value | Jacobian | Hessian |",
        "|---|---|---|---|---|---|",
    ]
    for name, problems, rows, unmatched, _ in results:
        layout = "same" if not problems else "; ".join(problems)
        for f, v, j, h in rows:
            lines.append(f"| {name} | {layout} | {f} | {v:.1e} | {j:.1e} | {h:.1e} |")
        for f in unmatched:
            lines.append(f"| {name} | {layout} | {f} | - | - | - |")
    lines += [
        "",
        "The whole NLP that `twin.Nlp` transcribes from the export against the one of",
        "`specs.py`'s `build_nlp`: sizes, row kinds and variable bounds, then the objective, its",
        "gradient, the constraints, their dense Jacobian and the dense Hessian of",
        f"`f + lam . g` at {NLP_POINTS} random points per spec (`z ~ U(-2, 2)`, `lam ~ U(-1, 1)`,",
        "`x_init`, `p` and every obstacle as above).",
        "",
        "| spec | layout | " + " | ".join(NLP_PARTS) + " |",
        "|---|---|" + "---|" * len(NLP_PARTS),
    ]
    for name, _, _, _, (worst, problems) in results:
        layout = "same" if not problems else "; ".join(problems)
        lines.append(f"| {name} | {layout} | " + " | ".join(f"{w:.1e}" for w in worst) + " |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=500)
    ap.add_argument("--report", default=os.path.join(HERE, "twin_report.md"))
    ap.add_argument("--exports", default=os.path.join(HERE, "exports"))
    args = ap.parse_args()
    results, ok = [], True
    for name in specs.SPEC_NAMES:
        spec = specs.Spec(name)
        export = twin.load(os.path.join(args.exports, f"{name}.json"))
        rng = np.random.default_rng(zlib.crc32(name.encode()))
        problems = layout_problems(spec, export)
        rows, unmatched = compare(spec, export, args.points, rng)
        bad = [r for r in rows if max(r[1:]) > TOL]
        nlp = compare_nlp(spec, export, NLP_POINTS, rng)
        ok = ok and not problems and not unmatched and not bad
        ok = ok and not nlp[1] and max(nlp[0]) <= TOL
        results.append((name, problems, rows, unmatched, nlp))
        worst = max((max(r[1:]) for r in rows), default=0.0)
        print(f"{name}: {len(rows)} functions, largest difference {worst:.1e}; NLP "
              f"{max(nlp[0]):.1e}" + (f" ({nlp[1]})" if nlp[1] else "")
              + ("" if not (problems or unmatched) else f", problems: {problems + unmatched}"))
    others = []
    for file in sorted(os.listdir(args.exports)):
        name = file.removesuffix(".json")
        if file.endswith(".json") and name not in specs.SPEC_NAMES:
            built = twin.stage_functions(twin.load(os.path.join(args.exports, file)))
            others.append(f"{name} ({', '.join(built)})")
    text = report(results, args.points)
    if others:
        text += ("\nBuilt from their exports, with no hand-written twin to compare with: "
                 + "; ".join(others) + ".\n")
    with open(args.report, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"wrote {args.report}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
