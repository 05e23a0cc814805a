# Tests of the Kinect safety libraries (label `safety`): the separation formula and monitor core,
# synthetic scenes and fakenect dumps, and (with libfreenect) replay through the real libfreenect path.
pbd_add_gtest(pbd_test_safety_core test_separation.cpp test_monitor.cpp
  LIBS pbd::safety pbd::scene LABELS safety)
pbd_add_gtest(pbd_test_safety_scene test_scene.cpp
  LIBS pbd::scene LABELS safety)
# test_monitor.cpp replaces the global operator new/delete to count allocations.
set_source_files_properties(test_monitor.cpp PROPERTIES COMPILE_OPTIONS -Wno-mismatched-new-delete)
