"""The real-time plane of `kr210ctl serve` (UDP, datagram layout version 1), standard library only.

The layout is documented in streaming/include/kr210/streaming/datagram.hpp and the README
("Drive it from outside"): little-endian, fixed size, magic "K2RT", version 1, a sequence number
and a CRC-32 (zlib.crc32). One target datagram per cycle goes to the controller; each accepted one
is answered with a state datagram.

    rt = RealtimeClient(("127.0.0.1", 30201), bind=("127.0.0.1", 30202))
    state = rt.query()                       # the current state, starts nothing
    rt.send_pose(state["tcp_xyz"], state["tcp_rpy"])
    state = rt.receive()                     # None on timeout
"""

import socket
import struct
import time
import zlib

MAGIC = 0x5452324B
VERSION = 1
TARGET_SIZE = 80
STATE_SIZE = 240
JOINT, CARTESIAN, QUERY = 1, 2, 3
STATE_TYPE = 0x81
FLAG_FINAL = 0x01
PLANE_MODES = ("waiting", "streaming", "released", "fault")
SAFETY = ("ok", "stopping", "fault")

_TARGET = struct.Struct("<IHHBBHIQ6dI")  # without the CRC
_STATE_HEAD = struct.Struct("<IHHBBBBIQd")


def _seal(body):
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def pack_target(kind, values, sequence, sender_time_ns=None, final=False):
    """A target datagram: kind JOINT (6 joints, rad), CARTESIAN (x, y, z [m], roll, pitch,
    yaw [rad] of gripper_link in base_link) or QUERY."""
    if sender_time_ns is None:
        sender_time_ns = time.monotonic_ns()
    values = [float(v) for v in values]
    if len(values) != 6:
        raise ValueError("a target has 6 values, got %d" % len(values))
    body = _TARGET.pack(MAGIC, VERSION, TARGET_SIZE, kind, FLAG_FINAL if final else 0, 0,
                        sequence & 0xFFFFFFFF, sender_time_ns, *values, 0)
    return _seal(body)


def unpack_state(data):
    """The state datagram as a dict, or None when it is not a valid version-1 state."""
    if len(data) != STATE_SIZE:
        return None
    if struct.unpack_from("<I", data, STATE_SIZE - 4)[0] != zlib.crc32(data[:-4]) & 0xFFFFFFFF:
        return None
    magic, version, size, kind, plane, safety, fault, seq, cycle, t_s = _STATE_HEAD.unpack_from(data)
    if magic != MAGIC or version != VERSION or size != STATE_SIZE or kind != STATE_TYPE:
        return None
    f = struct.unpack_from("<24d", data, 32)
    received, dropped, late = struct.unpack_from("<III", data, 224)
    return {
        "plane": PLANE_MODES[plane] if plane < len(PLANE_MODES) else str(plane),
        "safety": SAFETY[safety] if safety < len(SAFETY) else str(safety),
        "fault": fault,
        "sequence": seq,
        "cycle": cycle,
        "t_s": t_s,
        "q": list(f[0:6]),
        "qd": list(f[6:12]),
        "q_cmd": list(f[12:18]),
        "tcp_xyz": list(f[18:21]),
        "tcp_rpy": list(f[21:24]),
        "received": received,
        "dropped": dropped,
        "late": late,
    }


class RealtimeClient:
    """One UDP socket talking to the controller's real-time plane. `bind` must be the address
    the controller accepts (`--rt-peer`)."""

    def __init__(self, controller, bind=("127.0.0.1", 0), timeout_s=0.5):
        self.controller = controller
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.sock.settimeout(timeout_s)
        self.sequence = 0

    def close(self):
        self.sock.close()

    def _send(self, kind, values, final=False, time_ns=None):
        self.sequence += 1
        self.sock.sendto(pack_target(kind, values, self.sequence, time_ns, final), self.controller)

    def send_joints(self, q, final=False, time_ns=None):
        """time_ns: the (monotonic) time the target is for; default now. The controller
        estimates the target's velocity from it, so a sender that computes targets on a schedule
        passes the scheduled time, not the moment it got round to sending."""
        self._send(JOINT, q, final, time_ns)

    def send_pose(self, xyz, rpy, final=False, time_ns=None):
        self._send(CARTESIAN, list(xyz) + list(rpy), final, time_ns)

    def receive(self):
        """The next state reply, or None on timeout."""
        try:
            data = self.sock.recv(512)
        except socket.timeout:
            return None
        return unpack_state(data)

    def drain(self):
        """The newest state waiting on the socket (None if none), without blocking."""
        newest = None
        self.sock.setblocking(False)
        try:
            while True:
                state = unpack_state(self.sock.recv(512))
                if state is not None:
                    newest = state
        except (BlockingIOError, socket.timeout):
            pass
        finally:
            self.sock.settimeout(0.5)
        return newest

    def query(self, attempts=10):
        """The current state, asked with a query datagram (starts and feeds no stream)."""
        for _ in range(attempts):
            self._send(QUERY, [0.0] * 6)
            state = self.receive()
            if state is not None:
                return state
        raise TimeoutError("no state reply from the real-time plane at %s:%d" % self.controller)
