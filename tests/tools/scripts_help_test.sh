#!/usr/bin/env bash
# Every script in tools/ (and tools/viewer/build) answers --help and -h with its usage on stdout
# and exit 0, without starting work: cmake, ctest, ninja, npm, node, apt-get, qemu, gnuplot,
# chromium, clang-format and sudo are replaced by stubs that record a call, and any call fails
# the test. tools/vm/* are not user commands (the guest's /init and what tools/vcan-tests runs).
#   Usage: tests/tools/scripts_help_test.sh REPO
set -uo pipefail
repo="$(cd "${1:?usage: scripts_help_test.sh REPO}" && pwd)"
stubs="$(mktemp -d)"
trap 'rm -rf "$stubs"' EXIT
for cmd in cmake ctest ninja npm npx node apt-get dpkg-query qemu-system-x86_64 gnuplot chromium \
           clang-format sudo git; do
  printf '#!/bin/sh\necho "%s $*" >>"%s/calls"\nexit 97\n' "$cmd" "$stubs" >"$stubs/$cmd"
  chmod +x "$stubs/$cmd"
done
scripts=()
for f in "$repo"/tools/* "$repo"/tools/viewer/build; do
  [ -f "$f" ] && [ -x "$f" ] && scripts+=("$f")
done
[ ${#scripts[@]} -ge 10 ] || { echo "only ${#scripts[@]} scripts found in $repo/tools" >&2; exit 1; }
failed=0
for f in "${scripts[@]}"; do
  name="${f#"$repo"/}"
  for flag in --help -h; do
    rm -f "$stubs/calls"
    out="$(cd "$stubs" && PATH="$stubs:$PATH" timeout 20 "$f" "$flag" 2>"$stubs/err")"
    rc=$?
    why=""
    [ "$rc" -eq 0 ] || why="exit $rc"
    [ -s "$stubs/calls" ] && why="$why; started work: $(tr '\n' ';' <"$stubs/calls")"
    # The usage names the script (as tools/NAME or just NAME) and says how to call it.
    grep -q "$(basename "$f")" <<<"$out" || why="$why; the usage does not name $(basename "$f")"
    [ "$(wc -l <<<"$out")" -ge 2 ] || why="$why; usage of $(wc -l <<<"$out") line"
    if [ -n "$why" ]; then
      echo "FAIL $name $flag: ${why#; }" >&2
      sed 's/^/  stderr: /' "$stubs/err" | head -5 >&2
      failed=1
    else
      echo "ok   $name $flag"
    fi
  done
done
exit "$failed"
