#!/usr/bin/env bash
# `ends_launch: true` through the real `pbd launch` (domain 154): a command process that exits with code 3 after
# a second ends the launch; the other processes (a pbd process of components, a sleeping command process started
# after it) are stopped in reverse start order, and `pbd launch` exits 3 by itself, well before its --duration.
#   launch_ends_e2e.sh PBD
set -u
pbd="$1"
cat > launch_ends_e2e.yaml <<YAML
name: ends-e2e
dds: { domain: 154, lease_announcement_s: 0.2 }
processes:
  - name: producer
    restart: never
    components:
      - { type: example_source, name: source, params: { rate_hz: 20 } }
  - name: finisher
    restart: never
    ends_launch: true
    command: [bash, -c, 'sleep 1; echo finishing; exit 3']
  - name: idler
    restart: never
    command: [bash, -c, 'exec sleep 60']
YAML
start=$(date +%s)
out="$("$pbd" launch launch_ends_e2e.yaml --duration 30 2>&1)"; rc=$?
took=$(( $(date +%s) - start ))
echo "$out"
fail() { echo "launch_ends_e2e: FAILED: $*"; exit 1; }
[[ $rc -eq 3 ]] || fail "pbd launch exited with $rc, expected the finisher's 3"
[[ $took -lt 20 ]] || fail "the launch took ${took} s: it did not end with the finisher"
grep -Fq '[finisher] finishing' <<<"$out" || fail "the finisher did not run"
grep -Fq '`finisher` ended (exit code 3) and ends the launch (ends_launch: true)' <<<"$out" || fail "no ends_launch shutdown"
stops="$(grep -o 'stopping `[a-z]*`' <<<"$out" | tr '\n' ' ')"
[[ "$stops" == 'stopping `idler` stopping `producer` ' ]] || fail "expected idler then producer stopped, got: $stops"
grep -Fq 'finished with failures (ended by `finisher`: exit code 3), exit code 3' <<<"$out" || fail "final line"
# A bad value is refused with the file, line and key.
cat > launch_ends_bad.yaml <<YAML
name: ends-bad
processes:
  - name: p
    restart: always
    ends_launch: true
    command: [sleep, "1"]
YAML
bad="$("$pbd" launch launch_ends_bad.yaml 2>&1)"; brc=$?
echo "$bad"
[[ $brc -ne 0 ]] || fail "restart: always with ends_launch was accepted"
grep -Fq 'launch_ends_bad.yaml:4' <<<"$bad" || fail "the error does not name the file and line"
echo "launch_ends_e2e: OK"
