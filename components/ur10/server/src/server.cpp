#include "pbd/ursim/server.hpp"

#include "fields.hpp"
#include "pbd/ur10/dashboard.hpp"
#include "pbd/ur10/framer.hpp"
#include "pbd/ur10/primary.hpp"
#include "pbd/ur10/realtime.hpp"
#include "pbd/ur10/rtde.hpp"
#include "pbd/ur10/rtde_fields.hpp"
#include "pbd/ur10/socket.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <poll.h>
#include <stdexcept>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>
#include <unordered_map>
#include <vector>

namespace pbd::ursim {

namespace rtde = pbd::ur10::rtde;
namespace net = pbd::ur10::net;
namespace prim = pbd::ur10::primary;
namespace rt = pbd::ur10::realtime;
using detail::InputSlot;
using detail::OutputSlot;

namespace {

enum class Kind : uint8_t { Dashboard, Primary, Secondary, Realtime, Rtde };
constexpr int kKinds = 5;
constexpr uint16_t kStandardPort[kKinds] = {29999, 30001, 30002, 30003, 30004};
constexpr std::size_t kReadChunk = 65536;
constexpr std::size_t kMaxReadPerPoll = 4 * kReadChunk;   // fairness: a flooding client cannot starve others

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// The code part of a URScript line (without a trailing # comment outside string literals), trimmed.
std::string_view code_of(std::string_view line) {
  bool in_string = false;
  for (std::size_t k = 0; k < line.size(); ++k) {
    if (line[k] == '"') in_string = !in_string;
    if (line[k] == '#' && !in_string) return trim(line.substr(0, k));
  }
  return trim(line);
}

bool starts_word(std::string_view s, std::string_view w) {
  return s.size() > w.size() && s.substr(0, w.size()) == w && (s[w.size()] == ' ' || s[w.size()] == '\t');
}

bool is_streaming_command(std::string_view text) {
  static constexpr std::string_view kFns[] = {"speedl(", "speedj(", "servoj(", "stopl(", "stopj("};
  for (auto f : kFns) {
    if (text.find(f) != std::string_view::npos) return true;
  }
  return false;
}

struct OutputRecipe {
  rtde::Recipe recipe;
  std::vector<OutputSlot> slots;
  std::vector<rtde::Value> values;
  double period = 0;     // [s] of simulated time
  double next_due = 0;   // [s] of simulated time
};

struct InputRecipe {
  rtde::Recipe recipe;
  std::vector<InputSlot> slots;
  std::vector<rtde::Value> values;
};

struct Client {
  uint64_t id = 0;
  Kind kind = Kind::Dashboard;
  net::Socket sock;
  std::vector<uint8_t> out;
  std::size_t out_off = 0;
  bool close_after_flush = false;
  bool dead = false;
  // text ports (dashboard lines, URScript)
  ur10::LineFramer lines{65536};
  std::string program;   // a def/sec program being received
  int depth = 0;
  // RTDE
  ur10::Framer framer = ur10::Framer::rtde(65535);
  int protocol = 1;
  std::vector<OutputRecipe> outputs;
  std::vector<InputRecipe> inputs;
  uint8_t next_output_id = 1, next_input_id = 1;
  bool started = false;

  std::size_t pending() const { return out.size() - out_off; }
};

double now_s() { return net::monotonic_now(); }

}  // namespace

struct Server::Impl {
  Controller& ctl;
  ServerConfig cfg;
  Ports ports;
  ServerStats stats;
  net::Socket listeners[kKinds];
  int wake_fd = -1;
  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<Client>> clients;
  uint64_t next_client_id = 1;
  std::unordered_map<std::string, uint64_t> input_owner;   // RTDE input name → client id
  uint64_t cmd_seq = 0, emitted_cmd_seq = 0;
  double next_primary_due = 0;
  uint32_t major = 3;
  prim::Series series = prim::Series::CB3;
  // Scratch buffers, reused (no allocation once warm).
  std::vector<pollfd> pfds;
  std::vector<uint8_t> scratch;
  prim::RobotState pstate;
  rt::State rstate;
  uint8_t readbuf[kReadChunk];

