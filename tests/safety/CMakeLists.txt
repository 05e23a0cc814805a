# Tests of the Kinect safety libraries (label `safety`): the separation formula and monitor core,
# synthetic scenes and fakenect dumps, and (with libfreenect) replay through the real libfreenect path.
pbd_add_gtest(pbd_test_safety_core test_separation.cpp test_monitor.cpp
  LIBS pbd::safety pbd::scene LABELS safety)
pbd_add_gtest(pbd_test_safety_scene test_scene.cpp
  LIBS pbd::scene LABELS safety)
# test_monitor.cpp replaces the global operator new/delete to count allocations.
set_source_files_properties(test_monitor.cpp PROPERTIES COMPILE_OPTIONS -Wno-mismatched-new-delete)
# The libfreenect path (skips with the reason when libfreenect was not found at configure time).
if(TARGET pbd_kinect)
  pbd_add_gtest(pbd_test_safety_kinect test_kinect.cpp LIBS pbd::kinect pbd::scene LABELS safety)
  target_compile_definitions(pbd_test_safety_kinect PRIVATE PBD_HAVE_FREENECT=1
    PBD_KINECT_PROBE="$<TARGET_FILE:pbd_kinect_probe>" PBD_FAKENECT="${PBD_FAKENECT}"
    PBD_FAKENECT_LIBDIR="${PBD_FAKENECT_LIBDIR}")
  add_dependencies(pbd_test_safety_kinect pbd_kinect_probe)
else()
  pbd_add_gtest(pbd_test_safety_kinect test_kinect.cpp LABELS safety)
  target_compile_definitions(pbd_test_safety_kinect PRIVATE PBD_HAVE_FREENECT=0)
endif()
