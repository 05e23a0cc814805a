#!/usr/bin/env bash
# pbd topics / echo / status against a running `pbd launch` (domain 152).
#   inspect_e2e.sh PBD COMPOSITION
set -u
pbd="$1"; comp="$2"
"$pbd" launch "$comp" --duration 30 > inspect_e2e_launch.log 2>&1 &
launcher=$!
trap 'kill -INT $launcher 2>/dev/null; wait $launcher' EXIT
fail() { echo "inspect_e2e: FAILED: $*"; echo "--- launcher log"; cat inspect_e2e_launch.log; exit 1; }
sleep 3
topics="$("$pbd" topics --domain 152 --wait 3)" || fail "pbd topics exited with $?"
echo "$topics"
grep -Eq '^example/samples +pbd::msg::ExampleSample \(keyed\) +1 +1' <<<"$topics" || fail "pbd topics: example/samples with 1 writer and 1 reader not listed"
grep -Eq '^system/heartbeat +pbd::msg::ComponentHeartbeat' <<<"$topics" || fail "pbd topics: system/heartbeat not listed"
echo_out="$(timeout 30 "$pbd" echo example/samples --domain 152 --count 2 --wait 10)" || fail "pbd echo exited with $?"
echo "$echo_out"
[[ "$(grep -c '^--- example/samples #' <<<"$echo_out")" == 2 ]] || fail "pbd echo: expected 2 samples"
grep -Eq 'source: "source"' <<<"$echo_out" || fail "pbd echo: samples not decoded (no source: \"source\" field)"
status="$("$pbd" status --composition "$comp" --wait 3)" || fail "pbd status exited with $?"
echo "$status"
grep -Eq 'producer +[0-9]+ +source +active' <<<"$status" || fail "pbd status: source not active"
grep -Eq 'consumer +[0-9]+ +sink +active' <<<"$status" || fail "pbd status: sink not active"
echo "inspect_e2e: OK"
