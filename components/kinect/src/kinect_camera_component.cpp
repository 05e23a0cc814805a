// The `kinect_camera` component: a thin DDS adapter over pbd::kinect::KinectSource (libfreenect's asynchronous API).
// Each frame libfreenect delivers (30 Hz) is copied into a pbd::msg::DepthFrame on kinect/depth (seq, stamp_ns on the
// process clock, device_timestamp, intrinsics); nothing else is ever published — no frame is invented.
// The source's status is the component's status: Streaming and NoFrames (nothing for frame_timeout_s) are logged at
// every change; DeviceAbsent (no Kinect, USB cannot be initialised) and Ended (unplugged, or a fakenect replay
// reached its end) put the component in error with the source's sentence as the reason (system/heartbeat, `pbd
// status`); the process's on_component_error policy decides whether it reopens the device.
// Replay: `fakenect DUMP_DIR pbd launch FILE` (the dynamic linker then loads fakenect's libfreenect): the same path.
#include <pbd/component.hpp>
#include <pbd/kinect/source.hpp>
#include <pbd/msg/Sensing.h>
#include <pbd/topic_traits.hpp>

#include <chrono>
#include <memory>
#include <mutex>

namespace pbd::kinect {

/// The status as the component reports it (the enumerator's name).
inline const char* status_word(Status s) {
  switch (s) {
    case Status::Stopped: return "Stopped";
    case Status::Streaming: return "Streaming";
    case Status::NoFrames: return "NoFrames";
    case Status::DeviceAbsent: return "DeviceAbsent";
    case Status::Ended: return "Ended";
  }
  return "?";
}

struct KinectCameraParams {
  int64_t device_index = 0;         // libfreenect device index
  std::string camera_id = "kinect"; // DepthFrame.camera_id (instance key)
  double frame_timeout_s = 0.1;     // Streaming -> NoFrames after this long without a frame [s] (3 periods)
  std::vector<double> intrinsics{594.21, 591.04, 339.5, 242.7};   // fx, fy, cx, cy [px] published with each frame
  double status_check_hz = 10;      // how often the source's status is looked at [Hz]
};

class KinectCamera : public pbd::ComponentWith<KinectCameraParams> {
public:
  static void declare(pbd::Declare<KinectCamera>& d) {
    d.type("kinect_camera", "Kinect v1 depth over libfreenect (or a fakenect replay) on kinect/depth at 30 Hz; "
                            "device absent / no frames / replay ended are statuses, frames are never invented")
        .param("device_index", &Params::device_index, "1", 0.0, 16.0, "libfreenect device index")
        .param("camera_id", &Params::camera_id, "DepthFrame.camera_id (instance key)")
        .param("frame_timeout_s", &Params::frame_timeout_s, "s", 0.01, 10.0, "no frame this long: status NoFrames")
        .param("intrinsics", &Params::intrinsics, "px", 0.0, 1e5, "depth intrinsics fx, fy, cx, cy published with each frame")
        .param("status_check_hz", &Params::status_check_hz, "Hz", 0.5, 100.0, "how often the source's status is checked")
        .write("depth", &KinectCamera::depth_out_, "kinect/depth", pbd::QosSpec::large_frame(),
               "the frames (raw 11-bit disparity, 640x480)");
  }

  void on_configure() override {
    if (params().intrinsics.size() != 4) throw std::invalid_argument("parameter `intrinsics`: needs 4 values fx, fy, cx, cy [px]");
    SourceOptions o;
    o.device_index = static_cast<int>(params().device_index);
    o.frame_timeout = params().frame_timeout_s;
    source_ = std::make_unique<KinectSource>(o);
    frame_.schema_version(pbd::TopicTraits<pbd::msg::DepthFrame>::schema_version);
    frame_.camera_id(params().camera_id);
    frame_.frame("kinect_depth");
    frame_.intrinsics().fx(params().intrinsics[0]);
    frame_.intrinsics().fy(params().intrinsics[1]);
    frame_.intrinsics().cx(params().intrinsics[2]);
    frame_.intrinsics().cy(params().intrinsics[3]);
    frame_.depth().reserve(640 * 480);
  }

  void on_activate() override {
    first_written_ = false;
    last_ = source_->start([this](const DepthFrame& f) { on_frame(f); });
    log().info(std::string("device ") + std::to_string(params().device_index) + ": " + status_word(last_) + " (" +
               source_->status_text() + ")");
    if (last_ == Status::DeviceAbsent) {
      const std::string why = source_->status_text();
      source_->stop();
      throw std::runtime_error(std::string("DeviceAbsent: ") + why);   // the component's error reason
    }
    timer_ = ctx().every(std::chrono::nanoseconds(static_cast<int64_t>(1e9 / params().status_check_hz)), [this] { check(); });
  }

  void on_deactivate() override {
    ctx().cancel(timer_);
    if (source_) source_->stop();
  }
  void on_cleanup() override { source_.reset(); }
  void on_shutdown() override {
    if (source_) source_->stop();
  }

private:
  // libfreenect's thread: the pointer is valid during the call only.
  void on_frame(const DepthFrame& f) {
    std::lock_guard<std::mutex> l(mu_);
    frame_.seq(f.seq);
    frame_.stamp_ns(clock().now_ns());
    frame_.device_timestamp(f.device_timestamp);
    frame_.width(static_cast<uint32_t>(f.width));
    frame_.height(static_cast<uint32_t>(f.height));
    frame_.depth().assign(f.depth, f.depth + static_cast<size_t>(f.width) * f.height);
    const pbd::WriteResult r = depth_out_.write(frame_);
    if (r == pbd::WriteResult::Ok && !first_written_) {
      first_written_ = true;
      log().info("first frame published: seq " + std::to_string(f.seq) + ", device timestamp " + std::to_string(f.device_timestamp));
    } else if (r == pbd::WriteResult::NotActive && f.seq == 1) {
      log().info("frame 1 arrived before the activation completed: not published");
    }
  }

  void check() {
    const Status s = source_->status();
    if (s == last_) return;
    last_ = s;
    const std::string text = source_->status_text();
    if (s == Status::Ended || s == Status::DeviceAbsent) {
      log().error(std::string(status_word(s)) + ": " + text + " (" + std::to_string(source_->frames()) + " frames)");
      ctx().fail(std::string(status_word(s)) + ": " + text);
      return;
    }
    if (s == Status::NoFrames)
      log().warn(std::string("NoFrames: ") + text);
    else
      log().info(std::string(status_word(s)) + ": " + text);
  }

  pbd::Output<pbd::msg::DepthFrame> depth_out_;
  std::unique_ptr<KinectSource> source_;
  std::mutex mu_;
  pbd::msg::DepthFrame frame_;   // reused: no allocation per frame once its depth has grown
  Status last_ = Status::Stopped;
  bool first_written_ = false;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::kinect

PBD_REGISTER_COMPONENT(pbd::kinect::KinectCamera)
