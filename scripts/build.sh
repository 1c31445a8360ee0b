#!/usr/bin/env bash
# Configures and builds hairref (Release: -O3 -ffp-contract=off) into build/ (HAIRREF_BUILD_DIR),
# instrumented when HAIRREF_SANITIZE is set (address,undefined or thread).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${HAIRREF_BUILD_DIR:-build}"
JOBS="${HAIRREF_JOBS:-2}"
mkdir -p "$BUILD_DIR"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DHAIRREF_REQUIRE_VULKAN="${HAIRREF_REQUIRE_VULKAN:-OFF}" \
  -DHAIRREF_SANITIZE="${HAIRREF_SANITIZE:-}" > "$BUILD_DIR/configure.log" 2>&1 || { cat "$BUILD_DIR/configure.log"; exit 1; }
cmake --build "$BUILD_DIR" -j "$JOBS"
