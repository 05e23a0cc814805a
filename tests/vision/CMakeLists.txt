# pbd::vision: sphere detection, camera calibration and vision demo capture on synthetic pbd::scene frames (DDS-free).
pbd_add_gtest(pbd_test_vision_core test_calibration.cpp test_capture.cpp test_param_file.cpp
  LIBS pbd::vision pbd::scene pbd::seds yaml-cpp LABELS vision)
