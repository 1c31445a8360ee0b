#!/usr/bin/env bash
# The Vulkan build against the CPU reference on one device (docs/gpu.md): the sdk11 scene
# run twice, --backend cpu and --backend vulkan, every frame diffed by the oracle with its
# default tolerances, the GPU passes' benchmarks (device time, medians of 5), then one step
# at a time with the calibrated tolerances.
#
#   bash scripts/gpu_check.sh [DEVICE] [ASSETS_DIR] [OUT_DIR]
#
# DEVICE: lavapipe, nvidia or an index (default: the first Vulkan device). ASSETS_DIR: the
# nvidia-longhair folder (default ../shared/data/nvidia-longhair; without it the procedural
# scene runs and the benchmarks skip). Writes OUT_DIR/summary.md, diff_frame_NNNN.txt,
# report.html (hairref diff's report of the two runs), junit.xml, summary.json,
# diff_one_step_{frame,sim}.txt (one step at a time, HAIRREF_CHECK_SIM_FRAMES (100)
# simulation frames too), device-one-step.md (this device's differences) and bench.json. HAIRREF_BIN (default build/) holds hairref and hairref_bench; HAIRREF_EXEC,
# when set, is put before each program (scripts/gpu_bundle.sh's loader line).
set -euo pipefail
cd "$(dirname "$0")/.."
DEVICE="${1:-}"
ASSETS="${2:-../shared/data/nvidia-longhair}"
OUT="${3:-out/gpu_check}"
BIN="${HAIRREF_BIN:-build}"
FRAMES="${HAIRREF_CHECK_FRAMES:-30}"
SIM_FRAMES="${HAIRREF_CHECK_SIM_FRAMES:-100}"
EXEC=(${HAIRREF_EXEC:-})
[ -x "$BIN/hairref" ] || { echo "gpu_check: $BIN/hairref is not built (bash scripts/build.sh)" >&2; exit 2; }
mkdir -p "$OUT"
if [ -d "$ASSETS" ]; then
  SCENE=data/scenes/nvidia-longhair-sdk11.toml; ARGS=(--assets "$ASSETS")
else
  echo "gpu_check: $ASSETS not found; running the procedural sdk11 scene" >&2
  SCENE=data/scenes/procedural-sdk11.toml; ARGS=()
fi
ARGS+=(--set render.width=256 --set render.height=192 --quiet)
DEV=(); [ -n "$DEVICE" ] && DEV=(--device "$DEVICE")
"${EXEC[@]}" "$BIN/hairref" run "$SCENE" "${ARGS[@]}" --frames "$FRAMES" --out "$OUT/cpu" > "$OUT/cpu.log" 2>&1
"${EXEC[@]}" "$BIN/hairref" run "$SCENE" "${ARGS[@]}" --frames "$FRAMES" --out "$OUT/vulkan" --backend vulkan "${DEV[@]}" > "$OUT/vulkan.log" 2>&1
name=$(basename "$(ls -d "$OUT"/cpu/*/ | head -1)")
{
  echo "# Vulkan build vs CPU reference: $SCENE, $FRAMES frames"
  echo
  grep -o '"device": "[^"]*"\|"driver": "[^"]*"' "$OUT/vulkan/$name/frame_0000/manifest.json" | sed 's/^/- /'
  echo
  echo "| frame | verdict | first divergent | particlePositions max ulp | g_coordinateFrames max abs | g_InterpolatedPositionAndWidth max abs |"
  echo "| --- | --- | --- | --- | --- | --- |"
} > "$OUT/summary.md"
status=0
pairs=()
for ((f = 0; f < FRAMES; ++f)); do
  fr=$(printf 'frame_%04d' "$f")
  "${EXEC[@]}" "$BIN/hairref" diff "$OUT/cpu/$name/$fr" "$OUT/vulkan/$name/$fr" > "$OUT/diff_$fr.txt" 2>&1 || status=1
  col() { awk -v b="$1" -v c="$2" '$1 == b { print $c; exit }' "$OUT/diff_$fr.txt"; }
  verdict=$(sed -n 's/^verdict: //p' "$OUT/diff_$fr.txt")
  first=$(sed -n 's/^first divergent buffer (pipeline order): //p' "$OUT/diff_$fr.txt")
  echo "| $f | $verdict | ${first:--} | $(col particlePositions 5) | $(col g_coordinateFrames 3) | $(col g_InterpolatedPositionAndWidth 3) |" >> "$OUT/summary.md"
