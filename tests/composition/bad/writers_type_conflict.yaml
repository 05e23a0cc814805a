# expect: 6 processes[0].components[1] | topic `test/samples` has writers of different types: other.out writes pbd::msg::B but ctest_source.out writes pbd::msg::A
processes:
  - name: p
    components:
      - { type: ctest_source }
      - { type: ctest_other_source, name: other }
      - { type: ctest_sink }
