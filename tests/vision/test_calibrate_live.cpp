// `pbd calibrate camera --live` end to end (the built pbd, DDS domain 59): the test publishes kinect/depth (frames
// rendered at 8 known poses) and robot/state (those poses) and plays the operator on the command's stdin: Enter per
// pose, one Enter while the arm moves (refused: the pose is not taken), then q. The extrinsic is recovered and
// written with the residual, and the frames + poses saved for --from. (The command has readers only: nothing is
// commanded.)
#include "vision_fixture.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/msg/Robot.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/msg/Sensing.h>
#include <pbd/msg/SensingPubSubTypes.h>
#include <pbd/runtime.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <poll.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using namespace pbd;
using namespace pbd::vision;
using namespace pbd::vision::test;
namespace fdds = eprosima::fastdds::dds;
namespace fs = std::filesystem;

namespace {

/// The command with pipes on stdin and stdout (stderr joined).
struct Child {
  pid_t pid = -1;
  int in = -1, out = -1;
  std::string seen;
  Child(const std::vector<std::string>& argv) {
    int a[2], b[2];
    if (pipe(a) != 0 || pipe(b) != 0) return;
    pid = fork();
    if (pid == 0) {
      dup2(a[0], 0);
      dup2(b[1], 1);
      dup2(b[1], 2);
      close(a[1]);
      close(b[0]);
      std::vector<char*> args;
      for (const auto& s : argv) args.push_back(const_cast<char*>(s.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    close(a[0]);
    close(b[1]);
    in = a[1];
    out = b[0];
  }
  void send(const std::string& s) { (void)!write(in, s.data(), s.size()); }
  /// Reads until `what` appears after `from` (true) or `timeout` passes.
  bool wait_for(const std::string& what, std::size_t& from, double timeout = 20) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
    for (;;) {
      const std::size_t at = seen.find(what, from);
      if (at != std::string::npos) {
        from = at + what.size();
        return true;
      }
      if (std::chrono::steady_clock::now() > end) return false;
      pollfd p{out, POLLIN, 0};
      if (poll(&p, 1, 50) > 0) {
        char buf[4096];
        const ssize_t n = read(out, buf, sizeof buf);
        if (n <= 0) return seen.find(what, from) != std::string::npos;
        seen.append(buf, static_cast<std::size_t>(n));
      }
    }
  }
  int finish() {
    close(in);
    std::size_t from = seen.size();
    wait_for("\x01never", from, 10);   // drain until EOF
    int st = 0;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
};

}  // namespace

TEST(CalibrateCli, LiveFromTopicsWithTheOperatorAtTheKeyboard) {
  const fs::path dir = fs::path(::testing::TempDir()) / "calib_live";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string comp = (dir / "lab.yaml").string();
  std::ofstream(comp) << "# calibration target\nname: calib_live\ndds: { domain: 59, transport: { shm_segment_bytes: 16777216 } }\n"
                         "processes:\n  - name: safety\n    components:\n      - type: example_sink\n        name: monitor\n";
  // frames of 8 poses
  CalibrationConfig cfg;
  scene::Scene s = calibration_scene(cfg, calibration_camera(), 1.4e-3);
  scene::Renderer r(s.sensor);
  const auto qs = calibration_poses(8, 3);
  std::vector<std::vector<std::uint16_t>> frames;
  for (std::size_t i = 0; i < qs.size(); ++i) frames.push_back(render_pose(r, s, cfg, qs[i], 3, i));

  Composition c;   // the file's DDS settings (its component types are the pbd binary's, not this test's)
  c.name = "calib_live";
  c.dds.domain = 59;
  c.dds.transport.shm_segment_bytes = 16777216;
  MachineSpec m;
  m.name = "localhost";
  m.address = "127.0.0.1";
  c.machines.push_back(m);
  fdds::DomainParticipant* p = create_participant(c, "localhost", "calib-live-test");
  ASSERT_NE(p, nullptr);
  fdds::TypeSupport dt(new msg::DepthFramePubSubType()), st(new msg::RobotStatePubSubType());
  dt.register_type(p);
  st.register_type(p);
  fdds::Publisher* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 1;
  fdds::DataWriter* dw = pub->create_datawriter(p->create_topic("kinect/depth", dt.get_type_name(), fdds::TOPIC_QOS_DEFAULT), wq);
  fdds::DataWriter* sw = pub->create_datawriter(p->create_topic("robot/state", st.get_type_name(), fdds::TOPIC_QOS_DEFAULT), wq);
  ASSERT_TRUE(dw && sw);
  std::atomic<int> pose{0};
  std::atomic<bool> moving{false}, stop{false};
  std::thread publisher([&] {
    msg::DepthFrame f;
    f.camera_id("kinect");
    f.width(640);
    f.height(480);
    msg::RobotState rs;
    rs.robot_id("ur10");
    for (std::uint64_t seq = 0; !stop; ++seq) {
      const int i = pose.load();
      f.seq(seq);
      f.depth(frames[static_cast<std::size_t>(i)]);
      for (int j = 0; j < 6; ++j) {
        rs.q()[static_cast<std::size_t>(j)] = qs[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
        rs.qd()[static_cast<std::size_t>(j)] = moving ? 0.2 : 0.0;
      }
      rs.seq(seq);
      sw->write(&rs);
      dw->write(&f);
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
    }
  });
  Child cli({PBD_CLI, "calibrate", "camera", "--live", "--composition", comp, "--write", comp, "--component", "monitor",
             "--wait", "10", "--save", (dir / "saved").string()});
  ASSERT_GT(cli.pid, 0);
  std::size_t at = 0;
  EXPECT_TRUE(cli.wait_for("press Enter", at)) << cli.seen;
  moving = true;   // the operator presses Enter while the arm still moves: refused
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  cli.send("\n");
  EXPECT_TRUE(cli.wait_for("the arm moves", at)) << cli.seen;
  moving = false;
  for (int i = 0; i < 8; ++i) {
    pose = i;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    cli.send("\n");
    EXPECT_TRUE(cli.wait_for("pose " + std::to_string(i) + " (frame", at)) << cli.seen;
  }
  cli.send("q\n");
  const int code = cli.finish();
  stop = true;
  publisher.join();
  p->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
  std::printf("%s", cli.seen.c_str());
  ASSERT_EQ(code, 0) << cli.seen;
  const YAML::Node params = YAML::LoadFile(comp)["processes"][0]["components"][0]["params"];
  ASSERT_TRUE(params && params["camera_pose"]) << cli.seen;
  ur::Vec6 e{};
  for (int i = 0; i < 6; ++i) e[static_cast<std::size_t>(i)] = params["camera_pose"][i].as<double>();
  EXPECT_LT(distance(ur::pose_to_transform(e).p, calibration_camera().p), 0.005);
  EXPECT_LT(rotation_error(ur::pose_to_transform(e), calibration_camera()), 0.005);
  EXPECT_TRUE(fs::exists(dir / "saved" / "poses.csv"));   // --save: the folder for --from
  EXPECT_NE(cli.seen.find("8 frames + poses saved"), std::string::npos) << cli.seen;
}
