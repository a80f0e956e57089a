#!/usr/bin/env bash
# Checks systemd/hatchd.service and the template systemd/hatchd@.service (docs/deployment.md), each of them:
#   1. `systemd-analyze verify` is clean (no message at all). verify insists that ExecStart's
#      binary exists, so it runs on a copy whose ExecStart names the hatchd that was built
#      (--hatchd PATH, default /usr/bin/hatchd); everything else in the copy is the same.
#   2. `systemd-analyze security --offline=true` on the unit as shipped scores at or below
#      THRESHOLD (default 2.0; lower is better, 10 is "unsafe").
# --unit FILE (repeatable) checks those units instead of both.
#
# With --package BUILD_DIR it checks the .deb instead (and only that): cpack -G DEB from
# BUILD_DIR into a temp dir, then the package must hold the binaries, both units byte for byte
# as in systemd/, the page (share/hatchd/web), /etc/hatchd/hatchd.yaml as a root-only conffile,
# and shlibdeps' Depends.
#
# Usage: tools/check-unit.sh [--hatchd PATH] [--unit FILE]... [THRESHOLD]
#        tools/check-unit.sh --package BUILD_DIR
# Exit: 0 the checks pass, 1 a check failed, 2 usage, 77 a tool is missing (systemd-analyze;
# cpack, dpkg-deb or dpkg-shlibdeps for --package): ctest's SKIP_RETURN_CODE, skipped not passed.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
units=()
hatchd=/usr/bin/hatchd
threshold=2.0
package_dir=

while [[ $# -gt 0 ]]; do
    case "$1" in
        --hatchd) hatchd=${2:?--hatchd needs a path}; shift 2 ;;
        --unit) units+=("${2:?--unit needs a file}"); shift 2 ;;
        --package) package_dir=${2:?--package needs a build dir}; shift 2 ;;
        -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
        -*) echo "check-unit: unknown option $1" >&2; exit 2 ;;
        *) threshold=$1; shift ;;
    esac
done

