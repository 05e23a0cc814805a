#include "pbd/scene/dump.hpp"

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

namespace pbd::scene {

namespace fs = std::filesystem;

std::string depth_file_name(double walltime, std::uint32_t timestamp) {
  char name[96];
  std::snprintf(name, sizeof name, "d-%.6f-%u.pgm", walltime, timestamp);
  return name;
}

DumpWriter::DumpWriter(std::string dir, int width, int height) : dir_(std::move(dir)), width_(width), height_(height) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("fakenect dump: cannot create folder " + dir_ + ": " + ec.message());
  index_.open(dir_ + "/INDEX.txt", std::ios::out | std::ios::trunc | std::ios::binary);
  if (!index_) throw std::runtime_error("fakenect dump: cannot write " + dir_ + "/INDEX.txt");
}

DumpWriter::~DumpWriter() {
  try {
    finish();
  } catch (...) {
  }
}

std::string DumpWriter::add_depth(const std::uint16_t* depth, double walltime, std::uint32_t timestamp) {
  const std::string name = depth_file_name(walltime, timestamp);
  const std::string path = dir_ + "/" + name;
  std::ofstream f(path, std::ios::out | std::ios::trunc | std::ios::binary);
  if (!f) throw std::runtime_error("fakenect dump: cannot write " + path);
  f << "P5 " << width_ << " " << height_ << " 65535\n";
  const std::size_t n = static_cast<std::size_t>(width_) * height_;
  std::vector<unsigned char> bytes(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    bytes[2 * i] = static_cast<unsigned char>(depth[i] & 0xFF);   // little-endian, as fakenect replays it
    bytes[2 * i + 1] = static_cast<unsigned char>(depth[i] >> 8);
  }
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("fakenect dump: short write to " + path);
  index_ << name << "\n";
  if (!index_) throw std::runtime_error("fakenect dump: cannot append to " + dir_ + "/INDEX.txt");
  ++frames_;
  return name;
}

void DumpWriter::finish() {
  if (index_.is_open()) {
    index_.flush();
    const bool ok = static_cast<bool>(index_);
    index_.close();
    if (!ok) throw std::runtime_error("fakenect dump: cannot write " + dir_ + "/INDEX.txt");
  }
}

std::vector<DumpFrame> read_fakenect_dump(const std::string& dir, std::size_t max_frames) {
  std::ifstream index(dir + "/INDEX.txt", std::ios::binary);
  if (!index) throw std::runtime_error("fakenect dump: cannot open " + dir + "/INDEX.txt");
  std::vector<DumpFrame> out;
  std::string line;
  int line_no = 0;
  while ((max_frames == 0 || out.size() < max_frames) && std::getline(index, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] != 'd') continue;
    char type = 0;
    double wall = 0;
    unsigned int ts = 0;
    if (std::sscanf(line.c_str(), "%c-%lf-%u", &type, &wall, &ts) != 3)
      throw std::runtime_error("fakenect dump: " + dir + "/INDEX.txt line " + std::to_string(line_no) + ": bad name '" + line +
                               "' (expected d-<walltime>-<timestamp>...)");
    const std::string path = dir + "/" + line;
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("fakenect dump: cannot open " + path);
    std::string header;
    std::getline(f, header);
    int w = 0, h = 0, maxval = 0;
    if (std::sscanf(header.c_str(), "P5 %d %d %d", &w, &h, &maxval) != 3 || w <= 0 || h <= 0 || maxval != 65535)
      throw std::runtime_error("fakenect dump: " + path + ": bad header '" + header.substr(0, 40) + "' (expected 'P5 640 480 65535')");
    if (w > kMaxDumpSide || h > kMaxDumpSide)
      throw std::runtime_error("fakenect dump: " + path + ": header says " + std::to_string(w) + "x" + std::to_string(h) +
                               ", larger than " + std::to_string(kMaxDumpSide) + " on a side (a Kinect's depth is 640x480)");
    const std::size_t n = static_cast<std::size_t>(w) * h;
    std::vector<unsigned char> bytes(2 * n);
    f.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (static_cast<std::size_t>(f.gcount()) != bytes.size())
      throw std::runtime_error("fakenect dump: " + path + ": " + std::to_string(f.gcount()) + " data bytes, expected " +
                               std::to_string(bytes.size()));
    DumpFrame fr;
    fr.walltime = wall;
    fr.timestamp = ts;
    fr.width = w;
    fr.height = h;
    fr.file = path;
    fr.depth.resize(n);
    for (std::size_t i = 0; i < n; ++i) fr.depth[i] = static_cast<std::uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8));
    out.push_back(std::move(fr));
  }
  return out;
}

}  // namespace pbd::scene
