// pbd examples — depth_frame_source.
#include <pbd/examples/depth_frame_source.hpp>
#include <pbd/examples/example_data.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>

namespace pbd::examples {

void DepthFrameSource::declare(pbd::Declare<DepthFrameSource>& d) {
  d.type("depth_frame_source",
         "Publishes deterministic DepthFrame messages (640x480 uint16, 614 KB) at a fixed rate (large-sample tests, benchmarks)")
      .param("rate_hz", &Params::rate_hz, "Hz", 0.001, 1000.0, "frames per second")
      .param("count", &Params::count, "1", 0.0, std::nullopt, "frames to send, then stop (0: no limit)")
      .param("width", &Params::width, "px", 1.0, 640.0, "frame width")
      .param("height", &Params::height, "px", 1.0, 480.0, "frame height")
      .param("seed", &Params::seed, "1", 0.0, std::nullopt, "seed of the deterministic content")
      .param("camera_id", &Params::camera_id, "the frames' camera_id key (empty: the component name)")
      .param("wait_for_readers", &Params::wait_for_readers, "1", 0.0, 1000.0,
             "send only once this many readers are matched")
      .param("report", &Params::report, "YAML file: frames sent, failed writes, digest (written when done and at shutdown; empty: none)")
      .write("out", &DepthFrameSource::out_, "kinect/depth", pbd::QosSpec::large_frame(),
             "the frames (best-effort keep-last 1 by default; a composition may give a reliable profile)");
}

void DepthFrameSource::on_configure() {
  camera_ = params().camera_id.empty() ? ctx().name() : params().camera_id;
  frame_.depth().reserve(static_cast<size_t>(params().width * params().height));
}

void DepthFrameSource::on_activate() {
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / params().rate_hz)));
  timer_ = ctx().every(std::max(period, std::chrono::nanoseconds(1)), [this] { tick(); });
}

void DepthFrameSource::on_deactivate() {
  ctx().cancel(timer_);
  timer_ = 0;
}

void DepthFrameSource::on_shutdown() {
  log().info("sent " + std::to_string(seq_) + " frames, digest " + digest_hex(digest_) +
             (write_errors_ ? ", " + std::to_string(write_errors_) + " writes failed (retried)" : std::string()));
  write_report();
}

void DepthFrameSource::tick() {
  if (done_ || (params().wait_for_readers > 0 && out_.matched() < params().wait_for_readers)) {
    return;
  }
  fill_depth_frame(frame_, camera_, static_cast<uint64_t>(params().seed), seq_, static_cast<uint32_t>(params().width),
                   static_cast<uint32_t>(params().height), clock().now_ns());
  const pbd::WriteResult r = out_.write(frame_);
  if (r == pbd::WriteResult::Ok) {
    digest_ += depth_frame_digest(frame_);
    ++seq_;
    sent_.store(seq_);
  } else if (r == pbd::WriteResult::Error) {
    ++write_errors_;   // a reliable history full for the max blocking time: the same seq again next tick
  }
  if (params().count > 0 && seq_ >= static_cast<uint64_t>(params().count)) {
    done_ = true;
    ctx().cancel(timer_);
    log().info("sent all " + std::to_string(seq_) + " frames, digest " + digest_hex(digest_));
    write_report();
  }
}

void DepthFrameSource::write_report() {
  const std::string& path = params().report;
  if (path.empty()) {
    return;
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << "# depth_frame_source report\n"
      << "sent: " << seq_ << "\n"
      << "done: " << (done_ ? "true" : "false") << "\n"
      << "write_errors: " << write_errors_ << "\n"
      << "digest: \"" << digest_hex(digest_) << "\"\n";
    if (!f) {
      log().error("cannot write report `" + tmp + "`");
      return;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    log().error("cannot write report `" + path + "`");
  }
}

}  // namespace pbd::examples

PBD_REGISTER_COMPONENT(pbd::examples::DepthFrameSource)
