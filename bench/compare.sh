#!/usr/bin/env bash
# Side-by-side solver benchmark on closed-loop CrowdNav MPC instances: our SQP and RTI against
# OpEn (PANOC inside an augmented Lagrangian method, the crate optimization_engine) and IPOPT
# (CasADi nlpsol), warm and cold, on exactly the same instances and starting points.
#
# Usage, from anywhere:
#   bash bench/compare.sh [--cases K] [--repeat R] [--ipopt-repeat R2] [--ipopt-tol TOL]
#                         [--no-open] [--open-epsilon E] [--docs]
#
#   --cases K         CrowdNav test cases 0..K per robot and controller (default 10)
#   --repeat R        timed replays per instance of our SQP and RTI (default 5)
#   --ipopt-repeat R2 IPOPT solves per instance and start (default 1)
#   --ipopt-tol TOL   IPOPT `tol` and `constr_viol_tol` (default 1e-6, our KKT tolerances;
#                     the fixtures use 1e-10)
#   --no-open         skip OpEn's replays (no table "Peers in one run")
#   --open-epsilon E  OpEn's inner tolerance (default 1e-4, bench/src/open.rs SETTINGS)
#   --docs            write the tables into docs/performance.md, section
#                     "Solvers side by side (closed-loop instances)"
#
# Steps: builds and runs the `bench` crate's `solver-bench` (closed loop of the registry's
# controllers, recording every solve, our timings and OpEn's), runs
# codegen/bench_ipopt.py on the recorded instances, then bench/report.py prints the tables.
# Outputs go to bench/out/ (instances.json, ours.json, bicycle.json, ipopt.json, report.md).
# Cargo uses $CARGO_TARGET_DIR, default <repo>/target-bench. Needs codegen/.venv; when it is
# missing it is created as codegen/regenerate.sh does (venv + requirements.txt only).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

CASES=10
REPEAT=5
IPOPT_REPEAT=1
IPOPT_TOL=1e-6
DOCS=()
OPEN=()
while [ $# -gt 0 ]; do
    case "$1" in
        --cases) CASES="$2"; shift 2 ;;
        --repeat) REPEAT="$2"; shift 2 ;;
        --ipopt-repeat) IPOPT_REPEAT="$2"; shift 2 ;;
        --ipopt-tol) IPOPT_TOL="$2"; shift 2 ;;
        --no-open) OPEN+=(--no-open); shift ;;
        --open-epsilon) OPEN+=(--open-epsilon "$2"); shift 2 ;;
        --docs) DOCS=(--docs docs/performance.md); shift ;;
        *) echo "unknown argument: $1" >&2; exit 2 ;;
    esac
done
COMMAND="bash bench/compare.sh --cases $CASES --repeat $REPEAT --ipopt-repeat $IPOPT_REPEAT --ipopt-tol $IPOPT_TOL${OPEN:+ ${OPEN[*]}}${DOCS:+ --docs}"

export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target-bench}"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
VENV="$ROOT/codegen/.venv"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --disable-pip-version-check -r codegen/requirements.txt
fi
OUT="$ROOT/bench/out"
mkdir -p "$OUT"

REVISION="git $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . ':!docs' 2>/dev/null || echo ' with uncommitted changes in the tree')"
cargo build --release -p bench --bin solver-bench
LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
"$CARGO_TARGET_DIR/release/solver-bench" --cases "$CASES" --repeat "$REPEAT" \
    --instances "$OUT/instances.json" --timings "$OUT/ours.json" --bicycle "$OUT/bicycle.json" \
    "${OPEN[@]}" | tee "$OUT/solver-bench.txt"
"$VENV/bin/python" codegen/bench_ipopt.py "$OUT/instances.json" -o "$OUT/ipopt.json" \
    --repeat "$IPOPT_REPEAT" --ipopt "tol=$IPOPT_TOL" --ipopt "constr_viol_tol=$IPOPT_TOL"
LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg)"
"$VENV/bin/python" bench/report.py --ours "$OUT/ours.json" --ipopt "$OUT/ipopt.json" \
    --bicycle "$OUT/bicycle.json" \
    --command "$COMMAND" --revision "$REVISION" --load-before "$LOAD_BEFORE" --load-after "$LOAD_AFTER" \
    "${DOCS[@]}" | tee "$OUT/report.md"
