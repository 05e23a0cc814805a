// pbd::ur10_bridge — BridgeCore: RTDE package → RobotState, velocity commands → URScript.
#include "pbd/ur10/bridge_core.hpp"

#include <pbd/ur10/urscript.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pbd::ur10 {

namespace {

constexpr uint32_t kTeachButtonBit = 1u << 2;   // robot_status_bits bit 2
constexpr int32_t kSafetyProtectiveStop = 3;    // safety_mode PROTECTIVE_STOP
constexpr uint32_t kSafetyBitProtectiveStop = 1u << 2;

void positive(const char* name, double v) {
  if (!std::isfinite(v) || v <= 0) {
    std::ostringstream m;
    m << "ur10_bridge: limit `" << name << "` = " << v << " must be a finite number > 0";
    throw std::invalid_argument(m.str());
  }
}

const rtde::Value* at(const std::vector<rtde::Value>& v, int i) {
  return i >= 0 && static_cast<size_t>(i) < v.size() ? &v[static_cast<size_t>(i)] : nullptr;
}

void vec6(const std::vector<rtde::Value>& v, int i, std::array<double, 6>& out) {
  if (const rtde::Value* x = at(v, i)) {
    out = x->as_vec6();
  } else {
    out.fill(0.0);
  }
}

void pose(const std::vector<rtde::Value>& v, int i, pbd::msg::Pose& out) {
  std::array<double, 6> p{};
  vec6(v, i, p);
  out.position().x(p[0]);
  out.position().y(p[1]);
  out.position().z(p[2]);
  out.rotation().x(p[3]);
  out.rotation().y(p[4]);
  out.rotation().z(p[5]);
}

double num(const std::vector<rtde::Value>& v, int i) {
  const rtde::Value* x = at(v, i);
  return x ? x->to_double() : 0.0;
}

bool finite(double x) { return std::isfinite(x); }

}  // namespace

const std::vector<std::string>& bridge_outputs() {
  static const std::vector<std::string> names{
      "timestamp",         "actual_q",           "actual_qd",        "actual_TCP_pose",     "actual_TCP_speed",
      "target_q",          "target_qd",          "actual_current",   "joint_temperatures",  "actual_TCP_force",
      "robot_mode",        "safety_mode",        "runtime_state",    "robot_status_bits",   "safety_status_bits",
      "speed_scaling",     "target_speed_fraction", "target_TCP_pose", "tcp_offset",     "payload",
      "payload_cog"};
  return names;
}

std::vector<std::string> register_inputs(int base) {
  if (base < 0 || base + kRegisterDoubles > 48) {
    throw std::invalid_argument("ur10_bridge: register base " + std::to_string(base) + " outside [0, " +
                                std::to_string(48 - kRegisterDoubles) + "]");
  }
  std::vector<std::string> n;
  for (int k = 0; k < kRegisterInts; ++k) n.push_back("input_int_register_" + std::to_string(base + k));
  for (int k = 0; k < kRegisterDoubles; ++k) n.push_back("input_double_register_" + std::to_string(base + k));
  return n;
}

std::string register_program(int base, int32_t epoch, int32_t done_seq) {
  register_inputs(base);   // checks the base
  if (epoch < 1 || epoch > kMaxRegisterEpoch) {
    throw std::invalid_argument("ur10_bridge: register epoch " + std::to_string(epoch) + " outside [1, " +
                                std::to_string(kMaxRegisterEpoch) + "]");
  }
  const std::string B = std::to_string(base), B1 = std::to_string(base + 1), E4 = std::to_string(4 * epoch);
  auto f = [&](int k) { return "read_input_float_register(" + std::to_string(base + k) + ")"; };
  std::string p;
  p += "def pbd_rtde_control():\n";
  p += "  # ur10_bridge command program: reads input registers " + B + ".. every cycle (see bridge_core.hpp)\n";
  p += "  done = " + std::to_string(done_seq) + "\n";   // the hold package written just before the upload
  p += "  mode = 0\n  v = [0, 0, 0, 0, 0, 0]\n  zero = [0, 0, 0, 0, 0, 0]\n  a = 1.0\n  t = 0.0\n  age = 0.0\n";
  p += "  moving = False\n  dt = get_steptime()\n";
  p += "  while True:\n";
  p += "    seq = read_input_integer_register(" + B1 + ")\n";
  // mode word = 4 epoch + mode: values another upload (or an earlier client) left are never a command
  p += "    kind = read_input_integer_register(" + B + ") - " + E4 + "\n";
  p += "    if seq != done and kind >= 0 and kind <= 2:\n";
  p += "      done = seq\n";
  p += "      mode = kind\n";
  p += "      v = [" + f(0) + ", " + f(1) + ", " + f(2) + ", " + f(3) + ", " + f(4) + ", " + f(5) + "]\n";
  p += "      a = " + f(6) + "\n";
  p += "      t = " + f(7) + "\n";
  p += "      age = 0.0\n";
  p += "      write_output_integer_register(" + B + ", seq)\n";
  p += "    end\n";
  p += "    if age < t and mode == 1:\n";
  p += "      speedl(v, a, dt)\n      moving = True\n";
  p += "    elif age < t and mode == 2:\n";
  p += "      speedj(v, a, dt)\n      moving = True\n";
  p += "    elif moving and not is_steady():\n";   // the horizon passed (or hold): decelerate at a
  p += "      if mode == 2:\n        speedj(zero, a, dt)\n      else:\n        speedl(zero, a, dt)\n      end\n";
  p += "    else:\n";
  p += "      moving = False\n      sync()\n";
  p += "    end\n";
  p += "    age = age + dt\n";
  p += "  end\n";
  p += "end\n";
  return p;
}

