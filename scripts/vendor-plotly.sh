#!/usr/bin/env bash
# Copy plotly.js from the installed (pinned) plotly Python package to
# frontend/vendor/plotly.min.js, for serving frontend/ from another web server (the backend
# serves the package's file itself). Refuses a plotly.js other than the version the UI asks
# for (PLOTLY_JS_VERSION in frontend/js/curve_plot.js). Idempotent; the copy is git-ignored
# (4.8 MB). Usage: scripts/vendor-plotly.sh [PYTHON]
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${1:-.venv/bin/python}"
[ -x "$PY" ] || PY=python3
src="$("$PY" -c 'import pathlib, plotly; print(pathlib.Path(plotly.__file__).parent / "package_data" / "plotly.min.js")')"
[ -f "$src" ] || { echo "plotly.min.js not found in the plotly package ($src)" >&2; exit 1; }
wanted="$(sed -n 's/^export const PLOTLY_JS_VERSION = "\(.*\)";$/\1/p' frontend/js/curve_plot.js)"
found="$(sed -n '2s/^\* plotly\.js v//p' "$src")"
if [ "$found" != "$wanted" ]; then
  echo "the installed plotly package has plotly.js $found; the UI asks for $wanted" \
       "(pyproject.toml pins the package: reinstall with make install)" >&2
  exit 1
fi
mkdir -p frontend/vendor
dest=frontend/vendor/plotly.min.js
if ! cmp -s "$src" "$dest" 2>/dev/null; then
  cp "$src" "$dest"
  echo "copied plotly.js $found: $src -> $dest"
fi
