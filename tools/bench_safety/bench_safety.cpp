// pbd_bench_safety — per-frame processing time of the whole safety-monitor pipeline at 640x480 on one
// core (SafetyMonitor::process: depth -> points, background removal, self-filter, occlusion, distances,
// formula, zones), over pre-rendered synthetic Kinect frames (pbd::scene), with a baseline measured in
// the same run: one pass that only reads the frame through the depth lookup table.
//   pbd_bench_safety [--frames N] [--cpu K] [--seed S]
#include <pbd/safety/monitor.hpp>
#include <pbd/scene/scene.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sched.h>
#include <string>
#include <ctime>
#include <vector>

using namespace pbd;
using Clock = std::chrono::steady_clock;

static double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

namespace {

struct Stats {
  double p50, p99, max, mean;
};
Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p * v.size())) - 1)]; };
  return {q(0.50), q(0.99), v.back(), sum / v.size()};
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 300, cpu = 0;
  std::uint64_t seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--frames")) frames = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--cpu")) cpu = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--seed")) seed = std::strtoull(argv[i + 1], nullptr, 10);
  }
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) std::fprintf(stderr, "warning: could not pin to CPU %d\n", cpu);
  }
  scene::Scene sc;
  sc.room.min = {-3, -3, 0};
  sc.room.max = {3, 3, 3};
  sc.sensor.camera_to_base = scene::look_at({2.6, 1.8, 2.5}, {-0.3, -0.1, 0.5});
  sc.sensor.max_range = 8;
  scene::Renderer renderer(sc.sensor);
  safety::MonitorConfig cfg;
  cfg.camera_to_base = sc.sensor.camera_to_base;
  cfg.sensor.calibration_residual = 0.01;
  cfg.filter.max_range = 8;
  cfg.faults.processing_deadline = 10;   // measure, do not fault
  std::printf("pbd_bench_safety: %d frames per scenario, 640x480 raw disparity, cell %d px, pinned to CPU %d\n", frames,
              cfg.filter.cell_size, cpu);

  struct Scenario {
    const char* name;
    int people;
    bool pillar;     // a floor-to-ceiling pillar (0.45 x 0.45 m) that hides part of the room
    bool space;      // monitored_space set (the room inside its walls): unobserved space counts
  };
  const Scenario scenarios[] = {{"arm only (moving)", 0, false, false},
                                {"arm only (moving), monitored_space", 0, false, true},
                                {"one person walking in and out", 1, false, false},
                                {"one person walking in and out, monitored_space", 1, false, true},
                                {"two people, one reaching", 2, false, false},
                                {"two people, one reaching, monitored_space", 2, false, true},
                                {"one person, a pillar", 1, true, false},
                                {"one person, a pillar, monitored_space", 1, true, true}};
  std::printf("\n| scenario | baseline p50 | baseline p99 | p50 | p99 | max | mean | CPU p50 | CPU p99 | CPU max | foreground px (mean) | cells (mean) | unobserved cells |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Scenario& s : scenarios) {
    safety::MonitorConfig mc = cfg;
    if (s.space) mc.monitored_space = {-2.95, 2.95, -2.95, 2.95, 0.0, 2.95};
    sc.boxes.clear();
    if (s.pillar) sc.boxes.push_back(scene::Box{{1.65, 0.75, 0}, {2.1, 1.2, 3}});
    safety::SafetyMonitor m(mc);
    // Background over 12 arm poses.
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(-1, 1);
    std::vector<std::uint16_t> img(safety::kDepthPixels);
    sc.people.clear();
    for (int k = 0; k < 12; ++k) {
      sc.robot.q = {3.0 * U(rng), -1.6 + 0.6 * U(rng), 1.2 * U(rng), -1.5 + U(rng), -1.57, 0};
      renderer.render(sc, 0, seed, 100000 + k, img.data());
      safety::RobotState rs;
      rs.q = sc.robot.q;
      rs.valid = true;
      safety::DepthImageView v;
      v.data = img.data();
      m.add_background_frame(v, rs);
    }
    m.finish_background();
    if (s.people >= 1) {
      scene::Person p;
      p.path = {{2.7, 0.8, 0}, {0.8, 0.3, 0}, {2.7, -0.8, 0}};
      p.speed = 1.2;
      sc.people.push_back(p);
    }
    if (s.people >= 2) {
      scene::Person p;
      p.path = {{1.2, -1.4, 0}, {1.0, -0.9, 0}};
      p.speed = 0.5;
      p.reaching = true;
      p.reach_target = {0.0, -0.3, 0.9};
      sc.people.push_back(p);
    }
    const ur::Vec6 q0{0.3, -1.3, 1.2, -1.5, -1.57, 0}, qd{0.3, 0.1, -0.2, 0.3, 0.4, 0.5};
    std::vector<std::vector<std::uint16_t>> imgs(frames);
    std::vector<ur::Vec6> qs(frames);
    for (int k = 0; k < frames; ++k) {
      const double t = k / 30.0;
      for (int j = 0; j < 6; ++j) sc.robot.q[j] = q0[j] + qd[j] * std::sin(t);
      qs[k] = sc.robot.q;
      imgs[k] = renderer.render(sc, std::fmod(t, 6.0), seed, k);
    }
    std::vector<double> times, base, cpu_times;
    double fg = 0, cells = 0;
    volatile float sink = 0;
    std::vector<float> lut(65536);
    for (int v = 0; v < 65536; ++v) lut[v] = static_cast<float>(safety::raw_to_metres(static_cast<std::uint16_t>(v)));
    for (int k = 0; k < frames; ++k) {
      const auto b0 = Clock::now();
      float acc = 0;
      for (std::uint16_t x : imgs[k]) acc += lut[x];
      sink = sink + acc;
      base.push_back(std::chrono::duration<double, std::milli>(Clock::now() - b0).count());
      safety::DepthImageView v;
      v.data = imgs[k].data();
      v.seq = k + 1;
      v.stamp_ns = static_cast<std::int64_t>(k * 1e9 / 30);
      safety::RobotState rs;
      rs.q = qs[k];
      rs.qd = qd;
      rs.valid = true;
      rs.stamp_ns = v.stamp_ns;
      const double c0 = thread_cpu_ms();
      const auto t0 = Clock::now();
      const safety::SafetyResult& r = m.process(v, rs, v.stamp_ns);
      times.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      cpu_times.push_back(thread_cpu_ms() - c0);
      fg += r.foreground_pixels;
      cells += r.occupied_cells;
      if (r.fault != safety::Fault::None) {
        std::fprintf(stderr, "fault: %s\n", r.reason_text);
        return 1;
      }
    }
    const Stats st = stats(times), bs = stats(base), cs = stats(cpu_times);
    std::printf("| %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.0f | %.0f | %zu |\n", s.name, bs.p50, bs.p99,
                st.p50, st.p99, st.max, st.mean, cs.p50, cs.p99, cs.max, fg / frames, cells / frames, m.unobserved_cells().size());
  }
  std::printf("\nTimes in ms per frame (SafetyMonitor::process), wall clock and the thread's CPU time; baseline: one LUT\n"
              "pass over the frame (wall clock). Wall-clock tails above the CPU tails are preemption by other processes.\n");
  return 0;
}
