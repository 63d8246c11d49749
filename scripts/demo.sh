#!/usr/bin/env bash
# One command: install what is missing, build, and run the demo on a simulated recording.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh" "$here/build"
"$here/build/kneeimu" demo -o "${1:-kneeimu-demo}"
