// pbd calibrate camera — the Kinect's camera-to-base transform from a marker ball on the arm (pbd::vision):
// from a folder of recorded frames + poses, or live (kinect/depth + robot/state: the operator moves the arm in
// freedrive and presses Enter at each pose; nothing is commanded). Writes `camera_pose` (the extrinsic) and
// `calibration_residual` into components' parameters in a composition file and reports the residual.
#include "common.hpp"

#include <pbd/msg/Robot.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/msg/Sensing.h>
#include <pbd/msg/SensingPubSubTypes.h>
#include <pbd/runtime.hpp>
#include <pbd/vision/calibration.hpp>
#include <pbd/vision/calibration_folder.hpp>
#include <pbd/vision/param_file.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace pbd::cli::calibrate {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

int run(const Args& args);

const Command reg{
    "calibrate", "camera calibration: the Kinect's camera-to-base transform from a marker ball on the arm",
    "  pbd calibrate camera --from DIR [--write FILE [--component NAME]] [options]\n"
    "      DIR: a fakenect dump (INDEX.txt, d-*.pgm) + poses.csv (6 joint positions [rad] per frame, in order)\n"
    "  pbd calibrate camera --live [--domain N | --composition FILE [--machine M] [--identity ID]] [--save DIR]\n"
    "                       [--write FILE [--component NAME]] [options]\n"
    "      kinect/depth + robot/state: move the arm in freedrive to a pose where the camera sees the ball, hold it\n"
    "      still and press Enter; `q` + Enter solves. Nothing is commanded. --save DIR keeps the frames + poses.\n"
    "  --write FILE       composition whose component gets `camera_pose: [x, y, z, rx, ry, rz]` (the camera's optical\n"
    "                     frame in the base frame [m, rad]) and `calibration_residual` (the largest residual [m])\n"
    "  --component NAME   the component's name, or its type if no component has that name (default safety_monitor;\n"
    "                     repeat for several, e.g. the monitor and vision_demo_capture)\n"
    "  --pose-key KEY     the parameter that gets the pose (default camera_pose, as safety_monitor and\n"
    "                     vision_demo_capture name it)\n"
    "  options: --marker-radius M (0.035)  --marker-offset X,Y,Z (0,0,0.2: the ball's centre from the flange [m])\n"
    "           --model ur10|ur10e  --min-poses N (4)  --outlier M (0.03)  --intrinsics FX,FY,CX,CY\n"
    "           --robot-id ID (ur10)  --camera-id ID (any)  --wait S (5: live, for a frame and a state)\n"
    "  exit code: 0 calibrated (and written), 1 no calibration (the reason: too few poses, collinear, ...), 2 usage",
    &run};

bool parse_list(const std::string& s, std::vector<double>& out, std::size_t n) {
  out.clear();
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    double v = 0;
    if (!fw::to_double(cell, v)) return false;
    out.push_back(v);
  }
  return out.size() == n;
}

struct Options {
  std::string from, write, save, robot_id = "ur10", camera_id, pose_key = "camera_pose";
  std::vector<std::string> components;
  bool live = false;
  double wait = 5;
  vision::CalibrationConfig cal;
  inspect::Target target;
};

