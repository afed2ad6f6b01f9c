#!/usr/bin/env bash
# uml_run_test.sh UML_RUN: tools/uml-run's contract. Each check boots UML
# (about 5 s), so checks share boots where they can.
set -uo pipefail

uml_run="$(realpath -- "${1:?usage: uml_run_test.sh path/to/uml-run}")"
if ! command -v "${VCANOID_UML_LINUX:-linux.uml}" >/dev/null 2>&1; then
  echo "skipped: no linux.uml (install user-mode-linux kmod iproute2 can-utils)" >&2
  exit 77
fi

failures=0
check() {  # check WHAT EXPECTED ACTUAL
  if [[ "$2" == "$3" ]]; then
    echo "ok   $1"
  else
    echo "FAIL $1: expected [$2], got [$3]"
    failures=$((failures + 1))
  fi
}

scratch="$(mktemp -d "${TMPDIR:-/tmp}/uml_run_test.XXXXXX")"
trap 'rm -rf -- "$scratch"' EXIT

# --- failures first: uml-run's own errors are 125 and say what to install ---
"$uml_run" >/dev/null 2>"$scratch/err"
check "no command -> 125" 125 $?
"$uml_run" --ifaces 'vcan 0' -- true 2>/dev/null
check "bad interface name -> 125" 125 $?
"$uml_run" --timeout soon -- true 2>/dev/null
check "bad timeout -> 125" 125 $?
VCANOID_UML_LINUX=/nonexistent/linux.uml "$uml_run" -- true 2>"$scratch/err"
check "missing linux.uml -> 125" 125 $?
check "missing linux.uml names the packages" 1 "$(grep -c 'install user-mode-linux kmod iproute2 can-utils' "$scratch/err")"
VCANOID_UML_MODULES="$scratch" "$uml_run" -- true 2>"$scratch/err"
check "missing modules -> 125" 125 $?
check "missing modules names the packages" 1 "$(grep -c 'install user-mode-linux' "$scratch/err")"

# --- the command's status is the runner's status ---------------------------
"$uml_run" -- false
check "false -> 1" 1 $?
"$uml_run" -- sh -c 'exit 7'
check "exit 7 -> 7" 7 $?
"$uml_run" -- sh -c 'kill -KILL $$'
check "killed by SIGKILL -> 137" 137 $?
"$uml_run" -- /nonexistent/command 2>/dev/null
check "missing command -> 127" 127 $?

# --- stdout and stderr stay apart; environment and cwd carry over ----------
mkdir -p "$scratch/cwd"
(cd "$scratch/cwd" && VCANOID_T='a b$c' GTEST_T=g OTHER_T=o \
  "$uml_run" -- bash -c 'echo "out $PWD [$VCANOID_T] [$GTEST_T] [${OTHER_T-unset}] [$HOME]"; echo err >&2; exit 3' \
  >"$scratch/out" 2>"$scratch/err")
check "status with output -> 3" 3 $?
check "stdout, cwd, forwarded env" "out $scratch/cwd [a b\$c] [g] [unset] [$HOME]" "$(cat "$scratch/out")"
check "stderr separate" "err" "$(cat "$scratch/err")"

# --- interfaces: default vcan0, a list, none; a candump/cansend exchange -----
"$uml_run" -- sh -c 'ip link show vcan0 && cansend vcan0 123#11 && echo ok' >"$scratch/out" 2>&1
check "default vcan0 is up and takes cansend" 0 $?
check "default vcan0 output" 1 "$(grep -c '^ok$' "$scratch/out")"
"$uml_run" --ifaces vcan0,vcan1 -- bash -c '
  candump -L -n 2 vcan1 >"$1" & p=$!
  for i in $(seq 50); do cansend vcan1 5A5#0102; [ -s "$1" ] && break; sleep 0.1; done
  cansend vcan1 1ABCDEF0#FF
  wait $p || exit 9
  test -e /sys/class/net/vcan0' _ "$scratch/dump"
check "two interfaces, candump gets cansend frames" 0 $?
check "candump -L format" "vcan1 5A5#0102" "$(head -n 1 "$scratch/dump" | cut -d' ' -f2-)"
"$uml_run" --ifaces none -- test -e /sys/class/net/vcan0
check "--ifaces none creates no vcan0" 1 $?

# --- two runs at once keep their own statuses ------------------------------
"$uml_run" -- sh -c 'exit 11' & p1=$!
"$uml_run" -- sh -c 'exit 12' & p2=$!
wait $p1; s1=$?
wait $p2; s2=$?
check "parallel run 1 -> 11" 11 $s1
check "parallel run 2 -> 12" 12 $s2

# --- timeout: 124, UML killed, temp dir gone ------------------------------
mkdir "$scratch/tmp"
TMPDIR="$scratch/tmp" "$uml_run" --timeout 3 -- sleep 120 2>"$scratch/err"
check "timeout -> 124" 124 $?
check "timeout is reported" 1 "$(grep -c 'timed out after 3 s' "$scratch/err")"
check "no UML of that run left" "" "$(pgrep -f "$scratch/tmp" || true)"
check "its temp dir removed" "" "$(ls -A "$scratch/tmp")"

# --- SIGKILL of the runner (no trap runs): its watchdog still kills UML ------
mkdir "$scratch/tmp2"
TMPDIR="$scratch/tmp2" "$uml_run" -- sleep 120 & runner=$!
for _ in $(seq 100); do [[ -e "$(echo "$scratch"/tmp2/uml-run.*/uml)" ]] && break; sleep 0.1; done
sleep 2
kill -KILL "$runner"
wait "$runner" 2>/dev/null
for _ in $(seq 50); do [[ -z "$(pgrep -f "$scratch/tmp2" || true)" && -z "$(ls -A "$scratch/tmp2")" ]] && break; sleep 0.2; done
check "runner SIGKILLed: no UML of that run left" "" "$(pgrep -f "$scratch/tmp2" || true)"
check "runner SIGKILLed: its temp dir removed" "" "$(ls -A "$scratch/tmp2")"

if ((failures > 0)); then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all checks passed"
