#!/usr/bin/env bash
# A harmless CPU variant against the reference (docs/oracle.md, "A CPU build with FMA"):
# hairref built with FMA contraction (-mfma -ffp-contract=fast, appended after the
# project's own -ffp-contract=off by a compiler wrapper), both builds run 30 moving frames
# (simulation only) of the default scene and, when the asset is there, of the sdk11 scene,
# and `hairref diff` compares the runs frame by frame (summary.json and the tables in OUT).
#
#   bash scripts/fma_variant.sh [OUT_DIR] [ASSETS_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/fma_variant}"
ASSETS="${2:-../shared/data/nvidia-longhair}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
[ -x build/hairref ] || bash scripts/build.sh
printf '#!/bin/sh\nexec g++ "$@" -mfma -ffp-contract=fast\n' > "$OUT/g++-fma"
chmod +x "$OUT/g++-fma"
cmake -S . -B "$OUT/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$OUT/g++-fma" -DHAIRREF_BUILD_TESTS=OFF > "$OUT/cmake.log"
cmake --build "$OUT/build" -j2 --target hairref > "$OUT/build.log"
scenes=(default); [ -d "$ASSETS" ] && scenes+=(nvidia-longhair-sdk11)
for s in "${scenes[@]}"; do
  for v in ref fma; do
    bin=build/hairref; [ $v = fma ] && bin="$OUT/build/hairref"
    "$bin" run "data/scenes/$s.toml" --assets "$ASSETS" --frames 30 --sim-only --quiet --out "$OUT/$v-$s" > /dev/null
  done
  build/hairref diff "$OUT/ref-$s" "$OUT/fma-$s" --summary "$OUT/$s.summary.json" > "$OUT/$s.diff.txt" || true
  echo "== $s"; sed -n '/^the runs part/p; /^verdict:/{p;q}' "$OUT/$s.diff.txt"
done