  Impl(Controller& c, ServerConfig conf) : ctl(c), cfg(std::move(conf)) {}

  // ---------- setup ----------
  void open() {
    const double rate = 1.0 / ctl.period();
    if (cfg.port_base < -1 || cfg.port_base > 65535 - 30004) {
      throw std::invalid_argument("ursim server: port_base = " + std::to_string(cfg.port_base) + " is outside [-1, " +
                                  std::to_string(65535 - 30004) + "] (-1: ephemeral ports)");
    }
    if (cfg.max_send_buffer < 65536) {
      throw std::invalid_argument("ursim server: max_send_buffer = " + std::to_string(cfg.max_send_buffer) + " bytes is below 65536");
    }
    if (cfg.max_clients_per_port < 1) throw std::invalid_argument("ursim server: max_clients_per_port = 0 (at least 1)");
    if (!(cfg.primary_rate > 0 && cfg.primary_rate <= rate + 1e-9)) {
      throw std::invalid_argument("ursim server: primary_rate = " + std::to_string(cfg.primary_rate) + " Hz is outside (0, " +
                                  std::to_string(rate) + "] (the controller rate)");
    }
    if (cfg.max_script_bytes < 1024) throw std::invalid_argument("ursim server: max_script_bytes = " + std::to_string(cfg.max_script_bytes) + " is below 1024");
    major = ctl.version()[0];
    series = ctl.model() == Model::UR10e ? prim::Series::ESeries : prim::Series::CB3;
    uint16_t* bound[kKinds] = {&ports.dashboard, &ports.primary, &ports.secondary, &ports.realtime, &ports.rtde};
    for (int k = 0; k < kKinds; ++k) {
      const uint16_t port = cfg.port_base < 0 ? 0 : static_cast<uint16_t>(kStandardPort[k] + cfg.port_base);
      listeners[k] = net::listen_tcp(cfg.address, port, 16);
      *bound[k] = net::local_port(listeners[k]);
    }
    wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    scratch.reserve(1 << 16);
    init_primary_constants();
    next_primary_due = ctl.state().timestamp;
  }

  void init_primary_constants() {
    prim::Vec6 a, d, alpha;
    prim::ur10_dh(series, a, d, alpha);
    pstate.kinematics.dh_a = a;
    pstate.kinematics.dh_d = d;
    pstate.kinematics.dh_alpha = alpha;
    pstate.kinematics.dh_theta = {};
    auto& c = pstate.configuration;
    c.dh_a = a;
    c.dh_d = d;
    c.dh_alpha = alpha;
    c.dh_theta = {};
    const double two_pi = 2 * M_PI;
    for (int k = 0; k < 6; ++k) {
      c.joint_min_limit[k] = -two_pi;
      c.joint_max_limit[k] = two_pi;
      c.joint_max_speed[k] = k < 2 ? 2.0 * M_PI / 3.0 : M_PI;   // 120 deg/s base and shoulder, 180 deg/s others
      c.joint_max_acceleration[k] = 40.0;
    }
    c.robot_type = 2;   // UR10
    c.robot_sub_type = series == prim::Series::ESeries ? 1 : 0;
    c.controller_box_type = series == prim::Series::ESeries ? 3 : 1;
  }

  // ---------- output queueing ----------
  void drop(Client& c, std::atomic<uint64_t>& counter) {
    if (c.dead) return;
    c.dead = true;
    ++counter;
  }

  void flush(Client& c) {
    while (!c.dead && c.pending() > 0) {
      const net::IoResult r = net::send_some(c.sock, c.out.data() + c.out_off, c.pending());
      if (r.status == net::IoResult::Status::Ok) {
        c.out_off += r.bytes;
        continue;
      }
      if (r.status == net::IoResult::Status::WouldBlock) break;
      drop(c, stats.clients_closed);
      return;
    }
    if (c.out_off == c.out.size()) {
      c.out.clear();
      c.out_off = 0;
      if (c.close_after_flush) drop(c, stats.clients_closed);
    } else if (c.out_off > 65536 && c.out_off * 2 > c.out.size()) {
      c.out.erase(c.out.begin(), c.out.begin() + static_cast<std::ptrdiff_t>(c.out_off));
      c.out_off = 0;
    }
  }

