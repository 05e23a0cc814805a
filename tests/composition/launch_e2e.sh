#!/usr/bin/env bash
# pbd launch end to end: runs the two-process composition for a few seconds, then checks the launcher's
# output (placement table, prefixed child lines, ordered shutdown) and the sink's report.
#   launch_e2e.sh PBD COMPOSITION
set -u
pbd="$1"; comp="$2"
rm -f launch_e2e_report.yaml
out="$("$pbd" launch "$comp" --duration 8 2>&1)"; rc=$?
echo "$out"
fail() { echo "launch_e2e: FAILED: $*"; exit 1; }
[[ $rc -eq 0 ]] || fail "pbd launch exited with $rc"
grep -Eq '^local(host)? +producer +[0-9]+ +source \(example_source\)' <<<"$out" || grep -Eq 'producer +[0-9]+ +source \(example_source\)' <<<"$out" || fail "no placement line for producer"
grep -Eq 'consumer +[0-9]+ +sink \(example_sink\)' <<<"$out" || fail "no placement line for consumer"
# consumer started last, so it is stopped first.
first_stop="$(grep -m1 -o 'stopping `[a-z]*`' <<<"$out")"
[[ "$first_stop" == 'stopping `consumer`' ]] || fail "expected consumer to be stopped first, got: $first_stop"
[[ -f launch_e2e_report.yaml ]] || fail "the sink wrote no report"
cat launch_e2e_report.yaml
grep -q '^complete: true' launch_e2e_report.yaml || fail "sink report is not complete"
grep -q '^ok: 40' launch_e2e_report.yaml || fail "sink did not get 40 good samples"
grep -q '^bad: 0' launch_e2e_report.yaml || fail "sink saw bad samples"
echo "launch_e2e: OK"
