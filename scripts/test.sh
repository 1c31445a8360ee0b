#!/usr/bin/env bash
# One command from a fresh Debian 12 machine: install what is missing, build, and run the
# test suite (labels 'fast', 'stability' and 'cluster', a one-node Slurm the test starts and
# stops; 'slow' runs with HAIRREF_TEST_LABELS=slow or all).
#   bash scripts/test.sh                      the suite, then the fuzz smoke (5 s per loader)
#   bash scripts/test.sh --sanitize address   the fast suite under ASan + UBSan (build-address/)
#   bash scripts/test.sh --sanitize thread    the fast suite under ThreadSanitizer (build-thread/)
# The plain run ends with the fuzz smoke and the fast suite under ASan + UBSan without its
# three longest tests (HAIRREF_FUZZ_SMOKE=0 and HAIRREF_ASAN_SUITE=0 skip them).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# The GPU side must build and its lavapipe test must run, not be skipped (rule: CI runs
# the GPU build on lavapipe).
export HAIRREF_REQUIRE_VULKAN=ON
SAN=""
if [ "${1:-}" = "--sanitize" ]; then
  case "${2:-}" in
    address) SAN="address,undefined" ;;
    thread) SAN="thread" ;;
    *) echo "test.sh: --sanitize address|thread" >&2; exit 2 ;;
  esac
  export HAIRREF_SANITIZE="$SAN" HAIRREF_BUILD_DIR="build-$2" HAIRREF_TEST_LABELS="${HAIRREF_TEST_LABELS:-fast}"
  # Leaks at exit of the TBB and Vulkan loaders' globals are not the project's; every other
  # report stops the test (halt_on_error), and UBSan's are fatal (-fno-sanitize-recover).
  export ASAN_OPTIONS="detect_leaks=0:halt_on_error=1" UBSAN_OPTIONS="print_stacktrace=1" TSAN_OPTIONS="halt_on_error=1:suppressions=$PWD/scripts/tsan.supp"
fi
bash scripts/build.sh
LABELS="${HAIRREF_TEST_LABELS:-fast|stability|cluster}"
EXCLUDE=(); [ -n "${HAIRREF_CTEST_EXCLUDE:-}" ] && EXCLUDE=(-E "$HAIRREF_CTEST_EXCLUDE")
if [ "$LABELS" = "all" ]; then
  (cd "${HAIRREF_BUILD_DIR:-build}" && ctest --output-on-failure -j 2 "${EXCLUDE[@]}")
else
  (cd "${HAIRREF_BUILD_DIR:-build}" && ctest --output-on-failure -j 2 -L "$LABELS" "${EXCLUDE[@]}")
fi
# The fuzz smoke: every loader's libFuzzer target for a few seconds (a crash fails the run).
if [ -z "$SAN" ] && [ "${HAIRREF_FUZZ_SMOKE:-1}" = 1 ]; then
  HAIRREF_BIN="${HAIRREF_BUILD_DIR:-build}" bash scripts/fuzz.sh "${HAIRREF_FUZZ_SECONDS:-5}"
fi
# The fast suite under ASan + UBSan (its build and 3 minutes of tests on 2 cores).
# Left out: the three longest tests (6 of the suite's 11 minutes under ASan), which run
# above uninstrumented and whose code (the sdk11 passes, the Vulkan host) the other tests
# also run under ASan; `--sanitize address` runs them too.
if [ -z "$SAN" ] && [ "${HAIRREF_ASAN_SUITE:-1}" = 1 ]; then
  HAIRREF_CTEST_EXCLUDE='^(VulkanBackend.EveryInjectedShaderBugFailsNamingItsBuffer|Determinism.Sdk11ProfileBitIdenticalAcrossThreads|VulkanBackend.RunPassesTheOracleWithDefaultTolerances)$' \
    bash scripts/test.sh --sanitize address
fi
