#!/usr/bin/env bash
# Regenerates the oracle's calibrated tolerances for the sdk11 profile (docs/oracle.md,
# "Calibration") from measurement:
#   1. harmless candidates: hairref built with FMA contraction, with reassociation
#      (-fassociative-math) and with -ffast-math, and the Vulkan build on a device (lavapipe
#      unless HAIRREF_CAL_DEVICE names another, "none" to leave it out);
#   2. each runs the sdk11 scenes (the procedural one; the SDK asset's when ASSETS_DIR has it):
#      FRAMES moving frames of the simulation and RENDER_FRAMES whole frames (256 x 192, 4x);
#   3. the reference steps once from each candidate frame (hairref run --one-step-from);
#   4. hairref calibrate turns the one-step and the sequence differences into
#      data/tolerances/sdk11-{one-step,sequence}.{json,md};
#   5. held-out checks with those tolerances: false alarms of every candidate on procedural
#      heads of other seeds, and detection of injected bugs (the sdk11 rule changes on the
#      CPU, the shader bugs of the Vulkan build) from moving states: OUT/discrimination.md.
#
#   bash scripts/calibrate_tolerances.sh [OUT_DIR] [ASSETS_DIR]
#   HAIRREF_CAL_FRAMES (100), HAIRREF_CAL_RENDER_FRAMES (16), HAIRREF_CAL_SEEDS (2 3 4 5),
#   HAIRREF_CAL_DEVICE (lavapipe), HAIRREF_CAL_MARGIN (4)
# Variant builds take about 10 minutes each on 2 cores; the runs about 30 more.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/calibration}"
ASSETS="${2:-../shared/data/nvidia-longhair}"
FRAMES="${HAIRREF_CAL_FRAMES:-100}"
RFRAMES="${HAIRREF_CAL_RENDER_FRAMES:-16}"
SEEDS="${HAIRREF_CAL_SEEDS:-2 3 4 5}"
DEVICE="${HAIRREF_CAL_DEVICE:-lavapipe}"
MARGIN="${HAIRREF_CAL_MARGIN:-4}"
mkdir -p "$OUT" data/tolerances
OUT="$(cd "$OUT" && pwd)"
REF=build/hairref
[ -x "$REF" ] || bash scripts/build.sh
log() { echo "calibrate: $*" >&2; }

# 1. The CPU variants: the project's flags, then the variant's (a compiler wrapper appends
# them after -ffp-contract=off -fno-fast-math, so they win). No Vulkan side: they run the CPU.
declare -A FLAGS=([fma]="-mfma -ffp-contract=fast" [reassoc]="-fassociative-math -fno-signed-zeros -fno-trapping-math"
                  [fastmath]="-ffast-math")
for v in fma reassoc fastmath; do
  b="$OUT/build-$v"
  if [ ! -x "$b/hairref" ]; then
    log "building the $v variant (${FLAGS[$v]})"
    mkdir -p "$b"
    printf '#!/bin/sh\nexec g++ "$@" %s\n' "${FLAGS[$v]}" > "$b/g++-$v"
    chmod +x "$b/g++-$v"
    cmake -S . -B "$b" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$b/g++-$v" -DHAIRREF_BUILD_TESTS=OFF \
      -DCMAKE_DISABLE_FIND_PACKAGE_Vulkan=ON > "$b/cmake.log"
    cmake --build "$b" -j2 --target hairref > "$b/build.log"
  fi
done

cands=(fma reassoc fastmath)
[ "$DEVICE" != none ] && "$REF" run data/scenes/procedural-sdk11.toml --frames 1 --sim-only --quiet --backend vulkan \
  --device "$DEVICE" --out "$OUT/probe" > /dev/null 2>&1 && cands+=(vulkan)
scenes=(procedural-sdk11); [ -d "$ASSETS" ] && scenes+=(nvidia-longhair-sdk11)
RENDER=(--set render.width=256 --set render.height=192 --set render.samples=4)

# A candidate's run: cand_run NAME SCENE OUT_FOLDER ARGS...
cand_run() {
  local c=$1 s=$2 o=$3; shift 3
  case $c in
    vulkan) "$REF" run "data/scenes/$s.toml" --assets "$ASSETS" --quiet --out "$o" --backend vulkan --device "$DEVICE" "$@" ;;
    vbug:*) "$REF" run "data/scenes/$s.toml" --assets "$ASSETS" --quiet --out "$o" --backend vulkan --device "$DEVICE" \
              --inject-shader-bug "${c#vbug:}" "$@" ;;
    cbug:*) "$REF" run "data/scenes/$s.toml" --assets "$ASSETS" --quiet --out "$o" --set "sim.${c#cbug:}=true" "$@" ;;
    *) "$OUT/build-$c/hairref" run "data/scenes/$s.toml" --assets "$ASSETS" --quiet --out "$o" "$@" ;;
  esac > /dev/null
}
# The candidate's run, the reference's run and its one-step run: measure NAME SCENE TAG ARGS...
measure() {
  local c=$1 s=$2 t=$3; shift 3
  local d="$OUT/runs/$s/$t"
  mkdir -p "$d"
  [ -d "$d/ref" ] || "$REF" run "data/scenes/$s.toml" --assets "$ASSETS" --quiet --out "$d/ref" "$@" > /dev/null
  [ -d "$d/$c" ] || cand_run "$c" "$s" "$d/$c" "$@"
  [ -d "$d/$c.one_step" ] || "$REF" run "data/scenes/$s.toml" --assets "$ASSETS" --quiet --out "$d/$c.one_step" \
    --one-step-from "$d/$c" "$@" > /dev/null
}

