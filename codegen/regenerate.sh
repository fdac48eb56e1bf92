#!/usr/bin/env bash
# Regenerates codegen/generated/ (C code, manifest) and codegen/fixtures/ (IPOPT fixtures).
# Usage, from anywhere: bash codegen/regenerate.sh [extra arguments for generate.py]
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$HERE/.venv"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
"$VENV/bin/pip" install --quiet --disable-pip-version-check -r "$HERE/requirements.txt"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
cd "$HERE/.."
"$VENV/bin/python" codegen/generate.py "$@"