done
# The whole runs at once: where they part, and the reports (HTML, JUnit, summary JSON).
"${EXEC[@]}" "$BIN/hairref" diff "$OUT/cpu" "$OUT/vulkan" --html "$OUT/report.html" --junit "$OUT/junit.xml" \
  --summary "$OUT/summary.json" > "$OUT/diff_runs.txt" 2>&1 || true
{ echo; sed -n '/^the runs part/p; /^verdict:/{p;q}' "$OUT/diff_runs.txt"; } >> "$OUT/summary.md"
if [ -x "$BIN/hairref_bench" ]; then
  HAIRREF_VULKAN_DEVICE="$DEVICE" "${EXEC[@]}" "$BIN/hairref_bench" --benchmark_filter='Vulkan|Sdk11Frame' --benchmark_repetitions=5 \
    --benchmark_report_aggregates_only=true --benchmark_out="$OUT/bench.json" --benchmark_out_format=json > "$OUT/bench.txt" 2>&1 || true
  { echo; echo '```'; cat "$OUT/bench.txt"; echo '```'; } >> "$OUT/summary.md"
fi
# One step at a time (docs/oracle.md, "Calibration"): the reference steps once from each of
# the device's frames, judged with the calibrated one-step tolerances, for the whole frames
# above and for SIM_FRAMES moving frames of the simulation; then this device's own largest
# differences per buffer (hairref calibrate's table), beside the tolerances' measured Q.
TOL=data/tolerances/sdk11-one-step.json
rm -f "$OUT"/device-one-step.*
"${EXEC[@]}" "$BIN/hairref" run "$SCENE" "${ARGS[@]}" --out "$OUT/sim/vulkan" --frames "$SIM_FRAMES" --sim-only \
  --backend vulkan "${DEV[@]}" > "$OUT/sim_vulkan.log" 2>&1 || { echo "- the simulation run failed: $OUT/sim_vulkan.log" >> "$OUT/summary.md"; status=1; }
for t in frame sim; do
  cand="$OUT/vulkan"; [ $t = sim ] && cand="$OUT/sim/vulkan"
  extra=(--frames "$FRAMES"); [ $t = sim ] && extra=(--frames "$SIM_FRAMES" --sim-only)
  "${EXEC[@]}" "$BIN/hairref" run "$SCENE" "${ARGS[@]}" "${extra[@]}" --out "$OUT/one_step_$t" --one-step-from "$cand" \
    > "$OUT/one_step_$t.log" 2>&1 || { echo "- one step at a time ($t): the run failed: $OUT/one_step_$t.log" >> "$OUT/summary.md"; status=1; continue; }
  "${EXEC[@]}" "$BIN/hairref" diff "$OUT/one_step_$t" "$cand" --mode one-step --tolerances "$TOL" > "$OUT/diff_one_step_$t.txt" 2>&1 \
    || status=1
  n=$(awk '$1 ~ /^frame_[0-9]+$/' "$OUT/diff_one_step_$t.txt" | wc -l)
  fails=$(awk '$1 ~ /^frame_[0-9]+$/ && $2 == "fail"' "$OUT/diff_one_step_$t.txt" | wc -l)
  warns=$(awk '$1 ~ /^frame_[0-9]+$/ && $2 == "warn"' "$OUT/diff_one_step_$t.txt" | wc -l)
  echo "- one step at a time ($t, $TOL): $n frames, $fails failing, $warns warning" >> "$OUT/summary.md"
  pairs+=("device-$t:$OUT/one_step_$t:$cand")
done
[ ${#pairs[@]} -gt 0 ] && "${EXEC[@]}" "$BIN/hairref" calibrate "${pairs[@]}" --mode one-step --out "$OUT/device-one-step.json" \
  --table "$OUT/device-one-step.md" > /dev/null 2>&1 || true
[ -f "$OUT/device-one-step.md" ] && { echo; cat "$OUT/device-one-step.md"; } >> "$OUT/summary.md"
cat "$OUT/summary.md"
exit $status
