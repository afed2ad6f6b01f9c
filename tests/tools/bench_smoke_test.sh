#!/bin/sh
# Every `vcanoid bench X --json` runs, small, and prints one JSON object with
# the figures its issue names, each a finite number, plus the invariants
# that hold whatever the machine's speed. No figure is compared with a goal
# here: the benchmarks measure, tests do not time.
set -eu
vcanoid="$1"
work=$(mktemp -d "${TMPDIR:-/tmp}/vcanoid-bench-smoke-XXXXXX")
trap 'rm -rf "$work"' EXIT
fail=0

run() {
  name="$1"; shift
  if ! "$vcanoid" bench "$name" --json "$@" >"$work/$name.json" 2>"$work/$name.err"; then
    # A bench whose part was configured out (VCANOID_WITH_*) says so: skipped.
    if grep -q "built without" "$work/$name.err"; then
      echo "skip: bench $name: $(cat "$work/$name.err")"; return 1
    fi
    echo "FAIL: vcanoid bench $name --json $* exited non-zero:"; cat "$work/$name.err"; fail=1; return 1
  fi
}

cat >"$work/check.py" <<'PY'
import json, math, sys
name, keys = sys.argv[1], sys.argv[2:]
text = sys.stdin.read()
try:
    d = json.loads(text)
except ValueError as e:
    sys.exit(f"FAIL: bench {name}: not one JSON object ({e}): {text[:200]!r}")
if not isinstance(d, dict):
    sys.exit(f"FAIL: bench {name}: not a JSON object")
bad = []
for k in keys:
    if k == "model":
        if not isinstance(d.get(k), str) or not d[k]: bad.append(k)
    elif not isinstance(d.get(k), (int, float)) or isinstance(d.get(k), bool) or not math.isfinite(d[k]):
        bad.append(k)
if bad:
    sys.exit(f"FAIL: bench {name}: missing or not finite: {', '.join(bad)} in {d}")
print(f"ok: bench {name}: " + ", ".join(f"{k}={d[k]}" for k in keys))
PY
# check NAME KEYS...: NAME's output is one object, each key a finite number
# (a non-empty string for model).
check() {
  name="$1"; shift
  python3 "$work/check.py" "$name" "$@" <"$work/$name.json" || fail=1
}

if run bus --frames 20000 --pings 200; then
  check bus throughput_fps latency_p50_ratio latency_p99_ratio throughput_ratio
  python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
if d["frames_sent"] != 20000 or d["frames_received"] + d["listener_dropped"] != d["frames_sent"]:
    sys.exit("FAIL: bench bus: sent %d, received %d + dropped %d" % (d["frames_sent"], d["frames_received"], d["listener_dropped"]))
' "$work/bus.json" || fail=1
fi
if run trace --lines 20000 --replay-frames 200; then
  check trace convert_vs_log2asc replay_error_p99_us replay_error_p50_us replay_untimed_error_p99_us \
    paced_tick_lag_p99_us free_replay_error_p99_us free_replay_pacing_baseline_p99_us
  # Paced replay is lockstep: its virtual-time errors do not depend on the
  # machine's speed. The generated frames are 200-800 us apart, so none waits
  # for another: every timed frame ends on the wire at its due time, or less
  # than a bit (1 us at the default 1 Mbit/s) early where it joins an
  # arbitration just before its start (docs/bus.md), while the untimed
  # baseline lands at tick starts, hundreds of us off.
  python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
if d["lines"] != 20000 or d["replay_frames"] != 200 or d["convert_vs_log2asc"] <= 0:
    sys.exit("FAIL: bench trace: %r" % d)
if not d["replay_error_max_us"] < 1.0 or d["replay_send_retries"] != 0 or not d["replay_untimed_error_p99_us"] > 100:
    sys.exit("FAIL: bench trace: paced replay errors: %r" % d)
' "$work/trace.json" || fail=1
fi
if run dbc --seconds 0.05; then
  check dbc parse_ms generated_frames_per_s runtime_frames_per_s parse_ratio generated_ratio runtime_ratio
fi
if run firmware --duration 0.1; then
  check firmware tick_cost_us rtf_20 rtf_30 rtf_60 rtf_sim_only
fi
if run sim --seconds 0.1; then
  check sim steps_per_s cost_vs_mujoco model
fi
# Start-up of the commands run in shell loops, against /bin/true spawned the
# same way: each figure a time, each ratio finite and positive (no goal).
if run cli --runs 3; then
  check cli startup_ms_help startup_ms_trace_stats startup_ms_dbc_check startup_ms_baseline \
    startup_ratio_help startup_ratio_trace_stats startup_ratio_dbc_check
  python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
bad = [k for k in d if k.startswith("startup_") and not d[k] > 0]
if bad or d["runs"] != 3:
    sys.exit("FAIL: bench cli: not positive: %s in %r" % (bad, d))
' "$work/cli.json" || fail=1
fi
if run robot --duration 0.2; then
  check robot real_time_factor joints buses
fi
if run hil --duration 0.1 --repeat 1; then
  check hil scenario_overhead_vs_plain_run scenario_wall_s plain_wall_s virtual_s
  # Both runs cover the script: at least its wait of virtual time.
  python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
if not (d["virtual_s"] >= 0.1 and d["scenario_wall_s"] > 0 and d["plain_wall_s"] > 0):
    sys.exit("FAIL: bench hil: %r" % d)
' "$work/hil.json" || fail=1
fi
exit "$fail"
