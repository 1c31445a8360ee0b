#!/usr/bin/env bash
# Installs the Debian 12 packages hairref needs, only those missing. Safe to re-run.
set -euo pipefail
PACKAGES=(cmake g++ make python3 libeigen3-dev libembree-dev libopenvdb-dev libboost-iostreams-dev zlib1g-dev
          libtbb-dev libstb-dev libgtest-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
          libbenchmark-dev libopenexr-dev
          libvulkan-dev glslang-tools spirv-tools mesa-vulkan-drivers
          clang libclang-rt-14-dev   # the fuzz targets (scripts/fuzz.sh): libFuzzer, ASan, UBSan
          slurm-wlm munge)           # the cluster test (tests/cluster/slurm_sequence.sh); no service is started
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
