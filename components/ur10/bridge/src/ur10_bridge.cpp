// pbd::ur10_bridge — the ur10_bridge component.
#include "pbd/ur10/ur10_bridge.hpp"

#include <pbd/ur10/dashboard.hpp>
#include <pbd/ur10/urscript.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include <unistd.h>

namespace pbd::ur10 {

namespace {
std::string endpoint(const std::string& host, uint16_t port) { return host + ":" + std::to_string(port); }

constexpr double kMaxToolDistance = 1.0;   // |TCP offset position| and |payload cog| bound [m] (sanity, not UR's)

double max_payload(const std::string& model) { return model == "ur10e" ? 12.5 : 10.0; }   // rated payload [kg]

bool all_finite(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

/// "" when the TCP offset is acceptable, else why not.
std::string check_tcp(const std::array<double, 6>& t) {
  if (!all_finite(t.data(), 6)) return "tcp offset has a value that is not finite";
  const double d = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  if (d > kMaxToolDistance) return "tcp offset position |" + std::to_string(d) + "| m is over 1 m";
  return "";
}

/// "" when the payload (mass, cog) is acceptable for `model`, else why not.
std::string check_payload(const std::array<double, 4>& p, const std::string& model) {
  if (!all_finite(p.data(), 4)) return "payload has a value that is not finite";
  if (p[0] < 0 || p[0] > max_payload(model)) {
    return "payload mass " + std::to_string(p[0]) + " kg is outside [0, " + std::to_string(max_payload(model)).substr(0, 4) +
           "] (" + model + ")";
  }
  const double d = std::sqrt(p[1] * p[1] + p[2] * p[2] + p[3] * p[3]);
  if (d > kMaxToolDistance) return "payload cog |" + std::to_string(d) + "| m is over 1 m";
  return "";
}
}  // namespace

void Ur10Bridge::declare(pbd::Declare<Ur10Bridge>& d) {
  d.type("ur10_bridge", "Universal Robots UR10/UR10e bridge: RTDE state to robot/state, checked velocity commands "
                        "to URScript speedl/speedj after an explicit start")
      .param("robot_id", &Params::robot_id, "robot name: key of robot/state, robot_id commands must carry")
      .choice("model", &Params::model, {"ur10", "ur10e"}, "arm model whose joint speed limits apply")
      .param("host", &Params::host, "controller address")
      .param("port_base", &Params::port_base, "1", 0.0, 35000.0, "added to every port (a simulator on shifted ports)")
      .param("rtde_port", &Params::rtde_port, "1", 1.0, 65535.0, "RTDE port")
      .param("script_port", &Params::script_port, "1", 1.0, 65535.0, "URScript port: 30003 (real-time) or 30002 (secondary)")
      .param("dashboard_port", &Params::dashboard_port, "1", 1.0, 65535.0, "dashboard port (unlock protective stop)")
      .param("frequency", &Params::frequency, "Hz", 1.0, 500.0, "RTDE output frequency: 125 (CB3), up to 500 (e-Series)")
      .param("horizon_s", &Params::horizon_s, "s", 0.008, 1.0, "speedl/speedj time t of commands that give none")
      .param("max_horizon_s", &Params::max_horizon_s, "s", 0.008, 1.0, "longer command horizons are cut to this")
      .param("linear_acceleration", &Params::linear_acceleration, "m/s^2", 0.01, 10.0, "speedl acceleration, default and bound")
      .param("joint_acceleration", &Params::joint_acceleration, "rad/s^2", 0.01, 20.0, "speedj acceleration, default and bound")
      .param("stop_acceleration", &Params::stop_acceleration, "m/s^2", 0.1, 10.0, "stopl deceleration (stop, deactivate)")
      .param("max_linear_speed", &Params::max_linear_speed, "m/s", 0.001, 1.0, "twist |v| limit; faster commands are refused")
      .param("max_angular_speed", &Params::max_angular_speed, "rad/s", 0.001, 3.0, "twist |w| limit; faster commands are refused")
      .param("joint_speed_fraction", &Params::joint_speed_fraction, "1", 0.01, 1.0,
             "fraction of the model's joint speed limits a speedj command may use")
      .param("move_joint_speed", &Params::move_joint_speed, "rad/s", 0.01, 1.0, "movej speed of MOVE_JOINTS")
      .param("move_linear_speed", &Params::move_linear_speed, "m/s", 0.001, 0.5, "movel speed of MOVE_LINEAR")
      .param("connect_timeout_s", &Params::connect_timeout_s, "s", 0.1, 60.0, "configure gives up connecting after this")
      .param("reconnect_backoff_s", &Params::reconnect_backoff_s, "s", 0.01, 10.0,
             "pause between connection attempts within connect_timeout_s")
      .param("data_timeout_s", &Params::data_timeout_s, "s", 0.05, 10.0, "no RTDE package for this long: connection lost")
      .param("speed_slider", &Params::speed_slider, "set up the RTDE speed slider input (SPEED_SLIDER requests)")
      .choice("command_path", &Params::command_path, {"script_lines", "rtde_registers"},
              "velocity commands as one URScript speedl/speedj line each (script_lines) or through RTDE input registers "
              "read by an uploaded program (rtde_registers)")
      .param("register_base", &Params::register_base, "1", 0.0, 40.0,
             "rtde_registers: input int registers B, B+1 and double registers B..B+7 (output int B echoes)")
      .param("tcp_offset", &Params::tcp_offset,
             "[x, y, z, rx, ry, rz] TCP from the flange [m, rad], set_tcp at every connection (empty: the controller's)")
      .param("payload", &Params::payload,
             "[mass kg, cog x, y, z m] set_payload at every connection (empty: the controller's)")
      .write("state", &Ur10Bridge::state_out_, "robot/state", pbd::QosSpec::state_stream(),
             "one RobotState per RTDE package, also while inactive")
      .when_inactive()
      .read("cmd_twist", &Ur10Bridge::twist_in_, "robot/cmd_twist", pbd::QosSpec::command(),
            "tool twist commands (speedl) once started")
      .inline_delivery()
      .read("cmd_joint_velocity", &Ur10Bridge::joint_in_, "robot/cmd_joint_velocity", pbd::QosSpec::command(),
            "joint velocity commands (speedj) once started")
      .inline_delivery()
      .read("control", &Ur10Bridge::control_in_, "robot/control", pbd::QosSpec::event(),
            "START, STOP, freedrive, unlock protective stop, speed slider, movej/movel");
}

void Ur10Bridge::on_configure() {
  const Params& p = params();
  BridgeLimits l;
  l.robot_id = p.robot_id;
  l.model = p.model == "ur10e" ? pbd::ur::Model::UR10e : pbd::ur::Model::UR10;
  l.max_linear_speed = p.max_linear_speed;
  l.max_angular_speed = p.max_angular_speed;
  l.joint_speed_fraction = p.joint_speed_fraction;
  l.linear_acceleration = p.linear_acceleration;
  l.joint_acceleration = p.joint_acceleration;
  l.horizon_s = p.horizon_s;
  l.max_horizon_s = p.max_horizon_s;
  auto core = std::make_unique<BridgeCore>(l);   // throws std::invalid_argument naming the limit
  if (core_) {
    // keep seq and counters across reconnections
    core = std::make_unique<BridgeCore>(*core_);
  }
  core_ = std::move(core);
  core_->set_started(false);
  core_->set_script_freedrive(false);
  line_.reserve(256);
  if (!tool_from_params_) {   // the first configure; afterwards the kept values (ROBOT_SET_TCP/PAYLOAD) win
    if (!p.tcp_offset.empty()) {
      if (p.tcp_offset.size() != 6) {
        throw std::invalid_argument("ur10_bridge: parameter `tcp_offset` needs 6 numbers [x, y, z, rx, ry, rz], got " +
                                    std::to_string(p.tcp_offset.size()));
      }
      std::array<double, 6> t{};
      std::copy(p.tcp_offset.begin(), p.tcp_offset.end(), t.begin());
      const std::string why = check_tcp(t);
      if (!why.empty()) throw std::invalid_argument("ur10_bridge: parameter `tcp_offset`: " + why);
      tcp_ = t;
    }
    if (!p.payload.empty()) {
      if (p.payload.size() != 4) {
        throw std::invalid_argument("ur10_bridge: parameter `payload` needs 4 numbers [mass, cog_x, cog_y, cog_z], got " +
                                    std::to_string(p.payload.size()));
      }
      std::array<double, 4> m{};
      std::copy(p.payload.begin(), p.payload.end(), m.begin());
      const std::string why = check_payload(m, p.model);
      if (!why.empty()) throw std::invalid_argument("ur10_bridge: parameter `payload`: " + why);
      payload_ = m;
    }
    tool_from_params_ = true;
  }
  state_.robot_id(p.robot_id);

  registers_ = p.command_path == "rtde_registers";
  // Commands for another robot on the shared (keyed) topics are not for this bridge: ignored, not refused.
  twist_in_.on_sample([this](const pbd::msg::TwistCommand& c, const pbd::SampleInfo&) {
    if (failed_ || (!c.robot_id().empty() && c.robot_id() != params().robot_id)) return;
    if (registers_) {
      std::array<double, 6> v{};
      double a = 0, t = 0;
      const CommandResult r = core_->check_twist(c, clock().now_ns(), v, a, t);
      if (!r.ok()) return note(r, "twist");
      if (send_registers(RegisterMode::SpeedL, v, a, t)) sent_.fetch_add(1);
      return;
    }
    line_.clear();
    const CommandResult r = core_->twist_to_script(c, clock().now_ns(), line_);
    if (!r.ok()) {
      note(r, "twist");
      return;
    }
    if (send_script(line_)) sent_.fetch_add(1);
  });
  joint_in_.on_sample([this](const pbd::msg::JointVelocityCommand& c, const pbd::SampleInfo&) {
    if (failed_ || (!c.robot_id().empty() && c.robot_id() != params().robot_id)) return;
    if (registers_) {
      std::array<double, 6> v{};
      double a = 0, t = 0;
      const CommandResult r = core_->check_joint_velocity(c, clock().now_ns(), v, a, t);
      if (!r.ok()) return note(r, "joint velocity");
      if (send_registers(RegisterMode::SpeedJ, v, a, t)) sent_.fetch_add(1);
      return;
    }
    line_.clear();
    const CommandResult r = core_->joint_velocity_to_script(c, clock().now_ns(), line_);
    if (!r.ok()) {
      note(r, "joint velocity");
      return;
    }
    if (send_script(line_)) sent_.fetch_add(1);
  });
  control_in_.on_sample([this](const pbd::msg::RobotControl& c, const pbd::SampleInfo&) { on_control(c); });

  connect();
}

void Ur10Bridge::connect() {
  const Params& p = params();
  failed_ = false;
  rtde::ClientConfig cfg;
  cfg.outputs = bridge_outputs();
  cfg.frequency = p.frequency;
  if (p.speed_slider) {
    cfg.inputs = {{"speed_slider_mask", "speed_slider_fraction"}};
  }
  program_running_ = false;
  if (registers_) {
    register_recipe_ = cfg.inputs.size();
    cfg.inputs.push_back(register_inputs(static_cast<int>(p.register_base)));
  }
  cfg.reply_timeout = std::max(0.5, p.connect_timeout_s);
  const double deadline = net::monotonic_now() + p.connect_timeout_s;
  const uint16_t rport = port(p.rtde_port);
  std::string err;
  int attempts = 0;
  for (;;) {
    ++attempts;
    rtde_ = std::make_unique<rtde::RtdeConnection>(cfg);
    const double left = std::max(0.05, deadline - net::monotonic_now());
    if (rtde_->open(p.host, rport, left, &err)) {
      break;
    }
    rtde::ClientEvent ev;
    while (rtde_->session().next_event(ev)) {
      if (ev.kind == rtde::ClientEvent::Kind::Error) err += "; " + ev.error.to_string();
    }
    rtde_.reset();
    if (net::monotonic_now() + p.reconnect_backoff_s >= deadline) {
      throw std::runtime_error("cannot connect to the RTDE interface at " + endpoint(p.host, rport) + " within " +
                               std::to_string(p.connect_timeout_s).substr(0, 4) + " s (" + std::to_string(attempts) +
                               " attempts): " + err);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(p.reconnect_backoff_s));
  }
  rtde::ClientEvent ev;
  while (rtde_->session().next_event(ev)) {
    if (ev.kind == rtde::ClientEvent::Kind::Text) log().info("controller: " + ev.text);
  }
  core_->bind(rtde_->session().output_recipe());
  const uint16_t sport = port(p.script_port);
  net::ConnectResult c = net::connect_tcp(p.host, sport, std::max(0.1, deadline - net::monotonic_now()));
  if (!c.ok()) {
    rtde_.reset();
    throw std::runtime_error("cannot connect to the URScript port " + endpoint(p.host, sport) + ": " + c.error);
  }
  script_ = std::move(c.socket);
  rtde_->session().on_data = [this](const std::vector<rtde::Value>& v) { publish(v); };
  last_data_s_ = net::monotonic_now();
  rtde_watch_ = ctx().watch_fd(rtde_->socket().fd(), pbd::FdReadable, [this](uint32_t) { on_rtde_readable(); });
  script_watch_ = ctx().watch_fd(script_.fd(), pbd::FdReadable, [this](uint32_t) { on_script_readable(); });
  const auto period = std::chrono::milliseconds(50);
  watchdog_ = ctx().every(period, [this] {
    if (!failed_ && net::monotonic_now() - last_data_s_ > params().data_timeout_s) {
      lost("no RTDE data package for " + std::to_string(params().data_timeout_s).substr(0, 4) + " s");
    }
  });
  connects_.fetch_add(1);
  connected_.store(true);
  if (tcp_ || payload_) send_tool();
  const auto& v = rtde_->session().controller_version();
  log().info("connected to " + p.host + " (URControl " + std::to_string(v.major) + "." + std::to_string(v.minor) +
             ", RTDE v" + std::to_string(rtde_->session().protocol()) + " at " + std::to_string(p.frequency).substr(0, 5) +
             " Hz, URScript on " + std::to_string(sport) + ", commands as " + p.command_path + "); idle until START");
}

void Ur10Bridge::publish(const std::vector<rtde::Value>& values) {
  last_data_s_ = net::monotonic_now();
  core_->fill_state(values, clock().now_ns(), rtde_->session().controller_version().major, state_);
  if (state_out_.write(state_) == pbd::WriteResult::Ok) {
    states_.fetch_add(1);
  }
  // rtde_registers: a program that stopped (protective stop, the pendant, a stop from another client) is
  // uploaded again with the next command. Judged only after it was seen running (packages the bridge reads
  // late may predate its start), or when it was not seen running 1 s of controller time after the upload.
  if (program_running_) {
    const bool playing = state_.runtime_state() == pbd::msg::RUNTIME_STATE_PLAYING && !state_.protective_stop();
    if (playing) {
      program_seen_playing_ = true;
    } else if (program_seen_playing_ || state_.controller_time_s() > program_upload_time_s_ + 1.0) {
      program_running_ = false;
      log().info(std::string("the register command program ") + (program_seen_playing_ ? "stopped" : "did not start") +
                 "; it is uploaded again with the next command");
    }
  }
}

bool Ur10Bridge::upload_program() {
  // A new epoch and a hold package first (mode 0, zero velocity, no horizon), then the program that knows both:
  // whatever the registers held before is never applied, a command written before the program runs is.
  if (register_epoch_ == 0) {
    const uint64_t seed = static_cast<uint64_t>(clock().now_ns()) ^ (static_cast<uint64_t>(::getpid()) * 2654435761u);
    register_epoch_ = static_cast<int32_t>(seed % static_cast<uint64_t>(kMaxRegisterEpoch));
  }
  register_epoch_ = register_epoch_ % kMaxRegisterEpoch + 1;
  register_seq_ += 1;
  fill_register_inputs(rtde_->session().input_values(register_recipe_), RegisterMode::Hold, register_epoch_, register_seq_,
                       {}, 0, 0);
  if (!rtde_->session().send_inputs(register_recipe_) || !rtde_->flush(0.05)) {
    lost("RTDE connection to " + endpoint(params().host, port(params().rtde_port)) + " lost (register write failed)");
    return false;
  }
  if (!send_script(register_program(static_cast<int>(params().register_base), register_epoch_, register_seq_))) return false;
  program_running_ = true;
  program_seen_playing_ = false;
  program_upload_time_s_ = state_.controller_time_s();
  program_uploads_.fetch_add(1);
  return true;
}

bool Ur10Bridge::send_registers(RegisterMode mode, const std::array<double, 6>& v, double a, double t) {
  if (!rtde_) return false;
  if (!program_running_ && !upload_program()) return false;
  register_seq_ += 1;
  fill_register_inputs(rtde_->session().input_values(register_recipe_), mode, register_epoch_, register_seq_, v, a, t);
  if (!rtde_->session().send_inputs(register_recipe_) || !rtde_->flush(0.05)) {
    lost("RTDE connection to " + endpoint(params().host, port(params().rtde_port)) + " lost (register write failed)");
    return false;
  }
  return true;
}

bool Ur10Bridge::script_replaces_program(const std::string& text) {
  program_running_ = false;   // a line statement or a `def` aborts the register program
  return send_script(text);
}

void Ur10Bridge::on_rtde_readable() {
  if (failed_ || !rtde_) return;
  const bool ok = rtde_->pump(0.0);
  rtde::ClientEvent ev;
  std::string fatal;
  while (rtde_->session().next_event(ev)) {
    if (ev.kind == rtde::ClientEvent::Kind::Text) {
      log().info("controller: " + ev.text);
    } else if (ev.kind == rtde::ClientEvent::Kind::Error && ev.error.fatal) {
      fatal = ev.error.to_string();
    }
  }
  if (!ok || !fatal.empty()) {
    lost("RTDE connection to " + endpoint(params().host, port(params().rtde_port)) + " lost" +
         (fatal.empty() ? std::string(" (closed by the controller)") : ": " + fatal));
  }
}

void Ur10Bridge::on_script_readable() {
  if (failed_ || !script_.valid()) return;
  for (;;) {   // the real-time / secondary port streams state packets: read and drop them
    const net::IoResult r = net::recv_some(script_, drain_, sizeof drain_);
    if (r.status == net::IoResult::Status::Ok && r.bytes > 0) continue;
    if (r.status == net::IoResult::Status::WouldBlock) return;
    lost("URScript connection to " + endpoint(params().host, port(params().script_port)) + " lost");
    return;
  }
}

void Ur10Bridge::lost(const std::string& why) {
  if (failed_) return;
  failed_ = true;
  started_.store(false);
  connected_.store(false);
  if (core_) core_->set_started(false);
  ctx().arm_motion(false);
  ctx().fail(why);   // the runtime cancels the watches; recovery reconnects through on_cleanup / on_configure
}

bool Ur10Bridge::send_script(const std::string& text) {
  if (!script_.valid()) return false;
  if (!net::send_all(script_, text.data(), text.size(), 0.05)) {
    lost("URScript connection to " + endpoint(params().host, port(params().script_port)) + " lost (send failed)");
    return false;
  }
  return true;
}

void Ur10Bridge::stop_arm() {
  line_.clear();
  urscript::stopl(line_, params().stop_acceleration);
  script_replaces_program(line_);
}

void Ur10Bridge::note(const CommandResult& r, const char* what) {
  refused_.fetch_add(1);
  switch (r.status) {
    case CommandStatus::NotStarted: refused_not_started_.fetch_add(1); break;
    case CommandStatus::NonFinite: refused_non_finite_.fetch_add(1); break;
    case CommandStatus::OverLimit: refused_over_limit_.fetch_add(1); break;
    case CommandStatus::Stale: refused_stale_.fetch_add(1); break;
    default: refused_other_.fetch_add(1); break;
  }
  // Log the first refusal and then every 1000th (no log flood at the command rate).
  if (refused_logged_++ % 1000 == 0 && r.status != CommandStatus::NotStarted) {
    log().warn(std::string(what) + " command refused: " + r.to_string() + " (" + std::to_string(refused_.load()) +
               " refused so far)");
  }
}

void Ur10Bridge::on_activate() {
  core_->set_started(false);
  started_.store(false);
  stop_arm();   // hold still until an explicit START
}

void Ur10Bridge::on_deactivate() {
  core_->set_started(false);
  started_.store(false);
  ctx().arm_motion(false);
  if (!failed_) stop_arm();
}

void Ur10Bridge::disconnect() {
  if (rtde_) rtde_->close();
  rtde_.reset();
  script_.close();
  rtde_watch_ = script_watch_ = watchdog_ = 0;
  connected_.store(false);
}

void Ur10Bridge::on_cleanup() { disconnect(); }

void Ur10Bridge::on_shutdown() {
  disconnect();
  log().info("published " + std::to_string(states_.load()) + " states, sent " + std::to_string(sent_.load()) +
             " commands, refused " + std::to_string(refused_.load()));
}

bool Ur10Bridge::dashboard(const std::string& command, std::string& reply) {
  const Params& p = params();
  const uint16_t dport = port(p.dashboard_port);
  net::ConnectResult c = net::connect_tcp(p.host, dport, 1.0);
  if (!c.ok()) {
    reply = c.error;
    return false;
  }
  std::string got;
  auto read_line = [&](std::string& line) {
    const double until = net::monotonic_now() + 1.0;
    for (;;) {
      const size_t nl = got.find('\n');
      if (nl != std::string::npos) {
        line = got.substr(0, nl);
        got.erase(0, nl + 1);
        return true;
      }
      const double left = until - net::monotonic_now();
      if (left <= 0 || !net::wait_readable(c.socket, left)) return false;
      char buf[512];
      const net::IoResult r = net::recv_some(c.socket, buf, sizeof buf);
      if (r.status == net::IoResult::Status::Ok && r.bytes > 0) {
        got.append(buf, r.bytes);
      } else if (r.status != net::IoResult::Status::WouldBlock) {
        return false;
      }
    }
  };
  std::string greeting;
  if (!read_line(greeting)) {
    reply = "no greeting from the dashboard at " + endpoint(p.host, dport);
    return false;
  }
  const std::string line = command + "\n";
  if (!net::send_all(c.socket, line.data(), line.size(), 1.0) || !read_line(reply)) {
    reply = "no reply from the dashboard at " + endpoint(p.host, dport);
    return false;
  }
  return true;
}

void Ur10Bridge::on_control(const pbd::msg::RobotControl& c) {
  if (failed_) return;
  if (!c.robot_id().empty() && c.robot_id() != params().robot_id) return;
  controls_.fetch_add(1);
  const Params& p = params();
  switch (c.command()) {
    case pbd::msg::ROBOT_START:
      if (core_->freedrive()) {
        return refuse_control("START refused: the arm is in freedrive");
      }
      if (registers_ && !upload_program()) return;   // the program is in place before anything counts as started
      core_->set_started(true);
      started_.store(true);
      ctx().arm_motion(true);
      log().info("started: velocity commands accepted");
      return;
    case pbd::msg::ROBOT_STOP:
      core_->set_started(false);
      started_.store(false);
      ctx().arm_motion(false);
      stop_arm();   // a motion command: it also ends a script freedrive
      core_->set_script_freedrive(false);
      log().info("stopped");
      return;
    case pbd::msg::ROBOT_FREEDRIVE_ON: {
      core_->set_started(false);
      started_.store(false);
      ctx().arm_motion(false);
      std::string body;
      urscript::freedrive_mode(body);
      body += "while True:\nsync()\nend\n";
      if (script_replaces_program(urscript::program("pbd_freedrive", body))) {
        core_->set_script_freedrive(true);
        log().info("freedrive on (velocity commands refused)");
      }
      return;
    }
    case pbd::msg::ROBOT_FREEDRIVE_OFF: {
      std::string body;
      urscript::end_freedrive_mode(body);
      if (script_replaces_program(urscript::program("pbd_end_freedrive", body))) {
        core_->set_script_freedrive(false);
        log().info("freedrive off; idle until START");
      }
      return;
    }
    case pbd::msg::ROBOT_UNLOCK_PROTECTIVE_STOP: {
      std::string reply;
      const bool ok = dashboard("unlock protective stop", reply);
      (ok ? log().info("unlock protective stop: " + reply) : log().warn("unlock protective stop failed: " + reply));
      return;
    }
    case pbd::msg::ROBOT_SPEED_SLIDER: {
      const double f = c.value();
      if (!p.speed_slider || !std::isfinite(f) || f < 0 || f > 1) {
        return refuse_control("SPEED_SLIDER refused: value " + std::to_string(f) +
                              (p.speed_slider ? " outside [0, 1]" : " (speed_slider is off)"));
      }
      auto& in = rtde_->session().input_values(0);
      in[0] = rtde::Value::of_uint32(1);
      in[1] = rtde::Value::of_double(f);
      if (!rtde_->session().send_inputs(0) || !rtde_->flush(0.05)) log().warn("SPEED_SLIDER: RTDE input not sent");
      return;
    }
    case pbd::msg::ROBOT_MOVE_JOINTS:
    case pbd::msg::ROBOT_MOVE_LINEAR: {
      if (!core_->started() || core_->freedrive()) {
        return refuse_control("move refused: not started (or in freedrive)");
      }
      line_.clear();
      urscript::Status st;
      if (c.command() == pbd::msg::ROBOT_MOVE_JOINTS) {
        const auto& q = c.joints();
        st = urscript::movej(line_, {q[0], q[1], q[2], q[3], q[4], q[5]}, p.joint_acceleration, p.move_joint_speed);
      } else {
        const auto& ps = c.pose().position();
        const auto& r = c.pose().rotation();
        st = urscript::movel(line_, {ps.x(), ps.y(), ps.z(), r.x(), r.y(), r.z()}, p.linear_acceleration, p.move_linear_speed);
      }
      if (!st.ok()) {
        return refuse_control("move refused: " + st.to_string());
      }
      script_replaces_program(line_);
      return;
    }
    case pbd::msg::ROBOT_SET_TCP: {
      const auto& ps = c.tcp_offset().position();
      const auto& r = c.tcp_offset().rotation();
      const std::array<double, 6> t{ps.x(), ps.y(), ps.z(), r.x(), r.y(), r.z()};
      const std::string why = check_tcp(t);
      if (!why.empty()) return refuse_control("SET_TCP refused: " + why);
      tcp_ = t;
      send_tool();
      return;
    }
    case pbd::msg::ROBOT_SET_PAYLOAD: {
      const auto& g = c.payload_cog();
      const std::array<double, 4> m{c.payload_mass(), g.x(), g.y(), g.z()};
      const std::string why = check_payload(m, p.model);
      if (!why.empty()) return refuse_control("SET_PAYLOAD refused: " + why);
      payload_ = m;
      send_tool();
      return;
    }
    case pbd::msg::ROBOT_POWER_ON:
      power("power on");
      return;
    case pbd::msg::ROBOT_POWER_OFF:
      core_->set_started(false);
      started_.store(false);
      ctx().arm_motion(false);
      stop_arm();
      core_->set_script_freedrive(false);
      power("power off");
      return;
    case pbd::msg::ROBOT_BRAKE_RELEASE:
      power("brake release");
      return;
  }
  refuse_control("unknown robot/control command " + std::to_string(static_cast<int>(c.command())));
}

void Ur10Bridge::refuse_control(const std::string& why) {
  controls_refused_.fetch_add(1);
  log().warn(why);
}

void Ur10Bridge::power(const char* command) {
  std::string reply;
  const bool ok = dashboard(command, reply);
  (ok ? log().info(std::string(command) + ": " + reply) : log().warn(std::string(command) + " failed: " + reply));
  if (!ok) controls_refused_.fetch_add(1);
}

bool Ur10Bridge::send_tool() {
  // A secondary program: it runs beside whatever program runs (a `def` would abort it) and moves nothing.
  std::string text = "sec pbd_tool():\n";
  urscript::Status st;
  if (tcp_) st = urscript::set_tcp(text, *tcp_);
  if (st.ok() && payload_) st = urscript::set_payload(text, (*payload_)[0], {(*payload_)[1], (*payload_)[2], (*payload_)[3]});
  if (!st.ok()) {
    refuse_control("tool settings not sent: " + st.to_string());
    return false;
  }
  text += "end\n";
  if (!send_script(text)) return false;
  tool_updates_.fetch_add(1);
  log().info(std::string("tool settings sent:") + (tcp_ ? " set_tcp" : "") + (payload_ ? " set_payload" : ""));
  return true;
}

Ur10BridgeStats Ur10Bridge::stats() const {
  Ur10BridgeStats s;
  s.states = states_.load();
  s.commands_sent = sent_.load();
  s.commands_refused = refused_.load();
  s.refused_not_started = refused_not_started_.load();
  s.refused_non_finite = refused_non_finite_.load();
  s.refused_over_limit = refused_over_limit_.load();
  s.refused_stale = refused_stale_.load();
  s.refused_other = refused_other_.load();
  s.controls = controls_.load();
  s.controls_refused = controls_refused_.load();
  s.tool_updates = tool_updates_.load();
  s.connects = connects_.load();
  s.program_uploads = program_uploads_.load();
  s.started = started_.load();
  s.connected = connected_.load();
  return s;
}

}  // namespace pbd::ur10

PBD_REGISTER_COMPONENT(pbd::ur10::Ur10Bridge)
