# Tests of the Kinect safety libraries (label `safety`): the separation formula and monitor core,
# synthetic scenes and fakenect dumps, and (with libfreenect) replay through the real libfreenect path.
pbd_add_gtest(pbd_test_safety_core test_separation.cpp test_monitor.cpp test_background_dump.cpp test_unobserved.cpp
  LIBS pbd::safety pbd::scene pbd::scene_file LABELS safety)
target_compile_definitions(pbd_test_safety_core PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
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

# The components over DDS and `pbd scene` (issue 10 items 1-4, 6): kinect_camera replaying a pbd::scene dump through libfreenect's
# fakenect (domain 26; skipped with the reason without libfreenect), and the closed loop in lockstep with the
# simulated UR10: scene_camera + safety_monitor (own processes) + executor (domain 25, ursim port_base 1700; the occluded
# person: 32, 1750); the background dump: domain 31. They
# hold the CTest lock sim_lab (one lockstep lab at a time).
if(PBD_WITH_FRAMEWORK)
  pbd_add_gtest(safety_lab_tests test_safety_lab.cpp test_kinect_camera.cpp test_scene_cli.cpp test_monitor_dump.cpp
    LIBS pbd::components_builtin pbd::runtime pbd::lab_msgs pbd::scene_file pbd::perturb LABELS safety PROPERTIES RESOURCE_LOCK sim_lab)
  target_compile_definitions(safety_lab_tests PRIVATE PBD_CLI="$<TARGET_FILE:pbd>" PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(safety_lab_tests pbd)
  if(TARGET pbd_kinect)
    target_compile_definitions(safety_lab_tests PRIVATE PBD_HAVE_FREENECT=1 PBD_FAKENECT="${PBD_FAKENECT}"
      PBD_FAKENECT_LIBDIR="${PBD_FAKENECT_LIBDIR}")
  else()
    target_compile_definitions(safety_lab_tests PRIVATE PBD_HAVE_FREENECT=0)
  endif()
endif()
