// pbd examples — the deterministic content of the example depth-frame stream (depth_frame_source /
// depth_frame_sink) and the per-stream accounting of a frame consumer. DDS-free: every pixel is a
// function of (seed, seq, pixel index), so a sink anywhere (other process, other machine) checks every
// frame it gets, and a test or benchmark computes what a clean run's digest must be.
// Part of pbd::examples_data (shared, exported).
#pragma once

#include <pbd/msg/Sensing.h>

#include <cstdint>
#include <string>
#include <vector>

namespace pbd::examples {

/// Pixel `index` of frame `seq`: a raw 11-bit disparity in [0, 2047) (never DEPTH_NO_READING).
uint16_t depth_pixel(uint64_t seed, uint64_t seq, uint32_t index);

/// Fills `f` in place (its depth sequence keeps its storage: no allocation once it has grown): camera_id,
/// seq, stamp_ns, width × height pixels, frame "kinect_depth", Kinect v1 intrinsics scaled to the size.
void fill_depth_frame(pbd::msg::DepthFrame& f, const std::string& camera_id, uint64_t seed, uint64_t seq,
                      uint32_t width, uint32_t height, int64_t stamp_ns);

/// Empty if `f` is what fill_depth_frame makes for its seq with `seed` and this size, otherwise what
/// differs ("depth[1234] is 17, expected 900", "width 320, expected 640").
std::string check_depth_frame(const pbd::msg::DepthFrame& f, uint64_t seed, uint32_t width, uint32_t height);

/// Content digest of one frame: FNV-1a (64 bit) over seq, width, height and every pixel (little-endian),
/// finalised with the splitmix64 mixer. camera_id, stamps and intrinsics are not part of it.
uint64_t depth_frame_digest(const pbd::msg::DepthFrame& f);
/// The digest of frame `seq` as fill_depth_frame makes it (without building the frame).
uint64_t expected_depth_frame_digest(uint64_t seed, uint64_t seq, uint32_t width, uint32_t height);
/// The order-independent digest (sum mod 2^64 of the frame digests) of frames 0..count-1.
uint64_t expected_depth_stream_digest(uint64_t seed, uint64_t count, uint32_t width, uint32_t height);

/// What a frame consumer has seen of one stream (seq 0..expected-1 when `expected` > 0).
struct FrameTallySummary {
  uint64_t expected = 0;        ///< frames expected (0: not known)
  uint64_t received = 0;        ///< frames delivered
  uint64_t ok = 0;              ///< distinct frames with the expected content
  uint64_t corrupt = 0;         ///< frames whose content differs from what their seq defines
  uint64_t duplicates = 0;      ///< a seq seen before
  uint64_t extra = 0;           ///< good frames with seq >= expected (or >= FrameTally::kMaxSeq)
  uint64_t missing = 0;         ///< expected seqs never received (expected − ok; without `expected`: gaps up to the highest seq)
  uint64_t gaps = 0;            ///< seqs missing between the first and the last received (what a reader can see as lost)
  bool complete = false;        ///< every expected seq received, none corrupt
  std::string first_corrupt;    ///< what was wrong with the first corrupt frame
  uint64_t digest = 0;          ///< sum (mod 2^64) of the digests of the distinct good frames
  uint64_t first_seq = 0, last_seq = 0;   ///< lowest / highest seq received (valid when received > 0)
  double latency_p50_ms = 0;    ///< reception − source timestamp, median [ms]
  double latency_p99_ms = 0;    ///< 99th percentile [ms]
  double latency_max_ms = 0;    ///< worst [ms]
  double rate_hz = 0;           ///< frames received per second between the first and the last reception [Hz]
};

/// Accounting of one frame stream by sequence number: duplicates, corruption, missing frames, latency.
/// Not thread-safe (one consumer). Storage: one byte per seq up to the highest seen, and the latencies of
/// the first kMaxLatencies frames (the percentiles are over those: 9.7 h at 30 Hz); `expected` reserves both.
class FrameTally {
public:
  static constexpr size_t kMaxLatencies = size_t{1} << 20;
  static constexpr uint64_t kMaxSeq = uint64_t{1} << 24;   ///< seqs from here on count as `extra` (16 MB of marks at most)
  explicit FrameTally(uint64_t expected = 0);
  /// One delivered frame: its seq, whether its content was right (check_depth_frame), its digest,
  /// the time it was received and its latency [ns].
  void add(uint64_t seq, const std::string& content_error, uint64_t digest, int64_t received_ns, int64_t latency_ns);
  FrameTallySummary summary() const;

private:
  uint64_t expected_;
  FrameTallySummary s_;
  std::vector<uint8_t> seen_;
  std::vector<int64_t> latencies_ns_;
  int64_t first_rx_ns_ = 0, last_rx_ns_ = 0;
};

/// The report a frame consumer writes (YAML, one `key: value` per line), and its inverse (tests,
/// benchmarks). `lost` / `dropped`: the runtime's counters of the input (Input::lost(), dropped()).
std::string frame_report_yaml(const FrameTallySummary& s, const std::string& component, uint64_t lost, uint64_t dropped,
                              uint64_t seed, uint32_t width, uint32_t height);

}  // namespace pbd::examples
