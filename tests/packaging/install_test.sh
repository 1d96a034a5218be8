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

# The Python package (python/, docs/PYTHON.md), when the build has it: under
# PREFIX/WIREPOSE_PYTHON_INSTALL_DIR, importable from there with nothing of the
# build tree, and that directory relative to the default prefix (/usr/local)
# or the interpreter's own prefix is on the interpreter's sys.path.
cache="$build_dir/CMakeCache.txt"
py_rel="$(sed -n 's/^WIREPOSE_PYTHON_INSTALL_DIR:STRING=//p' "$cache")"
python="$(sed -n 's/^Python_EXECUTABLE:[A-Z]*=//p' "$cache")"
if [ -z "$py_rel" ]; then
  echo "Python binding not configured in this build: package not checked"
  exit 0
fi
pkg="$work/prefix/$py_rel/wirepose"
for f in __init__.py __init__.pyi _wirepose.pyi py.typed; do
  test -f "$pkg/$f" || { echo "python: $f not installed in $pkg"; exit 1; }
done
ls "$pkg"/_wirepose*.so > /dev/null || { echo "python: no extension in $pkg"; exit 1; }
# Only the prefix on PYTHONPATH, run from the scratch directory: the build tree
# cannot be found (and is not moved: other tests use it in parallel).
cp "$src/data/layouts/ic9254_nominal.json" "$work/nominal.json"
out="$(cd "$work" && PYTHONPATH="$work/prefix/$py_rel" "$python" -c '
import math, sys
import numpy as np
import wirepose
for m in (wirepose, wirepose._wirepose):
    assert m.__file__.startswith(sys.argv[1]), m.__file__
l = wirepose.load_layout("nominal.json")
# Readings of the pose (12, 0.5, 5 deg) from FORMATS.md geometry, computed here.
x, y, h = 12.0, 0.5, math.radians(5.0)
c, s = math.cos(h), math.sin(h)
r = []
for i in range(4):
    a = l.anchors[l.transducer_anchor[i]]
    b = l.attachments[l.transducer_attachment[i]]
    p = np.array([x + c * b[0] - s * b[1], y + s * b[0] + c * b[1], b[2]])
    r.append(np.linalg.norm(a - p))
rep = wirepose.PoseEstimator(l).update(0.0, r)
assert rep.status == "ok", rep.message
assert np.allclose(rep.pose, [x, y, h], atol=1e-8), rep.pose
print("pose ok")
' "$work/prefix")"
[ "$out" = "pose ok" ] || { echo "python: unexpected output '$out'"; exit 1; }
"$python" -c '
import os, sys
rel = sys.argv[1]
candidates = [os.path.join(p, rel) for p in ("/usr/local", sys.prefix)]
assert any(c in sys.path for c in candidates), (candidates, sys.path)
' "$py_rel" || { echo "python: $py_rel is not on the interpreter's sys.path"; exit 1; }
echo "install + import wirepose from the prefix: ok"