void fill_register_inputs(std::vector<rtde::Value>& in, RegisterMode mode, int32_t epoch, int32_t seq,
                          const std::array<double, 6>& v, double a, double t) {
  if (in.size() < static_cast<size_t>(kRegisterInts + kRegisterDoubles)) return;
  in[0].i[0] = 4 * epoch + static_cast<int32_t>(mode);
  in[1].i[0] = seq;
  for (size_t k = 0; k < 6; ++k) in[2 + k].d[0] = v[k];
  in[8].d[0] = a;
  in[9].d[0] = t;
}

const char* to_string(CommandStatus s) {
  switch (s) {
    case CommandStatus::Ok: return "ok";
    case CommandStatus::NotStarted: return "not started";
    case CommandStatus::Freedrive: return "in freedrive";
    case CommandStatus::WrongRobot: return "wrong robot";
    case CommandStatus::NonFinite: return "not finite";
    case CommandStatus::OverLimit: return "over limit";
    case CommandStatus::BadValue: return "bad value";
    case CommandStatus::Stale: return "stale";
    case CommandStatus::Count: break;
  }
  return "?";
}

std::string CommandResult::to_string() const {
  std::ostringstream m;
  m << pbd::ur10::to_string(status);
  if (*field) {
    m << ": " << field;
    if (element >= 0) m << "[" << element << "]";
    m << " = " << value;
    if (status == CommandStatus::OverLimit || status == CommandStatus::Stale) m << " > " << limit;
  }
  return m.str();
}

BridgeCore::BridgeCore(BridgeLimits limits) : limits_(std::move(limits)) {
  positive("max_linear_speed", limits_.max_linear_speed);
  positive("max_angular_speed", limits_.max_angular_speed);
  positive("joint_speed_fraction", limits_.joint_speed_fraction);
  positive("linear_acceleration", limits_.linear_acceleration);
  positive("joint_acceleration", limits_.joint_acceleration);
  positive("horizon_s", limits_.horizon_s);
  positive("max_horizon_s", limits_.max_horizon_s);
  if (limits_.joint_speed_fraction > 1) {
    throw std::invalid_argument("ur10_bridge: limit `joint_speed_fraction` = " +
                                std::to_string(limits_.joint_speed_fraction) + " is above 1");
  }
  if (limits_.max_horizon_s < limits_.horizon_s) {
    throw std::invalid_argument("ur10_bridge: limit `max_horizon_s` = " + std::to_string(limits_.max_horizon_s) +
                                " is below horizon_s = " + std::to_string(limits_.horizon_s));
  }
  const pbd::ur::Arm& arm = pbd::ur::arm(limits_.model);
  for (size_t j = 0; j < 6; ++j) {
    joint_speed_max_[j] = arm.limits.speed_max[j] * limits_.joint_speed_fraction;
  }
}

void BridgeCore::bind(const rtde::Recipe& r) {
  i_timestamp_ = r.index_of("timestamp");
  i_q_ = r.index_of("actual_q");
  i_qd_ = r.index_of("actual_qd");
  i_tcp_pose_ = r.index_of("actual_TCP_pose");
  i_tcp_speed_ = r.index_of("actual_TCP_speed");
  i_target_q_ = r.index_of("target_q");
  i_target_qd_ = r.index_of("target_qd");
  i_current_ = r.index_of("actual_current");
  i_temp_ = r.index_of("joint_temperatures");
  i_force_ = r.index_of("actual_TCP_force");
  i_robot_mode_ = r.index_of("robot_mode");
  i_safety_mode_ = r.index_of("safety_mode");
  i_runtime_ = r.index_of("runtime_state");
  i_robot_bits_ = r.index_of("robot_status_bits");
  i_safety_bits_ = r.index_of("safety_status_bits");
  i_scaling_ = r.index_of("speed_scaling");
  i_fraction_ = r.index_of("target_speed_fraction");
  i_target_pose_ = r.index_of("target_TCP_pose");
  i_tcp_offset_ = r.index_of("tcp_offset");
  i_payload_ = r.index_of("payload");
  i_payload_cog_ = r.index_of("payload_cog");
}

