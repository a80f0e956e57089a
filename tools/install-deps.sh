#!/usr/bin/env bash
# Installs hatchd's build and test dependencies from Debian 12 packages.
#   tools/install-deps.sh           everything: building, the tests, benchmarks, fuzzing, the page's
#   tools/install-deps.sh --build   what building hatchd, hatch-sim and hatch-eval needs (the demo)
# Idempotent: prints nothing and touches nothing when everything is already there.
set -euo pipefail

BUILD_PACKAGES=(
    # toolchain (ccache: used by every build when it is there)
    build-essential cmake ninja-build pkg-config ccache
    # libraries (design card + what the issues justify)
    libeigen3-dev libboost-dev libspdlog-dev libfmt-dev libyaml-cpp-dev libmodbus-dev
    libcli11-dev nlohmann-json3-dev libsystemd-dev libpng-dev
    # the demo's table (tools/demo-table.py)
    python3
)
TEST_PACKAGES=(
    # clang for the fuzz targets and the format check
    clang clang-format
    # libFuzzer, ASan and UBSan runtimes for clang (tools/run-fuzz.sh): Debian only recommends
    # them beside clang, and recommends are not installed here
    libclang-rt-14-dev
    # tests and benchmarks (libpcap: the capture reader is checked against it)
    libpcap-dev libgtest-dev libgmock-dev libbenchmark-dev
    # python3-pymodbus cannot import its server without python3-serial and
    # python3-serial-asyncio, which Debian lists only as its recommends
    python3 python3-pymodbus python3-serial python3-serial-asyncio
    # peers and tools the tests run: socat (pty pairs), tcpdump and tshark (captures), mbpoll (a
    # PLC's Modbus client), iproute2 (ip), procps (ps), systemd (systemd-analyze), dpkg-dev
    # (dpkg-shlibdeps) and file (cpack -G DEB with SHLIBDEPS), coreutils' timeout
    socat tcpdump tshark mbpoll iproute2 procps systemd dpkg-dev file coreutils
    # plots in the scenario report (tools/plot-results.py, Agg backend)
    python3-matplotlib
    # the commissioning page and /metrics (tests/web, tests only; the daemon needs none of it):
    # headless Chromium driven by Debian's Selenium (under /usr/bin/python3), and Prometheus
    # scraping /metrics. What Selenium imports (urllib3, certifi, trio, trio-websocket) are
    # Depends; chromium-driver is only its Recommends, hence listed. Headless Chromium needs none
    # of chromium's Recommends (fonts come through fontconfig's Depends)
    chromium chromium-driver python3-selenium prometheus
)
case "${1:-}" in
    --build) PACKAGES=("${BUILD_PACKAGES[@]}") ;;
    "") PACKAGES=("${BUILD_PACKAGES[@]}" "${TEST_PACKAGES[@]}") ;;
    *)
        echo "usage: tools/install-deps.sh [--build]" >&2
        exit 2
        ;;
esac

missing=()
for p in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    echo "install-deps: missing packages: ${missing[*]}" >&2
    echo "install-deps: run as root (or: sudo $0)" >&2
    exit 1
fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
