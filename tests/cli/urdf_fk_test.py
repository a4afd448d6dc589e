#!/usr/bin/env python3
"""`kr210ctl model urdf` against `kr210ctl fk`: the URDF's own forward kinematics agrees with the
model's within 1e-9 m (and 1e-9 in the rotation matrix) on random joints within the limits.

The URDF is read with xml.etree and its chain composed here from the joint origins (xyz, rpy)
and axes (Rodrigues), independent of the DH table and of the C++ code. Also checks that every
link has a positive mass and, the arm links, a collision primitive, and that a tool frame's link
(tool_fingertips of config/frames.yaml) agrees with `fk --tool fingertips`.

usage: urdf_fk_test.py KR210CTL [SAMPLES]
"""
import json
import math
import random
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def translation(xyz):
    return [[1, 0, 0, xyz[0]], [0, 1, 0, xyz[1]], [0, 0, 1, xyz[2]], [0, 0, 0, 1]]


def rotation(r):
    return [r[0] + [0.0], r[1] + [0.0], r[2] + [0.0], [0.0, 0.0, 0.0, 1.0]]


def rpy_matrix(roll, pitch, yaw):
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def axis_angle(axis, angle):
    n = math.sqrt(sum(a * a for a in axis))
    x, y, z = (a / n for a in axis)
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


def floats(text):
    return [float(v) for v in text.split()]


def origin_matrix(joint):
    o = joint.find("origin")
    xyz = floats(o.get("xyz", "0 0 0")) if o is not None else [0.0, 0.0, 0.0]
    rpy = floats(o.get("rpy", "0 0 0")) if o is not None else [0.0, 0.0, 0.0]
    return matmul(translation(xyz), rotation(rpy_matrix(*rpy)))


def chain(root, tip):
    """Joints from the root link to `tip`, walking child -> parent."""
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    joints = []
    link = tip
    while link in by_child:
        joint = by_child[link]
        joints.append(joint)
        link = joint.find("parent").get("link")
    if link != "base_link":
        raise SystemExit(f"{tip} does not hang from base_link (reached {link})")
    return list(reversed(joints))


def forward(joints, q):
    t = translation([0, 0, 0])
    k = 0
    for joint in joints:
        t = matmul(t, origin_matrix(joint))
        kind = joint.get("type")
        if kind in ("revolute", "continuous"):
            axis = floats(joint.find("axis").get("xyz"))
            t = matmul(t, rotation(axis_angle(axis, q[k])))
            k += 1
        elif kind != "fixed":
            raise SystemExit(f"unexpected joint type {kind} on the arm chain")
    if k != 6:
        raise SystemExit(f"the chain has {k} moving joints, expected 6")
    return t


def quaternion_matrix(x, y, z, w):
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def fk(binary, q, extra=()):
    out = subprocess.run([binary, "fk", "--json", *extra, "--", *[repr(v) for v in q]],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def compare(t, pose, what):
    p = pose["position"]
    r = quaternion_matrix(*pose["quaternion"])
    dp = math.sqrt(sum((t[i][3] - p[i]) ** 2 for i in range(3)))
    dr = max(abs(t[i][j] - r[i][j]) for i in range(3) for j in range(3))
    # fk --json prints 17-digit doubles; the quaternion adds rounding of about 1e-16.
    if dp > 1e-9 or dr > 1e-9:
        raise SystemExit(f"{what}: URDF and model differ by {dp:.3e} m, {dr:.3e} (rotation)")
    return dp, dr


def main():
    binary = sys.argv[1]
    samples = int(sys.argv[2]) if len(sys.argv) > 2 else 100
    with tempfile.NamedTemporaryFile(suffix=".urdf") as f:
        subprocess.run([binary, "model", "urdf", "-o", f.name], check=True, capture_output=True)
        root = ET.parse(f.name).getroot()
    assert root.tag == "robot", root.tag
    links = {l.get("name"): l for l in root.findall("link")}
    for name in ["base_link"] + [f"link_{i}" for i in range(1, 7)] + ["gripper_link"]:
        link = links[name]
        mass = float(link.find("inertial/mass").get("value"))
        assert mass > 0, (name, mass)
        assert link.find("collision/geometry") is not None, f"{name} has no collision shape"
    arm = chain(root, "gripper_link")
    limits = [(float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
              for j in arm if j.get("type") == "revolute"]
    for j in arm:
        if j.get("type") == "revolute":
            limit = j.find("limit")
            assert float(limit.get("velocity")) > 0 and float(limit.get("effort")) > 0, j.get("name")
    rng = random.Random(29)
    worst = [0.0, 0.0]
    tool = chain(root, "tool_fingertips") if "tool_fingertips" in links else None
    for n in range(samples):
        q = [rng.uniform(lo, hi) for lo, hi in limits]
        dp, dr = compare(forward(arm, q), fk(binary, q), f"q = {q}")
        worst = [max(worst[0], dp), max(worst[1], dr)]
        if tool is not None and n < 10:
            compare(forward(tool, q), fk(binary, q, ("--tool", "fingertips")),
                    f"tool fingertips at q = {q}")
    if tool is None:
        raise SystemExit("the URDF has no tool_fingertips link (config/frames.yaml)")
    print(f"{samples} configurations: worst {worst[0]:.2e} m, {worst[1]:.2e} rotation")


if __name__ == "__main__":
    main()
