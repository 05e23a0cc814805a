# pbd::vision: sphere detection, camera calibration and vision demo capture on synthetic pbd::scene frames (DDS-free).
pbd_add_gtest(pbd_test_vision_core test_calibration.cpp test_capture.cpp test_param_file.cpp
  LIBS pbd::vision pbd::scene pbd::seds yaml-cpp LABELS vision)
if(PBD_WITH_FRAMEWORK AND TARGET pbd)
  # `pbd calibrate camera` end to end (runs the built pbd; no DDS in the --from mode)
  pbd_add_gtest(pbd_test_vision_cli test_calibrate_cli.cpp LIBS pbd::vision pbd::scene yaml-cpp LABELS vision)
  target_compile_definitions(pbd_test_vision_cli PRIVATE PBD_CLI="$<TARGET_FILE:pbd>")
  add_dependencies(pbd_test_vision_cli pbd)
endif()