/// Live capture: the newest depth frame after Enter and the robot state at that time (the arm must be still).
int live(const Options& o, vision::CameraCalibrator& cal, std::vector<vision::CalibrationSample>& kept) {
  fdds::DomainParticipant* p = pbd::create_participant(o.target.composition, o.target.machine, "pbd-calibrate");
  if (!p) throw std::runtime_error("cannot join DDS " + o.target.describe());
  struct Cleanup {
    fdds::DomainParticipant* p;
    ~Cleanup() {
      p->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
    }
  } cleanup{p};
  fdds::TypeSupport depth_type(new pbd::msg::DepthFramePubSubType()), state_type(new pbd::msg::RobotStatePubSubType());
  depth_type.register_type(p);
  state_type.register_type(p);
  fdds::Topic* depth_topic = p->create_topic("kinect/depth", depth_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* state_topic = p->create_topic("robot/state", state_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  rq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 1;
  fdds::DataReader* depth = sub && depth_topic ? sub->create_datareader(depth_topic, rq) : nullptr;
  fdds::DataReader* state = sub && state_topic ? sub->create_datareader(state_topic, rq) : nullptr;
  if (!depth || !state) throw std::runtime_error("cannot create the readers of kinect/depth and robot/state");
  pbd::msg::DepthFrame frame;
  pbd::msg::RobotState st;
  fdds::SampleInfo info;
  auto newest_state = [&](bool& got) {
    while (state->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data && (o.robot_id.empty() || st.robot_id() == o.robot_id)) got = true;
  };
  bool have_state = false;
  std::cout << "move the arm in freedrive so that the camera sees the ball, hold it still, press Enter (q + Enter: solve)\n"
            << std::flush;
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line == "q" || line == "quit") break;
    // a frame that arrives after the key press, and the newest state
    depth->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 0));
    while (depth->take_next_sample(&frame, &info) == ReturnCode_t::RETCODE_OK) {
    }
    bool got_frame = false;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.wait);
    while (!got_frame && std::chrono::steady_clock::now() < end) {
      if (!depth->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000))) continue;
      while (depth->take_next_sample(&frame, &info) == ReturnCode_t::RETCODE_OK)
        if (info.valid_data && (o.camera_id.empty() || frame.camera_id() == o.camera_id)) got_frame = true;
    }
    newest_state(have_state);
    if (!got_frame || !have_state) {
      std::cout << "  no " << (!got_frame ? "kinect/depth frame" : "robot/state sample") << " within " << o.wait
                << " s (is the camera / the bridge running on this domain?); pose not taken\n" << std::flush;
      continue;
    }
    double qd = 0;
    for (double v : st.qd()) qd = std::max(qd, std::fabs(v));
    if (qd > 0.01) {
      std::cout << "  the arm moves (" << qd << " rad/s): hold it still and press Enter again\n" << std::flush;
      continue;
    }
    if (frame.width() != static_cast<uint32_t>(safety::kDepthWidth) || frame.height() != static_cast<uint32_t>(safety::kDepthHeight) ||
        frame.depth().size() != static_cast<std::size_t>(safety::kDepthPixels)) {
      std::cout << "  frame " << frame.seq() << " is " << frame.width() << "x" << frame.height() << " with " << frame.depth().size()
                << " values, not 640x480: ignored\n" << std::flush;
      continue;
    }
    vision::CalibrationSample s;
    s.depth.assign(frame.depth().begin(), frame.depth().end());
    for (int j = 0; j < 6; ++j) s.q[static_cast<std::size_t>(j)] = st.q()[static_cast<std::size_t>(j)];
    s.label = "pose " + std::to_string(kept.size()) + " (frame " + std::to_string(frame.seq()) + ")";
    const vision::Observation& ob = cal.add({s.depth.data()}, s.q, s.label);
    std::cout << "  " << s.label << ": " << (ob.detection.found ? "ball seen" : "ball NOT seen (pose kept, not used)") << "\n"
              << std::flush;
    kept.push_back(std::move(s));
  }
  return 0;
}

