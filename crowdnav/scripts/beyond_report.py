"""Writes the tables of `crowdnav/scripts/beyond.sh` as markdown, from its output directory.

    python3 crowdnav/scripts/beyond_report.py DIR [--wall-time S] [--command CMD]

One table per robot: every setting and row with success, collision and timeout rates,
navigation time, solver failures per episode, discomfort, mean minimum separation, jerk and
braking time (the columns of `summary.csv`), then the paired tests of `compare.txt` in which
one row wins more cases than the other beyond chance (p < 0.05).
"""

import argparse
import csv
import json
import os

SETTINGS = ["circle-5", "circle-10", "circle-20", "square-5", "visible-5", "random-5"]
ROBOTS = ["double-integrator", "unicycle"]
COLUMNS = [("success", "S", 3), ("collision", "C", 3), ("timeout", "TO", 3),
           ("nav_time", "T (s)", 2), ("fs", "FS", 3), ("danger_frequency", "disc", 3),
           ("mean_min_dist", "minsep (m)", 3), ("jerk", "jerk", 2), ("brake_time", "brake (s)", 2)]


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


def significant(path):
    """The lines of compare.txt with p < 0.05."""
    out = []
    with open(path) as f:
        lines = f.read().splitlines()
    for line in lines[1:]:
        fields = line.split()
        try:
            p = float(fields[-1])
        except (ValueError, IndexError):
            continue
        if p < 0.05:
            out.append(line)
    return lines[:1], out


def robot_section(root, robot):
    lines = [f"### {robot}", "",
             "| setting | controller | " + " | ".join(c[1] for c in COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    paired = []
    for setting in SETTINGS:
        d = os.path.join(root, f"{robot}-{setting}")
        if not os.path.exists(os.path.join(d, "summary.csv")):
            continue
        with open(os.path.join(d, "settings.json")) as f:
            cases = json.load(f)["cases"]
        with open(os.path.join(d, "summary.csv")) as f:
            for row in csv.DictReader(f):
                name = row["controller"] + (f" {row['gamma']}" if row["gamma"] else "")
                cells = " | ".join(cell(row[k], n) for k, _, n in COLUMNS)
                lines.append(f"| {setting} | {name} | {cells} |")
        header, sig = significant(os.path.join(d, "compare.txt"))
        paired.append((setting, cases, header, sig))
    lines += ["", "Paired differences beyond chance (exact McNemar, p < 0.05):", ""]
    for setting, cases, header, sig in paired:
        lines.append(f"- {setting} ({cases} cases): " + ("none" if not sig else ""))
        if sig:
            lines += ["", "      " + header[0]] + ["      " + s for s in sig] + [""]
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--wall-time", type=int)
    ap.add_argument("--command", default="bash crowdnav/scripts/beyond.sh")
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
        out += [""] + robot_section(args.dir, robot)
    print("\n".join(out))


if __name__ == "__main__":
    main()
