"""Picks the case of a `crowdnav/scripts/beyond.sh` table that its figure shows.

    python3 crowdnav/scripts/beyond_pick.py DIR

The rule: the first case in which Ours and SCMPC-CBF end differently (one succeeds, collides
or times out and the other does not do the same); where they never do, the case in which Ours
comes closest to a human (the smallest minimum separation, the first of equals). Writes
DIR/pick.json (the case, the rule that chose it and every row's outcome and time in it) and
prints the case.
"""

import argparse
import json
import os

FIRST_DIFFERENT = "first case where Ours and SCMPC-CBF end differently"
CLOSEST = "Ours and SCMPC-CBF end alike in every case; the case where Ours comes closest to a human"


def label(rec):
    return rec["controller"] + (f" {rec['gamma']:.2f}" if rec["gamma"] is not None else "")


def read_cases(path):
    """case -> label -> record, in the file's row order."""
    cases = {}
    with open(path) as f:
        for line in f:
            if line.strip():
                rec = json.loads(line)
                cases.setdefault(rec["case"], {})[label(rec)] = rec
    return cases


def row(records, controller):
    found = [r for r in records.values() if r["controller"] == controller]
    return found[0] if found else None


def pick(cases):
    """(case, rule) by the rule of this script's docstring."""
    both = [c for c in sorted(cases) if row(cases[c], "Ours") and row(cases[c], "SCMPC-CBF")]
    if not both:
        raise SystemExit("no case has both an Ours and a SCMPC-CBF record")
    for c in both:
        if row(cases[c], "Ours")["outcome"] != row(cases[c], "SCMPC-CBF")["outcome"]:
            return c, FIRST_DIFFERENT

    def separation(c):
        d = row(cases[c], "Ours")["min_dist"]
        return float("inf") if d is None else d

    return min(both, key=lambda c: (separation(c), c)), CLOSEST


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    args = ap.parse_args()
    cases = read_cases(os.path.join(args.dir, "cases.jsonl"))
    case, rule = pick(cases)
    outcomes = {name: {"outcome": r["outcome"], "time": r["time"], "min_dist": r["min_dist"]}
                for name, r in cases[case].items()}
    with open(os.path.join(args.dir, "pick.json"), "w") as f:
        json.dump({"case": case, "rule": rule, "rows": outcomes}, f, indent=2)
        f.write("\n")
    print(case)


if __name__ == "__main__":
    main()
