#!/usr/bin/env python3
"""Runs the README's command lines in order, so the README cannot drift from what runs.

    tests/tools/readme_test.py REPO [--list | --flags BUILD_DIR]

The commands are the lines of the README's fenced blocks whose info string has the word
`readme-check` (```sh readme-check); other blocks are not run, so sections that need a CAN bus,
a qemu guest or a second terminal stay out. In a block: `# ...` ends a line's command (a comment
for the reader), a trailing backslash continues it, a command whose comment starts with `exit N` must exit with
N (else 0), and a command marked `# Ctrl-C stops` is a server: it runs for a few seconds, gets
SIGINT and must exit 0 after printing its URL.

  (no option)       run every command in REPO, in order, with bash; stop at the first failure.
                    Then check the README's figures against what the commands made (the cycle
                    times of the demo's runs, from build/demo-telemetry.runs.json).
  --list            print the commands, one a line.
  --flags BUILD_DIR quick check without running anything: every `kr210ctl SUB --flag` of the
                    commands is in `kr210ctl SUB --help`, every tools/ script exists, and every
                    file README.md, docs/ and config/ cite is in the repository.
Exit 0 when all passes, 1 on a failure (the command, its exit status and its output's tail).
"""
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

FENCE = re.compile(r"^```(.*)$")


def commands(readme_text):
    """The checked commands, in order: (line number in the README, command text)."""
    out = []
    inside = checked = False
    pending = None
    for number, line in enumerate(readme_text.splitlines(), 1):
        fence = FENCE.match(line)
        if fence:
            if inside:
                inside = False
                continue
            inside = True
            checked = "readme-check" in fence.group(1).split()
            continue
        if not (inside and checked):
            continue
        text = line.rstrip()
        comment = ""
        m = re.search(r"\s+#\s.*$|^\s*#.*$", text)
        if m:
            comment = m.group(0)
            text = text[: m.start()].rstrip()
        if pending is not None:
            start, previous, flags = pending
            text = previous + " " + text.strip()
            comment = flags + comment
            number = start
        if text.endswith("\\"):
            pending = (number, text[:-1].rstrip(), comment)
            continue
        pending = None
        if text.strip():
            m = re.match(r"\s*#\s*exit (\d+)", comment)
            out.append((number, text.strip(), "Ctrl-C stops" in comment, int(m.group(1)) if m else 0))
    return out