  void queue(Client& c, const uint8_t* data, std::size_t n) {
    if (c.dead) return;
    if (c.pending() + n > cfg.max_send_buffer) {
      drop(c, stats.clients_dropped_slow);
      return;
    }
    c.out.insert(c.out.end(), data, data + n);
    flush(c);
  }
  void queue(Client& c, const std::vector<uint8_t>& v) { queue(c, v.data(), v.size()); }
  void queue_line(Client& c, std::string_view line) {
    scratch.clear();
    scratch.insert(scratch.end(), line.begin(), line.end());
    scratch.push_back('\n');
    queue(c, scratch);
  }

  // ---------- accepting ----------
  void accept_on(int k) {
    for (;;) {
      net::Socket s = net::accept_tcp(listeners[k]);
      if (!s.valid()) return;
      const Kind kind = static_cast<Kind>(k);
      const std::size_t n = static_cast<std::size_t>(std::count_if(clients.begin(), clients.end(), [&](const auto& c) { return c->kind == kind && !c->dead; }));
      if (n >= cfg.max_clients_per_port) {
        ++stats.clients_refused;
        continue;   // closed by the Socket destructor
      }
      auto c = std::make_unique<Client>();
      c->id = next_client_id++;
      c->kind = kind;
      c->sock = std::move(s);
      ++stats.clients_accepted;
      Client& ref = *c;
      clients.push_back(std::move(c));
      on_connect(ref);
    }
  }

  void on_connect(Client& c) {
    if (c.kind == Kind::Dashboard) {
      queue_line(c, ur10::dashboard::kGreeting);
    } else if (c.kind == Kind::Primary || c.kind == Kind::Secondary) {
      const auto v = ctl.version();
      prim::VersionMessage vm;
      vm.timestamp = static_cast<uint64_t>(std::llround(ctl.state().timestamp * 1e6));
      vm.project_name = "URControl";
      vm.major = static_cast<uint8_t>(v[0]);
      vm.minor = static_cast<uint8_t>(v[1]);
      vm.bugfix = static_cast<int32_t>(v[2]);
      vm.build = static_cast<int32_t>(v[3]);
      vm.build_date = "01-01-2021, 12:00:00";
      scratch.clear();
      prim::encode_version(scratch, vm);
      queue(c, scratch);
    }
  }

  // ---------- reading ----------
  void read_client(Client& c) {
    std::size_t total = 0;
    while (!c.dead && total < kMaxReadPerPoll) {
      const net::IoResult r = net::recv_some(c.sock, readbuf, sizeof readbuf);
      if (r.status == net::IoResult::Status::WouldBlock) return;
      if (r.status != net::IoResult::Status::Ok || r.bytes == 0) {
        drop(c, stats.clients_closed);
        return;
      }
      total += r.bytes;
      if (c.kind == Kind::Rtde) feed_rtde(c, readbuf, r.bytes);
      else feed_text(c, reinterpret_cast<const char*>(readbuf), r.bytes);
    }
  }

  void feed_text(Client& c, const char* data, std::size_t n) {
    while (n > 0 && !c.dead) {
      const std::size_t k = c.lines.feed(data, n);
      data += k;
      n -= k;
      const char* line;
      std::size_t len;
      ur10::FrameStatus st;
      while (!c.dead && (st = c.lines.next(line, len)) == ur10::FrameStatus::Package) {
        if (c.kind == Kind::Dashboard) on_dashboard_line(c, std::string_view(line, len));
        else on_script_line(c, std::string_view(line, len));
      }
      if (c.lines.broken()) {
        drop(c, stats.clients_dropped_bad);
        return;
      }
      if (k == 0 && n > 0) {
        drop(c, stats.clients_dropped_bad);
        return;
      }
    }
  }

  void on_dashboard_line(Client& c, std::string_view line) {
    ++stats.dashboard_commands;
    const std::string reply = ctl.dashboard(trim(line));
    queue_line(c, reply);
    if (ur10::dashboard::parse_command(line).command == ur10::dashboard::Command::Quit) {
      c.close_after_flush = true;
      flush(c);
    }
    forward_messages();
  }

