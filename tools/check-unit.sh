#!/usr/bin/env bash
# Checks systemd/hatchd.service (issue 8 "systemd", issue 4 "Security"; docs/deployment.md):
#   1. `systemd-analyze verify` is clean (no message at all). verify insists that ExecStart's
#      binary exists, so it runs on a copy whose ExecStart names the hatchd that was built
#      (--hatchd PATH, default /usr/bin/hatchd); everything else in the copy is the same.
#   2. `systemd-analyze security --offline=true` on the unit as shipped scores at or below
#      THRESHOLD (default 2.0; lower is better, 10 is "unsafe").
#
# Usage: tools/check-unit.sh [--hatchd PATH] [--unit FILE] [THRESHOLD]
# Exit: 0 both checks pass, 1 a check failed, 2 usage, 77 systemd-analyze is missing (ctest
# SKIP_RETURN_CODE: the test is skipped, not passed).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
unit="$here/../systemd/hatchd.service"
hatchd=/usr/bin/hatchd
threshold=2.0

while [[ $# -gt 0 ]]; do
    case "$1" in
        --hatchd) hatchd=${2:?--hatchd needs a path}; shift 2 ;;
        --unit) unit=${2:?--unit needs a file}; shift 2 ;;
        -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
        -*) echo "check-unit: unknown option $1" >&2; exit 2 ;;
        *) threshold=$1; shift ;;
    esac
done

if ! [[ $threshold =~ ^[0-9]+(\.[0-9]+)?$ ]]; then
    echo "check-unit: threshold must be a number such as 2.0, not '$threshold'" >&2
    exit 2
fi
if ! command -v systemd-analyze >/dev/null 2>&1; then
    echo "check-unit: SKIP: systemd-analyze is not installed (apt-get install systemd)"
    exit 77
fi
if [[ ! -f $unit ]]; then
    echo "check-unit: no unit file at $unit" >&2
    exit 2
fi
if [[ $hatchd != /* || ! -x $hatchd ]]; then
    echo "check-unit: --hatchd must be an absolute path to an executable, not '$hatchd'" >&2
    exit 2
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/check-unit.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
failed=0

# ---- 1. verify (on a copy with ExecStart pointing at the built binary; the name stays)
copy="$tmp/$(basename "$unit")"
sed "s#^ExecStart=/usr/bin/hatchd #ExecStart=$hatchd #" "$unit" >"$copy"
if cmp -s "$unit" "$copy" && [[ $hatchd != /usr/bin/hatchd ]]; then
    echo "check-unit: FAIL: no 'ExecStart=/usr/bin/hatchd ' line to point at $hatchd" >&2
    exit 1
fi
set +e
verify_out=$(systemd-analyze verify --man=no "$copy" 2>&1)
verify_rc=$?
set -e
if [[ $verify_rc -ne 0 || -n $verify_out ]]; then
    echo "check-unit: FAIL: systemd-analyze verify (exit $verify_rc):"
    printf '%s\n' "$verify_out"
    failed=1
else
    echo "check-unit: verify: clean"
fi

# ---- 2. exposure score of the unit as shipped
set +e
security_out=$(systemd-analyze security --offline=true --no-pager "$unit" 2>&1)
security_rc=$?
set -e
score=$(printf '%s\n' "$security_out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
if [[ -z $score ]]; then
    echo "check-unit: FAIL: no exposure level in systemd-analyze security's output (exit $security_rc):"
    printf '%s\n' "$security_out"
    failed=1
elif awk -v s="$score" -v t="$threshold" 'BEGIN { exit !(s > t) }'; then
    echo "check-unit: FAIL: exposure $score is above $threshold; the exposed items:"
    printf '%s\n' "$security_out" | grep '✗' || true
    failed=1
else
    echo "check-unit: security: exposure $score (threshold $threshold); still exposed:"
    printf '%s\n' "$security_out" | grep '✗' | sed 's/  */ /g' || true
fi

exit "$failed"
