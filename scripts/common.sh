# Shared by scripts/test and scripts/demo: install what is missing, configure,
# build with -j2. Source it; it defines wirepose_setup.
set -euo pipefail
WIREPOSE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WIREPOSE_BUILD="${WIREPOSE_BUILD:-$WIREPOSE_ROOT/build}"
# Debian packages the build needs (Ceres 2.1, Eigen 3.4, NLopt 2.7 C++ API,
# gflags, glog, GoogleTest, Google Benchmark, nlohmann JSON, CMake, a compiler),
# the field daemon's (libmodbus, libmosquitto, cpp-httplib; the mosquitto broker,
# chromium and openssl for its tests), the Python binding's (pybind11, the Debian
# python3 with NumPy and pytest).
WIREPOSE_PACKAGES=(build-essential cmake libceres-dev libeigen3-dev libnlopt-cxx-dev
  libgflags-dev libgoogle-glog-dev libgtest-dev libbenchmark-dev nlohmann-json3-dev
  libmodbus-dev libmosquitto-dev mosquitto libcpp-httplib-dev openssl
  pybind11-dev python3-dev python3-numpy python3-pytest chromium)

wirepose_install_packages() {
  local missing=()
  for p in "${WIREPOSE_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
      missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "wirepose: installing ${missing[*]}" >&2
    local sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
      "${missing[@]}" >&2
  fi
}

wirepose_build() {
  cmake -S "$WIREPOSE_ROOT" -B "$WIREPOSE_BUILD" -DCMAKE_BUILD_TYPE=Release "$@" >&2
  cmake --build "$WIREPOSE_BUILD" -j2 >&2
}

wirepose_setup() {
  wirepose_install_packages
  wirepose_build "$@"
}