# 2-3. The measured runs.
one=(); seq=()
for s in "${scenes[@]}"; do
  for c in "${cands[@]}"; do
    log "$c on $s: $FRAMES simulation frames, $RFRAMES whole frames"
    measure "$c" "$s" sim --frames "$FRAMES" --sim-only
    measure "$c" "$s" frame --frames "$RFRAMES" "${RENDER[@]}"
    for t in sim frame; do
      d="$OUT/runs/$s/$t"
      one+=("$c-$s-$t:$d/$c.one_step:$d/$c")
      seq+=("$c-$s-$t:$d/ref:$d/$c")
    done
  done
done

# 4. The tolerances.
"$REF" calibrate "${one[@]}" --mode one-step --margin "$MARGIN" --out data/tolerances/sdk11-one-step.json \
  --table data/tolerances/sdk11-one-step.md > /dev/null
"$REF" calibrate "${seq[@]}" --mode sequence --margin "$MARGIN" --out data/tolerances/sdk11-sequence.json \
  --table data/tolerances/sdk11-sequence.md > /dev/null
log "wrote data/tolerances/sdk11-{one-step,sequence}.{json,md}"

# 5. Held out: other procedural heads (false alarms), injected bugs (detection), one-step.
TOL=data/tolerances/sdk11-one-step.json
frames_of() { awk '$1 ~ /^frame_[0-9]+$/ { print $2 }' "$1"; }
judge() {  # judge LABEL CANDIDATE_RUN ONE_STEP_RUN -> "LABEL | frames | failing | first failing"
  local txt="$OUT/judge_$1.txt"
  "$REF" diff "$3" "$2" --mode one-step --tolerances "$TOL" > "$txt" 2>&1 || true
  local n fails first
  n=$(frames_of "$txt" | wc -l); fails=$(frames_of "$txt" | grep -c -x fail || true)
  first=$(sed -n 's/^the runs part at \(.*\)/\1/p' "$txt" | head -1)
  echo "| $1 | $n | $fails | ${first:--} |"
}
{
  echo "# Discrimination with the calibrated one-step tolerances ($TOL)"
  echo
  echo "## False alarms: harmless candidates on procedural heads the calibration did not see"
  echo
  echo "| candidate, seed | frames | failing | first failing |"
  echo "|---|---|---|---|"
  for seed in $SEEDS; do
    for c in "${cands[@]}"; do
      measure "$c" procedural-sdk11 "held-out/seed$seed" --frames "$FRAMES" --sim-only --set scene.seed="$seed"
      judge "$c-seed$seed" "$OUT/runs/procedural-sdk11/held-out/seed$seed/$c" "$OUT/runs/procedural-sdk11/held-out/seed$seed/$c.one_step"
    done
  done
  echo
  echo "## Detection: injected bugs from moving states (frames 0-3 do not integrate: the SDK's first four dispatches)"
  echo
  echo "| bug | frames | failing | first failing |"
  echo "|---|---|---|---|"
  bugs=(cbug:fix_frame_angle cbug:fix_sphere_centre cbug:fix_cylinder_axis)
  if [[ " ${cands[*]} " == *" vulkan "* ]]; then
    # The names from the tool itself (an unknown name's error lists them).
    list=$("$REF" run data/scenes/procedural-sdk11.toml --frames 1 --sim-only --quiet --out "$OUT/probe" --backend vulkan \
      --device "$DEVICE" --inject-shader-bug '?' 2>&1 | sed -n 's/.*(there are: \(.*\))$/\1/p' | tr -d ',' || true)
    for b in $list; do bugs+=("vbug:$b"); done
  fi
  for b in "${bugs[@]}"; do
    measure "$b" procedural-sdk11 bugs --frames 8 "${RENDER[@]}"
    judge "$b" "$OUT/runs/procedural-sdk11/bugs/$b" "$OUT/runs/procedural-sdk11/bugs/$b.one_step"
  done
} > "$OUT/discrimination.md"
cp "$OUT/discrimination.md" data/tolerances/sdk11-discrimination.md
cat "$OUT/discrimination.md"
