#!/usr/bin/env python3
"""The Python client (tools/python/kr210) and the "vision system" example against the real
`kr210ctl serve` on the simulator. Run by CTest as ServeSim.PythonClientAndVisionExample (label
sim) with KR210_CTL_EXE and KR210_SOURCE_DIR set."""

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

SOURCE = os.environ.get("KR210_SOURCE_DIR",
                        os.path.abspath(os.path.join(os.path.dirname(__file__), "../../..")))
CTL = os.environ.get("KR210_CTL_EXE", os.path.join(SOURCE, "build/default/tools/kr210ctl"))
sys.path.insert(0, os.path.join(SOURCE, "tools/python"))

from kr210 import ApiError, Client  # noqa: E402


class ClientAgainstServe(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="kr210-pyclient-")
        port_file = os.path.join(cls.dir, "port")
        cls.err = open(os.path.join(cls.dir, "serve.err"), "w")
        cls.serve = subprocess.Popen(
            [CTL, "serve", "--backend", "sim", "--rate", "250", "--listen", "127.0.0.1:0",
             "--port-file", port_file], stdout=subprocess.DEVNULL, stderr=cls.err)
        end = time.monotonic() + 60
        port = None
        while time.monotonic() < end and cls.serve.poll() is None:
            if os.path.exists(port_file):
                with open(port_file) as f:
                    text = f.read()
                if text.endswith("\n"):
                    port = int(text)
                    break
            time.sleep(0.05)
        if not port:
            with open(cls.err.name) as f:
                raise AssertionError("serve did not start: " + f.read())
        cls.url = f"http://127.0.0.1:{port}"
        cls.robot = Client(cls.url)

    @classmethod
    def tearDownClass(cls):
        cls.serve.send_signal(signal.SIGTERM)
        rc = cls.serve.wait(timeout=60)
        cls.err.close()
        with open(cls.err.name) as f:
            assert rc == 0, f"serve exited {rc}: " + f.read()

    def test_1_client_moves_jogs_and_streams(self):
        robot = self.robot
        self.assertFalse(robot.status()["enabled"])
        with self.assertRaises(ApiError) as refused:
            robot.move_joints([0, 0, 0, 0, 0.5, 0])
        self.assertEqual(refused.exception.status, 409)
        robot.enable()
        job = robot.wait_job(robot.move_joints([0.1, -0.2, 0.2, 0, 0.5, 0], speed=50), check=True)
        self.assertAlmostEqual(job["result"]["command"][4], 0.5, places=9)
        with self.assertRaises(ApiError) as bad:
            robot.move_joints([0, 0, 0, 0, 0.5], speed=50)
        self.assertEqual(bad.exception.status, 400)
        self.assertIn("joints", bad.exception.message)
        q0 = robot.status()["command"]["position"][5]
        with robot.jog_joint(axis=5, speed=40) as jog:
            time.sleep(0.8)
            self.assertTrue(robot.status()["jog"]["active"])
        self.assertIsNone(jog.error)
        time.sleep(0.5)
        s = robot.status()
        self.assertFalse(s["jog"]["active"])
        self.assertGreater(s["command"]["position"][5] - q0, 0.05)
        states = [m for m in robot.stream(rate=20, duration_s=1.5) if m["type"] == "state"]
        self.assertTrue(15 <= len(states) <= 45, len(states))
        self.assertEqual(states[-1]["api"], 1)

    def test_2_vision_example_places_the_part(self):
        example = os.path.join(SOURCE, "tools/python/examples/vision_pick.py")
        run = subprocess.run([sys.executable, example, "--url", self.url, "--from-ground-truth"],
                             capture_output=True, text=True, timeout=300)
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)
        line = json.loads(run.stdout.strip().splitlines()[-1])
        self.assertTrue(line["placed"], line)
        self.assertEqual(line["state"], "done")
        self.assertTrue(self.robot.status()["ground_truth"]["in_bin"])
        self.assertIn("to_pregrasp", run.stderr)  # the phases came over the stream
        print("[measure] vision example:", json.dumps(line))


if __name__ == "__main__":
    unittest.main(verbosity=2)
