#!/usr/bin/env bash
# cli_front_test.sh BIN_DIR COMMAND_TABLE_H: the `vcanoid` front lists every
# command, execs the tool beside itself with argv, stdin, stdout, stderr and
# exit status passed through, and says so when a tool is missing; the tools
# run in shell loops load none of the heavy libraries (OpenCV, MuJoCo,
# pocketsphinx, espeak-ng).
set -uo pipefail
bin="$1"
table="$2"
vcanoid="$bin/vcanoid"
work=$(mktemp -d "${TMPDIR:-/tmp}/vcanoid-cli-front-XXXXXX")
trap 'rm -rf "$work"' EXIT
failures=0
check() {
  if [[ "$2" == "$3" ]]; then echo "ok   $1"; else echo "FAIL $1: expected [$2], got [$3]"; failures=$((failures + 1)); fi
}

# Failure cases first.
"$vcanoid" frobnicate >/dev/null 2>"$work/err"
check "unknown command -> 2" 2 $?
check "unknown command is named" 1 "$(grep -c "unknown command 'frobnicate'" "$work/err")"
"$vcanoid" >/dev/null 2>&1
check "no command -> 2" 2 $?
"$vcanoid" bench frobnicate >/dev/null 2>&1
check "unknown bench -> 2" 2 $?
# The robot processes and the code generator follow the same exit rule.
for exe in vcanoid-dbcgen vcanoid-sim; do
  "$bin/$exe" --frobnicate >/dev/null 2>&1
  check "$exe bad usage -> 2" 2 $?
done
# A front without its tools beside it names the path it tried.
mkdir "$work/alone" && cp "$vcanoid" "$work/alone/"
"$work/alone/vcanoid" trace stats x.log >/dev/null 2>"$work/err"
check "missing tool -> 1" 1 $?
check "missing tool names its path" 1 "$(grep -c "cannot run $work/alone/vcanoid-trace" "$work/err")"

# Every command of the generated table is listed with its summary, and its
# tool exists beside vcanoid.
"$vcanoid" --help >"$work/help" 2>&1
check "--help -> 0" 0 $?
"$vcanoid" bench --help >"$work/bench" 2>&1
check "bench --help -> 0" 0 $?
"$vcanoid" eval --help >"$work/eval" 2>&1
check "eval --help -> 0" 0 $?
entries=0
while IFS='|' read -r group name summary tool; do
  entries=$((entries + 1))
  case "$group" in
    kTop) list="$work/help" ;;
    kBench) list="$work/bench" ;;
    *) list="$work/eval" ;;
  esac
  check "$group $name listed with its summary" 1 "$(grep -F -- "$summary" "$list" | grep -c -E "^  $name +")"
  check "$group $name: $tool is built" 1 "$([[ -x "$bin/$tool" ]] && echo 1 || echo 0)"
done < <(sed -n 's/^ *{Group::\(k[A-Za-z]*\), "\([^"]*\)", "\([^"]*\)", "\([^"]*\)"},$/\1|\2|\3|\4/p' "$table")
check "the table has the commands" 1 "$((entries > 10 ? 1 : 0))"
check "bench cli is listed" 1 "$(grep -c '^  cli ' "$work/bench")"

# argv, stdin, stdout and the exit status pass through the front.
printf '(0.000000) can0 123#11\n(0.001000) can0 123#22\n' >"$work/small.log"
"$vcanoid" trace stats --from candump /dev/stdin <"$work/small.log" >"$work/stats" 2>&1
check "trace stats on stdin -> 0" 0 $?
check "trace stats read the frames from stdin" 1 "$(grep -q '123' "$work/stats" && echo 1 || echo 0)"
printf 'VERSION ""\nBO_ 256 A: 8 N\n SG_ X : 0|16@1+ (1,0) [0|1] "" N\n SG_ Y : 8|16@1+ (1,0) [0|1] "" N\n' >"$work/overlap.dbc"
"$vcanoid" dbc check "$work/overlap.dbc" >/dev/null 2>&1
check "dbc check with findings -> 1 (the tool's status)" 1 $?
"$vcanoid" dbc check "$work/missing.dbc" >/dev/null 2>&1
check "dbc check of a missing file -> 2 (the tool's status)" 2 $?
"$vcanoid" dbc write "$work/overlap.dbc" -o - >"$work/written" 2>/dev/null
check "dbc write to stdout reaches ours" 1 "$(grep -c '^BO_ 256 A' "$work/written")"

# The shell-loop tools and the front load no heavy library.
for tool in vcanoid vcanoid-trace vcanoid-dbc; do
  check "$tool loads no OpenCV/MuJoCo/voice" 0 "$(ldd "$bin/$tool" | grep -c -E 'libopencv|libmujoco|pocketsphinx|espeak')"
done
((failures == 0)) || { echo "$failures check(s) failed"; exit 1; }
