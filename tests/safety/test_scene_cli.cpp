// `pbd scene` end to end (issue 10 item 2): a scene file -> a fakenect dump whose frames are exactly what
// pbd::scene renders for that file (read back with read_fakenect_dump), the camera pose for the monitor, and bad
// files refused with exit 1 naming the file, line and key. No DDS.
#include <pbd/scene/dump.hpp>
#include <pbd/scene/scene_file.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <vector>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {
int run(const std::string& cmd, std::string& out) {
  out.clear();
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
}  // namespace

TEST(SceneCli, WritesTheDumpTheLibraryRendersPrintsThePoseAndNamesBadKeys) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_scene_cli_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string file = std::string(PBD_SOURCE_DIR) + "/config/scenes/walk_in.yaml";
  std::string out;
  ASSERT_EQ(run(std::string(PBD_CLI) + " scene " + file + " -o " + (dir / "dump").string() + " --duration 0.2", out), 0) << out;
  const auto frames = pbd::scene::read_fakenect_dump((dir / "dump").string());
  ASSERT_EQ(frames.size(), 6u) << out;   // 0.2 s at 30 Hz
  const pbd::scene::SceneFile f = pbd::scene::load_scene_file(file);
  pbd::scene::Renderer r(f.scene.sensor);
  for (size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].depth, r.render(f.scene, k / f.rate_hz, f.seed, k + 1)) << "frame " << k;
    EXPECT_NEAR(frames[k].walltime, 1.0 + k / f.rate_hz, 1e-6);
  }
  ASSERT_EQ(run(std::string(PBD_CLI) + " scene " + file + " --camera-pose", out), 0) << out;
  EXPECT_EQ(out.rfind("camera_pose: [2.600000, 1.800000, 2.500000, ", 0), 0u) << out;
  std::ofstream(dir / "bad.yaml") << "seed: 1\ncamera: { eye: [1, 1, 1], target: [0, 0, 0] }\npeople:\n  - { path: [[1, 1, 0]], speed: -1 }\n";
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + (dir / "bad.yaml").string() + " -o " + (dir / "x").string(), out), 1);
  EXPECT_NE(out.find("bad.yaml:4: key `people[0].speed`: value -1 is below the minimum 0.01"), std::string::npos) << out;
  std::ofstream(dir / "bad2.yaml") << "seed: 1\ncamera: { eye: [1, 1, 1], target: [0, 0, 0] }\nroom: { mn: [0, 0, 0] }\n";
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + (dir / "bad2.yaml").string() + " -o " + (dir / "x").string(), out), 1);
  EXPECT_NE(out.find("bad2.yaml:3: key `room.mn`: unknown key (known: min, max)"), std::string::npos) << out;
  std::ofstream(dir / "bad3.yaml") << "seed: 1\n";
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + (dir / "bad3.yaml").string() + " --camera-pose", out), 1);
  EXPECT_NE(out.find("key `camera`: missing"), std::string::npos) << out;
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + file, out), 2) << out;   // no action: usage
  // the setup report: the corner table's shadow is far from the arm (exit 0); the pillar's reaches it (exit 3, warned)
  ASSERT_EQ(run(std::string(PBD_CLI) + " scene " + file + " --unobserved", out), 0) << out;
  EXPECT_NE(out.find("monitored_space: [-2.950, 2.950, -2.950, 2.950, 0.000, 2.950]"), std::string::npos) << out;
  EXPECT_EQ(out.find("WITHIN"), std::string::npos) << out;
  const std::string pillar = std::string(PBD_SOURCE_DIR) + "/config/scenes/pillar_walk_in.yaml";
  ASSERT_EQ(run(std::string(PBD_CLI) + " scene " + pillar + " --unobserved --robot-max-speed 0.25", out), 3) << out;
  EXPECT_NE(out.find("WITHIN the protective distance"), std::string::npos) << out;
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + pillar + " --unobserved --monitored-space 1,2,3", out), 2) << out;
  EXPECT_NE(out.find("--monitored-space needs 6 numbers"), std::string::npos) << out;
  EXPECT_EQ(run(std::string(PBD_CLI) + " scene " + pillar + " --unobserved --monitored-space 1,0,-1,1,0,2", out), 1) << out;
  EXPECT_NE(out.find("monitored_space.x_max"), std::string::npos) << out;
  fs::remove_all(dir);
}

#include <pbd/composition_loader.hpp>

