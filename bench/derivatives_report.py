"""Table of the derivative benchmark (tests/benches/derivatives.rs) from criterion's estimates.

    python bench/derivatives_report.py [--criterion DIR] [--command CMD] [--load-before L]
                                       [--load-after L] [--docs docs/performance.md]

Reads DIR/<spec>_<function>/{macro,casadi_c_O<level>}/new/estimates.json (DIR defaults to
$CARGO_TARGET_DIR/criterion, else target-bench/criterion), divides criterion's median time per
iteration by the points per iteration, and prints per spec and function the median per call of
both sides and the ratio C / macro. With --docs the text replaces the section
"Derivatives: macro vs CasADi C" of that file, or is appended when there is none.
"""

import argparse
import json
import os
import sys

from common import cpu_model, replace_section

SECTION = "## Derivatives: macro vs CasADi C"
POINTS = 64
FUNCTIONS = [f"{f}_{w}" for f in ("dynamics", "stage_cost", "barrier")
             for w in ("value", "jacobian", "hessian")] + ["full_stage"]


def median_ns(path):
    with open(path) as fh:
        return json.load(fh)["median"]["point_estimate"]


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    target = os.environ.get("CARGO_TARGET_DIR", "target-bench")
    ap.add_argument("--criterion", default=os.path.join(target, "criterion"))
    ap.add_argument("--command", default="CASADI_TWINS_OPT=2 cargo bench -p cross-validation "
                    "--bench derivatives")
    ap.add_argument("--load-before", default="?")
    ap.add_argument("--load-after", default="?")
    ap.add_argument("--docs")
    args = ap.parse_args()

    rows, levels = [], set()
    for spec in ("di_ours", "uni_ours"):
        for f in FUNCTIONS:
            d = os.path.join(args.criterion, f"{spec}_{f}")
            if not os.path.isdir(d):
                d = os.path.join(args.criterion, f"{spec}", f)
            if not os.path.isdir(d):
                raise SystemExit(f"no criterion results for {spec}/{f} under {args.criterion}")
            c_dirs = sorted(x for x in os.listdir(d) if x.startswith("casadi_c_O"))
            if len(c_dirs) != 1:
                raise SystemExit(f"{d}: expected one casadi_c_O* result, found {c_dirs} "
                                 "(remove the stale one)")
            levels.add(c_dirs[0].removeprefix("casadi_c_"))
            m = median_ns(os.path.join(d, "macro", "new", "estimates.json")) / POINTS
            c = median_ns(os.path.join(d, c_dirs[0], "new", "estimates.json")) / POINTS
            rows.append((spec, f, m, c))
    level = "/".join(sorted(levels))

    lines = [
        SECTION,
        "",
        "Command (from the repository root):",
        "",
        f"    CARGO_TARGET_DIR=target-bench {args.command}",
        f"    codegen/.venv/bin/python bench/derivatives_report.py --docs docs/performance.md",
        "",
        f"`tests/benches/derivatives.rs` (criterion 0.7): the functions `ocp!` generates for "
        f"`DiOurs` and `UniOurs` (called through the concrete type, as the solver does) against "
        f"their CasADi 3.8.2 C twins (`codegen/twins/<spec>/<spec>.c`, compiled by `Twin` with "
        f"the system C compiler at -{level} through `CASADI_TWINS_OPT`; the tests keep -O0), on "
        f"the same {POINTS} random points per spec (the twin's check ranges). "
        "Time per call = criterion's median time per iteration / "
        f"{POINTS}. The outputs differ in form: the macro writes the sparse nonzeros (Jacobian) "
        "and the sparse lower triangle (Hessian), the C twins dense matrices (the dense "
        "Jacobian, the full dense Hessian). Hessians are of the weighted sum over the outputs "
        "(random weights for the dynamics). `full_stage` = value, Jacobian and Hessian of "
        "dynamics, stage cost, state path rows (double integrator only) and the barrier for each "
        "of the 5 obstacles.",
        "",
        f"Machine: {os.cpu_count()} CPUs ({cpu_model()}), shared; load average "
        f"{args.load_before} before and {args.load_after} after the run.",
        "",
        f"| spec | function | macro (ns/call) | CasADi C -{level} (ns/call) | C / macro |",
        "|---|---|---|---|---|",
    ]
    for spec, f, m, c in rows:
        lines.append(f"| {spec} | {f} | {m:.1f} | {c:.1f} | {c / m:.2f} |")
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.docs:
        replace_section(args.docs, SECTION, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
