// The `scene_camera` component (simulated lab): a thin DDS adapter over pbd::scene. It renders the scene of a YAML
// scene file (pbd/scene/scene_file.hpp) at rate_hz in a fixed-rate loop on the process clock — under `clock: topic`
// every frame is stepped with the simulator's time, in lockstep — with the arm drawn at the latest joint positions
// (robot/state, or sim/ground_truth) and the people walking as the file says (scene time 0 = one period before the
// first frame, i.e. the activation; device_timestamp = scene time at 10 MHz). It publishes
// kinect/depth exactly as kinect_camera does (raw 11-bit disparity, seq +1 per frame, stamp_ns = the process clock,
// the sensor's intrinsics), so a safety monitor cannot tell them apart. The ground truth (person positions,
// distances) is the same scene file evaluated at the frame's scene time (pbd::scene::person_capsules).
#include <pbd/component.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Sensing.h>
#include <pbd/msg/Simulation.h>
#include <pbd/scene/scene_file.hpp>
#include <pbd/topic_traits.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>

namespace pbd::scene {

struct SceneCameraParams {
  std::string scene;                    // the YAML scene file (required)
  std::string robot_id = "ur10";        // robot drawn (key of robot/state, sim/ground_truth)
  std::string joints = "robot_state";   // where the arm's joint positions come from
  double rate_hz = 0;                   // frames per second [Hz] (0: the scene file's rate_hz)
  std::string camera_id;                // DepthFrame.camera_id (empty: the scene file's)
  double stop_after_s = 0;              // stop publishing after this much scene time (a frozen camera) [s] (0: never)
  double pause_at_s = 0;                // publish nothing from this scene time ... [s] (0: never)
  double pause_s = 0;                   // ... for this long (a paused camera; seq then continues) [s]
  std::vector<std::string> person_triggers;   // per person of the scene: "" = its start_time is scene time, else the
                                              // name of a perturbation/events PERSON entry: start_time counts from it
};

class SceneCamera : public pbd::ComponentWith<SceneCameraParams> {
public:
  static void declare(pbd::Declare<SceneCamera>& d) {
    d.type("scene_camera", "Renders a synthetic Kinect scene (pbd scene file: room, arm at the current joints, walking "
                           "people, sensor noise) on kinect/depth at 30 Hz on the process clock (lockstep in the sim lab)")
        .param("scene", &Params::scene, "the YAML scene file (see components/scene/README.md)")
        .param("robot_id", &Params::robot_id, "robot drawn (key of robot/state and sim/ground_truth)")
        .choice("joints", &Params::joints, {"robot_state", "ground_truth", "scene"},
                "the arm's joint positions: robot/state (the bridge), sim/ground_truth (the simulator), or the file's robot.q")
        .param("rate_hz", &Params::rate_hz, "Hz", 0.0, 100.0, "frames per second (0: the scene file's rate_hz)")
        .param("camera_id", &Params::camera_id, "DepthFrame.camera_id (empty: the scene file's camera_id)")
        .param("stop_after_s", &Params::stop_after_s, "s", 0.0, 86400.0,
               "stop publishing after this much scene time, as a frozen camera would (0: never)")
        .param("pause_at_s", &Params::pause_at_s, "s", 0.0, 86400.0,
               "publish nothing from this scene time (a paused camera; 0: never) ...")
        .param("pause_s", &Params::pause_s, "s", 0.0, 86400.0, "... for this long; frames then continue")
        .param("person_triggers", &Params::person_triggers,
               "per person of the scene: empty = walks at its start_time; a name = waits at its first point until a "
               "PERSON perturbation of that name (perturbation/events), its start_time then counts from the receipt")
        .read("state", &SceneCamera::state_in_, "robot/state", pbd::QosSpec::state_stream(), "joint positions of the arm")
        .inline_delivery()
        .read("ground_truth", &SceneCamera::truth_in_, "sim/ground_truth", pbd::QosSpec::state_stream(),
              "exact joint positions of the simulated arm (joints: ground_truth)")
        .inline_delivery()
        .read("perturbations", &SceneCamera::perturb_in_, "perturbation/events", pbd::QosSpec::event(),
              "PERSON entries of a perturbation injector: start the person named in person_triggers")
        .write("depth", &SceneCamera::depth_out_, "kinect/depth", pbd::QosSpec::large_frame(),
               "the rendered frames (raw 11-bit disparity, as kinect_camera)");
  }

