// pbd_bench_rt — sample content, the controller's answer, statistics.
#include "bench.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace pbd::bench {

int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void fill_state(msg::RobotState& s, uint64_t seq, int64_t stamp_ns) {
  const double t = static_cast<double>(seq) * 0.008;   // 125 Hz
  s.schema_version(msg::RobotState_SCHEMA_VERSION);
  if (s.robot_id() != "ur10") s.robot_id("ur10");
  s.seq(seq);
  s.controller_time_s(t);
  s.stamp_ns(stamp_ns);
  auto& p = s.tcp_pose();
  p.position().x(0.4 + 0.05 * std::sin(t));
  p.position().y(-0.2 + 0.05 * std::cos(t));
  p.position().z(0.3);
  p.rotation().x(2.22);
  p.rotation().y(-2.22);
  p.rotation().z(0.0);
  s.tcp_twist().linear().x(0.05 * std::cos(t));
  s.tcp_twist().linear().y(-0.05 * std::sin(t));
  s.target_tcp_pose() = p;
  for (size_t j = 0; j < 6; ++j) {
    const double dj = static_cast<double>(j);
    s.q()[j] = 0.1 * dj + 0.01 * std::sin(t + dj);
    s.qd()[j] = 0.01 * std::cos(t + dj);
    s.target_q()[j] = s.q()[j];
    s.target_qd()[j] = s.qd()[j];
    s.joint_current()[j] = 0.5 + 0.1 * dj;
    s.joint_temperature()[j] = 30.0 + dj;
    s.tcp_force()[j] = 0.1 * dj;
  }
  s.robot_mode(msg::ROBOT_MODE_RUNNING);
  s.safety_mode(msg::SAFETY_MODE_NORMAL);
  s.runtime_state(msg::RUNTIME_STATE_PLAYING);
  s.robot_status_bits(0x3);
  s.safety_status_bits(0x1);
  s.speed_scaling(1.0);
  s.target_speed_fraction(1.0);
  s.freedrive(false);
  s.protective_stop(false);
  s.controller_major(5);
}

void answer(const msg::RobotState& s, msg::TwistCommand& c) {
  constexpr double gain = 2.0;   // [1/s], towards the target (0.5, -0.1, 0.3) m
  c.schema_version(msg::TwistCommand_SCHEMA_VERSION);
  if (c.robot_id() != s.robot_id()) c.robot_id(s.robot_id());
  c.seq(s.seq());
  c.stamp_ns(s.stamp_ns());   // no clock read on the answering side: the hop is what is measured
  c.state_stamp_ns(s.stamp_ns());
  const auto& pos = s.tcp_pose().position();
  c.twist().linear().x(gain * (0.5 - pos.x()));
  c.twist().linear().y(gain * (-0.1 - pos.y()));
  c.twist().linear().z(gain * (0.3 - pos.z()));
  c.acceleration(0.5);
  c.horizon_s(0.032);
  if (c.source().empty()) c.source("bench_controller");
}

Stats summarize(std::vector<double> v, size_t lost) {
  Stats s;
  s.samples = v.size();
  s.lost = lost;
  if (v.empty()) {
    s.error = "no round trips measured";
    return s;
  }
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  s.median_us = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  const size_t rank = static_cast<size_t>(std::ceil(0.99 * static_cast<double>(n)));
  s.p99_us = v[std::min(n, std::max<size_t>(rank, 1)) - 1];
  s.worst_us = v.back();
  s.mean_us = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(n);
  s.ok = true;
  return s;
}

std::string to_line(const Stats& s) {
  std::ostringstream o;
  o << "RESULT " << (s.ok ? 1 : 0) << " " << s.samples << " " << s.lost << " " << s.median_us << " " << s.p99_us << " "
    << s.worst_us << " " << s.mean_us;
  if (!s.ok) o << " " << s.error;
  return o.str();
}

Stats from_line(const std::string& text) {
  Stats s;
  const size_t at = text.rfind("RESULT ");
  if (at == std::string::npos) {
    s.error = "child printed no RESULT line";
    return s;
  }
  std::istringstream in(text.substr(at + 7));
  int ok = 0;
  in >> ok >> s.samples >> s.lost >> s.median_us >> s.p99_us >> s.worst_us >> s.mean_us;
  s.ok = ok == 1 && static_cast<bool>(in);
  if (!s.ok) {
    std::getline(in, s.error);
    if (s.error.empty()) s.error = "child reported failure";
  }
  return s;
}

}  // namespace pbd::bench
