// pbd examples — depth_frame_sink: checks every pbd::msg::DepthFrame it receives against the deterministic
// content (depth_frame_data.hpp) and accounts for the stream by sequence number: received, corrupt,
// duplicates, missing, the runtime's lost / dropped counters of its input, latency p50/p99, and writes a
// report. The consumer side of the framework's large-frame tests and of pbd_bench_frames.
#pragma once

#include <pbd/component.hpp>
#include <pbd/examples/depth_frame_data.hpp>
#include <pbd/msg/Sensing.h>

#include <mutex>

namespace pbd::examples {

struct DepthFrameSinkParams {
  int64_t expected_count = 0;     // frames expected, seq 0..expected_count-1 (0: just count)
  int64_t width = 640;            // expected frame width [px], 1..640
  int64_t height = 480;           // expected frame height [px], 1..480
  int64_t seed = 1;               // seed the source uses
  bool check_content = true;      // check every pixel (false: digest only, for throughput runs)
  std::string report;             // YAML summary file, written when complete and at shutdown (empty: none)
};

class DepthFrameSink : public pbd::ComponentWith<DepthFrameSinkParams> {
public:
  static void declare(pbd::Declare<DepthFrameSink>& d);
  void on_configure() override;
  void on_shutdown() override;

  FrameTallySummary summary() const;   ///< thread-safe snapshot
  uint64_t lost() const { return in_.lost(); }         ///< the input's DDS SampleLost count
  uint64_t dropped() const { return in_.dropped(); }   ///< the input's queue overflow count

private:
  void on_frame(const pbd::msg::DepthFrame& f, const pbd::SampleInfo& info);
  void write_report(const FrameTallySummary& s);
  pbd::Input<pbd::msg::DepthFrame> in_;
  mutable std::mutex mutex_;      // guards tally_ for summary() from other threads
  FrameTally tally_;
  bool reported_ = false;
};

}  // namespace pbd::examples
