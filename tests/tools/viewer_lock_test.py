#!/usr/bin/env python3
"""The viewer's locked npm packages all run on Debian 12's node 18 (the README's tested node).

    tests/tools/viewer_lock_test.py REPO

Reads tools/viewer/package-lock.json and package.json: every package's `engines.node` must admit
node 18.20 (">=18", ">=16 <21", "^18 || ^20", ...), every version in package.json is exact, and
the lock holds exactly those versions. Fails naming the package and its requirement.
"""
import json
import re
import sys

NODE = (18, 20, 4)  # Debian 12 bookworm(-security): nodejs 18.20.4+dfsg


def parse(v):
    parts = [int(p) for p in re.findall(r"\d+", v)[:3]]
    return tuple(parts + [0] * (3 - len(parts)))


def admits(range_text, version):
    """A subset of semver ranges: || of space-separated comparators, ^ and ~, x-ranges."""
    for alternative in range_text.split("||"):
        ok = True
        for comp in alternative.split():
            m = re.fullmatch(r"(>=|<=|>|<|=|\^|~)?v?([\dx*.]+)", comp)
            if not m:
                raise ValueError(f"cannot read the range {range_text!r}")
            op, v = m.group(1) or "=", m.group(2)
            if v in ("*", "x"):
                continue
            ref = parse(v.replace("x", "0").replace("*", "0"))
            if op == ">=":
                ok &= version >= ref
            elif op == ">":
                ok &= version > ref
            elif op == "<=":
                ok &= version <= ref
            elif op == "<":
                ok &= version < ref
            elif op == "^":
                ok &= version >= ref and version[0] == ref[0]
            elif op == "~":
                ok &= version >= ref and version[:2] == ref[:2]
            else:  # = or a bare (x-)version: same major (and minor where given)
                given = len(re.findall(r"\d+", v))
                ok &= version[:given] == ref[:given]
        if ok:
            return True
    return False


def main():
    repo = sys.argv[1]
    lock = json.load(open(f"{repo}/tools/viewer/package-lock.json"))
    package = json.load(open(f"{repo}/tools/viewer/package.json"))
    failures = []
    wanted = {**package.get("dependencies", {}), **package.get("devDependencies", {})}
    for name, version in wanted.items():
        if not re.fullmatch(r"\d+\.\d+\.\d+", version):
            failures.append(f"package.json: {name} {version!r} is not an exact version")
        locked = lock["packages"].get(f"node_modules/{name}", {}).get("version")
        if locked != version:
            failures.append(f"package-lock.json: {name} is {locked}, package.json says {version}")
    checked = 0
    for path, entry in lock["packages"].items():
        node = entry.get("engines", {}).get("node") if isinstance(entry.get("engines"), dict) else None
        if node is None:
            continue
        checked += 1
        if not admits(node, NODE):
            name = path or package["name"]
            failures.append(f"{name} {entry.get('version', '')} needs node {node}; Debian 12 has "
                            f"{'.'.join(map(str, NODE))} (pick a version whose engines admit 18)")
    for f in failures:
        print("FAIL", f)
    print(f"{checked} packages with engines.node checked against node {'.'.join(map(str, NODE))}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
