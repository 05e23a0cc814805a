# pbd::vision: sphere detection, camera calibration and vision demo capture on synthetic pbd::scene frames (DDS-free).
pbd_add_gtest(pbd_test_vision_core test_calibration.cpp test_capture.cpp
  LIBS pbd::vision pbd::scene pbd::seds LABELS vision)
