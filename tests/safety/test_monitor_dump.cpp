// The safety_monitor's `background_dump` (issue 10): `pbd scene FILE --background -o DIR` writes the empty workcell
// (no people, the arm out of view); a monitor configured with that folder is ready at activation — it never reports
// "learning the background", although background_frames is set so high that learning from frames would take
// minutes — and with the arm in view and a person walking in (a scene_camera rendering the same file) it is Clear
// before the person comes and stops for them. A dump of the same file with the arm in view (`pbd scene -o`) fails
// the configuration naming the file. DDS domain 31.
#include "../common/host_test_util.hpp"

#include <pbd/component.hpp>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Sensing.h>
#include <pbd/runtime.hpp>
#include <pbd/scene/dump.hpp>
#include <pbd/scene/scene_file.hpp>
#include <pbd/topic_traits.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

struct ArmAtRestParams {
  std::vector<double> q{0, -1.5708, 1.5708, -1.5708, -1.5708, 0};
};

/// robot/state of an arm at rest at `q` (100 Hz) and a record of safety/status.
class ArmAtRest : public pbd::ComponentWith<ArmAtRestParams> {
public:
  static void declare(pbd::Declare<ArmAtRest>& d) {
    d.type("test_arm_at_rest", "Test: robot/state of an arm at rest, safety/status recorded")
        .param("q", &Params::q, "rad", -7.0, 7.0, "joint positions")
        .read("status", &ArmAtRest::status_in_, "safety/status", pbd::QosSpec::state_stream(), "the monitor's status")
        .write("state", &ArmAtRest::state_out_, "robot/state", pbd::QosSpec::state_stream(), "the arm at rest");
  }
  void on_configure() override {
    status_in_.on_sample([this](const pbd::msg::SafetyStatus& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      statuses.push_back({clock().now_s(), static_cast<int>(s.zone()), s.min_distance(), s.sensor_ok(), s.reason()});
    });
  }
  void on_activate() override {
    loop_ = ctx().loop(10ms, [this] {
      pbd::msg::RobotState s;
      s.schema_version(pbd::TopicTraits<pbd::msg::RobotState>::schema_version);
      s.robot_id("ur10");
      s.stamp_ns(clock().now_ns());
      for (int i = 0; i < 6; ++i) s.q()[i] = params().q[i];
      state_out_.write(s);
    });
  }
  void on_deactivate() override { ctx().cancel(loop_); }

  struct Status {
    double t;
    int zone;
    double distance;
    bool ok;
    std::string reason;
  };
  std::mutex mu;
  std::vector<Status> statuses;

private:
  pbd::Input<pbd::msg::SafetyStatus> status_in_;
  pbd::Output<pbd::msg::RobotState> state_out_;
  pbd::TimerId loop_ = 0;
};

int run(const std::string& cmd, std::string& out) {
  out.clear();
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// A person outside the room until 1.5 s, then in to 0.7 m beside the arm's base and standing there.
const char* kScene = R"(seed: 5
rate_hz: 30
duration_s: 1
room: { min: [-3, -3, 0], max: [3, 3, 3] }
boxes:
  - { min: [-1.5, 1.8, 0], max: [-0.7, 2.6, 0.9] }
camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }
sensor: { max_range: 8 }
robot: { q: [0.3, -1.9, 1.6, -1.3, -1.5708, 0] }
people:
  - { path: [[3.4, -0.4, 0], [0.9, -0.4, 0]], speed: 1.5, start_time: 1.5 }
)";

}  // namespace

PBD_REGISTER_COMPONENT(ArmAtRest)

