#!/usr/bin/python3
"""Decode random payloads with vcanoid and with canmatrix and compare them.

For every DBC file given: every message both tools know gets --frames seeded
random payloads (half of those of a multiplexed message with the multiplexor
set to one of its selecting values, so every branch is decoded). vcanoid
decodes them through `vcanoid trace decode --json` (the CLI over the dbc
library), canmatrix (Debian's python3-canmatrix, run by /usr/bin/python3)
through Frame.decode. Per frame the two must report the same signals
(multiplexed: the active ones) and every physical value must agree.

A disagreement is either unexplained (the test fails) or falls under one
of the peer bugs below, each decided by a DBC rule (docs/dbc.md):

  past-payload  a signal reaching past its message's length. The bits that
                are not in the frame are not transmitted; vcanoid reads them
                as 0 and keeps the other bits at their weights (and
                `dbc check` reports outside-frame). canmatrix slices its bit
                string short, so the remaining bits move down.
  pseudo-message  BO_ 3221225472 (or 1073741824) VECTOR__INDEPENDENT_SIG_MSG,
                Vector's holder of signals in no frame: bit 30 makes it no CAN
                id. vcanoid and cantools drop it; canmatrix 0.9.5 masks the id
                to 0 before its own check for 0x40000000, so it keeps a 0-byte
                frame with id 0 (its signals decode as 0, never on the bus).
  unflagged-id  a BO_ id above 0x7FF without bit 31. canmatrix fails on the
                BO_ line ("ID out of range"), keeps no frame for it and adds
                its SG_ lines to the message before it. vcanoid takes the id
                as extended (warning). The message is compared by neither
                id: its values and those added to the previous message are
                counted here.

Usage: canmatrix_crosscheck.py --vcanoid BIN [--frames N] [--seed S]
       [--min-values N] FILE.dbc|DIR...     (DIR: every *.dbc in it)
Exit 0 when every value agrees or is explained and at least --min-values
values were compared; 1 otherwise; 2 for bad usage or a missing canmatrix.
"""

import argparse
import contextlib
import glob
import io
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile

try:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        import canmatrix.formats.dbc as cm_dbc  # prints "ldf is not supported"
except ImportError:
    print("canmatrix_crosscheck: canmatrix is missing: install python3-canmatrix "
          "(tools/install-deps --test) and run with /usr/bin/python3", file=sys.stderr)
    sys.exit(2)

FD_LENGTHS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]

BO_RE = re.compile(r"^BO_ (\d+) (\w+): (\d+) ")
SG_RE = re.compile(r"^ SG_ (\w+)(?: (M|m\d+M?))? : (\d+)\|(\d+)@([01])([+-])")
MULVAL_RE = re.compile(r"^SG_MUL_VAL_ (\d+) (\w+) (\w+) (.*);")
PER_NODE_RE = re.compile(r'^BA_ "VcanoidPerNode" BO_ (\d+) 1;')


def signal_bits(start, length, little_endian):
    """Absolute bit numbers (bit b = bit b%8 of byte b//8), LSB first."""
    if little_endian:
        return [start + i for i in range(length)]
    bits = []
    b = start
    for _ in range(length):
        bits.append(b)
        b = b - 1 if b % 8 != 0 else b + 15
    return list(reversed(bits))


