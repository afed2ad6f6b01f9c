# Helper for trace_interop_test: python-can reads or writes a trace.
#   trace_interop.py read FILE       prints one normalised line per frame
#   trace_interop.py write FILE      writes the fixed message list below
#   trace_interop.py times FILE      prints each frame's timestamp, "%.6f"
import sys

import can


def line(m):
    fd = bool(m.is_fd)
    rtr = bool(m.is_remote_frame) and not fd  # python-can 4.1 reads empty FD frames as RTR from ASC
    if m.is_error_frame:
        return "err"
    data = "" if rtr else bytes(m.data).hex().upper()
    return "%X %d %d %d %d %d %d %s %s" % (
        m.arbitration_id, m.is_extended_id, rtr, fd, bool(m.bitrate_switch) and fd,
        bool(m.error_state_indicator) and fd, m.dlc if rtr else len(m.data), data, "Rx" if m.is_rx else "Tx")


def messages():
    t = 1700000000.0
    return [
        can.Message(timestamp=t + 0.001, arbitration_id=0x123, data=b"\xde\xad\xbe\xef", is_extended_id=False, channel=0),
        can.Message(timestamp=t + 0.002, arbitration_id=0x12345678, data=b"\x11\x22", is_extended_id=True, channel=1,
                    is_rx=False),
        can.Message(timestamp=t + 0.003, arbitration_id=0x7FF, is_remote_frame=True, dlc=3, is_extended_id=False,
                    channel=0),
        can.Message(timestamp=t + 0.004, arbitration_id=0x321, data=bytes(range(12)), is_fd=True, bitrate_switch=True,
                    is_extended_id=False, channel=0),
        can.Message(timestamp=t + 0.005, arbitration_id=0x1ABCDEF0, data=bytes(range(64)), is_fd=True,
                    error_state_indicator=True, is_extended_id=True, channel=1),
        can.Message(timestamp=t + 0.006, arbitration_id=0x001, data=b"", is_extended_id=False, channel=0),
    ]


if __name__ == "__main__":
    if sys.argv[1] == "read":
        for m in can.LogReader(sys.argv[2]):
            print(line(m))
    elif sys.argv[1] == "times":
        for m in can.LogReader(sys.argv[2]):
            print("%.6f" % m.timestamp)
    else:
        with can.Logger(sys.argv[2]) as w:
            for m in messages():
                w.on_message_received(m)
        for m in messages():
            print(line(m))
