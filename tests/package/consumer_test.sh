#!/usr/bin/env bash
# The installed package as a user sees it (docs/install.md): `cmake --install` of this build
# into a temporary prefix, then examples/cpp (a model of the user's own and its tube MPC) is
# configured with find_package(tubempc), built against the prefix and run; it exits non-zero
# when its closed loop broke the wall, the input box or its tubes. The installed program and
# package version are checked too. With PYTHON (a build with the Python module), the installed
# module is imported from the prefix and examples/python/quadrotor.py runs against it.
#   consumer_test.sh BUILD_DIR SOURCE_DIR [PYTHON]
set -euo pipefail
build=$1 src=$2 python=${3:-}
# Inside the build tree (a fixed path, so that ccache finds the example's object again).
tmp=$build/package_test
rm -rf "$tmp"
mkdir -p "$tmp"
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
test -f "$tmp/prefix/lib/cmake/tubempc/tubempcConfigVersion.cmake"
test ! -e "$tmp/prefix/include/tubempc/app"  # the program's own headers stay private
"$tmp/prefix/bin/tubempc" --help > /dev/null
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
generator=()
if command -v ninja > /dev/null; then generator=(-G Ninja); fi
cmake -S "$src/examples/cpp" -B "$tmp/build" "${generator[@]}" "${launcher[@]}" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$tmp/prefix" > "$tmp/configure.log"
cmake --build "$tmp/build" > "$tmp/build.log" || { cat "$tmp/build.log"; exit 1; }
"$tmp/build/my_controller"
# Its check can fail: disturbances 4 times the design set W break the tubes.
if "$tmp/build/my_controller" 4; then
  echo "my_controller 4 (disturbances outside W) passed its check" >&2
  exit 1
fi
# A version the package does not provide is refused.
mkdir "$tmp/too_new"
cat > "$tmp/too_new/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(too_new LANGUAGES CXX)
find_package(tubempc 99 REQUIRED)
CMAKE
if cmake -S "$tmp/too_new" -B "$tmp/too_new/build" -DCMAKE_PREFIX_PATH="$tmp/prefix" \
  > "$tmp/too_new.log" 2>&1; then
  echo "find_package(tubempc 99) succeeded against version 0.1" >&2
  exit 1
fi
grep -q "not compatible\|version" "$tmp/too_new.log"
if [ -n "$python" ]; then
  pydir=$(echo "$tmp"/prefix/lib/python3*/dist-packages)
  test -f "$pydir/tubempc/__init__.py"
  (cd "$tmp" && PYTHONPATH="$pydir" "$python" -c \
    "import tubempc, sys; sys.exit(not tubempc.__file__.startswith('$pydir'))")
  (cd "$tmp" && PYTHONPATH="$pydir" "$python" "$src/examples/python/quadrotor.py" 2 fig4.png)
  test -s "$tmp/fig4.png"
  echo "package: the installed Python module ran examples/python/quadrotor.py"
fi
echo "package: installed, found, consumer built and ran"
