// pbd::vision — calibration folders (see calibration_folder.hpp).
#include <pbd/vision/calibration_folder.hpp>

#include <pbd/scene/dump.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace pbd::vision {

std::vector<CalibrationSample> read_calibration_folder(const std::string& dir) {
  const std::string poses_path = (std::filesystem::path(dir) / "poses.csv").string();
  std::ifstream in(poses_path);
  if (!in) throw std::runtime_error(poses_path + ": cannot read (a calibration folder holds a fakenect dump and poses.csv)");
  std::vector<ur::Vec6> poses;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    ur::Vec6 q{};
    int k = 0;
    while (std::getline(ss, cell, ',')) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      while (end && (*end == ' ' || *end == '\t' || *end == '\r')) ++end;
      if (cell.empty() || !end || *end != '\0' || !std::isfinite(v))
        throw std::runtime_error(poses_path + ":" + std::to_string(n) + ": value " + std::to_string(k + 1) + " `" + cell +
                                 "` is not a number");
      if (k < 6) q[static_cast<std::size_t>(k)] = v;
      ++k;
    }
    if (k != 6)
      throw std::runtime_error(poses_path + ":" + std::to_string(n) + ": expected 6 joint positions [rad], got " + std::to_string(k));
    poses.push_back(q);
  }
  std::vector<scene::DumpFrame> frames = scene::read_fakenect_dump(dir);   // throws naming the file
  if (frames.size() != poses.size())
    throw std::runtime_error(poses_path + ": " + std::to_string(poses.size()) + " poses for " + std::to_string(frames.size()) +
                             " depth frames in " + dir + "/INDEX.txt (one pose per frame, in order)");
  std::vector<CalibrationSample> out;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    CalibrationSample s;
    s.depth = std::move(frames[i].depth);
    s.q = poses[i];
    s.label = scene::depth_file_name(frames[i].walltime, frames[i].timestamp);
    out.push_back(std::move(s));
  }
  return out;
}

void write_calibration_folder(const std::string& dir, const std::vector<CalibrationSample>& samples) {
  scene::DumpWriter w(dir);
  std::ofstream poses((std::filesystem::path(dir) / "poses.csv").string());
  poses << "# joint positions [rad] of the arm at each depth frame of INDEX.txt, in order (pbd calibrate camera)\n";
  poses << std::setprecision(10);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    w.add_depth(samples[i].depth.data(), 1.0 + static_cast<double>(i), static_cast<std::uint32_t>(i));
    for (int j = 0; j < 6; ++j) poses << (j ? "," : "") << samples[i].q[static_cast<std::size_t>(j)];
    poses << "\n";
  }
  w.finish();
  if (!poses) throw std::runtime_error(dir + "/poses.csv: cannot write");
}

}  // namespace pbd::vision
