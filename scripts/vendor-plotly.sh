#!/usr/bin/env bash
# Copy plotly.js from the installed plotly Python package to frontend/vendor/plotly.min.js
# (the UI loads it from /vendor/plotly.min.js: no CDN, works offline). Idempotent; the
# copy is git-ignored (4.6 MB). Usage: scripts/vendor-plotly.sh [PYTHON]
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${1:-.venv/bin/python}"
[ -x "$PY" ] || PY=python3
src="$("$PY" -c 'import pathlib, plotly; print(pathlib.Path(plotly.__file__).parent / "package_data" / "plotly.min.js")')"
[ -f "$src" ] || { echo "plotly.min.js not found in the plotly package ($src)" >&2; exit 1; }
mkdir -p frontend/vendor
dest=frontend/vendor/plotly.min.js
if ! cmp -s "$src" "$dest" 2>/dev/null; then
  cp "$src" "$dest"
  echo "copied $src -> $dest"
fi
