#!/usr/bin/env bash
# The end-to-end demo on the embedded default data (make demo). Argument 1: the graspvision binary.
set -euo pipefail
GV="${1:-build/graspvision}"
cd "$(dirname "$0")/.."
export GRASPVISION_DATA="$PWD/data"
OUT="${DEMO_OUT:-demo-out}"
mkdir -p "$OUT"
echo "== graspvision demo: outputs in $OUT/"
for f in data/cameras/*.yaml data/rigs/*.yaml; do
  [ -f "$f" ] && "$GV" inspect "$f"
done
