// The `vision_demo_capture` component: a thin DDS adapter over pbd::vision::VisionCapture.
//   kinect/depth + recorder/control → demos/raw (reliable, transient-local, keyed by dataset + index, as the
//   demo_recorder publishes them: the same preprocessor and trainer learn from it) + dataset folder.
// A hand-held ball of ball_radius is tracked in the depth frames (background of the first background_frames
// frames, the ball among the foreground), mapped to the base frame with `camera_pose` (pbd calibrate camera) and
// segmented by motion onset / stillness or by recorder/control like the demo recorder.
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Sensing.h>
#include <pbd/msg/Training.h>
#include <pbd/recorder/segmentation_params.hpp>
#include <pbd/topic_traits.hpp>
#include <pbd/vision/capture.hpp>

#include <cmath>
#include <memory>

namespace pbd::vision {

/// The segmentation parameters (recorder::SegmentationParams, declared by pbd/recorder/segmentation_params.hpp as
/// for demo_recorder) at the defaults of a ball tracked at 30 Hz, and the camera's.
struct VisionDemoCaptureParams : recorder::SegmentationParams {
  VisionDemoCaptureParams() {
    dataset = "vision";
    segmentation = "motion";
    max_duration_s = 60.0;
    max_gap_s = 0.5;
    onset_speed = 0.06;
    still_speed = 0.025;
    still_time_s = 0.4;
    speed_filter_s = 0.1;
    return_distance = 0.1;
  }
  std::string camera_id;                      // empty: any
  std::vector<double> camera_pose;            // x, y, z, rx, ry, rz: the camera's optical frame in the base frame
  double calibration_residual = 0;            // of camera_pose [m], logged; 0: not given
  std::vector<double> intrinsics{594.21, 591.04, 339.5, 242.7};
  double ball_radius = 0.04;
  int64_t background_frames = 10;
  double foreground_margin = 0.05;
  int64_t search_radius_px = 60;
  int64_t train_after = 0;                    // 0: never
};

class VisionDemoCapture : public pbd::ComponentWith<VisionDemoCaptureParams> {
public:
  static void declare(pbd::Declare<VisionDemoCapture>& d) {
    d.type("vision_demo_capture", "Tracks a hand-held ball in kinect/depth, maps it to the base frame with the calibrated "
                                  "extrinsic and publishes demonstrations on demos/raw as the demo recorder does "
                                  "(motion or recorder/control segmentation)")
        .param("camera_id", &Params::camera_id, "camera whose frames are used (empty: any)")
        .param("camera_pose", &Params::camera_pose, "m, rad", -10.0, 10.0,
               "camera-to-base: the optical frame in the base frame, x, y, z, rx, ry, rz (pbd calibrate camera); required")
        .param("calibration_residual", &Params::calibration_residual, "m", 0.0, 1.0,
               "largest residual of the calibration (pbd calibrate camera writes it with camera_pose): logged; 0: not given")
        .param("intrinsics", &Params::intrinsics, "px", 1.0, 5000.0, "fx, fy, cx, cy of the depth camera")
        .param("ball_radius", &Params::ball_radius, "m", 0.01, 0.2, "radius of the tracked ball")
        .param("background_frames", &Params::background_frames, "1", 1.0, 1000.0, "first frames averaged into the background (nobody's hand in view)")
        .param("foreground_margin", &Params::foreground_margin, "m", 0.0, 1.0, "nearer than the background by this (+ noise): foreground")
        .param("search_radius_px", &Params::search_radius_px, "px", 0.0, 640.0, "tracking window around the last detection (0: whole frame)")
        .param("train_after", &Params::train_after, "1", 0.0, 1000.0,
               "after this many saved demonstrations request training once (trainer/request, model named after the "
               "dataset; 0: never, e.g. `pbd train --watch` asks)");
    recorder::declare_segmentation_params(d, {{"manual", "motion"}, "hand", "tracked frames"});
    d.read("depth", &VisionDemoCapture::depth_in_, "kinect/depth", pbd::QosSpec::large_frame(), "depth frames")
        .read("control", &VisionDemoCapture::control_in_, "recorder/control", pbd::QosSpec::event(),
              "start / stop / discard / save (as for demo_recorder)")
        .write("demos", &VisionDemoCapture::demos_out_, "demos/raw", pbd::QosSpec::latched(),
               "each saved demonstration (key: dataset, index; source \"vision\")")
        .write("request", &VisionDemoCapture::request_out_, "trainer/request", pbd::QosSpec::latched(),
               "the train request after train_after demonstrations");
  }

