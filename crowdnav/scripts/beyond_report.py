"""Writes the tables of `crowdnav/scripts/beyond.sh` as markdown, from its output directory.

    python3 crowdnav/scripts/beyond_report.py DIR [--wall-time S] [--command CMD] [--plots P]

One table per robot: every setting and row with success, collision and timeout rates,
navigation time, solver failures per episode, discomfort, mean minimum separation, jerk and
braking time (the columns of `summary.csv`); then how the episodes that fail end (collisions
and timeouts, how many of them had a failed solve, and the collisions within the first 2 s,
counted from `cases.jsonl`); then the paired tests of `compare.txt` below p = 0.05, of success
(exact McNemar) and of the metrics on the cases both rows succeeded in (Wilcoxon signed-rank);
then the figure of each setting (`pick.json`, `P/<robot>-<setting>.svg`, P = `plots` unless
given), with the rule that chose its case and how each row's episode ended there.
"""

import argparse
import csv
import json
import os
import re

SETTINGS = ["circle-5", "circle-10", "circle-20", "square-5", "visible-5", "random-5"]
ROBOTS = ["double-integrator", "unicycle"]
COLUMNS = [("success", "S", 3), ("collision", "C", 3), ("timeout", "TO", 3),
           ("nav_time", "T (s)", 2), ("fs", "FS", 3), ("danger_frequency", "disc", 3),
           ("mean_min_dist", "minsep (m)", 3), ("jerk", "jerk", 2), ("brake_time", "brake (s)", 2)]
EARLY = 2.0


def cell(value, digits):
    try:
        return f"{float(value):.{digits}f}"
    except ValueError:
        return value or "-"


def describe(settings):
    parts = [f"{settings['crossing']} crossing", f"{settings['humans']} humans"]
    if settings.get("circle_radius") is not None:
        parts.append(f"circle of {settings['circle_radius']:g} m")
    if settings["visible"]:
        parts.append("visible robot")
    if settings["randomize_attributes"]:
        parts.append("random attributes")
    slots = [o["value"] for o in settings["overrides"] if o["name"] == "slots"]
    parts.append(f"{int(slots[0]) if slots else 5} slots")
    return ", ".join(parts)


def label(rec):
    return rec["controller"] + (f" {rec['gamma']:.2f}" if rec["gamma"] is not None else "")


def sections(path):
    """compare.txt's tables (success, then metrics), each as its header and data lines."""
    with open(path) as f:
        blocks = f.read().split("\n\n")
    out = []
    for block in blocks:
        lines = [l for l in block.splitlines() if l and not l.startswith("On the cases")]
        # The header starts with "A", the legend with "cases:", data lines with a row's name.
        data = [l for l in lines[1:] if not l.startswith(("cases:", "not compared"))]
        out.append((lines[:1], data))
    return out


def significant(lines):
    """The lines whose last field, the p-value, is below 0.05."""
    out = []
    for line in lines:
        try:
            p = float(line.split()[-1])
        except (ValueError, IndexError):
            continue
        if p < 0.05:
            out.append(line)
    return out


def endings(path):
    """label -> counts of collisions and timeouts, with a failed solve, and early collisions."""
    counts = {}
    with open(path) as f:
        for line in f:
            if not line.strip():
                continue
            rec = json.loads(line)
            c = counts.setdefault(label(rec), dict.fromkeys(["C", "C fs", "C early", "TO",
                                                             "TO fs"], 0))
            failed = rec["failures"] > 0
            if rec["outcome"] == "collision":
                c["C"] += 1
                c["C fs"] += failed
                c["C early"] += rec["time"] <= EARLY + 1e-9
            elif rec["outcome"] == "timeout":
                c["TO"] += 1
                c["TO fs"] += failed
    return counts


def figure_check(d, pick):
    """How `crowdnav plot`'s episodes (plot.txt) differ from the table's, as text; '' if not."""
    path = os.path.join(d, "plot.txt")
    if not os.path.exists(path):
        return "plot.txt is missing"
    wrong = []
    with open(path) as f:
        for line in f:
            m = re.match(r"(.+?) {2,}(success|collision|timeout) ", line)
            if not m:
                continue
            name = re.sub(r" \(gamma (\S+)\)", r" \1", m.group(1).strip())
            want = pick["rows"].get(name, {}).get("outcome")
            if want != m.group(2):
                wrong.append(f"{name}: {m.group(2)} in the figure, {want} in the table")
    return "; ".join(wrong)


