#!/usr/bin/env bash
# vcanoid_vcan_cli_test.sh VCANOID: `vcanoid vcan up|status|down` on real vcan
# (ctest runs it inside UML through tools/uml/vcan-exec).
set -uo pipefail
vcanoid="$1"
failures=0
check() {
  if [[ "$2" == "$3" ]]; then echo "ok   $1"; else echo "FAIL $1: expected [$2], got [$3]"; failures=$((failures + 1)); fi
}
"$vcanoid" vcan frob >/dev/null 2>&1
check "unknown subcommand -> 2" 2 $?
"$vcanoid" vcan up vcan5
check "up vcan5 -> 0" 0 $?
ip link show vcan5 >/dev/null 2>&1
check "ip sees vcan5" 0 $?
check "status lists vcan5 up" 1 "$("$vcanoid" vcan status | grep -c '^vcan5 .* UP ')"
"$vcanoid" vcan down vcan5
check "down vcan5 -> 0" 0 $?
ip link show vcan5 >/dev/null 2>&1
check "vcan5 gone" 1 $?
"$vcanoid" vcan down vcan5 2>/dev/null
check "down of a missing vcan5 -> 1" 1 $?
((failures == 0)) || { echo "$failures check(s) failed"; exit 1; }
