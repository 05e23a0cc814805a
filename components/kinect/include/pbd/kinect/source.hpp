// pbd::kinect — a DDS-free Kinect v1 depth source over libfreenect's asynchronous (callback) API.
//
// The same code path replays a fakenect dump: run the program with libfreenect's fakenect library
// (`fakenect DIR program` sets FAKENECT_PATH=DIR and puts /usr/lib/<arch>/fakenect first on
// LD_LIBRARY_PATH, so the dynamic linker loads fakenect's libfreenect.so.0.5 instead of the USB one).
// Frames are never invented: when the device is absent, unplugged, or a replay has ended, the status says
// so and no callback happens.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace pbd::kinect {

/// One depth frame as libfreenect delivered it (FREENECT_DEPTH_11BIT, 640x480 raw disparity).
struct DepthFrame {
  const std::uint16_t* depth = nullptr;   ///< width*height values; valid during the callback only
  int width = 640;
  int height = 480;
  std::uint64_t seq = 0;                  ///< 1, 2, 3, ... per start()
  std::int64_t stamp_ns = 0;              ///< CLOCK_REALTIME when the callback ran [ns since the Unix epoch]
  std::int64_t monotonic_ns = 0;          ///< CLOCK_MONOTONIC at the same moment [ns]
  std::uint32_t device_timestamp = 0;     ///< libfreenect's frame timestamp (device clock)
};

enum class Status {
  Stopped,        ///< not started / stopped
  Streaming,      ///< frames arrive
  NoFrames,       ///< started, but no frame within frame_timeout (device silent, replay paused)
  DeviceAbsent,   ///< libfreenect found no device (or could not initialise USB)
  Ended,          ///< libfreenect's event loop failed: device unplugged, or a fakenect replay reached its end
};
const char* status_name(Status s) noexcept;

struct SourceOptions {
  int device_index = 0;
  double frame_timeout = 0.1;        ///< Streaming -> NoFrames after this long without a frame [s] (3 periods)
  double event_timeout = 0.01;       ///< freenect_process_events_timeout granularity [s]
};

using FrameCallback = std::function<void(const DepthFrame&)>;

/// Opens the device on start() and runs libfreenect's event loop on its own thread; the callback runs on
/// that thread. Not copyable. Setup errors (bad options) throw std::invalid_argument; device problems are
/// statuses, never exceptions.
class KinectSource {
 public:
  explicit KinectSource(SourceOptions options = {});
  ~KinectSource();
  KinectSource(const KinectSource&) = delete;
  KinectSource& operator=(const KinectSource&) = delete;

  /// Opens the device and starts depth streaming. Returns the status right after opening: NoFrames
  /// (until the first frame arrives), DeviceAbsent, or Streaming if a frame came already.
  Status start(FrameCallback on_frame);
  /// Stops streaming and closes the device (idempotent).
  void stop();

  Status status() const noexcept;
  /// A sentence for the component's status ("no device: libfreenect found 0 Kinect devices", ...).
  std::string status_text() const;
  std::uint64_t frames() const noexcept { return frames_.load(); }
  /// Number of devices libfreenect reports (opens and closes a context; -1 if libfreenect cannot initialise).
  static int device_count();

 private:
  struct Impl;
  friend struct Impl;
  void on_depth(const void* depth, std::uint32_t timestamp);
  void loop();
  void set_status(Status s, std::string text);

  SourceOptions opt_;
  FrameCallback cb_;
  Impl* impl_ = nullptr;
  std::thread thread_;
  std::atomic<bool> run_{false};
  std::atomic<Status> status_{Status::Stopped};
  std::atomic<std::uint64_t> frames_{0};
  std::atomic<std::int64_t> last_frame_mono_{0};
  mutable std::mutex text_mutex_;
  std::string text_ = "stopped";
  std::vector<std::uint16_t> buffer_;
};

}  // namespace pbd::kinect
