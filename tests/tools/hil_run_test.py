"""vcanoid hil run on the whole robot (docs/hil.md): every step kind passes
and fails with its message, the JUnit report is what junitparser (Debian's
python3-junitparser) reads, failing cases keep their recordings, one seed
gives byte-identical reports, a malformed file runs nothing, and a firmware
built with a longer watchdog fails the host-loss example.

    /usr/bin/python3 hil_run_test.py BIN_DIR SOURCE_DIR
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import junitparser

BIN = SRC = None


def hil(*args, cwd):
    return subprocess.run([os.path.join(BIN, "vcanoid"), "hil", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def test_file(name):
    return os.path.join(SRC, "tests", "tools", "hil", name)


class HilRun(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="hil-run-test-")

    def tearDown(self):
        if sys.exc_info() == (None, None, None):
            shutil.rmtree(self.dir, ignore_errors=True)

    def cases(self, junit_path):
        xml = junitparser.JUnitXml.fromfile(junit_path)
        out = {}
        for suite in xml:
            for case in suite:
                out[case.name] = case
        return xml, out

    def test_every_kind_passes_and_the_reports_are_the_same_bytes_every_run(self):
        reports = []
        for run in range(2):
            r = hil("run", test_file("every_kind_passes.yaml"), "--junit", "r.xml", "--json", "r.json", "--out", "out",
                    "--seed", "3", cwd=self.dir)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertIn("3 cases: 3 passed, 0 failed, 0 errors, 0 inconclusive", r.stdout)
            with open(os.path.join(self.dir, "r.xml"), "rb") as x, open(os.path.join(self.dir, "r.json"), "rb") as j:
                reports.append((x.read(), j.read()))
            if run == 0:
                xml, cases = self.cases(os.path.join(self.dir, "r.xml"))
                self.assertEqual(xml.tests, 3)
                self.assertEqual(xml.failures, 0)
                for name, case in cases.items():
                    self.assertTrue(case.is_passed, name)
                    self.assertGreater(case.time, 0.0, name)
                    self.assertEqual(case.classname, "every kind passes")
                results = json.loads(reports[0][1])
                kinds = {s["step"].split(") ")[1].split(" ")[0] for c in results["cases"] for s in c["steps"]}
                self.assertEqual(kinds, {"console", "send", "wait_for", "hold", "expect_absent", "check_period",
                                         "expect_sim", "fault", "wait", "record", "flash"})
                # A passing case keeps no recording, but what its record step wrote.
                case_dir = os.path.join(self.dir, "out", "every-kind-passes",
                                        "console-wait-for-hold-expect-sim-and-record")
                self.assertFalse(os.path.exists(os.path.join(case_dir, "recording.log")))
                self.assertGreater(os.path.getsize(os.path.join(case_dir, "part.log")), 1000)
        self.assertEqual(reports[0], reports[1], "two runs with one seed gave different reports")

    def test_every_kind_fails_with_its_message_and_keeps_its_recording(self):
        r = hil("run", test_file("every_kind_fails.yaml"), "--junit", "f.xml", "--out", "out", cwd=self.dir)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertIn("14 cases: 0 passed, 11 failed, 2 errors, 1 inconclusive", r.stdout)
        expected = {
            "console refused": ("failure", "every_kind_fails.yaml:9) console \"joint left_knee pos 9\": the host rejected "
                                "the line as bad input at t=0.018000 s, expected: accepted and done; it said: error: "
                                "console socket:2: joint left_knee pos 9: outside the joint's limits [0, 2.4] rad"),
            "console accepted where a refusal was expected": ("failure", "the host accepted the line at t=0.018000 s, "
                                                              "expected: rejected as bad input"),
            "send a command the joint refuses": ("failure", "PARAM_RSP[left_knee].ABORT was 2 (OUT_OF_RANGE)"),
            "wait_for times out": ("failure", "wait_for JOINT_STATE[left_knee].POSITION > 0.4: not > 0.4 within 0.1 s "
                                              "(timed out at t=0.117000 s): JOINT_STATE[left_knee].POSITION was"),
            "hold is broken": ("failure", "hold JOINT_STATE[left_knee].POSITION in [-0.01, 0.01]: left the range at"),
            "expect_absent sees the frame": ("failure", "a frame of leg_l:ESTOP on leg_l at t="),
            "check_period finds another period": ("failure", "period 0.002 s between frames 1 and 2"),
            "expect_sim out of bounds": ("failure", "expect_sim pelvis_z_m > 5: pelvis_z_m = 0.935 at sim time"),
            "fault refused": ("error", "refused: error: push: unknown body \"no_such_link\""),
            "wait outlasts the case": ("error", "the case ran out of time: 0.2 virtual s"),
            "record stop without start": ("failure", "not recording"),
            "an always condition breaks": ("failure", "JOINT_STATE[*].STATE != 3 (SAFE): broken at t="),
            "the run ends before the step is decided": ("error", "before the step was decided"),
            "flash an image for another node": ("failure", "FW_INFO[left_wrist].VERSION_MINOR was 0 at t="),
        }
        xml, cases = self.cases(os.path.join(self.dir, "f.xml"))
        self.assertEqual(xml.tests, len(expected))
        self.assertEqual(xml.failures, 11)
        self.assertEqual(xml.errors, 3)
        self.assertEqual(set(cases), set(expected))
        for name, (kind, text) in expected.items():
            case = cases[name]
            self.assertFalse(case.is_passed, name)
            (result,) = case.result
            self.assertEqual(result._tag, kind, name)
            self.assertIn(text, result.message, name)
            self.assertIn(text, r.stdout, name)
            props = {p.get("name"): p.get("value") for p in case._elem.iter("property")}
            rec = os.path.join(self.dir, props["recording"])
            self.assertGreater(os.path.getsize(rec), 0, name)
            self.assertIn("[[ATTACHMENT|" + props["recording"] + "]]", case.system_out, name)
        self.assertEqual(cases["the run ends before the step is decided"].result[0].type, "inconclusive")
        # The flasher was refused (code 9, wrong target) and said so in the case's log.
        self.assertIn("flash left_wrist: vcanoid flash exited 1", cases["flash an image for another node"].system_out)

    def test_a_malformed_file_is_refused_with_its_position_and_nothing_runs(self):
        r = hil("run", test_file("malformed.yaml"), test_file("every_kind_passes.yaml"), "--junit", "m.xml",
                "--out", "out", cwd=self.dir)
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("malformed.yaml:8:9: wait_for: unknown key \"witihn\" (known: wait_for, within,", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "out")), "a case ran")
        self.assertFalse(os.path.exists(os.path.join(self.dir, "m.xml")))

    def test_a_campaign_run_whole_equals_its_shards_run_one_by_one_and_merged(self):
        spec = test_file("campaign.yaml")
        r = hil("campaign", spec, "--out", "whole", cwd=self.dir)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)  # the 0.1 s cells fail by design
        self.assertIn("campaign joint faults: 4 of 8 cases passed (50.0%) in 4 shards", r.stdout)
        self.assertIn("  limit      0.1                             0/4       0.0%", r.stdout)
        for i in range(4):
            s = hil("campaign", spec, "--shard", "%d/4" % i, "--out", "one", cwd=self.dir)
            self.assertEqual(s.returncode, 0 if i < 2 else 1, s.stdout + s.stderr)
        shards = [os.path.join(self.dir, "one", "shard-%d-of-4.json" % i) for i in (2, 0, 3, 1)]
        m = hil("merge", *shards, "--json", "merged.json", "--junit", "merged.xml", cwd=self.dir)
        self.assertEqual(m.returncode, 1, m.stdout + m.stderr)
        for name in ("merged.json", "merged.xml"):
            with open(os.path.join(self.dir, "whole", name), "rb") as a, open(os.path.join(self.dir, name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)
        with open(os.path.join(self.dir, "merged.json")) as f:
            merged = json.load(f)
        self.assertEqual([c["run"] for c in merged["cases"]], list(range(8)))
        self.assertEqual(merged["axes"]["limit"]["0.25"], {"passed": 4, "total": 4, "rate": 1.0})
        # A shard missing is named and fails the merge.
        m = hil("merge", *shards[:3], cwd=self.dir)
        self.assertEqual(m.returncode, 1)
        self.assertIn("shard 1/4: no results", m.stdout)

    def test_a_firmware_with_a_longer_watchdog_fails_the_host_loss_example(self):
        # A build folder whose vcanoid-joint is the same image with the
        # watchdog timeout (parameter 2) at 100 ms instead of 18 ms. Hard
        # links: the tools find each other from /proc/self/exe.
        fw = os.path.join(self.dir, "fw")
        os.makedirs(os.path.join(fw, "bin"))
        os.symlink(os.path.join(BIN, "..", "share"), os.path.join(fw, "share"))
        for exe in os.listdir(BIN):
            if exe.startswith("vcanoid") and exe != "vcanoid-joint":
                try:
                    os.link(os.path.join(BIN, exe), os.path.join(fw, "bin", exe))
                except OSError:
                    shutil.copy2(os.path.join(BIN, exe), os.path.join(fw, "bin", exe))
        joint = os.path.join(fw, "bin", "vcanoid-joint")
        with open(joint, "w") as f:
            f.write("#!/bin/sh\nexec %s/vcanoid-joint --watchdog-ms 100 \"$@\"\n" % BIN)
        os.chmod(joint, 0o755)
        example = os.path.join(SRC, "examples", "hil", "host_loss.yaml")
        r = hil("run", example, "--junit", "w.xml", "--out", "out", "--bin-dir", os.path.join(fw, "bin"), cwd=self.dir)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        _, cases = self.cases(os.path.join(self.dir, "w.xml"))
        self.assertTrue(cases["the left knee reaches its target within 1 s"].is_passed)
        lost = cases["when the host dies every joint is safe within 20 ms"]
        self.assertEqual(lost.result[0]._tag, "failure")
        self.assertIn("host_loss.yaml:32) wait_for JOINT_STATE[*].STATE == 3 (SAFE): not == 3 (SAFE) within 0.02 s "
                      "(timed out at t=0.040000 s): 23 of 23 nodes: JOINT_STATE[left_hip_yaw].STATE was 2 (OPERATIONAL)",
                      lost.result[0].message)


if __name__ == "__main__":
    BIN, SRC = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    unittest.main(argv=sys.argv[:1], verbosity=2)
