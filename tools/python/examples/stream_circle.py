#!/usr/bin/env python3
"""Streams a Cartesian circle with the gripper at 250 Hz over the real-time plane of
`kr210ctl serve` and reports the tracking error.

    build/default/tools/kr210ctl serve --backend sim --enable --rt-listen 127.0.0.1:30201 \
        --rt-peer 127.0.0.1:30202 &
    tools/python/examples/stream_circle.py --rt 127.0.0.1:30201 --bind 127.0.0.1:30202

The circle (radius --radius, one turn per --period seconds) lies in the plane --plane through
the gripper's current position, which it starts at (read with a state query first), keeping the
current orientation. Each reply carries the measured TCP; the report gives
- contour error: distance of the measured TCP from the circle (the path error), and
- lag error: distance from the target sent at the same moment (includes the transport delay).
At the wrist singularity (|q5| < 0.3 rad, as at home, q = 0) a Cartesian circle cannot be
tracked (the IK holds q4 and the gripper deviates): the script first streams joint targets that
turn q5 to -0.5 rad (+0.5 from a positive q5), then starts the circle where that leaves the
gripper. With --then-stop the last target carries the datagram's `final` flag: the arm comes to
rest on it and the plane is released without a fault; the report says how many loop cycles that
took. --then-timeout instead stops sending and waits for the controlled stop the stream timeout
makes (the fault stream_timeout). --json prints the report as JSON on stdout; logs go to stderr.
Exit 0 when the errors are within --max-contour-mm (and, with --then-stop, the plane was
released).
"""

import argparse
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import kr210_realtime as rt  # noqa: E402


def endpoint(text):
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError("expected ADDR:PORT, got %r" % text)
    return host, int(port)


def percentile(values, q):
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


WRIST_SINGULAR_RAD = 0.3  # |q5| below this: too near the wrist singularity for a Cartesian path
WRIST_CLEAR_RAD = 0.5     # where the script turns q5 to first


