"""A small client of `kr210ctl serve` (API v1, docs/api/openapi.yaml).

Standard library only, plus Debian's python3-websockets for the state stream. Units as the API:
radians, metres, seconds; speed in percent (1..100).

    from kr210 import Client
    robot = Client("http://127.0.0.1:8210")          # a non-local host: token_file=... or token=...
    robot.enable()
    job = robot.move_joints([0.2, -0.3, 0.3, 0, 0.6, 0], speed=40)
    print(robot.wait_job(job)["result"])
    with robot.jog_joint(axis=0, speed=20):          # renewed every 0.1 s while the block runs
        time.sleep(1.0)
    for message in robot.stream(rate=25):            # {"type": "state"|"event", ...}
        ...

One client talks to one controller (one arm); a cell with several arms runs one `serve` per arm
and its program holds one Client per arm.
"""

from __future__ import annotations

import json
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from typing import Any, Dict, Iterator, Optional, Sequence


class ApiError(Exception):
    """The server answered with a 4xx/5xx status; `status` and `message` say which and why."""

    def __init__(self, status: int, message: str, method: str = "", path: str = ""):
        super().__init__(f"{method} {path}: {status} {message}".strip())
        self.status = status
        self.message = message


class JobFailed(Exception):
    """wait_job(..., check=True) on a job that ended failed or cancelled; `job` is its record."""

    def __init__(self, job: Dict[str, Any]):
        super().__init__(f"job {job.get('id')} ({job.get('kind')}) {job.get('state')}: "
                         f"{job.get('error')}")
        self.job = job


