"""Tables of the side-by-side solver benchmark (bench/compare.sh).

    python bench/report.py --ours OURS.json --ipopt IPOPT.json [--bicycle BICYCLE.json]
                           [--command CMD] [--load-before L] [--load-after L]
                           [--docs docs/performance.md]

OURS.json is written by `solver-bench` (bench/src/main.rs), IPOPT.json by
codegen/bench_ipopt.py on the instances solver-bench wrote. Prints, per robot x controller and
overall, the median and p99 wall time per solver (our SQP and RTI: median over the replays of
each instance; IPOPT warm and cold: IPOPT's t_wall_total, median over its repeats), the ratios
IPOPT / ours; when solver-bench replayed the instances with OpEn too (OURS.json has an `open`
field per instance), the table "Peers in one run" (our SQP and RTI, OpEn and warm IPOPT, with
OpEn / SQP); the agreement of the first input u0 where both solvers succeeded; then our
cold solves against our warm ones, the QP time per SQP iteration per backend and each phase's
share of the solve time (from the replay with the solver's timers on), and with --bicycle
BICYCLE.json (solver-bench --bicycle) the same for the bicycle example. With --docs
the same text replaces the section "Solvers side by side (closed-loop instances)" of that file,
or is appended when the file has no such section; the rest of the file is left as it is.
"""

import argparse
import json
import os
import platform
import re
import sys

import numpy as np

from common import cpu_model, replace_section

SECTION = "## Solvers side by side (closed-loop instances)"


def pct(v, q):
    return float(np.percentile(v, q)) if len(v) else float("nan")


def ms(v):
    return "-" if not np.isfinite(v) else (f"{v * 1e3:.2f}" if v >= 1e-3 else f"{v * 1e3:.3f}")


def ratio(a, b):
    return "-" if not (np.isfinite(a) and np.isfinite(b) and b > 0) else f"{a / b:.1f}"