TEST(SafetyMonitorComponent, LearnsItsBackgroundFromAnEmptyRoomDumpAndRefusesOneWithTheArm) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_monitor_dump_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{dir};   // in every case, a failed assertion too
  const std::string scene = (dir / "cell.yaml").string();
  std::ofstream(scene) << kScene;
  std::string out;
  ASSERT_EQ(run(std::string(PBD_CLI) + " scene " + scene + " --background -o " + (dir / "empty").string() + " --duration 0.3", out), 0) << out;
  EXPECT_NE(out.find("no people, no arm"), std::string::npos) << out;
  ASSERT_EQ(run(std::string(PBD_CLI) + " scene " + scene + " -o " + (dir / "with_arm").string() + " --duration 0.1", out), 0) << out;
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + scene + " --background", out), 2) << out;   // --background writes a dump

  const pbd::scene::SceneFile f = pbd::scene::load_scene_file(scene);
  const pbd::ur::Vec6 cam = pbd::scene::camera_pose(f.scene);
  auto monitor = [&](const std::string& dump) {
    return pbd::test::component("safety_monitor", "monitor",
        {{"camera_pose", std::vector<double>(cam.begin(), cam.end())}, {"calibration_residual", 0.01}, {"max_range", 8.0},
         {"background_dump", dump}, {"background_frames", int64_t{9000}}, {"dwell_s", 0.2}, {"processing_deadline_s", 2.0},
         {"robot_state_max_age_s", 1.0}, {"frame_period_s", 1.0 / 15}, {"max_missed_periods", 30.0}});   // 2 s: not a staleness test (wall clock, loaded machine)
  };
  {   // the arm in the dump: configuration fails naming the first frame
    pbd::Composition c = pbd::test::local_composition("monitor_dump_bad", 31);
    pbd::test::add_process(c, "safety", {monitor((dir / "with_arm").string())}).on_component_error = pbd::ErrorPolicy::Stay;
    pbd::ProcessHost host(c, "safety", pbd::test::quiet_host_options());
    const pbd::StartReport r = host.start();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.str().find((dir / "with_arm" / pbd::scene::depth_file_name(1.0, 0)).string()), std::string::npos) << r.str();
    EXPECT_NE(r.str().find("shows the robot"), std::string::npos) << r.str();
    host.shutdown();
  }
  const std::vector<double> q(f.scene.robot.q.begin(), f.scene.robot.q.end());
  pbd::Composition c = pbd::test::local_composition("monitor_dump", 31);
  pbd::test::add_process(c, "cell", {
      pbd::test::component("test_arm_at_rest", "arm", {{"q", q}}),
      pbd::test::component("scene_camera", "camera", {{"scene", scene}, {"joints", std::string("scene")}, {"rate_hz", 15.0}}),
      monitor((dir / "empty").string())});
  pbd::ProcessHost host(c, "cell", pbd::test::quiet_host_options());
  const pbd::StartReport r = host.start();
  ASSERT_TRUE(r.ok) << r.str();
  auto* arm = dynamic_cast<ArmAtRest*>(host.component("arm"));
  ASSERT_NE(arm, nullptr);
  auto statuses = [&] {
    std::lock_guard<std::mutex> l(arm->mu);
    return arm->statuses;
  };
  // Clear before the person comes (the arm alone in view), then Stop or Slow with the person near
  ASSERT_TRUE(pbd::test::eventually([&] {
    for (const auto& s : statuses()) if (s.zone == 0) return true;
    return false;
  }, 20s)) << (statuses().empty() ? std::string("no status") : statuses().back().reason);
  ASSERT_TRUE(pbd::test::eventually([&] {
    const auto v = statuses();
    bool clear = false;
    for (const auto& s : v) {
      if (s.zone == 0) clear = true;
      if (clear && s.zone == 2 && s.ok) return true;
    }
    return false;
  }, 20s)) << statuses().back().reason;
  host.shutdown();
  double first_clear = -1, stop = -1, stop_distance = 0;
  int learning = 0;
  for (const auto& s : statuses()) {
    if (s.reason.find("learning the background") != std::string::npos) ++learning;
    if (s.zone == 0 && first_clear < 0) first_clear = s.t;
    if (s.zone == 2 && s.ok && first_clear >= 0 && stop < 0) {
      stop = s.t;
      stop_distance = s.distance;
    }
  }
  std::printf("background from the dump: Clear %.2f s after the first status, Stop %.2f s later at %.2f m\n",
              first_clear - statuses().front().t, stop - first_clear, stop_distance);
  EXPECT_EQ(learning, 0) << "the dump did not win over background_frames";
  EXPECT_LT(stop_distance, 1.6);
}
