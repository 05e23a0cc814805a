# expect: 12 processes[0].components | a process has either `components` or a `command`, not both
# expect: 15 processes[1].command | expected a non-empty list [program, arg, ...], got nothing
# expect: 17 processes[2].env.1BAD | environment variable name `1BAD` may contain only letters
# expect: 18 processes[2].cwd | working directory `no/such/dir` does not exist
# expect: 19 processes[2].ready.tcp | expected PORT or HOST:PORT with a port 1..65535, got `host:99999`
# expect: 20 processes[2].clock | `clock` applies to processes of components, not to a `command` process
# expect: 23 processes[3].env | `env` applies to a `command` process only
# expect: 24 processes[3].ready | `ready: { tcp | topic }` applies to a `command` process
# expect: 28 processes[4].ready | give one readiness check: `tcp` or `topic`, not both
processes:
  - name: both
    components: [{ type: ctest_source }]
    command: [sleep, "1"]
  - name: empty
    command:
  - name: badenv
    env: { 1BAD: x }
    cwd: no/such/dir
    ready: { tcp: "host:99999" }
    clock: topic
    command: [sleep, "1"]
  - name: pbdproc
    env: { A: b }
    ready: { topic: x/y }
    components: [{ type: ctest_sink }]
  - name: two_checks
    command: [sleep, "1"]
    ready: { tcp: "7000", topic: a/b }
