#!/usr/bin/python3
"""Drive a running vcanoid robot from python-can (docs/hil.md, "From Python").

    vcanoid up --fixed-base --initial-pose zero --run-dir /tmp/robot &
    vcanoid bus socketcand --run-dir /tmp/robot --port 29536 &
    /usr/bin/python3 examples/python/drive_with_python_can.py --port 29536

python-can's socketcand interface joins one embedded bus (channel = the
robot's bus name). This reads the left knee's JOINT_STATE, and asks the
knee's firmware for its watchdog timeout (parameter 2) with PARAM_REQ; the
frame layouts are dbc/vcanoid.dbc's (per-node messages: ID = base + node).
"""
import argparse
import struct
import time

import can

JOINT_STATE, PARAM_REQ, PARAM_RSP = 0x180, 0x400, 0x440
PARAM_READ = 1


def open_bus(host, port, channel):
    return can.Bus(interface="socketcand", host=host, port=port, channel=channel)


def knee_position_rad(msg, node):
    """POSITION of a JOINT_STATE frame from `node` (bits 16..31, int16, 0.0001 rad), or None."""
    if msg.arbitration_id != JOINT_STATE + node or len(msg.data) < 4:
        return None
    return struct.unpack_from("<h", msg.data, 2)[0] * 0.0001


def read_parameter(bus, node, index, seq=7, timeout_s=5.0):
    """PARAM_REQ READ of one parameter; returns (VALUE, ABORT) from PARAM_RSP.
    VALUE is a float32 (SIG_VALTYPE_ 1 in the DBC)."""
    bus.send(can.Message(arbitration_id=PARAM_REQ + node, is_extended_id=False,
                         data=struct.pack("<BHBf", PARAM_READ, index, seq, 0.0)))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = bus.recv(0.5)
        if msg is None or msg.arbitration_id != PARAM_RSP + node:
            continue
        command, got_index, got_seq, value, abort = struct.unpack_from("<BHBfB", msg.data)
        if got_seq == seq and got_index == index:
            return value, abort
    raise TimeoutError("no PARAM_RSP from node %d" % node)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=29536)
    ap.add_argument("--bus", default="leg_l")
    ap.add_argument("--node", type=int, default=4, help="node id on that bus (4: left_knee)")
    a = ap.parse_args()
    with open_bus(a.host, a.port, a.bus) as bus:
        value, abort = read_parameter(bus, a.node, 2)
        print("watchdog timeout of node %d: %g ms (abort %d)" % (a.node, value, abort))
        end = time.monotonic() + 2
        while time.monotonic() < end:
            msg = bus.recv(0.5)
            pos = knee_position_rad(msg, a.node) if msg else None
            if pos is not None:
                print("node %d at %.4f rad" % (a.node, pos))


if __name__ == "__main__":
    main()
