# pbd::vision: sphere detection, camera calibration and vision demo capture on synthetic pbd::scene frames (DDS-free).
pbd_add_gtest(pbd_test_vision_core test_calibration.cpp test_capture.cpp test_param_file.cpp test_fuzz.cpp
  LIBS pbd::vision pbd::scene pbd::seds yaml-cpp LABELS vision)
if(PBD_WITH_FRAMEWORK AND TARGET pbd)
  # `pbd calibrate camera` end to end (runs the built pbd; no DDS in the --from mode)
  # --live on DDS domain 59 (the test publishes kinect/depth and robot/state)
  pbd_add_gtest(pbd_test_vision_cli test_calibrate_cli.cpp test_calibrate_live.cpp
    LIBS pbd::vision pbd::scene pbd::runtime pbd::idl yaml-cpp LABELS vision)
  target_compile_definitions(pbd_test_vision_cli PRIVATE PBD_CLI="$<TARGET_FILE:pbd>")
  add_dependencies(pbd_test_vision_cli pbd)
endif()
if(PBD_WITH_FRAMEWORK AND TARGET pbd)
  # config/compositions/vision_demo.yaml through `pbd launch` (DDS domain 58; about 19 s)
  pbd_add_gtest(pbd_test_vision_launch test_vision_demo_launch.cpp LIBS pbd::vision pbd::seds LABELS vision)
  target_compile_definitions(pbd_test_vision_launch PRIVATE PBD_CLI="$<TARGET_FILE:pbd>"
    PBD_VISION_YAML="${PROJECT_SOURCE_DIR}/config/compositions/vision_demo.yaml")
  add_dependencies(pbd_test_vision_launch pbd)
endif()
