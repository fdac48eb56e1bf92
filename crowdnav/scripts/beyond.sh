#!/usr/bin/env bash
# Beyond the paper: the controllers in harder crowds than the paper's one setting.
#
# Usage, from anywhere:
#   bash crowdnav/scripts/beyond.sh [--cases N] [--jobs J] [--out DIR] [--from-tables]
#
#   --cases N       test cases 0..N per table (default 500, the paper's)
#   --jobs J        worker threads per table (default: every core)
#   --out DIR       output directory (default out/beyond)
#   --from-tables   run no table: take those already in DIR (an earlier run with the same
#                   --cases) and redo the paired tests, the figures and the report (which
#                   then records no wall time)
#
# For both robots, the four MPC controllers at gamma 0.08 (and ORCA on the double integrator's
# tables, where the robot is holonomic), each MPC controller with one obstacle slot per human:
#   circle-5    circle crossing, 5 humans (the paper's setting)
#   circle-10   circle crossing, 10 humans (`--set slots=10`)
#   circle-20   circle crossing, 20 humans on a circle of 6 m (`--circle-radius 6`,
#               `--set slots=20`), as CrowdNav++ runs 20 humans
#   square-5    square crossing, 5 humans
#   visible-5   circle crossing, 5 humans who see the robot and avoid it
#   random-5    circle crossing, 5 humans with random radius and preferred speed
# Writes DIR/<robot>-<setting>/ (the table's cases.jsonl, summary.csv, settings.json,
# compare.txt: `crowdnav compare`'s paired tests of every pair of rows, and pick.json: the case
# its figure shows, chosen by crowdnav/scripts/beyond_pick.py), DIR/plots/<robot>-<setting>.svg
# and .png (`crowdnav plot` of that case, every controller of the table, circles every 4 s) and
# DIR/beyond.md, the tables by setting with the wall time of the grid and links to the
# figures (crowdnav/scripts/beyond_report.py).
# Each table can also be sharded across machines (`crowdnav table --shard`, crowdnav/README.md).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"

CASES=500
JOBS=()
OUT=out/beyond
FROM_TABLES=
while [ $# -gt 0 ]; do
    case "$1" in
        --cases) CASES="$2"; shift 2 ;;
        --jobs) JOBS=(--jobs "$2"); shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        --from-tables) FROM_TABLES=1; shift ;;
        *) echo "unknown argument: $1" >&2; exit 2 ;;
    esac
done
[[ "$CASES" =~ ^[1-9][0-9]*$ ]] || { echo "--cases must be a positive integer, got $CASES" >&2; exit 2; }

# $CROWDNAV_BIN, when set, is the binary to run (any build of this tree: results do not depend
# on the profile); otherwise the release build is made.
BIN="${CROWDNAV_BIN:-}"
if [ -z "$BIN" ]; then
    cargo build --release -p crowdnav --bin crowdnav
    BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/crowdnav"
fi
mkdir -p "$OUT/plots"
START=$(date +%s)

setting_args() {
    case "$1" in
        circle-5) echo "" ;;
        circle-10) echo "--humans 10 --set slots=10" ;;
        circle-20) echo "--humans 20 --circle-radius 6 --set slots=20" ;;
        square-5) echo "--crossing square" ;;
        visible-5) echo "--visible" ;;
        random-5) echo "--randomize-attributes" ;;
    esac
}

for robot in double-integrator unicycle; do
    controllers=mpc-dc,mpc-d-cbf,scmpc-cbf,ours
    [ "$robot" = double-integrator ] && controllers="orca,$controllers"
    for setting in circle-5 circle-10 circle-20 square-5 visible-5 random-5; do
        dir="$OUT/$robot-$setting"
        read -ra extra <<<"$(setting_args "$setting")"
        echo "== $robot $setting"
        if [ -n "$FROM_TABLES" ]; then
            ran=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["cases"])' \
                "$dir/settings.json")
            [ "$ran" = "$CASES" ] || {
                echo "$dir ran $ran cases, not --cases $CASES" >&2; exit 2; }
        else
            "$BIN" table --robot "$robot" --controllers "$controllers" --gammas 0.08 \
                --cases "$CASES" "${JOBS[@]}" --no-progress --out "$dir" "${extra[@]}" | tail -n 1
        fi
        "$BIN" compare "$dir" > "$dir/compare.txt"
        case=$(python3 crowdnav/scripts/beyond_pick.py "$dir")
        tmp="$OUT/plots/.case"
        rm -rf "$tmp"
        "$BIN" plot --robot "$robot" --controllers "$controllers" --gamma 0.08 --case "$case" \
            --label-every 4 --out "$tmp" "${extra[@]}" > "$dir/plot.txt"
        mv "$tmp"/case*.svg "$OUT/plots/$robot-$setting.svg"
        mv "$tmp"/case*.png "$OUT/plots/$robot-$setting.png"
        rmdir "$tmp"
        echo "   figure: case $case, $OUT/plots/$robot-$setting.svg"
    done
done

wall=(--wall-time $(( $(date +%s) - START )))
[ -n "$FROM_TABLES" ] && wall=()
python3 crowdnav/scripts/beyond_report.py "$OUT" "${wall[@]}" \
    --command "bash crowdnav/scripts/beyond.sh --cases $CASES" > "$OUT/beyond.md"
echo "wrote $OUT/beyond.md"
