// pbd::vision — a folder of calibration frames and robot poses (no DDS).
//
// A fakenect dump folder (INDEX.txt + d-<walltime>-<timestamp>.pgm, pbd::scene::DumpWriter; libfreenect's
// fakenect replays it) plus `poses.csv`: one line per depth frame, in INDEX.txt order, with the six joint
// positions [rad] at that frame, comma-separated ('#' starts a comment line). `pbd calibrate camera --from
// DIR` reads it; `pbd calibrate camera --live --save DIR` and the tests write it.
#pragma once

#include <pbd/ur/kinematics.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace pbd::vision {

struct CalibrationSample {
  std::vector<std::uint16_t> depth;   ///< 640x480 raw disparity
  ur::Vec6 q{};                       ///< joint positions [rad]
  std::string label;                  ///< the depth file's name
};

/// Reads DIR. Throws std::runtime_error naming the file and line (missing poses.csv, a line without six
/// numbers, fewer or more poses than frames).
std::vector<CalibrationSample> read_calibration_folder(const std::string& dir);

/// Writes the frames and DIR/poses.csv (the folder is created; an existing one is replaced).
void write_calibration_folder(const std::string& dir, const std::vector<CalibrationSample>& samples);

}  // namespace pbd::vision
