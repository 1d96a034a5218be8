#!/usr/bin/env bash
# cmake --install puts libraries, headers, apps and the exported wirepose::
# targets under a prefix; a separate consumer project finds them with
# find_package(wirepose) and runs. $1 = build/bin, $2 = source root.
set -euo pipefail
bin_dir="$1"; src="$2"
build_dir="$(dirname "$bin_dir")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
test -f "$work/prefix/include/wirepose/estimator/layout.h"
for app in wirepose_estimate wirepose_simulate wirepose_calibrate wirepose_layout; do
  test -x "$work/prefix/bin/$app" || { echo "$app not installed"; exit 1; }
done
cmake -S "$src/tests/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/configure.log"
cmake --build "$work/consumer" -j2 > "$work/build.log"
out="$("$work/consumer/consumer" "$src/data/layouts/ic9254_nominal.json")"
echo "$out"
# T2 = A1(0,-4,4) -> M10 at (10,-4,3.5): sqrt(100.25) = 10.012492.
echo "$out" | grep -q "^T2 10.012492$"
echo "install + find_package(wirepose) consumer: ok"
