#!/usr/bin/env bash
# The only writer of reference/: regenerates the golden frames from their scenes and
# records what produced them (compiler, flags, C library, Embree ISA, commit).
# Usage: bash scripts/regenerate_references.sh [build/hairref]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:-build/hairref}"
commit="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
dirty="$(git status --porcelain 2>/dev/null | grep -v '^?? reference/' | head -1 || true)"
regen() {  # name scene frame-to-keep [--set ...]
  local name="$1" scene="$2" keep="$3"; shift 3
  local tmp; tmp="$(mktemp -d)"
  "$BIN" run "$scene" --out "$tmp" --threads 2 --quiet "$@" > /dev/null
  local src; src="$(ls -d "$tmp"/*/frame_"$keep")"
  rm -rf "reference/$name/frame_$keep"
  mkdir -p "reference/$name"
  cp -r "$src" "reference/$name/frame_$keep"
  rm -f "reference/$name/frame_$keep"/*.png "reference/$name/frame_$keep"/*.exr
  /usr/bin/python3 - "reference/$name" "$commit" "${dirty:+dirty}" "$scene" "$@" <<'PY'
import json, sys
d, commit, dirty, scene, *sets = sys.argv[1:]
m = json.load(open(next(iter(__import__("glob").glob(d + "/frame_*/manifest.json")))))
json.dump({"scene": scene, "set": sets, "commit": commit, "worktree": dirty or "clean",
           "compiler": m["build"]["compiler"], "flags": m["build"]["flags"], "c_library": m["build"]["c_library"],
           "embree": m["embree"], "threads": m["threads"]}, open(d + "/GENERATED.json", "w"), indent=2)
PY
  rm -rf "$tmp"
  echo "reference/$name/frame_$keep regenerated"
}
# Small enough to commit: the default scene, 2 frames, 2 strands per guide, 96x72.
regen default-small data/scenes/default.toml 0001 --frames 2 --set interpolate.strands_per_guide=2 \
  --set render.width=96 --set render.height=72
