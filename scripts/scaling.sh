#!/usr/bin/env bash
# Scaling curves (issue 17): each stage's time and output memory at 1 to 10 copies of the
# TressFX ponytail (BM_Scaling in tests/bench/large_asset_bench.cpp), with the exponent p of
# a least-squares fit time ~ guides^p (log-log) and the 10x/1x ratio. Writes the benchmark's
# JSON and prints a markdown table for docs/performance.md. Needs ../shared/data/tressfx-ponytail
# and a built hairref_bench; about 3 minutes on 2 cores.
#
#   bash scripts/scaling.sh [JSON_OUT]      (default: build/scaling.json; docs/performance/scaling.json is the committed run)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-build/scaling.json}"
BENCH="${HAIRREF_BIN:-build}/hairref_bench"
[ -x "$BENCH" ] || { echo "scaling.sh: $BENCH not found; build first (bash scripts/build.sh)" >&2; exit 1; }
[ -d ../shared/data/tressfx-ponytail ] || { echo "scaling.sh: needs ../shared/data/tressfx-ponytail" >&2; exit 1; }
"$BENCH" --benchmark_filter='^BM_Scaling/' --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  --benchmark_format=json --benchmark_out="$OUT" --benchmark_out_format=json > /dev/null
/usr/bin/python3 - "$OUT" <<'PY'
import json, math, sys
runs = [b for b in json.load(open(sys.argv[1]))["benchmarks"] if b.get("aggregate_name") == "median"]
stages = {}
for b in runs:
    stages.setdefault(b["label"], []).append((b["guides"], b["real_time"], b["bytes"]))
def slope(pts):
    xs = [math.log(x) for x, _ in pts]; ys = [math.log(y) for _, y in pts]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
print("| stage | " + " | ".join(f"{int(g / stages['sim_step'][0][0])}x" for g, _, _ in stages["sim_step"]) +
      " | time exponent | 10x / 1x | memory exponent |")
print("|---" * (len(stages["sim_step"]) + 4) + "|")
for name, pts in stages.items():
    pts.sort()
    t = [(g, ms) for g, ms, _ in pts]
    m = [(g, by) for g, _, by in pts]
    cells = " | ".join(f"{ms:.3g} ms" for _, ms in t)
    print(f"| {name} | {cells} | {slope(t):.3f} | {t[-1][1] / t[0][1]:.2f} | {slope(m):.3f} |")
PY
