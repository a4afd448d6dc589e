#!/usr/bin/env python3
"""A "vision system" that sends pick targets to `kr210ctl serve`.

    tools/python/examples/vision_pick.py [--url http://127.0.0.1:8210] [--token-file FILE]
        (--target X Y Z [--target X Y Z ...] | --from-ground-truth) [--speed PCT]

A real vision system finds the part in a camera image and transforms its position into the
robot's base frame; this example takes the positions from --target, or, on the simulator, from
the ground truth the sim backend publishes in the status (the stand-in for a camera). For each
target it queues a pick-and-place, follows the job on the WebSocket stream (the controller's
phase changes and the job's end), and prints one JSON line:

    {"target": [x, y, z], "job": ID, "state": "done", "placed": true, "cycle_time_s": 7.6, ...}

Exit status 0 when every part was placed, 1 when one was not (or the server refused), 2 on bad
arguments. Needs only the standard library and python3-websockets.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from kr210 import ApiError, Client  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", default="http://127.0.0.1:8210")
    parser.add_argument("--token-file", help="bearer token of a non-local serve host")
    parser.add_argument("--target", nargs=3, type=float, action="append", metavar=("X", "Y", "Z"),
                        help="a part position [m] in the robot base frame (repeatable)")
    parser.add_argument("--from-ground-truth", action="store_true",
                        help="simulator only: the part's position from the status ground truth")
    parser.add_argument("--speed", type=float, default=100.0, help="speed override [%%] 1..100")
    parser.add_argument("--timeout", type=float, default=180.0, help="per pick [s]")
    args = parser.parse_args()
    if bool(args.target) == args.from_ground_truth:
        parser.error("give --target X Y Z (one or more) or --from-ground-truth")
    if not 1 <= args.speed <= 100:
        parser.error("--speed is in percent, 1..100")

    robot = Client(args.url, token_file=args.token_file)
    try:
        status = robot.status()
        if not status["enabled"]:
            robot.enable()
        if status["fault"] is not None:
            print(f"vision: acknowledging fault {status['fault']['reason']}", file=sys.stderr)
            robot.acknowledge()
        targets = args.target or []
        if args.from_ground_truth:
            truth = robot.status().get("ground_truth")
            if not truth:
                print("vision: this backend has no ground truth (use --target)", file=sys.stderr)
                return 2
            targets = [truth["object"]["xyz"]]
        all_placed = True
        for target in targets:
            # Subscribe first, so no event of the job is missed; then queue the pick.
            stream = robot.stream(rate=5, duration_s=args.timeout)
            next(stream)
            job_id = robot.pick_place(target, speed=args.speed)
            print(f"vision: part at {target}: job {job_id}", file=sys.stderr)
            for message in stream:
                if message["type"] == "event" and message["kind"] == "phase_changed":
                    print(f"vision:   {message['previous_phase']} {message['duration_s']:.2f} s "
                          f"-> {message['phase']}", file=sys.stderr)
                if message["type"] == "event" and message["kind"] == "job" and \
                        message["id"] == job_id and message["state"] != "running":
                    break
            stream.close()
            job = robot.wait_job(job_id, timeout=10)
            result = job.get("result") or {}
            placed = bool(result.get("placed"))
            all_placed = all_placed and placed
            print(json.dumps({"target": target, "job": job_id, "state": job["state"],
                              "placed": placed, "error": job["error"],
                              "cycle_time_s": result.get("cycle_time_s"),
                              "object_final": result.get("object_final")}))
        return 0 if all_placed else 1
    except ApiError as e:
        print(f"vision: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"vision: cannot reach {args.url}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
