#!/usr/bin/env bash
# Runs every study in data/studies/ and writes docs/accuracy.md with its tables and plots
# (docs/images/accuracy/). Usage: bash scripts/run_studies.sh [build/hairref]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:-build/hairref}"
IMG=docs/images/accuracy
mkdir -p "$IMG"
{
  echo "# Accuracy: what each knob's error costs in time"
  echo
  echo "Made by \`bash scripts/run_studies.sh\` (\`hairref converge data/studies/*.toml\`) on $(nproc) cores,"
  echo "$(date -u +%Y-%m-%d). Each study sweeps one scene key and measures the error of one buffer against a"
  echo "reference run (a converged solve, a truth mode, more samples) and the time of the measured stages."
  echo "Error plots are log-log (RMS error against the parameter, with the range's ends labelled and dotted lines"
  echo "at decades); time plots put RMS error against seconds. Grid-resolution studies (density, wind) are not here yet: their densities and"
  echo "velocities are in per-cell units, so resolutions are not comparable until they are normalized."
  echo "The effect-* studies give each effect's cost: with an effect off its stage is absent from the stage list"
  echo "(never constructed, zero time); their error column is the kinetic energy, for orientation only."
  echo
  for f in data/studies/*.toml; do
    "$BIN" converge "$f" --out "$IMG" 2>/dev/null | sed "s#](\([a-z0-9-]*_[a-z]*\.png\))#](images/accuracy/\1)#g"
  done
} > docs/accuracy.md
rm -f "$IMG"/*.csv "$IMG"/*.json "$IMG"/*.md
echo "docs/accuracy.md written"
