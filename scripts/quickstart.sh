#!/usr/bin/env bash
# The README's first command: install what is missing, build Release, run the main job: the
# paper's quadrotor experiment (certainty-equivalent vs tube MPC, closed-loop Monte Carlo).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
source scripts/compiler.sh
# No tests here, to stay quick: scripts/test.sh builds them in build-test/ (docs/tutorial.md).
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTUBEMPC_BUILD_TESTS=OFF -DTUBEMPC_BUILD_BENCH=ON
cmake --build build -j"$(nproc)"
echo
echo "== main job: the paper's quadrotor experiment, 50 disturbed runs per controller (docs/run.md) =="
./build/tubempc run --runs 50 --jobs "$(nproc)"
echo "== the full experiment (200 runs, about 30 s on 2 cores): ./build/tubempc run =="
echo "== the tests (in build-test/, not in build/): bash scripts/test.sh =="
