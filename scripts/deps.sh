#!/usr/bin/env bash
# Installs the Debian 12 packages tubempc needs, only those that are missing.
# Non-interactive; needs root (or sudo).
set -euo pipefail
# clang: scripts/compiler.sh; libclang-rt-14-dev: its sanitizer runtimes (Debian 12's clang is 14).
# python3-dev, python3-numpy, pybind11-dev, python3-pybind11: the Python module (docs/python.md);
# python3-dask, python3-distributed: its campaigns on a cluster.
# valgrind: the instruction-count guard of tests/perf (docs/performance.md, "Instruction budgets").
PKGS=(build-essential clang libclang-rt-14-dev cmake ninja-build pkg-config git ccache
      libeigen3-dev libgtest-dev libbenchmark-dev libcli11-dev libtomlplusplus-dev
      nlohmann-json3-dev coinor-libipopt-dev libdsdp-dev python3 python3-matplotlib valgrind
      python3-dev python3-numpy pybind11-dev python3-pybind11 python3-dask python3-distributed)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#PKGS[@]} packages present"
  exit 0
fi
echo "deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
