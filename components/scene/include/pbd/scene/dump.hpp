// pbd::scene — fakenect dump folders (libfreenect 0.5.3's record / fakenect format).
//
// A folder with INDEX.txt listing the files in playback order, one name a line. A depth file is named
// d-<walltime>-<timestamp>.pgm (fakenect parses names with "%c-%lf-%u-%*s"; walltime [s] paces the replay,
// timestamp is the device timestamp it hands to the depth callback) and holds the header
// "P5 640 480 65535\n" then 640x480 uint16 raw 11-bit disparity, little-endian (not standard big-endian
// PGM). fakenect skips the first line and copies the 614400 bytes that follow. Only depth is written.
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace pbd::scene {

struct DumpFrame {
  double walltime = 0;             ///< [s]
  std::uint32_t timestamp = 0;     ///< device timestamp
  int width = 0, height = 0;       ///< of the file's header (a Kinect's: 640x480)
  std::string file;                ///< path of the file it was read from
  std::vector<std::uint16_t> depth;   ///< width*height raw disparity
};

/// Streams frames into a dump folder (created if missing; an existing INDEX.txt is replaced).
/// Errors (cannot create / write) throw std::runtime_error naming the path.
class DumpWriter {
 public:
  explicit DumpWriter(std::string dir, int width = 640, int height = 480);
  ~DumpWriter();
  DumpWriter(const DumpWriter&) = delete;
  DumpWriter& operator=(const DumpWriter&) = delete;
  /// Appends one depth frame (width*height values). Returns the file name written.
  std::string add_depth(const std::uint16_t* depth, double walltime, std::uint32_t timestamp);
  /// Flushes and closes INDEX.txt (also done by the destructor, which never throws).
  void finish();
  int frames() const noexcept { return frames_; }

 private:
  std::string dir_;
  int width_, height_;
  std::ofstream index_;
  int frames_ = 0;
};

/// Reads every depth frame of a dump (other entries are skipped). Throws std::runtime_error naming the
/// file and what is wrong (missing INDEX.txt, bad name, a listed file missing, bad header, a size above
/// kMaxDumpSide, short data).
/// At most `max_frames` depth frames are read (the first ones; 0: all).
std::vector<DumpFrame> read_fakenect_dump(const std::string& dir, std::size_t max_frames = 0);
inline constexpr int kMaxDumpSide = 4096;   ///< largest width / height a dump header may give (bounds the allocation)

/// The depth file name for (walltime, timestamp): "d-%.6f-%u.pgm".
std::string depth_file_name(double walltime, std::uint32_t timestamp);

}  // namespace pbd::scene
