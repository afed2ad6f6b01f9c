#!/bin/sh
# `vcanoid dbc check` over the deviation corpus (tests/dbc/corpus/): a file
# with deviations exits 1 and prints the findings of its .expected file, the
# clean one exits 0, a .dbc.bad file no tool could read exits 2 with its
# positioned error; --strict refuses a deviation (exit 2, at the first
# warning's line); --json lists the warnings; `dbc write` of what the reader
# kept passes --strict.
# Usage: dbc_check_cli_test.sh VCANOID CORPUS_DIR
set -u
vcanoid=$1
cd "$2" || exit 1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
check() {  # what expected actual
  if [ "$2" = "$3" ]; then
    echo "ok   $1"
  else
    echo "FAIL $1: expected $2, got $3"
    failures=$((failures + 1))
  fi
}

for f in *.dbc; do
  stem=${f%.dbc}
  "$vcanoid" dbc check -q "$f" >"$work/out" 2>"$work/err"
  rc=$?
  want=0
  [ -s "$stem.expected" ] && want=1
  check "$f: exit" "$want" "$rc"
  if cmp -s "$work/out" "$stem.expected"; then
    echo "ok   $f: findings as in $stem.expected"
  else
    echo "FAIL $f: findings differ from $stem.expected:"
    diff "$stem.expected" "$work/out"
    failures=$((failures + 1))
  fi

  first=$(grep -m1 ': parse-warning: ' "$stem.expected" | sed 's/: parse-warning: .*//')
  "$vcanoid" dbc check -q --strict "$f" >/dev/null 2>"$work/err"
  rc=$?
  if [ -n "$first" ]; then
    check "$f --strict: exit" 2 "$rc"
    check "$f --strict: error at $first" 1 "$(grep -c "^vcanoid dbc check: $first:" "$work/err")"
  else
    check "$f --strict: exit" "$want" "$rc"
  fi

  "$vcanoid" dbc check --json "$f" >"$work/json" 2>/dev/null
  warnings=$(/usr/bin/python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["warnings"]))' "$work/json")
  check "$f --json: warnings" "$(grep -c ': parse-warning: ' "$stem.expected")" "$warnings"

  "$vcanoid" dbc write "$f" -o "$work/written.dbc" 2>/dev/null
  "$vcanoid" dbc check -q --strict "$work/written.dbc" >/dev/null 2>&1
  rc=$?
  check "$f: dbc write output passes --strict (exit 0 or 1)" yes "$([ "$rc" -le 1 ] && echo yes || echo no)"
done

for f in *.dbc.bad; do
  stem=${f%%.*}
  "$vcanoid" dbc check -q "$f" >/dev/null 2>"$work/err"
  check "$f: exit" 2 $?
  check "$f: positioned error" "vcanoid dbc check: $(cat "$stem.expected")" "$(cat "$work/err")"
done

[ "$failures" -eq 0 ] || { echo "$failures failure(s)"; exit 1; }