def set_raw(data, bits, raw):
    for i, b in enumerate(bits):
        if b // 8 >= len(data):
            continue
        if (raw >> i) & 1:
            data[b // 8] |= 1 << (b % 8)
        else:
            data[b // 8] &= ~(1 << (b % 8))


def vcanoid_view(vcanoid, path):
    """Messages as vcanoid reads the file: the canonical DBC `dbc write` prints."""
    text = subprocess.run([vcanoid, "dbc", "write", path], check=True, capture_output=True,
                          text=True).stdout
    messages, current = {}, None
    per_node = set()
    for line in text.splitlines():
        m = BO_RE.match(line)
        if m:
            dbc_id = int(m.group(1))
            current = {"dbc_id": dbc_id, "id": dbc_id & 0x1FFFFFFF, "ext": bool(dbc_id & 0x80000000),
                       "name": m.group(2), "length": int(m.group(3)), "signals": {},
                       "mux_values": {}}
            messages[dbc_id] = current
            continue
        s = SG_RE.match(line)
        if s and current is not None:
            start, length = int(s.group(3)), int(s.group(4))
            bits = signal_bits(start, length, s.group(5) == "1")
            current["signals"][s.group(1)] = {"bits": bits, "mux": s.group(2)}
            continue
        current = None if line.strip() == "" else current
        mv = MULVAL_RE.match(line)
        if mv and int(mv.group(1)) in messages:
            values = messages[int(mv.group(1))]["mux_values"].setdefault(mv.group(3), set())
            for r in mv.group(4).split(","):
                lo, hi = (int(x) for x in r.strip().split("-"))
                values.update({lo, hi})
        pn = PER_NODE_RE.match(line)
        if pn:
            per_node.add(int(pn.group(1)))
    for msg in messages.values():
        mux = [n for n, s in msg["signals"].items() if s["mux"] == "M"]
        if mux:
            values = msg["mux_values"].setdefault(mux[0], set())
            for s in msg["signals"].values():
                if s["mux"] and s["mux"].startswith("m"):
                    values.add(int(s["mux"][1:].rstrip("M")))
        msg["per_node"] = msg["dbc_id"] in per_node
    return messages


def past_payload(sig, length):
    return any(b // 8 >= length for b in sig["bits"])


def close(v, c, scale):
    if v is None:  # vcanoid writes NaN and infinities as null
        return not math.isfinite(c)
    if not math.isfinite(c):
        return False
    return abs(v - c) <= 1e-12 * max(scale, abs(c), 1e-300)


def check_file(vcanoid, path, frames, seed, totals):
    skipped = io.StringIO()  # canmatrix prints "error with line no: N" and goes on
    with open(path, "rb") as f, contextlib.redirect_stdout(skipped):
        cm = cm_dbc.load(f)
    skipped_lines = skipped.getvalue().count("error with line no:")
    ours = vcanoid_view(vcanoid, path)
    theirs = {}
    for fr in cm.frames:
        key = fr.arbitration_id.id | (0x80000000 if fr.arbitration_id.extended else 0)
        theirs[key] = fr
    name = os.path.basename(path)
    stats = {"frames": 0, "values": 0, "agree": 0, "unexplained": 0, "explained": {}}
    notes = []

    def explain(category, text):
        stats["explained"][category] = stats["explained"].get(category, 0) + 1
        totals["explained"][category] = totals["explained"].get(category, 0) + 1

    def unexplained(text):
        stats["unexplained"] += 1
        if len(notes) < 20:
            notes.append(text)

    # Messages vcanoid took as extended although written without bit 31:
    # canmatrix has no frame for them, and the message before them in the
    # file has their signals too.
    with open(path, "rb") as f:
        raw_ids = [int(x) for x in re.findall(rb"^BO_ (\d+) ", f.read(), re.M)]
    unflagged = {i | 0x80000000 for i in raw_ids if i <= 0x7FFFFFFF and (i & 0x1FFFFFFF) > 0x7FF}
    hosts = set()
    for i, dbc_id in enumerate(raw_ids):
        if (dbc_id | 0x80000000) in unflagged and i > 0:
            prev = raw_ids[i - 1]
            hosts.add(prev | (0x80000000 if (prev & 0x1FFFFFFF) > 0x7FF else 0))

    for key in sorted(set(ours) | set(theirs)):
        if key not in theirs and key in unflagged:
            explain("unflagged-id", "message %s" % ours[key]["name"])
            continue
        if key not in ours and theirs[key].name == "VECTOR__INDEPENDENT_SIG_MSG":
            explain("pseudo-message", "message %d" % key)
            continue
        if key not in ours or key not in theirs:
            unexplained("%s: message %d known to %s only" % (name, key, "vcanoid" if key in ours else "canmatrix"))
    common = [k for k in sorted(ours) if k in theirs]

    rng = random.Random("%s:%d" % (name, seed))
    lines, sent = [], []
    for key in common:
        msg = ours[key]
        length = msg["length"]
        wire = min(l for l in FD_LENGTHS if l >= length)
        mux_choices = [(ours[key]["signals"][n]["bits"], sorted(v)) for n, v in msg["mux_values"].items()
                       if n in msg["signals"] and v]
        for k in range(frames):
            data = bytearray(rng.randrange(256) for _ in range(wire))
            if mux_choices and k % 2 == 0:
                for bits, values in mux_choices:
                    set_raw(data, bits, values[(k // 2) % len(values)])
            bus_id = msg["id"] + (1 if msg["per_node"] else 0)
            ident = ("%08X" if msg["ext"] else "%03X") % bus_id
            frame = ident + ("#" if wire <= 8 and length <= 8 else "##0") + data.hex().upper()
            lines.append("(%010d.%06d) can0 %s" % (len(lines) // 1000000, len(lines) % 1000000, frame))
            sent.append((key, bytes(data[:length])))
    with tempfile.NamedTemporaryFile("w", suffix=".log", delete=False) as log:
        log.write("\n".join(lines) + "\n")
    try:
        out = subprocess.run([vcanoid, "trace", "decode", log.name, "--dbc", path, "--json"], check=True,
                             capture_output=True, text=True).stdout.splitlines()
    finally:
        os.unlink(log.name)
    if len(out) != len(sent):
        unexplained("%s: vcanoid decoded %d of %d frames" % (name, len(out), len(sent)))
        out = out[:len(sent)]

    for (key, data), line in zip(sent, out):
        stats["frames"] += 1
        msg, fr = ours[key], theirs[key]
        decoded = json.loads(line)
        v_sig = decoded.get("signals") or {}
        try:
            c_sig = fr.decode(data)
        except Exception as e:  # a canmatrix failure is a disagreement too
            unexplained("%s %s: canmatrix cannot decode %s: %s" % (name, msg["name"], data.hex(), e))
            continue
        host = key in hosts
        for sname in sorted(set(v_sig) | set(c_sig)):
            stats["values"] += 1
            sig = msg["signals"].get(sname)
            if sname not in v_sig or sname not in c_sig:
                if host and sname not in v_sig:
                    explain("unflagged-id", sname)
                else:
                    unexplained("%s %s.%s: decoded by %s only (payload %s)" % (
                        name, msg["name"], sname, "vcanoid" if sname in v_sig else "canmatrix", data.hex()))
                continue
            c = c_sig[sname].phys_value
            c = float(c)
            raw = c_sig[sname].raw_value
            cs = fr.signal_by_name(sname)
            scale = abs(float(raw) * float(cs.factor)) + abs(float(cs.offset)) if math.isfinite(float(raw)) else 0.0
            if close(v_sig[sname], c, scale):
                stats["agree"] += 1
            elif sig is not None and past_payload(sig, msg["length"]):
                explain("past-payload", sname)
            else:
                unexplained("%s %s.%s: vcanoid %r, canmatrix %r (payload %s)" % (
                    name, msg["name"], sname, v_sig[sname], c, data.hex()))

    for k in ("frames", "values", "agree", "unexplained"):
        totals[k] += stats[k]
    explained = ", ".join("%s %d" % kv for kv in sorted(stats["explained"].items())) or "none"
    print("%s: %d messages, %d frames, %d values: %d agree, %d explained (%s), %d unexplained; "
          "canmatrix skipped %d line(s)" % (
              name, len(common), stats["frames"], stats["values"], stats["agree"],
              sum(stats["explained"].values()), explained, stats["unexplained"], skipped_lines))
    for n in notes:
        print("  UNEXPLAINED " + n)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vcanoid", required=True)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--min-values", type=int, default=1)
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()
    totals = {"frames": 0, "values": 0, "agree": 0, "unexplained": 0, "explained": {}}
    files = []
    for path in a.files:
        found = sorted(glob.glob(os.path.join(path, "*.dbc"))) if os.path.isdir(path) else [path]
        if not found or not all(os.path.isfile(f) for f in found):
            print("canmatrix_crosscheck: %s: no such file, or no *.dbc in it" % path, file=sys.stderr)
            return 2
        files += found
    for path in files:
        check_file(a.vcanoid, path, a.frames, a.seed, totals)
    explained = ", ".join("%s %d" % kv for kv in sorted(totals["explained"].items())) or "none"
    print("total: %d files, %d frames, %d values compared: %d agree, %d explained (%s), %d unexplained" % (
        len(files), totals["frames"], totals["values"], totals["agree"],
        sum(totals["explained"].values()), explained, totals["unexplained"]))
    if totals["values"] < a.min_values:
        print("FAIL: fewer than %d values compared" % a.min_values)
        return 1
    if totals["unexplained"]:
        print("FAIL: %d unexplained disagreements" % totals["unexplained"])
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
