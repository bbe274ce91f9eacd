# Sourced by scripts/quickstart.sh and scripts/test.sh: build with Clang unless CXX names a
# compiler. Clang 14 compiles this code base in half the time GCC 12 needs, and its code ran
# as fast or faster (docs/performance.md, "Compiler"); `CXX=g++ bash scripts/test.sh` builds
# with GCC (in a new build directory: an existing one keeps its compiler).
if [ -z "${CXX:-}" ] && command -v clang++ > /dev/null; then
  export CXX=clang++
fi