void BridgeCore::fill_state(const std::vector<rtde::Value>& v, int64_t stamp_ns, uint32_t controller_major,
                            pbd::msg::RobotState& s) {
  s.schema_version(pbd::msg::RobotState_SCHEMA_VERSION);
  if (s.robot_id() != limits_.robot_id) {
    s.robot_id(limits_.robot_id);   // allocates only when it changes
  }
  s.seq(seq_++);
  s.controller_time_s(num(v, i_timestamp_));
  s.stamp_ns(stamp_ns);
  pose(v, i_tcp_pose_, s.tcp_pose());
  {
    std::array<double, 6> t{};
    vec6(v, i_tcp_speed_, t);
    s.tcp_twist().linear().x(t[0]);
    s.tcp_twist().linear().y(t[1]);
    s.tcp_twist().linear().z(t[2]);
    s.tcp_twist().angular().x(t[3]);
    s.tcp_twist().angular().y(t[4]);
    s.tcp_twist().angular().z(t[5]);
  }
  pose(v, i_target_pose_, s.target_tcp_pose());
  vec6(v, i_q_, s.q());
  vec6(v, i_qd_, s.qd());
  vec6(v, i_target_q_, s.target_q());
  vec6(v, i_target_qd_, s.target_qd());
  vec6(v, i_current_, s.joint_current());
  vec6(v, i_temp_, s.joint_temperature());
  vec6(v, i_force_, s.tcp_force());
  const rtde::Value* rm = at(v, i_robot_mode_);
  s.robot_mode(rm ? rm->as_int32() : pbd::msg::ROBOT_MODE_NO_CONTROLLER);
  const rtde::Value* sm = at(v, i_safety_mode_);
  const int32_t safety = sm ? sm->as_int32() : 0;
  s.safety_mode(safety);
  s.runtime_state(static_cast<uint32_t>(num(v, i_runtime_)));
  const rtde::Value* rb = at(v, i_robot_bits_);
  const uint32_t robot_bits = rb ? rb->as_uint32() : 0;
  s.robot_status_bits(robot_bits);
  const rtde::Value* sb = at(v, i_safety_bits_);
  const uint32_t safety_bits = sb ? sb->as_uint32() : 0;
  s.safety_status_bits(safety_bits);
  s.speed_scaling(num(v, i_scaling_));
  s.target_speed_fraction(num(v, i_fraction_));
  teach_button_ = (robot_bits & kTeachButtonBit) != 0;
  s.freedrive(freedrive());
  s.protective_stop(safety == kSafetyProtectiveStop || (safety_bits & kSafetyBitProtectiveStop) != 0);
  s.controller_major(controller_major);
  pose(v, i_tcp_offset_, s.tcp_offset());
  s.payload_mass(num(v, i_payload_));
  if (const rtde::Value* c = at(v, i_payload_cog_)) {
    s.payload_cog().x(c->d[0]);
    s.payload_cog().y(c->d[1]);
    s.payload_cog().z(c->d[2]);
  } else {
    s.payload_cog().x(0);
    s.payload_cog().y(0);
    s.payload_cog().z(0);
  }
}

CommandResult BridgeCore::counted(CommandResult r) {
  ++counters_[static_cast<size_t>(r.status)];
  return r;
}

uint64_t BridgeCore::refused() const {
  uint64_t n = 0;
  for (size_t i = 1; i < counters_.size(); ++i) n += counters_[i];
  return n;
}

CommandResult BridgeCore::check_common(const char* robot_id, int64_t stamp_ns, double acceleration,
                                       double horizon_s, double accel_limit, int64_t now_ns, double& a,
                                       double& t) const {
  CommandResult r;
  if (robot_id[0] != '\0' && limits_.robot_id != robot_id) {
    r.status = CommandStatus::WrongRobot;
    r.field = "robot_id";
    return r;
  }
  if (!finite(acceleration)) return {CommandStatus::NonFinite, "acceleration", -1, acceleration, 0};
  if (!finite(horizon_s)) return {CommandStatus::NonFinite, "horizon_s", -1, horizon_s, 0};
  if (acceleration < 0) return {CommandStatus::BadValue, "acceleration", -1, acceleration, 0};
  if (horizon_s < 0) return {CommandStatus::BadValue, "horizon_s", -1, horizon_s, 0};
  a = acceleration == 0 ? accel_limit : std::min(acceleration, accel_limit);
  t = horizon_s == 0 ? limits_.horizon_s : std::min(horizon_s, limits_.max_horizon_s);
  const double age = static_cast<double>(now_ns - stamp_ns) * 1e-9;
  if (stamp_ns <= 0 || age > t || age < -t) {
    return {CommandStatus::Stale, "stamp_ns", -1, stamp_ns <= 0 ? 0.0 : age, t};
  }
  return r;
}

