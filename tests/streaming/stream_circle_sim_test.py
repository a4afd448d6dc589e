#!/usr/bin/env python3
"""End to end on the simulator: `kr210ctl serve --backend sim` with the real-time plane, the
250 Hz circle example (tools/python/examples/stream_circle.py) against it, and the API's view.

Asserts the tracking error bound of the streamed circle, that every datagram was taken, and that
the stream stopping ends in the fault stream_timeout within the configured cycles, with the arm
brought to rest; then SIGTERM ends serve with exit 0.
    usage: stream_circle_sim_test.py KR210CTL SOURCE_DIR [--from-home]
--from-home: as the README runs it (issue 31, item 2): the arm stays at home, q5 = 0, the wrist
singularity (the example turns q5 off it first; before, the contour error was 38.5 mm with 309
rejected targets), and --then-stop ends the stream with the `final` flag: the plane released,
no fault (before, it always ended in stream_timeout).
"""

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

# A Python sender on this shared VM oversleeps by tens of ms now and then: 100 ms of silence.
TIMEOUT_CYCLES = 100
# Facing -y, away from the shelf (+x) and the bin (+y): the circle touches nothing.
START_Q = [-1.5, 0.2, -0.2, 0.0, 0.5, 0.0]
# Measured: contour error p50 0.04 mm, p99 0.9 mm, max 2.6-3.1 mm (the start transient), also with
# a build beside it (76 skipped periods). Before the example stamped each target with the time it
# is for (it stamped the moment of sending), the sender's jitter spoiled the velocity feed-forward
# and the p99 reached 11-19 mm under load.
CONTOUR_P50_MAX_MM = 1.0
CONTOUR_MAX_MM = 10.0


def free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def get(port, path):
    with urllib.request.urlopen("http://127.0.0.1:%d%s" % (port, path), timeout=5) as r:
        return json.loads(r.read())


def post(port, path, body):
    req = urllib.request.Request("http://127.0.0.1:%d%s" % (port, path),
                                 data=json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=5) as r:
        return json.loads(r.read())


def fail(message, serve=None):
    print("FAIL: " + message, file=sys.stderr)
    if serve is not None and serve.poll() is None:
        serve.kill()
        serve.wait()
    sys.exit(1)


def run_from_home(port, rt_port, client_port, source, serve):
    """The README's run: from home (q5 = 0), --then-stop."""
    example = os.path.join(source, "tools", "python", "examples", "stream_circle.py")
    run = subprocess.run(
        [sys.executable, example, "--rt", "127.0.0.1:%d" % rt_port, "--bind",
         "127.0.0.1:%d" % client_port, "--turns", "1", "--period", "4", "--radius", "0.1",
         "--then-stop", "--json", "--max-contour-mm", str(CONTOUR_MAX_MM)],
        capture_output=True, text=True, timeout=60)
    sys.stderr.write(run.stderr)
    if not run.stdout.strip():
        fail("the example printed no report (exit %d)" % run.returncode, serve)
    report = json.loads(run.stdout)
    print(json.dumps(report, indent=2))
    contour = report["contour_error_mm"]
    if run.returncode != 0 or not contour["max"] <= CONTOUR_MAX_MM:
        fail("from home: contour error %r above %.1f mm (exit %d)"
             % (contour, CONTOUR_MAX_MM, run.returncode), serve)
    if "wrist singularity" not in run.stderr:
        fail("from home: the example did not say it turned q5 off the singularity", serve)
    stop = report["stop"]
    if stop["plane"] not in ("released", "waiting") or stop["safety"] != "ok" or stop["fault"] != 0:
        fail("from home: the final target gave %r (expected released, no fault)" % stop, serve)
    status = get(port, "/api/v1/status")
    if status["fault"] is not None or status["realtime"]["timeouts"] != 0:
        fail("from home: fault %r, timeouts %r" % (status["fault"],
                                                  status["realtime"]["timeouts"]), serve)
    print("stream_circle_sim_test --from-home: contour max %.2f mm, released after %d cycles"
          % (contour["max"], stop["cycles_after_last_target"]))