// config/compositions/sim_lab_safety.yaml (what `tools/run config/compositions/sim_lab_safety.yaml` runs) loads and
// validates: the monitor in a process of its own, the camera rendering the example scene in lockstep, the executor
// requiring a safety status, and the monitor's camera_pose equal to the scene's camera (`pbd scene --camera-pose`).
TEST(SimLabSafety, TheCompositionHasTheMonitorInItsOwnProcessAndTheScenesCameraPose) {
  const pbd::Composition c = pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab_safety.yaml");
  const pbd::ComponentInstance* monitor = nullptr;
  const pbd::ComponentInstance* executor = nullptr;
  for (const auto& p : c.processes)
    for (const auto& i : p.components) {
      if (i.type == "safety_monitor") {
        monitor = &i;
        EXPECT_EQ(p.components.size(), 1u) << "the monitor shares its process";
        EXPECT_EQ(p.clock.kind, pbd::ClockKind::Topic);
      }
      if (i.type == "scene_camera") {
        EXPECT_EQ(p.clock.kind, pbd::ClockKind::Topic);
      }
      if (i.type == "ds_policy_executor") executor = &i;
    }
  ASSERT_NE(monitor, nullptr);
  ASSERT_NE(executor, nullptr);
  EXPECT_TRUE(std::get<bool>(executor->params.at("safety_required")));
  const auto pose = std::get<std::vector<double>>(monitor->params.at("camera_pose"));
  const auto want = pbd::scene::camera_pose(pbd::scene::load_scene_file(std::string(PBD_SOURCE_DIR) + "/config/scenes/walk_in.yaml").scene);
  ASSERT_EQ(pose.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(pose[i], want[i], 1e-5) << i;
}

#include "../common/host_test_util.hpp"

// The monitor's calibration is required: no camera_pose, or no / a zero calibration_residual, fails the configuration
// with the parameter named (Z_d is never silently 0). DDS domain 30.
TEST(SafetyMonitorComponent, RefusesAMissingCalibrationNamingTheParameter) {
  const std::vector<double> pose{2.6, 1.8, 2.5, -1.13, -2.09, 1.21};
  struct Case {
    std::map<std::string, pbd::ParamValue> params;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{{"calibration_residual", 0.01}}, "camera_pose"},
      {{{"camera_pose", pose}}, "calibration_residual"},
      {{{"camera_pose", pose}, {"calibration_residual", 0.0}}, "calibration_residual"},
      {{{"camera_pose", pose}, {"calibration_residual", 0.01}, {"monitored_space", std::vector<double>{-1, 1, -1}}}, "monitored_space"},
      {{{"camera_pose", pose}, {"calibration_residual", 0.01}, {"monitored_space", std::vector<double>{-1, 1, 1, -1, 0, 2}}},
       "monitored_space"},
  };
  for (const auto& k : cases) {
    pbd::Composition c = pbd::test::local_composition("monitor_config", 30);
    pbd::test::add_process(c, "safety", {pbd::test::component("safety_monitor", "monitor", k.params)}).on_component_error =
        pbd::ErrorPolicy::Stay;
    pbd::ProcessHost host(c, "safety", pbd::test::quiet_host_options());
    const pbd::StartReport r = host.start();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.str().find("parameter `" + k.expect + "`"), std::string::npos) << r.str();
    host.shutdown();
  }
}

// ---------------------------------------------------------------------------------------------------------------------
// The person scenarios of the recovery table (issue 10 item 6): sim_lab_perturb_safety.yaml's camera triggers exactly
// the scene's people that the schedule's person entries name, and the scene_camera starts a person on the injector's
// PERSON event of its name (not before, not on another name). DDS domain 36.
#include <pbd/msg/Execution.h>
#include <pbd/perturb/schedule.hpp>
#include <pbd/scene/scene.hpp>

#include <chrono>
#include <mutex>
#include <thread>

