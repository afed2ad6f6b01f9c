#!/bin/sh
# `cmake --install` gives a tree that works on its own: with the source
# folder out of sight (an empty tmpfs mounted over it in a private mount
# namespace, as root), the installed `vcanoid up --script`, `vcanoid plan`
# and `vcanoid eval language` run from their own share/vcanoid, and no
# installed file names the source folder.
#   install_test.sh BUILD_DIR SOURCE_DIR
set -eu
build="$1"; src="$2"
work=$(mktemp -d "${TMPDIR:-/tmp}/vcanoid-install-test-XXXXXX")
fail() { echo "FAIL: $*"; echo "scratch files kept in $work"; exit 1; }

cmake --install "$build" --prefix "$work/prefix" >"$work/install.txt" 2>&1 || { cat "$work/install.txt"; fail "cmake --install"; }
for f in vcanoid vcanoid-sim vcanoid-bus vcanoid-joint vcanoid-sensor vcanoid-host; do
  [ -x "$work/prefix/bin/$f" ] || fail "bin/$f not installed"
done
# Every command tool the vcanoid front execs, and the plot module.
for f in "$build"/bin/vcanoid-*; do
  [ -x "$work/prefix/bin/${f##*/}" ] || fail "bin/${f##*/} not installed"
done
[ -f "$work/prefix/lib/vcanoid/vcanoid_trace_plot_png.so" ] || fail "lib/vcanoid/vcanoid_trace_plot_png.so not installed"
[ -f "$work/prefix/share/vcanoid/models/vcanoid_humanoid/robot.json" ] || fail "robot model not installed"
[ -f "$work/prefix/share/vcanoid/dbc/vcanoid.dbc" ] || fail "vcanoid.dbc not installed"
[ -f "$work/prefix/share/vcanoid/language/eval_set.jsonl" ] || fail "language evaluation set not installed"
if grep -rlF "$src" "$work/prefix" >"$work/names-source.txt"; then
  cat "$work/names-source.txt"; fail "installed files name the source folder $src"
fi

printf 'wait operational 1\npose stand\nwait 0.3\nstatus\nquit\n' >"$work/script.vcs"
cat >"$work/run.sh" <<SH
set -eu
cd "$work"
bin="$work/prefix/bin"
"\$bin/vcanoid" up --script script.vcs --pace unpaced --quiet --run-dir "$work/run" >up.txt 2>&1 || { echo "vcanoid up --script failed:"; cat up.txt; exit 1; }
"\$bin/vcanoid" plan "stand up" >plan.txt 2>&1 || { echo "vcanoid plan failed:"; cat plan.txt; exit 1; }
grep -q '"intent": "stand"' plan.txt || { echo "vcanoid plan did not plan a stand:"; cat plan.txt; exit 1; }
"\$bin/vcanoid" eval language --json >eval.txt 2>&1 || { echo "vcanoid eval language failed:"; cat eval.txt; exit 1; }
grep -q '"intent_accuracy"' eval.txt || { echo "vcanoid eval language printed no intent_accuracy:"; cat eval.txt; exit 1; }
SH

# The source folder (which holds the build tree) out of sight, where the
# machine allows a private mount namespace; otherwise run as it is, and say so.
if [ "$(id -u)" -eq 0 ] && unshare -m true 2>/dev/null; then
  unshare -m sh -c "mount -t tmpfs vcanoid-hidden '$src' && [ ! -e '$src/CMakeLists.txt' ] && sh '$work/run.sh'" || fail "the installed tree does not work without the source folder"
  echo "install test: ok, with $src hidden"
else
  sh "$work/run.sh" || fail "the installed tree does not work"
  echo "install test: ok (source folder not hidden: needs root and unshare)"
fi
rm -rf "$work"
