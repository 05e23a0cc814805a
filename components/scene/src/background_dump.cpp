#include "pbd/scene/background_dump.hpp"

#include "pbd/scene/dump.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace pbd::scene {

BackgroundDumpReport learn_background_from_dump(safety::SafetyMonitor& monitor, const std::string& dir,
                                                const BackgroundDumpOptions& options) {
  const std::string what = "background dump " + dir;
  monitor.reset_background();
  std::vector<DumpFrame> frames;
  try {
    frames = read_fakenect_dump(dir, static_cast<std::size_t>(std::max(1, options.max_frames)));   // bounds the memory
  } catch (const std::exception& e) {
    throw std::invalid_argument(what + ": " + e.what());
  }
  if (frames.empty()) throw std::invalid_argument(what + ": " + dir + "/INDEX.txt lists no depth frame (d-*.pgm)");
  const safety::MonitorConfig& c = monitor.config();
  if (c.unit != safety::DepthUnit::RawDisparity)
    throw std::invalid_argument(what + ": a fakenect dump holds raw 11-bit disparity, the monitor is configured for millimetres");
  BackgroundDumpReport rep;
  for (const DumpFrame& f : frames) {   // every frame checked before any is learned
    if (f.width != c.width || f.height != c.height)
      throw std::invalid_argument(what + ": " + f.file + " is " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                                  ", the monitor needs " + std::to_string(c.width) + "x" + std::to_string(c.height));
    safety::DepthImageView v;
    v.data = f.depth.data();
    v.width = f.width;
    v.height = f.height;
    v.unit = safety::DepthUnit::RawDisparity;
    const int base = monitor.robot_base_points(v);
    rep.max_base_points = std::max(rep.max_base_points, base);
    if (base > options.max_base_points)
      throw std::invalid_argument(what + ": " + f.file + " shows the robot: " + std::to_string(base) +
                                  " readings on its base (at most " + std::to_string(options.max_base_points) +
                                  "). A background dump is the workcell without people and without the arm in view "
                                  "(`pbd scene FILE --background -o DIR`); otherwise learn the background after activation "
                                  "(background_frames, the arm moving)");
  }
  for (const DumpFrame& f : frames) {
    safety::DepthImageView v;
    v.data = f.depth.data();
    v.width = f.width;
    v.height = f.height;
    v.unit = safety::DepthUnit::RawDisparity;
    if (!monitor.add_empty_frame(v)) {
      monitor.reset_background();
      throw std::invalid_argument(what + ": " + f.file + ": refused by the monitor (size or unit)");
    }
    ++rep.frames;
  }
  monitor.finish_background();
  rep.coverage = monitor.background_coverage();
  if (rep.coverage < options.min_coverage) {
    monitor.reset_background();
    char line[160];
    std::snprintf(line, sizeof line, ": readings at only %.1f %% of the pixels over %d frames (at least %.0f %%): a blank or covered sensor?",
                  100 * rep.coverage, rep.frames, 100 * options.min_coverage);
    throw std::invalid_argument(what + line);
  }
  return rep;
}

}  // namespace pbd::scene
