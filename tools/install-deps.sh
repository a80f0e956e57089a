#!/usr/bin/env bash
# Installs hatchd's build and test dependencies from Debian 12 packages.
# Idempotent: prints nothing and touches nothing when everything is already there.
set -euo pipefail

PACKAGES=(
    # toolchain
    build-essential cmake ninja-build pkg-config clang clang-format
    # libraries (design card + what the issues justify)
    libeigen3-dev libboost-dev libspdlog-dev libfmt-dev libyaml-cpp-dev libmodbus-dev
    libcli11-dev nlohmann-json3-dev libpcap-dev libsystemd-dev libpng-dev
    # tests and benchmarks
    libgtest-dev libgmock-dev libbenchmark-dev python3 python3-pymodbus socat tcpdump tshark
    mbpoll iproute2 procps systemd
    # plots in the scenario report (tools/plot-results.py, Agg backend)
    python3-matplotlib
)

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
