#include "pbd/kinect/source.hpp"

#include <libfreenect.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>
#include <sys/time.h>

namespace pbd::kinect {

namespace {
std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
}  // namespace

struct KinectSource::Impl {
  freenect_context* ctx = nullptr;
  freenect_device* dev = nullptr;
  static void depth_cb(freenect_device* dev, void* depth, std::uint32_t timestamp) {
    auto* self = static_cast<KinectSource*>(freenect_get_user(dev));
    if (self) self->on_depth(depth, timestamp);
  }
};

const char* status_name(Status s) noexcept {
  switch (s) {
    case Status::Stopped: return "stopped";
    case Status::Streaming: return "streaming";
    case Status::NoFrames: return "no frames";
    case Status::DeviceAbsent: return "device absent";
    case Status::Ended: return "ended";
  }
  return "?";
}

KinectSource::KinectSource(SourceOptions options) : opt_(options) {
  if (!(std::isfinite(opt_.frame_timeout) && opt_.frame_timeout > 0))
    throw std::invalid_argument("kinect.frame_timeout = " + std::to_string(opt_.frame_timeout) + " s is invalid: must be > 0");
  if (!(std::isfinite(opt_.event_timeout) && opt_.event_timeout > 0 && opt_.event_timeout <= 1))
    throw std::invalid_argument("kinect.event_timeout = " + std::to_string(opt_.event_timeout) + " s is invalid: must be in (0, 1]");
  if (opt_.device_index < 0)
    throw std::invalid_argument("kinect.device_index = " + std::to_string(opt_.device_index) + " is invalid: must be >= 0");
  buffer_.resize(640 * 480);
}

KinectSource::~KinectSource() { stop(); }

void KinectSource::set_status(Status s, std::string text) {
  std::lock_guard<std::mutex> lock(text_mutex_);
  status_.store(s);
  text_ = std::move(text);
}

// Judged on every read as well as in the loop: under fakenect the event call itself sleeps through a
// pause in the recording, so the loop cannot notice the silence until the next frame.
Status KinectSource::status() const noexcept {
  const Status s = status_.load();
  if (s == Status::Streaming &&
      static_cast<double>(clock_ns(CLOCK_MONOTONIC) - last_frame_mono_.load()) * 1e-9 > opt_.frame_timeout)
    return Status::NoFrames;
  return s;
}

std::string KinectSource::status_text() const {
  const double since = static_cast<double>(clock_ns(CLOCK_MONOTONIC) - last_frame_mono_.load()) * 1e-9;
  std::lock_guard<std::mutex> lock(text_mutex_);
  if (status_.load() == Status::Streaming && since > opt_.frame_timeout) {
    char text[96];
    std::snprintf(text, sizeof text, "no frames for %.3f s (limit %.3f s)", since, opt_.frame_timeout);
    return text;
  }
  return text_;
}

int KinectSource::device_count() {
  freenect_context* ctx = nullptr;
  if (freenect_init(&ctx, nullptr) < 0 || !ctx) return -1;
  freenect_select_subdevices(ctx, FREENECT_DEVICE_CAMERA);
  const int n = freenect_num_devices(ctx);
  freenect_shutdown(ctx);
  return n;
}

Status KinectSource::start(FrameCallback on_frame) {
  stop();
  cb_ = std::move(on_frame);
  frames_ = 0;
  impl_ = new Impl;
  if (freenect_init(&impl_->ctx, nullptr) < 0 || !impl_->ctx) {
    delete impl_;
    impl_ = nullptr;
    set_status(Status::DeviceAbsent, "device absent: libfreenect could not initialise USB");
    return status();
  }
  freenect_set_log_level(impl_->ctx, FREENECT_LOG_ERROR);
  freenect_select_subdevices(impl_->ctx, FREENECT_DEVICE_CAMERA);
  const int n = freenect_num_devices(impl_->ctx);
  if (n <= opt_.device_index) {
    freenect_shutdown(impl_->ctx);
    delete impl_;
    impl_ = nullptr;
    set_status(Status::DeviceAbsent, "device absent: libfreenect found " + std::to_string(n < 0 ? 0 : n) + " Kinect device(s), need index " +
                                         std::to_string(opt_.device_index));
    return status();
  }
  if (freenect_open_device(impl_->ctx, &impl_->dev, opt_.device_index) < 0 || !impl_->dev) {
    freenect_shutdown(impl_->ctx);
    delete impl_;
    impl_ = nullptr;
    set_status(Status::DeviceAbsent, "device absent: could not open Kinect " + std::to_string(opt_.device_index) + " (in use or no permission)");
    return status();
  }
  freenect_set_user(impl_->dev, this);
  freenect_set_depth_mode(impl_->dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT));
  freenect_set_depth_buffer(impl_->dev, buffer_.data());
  freenect_set_depth_callback(impl_->dev, &Impl::depth_cb);
  if (freenect_start_depth(impl_->dev) < 0) {
    freenect_close_device(impl_->dev);
    freenect_shutdown(impl_->ctx);
    delete impl_;
    impl_ = nullptr;
    set_status(Status::DeviceAbsent, "device absent: could not start the depth stream");
    return status();
  }
  last_frame_mono_ = clock_ns(CLOCK_MONOTONIC);
  set_status(Status::NoFrames, "waiting for the first frame");
  run_ = true;
  thread_ = std::thread([this] { loop(); });
  return status();
}

void KinectSource::on_depth(const void* depth, std::uint32_t timestamp) {
  DepthFrame f;
  f.depth = static_cast<const std::uint16_t*>(depth);
  f.seq = ++frames_;
  f.stamp_ns = clock_ns(CLOCK_REALTIME);
  f.monotonic_ns = clock_ns(CLOCK_MONOTONIC);
  f.device_timestamp = timestamp;
  last_frame_mono_ = f.monotonic_ns;
  if (status_.load() != Status::Streaming) set_status(Status::Streaming, "streaming");
  if (cb_) cb_(f);
}

void KinectSource::loop() {
  const long us = static_cast<long>(opt_.event_timeout * 1e6);
  while (run_) {
    timeval tv{us / 1000000, us % 1000000};
    const int rc = freenect_process_events_timeout(impl_->ctx, &tv);
    if (rc < 0 && rc != -10 /* LIBUSB_ERROR_INTERRUPTED */) {
      char text[160];
      std::snprintf(text, sizeof text, "ended: libfreenect's event loop returned %d after %llu frames (device unplugged, or the replay ended)",
                    rc, static_cast<unsigned long long>(frames_.load()));
      set_status(Status::Ended, text);
      break;
    }
    const double since = static_cast<double>(clock_ns(CLOCK_MONOTONIC) - last_frame_mono_.load()) * 1e-9;
    if (since > opt_.frame_timeout && status_.load() == Status::Streaming) {
      char text[96];
      std::snprintf(text, sizeof text, "no frames for %.3f s (limit %.3f s)", since, opt_.frame_timeout);
      set_status(Status::NoFrames, text);
    }
  }
}

void KinectSource::stop() {
  run_ = false;
  if (thread_.joinable()) thread_.join();
  if (impl_) {
    if (impl_->dev) {
      freenect_stop_depth(impl_->dev);
      freenect_close_device(impl_->dev);
    }
    if (impl_->ctx) freenect_shutdown(impl_->ctx);
    delete impl_;
    impl_ = nullptr;
    if (status_.load() != Status::DeviceAbsent) set_status(Status::Stopped, "stopped");
  }
}

}  // namespace pbd::kinect
