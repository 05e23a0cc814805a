// pbd scene — a synthetic Kinect scene (YAML, pbd/scene/scene_file.hpp) rendered to a fakenect dump folder, or
// published on kinect/depth (the scene_camera component hosted here, the arm at the file's robot.q). Thin over
// pbd::scene.
#include "common.hpp"

#include <pbd/runtime.hpp>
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
    "  pbd scene FILE -o DIR [--duration S]                  render FILE's scene into a fakenect dump folder DIR\n"
    "  pbd scene FILE --publish [--duration S] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "                                                        publish the frames on kinect/depth at the file's rate\n"
    "  pbd scene FILE --camera-pose                          print the camera-to-base pose (safety_monitor camera_pose)\n"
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
  bool publish = false, pose = false;
  double duration = -1;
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
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(reg, "unknown option " + a);
    } else if (file.empty()) {
      file = a;
    } else {
      return pbd::cli::usage_error(reg, "one scene file, got " + file + " and " + a);
    }
  }
  if (file.empty()) return pbd::cli::usage_error(reg, "no scene file");
  if (static_cast<int>(!out.empty()) + static_cast<int>(publish) + static_cast<int>(pose) != 1)
    return pbd::cli::usage_error(reg, "give exactly one of -o DIR, --publish, --camera-pose");

  const pbd::scene::SceneFile f = pbd::scene::load_scene_file(file);   // errors: file, line, key (exit 1)
  if (duration < 0) duration = f.duration_s;
  const int frames = static_cast<int>(std::floor(duration * f.rate_hz + 1e-9));
  if (pose) {
    const auto p = pbd::scene::camera_pose(f.scene);
    std::printf("camera_pose: [%.6f, %.6f, %.6f, %.6f, %.6f, %.6f]\n", p[0], p[1], p[2], p[3], p[4], p[5]);
    return 0;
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
    std::cout << "wrote " << frames << " frames (" << duration << " s at " << f.rate_hz << " Hz) to " << out << "\n";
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
