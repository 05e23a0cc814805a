// pbd::scene — a safety monitor's background learned from a fakenect dump folder of the empty workcell
// (`safety_monitor` parameter `background_dump`; `pbd scene FILE --background -o DIR` writes one).
//
// The dump must show the workcell as it stays: no people and not the arm (a dump carries no joint positions, so
// the arm cannot be self-filtered while learning; what it hid would count as background, and a person standing
// there later would be missed). Every depth frame of the folder is checked before any is learned: 640x480 (the
// monitor's size), the robot's base not in view (SafetyMonitor::robot_base_points), and together they must give
// a reading at min_coverage of the pixels. Errors throw std::invalid_argument naming the folder or the file.
#pragma once

#include <pbd/safety/monitor.hpp>

#include <string>

namespace pbd::scene {

struct BackgroundDumpOptions {
  int max_base_points = 40;      ///< a frame with more readings on the robot's base shows the arm: refused
  double min_coverage = 0.2;     ///< fewest pixels with a reading over all frames [0, 1] (a blank / covered sensor)
  int max_frames = 300;          ///< frames read at most (10 s at 30 Hz, 184 MB); the rest of a longer dump is not read
};

struct BackgroundDumpReport {
  int frames = 0;                ///< depth frames learned
  double coverage = 0;           ///< SafetyMonitor::background_coverage() after learning
  int max_base_points = 0;       ///< the largest robot_base_points() of the frames
};

/// Resets `monitor`'s background and learns it from the depth frames of the dump folder `dir` (finish_background
/// included: background_ready() afterwards). Throws std::invalid_argument naming the folder or file: no folder or
/// INDEX.txt, a listed file missing or damaged, no depth frame, a frame of another size than the monitor's, a frame
/// that shows the robot's base, too little coverage. The monitor's background is reset on every error too.
BackgroundDumpReport learn_background_from_dump(safety::SafetyMonitor& monitor, const std::string& dir,
                                                const BackgroundDumpOptions& options = {});

}  // namespace pbd::scene