  void submit(Client& c, std::string_view text) {
    ++stats.scripts;
    if (is_streaming_command(text)) {
      ++cmd_seq;
      ++stats.commands;
    }
    ctl.submit_script(text, c.kind == Kind::Primary ? 30001 : c.kind == Kind::Secondary ? 30002 : 30003);
    forward_messages();
  }

  void on_script_line(Client& c, std::string_view line) {
    const std::string_view code = code_of(line);
    if (c.depth == 0) {
      if (code.empty()) return;
      if ((starts_word(code, "def") || starts_word(code, "sec")) && code.back() == ':') {
        c.program.assign(line.data(), line.size());
        c.program += '\n';
        c.depth = 1;
        return;
      }
      submit(c, line);
      return;
    }
    if (c.program.size() + line.size() + 1 > cfg.max_script_bytes) {
      drop(c, stats.clients_dropped_bad);
      return;
    }
    c.program.append(line.data(), line.size());
    c.program += '\n';
    if (!code.empty() && code.back() == ':' && !starts_word(code, "elif") && code != "else:" && !starts_word(code, "else")) ++c.depth;
    if (code == "end" && --c.depth == 0) {
      std::string prog;
      prog.swap(c.program);
      submit(c, prog);
    }
  }

  // ---------- RTDE ----------
  void feed_rtde(Client& c, const uint8_t* data, std::size_t n) {
    while (n > 0 && !c.dead) {
      const std::size_t k = c.framer.feed(data, n);
      data += k;
      n -= k;
      const uint8_t* pkg;
      std::size_t size;
      while (!c.dead && c.framer.next(pkg, size) == ur10::FrameStatus::Package) on_rtde(c, pkg, size);
      if (c.framer.broken() || (k == 0 && n > 0)) {
        drop(c, stats.clients_dropped_bad);
        return;
      }
    }
  }

  void on_rtde(Client& c, const uint8_t* pkg, std::size_t n) {
    ++stats.rtde_packages_in;
    rtde::PackageView pv;
    if (!rtde::parse_package(pkg, n, pv).ok()) {
      ++stats.rtde_bad_packages;
      return;
    }
    rtde::ClientPackage p;
    if (!rtde::decode_client_package(pv, c.protocol, p).ok()) {
      ++stats.rtde_bad_packages;
      // A setup whose list does not decode still gets its reply, so that a client waiting for it learns.
      if (pv.type == 'O') reply_outputs_failed(c);
      if (pv.type == 'I') {
        scratch.clear();
        rtde::encode_setup_inputs_reply(scratch, 0, "");
        queue(c, scratch);
      }
      return;
    }
    scratch.clear();
    switch (p.type) {
      case rtde::PackageType::RequestProtocolVersion: {
        const bool ok = p.protocol_version == 1 || p.protocol_version == 2;
        if (ok) c.protocol = p.protocol_version;
        rtde::encode_protocol_version_reply(scratch, ok);
        break;
      }
      case rtde::PackageType::GetUrcontrolVersion: {
        const auto v = ctl.version();
        rtde::encode_urcontrol_version_reply(scratch, {v[0], v[1], v[2], v[3]});
        break;
      }
      case rtde::PackageType::SetupOutputs: setup_outputs(c, p); return;
      case rtde::PackageType::SetupInputs: setup_inputs(c, p); return;
      case rtde::PackageType::Start: {
        const bool ok = !c.outputs.empty() || !c.inputs.empty();
        if (ok) {
          c.started = true;
          for (auto& o : c.outputs) o.next_due = ctl.state().timestamp + o.period;   // first package one period after start
        }
        rtde::encode_start_reply(scratch, ok);
        break;
      }
      case rtde::PackageType::Pause:
        c.started = false;
        rtde::encode_pause_reply(scratch, true);
        break;
      case rtde::PackageType::DataPackage: on_input_data(c, p); return;
      case rtde::PackageType::TextMessage: return;   // accepted and ignored (the controller logs it)
    }
    queue(c, scratch);
  }

