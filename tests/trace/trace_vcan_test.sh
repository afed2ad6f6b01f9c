#!/bin/sh
# Issue 4 on real vcan (run by tools/uml/vcan-exec, inside user-mode Linux
# when this kernel has no CAN):
#  1. canplayer plays a log vcanoid wrote onto vcan0 while `vcanoid trace
#     record` records vcan0; the recording holds the same frames.
#  2. `vcanoid trace replay` plays a `candump -L` log vcanoid did not write
#     onto vcan0 while candump captures it; the capture holds the same frames.
# Frames are compared by `vcanoid trace diff` (per ID, in order, bytes and
# signals). Usage: trace_vcan_test.sh VCANOID DBC
set -eu
VCANOID=$1
DBC=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/vcanoid-trace-vcan-XXXXXX")
cd "$work"
fail() { echo "FAIL: $*"; exit 1; }

# A vcanoid-written log on vcan0: classic, extended, RTR-free, FD frames.
cat > ours.log <<'LOG'
(1700000000.000000) vcan0 123#DEADBEEF
(1700000000.002000) vcan0 12345678#1122
(1700000000.004000) vcan0 182##1002039300000000000000000
(1700000000.006000) vcan0 7E8#0102030405060708
(1700000000.008000) vcan0 280#0100
LOG
"$VCANOID" trace convert ours.log ours2.log
"$VCANOID" trace record --bus vcan0=socketcan:vcan0 --out rec.log --no-progress &
rec=$!
# Loading vcanoid over UML's hostfs takes seconds: its channel is open and
# its signal handlers are set once the output file exists.
i=0
while [ ! -e rec.log ] && [ $i -lt 600 ]; do sleep 0.1; i=$((i + 1)); done
sleep 0.5
canplayer -I ours2.log
sleep 0.5
kill -TERM $rec
wait $rec || fail "trace record exited with $?"
"$VCANOID" trace diff ours2.log rec.log --dbc "$DBC" || fail "the recording of canplayer's frames differs"

# A log vcanoid did not write: candump -L of cansend's frames.
candump -L vcan0 > foreign.log &
dump=$!
sleep 0.5
cansend vcan0 321#11223344
cansend vcan0 1ABCDEF0#55
cansend vcan0 185##1AABBCCDDEEFF00112233445566
cansend vcan0 280#0203
sleep 0.5
kill $dump; wait $dump 2>/dev/null || true
[ "$(wc -l < foreign.log)" -eq 4 ] || fail "candump captured $(wc -l < foreign.log) frames, wanted 4"
candump -L vcan0 > captured.log &
dump=$!
sleep 0.5
"$VCANOID" trace replay foreign.log --backend socketcan --no-progress
sleep 0.5
kill $dump; wait $dump 2>/dev/null || true
"$VCANOID" trace diff foreign.log captured.log --dbc "$DBC" || fail "candump's capture of the replay differs"
echo "ok: canplayer -> trace record and trace replay -> candump carry the same frames"
rm -rf "$work"