  void on_configure() override {
    if (params().scene.empty()) throw std::invalid_argument("parameter `scene`: a scene file is required");
    file_ = load_scene_file(params().scene);   // throws naming file, line and key
    renderer_ = std::make_unique<Renderer>(file_.scene.sensor);
    rate_hz_ = params().rate_hz > 0 ? params().rate_hz : file_.rate_hz;
    const auto& sn = file_.scene.sensor;
    frame_.schema_version(pbd::TopicTraits<pbd::msg::DepthFrame>::schema_version);
    frame_.camera_id(params().camera_id.empty() ? file_.camera_id : params().camera_id);
    frame_.width(static_cast<uint32_t>(sn.width));
    frame_.height(static_cast<uint32_t>(sn.height));
    frame_.frame("kinect_depth");
    frame_.intrinsics().fx(sn.intrinsics.fx);
    frame_.intrinsics().fy(sn.intrinsics.fy);
    frame_.intrinsics().cx(sn.intrinsics.cx);
    frame_.intrinsics().cy(sn.intrinsics.cy);
    frame_.depth().resize(static_cast<size_t>(sn.width * sn.height));
    q_ = file_.scene.robot.q;
    auto take = [this](const auto& q) {
      std::lock_guard<std::mutex> l(mu_);
      for (int i = 0; i < 6; ++i) q_[i] = q[i];
    };
    if (params().joints == "robot_state")
      state_in_.on_sample([this, take](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
        if (s.robot_id() == params().robot_id) take(s.q());
      });
    if (params().joints == "ground_truth")
      truth_in_.on_sample([this, take](const pbd::msg::SimGroundTruth& s, const pbd::SampleInfo&) {
        if (s.robot_id() == params().robot_id) take(s.q());
      });
    const auto& trig = params().person_triggers;
    if (trig.size() > file_.scene.people.size())
      throw std::invalid_argument("person_triggers has " + std::to_string(trig.size()) + " entries, the scene " +
                                  params().scene + " " + std::to_string(file_.scene.people.size()) + " people");
    offsets_.clear();
    for (size_t i = 0; i < trig.size(); ++i) {
      offsets_.push_back(file_.scene.people[i].start_time);
      if (!trig[i].empty()) file_.scene.people[i].start_time = 1e9;   // waits at its first point until triggered
    }
    perturb_in_.on_sample([this](const pbd::msg::Perturbation& e, const pbd::SampleInfo&) {
      if (e.kind() != pbd::msg::PERTURB_PERSON) return;
      if (!e.robot_id().empty() && e.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      for (size_t i = 0; i < params().person_triggers.size(); ++i)
        if (params().person_triggers[i] == e.name()) pending_.push_back(i);
    });
    log().info("scene " + params().scene + ": " + std::to_string(file_.scene.people.size()) + " people, " +
               std::to_string(rate_hz_) + " Hz");
  }

  void on_activate() override {
    t0_ns_ = -1;   // set at the first frame: under a topic clock the time is known once the loop runs
    stopped_ = false;
    loop_ = ctx().loop(std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / rate_hz_))), [this] { tick(); });
  }
  void on_deactivate() override {
    ctx().cancel(loop_);
    report_ground_truth();
  }