  void reply_outputs_failed(Client& c) {
    scratch.clear();
    rtde::encode_setup_outputs_reply(scratch, c.protocol, 0, "");
    queue(c, scratch);
  }

  void setup_outputs(Client& c, const rtde::ClientPackage& p) {
    const double rate = 1.0 / ctl.period();
    const std::vector<std::string> names = rtde::split_names(p.names);
    std::string types;
    bool ok = !names.empty() && !c.started;
    OutputRecipe r;
    std::vector<rtde::Field> fields;
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (k) types += ',';
      const rtde::FieldInfo* f = rtde::find_field(names[k], rtde::Direction::Output);
      if (!f || !rtde::available(*f, major)) {
        types += rtde::kNotFound;
        ok = false;
        continue;
      }
      types += rtde::type_name(f->type);
      fields.push_back({f->name, f->type});
      r.slots.push_back(detail::output_slot(*f));
    }
    if (c.started) types.clear();   // no setup while started: refused with recipe id 0
    uint8_t id = 0;
    if (ok) {
      if (c.protocol < 2) {
        c.outputs.clear();   // v1: one output recipe, replaced by a new setup
        c.next_output_id = 1;
      }
      id = c.next_output_id++;
      r.recipe = rtde::Recipe(id, std::move(fields));
      r.values = r.recipe.make_values();
      const double f = c.protocol >= 2 ? std::min(p.frequency, rate) : rate;
      r.period = 1.0 / f;
      r.next_due = ctl.state().timestamp;
      c.outputs.push_back(std::move(r));
    }
    scratch.clear();
    rtde::encode_setup_outputs_reply(scratch, c.protocol, id, types);
    queue(c, scratch);
  }