TEST(SimLabPerturbSafety, TheCameraTriggersThePeopleTheScheduleNames) {
  const pbd::Composition c =
      pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab_perturb_safety.yaml");
  const pbd::ComponentInstance *camera = nullptr, *monitor = nullptr, *executor = nullptr, *injector = nullptr;
  for (const auto& p : c.processes)
    for (const auto& i : p.components) {
      if (i.type == "scene_camera") camera = &i;
      if (i.type == "safety_monitor") {
        monitor = &i;
        EXPECT_EQ(p.components.size(), 1u) << "the monitor shares its process";
      }
      if (i.type == "ds_policy_executor") executor = &i;
      if (i.type == "perturbation_injector") injector = &i;
    }
  ASSERT_TRUE(camera && monitor && executor && injector);
  EXPECT_TRUE(std::get<bool>(executor->params.at("safety_required")));
  const auto file = pbd::scene::load_scene_file(std::string(PBD_SOURCE_DIR) + "/" +
                                                std::get<std::string>(camera->params.at("scene")));
  const auto triggers = std::get<std::vector<std::string>>(camera->params.at("person_triggers"));
  ASSERT_EQ(triggers.size(), file.scene.people.size());
  const auto sched = pbd::perturb::load_schedule(std::string(PBD_SOURCE_DIR) + "/config/perturbations/recovery_person.yaml");
  std::vector<std::string> names;
  for (const auto& e : sched.events)
    if (e.kind == pbd::perturb::Kind::Person) names.push_back(e.name);
  EXPECT_EQ(names, triggers);
  for (const auto& p : file.scene.people) EXPECT_GT(p.path.front()[0], file.scene.room.max[0]) << "waits outside the room";
  const auto pose = std::get<std::vector<double>>(monitor->params.at("camera_pose"));
  const auto want = pbd::scene::camera_pose(file.scene);
  ASSERT_EQ(pose.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(pose[i], want[i], 1e-5) << i;
}

namespace {
class PersonTriggerProbe : public pbd::Component {
public:
  static void declare(pbd::Declare<PersonTriggerProbe>& d) {
    d.type("test_person_trigger_probe", "Collects kinect/depth frames and sends PERSON perturbations (scene_camera test)")
        .read("depth", &PersonTriggerProbe::in_, "kinect/depth", pbd::QosSpec::large_frame(), "frames")
        .write("events", &PersonTriggerProbe::out_, "perturbation/events", pbd::QosSpec::event(), "PERSON entries");
  }
  void on_configure() override {
    in_.on_sample([this](const pbd::msg::DepthFrame& f, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      frames.push_back({f.seq(), f.depth()});
    });
  }
  void person(const std::string& name) {
    pbd::msg::Perturbation m;
    m.robot_id("ur10");
    m.kind(pbd::msg::PERTURB_PERSON);
    m.name(name);
    out_.write(m);
  }
  std::mutex mu;
  std::vector<std::pair<uint64_t, std::vector<uint16_t>>> frames;

private:
  pbd::Input<pbd::msg::DepthFrame> in_;
  pbd::Output<pbd::msg::Perturbation> out_;
};
}  // namespace
PBD_REGISTER_COMPONENT(PersonTriggerProbe)

TEST(SceneCamera, APersonWaitsForThePerturbationOfItsNameThenWalks) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_person_trigger_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string scene = (dir / "s.yaml").string();
  std::ofstream(scene) << "seed: 3\nrate_hz: 30\nduration_s: 10\n"
                          "room: { min: [-3, -3, 0], max: [3, 3, 3] }\n"
                          "camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }\n"
                          "robot: { model: ur10, q: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0] }\n"
                          "people:\n"
                          "  - { path: [[1.5, -1.0, 0], [0.5, 1.0, 0]], speed: 1.5, start_time: 0.0 }\n";
  pbd::Composition c = pbd::test::local_composition("person_trigger", 36);
  pbd::test::add_process(c, "p", {pbd::test::component("scene_camera", "camera",
                                                       {{"scene", scene}, {"joints", std::string("scene")},
                                                        {"person_triggers", std::vector<std::string>{"go"}}}),
                                  pbd::test::component("test_person_trigger_probe", "probe")});
  pbd::ProcessHost host(c, "p", pbd::test::quiet_host_options());
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<PersonTriggerProbe*>(host.component("probe"));
  ASSERT_NE(probe, nullptr);
  auto frames_now = [&] {
    std::lock_guard<std::mutex> l(probe->mu);
    return probe->frames.size();
  };
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);   // a hang guard only
  while (frames_now() < 10 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  probe->person("another");   // not this person's name: nothing changes
  const size_t n0 = frames_now();
  while (frames_now() < n0 + 10 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  uint64_t before_go = 0;
  {
    std::lock_guard<std::mutex> l(probe->mu);
    before_go = probe->frames.back().first;
  }
  probe->person("go");
  const size_t n1 = frames_now();
  while (frames_now() < n1 + 15 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::vector<std::pair<uint64_t, std::vector<uint16_t>>> got;
  {
    std::lock_guard<std::mutex> l(probe->mu);
    got = probe->frames;
  }
  host.shutdown();   // destroys the probe

  // the reference: the person never triggered, at its first point (the renderer is deterministic per seed and frame)
  auto file = pbd::scene::load_scene_file(scene);
  file.scene.people[0].start_time = 1e9;
  pbd::scene::Renderer r(file.scene.sensor);
  ASSERT_GE(got.size(), 30u);
  uint64_t first_moved = 0;
  for (const auto& [seq, px] : got) {
    const auto ref = r.render(file.scene, 0.0, file.seed, seq);
    const bool same = ref == px;
    if (seq <= before_go) {
      EXPECT_TRUE(same) << "frame " << seq << ": the person moved before its trigger";
    }
    if (!same && first_moved == 0) first_moved = seq;
  }
  EXPECT_GT(first_moved, before_go) << "the person never walked after 'go'";
  fs::remove_all(dir);
}