def table_lines(root, robot):
    lines = ["| setting | controller | " + " | ".join(c[1] for c in COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    for setting, d in present(root, robot):
        with open(os.path.join(d, "summary.csv")) as f:
            for row in csv.DictReader(f):
                name = row["controller"] + (f" {row['gamma']}" if row["gamma"] else "")
                cells = " | ".join(cell(row[k], n) for k, _, n in COLUMNS)
                lines.append(f"| {setting} | {name} | {cells} |")
    return lines


def endings_lines(root, robot):
    lines = ["How the failed episodes end, counted from `cases.jsonl` (of 500 or `--cases`): "
             f"collisions (C), those with a failed solve (and so a brake) before them (C FS), "
             f"those within the first {EARLY:g} s (C early); timeouts (TO) and those with a "
             "failed solve (TO FS).", "",
             "| setting | controller | C | C FS | C early | TO | TO FS |",
             "|---|---|---|---|---|---|---|"]
    for setting, d in present(root, robot):
        for name, c in endings(os.path.join(d, "cases.jsonl")).items():
            lines.append(f"| {setting} | {name} | {c['C']} | {c['C fs']} | {c['C early']} | "
                         f"{c['TO']} | {c['TO fs']} |")
    return lines


def paired_lines(root, robot):
    lines = ["Paired differences beyond chance (p < 0.05): success (exact McNemar), then the "
             "metrics on the cases both rows succeeded in (Wilcoxon signed-rank, d = A - B):", ""]
    for setting, d in present(root, robot):
        with open(os.path.join(d, "settings.json")) as f:
            cases = json.load(f)["cases"]
        found = [(h, significant(data)) for h, data in sections(os.path.join(d, "compare.txt"))]
        found = [(h, s) for h, s in found if s]
        lines.append(f"- {setting} ({cases} cases):" + (" none" if not found else ""))
        for header, sig in found:
            lines += [""] + ["      " + s for s in header + sig]
        if found:
            lines.append("")
    return lines


def figure_lines(root, robot, plots):
    lines = [f"Figures (`crowdnav plot`, every row, circles every 4 s; the rule of "
             "`beyond_pick.py` chose the case):", ""]
    for setting, d in present(root, robot):
        path = os.path.join(d, "pick.json")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            pick = json.load(f)
        ends = ", ".join(f"{name} {r['outcome']} ({r['time']:.1f} s)"
                         for name, r in pick["rows"].items())
        check = figure_check(d, pick)
        note = f" **The figure differs from the table: {check}.**" if check else ""
        lines.append(f"- {setting}, case {pick['case']} ({pick['rule']}): {ends}. "
                     f"[{robot}-{setting}.svg]({plots}/{robot}-{setting}.svg){note}")
    return lines


def present(root, robot):
    """(setting, directory) of every setting with a finished table."""
    for setting in SETTINGS:
        d = os.path.join(root, f"{robot}-{setting}")
        if os.path.exists(os.path.join(d, "summary.csv")):
            yield setting, d


def robot_section(root, robot, plots):
    return ([f"### {robot}", ""] + table_lines(root, robot) + [""] + endings_lines(root, robot)
            + [""] + paired_lines(root, robot) + [""] + figure_lines(root, robot, plots))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--wall-time", type=int)
    ap.add_argument("--command", default="bash crowdnav/scripts/beyond.sh")
    ap.add_argument("--plots", default="plots", help="where the links find the figures")
    args = ap.parse_args()
    out = ["Command (from the repository root):", "", f"    {args.command}", ""]
    for setting in SETTINGS:
        p = os.path.join(args.dir, f"double-integrator-{setting}", "settings.json")
        if os.path.exists(p):
            with open(p) as f:
                out.append(f"- {setting}: {describe(json.load(f))}")
    if args.wall_time is not None:
        out += ["", f"Wall time of the grid: {args.wall_time} s."]
    for robot in ROBOTS:
        out += [""] + robot_section(args.dir, robot, args.plots)
    print("\n".join(out))


if __name__ == "__main__":
    main()
