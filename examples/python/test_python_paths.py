"""pytest: the two ways in from Python (docs/hil.md, "From Python").

1. python-can drives a running robot through `vcanoid bus socketcand`.
2. pytest runs a scenario file through `vcanoid hil run` and reads its JUnit.

    VCANOID_BIN=build/bin /usr/bin/python3 -m pytest examples/python --junitxml=pytest.xml
"""
import os
import socket
import subprocess
import sys
import time

import junitparser
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import drive_with_python_can as drive  # noqa: E402

BIN = os.environ.get("VCANOID_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "build", "bin"))
VCANOID = os.path.join(os.path.abspath(BIN), "vcanoid")
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "hil")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(what, ok, timeout_s=30):
    deadline = time.monotonic() + timeout_s
    while not ok():
        if time.monotonic() > deadline:
            raise TimeoutError(what)
        time.sleep(0.05)


@pytest.fixture
def robot(tmp_path):
    """A robot at wall-clock speed on its stand whose host moves the left knee
    to 0.5 rad after 3 s, with a socketcand endpoint; yields the port."""
    script = tmp_path / "script.vcs"
    script.write_text("wait operational 5\nwait 3\njoint left_knee pos 0.5\nwait 4\nquit\n")
    run = tmp_path / "run"
    up = subprocess.Popen([VCANOID, "up", "--script", str(script), "--pace", "paced", "--run-dir", str(run),
                           "--fixed-base", "--initial-pose", "zero", "--quiet"],
                          stdout=open(tmp_path / "up.log", "w"), stderr=subprocess.STDOUT)
    port = free_port()
    scd = None
    try:
        wait_for("the bus daemon's socket", lambda: (run / "bus.sock").exists())
        scd = subprocess.Popen([VCANOID, "bus", "socketcand", "--run-dir", str(run), "--port", str(port)],
                               stdout=open(tmp_path / "socketcand.log", "w"), stderr=subprocess.STDOUT)

        def listening():
            try:
                socket.create_connection(("127.0.0.1", port), 0.2).close()
                return True
            except OSError:
                return False

        wait_for("socketcand on port %d" % port, listening)
        yield port
        assert up.wait(60) == 0, (tmp_path / "up.log").read_text()
    finally:
        for p in (scd, up):
            if p is not None and p.poll() is None:
                p.terminate()
                p.wait(10)


def test_python_can_drives_a_running_robot(robot):
    with drive.open_bus("127.0.0.1", robot, "leg_l") as bus:
        # A request the knee's firmware answers: its watchdog timeout.
        assert drive.read_parameter(bus, 4, 2) == (18.0, 0)
        # The knee at rest, then moving to 0.5 rad when the host commands it.
        seen = []
        deadline = time.monotonic() + 120  # a hang guard, not a speed check: it ends when the knee arrives
        while time.monotonic() < deadline and not (seen and seen[-1] > 0.45):
            msg = bus.recv(0.5)
            pos = drive.knee_position_rad(msg, 4) if msg else None
            if pos is not None:
                seen.append(pos)
        assert seen, "no JOINT_STATE of the left knee reached python-can"
        assert min(seen) < 0.05, "the knee was never seen at rest: %s" % seen[:5]
        assert seen[-1] > 0.45, "the knee never reached its target: last %.4f" % seen[-1]


@pytest.mark.parametrize("scenario", ["host_loss.yaml", "estop.yaml"])
def test_a_scenario_file_through_the_cli(tmp_path, scenario):
    junit = tmp_path / "report.xml"
    r = subprocess.run([VCANOID, "hil", "run", os.path.join(EXAMPLES, scenario), "--junit", str(junit),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    xml = junitparser.JUnitXml.fromfile(str(junit))
    problems = ["%s: %s" % (case.name, case.result[0].message) for suite in xml for case in suite if not case.is_passed]
    assert not problems, "\n".join(problems)
    assert xml.tests > 0
    assert r.returncode == 0, r.stdout + r.stderr