class Client:
    def __init__(self, url: str = "http://127.0.0.1:8210", token: Optional[str] = None,
                 token_file: Optional[str] = None, timeout: float = 10.0):
        self.url = url.rstrip("/")
        if token is None and token_file is not None:
            with open(token_file, encoding="ascii") as f:
                token = f.readline().strip()
        self.token = token
        self.timeout = timeout

    # ------------------------------------------------------------------ plumbing
    def request(self, method: str, path: str, body: Optional[Dict[str, Any]] = None) -> Any:
        """One request; the decoded JSON answer, or ApiError."""
        data = None if body is None else json.dumps(body).encode()
        headers = {"Accept": "application/json"}
        if data is not None:
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        req = urllib.request.Request(self.url + path, data=data, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as answer:
                return json.loads(answer.read() or b"null")
        except urllib.error.HTTPError as e:
            text = e.read().decode(errors="replace")
            try:
                message = json.loads(text).get("error", text)
            except ValueError:
                message = text
            raise ApiError(e.code, message, method, path) from None

    def _post(self, path: str, body: Optional[Dict[str, Any]] = None) -> Any:
        return self.request("POST", path, body if body is not None else {})

    # ------------------------------------------------------------------ state and lifecycle
    def status(self) -> Dict[str, Any]:
        return self.request("GET", "/api/v1/status")

    def enable(self) -> None:
        self._post("/api/v1/enable")

    def disable(self) -> None:
        self._post("/api/v1/disable")

    def acknowledge(self) -> bool:
        """Clears the latched fault; True once it is cleared."""
        return bool(self._post("/api/v1/acknowledge").get("cleared", False))

    def stop(self) -> int:
        """Stops the motion and the jog; the number of queued jobs cancelled."""
        return int(self._post("/api/v1/stop").get("cancelled", 0))

    # ------------------------------------------------------------------ jobs
    def move_joints(self, joints: Sequence[float], speed: float = 50) -> int:
        return self._post("/api/v1/move", {"type": "ptp", "joints": list(joints),
                                           "speed": speed})["job"]

    def move_pose(self, xyz: Sequence[float], rpy: Sequence[float], speed: float = 50,
                  linear: bool = False) -> int:
        return self._post("/api/v1/move", {"type": "lin" if linear else "ptp",
                                           "pose": {"xyz": list(xyz), "rpy": list(rpy)},
                                           "speed": speed})["job"]

    def gripper(self, action: str) -> int:
        return self._post("/api/v1/gripper", {"action": action})["job"]

    def pick_place(self, target: Sequence[float], speed: Optional[float] = None) -> int:
        body: Dict[str, Any] = {"target": list(target)}
        if speed is not None:
            body["speed"] = speed
        return self._post("/api/v1/pick-place", body)["job"]

    def job(self, job_id: int) -> Dict[str, Any]:
        return self.request("GET", f"/api/v1/jobs/{job_id}")

    def jobs(self) -> list:
        return self.request("GET", "/api/v1/jobs")["jobs"]

    def wait_job(self, job_id: int, timeout: float = 180.0, poll_s: float = 0.05,
                 check: bool = False) -> Dict[str, Any]:
        """Polls until the job is done, failed or cancelled; check=True raises JobFailed unless
        done. TimeoutError after `timeout` seconds."""
        end = time.monotonic() + timeout
        while True:
            job = self.job(job_id)
            if job["state"] in ("done", "failed", "cancelled"):
                if check and job["state"] != "done":
                    raise JobFailed(job)
                return job
            if time.monotonic() > end:
                raise TimeoutError(f"job {job_id} still {job['state']} after {timeout} s")
            time.sleep(poll_s)

    # ------------------------------------------------------------------ jog (dead-man)
    def jog_joint(self, axis: int, speed: float, renew_s: float = 0.1) -> "Jog":
        """A context manager: jogs joint `axis` at `speed` % while the block runs."""
        return Jog(self, {"mode": "joint", "axis": axis, "speed": speed}, renew_s)

    def jog_cartesian(self, linear: Sequence[float] = (0, 0, 0),
                      angular: Sequence[float] = (0, 0, 0), frame: str = "base",
                      renew_s: float = 0.1) -> "Jog":
        return Jog(self, {"mode": "cartesian", "frame": frame, "linear": list(linear),
                          "angular": list(angular)}, renew_s)

    def jog_stop(self) -> None:
        self._post("/api/v1/jog", {"mode": "stop"})

    # ------------------------------------------------------------------ stream
    def stream_url(self, rate: float) -> str:
        parts = urllib.parse.urlsplit(self.url)
        scheme = "wss" if parts.scheme == "https" else "ws"
        query = f"rate={rate:g}"
        return f"{scheme}://{parts.netloc}/api/v1/stream?{query}"

    def stream(self, rate: float = 50, duration_s: Optional[float] = None) -> Iterator[Dict]:
        """The state stream and events as dicts ({"type": "state"|"event", ...}) for `duration_s`
        seconds (None: until the caller stops iterating). Needs python3-websockets."""
        # Debian 12 has websockets 10 (asyncio only): run the connection in a thread of its own and
        # hand messages over through a queue, so callers iterate synchronously.
        import asyncio
        import queue

        import websockets

        messages: "queue.Queue[Any]" = queue.Queue(maxsize=10000)
        stop = threading.Event()
        headers = {"Authorization": "Bearer " + self.token} if self.token else {}

        async def run() -> None:
            try:
                async with websockets.connect(self.stream_url(rate), extra_headers=headers,
                                              max_size=2 ** 22, open_timeout=self.timeout) as ws:
                    while not stop.is_set():
                        try:
                            text = await asyncio.wait_for(ws.recv(), timeout=0.5)
                        except asyncio.TimeoutError:
                            continue
                        messages.put(json.loads(text))
            except Exception as e:  # handed to the iterating thread
                messages.put(e)
            messages.put(None)

        thread = threading.Thread(target=lambda: asyncio.run(run()), daemon=True)
        thread.start()
        end = None if duration_s is None else time.monotonic() + duration_s
        try:
            while end is None or time.monotonic() < end:
                try:
                    item = messages.get(timeout=0.1)
                except queue.Empty:
                    continue
                if item is None:
                    return
                if isinstance(item, Exception):
                    raise item
                yield item
        finally:
            stop.set()
            thread.join(timeout=5)

    def events(self, rate: float = 10, duration_s: Optional[float] = None) -> Iterator[Dict]:
        """Only the events of the stream."""
        for message in self.stream(rate, duration_s):
            if message.get("type") == "event":
                yield message


class Jog:
    """Renews a jog command every `renew_s` from a thread while the `with` block runs, and stops
    it at the end. If this program stalls or dies, the server's 200 ms dead-man stops the arm."""

    def __init__(self, client: Client, command: Dict[str, Any], renew_s: float = 0.1):
        if not 0 < renew_s < 0.2:
            raise ValueError("renew_s must be below the server's 0.2 s dead-man")
        self.client = client
        self.command = command
        self.renew_s = renew_s
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.error: Optional[Exception] = None

    def __enter__(self) -> "Jog":
        self.client._post("/api/v1/jog", self.command)  # refusals (409, 400) raise here
        self._thread = threading.Thread(target=self._renew, daemon=True)
        self._thread.start()
        return self

    def _renew(self) -> None:
        while not self._stop.wait(self.renew_s):
            try:
                self.client._post("/api/v1/jog", self.command)
            except Exception as e:  # the dead-man stops the arm; report at exit
                self.error = e
                return

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        try:
            self.client.jog_stop()
        except ApiError:
            pass
