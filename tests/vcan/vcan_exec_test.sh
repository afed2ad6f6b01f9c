#!/usr/bin/env bash
# vcan_exec_test.sh SOURCE_DIR: how tools/uml/vcan-exec picks its path
# (direct, UML, skip), which every vcanoid_add_vcan_test() test relies on.
set -uo pipefail
src="$(realpath -- "${1:?usage: vcan_exec_test.sh SOURCE_DIR}")"
vcan_exec="$src/tools/uml/vcan-exec"
uml_run="$src/tools/uml-run"
failures=0
check() {
  if [[ "$2" == "$3" ]]; then echo "ok   $1"; else echo "FAIL $1: expected [$2], got [$3]"; failures=$((failures + 1)); fi
}
err="$(mktemp)"
trap 'rm -f -- "$err"' EXIT

# Failures first. Nothing here has a vcanoidnone0 interface.
VCANOID_VCAN_MODE=sideways "$vcan_exec" -- true 2>/dev/null
check "unknown VCANOID_VCAN_MODE -> 125" 125 $?
"$vcan_exec" --timeout soon -- true 2>/dev/null
check "bad --timeout -> 125" 125 $?
"$vcan_exec" 2>/dev/null
check "no command -> 125" 125 $?
VCANOID_VCAN_MODE=direct "$vcan_exec" --ifaces vcanoidnone0 -- true 2>"$err"
check "forced direct without the interface -> 125" 125 $?
check "forced direct says which interface" 1 "$(grep -c 'vcanoidnone0 is not an up CAN interface' "$err")"
VCANOID_UML_LINUX=/nonexistent/linux.uml "$vcan_exec" --ifaces vcanoidnone0 -- true 2>"$err"
check "no interface and no UML -> 77 (skipped)" 77 $?
check "the skip says what to install" 1 "$(grep -c 'skipped: .*install user-mode-linux' "$err")"
VCANOID_VCAN_REQUIRED=1 VCANOID_UML_LINUX=/nonexistent/linux.uml "$vcan_exec" --ifaces vcanoidnone0 -- true 2>/dev/null
check "... unless VCANOID_VCAN_REQUIRED=1 -> 125" 125 $?

if ! command -v linux.uml >/dev/null 2>&1; then
  echo "no linux.uml: the UML and direct paths are not checked"
  ((failures == 0)) || exit 1
  exit 77
fi

# Auto picks UML when the interfaces are missing here, and passes status through.
if [[ ! -e /sys/class/net/vcan3 ]]; then
  "$vcan_exec" --ifaces vcan3 -- sh -c 'test -e /sys/class/net/vcan3 && exit 4'
  check "auto without vcan3 runs in UML, which has vcan3 -> 4" 4 $?
fi
# Inside UML vcan0 exists, so auto runs directly; with no UML to fall back on,
# anything but direct would exit 77.
"$uml_run" -- env VCANOID_UML_LINUX=/nonexistent/linux.uml "$vcan_exec" -- sh -c 'exit 5'
check "auto with an up vcan0 runs directly -> 5" 5 $?
"$uml_run" -- sh -c "ip link set down vcan0 && VCANOID_UML_LINUX=/nonexistent/linux.uml '$vcan_exec' -- true" 2>/dev/null
check "a vcan0 that is down does not count -> 77" 77 $?

((failures == 0)) || { echo "$failures check(s) failed"; exit 1; }
echo "all checks passed"
