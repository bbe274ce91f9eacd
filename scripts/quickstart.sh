#!/usr/bin/env bash
# The README's first command: install what is missing, build Release, run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTUBEMPC_BUILD_TESTS=OFF -DTUBEMPC_BUILD_BENCH=ON
cmake --build build -j"$(nproc)"
echo
echo "== main job: Monte Carlo check of the quadrotor's ellipsoidal tube (docs/tube.md) =="
./build/tubempc tube-check --runs 200 --jobs "$(nproc)"