int run(const Args& all) {
  if (all.empty() || all[0] != "camera") return usage_error(reg, "which calibration? (`pbd calibrate camera ...`)");
  Options o;
  Args args(all.begin() + 1, all.end()), rest;
  int rc = 0;
  if (!fw::target_options(reg, args, o.target, rest, rc)) return rc;
  std::vector<double> list;
  for (std::size_t i = 0; i < rest.size(); ++i) {
    const std::string& a = rest[i];
    auto v = [&]() -> std::string {
      if (i + 1 >= rest.size()) throw UsageError(a + " needs a value");
      return rest[++i];
    };
    double d = 0;
    if (a == "-h" || a == "--help") {
      std::cout << reg.usage << "\n";
      return 0;
    } else if (a == "--from") o.from = v();
    else if (a == "--live") o.live = true;
    else if (a == "--write") o.write = v();
    else if (a == "--component") o.components.push_back(v());
    else if (a == "--pose-key") o.pose_key = v();
    else if (a == "--save") o.save = v();
    else if (a == "--robot-id") o.robot_id = v();
    else if (a == "--camera-id") o.camera_id = v();
    else if (a == "--wait") {
      if (!fw::to_double(v(), o.wait) || !(o.wait > 0)) throw UsageError("--wait needs a number of seconds > 0");
    } else if (a == "--marker-radius") {
      if (!fw::to_double(v(), d)) throw UsageError("--marker-radius needs a number [m]");
      o.cal.detector.radius = d;
    } else if (a == "--marker-offset") {
      if (!parse_list(v(), list, 3)) throw UsageError("--marker-offset needs X,Y,Z [m]");
      o.cal.marker_offset = {list[0], list[1], list[2], 0, 0, 0};
    } else if (a == "--model") {
      const std::string m = v();
      if (m != "ur10" && m != "ur10e") throw UsageError("--model is ur10 or ur10e, got " + m);
      o.cal.model = m == "ur10e" ? ur::Model::UR10e : ur::Model::UR10;
    } else if (a == "--min-poses") {
      if (!fw::to_double(v(), d) || d != std::floor(d)) throw UsageError("--min-poses needs an integer");
      o.cal.min_poses = static_cast<int>(d);
    } else if (a == "--outlier") {
      if (!fw::to_double(v(), d)) throw UsageError("--outlier needs a number [m]");
      o.cal.outlier_threshold = d;
    } else if (a == "--intrinsics") {
      if (!parse_list(v(), list, 4)) throw UsageError("--intrinsics needs FX,FY,CX,CY [px]");
      o.cal.detector.intrinsics = {list[0], list[1], list[2], list[3]};
    } else {
      throw UsageError("unknown argument " + a);
    }
  }
  if (o.from.empty() == !o.live) throw UsageError("give either --from DIR or --live");
  if (o.components.empty()) o.components.push_back("safety_monitor");
  std::unique_ptr<vision::CameraCalibrator> cal;
  try {
    cal = std::make_unique<vision::CameraCalibrator>(o.cal);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  std::vector<vision::CalibrationSample> samples;
  if (!o.from.empty()) {
    samples = vision::read_calibration_folder(o.from);   // throws naming the file and line
    for (const auto& s : samples) cal->add({s.depth.data()}, s.q, s.label);
  } else {
    live(o, *cal, samples);
    if (!o.save.empty() && !samples.empty()) {
      vision::write_calibration_folder(o.save, samples);
      std::cout << samples.size() << " frames + poses saved to " << o.save << " (pbd calibrate camera --from " << o.save << ")\n";
    }
  }
  std::cout << std::fixed << std::setprecision(2);
  vision::CalibrationResult r;
  try {
    r = cal->solve();
  } catch (const vision::CalibrationError& e) {
    std::cerr << "pbd calibrate: no calibration: " << e.what() << "\n";
    return 1;
  }
  const auto& obs = cal->observations();
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const bool dropped = std::find(r.dropped.begin(), r.dropped.end(), static_cast<int>(i)) != r.dropped.end();
    std::cout << "  " << obs[i].label << ": ";
    if (!obs[i].detection.found) std::cout << "ball not seen\n";
    else if (dropped) std::cout << "dropped as an outlier\n";
    else std::cout << "residual " << r.residuals[i] * 1000 << " mm\n";
  }
  std::cout << "camera-to-base: extrinsic " << vision::format_pose(r.extrinsic, 6) << " [m, rad]\n"
            << "residual: rms " << r.rms * 1000 << " mm, max " << r.max * 1000 << " mm over " << r.used << " poses ("
            << r.not_seen.size() << " without the ball, " << r.dropped.size() << " dropped)\n";
  if (!o.write.empty()) {
    std::ostringstream res;
    res << std::setprecision(6) << r.max;
    for (const std::string& component : o.components) {
      vision::update_param_file(o.write, component,
                                {{o.pose_key, vision::format_pose(r.extrinsic, 6)}, {"calibration_residual", res.str()}});
      std::cout << "written to " << o.write << ": " << component << "." << o.pose_key << ", " << component
                << ".calibration_residual = " << res.str() << " m\n";
    }
  }
  return 0;
}

}  // namespace
}  // namespace pbd::cli::calibrate