def run_all(repo, cmds):
    for number, cmd, server, expected in cmds:
        print(f"README.md:{number}: $ {cmd}", flush=True)
        if server:
            proc = subprocess.Popen(["bash", "-c", "exec " + cmd], cwd=repo, text=True,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            try:
                out, _ = proc.communicate(timeout=5)
                status = proc.returncode
                ok = False
                why = f"ended by itself (exit {status}) before Ctrl-C"
            except subprocess.TimeoutExpired:
                proc.send_signal(2)  # SIGINT, as Ctrl-C
                out, _ = proc.communicate(timeout=10)
                status = proc.returncode
                ok = status == 0 and "http://127.0.0.1:" in out
                why = f"exit {status} after Ctrl-C" + ("" if "http://" in out else ", no URL")
        else:
            proc = subprocess.run(["bash", "-c", cmd], cwd=repo, text=True,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            out, status = proc.stdout, proc.returncode
            ok = status == expected
            why = f"exit {status}, expected {expected}"
        tail = "\n".join(out.splitlines()[-15:])
        print(tail)
        if not ok:
            print(f"FAIL README.md:{number}: {cmd}: {why}", file=sys.stderr)
            return False
    return True


def check_figures(repo, readme_text):
    """The cycle-time range the README gives is the one the demo's runs took."""
    m = re.search(r"nine spawn locations take (\d+\.\d\d)-(\d+\.\d\d) s", readme_text)
    if not m:
        print("FAIL README.md: no 'nine spawn locations take A.AA-B.BB s' figure", file=sys.stderr)
        return False
    runs = json.loads((Path(repo) / "build/demo-telemetry.runs.json").read_text())["runs"]
    times = [r["cycle_time_s"] for r in runs]
    low, high = f"{min(times):.2f}", f"{max(times):.2f}"
    if len(runs) != 9 or (m.group(1), m.group(2)) != (low, high):
        print(f"FAIL README.md: says {m.group(1)}-{m.group(2)} s; the demo's {len(runs)} runs "
              f"took {low}-{high} s (build/demo-telemetry.runs.json)", file=sys.stderr)
        return False
    print(f"README figure: the nine runs take {low}-{high} s, as the demo measured")
    return True


def check_flags(repo, build, cmds):
    ok = True
    kr210ctl = Path(build) / "tools/kr210ctl"
    helps = {}
    for number, cmd, _, _ in cmds:
        words = shlex.split(cmd)
        first = words[0]
        if first.startswith("tools/") and not (Path(repo) / first).exists():
            print(f"FAIL README.md:{number}: {first} does not exist", file=sys.stderr)
            ok = False
        if first.endswith("tools/kr210ctl") and len(words) > 1:
            sub = words[1]
            if sub not in helps:
                p = subprocess.run([str(kr210ctl), sub, "--help"], text=True,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
                helps[sub] = p.stdout if p.returncode == 0 else None
            if helps[sub] is None:
                print(f"FAIL README.md:{number}: kr210ctl has no command '{sub}'", file=sys.stderr)
                ok = False
                continue
            for w in words[2:]:
                flag = w.split("=")[0]
                if flag.startswith("-") and not re.search(r"(^|[\s,])" + re.escape(flag) + r"\b",
                                                          helps[sub]):
                    print(f"FAIL README.md:{number}: kr210ctl {sub} has no option {flag}",
                          file=sys.stderr)
                    ok = False
    print(f"{len(cmds)} README commands checked against kr210ctl --help")
    return ok


CITED = re.compile(r"(?<![\w/.-])((?:shared|docs|config|tools|tests)/[\w./-]*\.(?:md|yaml|py|cpp|hpp|json|sh|mjs))")


def check_cited_files(repo):
    """Every repository file the README, docs/ and config/ cite exists in the repository: a clone
    must not refer to files it does not have (it once cited shared/reference/*.md)."""
    ok = True
    sources = [repo / "README.md", *sorted((repo / "docs").rglob("*.md")),
               *sorted((repo / "config").glob("*.yaml"))]
    cited = 0
    for source in sources:
        for number, line in enumerate(source.read_text().splitlines(), 1):
            if "shared/reference" in line:  # the project's notes outside the repository
                print(f"FAIL {source.relative_to(repo)}:{number}: cites shared/reference, which "
                      "is not in the repository (write the facts into docs/)", file=sys.stderr)
                ok = False
            for m in CITED.finditer(line):
                cited += 1
                path = m.group(1).rstrip(".")
                if not (repo / path).exists():
                    print(f"FAIL {source.relative_to(repo)}:{number}: cites {path}, which is not "
                          "in the repository", file=sys.stderr)
                    ok = False
    print(f"{cited} file citations in README.md, docs/ and config/ checked")
    return ok


def main():
    repo = Path(sys.argv[1])
    text = (repo / "README.md").read_text()
    cmds = commands(text)
    if len(cmds) < 3:
        print(f"FAIL README.md: only {len(cmds)} commands in readme-check blocks", file=sys.stderr)
        return 1
    if "--list" in sys.argv:
        for number, cmd, server, expected in cmds:
            print(f"{number}: {cmd}{'   (server)' if server else ''}"
                  f"{f'   (exit {expected})' if expected else ''}")
        return 0
    if "--flags" in sys.argv:
        flags_ok = check_flags(repo, sys.argv[sys.argv.index("--flags") + 1], cmds)
        return 0 if check_cited_files(repo) and flags_ok else 1
    return 0 if run_all(repo, cmds) and check_figures(repo, text) else 1


if __name__ == "__main__":
    sys.exit(main())