private:
  void tick() {
    const int64_t now = clock().now_ns();
    const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / rate_hz_));
    if (t0_ns_ < 0) t0_ns_ = now - period_ns;   // scene time 0 = one period before the first frame (the activation)
    const double t = (now - t0_ns_) * 1e-9;
    if (params().stop_after_s > 0 && t > params().stop_after_s) {
      if (!stopped_) log().warn("stop_after_s " + std::to_string(params().stop_after_s) + " s reached: no more frames");
      stopped_ = true;
      return;
    }
    if (params().pause_at_s > 0 && t >= params().pause_at_s && t < params().pause_at_s + params().pause_s) {
      if (!paused_) log().warn("paused for " + std::to_string(params().pause_s) + " s: no frames");
      paused_ = true;
      return;
    }
    paused_ = false;
    {
      std::lock_guard<std::mutex> l(mu_);
      file_.scene.robot.q = q_;
      for (size_t i : pending_) {   // triggered: the walk starts start_time after this frame's scene time
        file_.scene.people[i].start_time = t + offsets_[i];
        log().info("person " + std::to_string(i) + " triggered by '" + params().person_triggers[i] + "' at scene time " +
                   std::to_string(t) + " s");
      }
      pending_.clear();
    }
    track_ground_truth(t);
    if (t >= next_log_s_) {   // a low-rate clock line: what scene time a log line happened at
      next_log_s_ += 10.0;
      log().info("scene time " + std::to_string(static_cast<int>(t)) + " s, frame " + std::to_string(seq_ + 1));
    }
    ++seq_;
    renderer_->render(file_.scene, t, file_.seed, seq_, frame_.depth().data());
    frame_.seq(seq_);
    frame_.stamp_ns(now);
    frame_.device_timestamp(static_cast<uint32_t>(static_cast<uint64_t>(std::llround(t * 1e7)) & 0xffffffffu));   // scene time on a 10 MHz device clock
    depth_out_.write(frame_);
  }

  // Ground truth of the triggered people (a log line at deactivation, to check a monitor's distance against): the
  // smallest distance between the person's capsules and the arm's link capsules at the drawn joints, and when.
  void track_ground_truth(double t) {
    if (best_.size() != offsets_.size()) best_.assign(offsets_.size(), {INFINITY, 0.0});
    const ur::Arm& arm = ur::arm(file_.scene.robot.model);
    const auto links = ur::link_capsules(arm, file_.scene.robot.q);
    for (size_t i = 0; i < offsets_.size(); ++i) {
      if (params().person_triggers[i].empty() || file_.scene.people[i].start_time > t) continue;
      for (const auto& pc : person_capsules(file_.scene.people[i], t))
        for (const auto& ac : links) {
          const double d = ur::distance_between_capsules(pc, ac);
          if (d < best_[i].first) best_[i] = {d, t};
        }
    }
  }
  void report_ground_truth() {
    for (size_t i = 0; i < best_.size(); ++i) {
      if (!std::isfinite(best_[i].first)) continue;
      char b[200];
      std::snprintf(b, sizeof b, "person %zu ('%s'): smallest true separation from the arm %.3f m at scene time %.2f s",
                    i, params().person_triggers[i].c_str(), best_[i].first, best_[i].second);
      log().warn(b);   // warn: shown by `pbd recovery` (its hosts log warnings and above)
    }
  }

  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::SimGroundTruth> truth_in_;
  pbd::Input<pbd::msg::Perturbation> perturb_in_;
  pbd::Output<pbd::msg::DepthFrame> depth_out_;
  std::vector<double> offsets_;   // the file's start_time of each triggered person [s]
  std::vector<size_t> pending_;   // people triggered since the last frame
  std::vector<std::pair<double, double>> best_;   // per triggered person: smallest true separation [m], when [s]
  SceneFile file_;
  std::unique_ptr<Renderer> renderer_;
  double rate_hz_ = 30;
  pbd::msg::DepthFrame frame_;   // reused: no allocation per frame
  std::mutex mu_;
  ur::Vec6 q_{};
  int64_t t0_ns_ = 0;
  uint64_t seq_ = 0;
  bool stopped_ = false;
  bool paused_ = false;
  double next_log_s_ = 0;
  pbd::TimerId loop_ = 0;
};

}  // namespace pbd::scene

PBD_REGISTER_COMPONENT(pbd::scene::SceneCamera)
