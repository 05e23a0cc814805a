# expect: 4 proceses | unknown key `proceses`; allowed keys here: name, dds, security, plugins, machines, processes
# expect: 3 processes | missing
name: typo
proceses:
  - name: p
    components: [{ type: ctest_source }]
