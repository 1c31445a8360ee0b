#!/usr/bin/env bash
# Runs every study in data/studies/ into docs/accuracy/ (each study's CSV, JSON and plots,
# committed) and writes docs/accuracy.md from that data alone (`hairref converge --report`;
# the test Studies.AccuracyPageIsDerivedFromItsCommittedData derives it again).
# Usage: bash scripts/run_studies.sh [build/hairref] [STUDY.toml...]  (named studies: only
# those are rerun, the others' data is kept)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:-build/hairref}"
shift || true
OUT=docs/accuracy
mkdir -p "$OUT"
if [ $# -gt 0 ]; then
  studies=("$@")
else
  studies=(data/studies/*.toml)
  rm -f "$OUT"/*.csv "$OUT"/*.json "$OUT"/*.png
fi
n=0
for f in "${studies[@]}"; do
  n=$((n + 1))
  echo "[$n/${#studies[@]}] $(basename "$f" .toml)  $(date -u +%H:%M:%S)" >&2
  "$BIN" converge "$f" --out "$OUT" > /dev/null
done
rm -f "$OUT"/*.md  # each study's own page: docs/accuracy.md holds them all
"$BIN" converge --report "$OUT" --images accuracy/ > docs/accuracy.md
echo "docs/accuracy.md written from $(ls "$OUT"/*.json | wc -l) study results" >&2
