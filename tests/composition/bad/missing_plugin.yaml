# expect: 3 plugins[0] | plugin file `plugins/libnot_there.so` not found
plugins:
  - plugins/libnot_there.so
processes:
  - name: p
    components: [{ type: ctest_source }]
