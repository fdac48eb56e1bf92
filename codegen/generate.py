"""Builds the CasADi twin of every exported model: C code, manifest and IPOPT fixtures.

    python codegen/generate.py                    # every model of codegen/exports/
    python codegen/generate.py --models di_ours   # some of them
    python codegen/generate.py --no-fixtures      # C code and manifest only
    python codegen/generate.py --export my.json --model-file my_model.json --out twins/my_model

A model is its export (`cargo run -p problems --bin export-specs`, or `M::SPEC_JSON`) and its
model file (codegen/README.md "Model files"). Its twin directory gets

    export.json            the export the twin was built from, byte for byte
    <name>.c, <name>.h     the stage functions and the whole NLP in C
    manifest.json          sizes, index ranges, bounds, C function table, check ranges
    fixtures.json          sampled instances solved with IPOPT
"""

import os

# Single-threaded linear algebra: set before casadi (and its BLAS) is loaded.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import json
import sys

import casadi as ca

import ccheck
import fixtures
import sampling
import twin

HERE = os.path.dirname(os.path.abspath(__file__))


def log(*a):
    print(*a, flush=True)


def nlp_functions(nlp, prefix):
    """The whole NLP as C-ready Functions: f, dense grad f, g, and the sparse Jacobian of g and
    sparse Hessian of `sigma f + lam . g` (both triangles; their patterns are CasADi's, which
    may hold structural zeros)."""
    z, P = nlp.z, nlp.P
    f, g = nlp.objective(), nlp.g
    sigma = ca.SX.sym("sigma")
    lam = ca.SX.sym("lam", nlp.m)
    hess = ca.hessian(sigma * f + ca.dot(lam, g), z)[0]
    parts = {
        "f": ([z, P], ["z", "P"], f),
        "grad_f": ([z, P], ["z", "P"], ca.gradient(f, z)),
        "g": ([z, P], ["z", "P"], g),
        "jac_g": ([z, P], ["z", "P"], ca.jacobian(g, z)),
        "hess_l": ([z, P, sigma, lam], ["z", "P", "sigma", "lam"], hess),
    }
    sparse = ("jac_g", "hess_l")
    return {role: ca.Function(f"{prefix}_nlp_{role}", ins,
                              [e if role in sparse else ca.densify(e)], names, [role])
            for role, (ins, names, e) in parts.items()}


def function_entry(F):
    return {
        "name": F.name(),
        "inputs": [{"name": F.name_in(i), "size": int(F.numel_in(i))} for i in range(F.n_in())],
        "output": {"name": F.name_out(0), "shape": [int(F.size1_out(0)), int(F.size2_out(0))],
                   "dense": bool(F.sparsity_out(0).is_dense()), "nnz": int(F.nnz_out(0)),
                   "order": "column-major"},
    }


def manifest(name, export, nlp, stage, nfns, ranges):
    L = nlp.L
    lb, ub = nlp.bounds()
    blocks = []
    for k in range(L.N + 1):
        blocks.append({"name": f"x_{k}", "start": L.x_off(k), "end": L.x_off(k) + L.nx})
        if k < L.N:
            blocks.append({"name": f"u_{k}", "start": L.u_off(k), "end": L.u_off(k) + L.nu})
    if L.n_slack:
        blocks.append({"name": "zeta", "start": L.slack_offset, "end": L.n,
                       "layout": "per soft D-CBF in order, zeta_k^i at k*M + i"})
    return {
        "schema": "ocp-twin",
        "version": 1,
        "name": name,
        "model": export["name"],
        "casadi_version": ca.__version__,
        "c_file": f"{name}.c",
        "h_file": f"{name}.h",
        "nx": L.nx, "nu": L.nu, "np": L.np, "ns": L.ns, "no": L.no,
        "horizon": L.N, "M": L.M, "n": L.n, "m": nlp.m, "nP": L.nP,
        "states": export["states"],
        "inputs": export["inputs"],
        "param_names": [q["name"] for q in export["params"]],
        "stage_params": export["stage_params"],
        "obstacle_fields": export["obstacle_fields"],
        "P_layout": {n: [a, b] for n, a, b in L.p_layout()},
        "variables": blocks,
        "n_slack": L.n_slack,
        "slack_offset": L.slack_offset if L.n_slack else None,
        "variable_bounds": {"lower": lb, "upper": ub},
        "constraints": {"blocks": nlp.blocks, "kinds": nlp.kinds()},
        "functions": {
            "stage": {key: {"value": function_entry(v), "jac": function_entry(j),
                            "hess": function_entry(h)} for key, (v, j, h) in stage.items()},
            "nlp": {role: function_entry(F) for role, F in nfns.items()},
        },
        "check_ranges": ranges,
    }


