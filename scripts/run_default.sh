#!/usr/bin/env bash
# One command from a fresh Debian 12 machine: install what is missing, build, and run
# the main job on the built-in default scene. Prints where the frame and buffers went.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
./build/hairref run data/scenes/default.toml --out out "$@"