  void setup_inputs(Client& c, const rtde::ClientPackage& p) {
    const std::vector<std::string> names = rtde::split_names(p.names);
    std::string types;
    bool ok = !names.empty() && !c.started;
    InputRecipe r;
    std::vector<rtde::Field> fields;
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (k) types += ',';
      const rtde::FieldInfo* f = rtde::find_field(names[k], rtde::Direction::Input);
      if (!f || !rtde::available(*f, major)) {
        types += rtde::kNotFound;
        ok = false;
        continue;
      }
      const auto it = input_owner.find(f->name);
      if (it != input_owner.end() && it->second != c.id) {
        types += rtde::kInUse;
        ok = false;
        continue;
      }
      types += rtde::type_name(f->type);
      fields.push_back({f->name, f->type});
      r.slots.push_back(detail::input_slot(*f));
    }
    if (c.started) types.clear();
    uint8_t id = 0;
    if (ok && c.next_input_id != 0) {
      id = c.next_input_id++;
      for (const auto& f : fields) input_owner[f.name] = c.id;
      r.recipe = rtde::Recipe(id, std::move(fields));
      r.values = r.recipe.make_values();
      c.inputs.push_back(std::move(r));
    }
    scratch.clear();
    rtde::encode_setup_inputs_reply(scratch, id, types);
    queue(c, scratch);
  }

  void on_input_data(Client& c, const rtde::ClientPackage& p) {
    for (auto& r : c.inputs) {
      if (r.recipe.id() != p.recipe_id) continue;
      if (!rtde::decode_values(p.data, p.data_size, r.recipe, r.values.data()).ok()) {
        ++stats.rtde_bad_packages;
        return;
      }
      Inputs& in = ctl.inputs();
      bool command = false;
      for (std::size_t k = 0; k < r.slots.size(); ++k) {
        const bool changed = r.slots[k].set(in, r.slots[k].index, r.values[k]);
        command = command || (r.slots[k].is_register && (changed || cfg.command_on_any_input));
      }
      if (command) {
        ++cmd_seq;
        ++stats.commands;
      }
      return;
    }
    ++stats.rtde_bad_packages;   // no such input recipe on this connection
  }

  void release(Client& c) {
    if (c.kind != Kind::Rtde) return;
    for (auto it = input_owner.begin(); it != input_owner.end();) {
      if (it->second == c.id) it = input_owner.erase(it);
      else ++it;
    }
  }

  // ---------- controller messages ----------
  void forward_messages() {
    std::vector<Message> msgs = ctl.take_messages();
    if (msgs.empty()) return;
    for (const Message& m : msgs) {
      for (auto& cp : clients) {
        Client& c = *cp;
        if (c.dead) continue;
        if (c.kind == Kind::Rtde && c.started) {
          scratch.clear();
          rtde::encode_text(scratch, c.protocol, m.text, m.source, static_cast<rtde::Level>(m.level));
          queue(c, scratch);
        } else if (c.kind == Kind::Primary) {
          prim::RobotMessage rm;
          rm.timestamp = static_cast<uint64_t>(std::llround(std::max(0.0, m.timestamp) * 1e6));
          rm.source = -2;
          rm.text = m.text;
          switch (m.level) {
            case Message::Level::Exception: rm.type = prim::RobotMessageType::RuntimeException; break;
            case Message::Level::Error: rm.type = prim::RobotMessageType::ErrorCode; rm.report_level = 4; break;
            case Message::Level::Warning: rm.type = prim::RobotMessageType::ErrorCode; rm.report_level = 2; break;
            case Message::Level::Info: rm.type = prim::RobotMessageType::Text; break;
          }
          scratch.clear();
          prim::encode_robot_message(scratch, rm);
          queue(c, scratch);
        }
      }
    }
  }

  // ---------- emission ----------
  void fill_primary(const State& s) {
    auto& m = pstate.mode;
    m.timestamp = static_cast<uint64_t>(std::llround(std::max(0.0, s.timestamp) * 1e6));
    m.real_robot_connected = true;
    m.real_robot_enabled = true;
    m.robot_power_on = s.robot_mode >= 4;
    m.emergency_stopped = s.safety_mode == 6 || s.safety_mode == 7;
    m.protective_stopped = s.safety_mode == 3;
    m.program_running = s.program_running;
    m.program_paused = s.runtime_state == 3 || s.runtime_state == 4;
    m.robot_mode = static_cast<uint8_t>(std::max(0, s.robot_mode));
    m.control_mode = s.freedrive ? 1 : 0;
    m.target_speed_fraction = s.target_speed_fraction;
    m.speed_scaling = s.speed_scaling;
    m.target_speed_fraction_limit = 1;
    for (std::size_t k = 0; k < 6; ++k) {
      auto& j = pstate.joints.joints[k];
      j.q_actual = s.actual_q[k];
      j.q_target = s.target_q[k];
      j.qd_actual = s.actual_qd[k];
      j.i_actual = static_cast<float>(s.actual_current[k]);
      j.v_actual = static_cast<float>(s.actual_joint_voltage[k]);
      j.t_motor = static_cast<float>(s.joint_temperatures[k]);
      j.t_micro = j.t_motor;
      j.mode = static_cast<uint8_t>(s.joint_mode[k]);
    }
    pstate.cartesian.tcp_pose = s.actual_TCP_pose;
    pstate.cartesian.tcp_offset = s.tcp_offset;
    auto& b = pstate.masterboard;
    b.digital_input_bits = static_cast<uint32_t>(s.actual_digital_input_bits);
    b.digital_output_bits = static_cast<uint32_t>(s.actual_digital_output_bits);
    b.robot_voltage_48v = static_cast<float>(s.actual_robot_voltage);
    b.robot_current = static_cast<float>(s.actual_robot_current);
    b.safety_mode = static_cast<uint8_t>(std::max(0, s.safety_mode));
    b.in_reduced_mode = s.safety_mode == 2;
    pstate.additional.freedrive_button_pressed = s.teach_button;
    pstate.additional.freedrive_button_enabled = true;
    pstate.force.wrench = s.actual_TCP_force;
  }

  void fill_realtime(const State& s) {
    rt::State& r = rstate;
    r.time = s.timestamp;
    r.q_target = s.target_q;
    r.qd_target = s.target_qd;
    r.qdd_target = s.target_qdd;
    r.i_target = s.target_current;
    r.m_target = s.target_moment;
    r.q_actual = s.actual_q;
    r.qd_actual = s.actual_qd;
    r.i_actual = s.actual_current;
    r.i_control = s.joint_control_output;
    r.tool_vector_actual = s.actual_TCP_pose;
    r.tcp_speed_actual = s.actual_TCP_speed;
    r.tcp_force = s.actual_TCP_force;
    r.tool_vector_target = s.target_TCP_pose;
    r.tcp_speed_target = s.target_TCP_speed;
    r.digital_input_bits = static_cast<double>(s.actual_digital_input_bits);
    r.motor_temperatures = s.joint_temperatures;
    r.controller_timer = s.actual_execution_time * 1e-3;
    r.robot_mode = s.robot_mode;
    for (std::size_t k = 0; k < 6; ++k) r.joint_modes[k] = s.joint_mode[k];
    r.safety_mode = s.safety_mode;
    r.tool_accelerometer = s.actual_tool_accelerometer;
    r.speed_scaling = s.speed_scaling;
    r.linear_momentum_norm = s.actual_momentum;
    r.v_main = s.actual_main_voltage;
    r.v_robot = s.actual_robot_voltage;
    r.i_robot = s.actual_robot_current;
    r.v_actual = s.actual_joint_voltage;
    r.digital_outputs = static_cast<double>(s.actual_digital_output_bits);
    r.program_state = s.runtime_state;
    r.safety_status = s.safety_status;
    r.payload_mass = s.payload;
    r.payload_cog = s.payload_cog;
  }

  void emit() {
    const State& s = ctl.state();
    const Inputs& in = ctl.inputs();
    const double t = s.timestamp;
    const double eps = 1e-6 * ctl.period();
    bool have_rt = false;
    bool sent_rtde = false;   // a state a commanding client reacts to went out (RTDE data; real-time without RTDE)
    bool primary_due = t + eps >= next_primary_due;
    if (primary_due) {
      next_primary_due += 1.0 / cfg.primary_rate;
      if (next_primary_due <= t) next_primary_due = t + 1.0 / cfg.primary_rate;
    }
    for (auto& cp : clients) {
      Client& c = *cp;
      if (c.dead) continue;
      switch (c.kind) {
        case Kind::Rtde:
          if (!c.started) break;
          for (auto& o : c.outputs) {
            if (t + eps < o.next_due) continue;
            for (std::size_t k = 0; k < o.slots.size(); ++k) o.slots[k].get(s, in, o.slots[k].index, o.values[k]);
            scratch.clear();
            rtde::encode_data(scratch, c.protocol >= 2, o.recipe, o.values.data());
            queue(c, scratch);
            ++stats.rtde_data_out;
            sent_rtde = true;
            o.next_due += o.period;
            if (o.next_due <= t) o.next_due = t + o.period;
          }
          break;
        case Kind::Realtime:
          if (!have_rt) {
            fill_realtime(s);
            have_rt = true;
          }
          scratch.clear();
          rt::encode(scratch, series == prim::Series::ESeries ? rt::Layout::ESeries : rt::Layout::CB3, rstate);
          queue(c, scratch);
          ++stats.realtime_out;
          break;
        case Kind::Primary:
        case Kind::Secondary:
          if (!primary_due) break;
          fill_primary(s);
          scratch.clear();
          prim::encode_robot_state(scratch, series, pstate);
          queue(c, scratch);
          ++stats.primary_out;
          break;
        case Kind::Dashboard: break;
      }
    }
    // A step that sent no state the client could answer (an RTDE recipe slower than the controller) does not
    // reset the wait: the command answering the last state sent still counts.
    if (sent_rtde || (have_rt && !any_rtde_running())) emitted_cmd_seq = cmd_seq;
  }

  bool any_rtde_running() const {
    for (const auto& c : clients) {
      if (c->kind == Kind::Rtde && c->started && !c->dead) return true;
    }
    return false;
  }

  void reap() {
    for (auto& c : clients) {
      if (c->dead) release(*c);
    }
    clients.erase(std::remove_if(clients.begin(), clients.end(), [](const auto& c) { return c->dead; }), clients.end());
  }

  void step() {
    ctl.step(ctl.period());
    ++stats.steps;
    forward_messages();
    emit();
    reap();
  }

  // ---------- I/O ----------
  void poll_io(double timeout_s) {
    pfds.clear();
    for (int k = 0; k < kKinds; ++k) pfds.push_back({listeners[k].fd(), POLLIN, 0});
    pfds.push_back({wake_fd, POLLIN, 0});
    const std::size_t nclients = clients.size();
    for (const auto& c : clients) {
      short ev = POLLIN;
      if (c->pending() > 0) ev |= POLLOUT;
      pfds.push_back({c->dead ? -1 : c->sock.fd(), ev, 0});
    }
    timespec ts{};
    const double t = std::max(0.0, timeout_s);
    ts.tv_sec = static_cast<time_t>(t);
    ts.tv_nsec = static_cast<long>((t - static_cast<double>(ts.tv_sec)) * 1e9);
    const int rc = ppoll(pfds.data(), pfds.size(), &ts, nullptr);
    if (rc <= 0) return;
    for (int k = 0; k < kKinds; ++k) {
      if (pfds[static_cast<std::size_t>(k)].revents & POLLIN) accept_on(k);
    }
    if (pfds[kKinds].revents & POLLIN) {
      uint64_t v;
      while (::read(wake_fd, &v, sizeof v) > 0) {
      }
    }
    for (std::size_t i = 0; i < nclients; ++i) {
      const short re = pfds[kKinds + 1 + i].revents;
      Client& c = *clients[i];
      if (c.dead || re == 0) continue;
      if (re & (POLLIN | POLLHUP | POLLERR)) read_client(c);
      if (!c.dead && (re & POLLOUT)) flush(c);
    }
    reap();
  }
};

