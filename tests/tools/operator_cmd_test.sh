#!/usr/bin/env bash
# operator_cmd_test.sh BIN_DIR: `vcanoid operator enroll` stores a hash (never
# the passphrase) in a 0600 file, `list` names the operator, bad names and
# short passphrases exit 2 and change nothing, and the host logs the enrolled
# operator in at start (--login) and refuses a wrong passphrase.
set -uo pipefail
bin="$1"
vcanoid="$bin/vcanoid"
work=$(mktemp -d "${TMPDIR:-/tmp}/vcanoid-operator-XXXXXX")
trap 'rm -rf "$work"' EXIT
failures=0
check() {
  if [[ "$2" == "$3" ]]; then echo "ok   $1"; else echo "FAIL $1: expected [$2], got [$3]"; failures=$((failures + 1)); fi
}
file="$work/operators"
echo "correct horse battery" >"$work/pass"

"$vcanoid" operator enroll ada --operator-file "$file" --passphrase-file "$work/pass" 2>"$work/err"
check "enroll -> 0" 0 $?
check "file mode 0600" 600 "$(stat -c %a "$file")"
check "no passphrase in the file" 0 "$(grep -c "correct horse" "$file")"
check "an argon2id hash" 1 "$(grep -c '^ada \$argon2id\$' "$file")"
check "list -> ada" ada "$("$vcanoid" operator list --operator-file "$file")"

before=$(cat "$file")
echo "short" | "$vcanoid" operator enroll bob --operator-file "$file" 2>"$work/err"
check "short passphrase -> 2" 2 $?
check "short passphrase is said" 1 "$(grep -c "passphrase" "$work/err")"
"$vcanoid" operator enroll "no spaces" --operator-file "$file" --passphrase-file "$work/pass" 2>"$work/err"
check "bad name -> 2" 2 $?
"$vcanoid" operator enroll carl --operator-file "$file" --passphrase-file "$work/missing" 2>"$work/err"
check "missing passphrase file -> 2" 2 $?
check "file unchanged by refusals" "$before" "$(cat "$file")"
"$vcanoid" operator >/dev/null 2>&1
check "no subcommand -> 2" 2 $?

# The host at start: the right passphrase logs in, a wrong one ends the start.
printf 'wait operational 5\nquit\n' >"$work/s.vcs"
"$vcanoid" up --script "$work/s.vcs" --pace unpaced --fixed-base --run-dir "$work/run1" --quiet \
  --operator-file "$file" --login ada --passphrase-file "$work/pass" >"$work/up1" 2>&1
check "up --login -> 0" 0 $?
check "logged in" 1 "$(grep -c "operator ada logged in" "$work/up1")"
echo "not the passphrase" >"$work/wrong"
"$vcanoid" up --script "$work/s.vcs" --pace unpaced --fixed-base --run-dir "$work/run2" --quiet \
  --operator-file "$file" --login ada --passphrase-file "$work/wrong" >"$work/up2" 2>&1
status=$?
check "up with a wrong passphrase fails" 1 $((status != 0))
check "the refusal names --login" 1 "$(grep -c -- "--login ada" "$work/up2")"

if ((failures > 0)); then echo "$failures failure(s)"; exit 1; fi
echo "all passed"
