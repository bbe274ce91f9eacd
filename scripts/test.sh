#!/usr/bin/env bash
# The README's second command: build every test and run it with ctest.
#   scripts/test.sh              Release build in build-test/, every test
#   scripts/test.sh --sanitize   AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/
#   scripts/test.sh --fast       skip the tests labelled `slow` (tests/CMakeLists.txt)
# The options combine (.ci/run: `--sanitize --fast`). Exits non-zero when a test fails.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=build-test
flags=(-DCMAKE_BUILD_TYPE=Release)
ctest_args=()
for arg in "$@"; do
  case "$arg" in
    --sanitize)
      dir=build-asan
      flags=(-DCMAKE_BUILD_TYPE=Sanitize -DTUBEMPC_SANITIZE=ON -DTUBEMPC_BUILD_BENCH=OFF)
      export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
      export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
      ;;
    --fast) ctest_args=(-LE slow) ;;
    *)
      echo "usage: scripts/test.sh [--sanitize] [--fast]" >&2
      exit 2
      ;;
  esac
done
bash scripts/deps.sh
source scripts/compiler.sh
# Ninja overlaps the tests' compiles with the library's (Make waits target by target); an
# existing build directory keeps the generator it was made with.
if [ ! -f "$dir/CMakeCache.txt" ] && command -v ninja > /dev/null; then
  flags+=(-G Ninja)
fi
cmake -S . -B "$dir" "${flags[@]}"
cmake --build "$dir" -j"$(nproc)"
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)" "${ctest_args[@]}"
