# expect: 9 processes[1].depends_on[0] | dependency cycle: a -> c -> b -> a
# expect: 14 processes[2].depends_on[1] | unknown process `nobody`; processes: a, b, c, self
# expect: 17 processes[3].depends_on[0] | process `self` depends on itself
processes:
  - name: a
    depends_on: [c]
    components: [{ type: ctest_source }]
  - name: b
    depends_on: [a]
    command: [sleep, "10"]
  - name: c
    depends_on:
      - b
      - nobody
    command: [sleep, "10"]
  - name: self
    depends_on: [self]
    command: [sleep, "10"]