def main():
    kr210ctl, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    client_port = free_udp_port()
    tmp = tempfile.mkdtemp(prefix="kr210_rt_")
    port_file = os.path.join(tmp, "port")
    serve = subprocess.Popen(cwd=tmp, args=
        [kr210ctl, "serve", "--backend", "sim", "--listen", "127.0.0.1:0", "--port-file",
         port_file, "--enable", "--rt-listen", "127.0.0.1:0", "--rt-peer",
         "127.0.0.1:%d" % client_port, "--rt-timeout-cycles", str(TIMEOUT_CYCLES),
         "--token-file", os.path.join(tmp, "token")],
        stderr=open(os.path.join(tmp, "serve.log"), "w"))
    try:
        deadline = time.monotonic() + 60
        status = None
        while time.monotonic() < deadline:
            if serve.poll() is not None:
                fail("serve exited with %d: %s" % (serve.returncode,
                                                   open(os.path.join(tmp, "serve.log")).read()))
            try:
                port = int(open(port_file).read())
                status = get(port, "/api/v1/status")
                if status["enabled"] and status["cycle"] > 100:
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.1)
        if status is None or not status["enabled"]:
            fail("serve did not come up enabled", serve)
        rt = status["realtime"]
        if rt is None or rt["mode"] != "waiting" or rt["timeout_cycles"] != TIMEOUT_CYCLES:
            fail("status.realtime: %r" % rt, serve)
        rt_port = int(rt["listen"].rsplit(":", 1)[1])

        from_home = "--from-home" in sys.argv
        if from_home:
            run_from_home(port, rt_port, client_port, source, serve)
            return 0
        # Away from the wrist singularity first (the sim starts at q = 0, where q5 = 0: there the
        # IK keeps q4 and lets the gripper deviate by up to c4 times the threshold, as it
        # documents), with a PTP over the control plane.
        job = post(port, "/api/v1/move", {"type": "ptp", "joints": START_Q, "speed": 50})["job"]
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            state = get(port, "/api/v1/jobs/%d" % job)["state"]
            if state in ("done", "failed", "cancelled"):
                break
            time.sleep(0.05)
        if state != "done":
            fail("the PTP to the start pose ended %s" % state, serve)

        example = os.path.join(source, "tools", "python", "examples", "stream_circle.py")
        run = subprocess.run(
            [sys.executable, example, "--rt", "127.0.0.1:%d" % rt_port, "--bind",
             "127.0.0.1:%d" % client_port, "--turns", "1", "--period", "4", "--radius", "0.1",
             "--then-timeout", "--json", "--max-contour-mm", str(CONTOUR_MAX_MM)],
            capture_output=True, text=True, timeout=60)
        sys.stderr.write(run.stderr)
        if not run.stdout.strip():
            fail("the example printed no report (exit %d)" % run.returncode, serve)
        report = json.loads(run.stdout)
        print(json.dumps(report, indent=2))
        contour = report["contour_error_mm"]
        print("loop: %s" % json.dumps(get(port, "/api/v1/status").get("loop")))
        if (run.returncode != 0 or not contour["max"] <= CONTOUR_MAX_MM
                or not contour["p50"] <= CONTOUR_P50_MAX_MM):
            fail("contour error %r above %.1f mm (exit %d)" % (contour, CONTOUR_MAX_MM,
                                                               run.returncode), serve)
        if report["targets_sent"] < 900:
            fail("only %d targets sent in 4.5 s at 250 Hz" % report["targets_sent"], serve)
        stop = report["stop"]
        if stop["fault"] != 15 or stop["safety"] != "fault":  # control::FaultReason::stream_timeout
            fail("the stream's end gave %r" % stop, serve)
        # From the last reply to the first query seeing the fault: the timeout plus the query's
        # round trip (a few cycles), never much more.
        if not TIMEOUT_CYCLES - 5 <= stop["cycles_after_last_target"] <= TIMEOUT_CYCLES + 15:
            fail("stop after %r cycles, configured %d" % (stop["cycles_after_last_target"],
                                                           TIMEOUT_CYCLES), serve)

        # The API: the named fault, the arm at rest, every datagram taken.
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            status = get(port, "/api/v1/status")
            if status["motion"] == "idle":
                break
            time.sleep(0.05)
        if status["fault"] is None or status["fault"]["reason"] != "stream_timeout":
            fail("status.fault: %r" % status["fault"], serve)
        if status["motion"] != "idle" or max(abs(v) for v in status["command"]["velocity"]) != 0:
            fail("not at rest after the stop: %s %r" % (status["motion"],
                                                       status["command"]["velocity"]), serve)
        print("loop: %s" % json.dumps(status.get("loop")))
        rt = status["realtime"]
        if rt["dropped"] != 0 or rt["timeouts"] != 1 or rt["received"] != report["targets_sent"]:
            fail("status.realtime: %r (sent %d)" % (rt, report["targets_sent"]), serve)
        print("stream_circle_sim_test: contour max %.2f mm, lag p99 %.2f mm, stop after %d cycles"
              % (contour["max"], report["lag_error_mm"]["p99"], stop["cycles_after_last_target"]))
    finally:
        if serve.poll() is None:
            serve.send_signal(signal.SIGTERM)
            try:
                code = serve.wait(timeout=30)
            except subprocess.TimeoutExpired:
                serve.kill()
                fail("serve did not stop on SIGTERM")
            if code != 0:
                fail("serve exited %d on SIGTERM: %s" % (code, open(os.path.join(tmp, "serve.log")).read()[-2000:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
