# Valid, with one warning: snk.aux reads a topic nobody in the composition writes.
processes:
  - name: only
    components:
      - { type: ctest_source, name: src }
      - { type: ctest_sink, name: snk }
