#!/bin/sh
# Issue 4 on real vcan (run by tools/uml/vcan-exec, inside user-mode Linux
# when this kernel has no CAN):
#  1. canplayer plays a log vcanoid wrote onto vcan0 while `vcanoid trace
#     record` records vcan0; the recording holds the same frames.
#  2. `vcanoid trace replay` plays a `candump -L` log vcanoid did not write
#     onto vcan0 while candump captures it; the capture holds the same frames.
#  3. canplayer plays a multi-bus recording (two buses, one time order, epoch
#     time, as `vcanoid up --record` writes it) onto vcan0 and vcan1 while
#     candump captures both; the capture holds the same frames in the same
#     order across both interfaces.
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

# A multi-bus recording: leg_l and leg_r interleaved in one time order (a tie
# at .003000 is in bus order), epoch time from the default base.
cat > multi.log <<'LOG'
(1767225600.001000) leg_l 101#0100
(1767225600.001500) leg_r 201#0200
(1767225600.002000) leg_l 102#0101
(1767225600.002200) leg_r 202#0201
(1767225600.003000) leg_l 103#0102
(1767225600.003000) leg_r 203#0202
(1767225600.004500) leg_r 204##10102030405060708090A0B0C
(1767225600.005000) leg_l 12345678#0103
(1767225600.006000) leg_l 105#0104
(1767225600.006100) leg_r 205#0204
LOG
"$VCANOID" trace convert multi.log multi2.log
# candump may take seconds to start inside UML: a marker frame (7FF, not in
# the recording) on each interface until both show up in its capture
# (line-buffered), then the recording, then until all its frames are in.
stdbuf -oL candump -L vcan0 vcan1 > multi_captured.log &
dump=$!
i=0
until grep -q ' vcan0 7FF#$' multi_captured.log && grep -q ' vcan1 7FF#$' multi_captured.log; do
  [ $i -lt 300 ] || fail "candump did not start capturing vcan0 and vcan1"
  cansend vcan0 7FF#; cansend vcan1 7FF#
  sleep 0.1; i=$((i + 1))
done
canplayer -I multi2.log vcan0=leg_l vcan1=leg_r
i=0
while [ "$(grep -vc ' 7FF#$' multi_captured.log)" -lt 10 ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
kill $dump; wait $dump 2>/dev/null || true
# The same frames, interfaces named back, in the recording's order. candump
# reads its two sockets in turn, so its lines are in the order it read them;
# its (kernel) timestamps give the order they were sent in. vcanoid writes
# candump's FD flags (with the FDF bit, "##5") as it writes its own ("##1").
grep -v ' 7FF#$' multi_captured.log | sort -s -k1,1 | sed -e 's/ vcan0 / leg_l /' -e 's/ vcan1 / leg_r /' > multi_named_raw.log
"$VCANOID" trace convert multi_named_raw.log multi_named.log
cut -d' ' -f2- multi2.log > want.txt
cut -d' ' -f2- multi_named.log > got.txt
cmp -s want.txt got.txt || { diff want.txt got.txt; fail "candump's capture of the multi-bus recording is not the recording in its order"; }
"$VCANOID" trace diff multi2.log multi_named.log --dbc "$DBC" || fail "candump's capture of the multi-bus recording differs"
echo "ok: canplayer -> trace record, trace replay -> candump and a multi-bus recording -> canplayer -> candump carry the same frames"
rm -rf "$work"
