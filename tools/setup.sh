#!/usr/bin/env bash
# Installs what tern needs from Debian's packages (when missing) and builds it.
# Usage: tools/setup.sh [BUILD_DIR]   (default: build)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"

packages=(g++ cmake make libeigen3-dev libzstd-dev doctest-dev libcli11-dev libtomlplusplus-dev
          python3-matplotlib python3-numpy python3-dev pybind11-dev python3-pybind11 python3-pil  # the Python module: generator/python
          clang-14 libfuzzer-14-dev libomp-14-dev
          libbenchmark-dev valgrind nlohmann-json3-dev
          openmpi-bin libopenmpi-dev  # distributed solves (mpirun tern solve): docs/DISTRIBUTED.md
          gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)  # Cortex-M builds under QEMU: tools/embedded.sh
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

jobs="$(nproc 2>/dev/null || echo 2)"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$jobs"
