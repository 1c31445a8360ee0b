#!/usr/bin/env bash
# The only writer of reference/: regenerates the golden frames from their scenes and
# records what produced them (compiler, flags, C library, Embree ISA, commit).
# Usage: bash scripts/regenerate_references.sh [build/hairref]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:-build/hairref}"
commit="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
dirty="$(git status --porcelain 2>/dev/null | grep -v '^?? reference/' | head -1 || true)"
regen() {  # name scene frame-to-keep max-npy-bytes [--set ...]
  local name="$1" scene="$2" keep="$3" maxbytes="$4"; shift 4
  local tmp; tmp="$(mktemp -d)"
  "$BIN" run "$scene" --out "$tmp" --threads 2 --quiet "$@" > /dev/null
  local src; src="$(ls -d "$tmp"/*/frame_"$keep")"
  rm -rf "reference/$name/frame_$keep"
  mkdir -p "reference/$name"
  cp -r "$src" "reference/$name/frame_$keep"
  rm -f "reference/$name/frame_$keep"/*.png "reference/$name/frame_$keep"/*.exr
  # GENERATED.json: the toolchain (Reference.* demands identical hashes on the same one) and
  # every buffer's hash; buffers over maxbytes are kept as their hash only (dropped from the
  # frame's manifest, so the diff on another toolchain compares the rest).
  /usr/bin/python3 - "reference/$name" "$commit" "${dirty:+dirty}" "$scene" "$maxbytes" "$@" <<'PY'
import glob, json, os, sys
d, commit, dirty, scene, maxbytes, *sets = sys.argv[1:]
mpath = glob.glob(d + "/frame_*/manifest.json")[0]
m = json.load(open(mpath))
hashes = {b["name"]: b["sha256"] for b in m["buffers"]}
if m.get("image"):
    hashes["image"] = m["image"]["rgb_sha256"]
kept = []
for b in m["buffers"]:
    f = os.path.join(os.path.dirname(mpath), b["file"])
    if os.path.getsize(f) > int(maxbytes):
        os.remove(f)
    else:
        kept.append(b)
m["buffers"] = kept
json.dump(m, open(mpath, "w"), indent=2)
json.dump({"scene": scene, "set": sets, "commit": commit, "worktree": dirty or "clean",
           "compiler": m["build"]["compiler"], "flags": m["build"]["flags"], "c_library": m["build"]["c_library"],
           "embree": m["embree"], "threads": m["threads"], "hashes": hashes}, open(d + "/GENERATED.json", "w"), indent=2)
PY
  rm -rf "$tmp"
  echo "reference/$name/frame_$keep regenerated"
}
# Small enough to commit: the default scene, 2 frames, 2 strands per guide, 96x72.
regen default-small data/scenes/default.toml 0001 100000000 --frames 2 --set interpolate.strands_per_guide=2 \
  --set render.width=96 --set render.height=72
# The sdk11 profile on the procedural head: frame 5 (the second integrating frame), 64 x 48
# at 4x; buffers over 64 KB (the wind's textures, the interpolated strands) as hashes only.
regen sdk11-procedural data/scenes/procedural-sdk11.toml 0005 65536 --frames 6 --set render.width=64 \
  --set render.height=48 --set render.samples=4
