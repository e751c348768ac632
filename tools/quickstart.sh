#!/usr/bin/env bash
# umbra quick start. Two commands, both idempotent and fast when nothing changed:
#   bash tools/quickstart.sh demo   # install what is missing, build (Release), run the default Taunton study
#   bash tools/quickstart.sh test   # install what is missing, build (Release), run the whole test suite (ctest)
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian 12 packages only; nothing is downloaded at build time.
packages=(build-essential cmake ccache pkg-config libembree-dev libcgal-dev libgeographiclib-dev libtinygltf-dev
          catch2 libgdal-dev gdal-bin libtbb-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
          clang-15 libfuzzer-15-dev                                        # fuzz harnesses (tests/fuzz)
          pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib  # Python bindings
          chromium libjs-three)                                            # report.html: three.js, headless test

install_missing() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "[quickstart] installing: ${missing[*]}" >&2
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -q
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
}

build() {
  # CMake finds ccache itself (CMakeLists.txt). CGAL-heavy translation units need ~2.5 GB each: two jobs at most.
  local jobs=$(( $(nproc) < 2 ? $(nproc) : 2 ))
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build -j"$jobs"
}

case "${1:-}" in
  demo)
    install_missing
    build
    ./build/tools/umbra run scenarios/taunton/taunton.toml --out out/taunton
    echo "[quickstart] outputs are in $(pwd)/out/taunton"
    ;;
  test)
    install_missing
    build
    ctest --test-dir build --output-on-failure -j2
    ;;
  *)
    echo "usage: bash tools/quickstart.sh demo|test" >&2
    exit 64
    ;;
esac
