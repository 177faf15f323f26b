#!/usr/bin/env bash
# Regenerates the pinned reference results of tests/regression_chen2023.rs:
#   tests/reference/chen2023/{summary.json, indices_paper5_n16.json, sweep_paper5_120.csv,
#   optimum_paper5_120_budget70.json} and tests/reference/default/summary.json.
# Dev script (needs python3 for trimming the JSON). Run it only when an issue allows the
# reference case's numbers to move, and say in tests/regression_chen2023.rs by how much.
# Usage: tools/repin.sh [path/to/rocs]   (default: target/release/rocs, built first)
set -euo pipefail
cd "$(dirname "$0")/.."
ROCS=${1:-}
if [ -z "$ROCS" ]; then
  cargo build --release --quiet
  ROCS=target/release/rocs
fi
ROCS=$(realpath "$ROCS")
OUT=$(mktemp -d)
P=(--set simulation.time_step=0.001 --set line.elements_per_span=8)
(cd "$OUT" &&
  "$ROCS" simulate "${P[@]}" --no-plots --out sim >/dev/null &&
  "$ROCS" sensitivity "${P[@]}" -n 16 --space paper5 --speed 90,150 --out sob >/dev/null &&
  "$ROCS" sweep "${P[@]}" --space paper5 --steps 5 --speed 120 --out sw >/dev/null &&
  "$ROCS" optimize "${P[@]}" --speed 120 --budget 70 --out opt >/dev/null &&
  "$ROCS" simulate --no-plots --out default >/dev/null)
python3 - "$OUT" <<'PY'
import json, shutil, sys
out = sys.argv[1]
def keep(src, dst, keys):
    d = json.load(open(f"{out}/{src}"))
    json.dump({k: d[k] for k in keys}, open(dst, "w"), indent=1)
ref = "tests/reference"
keep("sim/summary.json", f"{ref}/chen2023/summary.json", ["speeds", "evaluation_window_m"])
keep("sob/indices.json", f"{ref}/chen2023/indices_paper5_n16.json", ["results"])
shutil.copy(f"{out}/sw/sweep.csv", f"{ref}/chen2023/sweep_paper5_120.csv")
shutil.copy(f"{out}/opt/optimum.json", f"{ref}/chen2023/optimum_paper5_120_budget70.json")
keep("default/summary.json", f"{ref}/default/summary.json", ["speeds", "evaluation_window_m"])
PY
rm -rf "$OUT"
git diff --stat -- tests/reference
