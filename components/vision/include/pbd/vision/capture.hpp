// pbd::vision — vision-based demonstration capture (no DDS): a hand-held ball tracked in depth frames,
// segmented into demonstrations exactly as the demo recorder segments the robot's TCP.
//
//   VisionCapture cap(config);              // throws std::invalid_argument naming a bad field
//   cap.feed(frame);                        // every kinect/depth frame: never throws
//   cap.control({recorder::Action::Start}); // recorder/control, as for demo_recorder
//   for (auto& o : cap.take_outcomes()) ... // publish o.demo on demos/raw when o.kind == Saved
//
// Per frame: the first background_frames frames (the workcell without the hand) are averaged into a
// background depth per pixel; after that a pixel is foreground when it is nearer than its background by
// foreground_margin + 3 sigma of the depth noise (no background reading: foreground). The ball
// (SphereDetector, radius = the ball's) is searched among foreground seeds, first within search_radius_px of
// the last detection, then in the whole frame. Its centre is mapped to the base frame with camera_to_base
// (the calibration's extrinsic) and fed to a recorder::DemoRecorder as a TCP position (orientation 0, "in
// freedrive"), so segmentation (manual by control, or motion onset / stillness), refusals (too short, gap:
// the ball lost for longer than max_gap_s, return move) and the dataset files are the demo recorder's. A
// saved demonstration has source "vision", frame "base", no joints and no orientations.
#pragma once

#include <pbd/recorder/demo_recorder.hpp>
#include <pbd/vision/sphere_detector.hpp>

#include <cstdint>
#include <vector>

namespace pbd::vision {

struct CaptureConfig {
  SphereDetectorConfig detector{};          ///< radius: the hand-held ball's [m]
  ur::Transform camera_to_base{};           ///< x_base = R x_camera + p (pbd calibrate camera)
  int background_frames = 10;               ///< frames averaged into the background, 1..1000
  double foreground_margin = 0.05;          ///< [m], >= 0
  int search_radius_px = 60;                ///< tracking window around the last detection [px], >= 0 (0: whole frame)
  recorder::RecorderConfig recorder{};      ///< dataset, dataset_dir, segmentation and its thresholds
};
/// A CaptureConfig with the defaults that suit 30 Hz tracking of a hand (motion segmentation, gaps of a
/// few lost frames allowed, speed thresholds above the tracking noise).
CaptureConfig default_capture_config();
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const CaptureConfig& config);

/// What one frame gave.
struct CaptureStep {
  bool background = false;        ///< the frame went into the background
  bool found = false;             ///< the ball was found
  Vec3 position{};                ///< its centre in the base frame [m] (found)
  SphereDetection detection;      ///< in the camera frame
  recorder::FeedResult feed;      ///< what the recorder did with it (found)
};

class VisionCapture {
 public:
  explicit VisionCapture(const CaptureConfig& config);
  const CaptureConfig& config() const noexcept { return cfg_; }

  /// One depth frame (stamp_ns: its time on the composition's clock [ns]). Never throws.
  CaptureStep feed(const safety::DepthImageView& frame) noexcept;
  /// recorder/control. Never throws.
  recorder::ControlResult control(const recorder::Control& control) noexcept { return rec_.control(control); }
  /// The outcomes since the last call (Saved demonstrations already carry source "vision", no joints).
  std::vector<recorder::Outcome> take_outcomes();

  bool background_ready() const noexcept { return bg_frames_ >= cfg_.background_frames; }
  bool recording() const { return rec_.recording(); }
  const recorder::DemoRecorder& recorder() const noexcept { return rec_; }
  std::uint64_t frames() const noexcept { return frames_; }
  std::uint64_t detections() const noexcept { return detections_; }
  /// The foreground mask of the last frame (1 foreground).
  const std::vector<std::uint8_t>& mask() const noexcept { return mask_; }

 private:
  CaptureConfig cfg_;
  recorder::RecorderConfig rec_cfg_;
  SphereDetector detector_;
  recorder::DemoRecorder rec_;
  std::vector<float> bg_sum_;
  std::vector<std::uint16_t> bg_n_;
  std::vector<float> bg_;
  std::vector<std::uint8_t> mask_;
  int bg_frames_ = 0;
  bool have_last_ = false;
  double last_u_ = 0, last_v_ = 0;
  std::int64_t t0_ns_ = 0;
  bool have_t0_ = false;
  std::uint64_t frames_ = 0, detections_ = 0;
};

}  // namespace pbd::vision
