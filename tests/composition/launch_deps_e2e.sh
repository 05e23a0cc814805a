#!/usr/bin/env bash
# pbd launch with command processes, depends_on and readiness (domain 153): the simulator (`pbd ursim`,
# a command process ready when its dashboard port accepts) starts first, then the pbd process that depends
# on it (ready when its components are configured), then `pbd echo` as a command process that depends on
# that one; a command process ready when a topic has a writer gates a last one. Env and cwd are checked.
#   launch_deps_e2e.sh PBD
set -u
pbd="$1"
cat > launch_deps_e2e.yaml <<YAML
name: deps-e2e
dds: { domain: 153, lease_announcement_s: 0.2 }
processes:
  - name: echo
    depends_on: [producer]
    restart: never
    command: ["$pbd", echo, example/samples, --domain, "153", --count, "3", --wait, "20"]
  - name: producer
    depends_on: [sim]
    components:
      - { type: example_source, name: source, params: { rate_hz: 20 } }
  - name: sim
    command: ["$pbd", ursim, --port-base, "1153"]
    ready: { tcp: "127.0.0.1:31152", timeout_s: 20 }
  - name: watcher
    command: [bash, -c, 'echo "watcher in \$PWD with \$GREETING"; exec sleep 60']
    env: { GREETING: hello }
    cwd: /tmp
    ready: { topic: example/samples, timeout_s: 20 }
  - name: late
    depends_on: [watcher]
    command: [bash, -c, 'echo late started; exec sleep 60']
YAML
out="$("$pbd" launch launch_deps_e2e.yaml --duration 7 2>&1)"; rc=$?
echo "$out"
fail() { echo "launch_deps_e2e: FAILED: $*"; exit 1; }
[[ $rc -eq 0 ]] || fail "pbd launch exited with $rc"
grep -Fq 'start order: sim -> producer (after sim) -> echo (after producer) -> watcher -> late (after watcher)' <<<"$out" \
  || fail "start order not printed as expected"
line() { grep -n -m1 -F "$1" <<<"$out" | cut -d: -f1; }
sim_ready="$(line 'process `sim` is ready')"; producer_started="$(line 'started `producer`')"
producer_ready="$(line 'process `producer` is ready')"; echo_started="$(line 'started `echo`')"
[[ -n "$sim_ready" && -n "$producer_started" && "$sim_ready" -lt "$producer_started" ]] || fail "producer did not wait for sim's port"
[[ -n "$producer_ready" && -n "$echo_started" && "$producer_ready" -lt "$echo_started" ]] || fail "echo did not wait for producer"
grep -q '^\[echo\] --- example/samples #3' <<<"$out" || fail "pbd echo (a command process) did not get 3 samples"
grep -Fq '[watcher] watcher in /tmp with hello' <<<"$out" || fail "env / cwd of the command process not applied"
watcher_ready="$(line 'process `watcher` is ready')"; late_started="$(line 'started `late`')"
[[ -n "$watcher_ready" && -n "$late_started" && "$watcher_ready" -lt "$late_started" ]] || fail "late did not wait for the topic"
grep -Fq '[late] late started' <<<"$out" || fail "late did not run"
# Stopped in reverse start order: the last started first.
first_stop="$(grep -m1 -o 'stopping `[a-z]*`' <<<"$out")"
[[ "$first_stop" == 'stopping `late`' ]] || fail "expected late to be stopped first, got: $first_stop"
echo "launch_deps_e2e: OK"
