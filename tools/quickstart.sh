#!/usr/bin/env bash
# umbra quick start. Two commands, both idempotent and fast when nothing changed:
#   bash tools/quickstart.sh demo   # install what is missing, build (Release), run the default Taunton study
#   bash tools/quickstart.sh test   # install what is missing, build (Release), run the whole test suite (ctest)
#   bash tools/quickstart.sh sanitize [SECONDS]  # the suite under ASan + UBSan (build-asan, clang-15), the replay of
#                                   # every fuzz corpus, then SECONDS (default 20) of fuzzing per harness (tests/fuzz)
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian 12 packages only; nothing is downloaded at build time.
packages=(build-essential cmake ccache pkg-config libembree-dev libcgal-dev libgeographiclib-dev libtinygltf-dev
          catch2 libgdal-dev gdal-bin libtbb-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
          clang-15 libfuzzer-15-dev                                        # fuzz harnesses (tests/fuzz)
          pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib  # Python bindings
          chromium libjs-three                                             # report.html: three.js, headless test
          libopenmpi-dev openmpi-bin)                                      # distributed runs (docs/cluster.md)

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
  link_python_package
}

link_python_package() {
  # `import umbra` from anywhere for the Python the bindings were built for (CMake's Python_EXECUTABLE): a .pth file
  # in its site-packages names this build tree (an editable install; `cmake --install` copies the package instead).
  local py
  py=$(sed -n 's/^Python_EXECUTABLE:FILEPATH=//p' build/CMakeCache.txt 2>/dev/null || true)
  [ -n "$py" ] && [ -d build/python/umbra ] || return 0
  local site
  site=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])' 2>/dev/null) || return 0
  if mkdir -p "$site" 2>/dev/null && echo "$(pwd)/build/python" > "$site/umbra-build.pth" 2>/dev/null; then
    echo "[quickstart] $py can import umbra (this build tree, via $site/umbra-build.pth)" >&2
  else
    echo "[quickstart] note: PYTHONPATH=$(pwd)/build/python to import umbra ($site is not writable)" >&2
  fi
}

build_sanitized() {
  # One clang build serves both: every umbra target with ASan + UBSan (umbra::sanitize) and the libFuzzer harnesses
  # (UMBRA_FUZZ), whose corpus replays are CTest tests of this build. Release optimisation, as the normal suite.
  local jobs=$(( $(nproc) < 2 ? $(nproc) : 2 ))
  CC=clang-15 CXX=clang++-15 cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Release \
    -DUMBRA_SANITIZE=address,undefined -DUMBRA_FUZZ=ON >/dev/null
  cmake --build build-asan -j"$jobs"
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
  sanitize)
    install_missing
    build_sanitized
    # ASAN_OPTIONS/UBSAN_OPTIONS/LSAN_OPTIONS come from the tests' CTest properties (tests/sanitizers/).
    ctest --test-dir build-asan --output-on-failure -j2
    # SECONDS 0: no fuzzing (the corpora are still replayed by CTest above).
    if [ "${2:-20}" != 0 ]; then bash tests/fuzz/run_fuzz.sh build-asan "${2:-20}"; fi
    ;;
  *)
    echo "usage: bash tools/quickstart.sh demo|test|sanitize [SECONDS]" >&2
    exit 64
    ;;
esac
