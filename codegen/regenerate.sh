#!/usr/bin/env bash
# Regenerates codegen/twins/<model>/ (C code, manifest, IPOPT fixtures) from codegen/exports/.
# Usage, from anywhere: bash codegen/regenerate.sh [extra arguments for generate.py]
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$HERE/.venv"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
"$VENV/bin/pip" install --quiet --disable-pip-version-check -r "$HERE/requirements.txt"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
# Relative paths in the arguments are the caller's: generate.py finds its own files itself.
"$VENV/bin/python" "$HERE/generate.py" "$@"
