#!/usr/bin/env bash
# hairref's BVH build and primary-ray rate next to Embree's own tools (issue 17), on the same
# geometry in one run: the tressfx-ponytail-x3 frame's 887,940 ribbon triangles and its head
# mesh. BM_LargeRender (tests/bench/large_asset_bench.cpp) writes that geometry as OBJ and
# times hairref; Debian's embree-tools then build it (buildbench, "create static static",
# the default build quality, hairref's too) and trace it (viewer, the same camera, size and
# ISA, its default shader). Prints the two ratios (hairref / Embree; above 1 means hairref
# is faster). Needs ../shared/data/tressfx-ponytail, a built hairref_bench and embree-tools
# (sudo apt-get install embree-tools); about 1 minute on 2 cores.
#
#   bash scripts/embree_side_by_side.sh [WORK_DIR]     (default: build/side-by-side)
set -euo pipefail
cd "$(dirname "$0")/.."
WORK="${1:-build/side-by-side}"
BENCH="${HAIRREF_BIN:-build}/hairref_bench"
[ -x "$BENCH" ] || { echo "embree_side_by_side.sh: $BENCH not found; build first (bash scripts/build.sh)" >&2; exit 1; }
for tool in buildbench viewer; do
  command -v "$tool" > /dev/null || { echo "embree_side_by_side.sh: Embree's '$tool' is missing: sudo apt-get install embree-tools" >&2; exit 1; }
done
mkdir -p "$WORK"
HAIRREF_BENCH_OBJ="$WORK/frame.obj" "$BENCH" --benchmark_filter='^BM_LargeRender/' --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true --benchmark_format=json > "$WORK/hairref.json"
# The scene's camera (data/scenes/tressfx-ponytail-x3.toml) and ISA (render.embree_isa's default).
read -r eye target fov size < <(/usr/bin/python3 - <<'PY'
import tomllib
s = tomllib.load(open("data/scenes/tressfx-ponytail-x3.toml", "rb"))
c, r = s["camera"], s["render"]
print(",".join(map(str, c["eye"])), ",".join(map(str, c["target"])), c.get("fov_deg", 40), f"{r['width']}x{r['height']}")
PY
)
buildbench -i "$WORK/frame.obj" --benchmark 1 5 --rtcore isa=sse4.2,threads=2 > "$WORK/buildbench.txt" 2>&1
viewer -i "$WORK/frame.obj" --size ${size/x/ } --vp ${eye//,/ } --vi ${target//,/ } --vu 0 1 0 --fov "$fov" --lefthanded \
  --benchmark 2 10 --rtcore isa=sse4.2 --threads 2 -o "$WORK/viewer.ppm" > "$WORK/viewer.txt" 2>&1
/usr/bin/python3 - "$WORK" <<'PY'
import json, re, sys
w = sys.argv[1]
med = [b for b in json.load(open(f"{w}/hairref.json"))["benchmarks"] if b.get("aggregate_name") == "median"][0]
bb = open(f"{w}/buildbench.txt").read()
m = re.search(r"BENCHMARK_CREATE_STATIC_STATIC .*?, ([0-9.e+-]+) s, ([0-9.e+-]+) Mprims/s", bb)
vw = re.search(r"BENCHMARK_RENDER_MRAYPS_AVG ([0-9.e+-]+)", open(f"{w}/viewer.txt").read())
if not m or not vw:
    sys.exit("embree_side_by_side.sh: could not read the Embree tools' results; see " + w)
print(f"geometry: {int(med['triangles'])} triangles; 2 threads; isa sse4.2")
print("| measure | hairref | Embree tool | hairref / Embree |")
print("|---|---|---|---|")
print(f"| BVH build | {med['bvh_ms']:.1f} ms ({med['bvh_Mprims_per_s']:.2f} Mprims/s) | buildbench {float(m.group(1)) * 1000:.1f} ms "
      f"({float(m.group(2)):.2f} Mprims/s) | {med['bvh_Mprims_per_s'] / float(m.group(2)):.2f} |")
print(f"| primary rays | {med['primary_Mrays_per_s']:.2f} Mrays/s (shaded) | viewer {float(vw.group(1)):.2f} Mrays/s | "
      f"{med['primary_Mrays_per_s'] / float(vw.group(1)):.2f} |")
PY
