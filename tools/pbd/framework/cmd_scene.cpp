// pbd scene — a synthetic Kinect scene (YAML, pbd/scene/scene_file.hpp) rendered to a fakenect dump folder, or
// published on kinect/depth (the scene_camera component hosted here, the arm at the file's robot.q). Thin over
// pbd::scene.
#include "common.hpp"

#include <pbd/runtime.hpp>
#include <pbd/safety/monitor.hpp>
#include <pbd/scene/dump.hpp>
#include <pbd/scene/scene_file.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <thread>

namespace {

int run_scene(const pbd::cli::Args& args);

const pbd::cli::Command reg{
    "scene", "synthetic Kinect scenes: write a fakenect dump, or publish frames on kinect/depth",
    "  pbd scene FILE -o DIR [--duration S] [--background]   render FILE's scene into a fakenect dump folder DIR;\n"
    "                                                        --background: the empty workcell (no people, the arm\n"
    "                                                        out of view) for the safety_monitor's background_dump\n"
    "  pbd scene FILE --publish [--duration S] [--domain N | --composition FILE [--machine M]]\n"
    "                                                        publish the frames on kinect/depth at the file's rate\n"
    "  pbd scene FILE --camera-pose                          print the camera-to-base pose (safety_monitor camera_pose)\n"
    "  pbd scene FILE --unobserved [--monitored-space X0,X1,Y0,Y1,Z0,Z1] [--robot-max-speed V]\n"
    "                                                        the safety_monitor's setup report: how near the space the\n"
    "                                                        camera cannot see behind the furniture comes to the arm at\n"
    "                                                        the file's robot.q (box default: the room inside its walls\n"
    "                                                        by 5 cm, from the floor; V default 0.25 m/s); exit 3 when\n"
    "                                                        it is within the protective distance (move the camera)\n"
    "FILE: seed, rate_hz, duration_s, camera_id, room, boxes, camera (eye + target or pose), intrinsics, sensor,\n"
    "robot (model, q, visible, tool_radius, tcp), people (path, speed, start_time, height, reach, ...);\n"
    "example: config/scenes/walk_in.yaml. Replay a dump through libfreenect: fakenect DIR pbd launch ...",
    &run_scene};

int run_scene(const pbd::cli::Args& all) {
  int rc = 0;
  pbd::cli::Args args;
  pbd::inspect::Target target;
  if (!pbd::cli::fw::target_options(reg, all, target, args, rc)) return rc;
  std::string file, out;
  bool publish = false, pose = false, background = false, unobserved = false;
  double duration = -1, max_speed = 0.25;
  std::vector<double> space;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-o" || a == "--output") {
      auto v = pbd::cli::fw::value(reg, args, i, rc);
      if (!v) return rc;
      out = *v;
    } else if (a == "--duration") {
      auto v = pbd::cli::fw::value(reg, args, i, rc);
      if (!v) return rc;
      if (!pbd::cli::fw::to_double(*v, duration) || !(duration > 0))
        return pbd::cli::usage_error(reg, "--duration needs a positive number of seconds, got " + *v);
    } else if (a == "--publish") {
      publish = true;
    } else if (a == "--camera-pose") {
      pose = true;
    } else if (a == "--background") {
      background = true;
    } else if (a == "--unobserved") {
      unobserved = true;
    } else if (a == "--robot-max-speed") {
      auto v = pbd::cli::fw::value(reg, args, i, rc);
      if (!v) return rc;
      if (!pbd::cli::fw::to_double(*v, max_speed) || !(max_speed > 0))
        return pbd::cli::usage_error(reg, "--robot-max-speed needs a positive speed [m/s], got " + *v);
    } else if (a == "--monitored-space") {
      auto v = pbd::cli::fw::value(reg, args, i, rc);
      if (!v) return rc;
      space.clear();
      std::string item;
      for (size_t k = 0; k <= v->size(); ++k) {
        if (k == v->size() || (*v)[k] == ',') {
          double x = 0;
          if (!pbd::cli::fw::to_double(item, x)) return pbd::cli::usage_error(reg, "--monitored-space: not a number: '" + item + "'");
          space.push_back(x);
          item.clear();
        } else {
          item += (*v)[k];
        }
      }
      if (space.size() != 6)
        return pbd::cli::usage_error(reg, "--monitored-space needs 6 numbers X0,X1,Y0,Y1,Z0,Z1, got " + std::to_string(space.size()));
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(reg, "unknown option " + a);
    } else if (file.empty()) {
      file = a;
    } else {
      return pbd::cli::usage_error(reg, "one scene file, got " + file + " and " + a);
    }
  }
  if (file.empty()) return pbd::cli::usage_error(reg, "no scene file");
  if (static_cast<int>(!out.empty()) + static_cast<int>(publish) + static_cast<int>(pose) + static_cast<int>(unobserved) != 1)
    return pbd::cli::usage_error(reg, "give exactly one of -o DIR, --publish, --camera-pose, --unobserved");

  if (background && out.empty()) return pbd::cli::usage_error(reg, "--background writes a dump: give -o DIR");
  pbd::scene::SceneFile f = pbd::scene::load_scene_file(file);   // errors: file, line, key (exit 1)
  if (background) {   // the empty workcell: what a background dump must show (pbd/scene/background_dump.hpp)
    f.scene.people.clear();
    f.scene.objects.clear();
    f.scene.robot.visible = false;
  }
  if (duration < 0) duration = f.duration_s;
  const int frames = static_cast<int>(std::floor(duration * f.rate_hz + 1e-9));
  if (pose) {
    const auto p = pbd::scene::camera_pose(f.scene);
    std::printf("camera_pose: [%.6f, %.6f, %.6f, %.6f, %.6f, %.6f]\n", p[0], p[1], p[2], p[3], p[4], p[5]);
    return 0;
  }
  if (unobserved) {   // the background of the empty workcell without the arm (as a background_dump), the report at robot.q
    pbd::safety::MonitorConfig c;
    c.intrinsics = f.scene.sensor.intrinsics;
    c.camera_to_base = f.scene.sensor.camera_to_base;
    c.model = f.scene.robot.model;
    c.filter.max_range = f.scene.sensor.max_range;
    c.sensor.calibration_residual = 0.01;
    c.separation.robot_max_speed = max_speed;
    c.separation.deceleration = 0.5;
    const auto& room = f.scene.room;
    c.monitored_space = space.empty() ? pbd::safety::Box{room.min[0] + 0.05, room.max[0] - 0.05, room.min[1] + 0.05,
                                                         room.max[1] - 0.05, room.min[2], room.max[2] - 0.05}
                                      : pbd::safety::Box{space[0], space[1], space[2], space[3], space[4], space[5]};
    pbd::safety::SafetyMonitor m(c);   // throws naming the field (exit 1)
    pbd::scene::Scene empty = f.scene;
    empty.people.clear();
    empty.objects.clear();
    empty.robot.visible = false;
    pbd::scene::Renderer r(empty.sensor);
    std::vector<std::uint16_t> img(static_cast<size_t>(empty.sensor.width * empty.sensor.height));
    for (int k = 0; k < 10; ++k) {
      r.render(empty, 0, f.seed, static_cast<std::uint64_t>(k + 1), img.data());
      pbd::safety::DepthImageView v;
      v.data = img.data();
      v.width = empty.sensor.width;
      v.height = empty.sensor.height;
      m.add_empty_frame(v);
    }
    m.finish_background();
    const pbd::safety::UnobservedReport rep = m.unobserved_report(f.scene.robot.q);
    const pbd::safety::Box& b = c.monitored_space;
    std::printf("monitored_space: [%.3f, %.3f, %.3f, %.3f, %.3f, %.3f]\n%s\n", b.x_min, b.x_max, b.y_min, b.y_max, b.z_min, b.z_max,
                rep.text);
    return rep.within_protective ? 3 : 0;
  }
  if (!out.empty()) {
    pbd::scene::Renderer r(f.scene.sensor);
    pbd::scene::DumpWriter w(out);   // throws naming the path
    std::vector<std::uint16_t> img(static_cast<size_t>(f.scene.sensor.width * f.scene.sensor.height));
    for (int k = 0; k < frames; ++k) {
      const double t = k / f.rate_hz;
      r.render(f.scene, t, f.seed, static_cast<std::uint64_t>(k + 1), img.data());
      w.add_depth(img.data(), 1.0 + t, static_cast<std::uint32_t>(std::llround(t * 1e7)));
    }
    w.finish();
    std::cout << "wrote " << frames << " frames (" << duration << " s at " << f.rate_hz << " Hz" <<
        (background ? ", the empty workcell: no people, no arm" : "") << ") to " << out << "\n";
    return 0;
  }
  // --publish: the scene_camera component, the arm at the file's q, stopping after the duration.
  pbd::ComponentInstance ci;
  ci.type = "scene_camera";
  ci.name = "pbd_scene";
  ci.params["scene"] = file;
  ci.params["joints"] = std::string("scene");
  ci.params["stop_after_s"] = duration;
  const pbd::Composition c = pbd::cli::fw::cli_composition(target, ci);
  pbd::cli::fw::InterruptFlag interrupt;
  pbd::HostOptions o;
  o.min_level = pbd::Logger::Level::Error;
  pbd::ProcessHost host(c, c.processes.front().name, o);
  const pbd::StartReport sr = host.start();
  if (!sr.ok) {
    std::cerr << "pbd scene: " << sr.str() << "\n";
    host.shutdown();
    return 1;
  }
  std::cout << "publishing " << frames << " frames of " << file << " on kinect/depth (" << target.describe() << ")\n" << std::flush;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration + 0.1);
  while (!interrupt.interrupted() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  host.shutdown();
  return interrupt.interrupted() ? 130 : 0;
}

}  // namespace