def write_json(path, value):
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(value, fh, indent=1)
        fh.write("\n")


def build(name, export_path, model_path, out, code=True, with_fixtures=True):
    """Builds one model's twin directory `out`."""
    with open(export_path, encoding="utf-8") as fh:
        export_text = fh.read()
    export = twin.load(export_path)
    with open(model_path, encoding="utf-8") as fh:
        config = json.load(fh)
    nlp = twin.Nlp(export)
    sampler = sampling.Sampler(name, export, config, nlp)
    os.makedirs(out, exist_ok=True)
    if code:
        stage = twin.stage_functions(export, prefix=name + "_")
        nfns = nlp_functions(nlp, name)
        cg = ca.CodeGenerator(name + ".c", {"with_header": True})
        for v, j, h in stage.values():
            for F in (v, j, h):
                cg.add(F)
        for F in nfns.values():
            cg.add(F)
        cg.generate(out + os.sep)
        with open(os.path.join(out, "export.json"), "w", encoding="utf-8") as fh:
            fh.write(export_text)
        write_json(os.path.join(out, "manifest.json"),
                   manifest(name, export, nlp, stage, nfns, sampler.check_ranges()))
        fns = [F for triple in stage.values() for F in triple] + list(nfns.values())
        # A sampler of its own, so that the fixtures' stream does not depend on this check.
        checker = sampling.Sampler(name, export, config, nlp)
        warnings, worst, count = ccheck.check(out, name, fns, checker)
        log(f"{name}: {len(fns)} C functions, gcc -Wall warnings {warnings}, {count} "
            f"evaluations against CasADi, worst relative error {worst:.3g}")
    if with_fixtures:
        insts = fixtures.build(sampler, nlp, config.get("top_up"))
        fixtures.check(name, insts)
        size = fixtures.write(os.path.join(out, "fixtures.json"), name, sampler, nlp, insts)
        s = fixtures.summarize(insts)
        log(f"{name}: {s['total']} instances, {s['success']} solved, status {s['status']}, "
            f"median t_wall {s['t_wall_total_median_all']:.4f} s ({size / 1e6:.2f} MB)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", nargs="*", help="names in codegen/exports (default: all)")
    ap.add_argument("--no-fixtures", action="store_true")
    ap.add_argument("--no-code", action="store_true")
    ap.add_argument("--export", help="one model's export (with --model-file and --out)")
    ap.add_argument("--model-file", help="that model's model file")
    ap.add_argument("--out", help="that model's twin directory")
    ap.add_argument("--name", help="C prefix of that model (default: the export's file stem)")
    args = ap.parse_args()
    code, fix = not args.no_code, not args.no_fixtures
    if args.export:
        if not (args.model_file and args.out):
            ap.error("--export needs --model-file and --out")
        name = args.name or os.path.splitext(os.path.basename(args.export))[0]
        build(name, args.export, args.model_file, args.out, code, fix)
        return 0
    exports = os.path.join(HERE, "exports")
    names = args.models or sorted(f[:-5] for f in os.listdir(exports) if f.endswith(".json"))
    for name in names:
        build(name, os.path.join(exports, name + ".json"),
              os.path.join(HERE, "models", name + ".json"),
              os.path.join(HERE, "twins", name), code, fix)
    return 0


if __name__ == "__main__":
    sys.exit(main())