def leave_wrist_singularity(client, start, rate, duration_s=2.0, hold_s=0.3):
    """From a q5 near 0, streams joint targets turning q5 to +-WRIST_CLEAR_RAD (a smooth
    half-cosine over duration_s, then held for hold_s) and returns the last state (the gripper's
    new pose), or None when the plane refused; any other start is returned as it is."""
    q0 = list(start["q"])
    if abs(q0[4]) >= WRIST_SINGULAR_RAD:
        return start
    q1 = list(q0)
    q1[4] = WRIST_CLEAR_RAD if q0[4] > 0 else -WRIST_CLEAR_RAD
    print("stream_circle: q5 = %.3f rad is at the wrist singularity; turning it to %.1f rad "
          "first (joint targets)" % (q0[4], q1[4]), file=sys.stderr)
    period = 1.0 / rate
    t0 = time.monotonic()
    next_send = t0
    last = start
    while next_send - t0 <= duration_s + hold_s:
        w = min(1.0, (next_send - t0) / duration_s)
        w = 0.5 - 0.5 * math.cos(math.pi * w)
        client.send_joints([a + w * (b - a) for a, b in zip(q0, q1)], time_ns=int(next_send * 1e9))
        state = client.drain()
        if state is not None:
            last = state
            if state["plane"] in ("released", "fault"):
                print("stream_circle: the plane is %s (safety %s, fault %d)"
                      % (state["plane"], state["safety"], state["fault"]), file=sys.stderr)
                return None
        next_send += period
        delay = next_send - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return last


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rt", type=endpoint, default=("127.0.0.1", 30201),
                    help="the controller's --rt-listen address")
    ap.add_argument("--bind", type=endpoint, default=("127.0.0.1", 30202),
                    help="this client's address (the controller's --rt-peer)")
    ap.add_argument("--rate", type=float, default=250.0, help="targets per second")
    ap.add_argument("--radius", type=float, default=0.1, help="[m]")
    ap.add_argument("--period", type=float, default=4.0, help="seconds per turn")
    ap.add_argument("--turns", type=float, default=2.0)
    ap.add_argument("--plane", choices=("yz", "xy", "xz"), default="yz")
    ap.add_argument("--settle", type=float, default=0.5,
                    help="seconds at the start pose before the circle (not in the report)")
    ap.add_argument("--then-timeout", action="store_true",
                    help="after the turns stop sending and wait for the stream_timeout fault")
    ap.add_argument("--then-stop", action="store_true",
                    help="after the turns send the last target flagged final: the arm comes to "
                         "rest on it and the plane is released, no fault")
    ap.add_argument("--max-contour-mm", type=float, default=5.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not (1.0 <= args.rate <= 4000.0 and args.radius > 0 and args.period > 0 and args.turns > 0):
        print("stream_circle: rate 1..4000 Hz, radius, period and turns > 0", file=sys.stderr)
        return 2

    if args.then_stop and args.then_timeout:
        print("stream_circle: --then-stop or --then-timeout, not both", file=sys.stderr)
        return 2

    client = rt.RealtimeClient(args.rt, bind=args.bind)
    start = client.query()
    if start["safety"] != "ok":
        print("stream_circle: the controller is in %s (fault %d): acknowledge it first"
              % (start["safety"], start["fault"]), file=sys.stderr)
        return 1
    start = leave_wrist_singularity(client, start, args.rate)
    if start is None:
        return 1
    centre = list(start["tcp_xyz"])
    rpy = list(start["tcp_rpy"])
    a, b = {"yz": (1, 2), "xy": (0, 1), "xz": (0, 2)}[args.plane]
    centre[b] -= args.radius  # the circle passes through the start point
    omega = 2.0 * math.pi / args.period

    def on_circle(t):
        p = list(centre)
        p[a] += args.radius * math.sin(omega * t)
        p[b] += args.radius * math.cos(omega * t)
        return p

    def contour(xyz):
        d = [xyz[i] - centre[i] for i in range(3)]
        off = [d[i] for i in range(3) if i not in (a, b)][0]
        return math.hypot(off, math.hypot(d[a], d[b]) - args.radius)

    print("stream_circle: centre %s, radius %.3f m, %.1f s per turn, %d Hz"
          % (["%.3f" % c for c in centre], args.radius, args.period, args.rate), file=sys.stderr)
    period = 1.0 / args.rate
    contour_err, lag_err, missing, late_sends = [], [], 0, 0
    worst_at = None
    sent = {}
    t0 = time.monotonic()
    next_send = t0
    n = 0
    total = args.settle + args.turns * args.period
    last = start
    while True:
        now = time.monotonic()
        t = next_send - t0
        if t > total:
            break
        tc = max(0.0, t - args.settle)
        xyz = on_circle(tc)
        client.send_pose(xyz, rpy, time_ns=int(next_send * 1e9))  # the time it is for
        sent[client.sequence] = xyz
        n += 1
        state = client.drain()
        if state is None:
            missing += 1
        else:
            last = state
            # The first replies may still show "waiting": the loop takes a target at its next cycle.
            if state["plane"] in ("released", "fault"):
                print("stream_circle: the plane is %s (safety %s, fault %d)"
                      % (state["plane"], state["safety"], state["fault"]), file=sys.stderr)
                return 1
            if t > args.settle + 0.25:
                contour_err.append(contour(state["tcp_xyz"]))
                if contour_err[-1] >= max(contour_err):
                    worst_at = (round(t, 3), state["cycle"], [round(v, 4) for v in state["q"]],
                                [round(v, 4) for v in state["q_cmd"]])
                target = sent.get(state["sequence"])
                if target is not None:
                    lag_err.append(math.dist(state["tcp_xyz"], target))
        for old in [k for k in sent if k < client.sequence - 64]:
            del sent[old]
        next_send += period
        delay = next_send - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif now - next_send > period:
            late_sends += 1
    report = {
        "targets_sent": n,
        "rate_hz": args.rate,
        "radius_m": args.radius,
        "period_s": args.period,
        "contour_error_mm": {"p50": 1e3 * percentile(contour_err, 0.5),
                             "p99": 1e3 * percentile(contour_err, 0.99),
                             "max": 1e3 * max(contour_err, default=float("nan"))},
        "lag_error_mm": {"p50": 1e3 * percentile(lag_err, 0.5),
                         "p99": 1e3 * percentile(lag_err, 0.99),
                         "max": 1e3 * max(lag_err, default=float("nan"))},
        "contour_worst": worst_at,
        "replies_missing": missing,
        "late_sends": late_sends,
        "controller": {"received": last["received"], "dropped": last["dropped"],
                       "late": last["late"]},
    }
    if args.then_stop:
        # The last point again, flagged final: the arm comes to rest there, the plane is released.
        client.send_pose(on_circle(total - args.settle), rpy, final=True)
        stop_cycle = last["cycle"]
        until = time.monotonic() + 5.0
        state = None
        while time.monotonic() < until:
            state = client.query()
            # released (and, after a quiet --rt-timeout-cycles, waiting for a next stream)
            if state["plane"] != "streaming":
                break
            time.sleep(0.002)
        report["stop"] = {
            "plane": state["plane"] if state else None,
            "fault": state["fault"] if state else None,
            "safety": state["safety"] if state else None,
            "cycles_after_last_target": (state["cycle"] - stop_cycle) if state else None,
        }
    if args.then_timeout:
        stop_cycle = last["cycle"]
        until = time.monotonic() + 5.0
        state = None
        while time.monotonic() < until:
            # A query is answered without feeding the stream: it watches the stop.
            state = client.query()
            if state["safety"] == "fault" and state["plane"] == "fault":
                break
            time.sleep(0.002)
        report["stop"] = {
            "fault": state["fault"] if state else None,
            "safety": state["safety"] if state else None,
            "cycles_after_last_target": (state["cycle"] - stop_cycle) if state else None,
        }
    ok = report["contour_error_mm"]["max"] <= args.max_contour_mm
    if args.then_stop and (report["stop"]["plane"] not in ("released", "waiting")
                           or report["stop"]["safety"] != "ok"):
        ok = False
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
    else:
        c, l = report["contour_error_mm"], report["lag_error_mm"]
        print("contour error p50 %.2f p99 %.2f max %.2f mm; lag error p50 %.2f p99 %.2f max %.2f mm"
              % (c["p50"], c["p99"], c["max"], l["p50"], l["p99"], l["max"]))
        if args.then_stop:
            print("stream stopped on its final target: plane %s, safety %s, after %s cycles" % (
                report["stop"]["plane"], report["stop"]["safety"],
                report["stop"]["cycles_after_last_target"]))
        elif "stop" in report:
            print("stream stopped: fault %s after %s cycles" % (
                report["stop"]["fault"], report["stop"]["cycles_after_last_target"]))
    client.close()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