Server::Server(Controller& controller, ServerConfig config) : impl_(std::make_unique<Impl>(controller, std::move(config))) {
  impl_->open();
}

Server::~Server() {
  if (impl_ && impl_->wake_fd >= 0) ::close(impl_->wake_fd);
}

const Ports& Server::ports() const { return impl_->ports; }
const ServerStats& Server::stats() const { return impl_->stats; }
Controller& Server::controller() { return impl_->ctl; }
double Server::time() const { return impl_->ctl.state().timestamp; }
uint64_t Server::command_sequence() const { return impl_->cmd_seq; }
std::size_t Server::client_count() const { return impl_->clients.size(); }
std::size_t Server::rtde_running_clients() const {
  return static_cast<std::size_t>(std::count_if(impl_->clients.begin(), impl_->clients.end(), [](const auto& c) { return c->kind == Kind::Rtde && c->started && !c->dead; }));
}

void Server::request_stop() {
  impl_->stop = true;
  const uint64_t one = 1;
  if (impl_->wake_fd >= 0) {
    const ssize_t r = ::write(impl_->wake_fd, &one, sizeof one);
    (void)r;
  }
}
bool Server::stop_requested() const { return impl_->stop; }

void Server::poll_io(double timeout_s) { impl_->poll_io(timeout_s); }

void Server::step_once() {
  impl_->poll_io(0);
  impl_->step();
}

bool Server::wait_for_command(double timeout_s) {
  const double deadline = now_s() + timeout_s;
  while (impl_->cmd_seq <= impl_->emitted_cmd_seq) {
    if (impl_->stop) return false;
    const double left = deadline - now_s();
    if (left <= 0) return false;
    impl_->poll_io(left);
  }
  return true;
}

void Server::run(double speed) {
  if (!(speed > 0) || !std::isfinite(speed)) throw std::invalid_argument("ursim server: run speed = " + std::to_string(speed) + " must be > 0");
  const double wall_dt = impl_->ctl.period() / speed;
  double next = now_s() + wall_dt;
  while (!impl_->stop) {
    const double now = now_s();
    if (now >= next) {
      impl_->step();
      next += wall_dt;
      if (now - next > 0.25) next = now + wall_dt;   // far behind (suspended, overloaded): restart the schedule
      impl_->poll_io(0);
      continue;
    }
    impl_->poll_io(next - now);
  }
}

}  // namespace pbd::ursim
