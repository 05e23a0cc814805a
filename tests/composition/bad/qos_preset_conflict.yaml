# expect: 10 processes[1].components[0] | writer fast.out (declared `best-effort volatile keep-last 1`) and reader strict.in (declared `reliable transient-local keep-last 1 deadline 0.10000000000000001 s`) cannot match: reliability: the writer is best-effort, the reader asks for reliable
# expect: 10 processes[1].components[0] | strict.in (declared `reliable transient-local keep-last 1 deadline 0.10000000000000001 s`) cannot match: durability: the writer is volatile, the reader asks for transient-local
# expect: 10 processes[1].components[0] | cannot match: deadline: the reader asks for a sample at least every 0.1 s, the writer offers no deadline
processes:
  - name: a
    components:
      - { type: ctest_be_source, name: fast }
  - name: b
    components:
      - { type: ctest_strict_sink, name: strict }
