"""Times IPOPT (through CasADi nlpsol) on recorded MPC instances.

    python codegen/bench_ipopt.py INSTANCES.json -o OUT.json [--spec di_ours] [--repeat 3]
                                  [--limit 100] [--ipopt KEY=VALUE ...]

INSTANCES.json is either a fixture file of codegen/twins/<model>/ (an object with "model" and
"instances") or a plain list of instances (then --spec is required, unless every instance has a
"spec" field). A spec is the name of an export in codegen/exports/. Each instance has the
fixture fields
    x_init (nx), p (np list, or a name -> value dict; "p_named" is read when "p" is absent),
    s ((N+1) x ns stage parameters; zeros when absent), obstacles ((N+1) x M x no)
and, optionally, a warm start: "z_warm", "lam_g_warm", "lam_x_warm", falling back to "z",
"lam_g", "lam_x" (the fixture fields, i.e. the optimum itself).

Every instance is solved cold, from x_k = x_init, u = 0, zeta = 0 (as the fixtures), and, when a
warm-start z is present, warm from z / lam_g / lam_x with warm_start_init_point = yes. Each solve
records t_wall_total (IPOPT's wall time as CasADi reports it), iterations, status and u0.
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import json
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import fixtures as F  # noqa: E402
import twin  # noqa: E402

EXPORTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "exports")


def parse_value(v):
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    return v


def model_nlp(name):
    """The twin NLP of export `name`."""
    return twin.Nlp(twin.load(os.path.join(EXPORTS, name + ".json")))


def param_vector(nlp, inst):
    names = [q["name"] for q in nlp.export["params"]]
    p = inst.get("p")
    if p is None:
        p = inst["p_named"]
    if isinstance(p, dict):
        p = [float(p[k]) for k in names]
    if len(p) != len(names):
        raise ValueError(f"p has {len(p)} entries, {nlp.L.name} needs {len(names)}")
    return [float(v) for v in p]


def warm_start(inst):
    z = inst.get("z_warm", inst.get("z"))
    lam_g = inst.get("lam_g_warm", inst.get("lam_g"))
    lam_x = inst.get("lam_x_warm", inst.get("lam_x"))
    return z, lam_g, lam_x


def one_solve(solver, inst, repeat, z0=None, lam_g0=None, lam_x0=None):
    L = solver.nlp.L
    times = []
    for _ in range(repeat):
        _, _, sol, st = solver.solve(inst, z0=z0, lam_g0=lam_g0, lam_x0=lam_x0)
        times.append(float(st["t_wall_total"]))
    z = np.array(sol["x"].full()).ravel()
    return {
        "t_wall_total": float(np.median(times)),
        "t_wall_total_all": times,
        "iterations": int(st["iter_count"]),
        "status": st["return_status"],
        "success": bool(st["success"]),
        "u0": z[L.u_off(0):L.u_off(0) + L.nu].tolist(),
        "objective": float(sol["f"]),
    }


def summary(rows, key):
    solves = [r[key] for r in rows if r.get(key)]
    if not solves:
        return None
    t = [s["t_wall_total"] for s in solves]
    it = [s["iterations"] for s in solves]
    status = {}
    for s in solves:
        status[s["status"]] = status.get(s["status"], 0) + 1
    return {
        "count": len(solves),
        "success": sum(s["success"] for s in solves),
        "status": status,
        "t_wall_total_median": float(np.median(t)),
        "t_wall_total_p90": float(np.percentile(t, 90)),
        "t_wall_total_max": float(np.max(t)),
        "iterations_median": float(np.median(it)),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("input")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--spec", choices=sorted(f[:-5] for f in os.listdir(EXPORTS)
                                             if f.endswith(".json")))
    ap.add_argument("--repeat", type=int, default=1, help="solves per instance (median time)")
    ap.add_argument("--limit", type=int, default=None, help="first LIMIT instances only")
    ap.add_argument("--no-warm", action="store_true", help="cold solves only")
    ap.add_argument("--ipopt", action="append", default=[], metavar="KEY=VALUE",
                    help="extra IPOPT option for both solvers (repeatable)")
    args = ap.parse_args()

    with open(args.input) as fh:
        data = json.load(fh)
    if isinstance(data, dict):
        instances = data["instances"]
        spec_name = args.spec or data.get("model")
    else:
        instances = data
        spec_name = args.spec
    if args.limit is not None:
        instances = instances[:args.limit]

    extra = {}
    for kv in args.ipopt:
        k, v = kv.split("=", 1)
        extra[k if "." in k else "ipopt." + k] = parse_value(v)

    solvers = {}
    nlps = {}

    def get(name, warm):
        key = (name, warm)
        if key not in solvers:
            opts = dict(extra)
            if warm:
                opts["ipopt.warm_start_init_point"] = "yes"
            solvers[key] = F.Solver(nlps[name], opts)
        return solvers[key]

    rows = []
    for idx, inst in enumerate(instances):
        name = inst.get("spec", spec_name)
        if name is None:
            raise SystemExit("no spec given: use --spec")
        if name not in nlps:
            nlps[name] = model_nlp(name)
        nlp = nlps[name]
        case = dict(inst)
        case["p"] = param_vector(nlp, inst)
        case.setdefault("s", [[0.0] * nlp.L.ns for _ in range(nlp.L.N + 1)])
        row = {"index": idx, "id": inst.get("id", idx), "spec": name}
        row["cold"] = one_solve(get(name, False), case, args.repeat)
        z, lam_g, lam_x = warm_start(inst)
        if z is not None and not args.no_warm:
            row["warm"] = one_solve(get(name, True), case, args.repeat, z0=z, lam_g0=lam_g,
                                    lam_x0=lam_x)
        else:
            row["warm"] = None
        rows.append(row)

    out = {
        "input": os.path.abspath(args.input),
        "ipopt_options": {k: v for k, v in {**F.IPOPT_OPTIONS, **extra}.items()},
        "warm_options": {"ipopt.warm_start_init_point": "yes"},
        "repeat": args.repeat,
        "summary": {"cold": summary(rows, "cold"), "warm": summary(rows, "warm")},
        "instances": rows,
    }
    with open(args.output, "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    for key in ("cold", "warm"):
        s = out["summary"][key]
        if s:
            print(f"{key}: {s['count']} solves, {s['success']} succeeded, median t_wall_total "
                  f"{s['t_wall_total_median'] * 1e3:.2f} ms, median iterations "
                  f"{s['iterations_median']:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
