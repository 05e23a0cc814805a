// pbd examples — depth_frame_source: publishes deterministic pbd::msg::DepthFrame messages (640x480 uint16
// by default, 614 KB) on `kinect/depth` at a fixed rate: the large-sample stream of the framework tests and
// of pbd_bench_frames. Content: depth_frame_data.hpp.
#pragma once

#include <pbd/component.hpp>
#include <pbd/examples/depth_frame_data.hpp>
#include <pbd/msg/Sensing.h>

#include <atomic>

namespace pbd::examples {

struct DepthFrameSourceParams {
  double rate_hz = 30.0;          // frames per second [Hz], 0.001..1000
  int64_t count = 0;              // frames to send, then stop (0: no limit)
  int64_t width = 640;            // frame width [px], 1..640
  int64_t height = 480;           // frame height [px], 1..480
  int64_t seed = 1;               // seed of the deterministic content
  std::string camera_id;          // the frames' `camera_id` key (empty: the component name)
  int64_t wait_for_readers = 0;   // send only once this many readers are matched
  std::string report;             // YAML file: frames sent, failed writes, digest (when done and at shutdown; empty: none)
};

class DepthFrameSource : public pbd::ComponentWith<DepthFrameSourceParams> {
public:
  static void declare(pbd::Declare<DepthFrameSource>& d);
  void on_configure() override;
  void on_activate() override;
  void on_deactivate() override;
  void on_shutdown() override;

  uint64_t sent() const { return sent_.load(); }   ///< frames written so far

private:
  void tick();
  void write_report();
  pbd::Output<pbd::msg::DepthFrame> out_;
  pbd::msg::DepthFrame frame_;    // reused: no allocation per frame once its depth has grown
  std::string camera_;
  uint64_t seq_ = 0;
  std::atomic<uint64_t> sent_{0};
  uint64_t digest_ = 0;           // sum of the digests of the frames written
  uint64_t write_errors_ = 0;
  pbd::TimerId timer_ = 0;
  bool done_ = false;
};

}  // namespace pbd::examples