if [[ -n $package_dir ]]; then
    for tool in cpack dpkg-deb dpkg-shlibdeps; do
        if ! command -v "$tool" >/dev/null 2>&1; then
            echo "check-unit: SKIP: $tool is not installed (apt-get install cmake dpkg-dev)"
            exit 77
        fi
    done
    if [[ ! -f $package_dir/CPackConfig.cmake ]]; then
        echo "check-unit: no CPackConfig.cmake in '$package_dir'" >&2
        exit 2
    fi
    tmp=$(mktemp -d "${TMPDIR:-/tmp}/check-package.XXXXXX")
    trap 'rm -rf "$tmp"' EXIT
    if ! (cd "$package_dir" && cpack -G DEB -B "$tmp/out") >"$tmp/cpack.log" 2>&1; then
        echo "check-unit: FAIL: cpack -G DEB:"
        cat "$tmp/cpack.log"
        exit 1
    fi
    deb=$(ls "$tmp"/out/*.deb 2>/dev/null | head -n 1)
    if [[ -z $deb ]]; then
        echo "check-unit: FAIL: cpack made no .deb:"
        cat "$tmp/cpack.log"
        exit 1
    fi
    failed=0
    contents=$(dpkg-deb -c "$deb")
    for path in ./usr/bin/hatchd ./usr/lib/systemd/system/hatchd.service \
                ./usr/lib/systemd/system/hatchd@.service \
                ./usr/lib/modules-load.d/hatchd.conf ./etc/hatchd/hatchd.yaml \
                ./usr/share/hatchd/web/index.html ./usr/share/hatchd/web/app.js \
                ./usr/share/hatchd/web/style.css ./usr/share/doc/hatchd/deployment.md; do
        if ! printf '%s\n' "$contents" | grep -q " $path\$"; then
            echo "check-unit: FAIL: $path is not in $(basename "$deb")"
            failed=1
        fi
    done
    if ! printf '%s\n' "$contents" | grep -q '^-rw------- root/root .* \./etc/hatchd/hatchd\.yaml$'; then
        echo "check-unit: FAIL: /etc/hatchd/hatchd.yaml is not 0600 root (it may hold the token)"
        failed=1
    fi
    dpkg-deb -e "$deb" "$tmp/control"
    if ! grep -qx '/etc/hatchd/hatchd.yaml' "$tmp/control/conffiles" 2>/dev/null; then
        echo "check-unit: FAIL: /etc/hatchd/hatchd.yaml is not a conffile"
        failed=1
    fi
    if ! dpkg-deb -f "$deb" Depends | grep -q 'libsystemd0'; then
        echo "check-unit: FAIL: Depends lacks libsystemd0 (shlibdeps): $(dpkg-deb -f "$deb" Depends)"
        failed=1
    fi
    dpkg-deb -x "$deb" "$tmp/root"
    for name in hatchd.service hatchd@.service; do
        if ! cmp -s "$here/../systemd/$name" "$tmp/root/usr/lib/systemd/system/$name"; then
            echo "check-unit: FAIL: the packaged $name differs from systemd/$name"
            failed=1
        fi
    done
    if [[ $failed -eq 0 ]]; then
        echo "check-unit: package: $(basename "$deb") holds the units, the page, the conffile and the binaries"
    fi
    exit "$failed"
fi

if ! [[ $threshold =~ ^[0-9]+(\.[0-9]+)?$ ]]; then
    echo "check-unit: threshold must be a number such as 2.0, not '$threshold'" >&2
    exit 2
fi
if ! command -v systemd-analyze >/dev/null 2>&1; then
    echo "check-unit: SKIP: systemd-analyze is not installed (apt-get install systemd)"
    exit 77
fi
if [[ ${#units[@]} -eq 0 ]]; then
    units=("$here/../systemd/hatchd.service" "$here/../systemd/hatchd@.service")
fi
for unit in "${units[@]}"; do
    if [[ ! -f $unit ]]; then
        echo "check-unit: no unit file at $unit" >&2
        exit 2
    fi
done
if [[ $hatchd != /* || ! -x $hatchd ]]; then
    echo "check-unit: --hatchd must be an absolute path to an executable, not '$hatchd'" >&2
    exit 2
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/check-unit.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
failed=0

for unit in "${units[@]}"; do
    name=$(basename "$unit")

    # ---- 1. verify (on a copy with ExecStart pointing at the built binary; the name stays, so
    # a template is verified as a template)
    copy="$tmp/$name"
    sed "s#^ExecStart=/usr/bin/hatchd #ExecStart=$hatchd #" "$unit" >"$copy"
    if cmp -s "$unit" "$copy" && [[ $hatchd != /usr/bin/hatchd ]]; then
        echo "check-unit: FAIL: $name: no 'ExecStart=/usr/bin/hatchd ' line to point at $hatchd" >&2
        exit 1
    fi
    set +e
    verify_out=$(systemd-analyze verify --man=no "$copy" 2>&1)
    verify_rc=$?
    set -e
    if [[ $verify_rc -ne 0 || -n $verify_out ]]; then
        echo "check-unit: FAIL: $name: systemd-analyze verify (exit $verify_rc):"
        printf '%s\n' "$verify_out"
        failed=1
    else
        echo "check-unit: $name: verify: clean"
    fi

    # ---- 2. exposure score of the unit as shipped
    set +e
    security_out=$(systemd-analyze security --offline=true --no-pager "$unit" 2>&1)
    security_rc=$?
    set -e
    score=$(printf '%s\n' "$security_out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
    if [[ -z $score ]]; then
        echo "check-unit: FAIL: $name: no exposure level in systemd-analyze security's output (exit $security_rc):"
        printf '%s\n' "$security_out"
        failed=1
    elif awk -v s="$score" -v t="$threshold" 'BEGIN { exit !(s > t) }'; then
        echo "check-unit: FAIL: $name: exposure $score is above $threshold; the exposed items:"
        printf '%s\n' "$security_out" | grep '✗' || true
        failed=1
    else
        echo "check-unit: $name: security: exposure $score (threshold $threshold); still exposed:"
        printf '%s\n' "$security_out" | grep '✗' | sed 's/  */ /g' || true
    fi
done

exit "$failed"
