#!/usr/bin/env bash
# Beyond the paper: the controllers in harder crowds than the paper's one setting.
#
# Usage, from anywhere:
#   bash crowdnav/scripts/beyond.sh [--cases N] [--jobs J] [--out DIR]
#
#   --cases N   test cases 0..N per table (default 500, the paper's)
#   --jobs J    worker threads per table (default: every core)
#   --out DIR   output directory (default out/beyond)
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
# Writes DIR/<robot>-<setting>/ (the table's cases.jsonl, summary.csv, settings.json, and
# compare.txt: `crowdnav compare`'s paired tests of every pair of rows) and DIR/beyond.md, the
# tables by setting with the wall time of the grid (crowdnav/scripts/beyond_report.py).
# Each table can also be sharded across machines (`crowdnav table --shard`, crowdnav/README.md).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"

CASES=500
JOBS=()
OUT=out/beyond
while [ $# -gt 0 ]; do
    case "$1" in
        --cases) CASES="$2"; shift 2 ;;
        --jobs) JOBS=(--jobs "$2"); shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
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
mkdir -p "$OUT"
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
        "$BIN" table --robot "$robot" --controllers "$controllers" --gammas 0.08 \
            --cases "$CASES" "${JOBS[@]}" --no-progress --out "$dir" "${extra[@]}" | tail -n 1
        "$BIN" compare "$dir" > "$dir/compare.txt"
    done
done

python3 crowdnav/scripts/beyond_report.py "$OUT" --wall-time $(( $(date +%s) - START )) \
    --command "bash crowdnav/scripts/beyond.sh --cases $CASES" > "$OUT/beyond.md"
echo "wrote $OUT/beyond.md"
