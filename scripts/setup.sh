#!/usr/bin/env bash
# Installs what kneeimu needs on Debian 12 (only what is missing), then configures and builds.
# Usage: scripts/setup.sh [BUILD_DIR]   (sourced by demo.sh and test.sh)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"

packages=(cmake g++ make libceres-dev libeigen3-dev libcli11-dev libfmt-dev nlohmann-json3-dev
          libfast-float-dev libgtest-dev libgmock-dev libbenchmark-dev libhdf5-dev chromium
          pybind11-dev python3-dev python3-numpy python3-pytest python3-pandas python3-matplotlib python3-venv)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js and npm (the report's uPlot and its browser test) only where the commands are missing:
# a Node.js from elsewhere (e.g. NodeSource, which bundles npm) is kept as it is.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi

# The HTML report inlines uPlot from npm at build time; the browser test uses playwright-core.
if [ ! -d "$here/node_modules/uplot" ] || [ ! -d "$here/node_modules/playwright-core" ]; then
  echo "setup: installing npm packages (package.json) into node_modules/"
  if [ -f "$here/package-lock.json" ]; then (cd "$here" && npm ci --no-audit --no-fund); else (cd "$here" && npm install --no-audit --no-fund); fi
fi

cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
