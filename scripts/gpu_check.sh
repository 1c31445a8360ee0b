#!/usr/bin/env bash
# The Vulkan build against the CPU reference on one device (docs/gpu.md): the sdk11 scene
# run twice, --backend cpu and --backend vulkan, every frame diffed by the oracle with its
# default tolerances, then the GPU passes' benchmarks (device time, medians of 5).
#
#   bash scripts/gpu_check.sh [DEVICE] [ASSETS_DIR] [OUT_DIR]
#
# DEVICE: lavapipe, nvidia or an index (default: the first Vulkan device). ASSETS_DIR: the
# nvidia-longhair folder (default ../shared/data/nvidia-longhair; without it the procedural
# scene runs and the benchmarks skip). Writes OUT_DIR/summary.md, diff_frame_NNNN.txt,
# report.html (hairref diff's report of the two runs), junit.xml, summary.json and
# bench.json. HAIRREF_BIN (default build/) holds hairref and hairref_bench; HAIRREF_EXEC,
# when set, is put before each program (scripts/gpu_bundle.sh's loader line).
set -euo pipefail
cd "$(dirname "$0")/.."
DEVICE="${1:-}"
ASSETS="${2:-../shared/data/nvidia-longhair}"
OUT="${3:-out/gpu_check}"
BIN="${HAIRREF_BIN:-build}"
FRAMES="${HAIRREF_CHECK_FRAMES:-30}"
EXEC=(${HAIRREF_EXEC:-})
[ -x "$BIN/hairref" ] || { echo "gpu_check: $BIN/hairref is not built (bash scripts/build.sh)" >&2; exit 2; }
mkdir -p "$OUT"
if [ -d "$ASSETS" ]; then
  SCENE=data/scenes/nvidia-longhair-sdk11.toml; ARGS=(--assets "$ASSETS")
else
  echo "gpu_check: $ASSETS not found; running the procedural sdk11 scene" >&2
  SCENE=data/scenes/procedural-sdk11.toml; ARGS=()
fi
ARGS+=(--frames "$FRAMES" --set render.width=256 --set render.height=192 --quiet)
DEV=(); [ -n "$DEVICE" ] && DEV=(--device "$DEVICE")
"${EXEC[@]}" "$BIN/hairref" run "$SCENE" "${ARGS[@]}" --out "$OUT/cpu" > "$OUT/cpu.log" 2>&1
"${EXEC[@]}" "$BIN/hairref" run "$SCENE" "${ARGS[@]}" --out "$OUT/vulkan" --backend vulkan "${DEV[@]}" > "$OUT/vulkan.log" 2>&1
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
cat "$OUT/summary.md"
exit $status
