// pbd::vision — vision-based demonstration capture (see capture.hpp).
#include <pbd/vision/capture.hpp>

#include <pbd/seds/io.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace pbd::vision {

CaptureConfig default_capture_config() {
  CaptureConfig c;
  c.detector.radius = 0.04;
  c.recorder.dataset = "vision";
  c.recorder.segmentation = recorder::Segmentation::Motion;
  c.recorder.expected_rate_hz = 30;
  c.recorder.max_gap_s = 0.5;
  c.recorder.min_samples = 10;
  c.recorder.onset_speed = 0.06;
  c.recorder.onset_time_s = 0.1;
  c.recorder.still_speed = 0.025;
  c.recorder.still_time_s = 0.4;
  c.recorder.speed_filter_s = 0.1;
  c.recorder.return_distance = 0.1;
  return c;
}

void validate(const CaptureConfig& c) {
  validate(c.detector);
  recorder::validate(c.recorder);
  if (c.background_frames < 1 || c.background_frames > 1000)
    throw std::invalid_argument("background_frames = " + std::to_string(c.background_frames) + " must be in 1..1000");
  if (!(c.foreground_margin >= 0 && c.foreground_margin < 2))
    throw std::invalid_argument("foreground_margin = " + std::to_string(c.foreground_margin) + " m must be in [0, 2)");
  if (c.search_radius_px < 0) throw std::invalid_argument("search_radius_px = " + std::to_string(c.search_radius_px) + " must be >= 0");
  for (int r = 0; r < 3; ++r)
    if (!std::isfinite(c.camera_to_base.p[r])) throw std::invalid_argument("camera_to_base.p[" + std::to_string(r) + "] is not finite");
}

static recorder::RecorderConfig checked_recorder(const CaptureConfig& c) {
  validate(c);
  recorder::RecorderConfig r = c.recorder;
  r.dataset_dir.clear();   // files are written here: positions only (no joints, no orientations)
  return r;
}

namespace {
std::string write_positions(const std::string& dir, const recorder::Demonstration& d) {
  namespace fs = std::filesystem;
  const fs::path folder = fs::path(dir) / d.dataset;
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw std::runtime_error(folder.string() + ": cannot create the folder: " + ec.message());
  pbd::seds::DemoSet set;
  set.name = d.dataset;
  set.demos.push_back(recorder::to_seds_demo(d, recorder::Space::Tcp));
  const fs::path path = folder / recorder::demo_file_name(d.index);
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp);
    f << "# pbdds vision_demo_capture: ball centre [m]; dataset=" << d.dataset << " index=" << d.index
      << " start_stamp_ns=" << d.start_stamp_ns << " frame=" << d.frame << " source=" << d.source << "\n"
      << pbd::seds::format_csv(set, false, true);
    if (!f) throw std::runtime_error(tmp.string() + ": cannot write");
  }
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": cannot write: " + ec.message());
  return path.string();
}
}  // namespace

VisionCapture::VisionCapture(const CaptureConfig& config)
    : cfg_(config), rec_cfg_(checked_recorder(config)), detector_(config.detector), rec_(rec_cfg_) {
  const std::size_t N = static_cast<std::size_t>(cfg_.detector.width) * cfg_.detector.height;
  bg_sum_.assign(N, 0.f);
  bg_n_.assign(N, 0);
  bg_.assign(N, 0.f);
  mask_.assign(N, 0);
}

CaptureStep VisionCapture::feed(const safety::DepthImageView& frame) noexcept {
  CaptureStep step;
  ++frames_;
  const int W = cfg_.detector.width, H = cfg_.detector.height;
  if (!frame.data || frame.width != W || frame.height != H || frame.unit != cfg_.detector.unit) return step;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  if (bg_frames_ < cfg_.background_frames) {
    for (std::size_t i = 0; i < N; ++i) {
      const double z = safety::to_metres(frame.data[i], frame.unit);
      if (z > 0) {
        bg_sum_[i] += static_cast<float>(z);
        ++bg_n_[i];
      }
    }
    if (++bg_frames_ == cfg_.background_frames)
      for (std::size_t i = 0; i < N; ++i) bg_[i] = bg_n_[i] ? bg_sum_[i] / bg_n_[i] : 0.f;
    step.background = true;
    return step;
  }
  for (std::size_t i = 0; i < N; ++i) {
    const double z = safety::to_metres(frame.data[i], frame.unit);
    const double b = bg_[i];
    mask_[i] = z > 0 && (b <= 0 || z < b - cfg_.foreground_margin - 3.0 * safety::depth_noise_sigma(b)) ? 1 : 0;
  }
  SphereDetection d;
  if (have_last_ && cfg_.search_radius_px > 0) {
    const int r = cfg_.search_radius_px;
    const Roi roi{static_cast<int>(last_u_) - r, static_cast<int>(last_v_) - r, static_cast<int>(last_u_) + r + 1,
                  static_cast<int>(last_v_) + r + 1};
    d = detector_.detect(frame, mask_.data(), roi);
  }
  if (!d.found) d = detector_.detect(frame, mask_.data());
  step.detection = d;
  have_last_ = d.found;
  if (!d.found) return step;
  ++detections_;
  last_u_ = d.u;
  last_v_ = d.v;
  step.found = true;
  step.position = ur::transform_point(cfg_.camera_to_base, d.centre);
  if (!have_t0_) {
    t0_ns_ = frame.stamp_ns;
    have_t0_ = true;
  }
  recorder::StateSample s;
  s.time_s = static_cast<double>(frame.stamp_ns - t0_ns_) * 1e-9;
  s.stamp_ns = frame.stamp_ns;
  s.tcp_pose = {step.position[0], step.position[1], step.position[2], 0, 0, 0};
  s.freedrive = true;   // a hand, not an executed motion
  step.feed = rec_.feed(s);
  return step;
}

std::vector<recorder::Outcome> VisionCapture::take_outcomes() {
  std::vector<recorder::Outcome> out = rec_.take_outcomes();
  for (recorder::Outcome& o : out) {
    o.demo.source = "vision";
    o.demo.robot_id.clear();
    o.demo.joints.clear();
    o.demo.orientations.clear();
    if (o.kind == recorder::OutcomeKind::Saved && !cfg_.recorder.dataset_dir.empty()) {
      try {
        o.files = {write_positions(cfg_.recorder.dataset_dir, o.demo)};
      } catch (const std::exception& e) {
        o.write_error = e.what();
      }
    }
  }
  return out;
}

}  // namespace pbd::vision
