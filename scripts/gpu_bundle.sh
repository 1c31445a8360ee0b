#!/usr/bin/env bash
# Packs the built hairref, hairref_bench, the SPIR-V shaders, every shared library they
# load (the C library and its loader included, so the programs run unchanged on a machine
# without this one's packages) and the nvidia-longhair asset into one folder, for a GPU
# machine (docs/gpu.md, "On an NVIDIA GPU"). There:
#   tar xJf BUNDLE/bundle.tar.xz -C /tmp/hr && HAIRREF_BIN=/tmp/hr/bin HAIRREF_SHADER_DIR=/tmp/hr/shaders \
#   HAIRREF_EXEC="/tmp/hr/lib/ld-linux-x86-64.so.2 --library-path /tmp/hr/lib" bash scripts/gpu_check.sh nvidia /tmp/hr/nvidia-longhair
#
#   bash scripts/gpu_bundle.sh [BUNDLE_DIR] [ASSETS_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
DEST="${1:-.gpubundle}"
ASSETS="${2:-../shared/data/nvidia-longhair}"
BIN="${HAIRREF_BIN:-build}"
stage=$(mktemp -d)
mkdir -p "$stage/bin" "$stage/lib" "$stage/shaders" "$DEST"
cp "$BIN/hairref" "$BIN/hairref_bench" "$stage/bin/"
cp "$BIN"/shaders/*.spv "$stage/shaders/"
for exe in "$stage"/bin/*; do
  ldd "$exe" | awk '/=>/ { print $3 } /ld-linux/ { print $1 }' | while read -r lib; do
    [ -f "$lib" ] && cp -L "$lib" "$stage/lib/"
  done
done
[ -d "$ASSETS" ] && cp -r "$ASSETS" "$stage/nvidia-longhair" && rm -rf "$stage/nvidia-longhair/sdk-pictures"
tar cJf "$DEST/bundle.tar.xz" -C "$stage" .
rm -rf "$stage"
ls -la "$DEST/bundle.tar.xz"
