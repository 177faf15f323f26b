#!/usr/bin/env bash
# Checks a rocs report in a real headless browser (Debian's chromium, driven by playwright-core):
# every figure present and rendered with a non-zero size, no console errors, no network requests;
# saves a full-page screenshot.
#
#   scripts/check_report.sh out/reproduce/report/index.html [screenshot.png]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
report=$(realpath "${1:?usage: scripts/check_report.sh REPORT.html [SCREENSHOT.png]}")
shot=$(realpath -m "${2:-$(dirname "$report")/screenshot.png}")

if ! command -v chromium >/dev/null 2>&1; then
  echo "installing Debian's chromium"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
node_dir="$here/.node"
if [ ! -d "$node_dir/node_modules/playwright-core" ]; then
  echo "installing playwright-core (drives the system chromium; downloads no browser)"
  mkdir -p "$node_dir"
  (cd "$node_dir" && npm install --silent --no-audit --no-fund playwright-core@1 >/dev/null)
fi
NODE_PATH="$node_dir/node_modules" node "$here/check_report.mjs" "$report" "$shot"
