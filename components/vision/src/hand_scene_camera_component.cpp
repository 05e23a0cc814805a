// The `hand_scene_camera` component: a synthetic Kinect (pbd::scene) watching a person draw a shape with a
// hand-held ball (pbd::vision::HandDrawing) → kinect/depth at rate_hz on the composition's clock. Scene time is
// the frame index / rate_hz, so the frames are the same on a loaded machine; stamp_ns is the clock's time of the
// frame. The demo source of config/compositions/vision_demo.yaml (the ground truth of the vision capture).
#include <pbd/component.hpp>
#include <pbd/msg/Sensing.h>
#include <pbd/topic_traits.hpp>
#include <pbd/vision/hand_scene.hpp>

#include <cmath>
#include <memory>

namespace pbd::vision {

struct HandSceneCameraParams {
  std::string camera_id = "kinect";
  double rate_hz = 30.0;
  int64_t takes = 3;
  double draw_s = 2.0;
  double noise_coefficient = 1.4e-3;
  int64_t seed = 1;
  bool loop = false;
};

class HandSceneCamera : public pbd::ComponentWith<HandSceneCameraParams> {
public:
  static void declare(pbd::Declare<HandSceneCamera>& d) {
    d.type("hand_scene_camera", "A synthetic Kinect watching a person draw a shape with a hand-held ball (pbd::scene): "
                                "kinect/depth at rate_hz; the ground truth of the vision demo capture")
        .param("camera_id", &Params::camera_id, "the frames' camera_id key")
        .param("rate_hz", &Params::rate_hz, "Hz", 1.0, 60.0, "frames per second (scene time = frame / rate_hz)")
        .param("takes", &Params::takes, "1", 1.0, 20.0, "demonstrations drawn")
        .param("draw_s", &Params::draw_s, "s", 0.5, 10.0, "duration of one drawing")
        .param("noise_coefficient", &Params::noise_coefficient, "1/m", 0.0, 0.01, "depth noise sigma = this * z^2")
        .param("seed", &Params::seed, "1", 0.0, std::nullopt, "seed of the noise")
        .param("loop", &Params::loop, "start again after the last take (false: the empty scene from then on)")
        .write("depth", &HandSceneCamera::out_, "kinect/depth", pbd::QosSpec::large_frame(), "the rendered depth frames");
  }

  void on_configure() override {
    const Params& p = params();
    drawing_.takes = static_cast<int>(p.takes);
    drawing_.draw_s = p.draw_s;
    scene_ = hand_scene(drawing_, p.noise_coefficient);
    renderer_ = std::make_unique<scene::Renderer>(scene_.sensor);
    frame_.schema_version(pbd::TopicTraits<pbd::msg::DepthFrame>::schema_version);
    frame_.camera_id(p.camera_id);
    frame_.frame("kinect_depth");
    frame_.width(static_cast<uint32_t>(safety::kDepthWidth));
    frame_.height(static_cast<uint32_t>(safety::kDepthHeight));
    const safety::Intrinsics& k = scene_.sensor.intrinsics;
    frame_.intrinsics().fx(k.fx);
    frame_.intrinsics().fy(k.fy);
    frame_.intrinsics().cx(k.cx);
    frame_.intrinsics().cy(k.cy);
    frame_.depth().resize(static_cast<std::size_t>(safety::kDepthPixels));
    log().info("drawing " + std::to_string(p.takes) + " takes in " + std::to_string(hand_duration(drawing_)) + " s of scene time");
  }

  void on_activate() override {
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / params().rate_hz)));
    timer_ = ctx().every(period, [this] { tick(); });
  }
  void on_deactivate() override {
    ctx().cancel(timer_);
    timer_ = 0;
  }

private:
  void tick() {
    double t = static_cast<double>(seq_) / params().rate_hz;
    if (params().loop) t = std::fmod(t, hand_duration(drawing_));
    place_hand(scene_, drawing_, t);
    renderer_->render(scene_, t, static_cast<uint64_t>(params().seed), seq_, frame_.depth().data());
    frame_.seq(seq_);
    frame_.stamp_ns(clock().now_ns());
    frame_.device_timestamp(static_cast<uint32_t>(seq_));
    out_.write(frame_);
    ++seq_;
  }

  pbd::Output<pbd::msg::DepthFrame> out_;
  HandDrawing drawing_;
  scene::Scene scene_;
  std::unique_ptr<scene::Renderer> renderer_;
  pbd::msg::DepthFrame frame_;
  uint64_t seq_ = 0;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::vision

PBD_REGISTER_COMPONENT(pbd::vision::HandSceneCamera)
