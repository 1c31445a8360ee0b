#!/usr/bin/env bash
# Fuzzes every loader and parser (tests/fuzz/fuzz_loaders.cpp) with libFuzzer under
# AddressSanitizer and UndefinedBehaviorSanitizer (docs/testing.md, "Fuzzing").
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]      (default 5 s, every target)
#   HAIRREF_FUZZ_JOBS=2 runs that many targets at a time; HAIRREF_FUZZ_OUT (out/fuzz) holds
#   the corpora, crash files and logs; ASSETS (../shared/data) adds the real files as seeds.
# Seeds: small hand-written files per format, frames written by hairref itself (.npy, PNG,
# EXR, a cyHair file) and, where present, the shared assets. Prints per target the
# executions, the coverage (libFuzzer's cov: edges) and the crashes; exits 1 on a crash.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-5}"; shift || true
OUT="${HAIRREF_FUZZ_OUT:-out/fuzz}"
ASSETS="${ASSETS:-../shared/data}"
JOBS="${HAIRREF_FUZZ_JOBS:-1}"
B=build-fuzz
mkdir -p "$B" "$OUT"
OUT="$(cd "$OUT" && pwd)"
all=(sdk11_hair sdk11_collisions recorded_transforms triangulation dds raw8 sdkmesh cyhair tfx obj scene_toml npy layout_json png exr)
targets=("$@"); [ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
cmake -S . -B "$B" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ -DHAIRREF_FUZZ=ON -DHAIRREF_BUILD_TESTS=OFF \
  -DCMAKE_DISABLE_FIND_PACKAGE_Vulkan=ON > "$B/configure.log" 2>&1 || { cat "$B/configure.log"; exit 1; }
cmake --build "$B" -j "${HAIRREF_JOBS:-2}" --target "${targets[@]/#/fuzz_}" > "$B/build.log" 2>&1 || { tail -30 "$B/build.log"; exit 1; }

# The seed corpora (rebuilt each run; libFuzzer adds what it finds to OUT/corpus/TARGET).
S="$OUT/seeds"
rm -rf "$S"
for t in "${all[@]}"; do mkdir -p "$S/$t" "$OUT/corpus/$t" "$OUT/crashes/$t"; done
printf '2 //\nt 0.5 0.25\n0 1 2\n0 2 2\n3 // tip\nt 0.1 0.9\n1 1 1\n1 2 1\n1 3 1\n' > "$S/sdk11_hair/two_guides.txt"
printf '3 //\nt 0 0\n1 2 3\n4 5 6\n' > "$S/sdk11_hair/truncated.txt"
printf '1 //\nt 0 0\n1 nan 3\n' > "$S/sdk11_hair/nan.txt"
printf 'numSpheres 1\n\nsphere head\nbasePoseToMeshBind\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\nscale 1 1 1\nrotate 0 0 0\ntranslate 0 0 0\n' > "$S/sdk11_collisions/sphere.txt"
for i in 1 2; do printf '1 0 0 0 0 1 0 0 0 0 1 0 0.1 0 0 1\n'; done > "$S/recorded_transforms/two.txt"
printf '0 1 2\n1 2 3\n2 3 4\n' > "$S/triangulation/three.txt"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf -3 -2 -1\n' > "$S/obj/triangle.obj"
head -c 256 /dev/zero | tr '\0' '\200' > "$S/raw8/half.raw"
printf '{"name": "p", "count": 4, "stride": 16, "fields": [{"name": "v", "format": "R32G32B32A32_FLOAT", "offset": 0}]}' > "$S/layout_json/float4.json"
cp data/scenes/*.toml "$S/scene_toml/"
# Frames written by hairref: .npy buffers, the PNG and EXR image.
HAIRREF="${HAIRREF_BIN:-build}/hairref"
if [ -x "$HAIRREF" ]; then
  tmp=$(mktemp -d)
  "$HAIRREF" run data/scenes/procedural-sdk11.toml --frames 1 --quiet --set render.width=8 --set render.height=6 \
    --set render.samples=1 --out "$tmp" > /dev/null 2>&1 || true
  f=$(ls -d "$tmp"/*/frame_0000 2>/dev/null | head -1 || true)
  if [ -n "$f" ]; then
    for n in "$f"/*.npy; do [ "$(stat -c %s "$n")" -lt 65536 ] && cp "$n" "$S/npy/"; done
    cp "$f/image.png" "$S/png/" 2>/dev/null || true
    cp "$f/image.exr" "$S/exr/" 2>/dev/null || true
  fi
  rm -rf "$tmp"
fi
printf 'HAIR\001\000\000\000\002\000\000\000\000\000\000\000' > "$S/cyhair/header.hair"
if [ -d "$ASSETS" ]; then
  L="$ASSETS/nvidia-longhair"
  [ -f "$L/collision_objects.txt" ] && cp "$L/collision_objects.txt" "$S/sdk11_collisions/"
  [ -f "$L/animations/RecordedTransforms1.txt" ] && head -c 16384 "$L/animations/RecordedTransforms1.txt" > "$S/recorded_transforms/recorded.txt"
  [ -f "$L/hair_vertices.txt" ] && head -c 16384 "$L/hair_vertices.txt" > "$S/sdk11_hair/head.txt"
  for m in "$L"/*.sdkmesh; do [ -f "$m" ] && [ "$(stat -c %s "$m")" -lt 65536 ] && cp "$m" "$S/sdkmesh/"; done
  for d in "$L"/*.dds; do [ -f "$d" ] && cp "$d" "$S/dds/" && break; done
  for x in "$ASSETS"/tressfx-ponytail/*.tfx; do [ -f "$x" ] && [ "$(stat -c %s "$x")" -lt 262144 ] && cp "$x" "$S/tfx/"; done
fi

# A short run (the CI smoke) uses a fixed seed, so it explores the same way each time.
SEED=(); [ "$SECONDS_EACH" -le 10 ] && SEED=(-seed=1)
run_one() {
  local t=$1 log="$OUT/$1.log"
  "$B/fuzz_$t" "$OUT/corpus/$t" "$S/$t" -max_total_time="$SECONDS_EACH" -max_len=65536 -rss_limit_mb=2048 -timeout=10 "${SEED[@]}" \
    -artifact_prefix="$OUT/crashes/$t/" -print_final_stats=1 > "$log" 2>&1 || true
}
running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$JOBS" ]; then wait -n; running=$((running - 1)); fi
done
wait

crashes=0
printf '%-20s %12s %8s %8s %8s\n' target executions cov corpus crashes
for t in "${targets[@]}"; do
  log="$OUT/$t.log"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  n=$(ls "$OUT/corpus/$t" | wc -l)
  c=$(ls "$OUT/crashes/$t" | wc -l)
  crashes=$((crashes + c))
  printf '%-20s %12s %8s %8s %8s\n' "$t" "${execs:-?}" "${cov:-?}" "$n" "$c"
  if [ "$c" -gt 0 ]; then
    grep -m1 -A6 'ERROR\|SUMMARY\|uncaught\|deadly' "$log" | sed 's/^/    /' || true
    ls "$OUT/crashes/$t" | sed 's/^/    crash file: /'
  fi
  # A target that never ran (no executions reported) is a failure, not a pass.
  [ -n "$execs" ] || { echo "    $t did not run: see $log"; crashes=$((crashes + 1)); }
done
[ "$crashes" -eq 0 ]