  void on_configure() override {
    const Params& p = params();
    if (p.camera_pose.size() != 6)
      throw std::invalid_argument("parameter `camera_pose`: needs 6 values [x, y, z, rx, ry, rz] (m, rad) from `pbd calibrate camera`, got " +
                                  std::to_string(p.camera_pose.size()));
    if (p.intrinsics.size() != 4)
      throw std::invalid_argument("intrinsics needs 4 values (fx, fy, cx, cy) [px], got " + std::to_string(p.intrinsics.size()));
    CaptureConfig c = default_capture_config();
    c.detector.intrinsics = {p.intrinsics[0], p.intrinsics[1], p.intrinsics[2], p.intrinsics[3]};
    c.detector.radius = p.ball_radius;
    c.camera_to_base = ur::pose_to_transform({p.camera_pose[0], p.camera_pose[1], p.camera_pose[2], p.camera_pose[3], p.camera_pose[4], p.camera_pose[5]});
    c.background_frames = static_cast<int>(p.background_frames);
    c.foreground_margin = p.foreground_margin;
    c.search_radius_px = static_cast<int>(p.search_radius_px);
    c.recorder = recorder::recorder_config(p, c.recorder);   // the segmentation; expected_rate_hz 30 kept
    cap_ = std::make_unique<VisionCapture>(c);   // throws std::invalid_argument naming the field
    log().info(p.calibration_residual > 0
                   ? "camera pose calibrated with a largest residual of " + std::to_string(p.calibration_residual * 1000) + " mm"
                   : std::string("camera pose given without a calibration residual"));
    depth_in_.on_sample([this](const pbd::msg::DepthFrame& f, const pbd::SampleInfo&) {
      if (!params().camera_id.empty() && f.camera_id() != params().camera_id) return;
      if (f.width() != static_cast<uint32_t>(safety::kDepthWidth) || f.height() != static_cast<uint32_t>(safety::kDepthHeight) ||
          f.depth().size() != static_cast<std::size_t>(safety::kDepthPixels)) {
        if (!warned_size_) log().warn("kinect/depth frame " + std::to_string(f.seq()) + " of camera " + f.camera_id() + " is " +
                                      std::to_string(f.width()) + "x" + std::to_string(f.height()) + " with " +
                                      std::to_string(f.depth().size()) + " values, not 640x480: ignored");
        warned_size_ = true;
        return;
      }
      safety::DepthImageView v{f.depth().data()};
      v.seq = f.seq();
      v.stamp_ns = f.stamp_ns();
      const bool was_ready = cap_->background_ready();
      const CaptureStep st = cap_->feed(v);
      if (!was_ready && cap_->background_ready()) log().info("background learned; tracking the ball");
      if (st.feed.started) log().info("recording " + cap_->recorder().current_dataset() + " demo " +
                                      std::to_string(cap_->recorder().current_index()));
      if (st.feed.finished) drain();
    });
    control_in_.on_sample([this](const pbd::msg::RecorderControl& m, const pbd::SampleInfo&) {
      recorder::Control ctl;
      ctl.action = static_cast<recorder::Action>(static_cast<int>(m.action()));
      ctl.dataset = m.dataset();
      ctl.demo_index = m.demo_index();
      const recorder::ControlResult res = cap_->control(ctl);
      (res.ok ? log().info(std::string(recorder::to_string(ctl.action)) + ": " + res.message)
              : log().warn(std::string(recorder::to_string(ctl.action)) + " refused: " + res.message));
      drain();
    });
  }

  void on_cleanup() override { cap_.reset(); }

private:
  void drain() {
    for (recorder::Outcome& o : cap_->take_outcomes()) {
      switch (o.kind) {
        case recorder::OutcomeKind::Saved: {
          const pbd::msg::Demonstration m = pbd::lab::to_msg(o.demo, false);
          const pbd::WriteResult w = demos_out_.write(m);
          log().info("demo " + std::to_string(o.index) + " of " + o.dataset + ": " + std::to_string(o.demo.length()) +
                     " samples (vision), published (" + pbd::to_string(w) + ")" +
                     (o.files.empty() ? std::string() : ", written to " + o.files[0]) +
                     (o.write_error.empty() ? std::string() : "; write error: " + o.write_error));
          if (++saved_ == params().train_after) request_training(o.dataset);
          break;
        }
        case recorder::OutcomeKind::Refused: log().warn(o.detail); break;
        case recorder::OutcomeKind::Accepted: log().info(o.detail.empty() ? "demo accepted, waiting for SAVE" : o.detail); break;
        case recorder::OutcomeKind::Discarded:
          log().info("demo " + std::to_string(o.index) + " of " + o.dataset + " discarded");
          if (o.was_saved) {
            pbd::msg::Demonstration m;
            m.schema_version(pbd::TopicTraits<pbd::msg::Demonstration>::schema_version);
            m.dataset(o.dataset);
            m.index(o.index);
            m.source("discarded");
            demos_out_.write(m);   // length 0: withdrawn
          }
          break;
      }
    }
  }

  void request_training(const std::string& dataset) {
    pbd::msg::TrainRequest r;
    r.schema_version(pbd::TopicTraits<pbd::msg::TrainRequest>::schema_version);
    r.request_id(ctx().name() + "-" + dataset + "-" + std::to_string(saved_));
    r.dataset(dataset);
    r.model_name(dataset);
    r.stamp_ns(clock().now_ns());
    request_out_.write(r);
    log().info(std::to_string(saved_) + " demonstrations captured: training requested (" + r.request_id() + ")");
  }

  pbd::Input<pbd::msg::DepthFrame> depth_in_;
  pbd::Input<pbd::msg::RecorderControl> control_in_;
  pbd::Output<pbd::msg::Demonstration> demos_out_;
  pbd::Output<pbd::msg::TrainRequest> request_out_;
  int64_t saved_ = 0;
  std::unique_ptr<VisionCapture> cap_;
  bool warned_size_ = false;
};

}  // namespace pbd::vision

PBD_REGISTER_COMPONENT(pbd::vision::VisionDemoCapture)