CommandResult BridgeCore::check_twist(const pbd::msg::TwistCommand& cmd, int64_t now_ns, urscript::Vec6& xd,
                                     double& a, double& t) {
  if (!started_) return counted({CommandStatus::NotStarted, "", -1, 0, 0});
  if (freedrive()) return counted({CommandStatus::Freedrive, "", -1, 0, 0});
  const auto& l = cmd.twist().linear();
  const auto& w = cmd.twist().angular();
  xd = {l.x(), l.y(), l.z(), w.x(), w.y(), w.z()};
  for (int k = 0; k < 6; ++k) {
    if (!finite(xd[static_cast<size_t>(k)])) {
      return counted({CommandStatus::NonFinite, k < 3 ? "twist.linear" : "twist.angular", k % 3,
                      xd[static_cast<size_t>(k)], 0});
    }
  }
  CommandResult r = check_common(cmd.robot_id().c_str(), cmd.stamp_ns(), cmd.acceleration(), cmd.horizon_s(),
                                 limits_.linear_acceleration, now_ns, a, t);
  if (!r.ok()) return counted(r);
  const double v = std::sqrt(xd[0] * xd[0] + xd[1] * xd[1] + xd[2] * xd[2]);
  const double om = std::sqrt(xd[3] * xd[3] + xd[4] * xd[4] + xd[5] * xd[5]);
  if (v > limits_.max_linear_speed) return counted({CommandStatus::OverLimit, "twist.linear", -1, v, limits_.max_linear_speed});
  if (om > limits_.max_angular_speed) {
    return counted({CommandStatus::OverLimit, "twist.angular", -1, om, limits_.max_angular_speed});
  }
  return counted(r);
}

CommandResult BridgeCore::twist_to_script(const pbd::msg::TwistCommand& cmd, int64_t now_ns, std::string& out) {
  urscript::Vec6 xd{};
  double a = 0, t = 0;
  CommandResult r = check_twist(cmd, now_ns, xd, a, t);
  if (!r.ok()) return r;
  const urscript::Status st = urscript::speedl(out, xd, a, t);
  if (!st.ok()) return {CommandStatus::NonFinite, "speedl", st.element, st.value, 0};   // unreachable
  return r;
}

CommandResult BridgeCore::check_joint_velocity(const pbd::msg::JointVelocityCommand& cmd, int64_t now_ns,
                                              urscript::Vec6& v, double& a, double& t) {
  if (!started_) return counted({CommandStatus::NotStarted, "", -1, 0, 0});
  if (freedrive()) return counted({CommandStatus::Freedrive, "", -1, 0, 0});
  const auto& qd = cmd.qd();
  for (int k = 0; k < 6; ++k) {
    if (!finite(qd[static_cast<size_t>(k)])) return counted({CommandStatus::NonFinite, "qd", k, qd[static_cast<size_t>(k)], 0});
  }
  CommandResult r = check_common(cmd.robot_id().c_str(), cmd.stamp_ns(), cmd.acceleration(), cmd.horizon_s(),
                                 limits_.joint_acceleration, now_ns, a, t);
  if (!r.ok()) return counted(r);
  for (int k = 0; k < 6; ++k) {
    const double x = std::abs(qd[static_cast<size_t>(k)]);
    if (x > joint_speed_max_[static_cast<size_t>(k)]) {
      return counted({CommandStatus::OverLimit, "qd", k, x, joint_speed_max_[static_cast<size_t>(k)]});
    }
  }
  v = {qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]};
  return counted(r);
}

CommandResult BridgeCore::joint_velocity_to_script(const pbd::msg::JointVelocityCommand& cmd, int64_t now_ns,
                                                   std::string& out) {
  urscript::Vec6 v{};
  double a = 0, t = 0;
  CommandResult r = check_joint_velocity(cmd, now_ns, v, a, t);
  if (!r.ok()) return r;
  const urscript::Status st = urscript::speedj(out, v, a, t);
  if (!st.ok()) return {CommandStatus::NonFinite, "speedj", st.element, st.value, 0};
  return r;
}

}  // namespace pbd::ur10
