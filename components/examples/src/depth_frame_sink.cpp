// pbd examples — depth_frame_sink.
#include <pbd/examples/depth_frame_sink.hpp>
#include <pbd/examples/example_data.hpp>

#include <pbd/runtime.hpp>

#include <cstdio>
#include <fstream>

namespace pbd::examples {

void DepthFrameSink::declare(pbd::Declare<DepthFrameSink>& d) {
  d.type("depth_frame_sink",
         "Checks DepthFrame messages against their deterministic content, counts received/missing/corrupt frames and reports")
      .param("expected_count", &Params::expected_count, "1", 0.0, std::nullopt,
             "frames expected, seq 0..expected_count-1 (0: just count)")
      .param("width", &Params::width, "px", 1.0, 640.0, "expected frame width")
      .param("height", &Params::height, "px", 1.0, 480.0, "expected frame height")
      .param("seed", &Params::seed, "1", 0.0, std::nullopt, "seed the source uses")
      .param("check_content", &Params::check_content, "check every pixel (false: digest only)")
      .param("report", &Params::report, "YAML summary file, written when complete and at shutdown (empty: none)")
      .read("in", &DepthFrameSink::in_, "kinect/depth", pbd::QosSpec::large_frame(),
            "the frames to check (best-effort keep-last 1 by default; a composition may give a reliable profile)");
}

void DepthFrameSink::on_configure() {
  tally_ = FrameTally(static_cast<uint64_t>(params().expected_count));
  in_.on_sample([this](const pbd::msg::DepthFrame& f, const pbd::SampleInfo& info) { on_frame(f, info); });
}

void DepthFrameSink::on_frame(const pbd::msg::DepthFrame& f, const pbd::SampleInfo& info) {
  const int64_t now = pbd::SystemClock().now_ns();
  const std::string bad = params().check_content ? check_depth_frame(f, static_cast<uint64_t>(params().seed),
                                                                     static_cast<uint32_t>(params().width),
                                                                     static_cast<uint32_t>(params().height))
                                                 : std::string();
  const uint64_t digest = depth_frame_digest(f);
  FrameTallySummary done;
  bool just_completed = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tally_.add(f.seq(), bad, digest, now, now - info.source_timestamp_ns);
    if (params().expected_count > 0 && !reported_) {
      done = tally_.summary();
      just_completed = reported_ = done.complete;
    }
  }
  if (!bad.empty()) {
    log().warn("corrupt frame seq " + std::to_string(f.seq()) + ": " + bad);
  }
  if (just_completed) {
    log().info("complete: " + std::to_string(done.ok) + " frames, digest " + digest_hex(done.digest));
    write_report(done);
  }
}

FrameTallySummary DepthFrameSink::summary() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return tally_.summary();
}

void DepthFrameSink::on_shutdown() {
  const FrameTallySummary s = summary();
  const std::string line = "result: received " + std::to_string(s.received) + ", ok " + std::to_string(s.ok) +
                           ", corrupt " + std::to_string(s.corrupt) + ", missing " + std::to_string(s.missing) +
                           " (lost " + std::to_string(in_.lost()) + ", dropped " + std::to_string(in_.dropped()) +
                           "), digest " + digest_hex(s.digest);
  if (s.corrupt > 0 || s.missing > 0) {
    log().warn(line);
  } else {
    log().info(line);
  }
  write_report(s);
}

void DepthFrameSink::write_report(const FrameTallySummary& s) {
  const std::string& path = params().report;
  if (path.empty()) {
    return;
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << frame_report_yaml(s, ctx().name(), in_.lost(), in_.dropped(), static_cast<uint64_t>(params().seed),
                           static_cast<uint32_t>(params().width), static_cast<uint32_t>(params().height));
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

PBD_REGISTER_COMPONENT(pbd::examples::DepthFrameSink)