def du(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def machine():
    return os.cpu_count(), cpu_model()


def build(ours, ipopt):
    rows = ours["instances"]
    ip = {r["id"]: r for r in ipopt["instances"]}
    if len(ip) != len(rows) or any(r["id"] not in ip for r in rows):
        raise SystemExit(f"IPOPT results ({len(ip)}) do not match our instances ({len(rows)})")
    for r in rows:
        r["ipopt"] = ip[r["id"]]
        if r["ipopt"]["spec"] != r["spec"]:
            raise SystemExit(f"instance {r['id']}: spec {r['spec']} vs {r['ipopt']['spec']}")
    groups = []
    for robot in ("double integrator", "unicycle"):
        for ctrl in ("MPC-DC", "MPC-D-CBF", "SCMPC-CBF", "Ours"):
            sel = [r for r in rows if r["robot"] == robot and r["controller"] == ctrl]
            if sel:
                groups.append((robot, ctrl, sel))
    groups.append(("all", "", rows))
    return groups


def times(sel):
    return {
        "sqp": [r["sqp"]["t_median"] for r in sel],
        "rti": [r["rti"]["t_median"] for r in sel],
        "warm": [r["ipopt"]["warm"]["t_wall_total"] for r in sel],
        "cold": [r["ipopt"]["cold"]["t_wall_total"] for r in sel],
    }


def quantiles(sel, *replays):
    """Median and p99 (`s[k][50]`, `s[k][99]`) of every time of `times(sel)` and of the further
    replays `replays` of ours.json (each instance's median)."""
    t = dict(times(sel), **{k: [r[k]["t_median"] for r in sel] for k in replays})
    return {k: {q: pct(v, q) for q in (50, 99)} for k, v in t.items()}


def med_p99(s, keys):
    """The cells "median | p99" in ms of the solvers `keys` of `quantiles`."""
    return " | ".join(f"{ms(s[k][50])} | {ms(s[k][99])}" for k in keys)


def timing_table(groups):
    out = ["| robot | controller | inst. | solved SQP / RTI / IPOPT w / c "
           "| SQP med | SQP p99 | RTI med | RTI p99 | IPOPT warm med | p99 | IPOPT cold med "
           "| p99 | warm/SQP med | warm/SQP p99 | cold/SQP med | warm/RTI med |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, ctrl, sel in groups:
        s = quantiles(sel)
        solved = "{} / {} / {} / {}".format(
            sum(r["sqp"]["success"] for r in sel), sum(r["rti"]["success"] for r in sel),
            sum(r["ipopt"]["warm"]["success"] for r in sel),
            sum(r["ipopt"]["cold"]["success"] for r in sel))
        out.append(
            f"| {robot} | {ctrl} | {len(sel)} | {solved} "
            f"| {med_p99(s, ('sqp', 'rti', 'warm', 'cold'))} "
            f"| {ratio(s['warm'][50], s['sqp'][50])} "
            f"| {ratio(s['warm'][99], s['sqp'][99])} | {ratio(s['cold'][50], s['sqp'][50])} "
            f"| {ratio(s['warm'][50], s['rti'][50])} |")
    return out


def has_clarabel(rows):
    return all("clarabel" in r and r.get("profile_clarabel") for r in rows)


def clarabel_table(groups):
    """Our SQP with the default (structured) backend and with Clarabel alone on the same
    instances: solved counts, median and p99 wall time, their ratios, and warm IPOPT over the
    SQP with Clarabel alone."""
    out = ["| robot | controller | inst. | solved structured / Clarabel | SQP med | SQP p99 "
           "| Clarabel med | Clarabel p99 | Clarabel/SQP med | Clarabel/SQP p99 "
           "| IPOPT warm/Clarabel med | IPOPT warm/Clarabel p99 |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, ctrl, sel in groups:
        s = quantiles(sel, "clarabel")
        solved = "{} / {}".format(sum(r["sqp"]["success"] for r in sel),
                                  sum(r["clarabel"]["success"] for r in sel))
        out.append(
            f"| {robot} | {ctrl} | {len(sel)} | {solved} | {med_p99(s, ('sqp', 'clarabel'))} "
            f"| {ratio(s['clarabel'][50], s['sqp'][50])} "
            f"| {ratio(s['clarabel'][99], s['sqp'][99])} "
            f"| {ratio(s['warm'][50], s['clarabel'][50])} "
            f"| {ratio(s['warm'][99], s['clarabel'][99])} |")
    return out


def clarabel_section(rows, groups):
    """The table of the SQP with Clarabel alone and its QP times; empty for an older run."""
    if not has_clarabel(rows):
        return []
    same = sum(r["sqp"]["status"] == r["clarabel"]["status"] for r in rows)
    close = sum(r["sqp"]["status"] == r["clarabel"]["status"]
                and du(r["sqp"]["u0"], r["clarabel"]["u0"]) <= 1e-6 for r in rows)
    lines = ["", "Our SQP with Clarabel alone (`ClarabelQp`) beside the same SQP with the "
             "default backend (`StructuredQp`: the Riccati interior point, elastic QPs included, "
             "Clarabel for what it does not finish), timed in the same replays (wall time in "
             f"ms); the status is the same on {same} of {len(rows)} instances, and u0 within "
             f"1e-6 on {close} of those:", ""]
    lines += clarabel_table(groups)
    lines += ["", "QP time per SQP iteration with Clarabel alone (its replay with the timers "
              "on; read as the table for the default backend below):", ""]
    lines += backend_table(rows, "profile_clarabel")
    return lines


def has_open(rows):
    """Whether solver-bench replayed every instance with OpEn (older runs and `--no-open`
    have no `open` field)."""
    return bool(rows) and all(r.get("open") for r in rows)


def peers_table(groups):
    """Our SQP and RTI, OpEn and warm IPOPT on the same instances: solved counts, median and
    p99 wall time, and OpEn / SQP at the median and at p99."""
    out = ["| robot | controller | inst. | solved SQP / RTI / OpEn / IPOPT w | SQP med | SQP p99 "
           "| RTI med | RTI p99 | OpEn med | OpEn p99 | IPOPT warm med | IPOPT warm p99 "
           "| OpEn/SQP med | OpEn/SQP p99 |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, ctrl, sel in groups:
        s = quantiles(sel, "open")
        solved = "{} / {} / {} / {}".format(
            sum(r["sqp"]["success"] for r in sel), sum(r["rti"]["success"] for r in sel),
            sum(r["open"]["success"] for r in sel),
            sum(r["ipopt"]["warm"]["success"] for r in sel))
        out.append(
            f"| {robot} | {ctrl} | {len(sel)} | {solved} "
            f"| {med_p99(s, ('sqp', 'rti', 'open', 'warm'))} "
            f"| {ratio(s['open'][50], s['sqp'][50])} | {ratio(s['open'][99], s['sqp'][99])} |")
    return out


def num(v):
    """A setting as the code states it: 1e-4, 0.1, 10, 1e12."""
    if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e5):
        m, e = f"{v:.0e}".split("e")
        return f"{m}e{int(e)}"
    return f"{v:g}"


def open_settings(ours):
    """One sentence on OpEn's version, formulation, settings and tolerances."""
    o = {k: num(v) if isinstance(v, float) else v for k, v in ours["open_settings"].items()}
    return (
        f"OpEn: the crate `{o['crate']}` {o['version']}, {o['method']}, on the NLP our SQP "
        "solves (multiple shooting: states, inputs and slacks as the decision vector; the "
        "constraint rows as `F1(z) in C` with `C` = [0, 0] on the equalities and [0, +inf) on "
        "the inequalities; the variable bounds as PANOC's box `U`), from the same starting point "
        "(our multipliers negated as the ALM's `y`); `epsilon_tolerance` "
        f"{o['epsilon_tolerance']}, `delta_tolerance` {o['delta_tolerance']}, at most "
        f"{o['max_outer_iterations']} outer and {o['max_inner_iterations']} PANOC iterations per "
        f"outer one, {o['max_time_s']} s per solve, L-BFGS memory {o['lbfgs_memory']}, initial "
        f"penalty {o['initial_penalty']} (times {o['penalty_update_factor']} unless the "
        f"infeasibility falls by {o['sufficient_decrease_coefficient']}), initial inner "
        f"tolerance {o['initial_inner_tolerance']} (times "
        f"{o['inner_tolerance_update_factor']} per outer iteration), `Y` = [-{o['y_max']}, "
        f"{o['y_max']}] on the equalities and [-{o['y_max']}, 0] on the inequalities. A success "
        "is OpEn's `Converged` with a largest violation of a constraint row or bound of at most "
        f"{o['max_violation']}, recomputed from our "
        "constraints and bounds at OpEn's point. Wall time: the ALM problem's set-up and "
        f"`AlmOptimizer::solve`, median over {ours['repeat']} replays of each instance, in the "
        "same repetition loop as our SQP and RTI.")


def peers_section(ours, rows, groups):
    """The table "Peers in one run", its settings and OpEn's statuses; empty without OpEn."""
    if not has_open(rows):
        return []
    count = {}
    for r in rows:
        count[r["open"]["status"]] = count.get(r["open"]["status"], 0) + 1
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(count.items(), key=lambda kv: -kv[1]))
    conv = [r for r in rows if r["open"]["converged"]]
    infeasible = sum(not r["open"]["success"] for r in conv)
    verdict = (f"{infeasible} of its {len(conv)} converged solves are not successes (violation "
               "above the tolerance)") if conv else "none of its solves converged"
    lines = ["", "Peers in one run (wall time in ms): our SQP and RTI, OpEn and warm IPOPT on the "
             "same instances and starting points.", "", open_settings(ours), ""]
    lines += peers_table(groups)
    lines += ["", f"OpEn's statuses: {statuses}; {verdict}."]
    return lines


def agreement_table(groups):
    out = ["| robot | controller | both solved (SQP & IPOPT warm) | max abs du0 | median abs du0 "
           "| abs du0 > 1e-3 | max abs du0 vs IPOPT cold | RTI: max abs du0 | RTI: median abs du0 "
           "| per-instance warm/SQP, median | p10 | p90 |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, ctrl, sel in groups:
        both = [r for r in sel if r["sqp"]["success"] and r["ipopt"]["warm"]["success"]]
        d = [du(r["sqp"]["u0"], r["ipopt"]["warm"]["u0"]) for r in both]
        cold = [du(r["sqp"]["u0"], r["ipopt"]["cold"]["u0"]) for r in sel
                if r["sqp"]["success"] and r["ipopt"]["cold"]["success"]]
        rti = [du(r["rti"]["u0"], r["ipopt"]["warm"]["u0"]) for r in sel
               if r["rti"]["success"] and r["ipopt"]["warm"]["success"]]
        rat = [r["ipopt"]["warm"]["t_wall_total"] / r["sqp"]["t_median"] for r in both]
        f = lambda v, fn: f"{fn(v):.1e}" if v else "-"  # noqa: E731
        out.append(
            f"| {robot} | {ctrl} | {len(both)} | {f(d, np.max)} | {f(d, np.median)} "
            f"| {sum(x > 1e-3 for x in d)} | {f(cold, np.max)} | {f(rti, np.max)} "
            f"| {f(rti, np.median)} | {f(rat, np.median) if rat else '-'} "
            f"| {pct(rat, 10):.1f} | {pct(rat, 90):.1f} |")
    return out


def verdict_table(rows):
    """Time and SQP iterations of our SQP by its verdict, beside warm IPOPT on the same
    instances: how long a "yes" and a "no" take."""
    out = ["| our SQP verdict | inst. | SQP iterations med | p99 | SQP med | SQP p99 "
           "| IPOPT warm med | p99 | warm/SQP med | warm/SQP p99 |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for status in sorted({r["sqp"]["status"] for r in rows}):
        sel = [r for r in rows if r["sqp"]["status"] == status]
        it = [r["sqp"]["sqp_iterations"] for r in sel]
        s = quantiles(sel)
        out.append(
            f"| {status} | {len(sel)} | {pct(it, 50):.0f} | {pct(it, 99):.0f} "
            f"| {med_p99(s, ('sqp', 'warm'))} | {ratio(s['warm'][50], s['sqp'][50])} "
            f"| {ratio(s['warm'][99], s['sqp'][99])} |")
    return out


# The solver's phases (ocp_runtime::Phase names) as the tables show them.
PHASES = [("functions", "f, g, c"), ("jacobian", "Jacobian"), ("hessian", "Hessian"),
          ("assembly", "assembly"), ("guessed_qp", "guess answered"),
          ("failed_guess", "guess failed"), ("backend_qp", "backend QPs"),
          ("elastic_qp", "elastic QPs"), ("line_search", "line search"),
          ("restarts", "restarts"), ("other", "other")]
# The QP backends: the guessed active set and the backend, and the phases that hold their QPs,
# for the replay with the default backend ("profile": the structured one, elastic QPs
# included) and with Clarabel alone ("profile_clarabel").
BACKENDS = {
    "profile": [("guessed active set, answered", "guessed_qp"),
                ("guessed active set, not answered", "failed_guess"),
                ("structured: steps, corrections, tight QPs", "backend_qp"),
                ("structured: elastic QPs (with their assembly)", "elastic_qp")],
    "profile_clarabel": [("guessed active set, answered", "guessed_qp"),
                         ("guessed active set, not answered", "failed_guess"),
                         ("Clarabel: steps, corrections, tight QPs", "backend_qp"),
                         ("Clarabel: elastic QPs (with their assembly)", "elastic_qp")],
}


def us(v):
    return "-" if not np.isfinite(v) else f"{v * 1e6:.1f}"


def solved(r):
    return r["sqp"]["success"] if "sqp" in r else r["status"] == "Solved"


def starts(sel):
    """The warm solves of `sel`, and its cold ones that solved and that did not, each with the
    replay of the timers."""
    prof = [r for r in sel if r.get("profile")]
    cold = [r for r in prof if r["cold_start"]]
    return [("warm", [r for r in prof if not r["cold_start"]]),
            ("cold, solved", [r for r in cold if solved(r)]),
            ("cold, not solved", [r for r in cold if not solved(r)])]


def cold_warm_table(groups):
    """Our SQP's cold solves against its warm ones (the timed replays of the main table)."""
    out = ["| robot | controller | warm inst. | warm med | cold inst. | cold med | cold p99 "
           "| cold / warm med | cold solved | med | / warm med | SQP it. med "
           "| cold not solved | med | / warm med | SQP it. med |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for robot, ctrl, sel in groups:
        w = [r["sqp"]["t_median"] for r in sel if not r["cold_start"]]
        c = [r for r in sel if r["cold_start"]]
        tc = [r["sqp"]["t_median"] for r in c]
        wm = pct(w, 50)
        cells = []
        for part in ([r for r in c if solved(r)], [r for r in c if not solved(r)]):
            t = pct([r["sqp"]["t_median"] for r in part], 50)
            it = f"{pct([r['sqp']['sqp_iterations'] for r in part], 50):.0f}" if part else "-"
            cells.append(f"{len(part)} | {ms(t)} | {ratio(t, wm)} | {it}")
        out.append(
            f"| {robot} | {ctrl} | {len(w)} | {ms(wm)} | {len(c)} | {ms(pct(tc, 50))} "
            f"| {ms(pct(tc, 99))} | {ratio(pct(tc, 50), wm)} | {cells[0]} | {cells[1]} |")
    return out


def bicycle_table(bike):
    """The bicycle example's cold steps against its warm ones, and where their time goes."""
    steps = bike["steps"]
    w = [s["t_median"] for s in steps if not s["cold_start"]]
    c = [s["t_median"] for s in steps if s["cold_start"]]
    first = [s["t_median"] for s in steps[:8]]
    out = ["| steps | solved | warm med | warm p99 | cold steps | cold med | cold / warm med "
           "| first 8 steps med | first 8 / warm med |",
           "|---|---|---|---|---|---|---|---|---|",
           f"| {len(steps)} | {sum(s['status'] == 'Solved' for s in steps)} | {ms(pct(w, 50))} "
           f"| {ms(pct(w, 99))} | {len(c)} | {ms(pct(c, 50))} | {ratio(pct(c, 50), pct(w, 50))} "
           f"| {ms(pct(first, 50))} | {ratio(pct(first, 50), pct(w, 50))} |"]
    return out


def backend_table(rows, key="profile"):
    """Per QP backend, in the replay with the timers `key`: its QPs, their time per QP (the
    mean of each instance, median and p99 over the instances that have such QPs), per SQP
    iteration, and its share of solve time."""
    out = ["| start | QPs by | QPs | per SQP it. | time per QP med (us) | p99 (us) "
           "| time per SQP it. (us) | share of solve time |",
           "|---|---|---|---|---|---|---|---|"]
    for start, sel in starts(rows):
        sel = [r for r in sel if r.get(key)]
        total = sum(r[key]["solve_time"] for r in sel)
        its = sum(r[key]["sqp_iterations"] for r in sel)
        for label, phase in BACKENDS[key]:
            tn = [r[key]["phases"][phase] for r in sel]
            n = sum(x[1] for x in tn)
            t = sum(x[0] for x in tn)
            per = [x[0] / x[1] for x in tn if x[1] > 0]
            out.append(
                f"| {start} | {label} | {n} | {n / its if its else float('nan'):.2f} "
                f"| {us(pct(per, 50))} | {us(pct(per, 99))} "
                f"| {us(t / its) if its else '-'} | {100 * t / total if total else 0:.1f} % |")
    return out


def phase_table(groups):
    """Where the time of the replay with the timers goes, per controller and start: each
    phase's share of the summed solve times."""
    head = " | ".join(label for _, label in PHASES)
    out = [f"| robot | controller | start | solves | mean solve (ms) | {head} |",
           "|---|---|---|---|---|" + "---|" * len(PHASES)]
    for robot, ctrl, sel in groups:
        for start, ss in starts(sel):
            if not ss:
                continue
            total = sum(r["profile"]["solve_time"] for r in ss)
            shares = []
            for phase, _ in PHASES:
                t = sum(r["profile"]["phases"][phase][0] for r in ss)
                if phase == "other":
                    # What the timers did not reach: outside their first and last reading.
                    t = total - sum(r["profile"]["phases"][p][0] for r in ss
                                    for p, _ in PHASES if p != "other")
                shares.append(f"{100 * t / total:.1f}" if total else "-")
            out.append(f"| {robot} | {ctrl} | {start} | {len(ss)} | {ms(total / len(ss))} "
                       f"| {' | '.join(shares)} |")
    return out


def timer_overhead(rows):
    prof = [r for r in rows if r.get("profile")]
    on = pct([r["profile"]["wall_on"] for r in prof], 50)
    off = pct([r["profile"]["wall_off"] for r in prof], 50)
    return on, off


def status_lines(rows):
    def count(key):
        c = {}
        for r in rows:
            c[key(r)] = c.get(key(r), 0) + 1
        return ", ".join(f"{k} {v}" for k, v in sorted(c.items(), key=lambda kv: -kv[1]))
    disagree = sum(r["sqp"]["success"] != r["ipopt"]["warm"]["success"] for r in rows)
    return [
        f"- our SQP: {count(lambda r: r['sqp']['status'])}",
        f"- our RTI: {count(lambda r: r['rti']['status'])}",
        f"- IPOPT warm: {count(lambda r: r['ipopt']['warm']['status'])}",
        f"- IPOPT cold: {count(lambda r: r['ipopt']['cold']['status'])}",
        f"- success differs between our SQP and IPOPT warm on {disagree} instances",
    ]


def our_tolerances(ours):
    fields = dict(re.findall(r"(\w+): ([^,}]+)", ours.get("settings", "")))
    names = [("tol_stationarity", "stationarity"), ("tol_feasibility", "feasibility"),
             ("tol_complementarity", "complementarity"), ("qp_tol", "QP tolerance")]
    return ", ".join(f"{label} {fields[k].strip()}" for k, label in names if k in fields)


def section(args, ours, ipopt, groups):
    rows = groups[-1][2]
    n_cpu, model = machine()
    replay_same = sum(
        r["sqp"]["status"] == r["closed_loop"]["status"]
        and du(r["sqp"]["u0"], r["closed_loop"]["u0"]) <= 1e-9 for r in rows)
    cold_starts = sum(r["cold_start"] for r in rows)
    opts = ipopt["ipopt_options"]
    ipopt_opts = ", ".join(f"`{k.replace('ipopt.', '')} {v}`" for k, v in opts.items()
                           if k.startswith("ipopt."))
    lines = [
        SECTION,
        "",
        "Command (from the repository root):",
        "",
        f"    {args.command}",
        "",
        f"Setting: closed-loop CrowdNav episodes (test cases 0..{ours['cases'] - 1}, 5 humans, "
        f"time step 0.2 s, N = 10) for both robots and the four MPC controllers "
        f"(gamma = {ours['gamma']:.2f} where the controller has one), each the registry's own "
        "`MpcController` (shifted warm start, constant-velocity prediction with the registry's "
        "prediction spread, brake and cold restart after a failure, stall escape), every solve "
        f"it makes recorded through its `SolveHook`. Every MPC instance met ({len(rows)}, of which {cold_starts} "
        "cold starts) is solved by each solver from the same starting point: the shifted primal "
        "point and multipliers our solver started from in closed loop (IPOPT warm: "
        "`warm_start_init_point yes`, multipliers in CasADi's signs), or the cold initial guess "
        "(IPOPT cold: `x_k = x_init`, `u = 0`, `zeta = 0`, the fixtures' guess).",
        "",
        f"- Ours: closed-loop `SqpSettings` (`registry::settings()`: {our_tolerances(ours)}); RTI is "
        f"the same with `SqpMode::Rti` (one QP, full step) from the same start. Wall time of "
        f"`OcpSolver::solve()` (`Instant`), median over {ours['repeat']} replays of each instance "
        f"(repetitions in the outer loop). The replay restores the primal point and every "
        f"multiplier (QPs answered from a guessed active set included); it reproduces the "
        f"closed-loop status and u0 (to 1e-9) on {replay_same} of {len(rows)} instances.",
        f"- Source: {args.revision}.",
        f"- IPOPT 3.14 through CasADi 3.8.2 `nlpsol` (MUMPS, SX functions evaluated by CasADi's "
        f"virtual machine, not compiled C), options {ipopt_opts}; IPOPT's own `t_wall_total`, "
        f"median over {ipopt['repeat']} solve(s) per instance.",
        "- p99 is numpy's linear-interpolation percentile over the instances of the row; "
        "ratios are ratios of those statistics. Failed solves are included in the times.",
        "",
        f"Machine: {n_cpu} CPUs ({model}), shared with other builds and benchmarks; load average "
        f"(1, 5, 15 min) {args.load_before} before and {args.load_after} after the run. Both "
        "solvers ran in the same run, one after the other, so the load hits them alike but not "
        "identically; absolute figures are inflated by the load, the ratios less so.",
        "",
        "Wall time (ms):",
        "",
    ]
    lines += timing_table(groups)
    lines += peers_section(ours, rows, groups)
    lines += clarabel_section(rows, groups)
    lines += ["", "First-input agreement (max |du0| over both components) and per-instance time "
              "ratios:", ""]
    lines += agreement_table(groups)
    lines += ["", "Where |du0| > 1e-3 both solvers report success but stopped at different points: "
              "either different local minima of the non-convex problem or the different "
              "tolerances (ours: the closed-loop stationarity 1e-4 and QP tolerance 1e-7; "
              "IPOPT: the `tol` above); the instances are not examined one by one here.", ""]
    lines += ["Time by verdict (wall time in ms; iterations of our SQP):", ""]
    lines += verdict_table(rows)
    lines += ["", "Our SQP's cold solves (first step of an episode, or after a brake: started "
              "from the rollout of the NLP's initial guess) against its warm ones (wall time "
              "in ms, the timed replays above):", ""]
    lines += cold_warm_table(groups)
    on, off = timer_overhead(rows)
    lines += ["", "Where the time goes: one more full-SQP replay of every instance with the "
              "solver's per-phase timers on (`SqpSettings::timers`, `SolveResult::phases`), "
              "apart from the timed replays, whose times stay free of the timers' clock "
              f"readings. Each instance is solved with the timers off and then on, one after "
              f"the other: median {ms(off)} ms off and {ms(on)} ms on. The phases are exclusive: a QP solved inside the line search "
              "(a second-order correction) counts as a QP, not as line search; restarts of "
              "the multistart count whole as restarts; \"other\" is the rest (starting point, "
              "residuals, bookkeeping).", ""]
    lines += ["QP time per SQP iteration, per backend (all instances; time per QP: the mean "
              "of each instance, median and p99 over the instances that have such QPs):", ""]
    lines += backend_table(rows)
    lines += ["", "Share of the solve time per phase (%, summed over the instances of the row):",
              ""]
    bike = [("bicycle example", "", [dict(s, cold_start=s["cold_start"])
                                     for s in args.bike["steps"]])] if args.bike else []
    lines += phase_table(groups + bike)
    if args.bike:
        lines += ["", "The bicycle example (`problems/examples/bicycle.rs`: N 20, two pedestrians, "
                  "`SqpSettings::closed_loop()`), its closed loop run as the example runs it, "
                  f"{ours['repeat']} timed runs (each step's median) and one with the timers "
                  "on (the row \"bicycle example\" above); its first step starts cold (wall "
                  "time in ms):", ""]
        lines += bicycle_table(args.bike)
    lines += ["", "Statuses over all instances:", ""]
    lines += status_lines(rows)
    lines.append("")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--ours", required=True)
    ap.add_argument("--ipopt", required=True)
    ap.add_argument("--command", default="bash bench/compare.sh")
    ap.add_argument("--revision", default="?", help="source revision the binary was built from")
    ap.add_argument("--load-before", default="?")
    ap.add_argument("--load-after", default="?")
    ap.add_argument("--docs", help="markdown file whose section is replaced (or appended)")
    ap.add_argument("--bicycle", help="the bicycle example's steps (solver-bench --bicycle)")
    args = ap.parse_args()
    args.bike = None
    if args.bicycle:
        with open(args.bicycle) as fh:
            args.bike = json.load(fh)
    with open(args.ours) as fh:
        ours = json.load(fh)
    with open(args.ipopt) as fh:
        ipopt = json.load(fh)
    groups = build(ours, ipopt)
    text = section(args, ours, ipopt, groups)
    print(text)
    if args.docs:
        replace_section(args.docs, SECTION, text)
        print(f"updated {args.docs} ({platform.node()})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
