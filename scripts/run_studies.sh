#!/usr/bin/env bash
# Runs every study in data/studies/ and writes docs/accuracy.md: one section per stage with
# its tables and plots (docs/images/accuracy/), and a summary of every curve's knee and of
# where the SDK 11 default sits on it. Usage: bash scripts/run_studies.sh [build/hairref]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:-build/hairref}"
IMG=docs/images/accuracy
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
mkdir -p "$IMG"
rm -f "$IMG"/*.png
# Stage of a study, from its file name.
stage_of() {
  case "$1" in
    effect-*) echo "5 Effects on demand" ;;
    sim-*|density-*|wind-*|precision-sim|precision-density|precision-wind) echo "1 Simulation" ;;
    tessellation-*|strand-count|lod|precision-tessellate|precision-interpolate) echo "2 Geometry" ;;
    render-*|shadows-*|transparency-*|precision-render) echo "3 Rendering" ;;
    *) echo "4 Other" ;;
  esac
}
n=0
for f in data/studies/*.toml; do
  name="$(basename "$f" .toml)"
  n=$((n + 1))
  echo "[$n/$(ls data/studies/*.toml | wc -l)] $name" >&2
  "$BIN" converge "$f" --out "$OUT" 2>/dev/null | sed "s#](\([a-z0-9-]*_[a-z]*\.png\))#](images/accuracy/\1)#g" > "$OUT/$name.section"
  echo "$(stage_of "$name")|$name" >> "$OUT/index"
done
cp "$OUT"/*.png "$IMG"/
{
  echo "# Accuracy: what each knob's error costs in time"
  echo
  echo "Made by \`bash scripts/run_studies.sh\` (\`hairref converge data/studies/*.toml\`) on $(nproc) cores,"
  echo "$(date -u +%Y-%m-%d). Each study sweeps one scene key and measures the error of one buffer against a"
  echo "reference run (a converged solve, a truth mode, a finer grid, more samples) and the time of the"
  echo "measured stages; some add further diagnostics of the same runs as columns. Error plots are log-log"
  echo "(RMS error against the parameter, the range's ends labelled, dotted lines at decades); time plots put"
  echo "RMS error against seconds. The knee is the first point from which every further step cuts the"
  echo "error by less than 25%. Grid-resolution studies use world units (\`interhair.units\`, \`wind.units\`)"
  echo "so that every resolution means the same field. float32-against-double studies isolate one stage"
  echo "where its inputs can be made the same numbers in both runs (each file says how)."
  echo "The effect-* studies give each effect's cost: with an effect off its stage is absent from the stage"
  echo "list (never constructed, zero time); their error column is the kinetic energy, for orientation only."
  echo
  echo "## Summary: knees and the SDK 11 defaults"
  echo
  /usr/bin/python3 - "$OUT" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
print("| study | knee | SDK 11 default | default's error / knee's | default's time / knee's |")
print("|---|---|---|---|---|")
for path in sorted(glob.glob(os.path.join(out, "*.json"))):
    j = json.load(open(path))
    pts = j["points"]
    if not pts or all(p["value"].startswith('"') for p in pts):
        continue  # named variants (float / double): no curve
    k = j["knee"]
    knee = f'`{pts[k]["value"]}` (RMS {pts[k]["rms_error"]:.3g})' if k >= 0 else "none in range"
    sdk = j.get("sdk_default") or ""
    row = [p for p in pts if p["value"] == sdk]
    if sdk and row:
        d = row[0]
        if k >= 0 and pts[k]["rms_error"] > 0 and pts[k]["seconds"] > 0:
            ratio = f'{d["rms_error"] / pts[k]["rms_error"]:.3g}x', f'{d["seconds"] / pts[k]["seconds"]:.3g}x'
        else:
            ratio = (f'RMS {d["rms_error"]:.3g}', f'{d["seconds"]:.3g} s')
        print(f'| {j["title"]} | {knee} | `{sdk}` | {ratio[0]} | {ratio[1]} |')
    else:
        print(f'| {j["title"]} | {knee} | - | | |')
PY
  echo
  current=""
  sort -t'|' -k1,1 -s "$OUT/index" | while IFS='|' read -r stage name; do
    if [ "$stage" != "$current" ]; then
      echo "## ${stage#* }"
      echo
      current="$stage"
    fi
    cat "$OUT/$name.section"
  done
} > docs/accuracy.md
echo "docs/accuracy.md written"
