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
import json, math, os, sys
out = sys.argv[1]
def num(v):
    try:
        return float(v)
    except ValueError:
        return None  # "float", true, ...: named variants
order = [line.rstrip("\n").split("|") for line in open(os.path.join(out, "index"))]
order.sort(key=lambda e: e[0])  # stable: file order within a stage
print("| stage | study | knee | SDK 11 default | default's error / knee's | default's time / knee's |")
print("|---|---|---|---|---|---|")
for stage, name in order:
    j = json.load(open(os.path.join(out, name + ".json")))
    pts = [p for p in j["points"] if num(p["value"]) is not None]
    if len(pts) < 2:
        continue  # no curve: float / double, effect on / off
    k = j["knee"]
    if k >= 0:
        knee = f'`{pts[k]["value"]}` (RMS {pts[k]["rms_error"]:.3g})'
    else:
        orders = j.get("observed_orders") or []
        knee = "none in range" + (f" (still falling, last observed order {orders[-1]:.2f})" if orders else "")
    sdk, cells = j.get("sdk_default") or "", ["-", "", ""]
    if sdk and num(sdk) is not None:
        x = num(sdk)
        row = [p for p in pts if num(p["value"]) == x]
        if row:
            e, t, how = row[0]["rms_error"], row[0]["seconds"], ""
        else:  # between two measured values: log-log interpolation of error and time
            lo = [p for p in pts if num(p["value"]) < x]
            hi = [p for p in pts if num(p["value"]) > x]
            e = t = None
            if lo and hi:
                a = max(lo, key=lambda p: num(p["value"])); b = min(hi, key=lambda p: num(p["value"]))
                w = math.log(x / num(a["value"])) / math.log(num(b["value"]) / num(a["value"]))
                lerp = lambda u, v: math.exp((1 - w) * math.log(u) + w * math.log(v)) if u > 0 and v > 0 else float("nan")
                e, t, how = lerp(a["rms_error"], b["rms_error"]), lerp(a["seconds"], b["seconds"]), " (interpolated)"
        if e is not None:
            if k >= 0 and pts[k]["rms_error"] > 0 and pts[k]["seconds"] > 0:
                cells = [f"`{sdk}`{how}", f'{e / pts[k]["rms_error"]:.3g}x', f'{t / pts[k]["seconds"]:.3g}x']
            else:
                cells = [f"`{sdk}`{how}", f"RMS {e:.3g}", f"{t:.3g} s"]
    print(f'| {stage.split(" ", 1)[1]} | {j["title"]} | {knee} | {cells[0]} | {cells[1]} | {cells[2]} |')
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
