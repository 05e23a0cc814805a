// pbd robot — for people at the robot: read robot/state once and print it readably, or send one request on
// robot/control to the ur10_bridge (start, stop, freedrive, unlock, speed slider, movej, power, tool).
// Joins DDS like the inspection commands (`--domain N | --composition FILE [--machine M]`) with bare Fast DDS
// entities whose QoS are the component presets of the two topics (state stream, event).
#include "../framework/common.hpp"

#include <pbd/msg/Robot.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/runtime.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <thread>

namespace pbd::cli::robot {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

int run(const Args& args);

const Command reg{
    "robot", "the robot at hand: print its state, or start/stop/freedrive/unlock/speed/move/power it (ur10_bridge)",
    "  pbd robot status                      read robot/state once and print it\n"
    "  pbd robot start | stop                accept velocity commands / stopl and refuse them\n"
    "  pbd robot freedrive on|off            hand guiding (velocity commands are refused meanwhile)\n"
    "  pbd robot move-joints Q1 .. Q6 [--deg]  movej at the bridge's limited speed (radians; --deg: degrees;\n"
    "                                        needs start)\n"
    "  pbd robot unlock                      unlock a protective stop (dashboard)\n"
    "  pbd robot speed F                     speed slider, F in [0, 1]\n"
    "  pbd robot power on|off                dashboard power on (to IDLE) / stopl + power off\n"
    "  pbd robot brake-release               dashboard brake release (IDLE -> RUNNING; powers on first)\n"
    "  pbd robot tcp X Y Z RX RY RZ          set_tcp [m, rad] (kept by the bridge, re-applied on reconnection)\n"
    "  pbd robot payload M [CX CY CZ]        set_payload [kg, m]\n"
    "  options: --robot-id ID (default ur10)  --wait S (default 5: for the bridge / a state sample)\n"
    "           --domain N | --composition FILE [--machine M]   (default: domain 0)",
    &run};

/// A participant on the target's domain; deletes everything it made.
class Session {
public:
  explicit Session(const inspect::Target& t) {
    p_ = pbd::create_participant(t.composition, t.machine, "pbd-robot");
    if (!p_) throw std::runtime_error("cannot join DDS " + t.describe());
  }
  ~Session() {
    p_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p_);
  }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  fdds::DomainParticipant* p() { return p_; }

private:
  fdds::DomainParticipant* p_ = nullptr;
};

template <class PubSub>
fdds::Topic* topic(Session& s, const char* name) {
  fdds::TypeSupport type(new PubSub());
  if (type.register_type(s.p()) != ReturnCode_t::RETCODE_OK) throw std::runtime_error(std::string("cannot register the type of ") + name);
  fdds::Topic* t = s.p()->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error(std::string("cannot create topic ") + name);
  return t;
}

bool wait_until(double seconds, const std::function<bool()>& pred) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

const char* robot_mode_name(int32_t m) {
  switch (m) {
    case -1: return "NO_CONTROLLER";
    case 0: return "DISCONNECTED";
    case 1: return "CONFIRM_SAFETY";
    case 2: return "BOOTING";
    case 3: return "POWER_OFF";
    case 4: return "POWER_ON";
    case 5: return "IDLE";
    case 6: return "BACKDRIVE";
    case 7: return "RUNNING";
    case 8: return "UPDATING_FIRMWARE";
    default: return "?";
  }
}

const char* safety_mode_name(int32_t m) {
  switch (m) {
    case 1: return "NORMAL";
    case 2: return "REDUCED";
    case 3: return "PROTECTIVE_STOP";
    case 4: return "RECOVERY";
    case 5: return "SAFEGUARD_STOP";
    case 6: return "SYSTEM_EMERGENCY_STOP";
    case 7: return "ROBOT_EMERGENCY_STOP";
    case 8: return "VIOLATION";
    case 9: return "FAULT";
    default: return "?";
  }
}

const char* runtime_state_name(uint32_t s) {
  switch (s) {
    case 1: return "STOPPED";
    case 2: return "PLAYING";
    case 3: return "PAUSING";
    case 4: return "PAUSED";
    case 5: return "RESUMING";
    default: return "?";
  }
}

std::string joints(const std::array<double, 6>& v, double scale, int decimals) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(decimals);
  for (size_t i = 0; i < 6; ++i) o << (i ? "  " : "") << v[i] * scale;
  return o.str();
}

std::string vec(std::initializer_list<double> v, int decimals) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(decimals);
  bool first = true;
  for (double x : v) {
    o << (first ? "" : "  ") << x;
    first = false;
  }
  return o.str();
}

void print_state(const pbd::msg::RobotState& s, std::ostream& out) {
  constexpr double deg = 180.0 / M_PI;
  char head[256];
  std::snprintf(head, sizeof head, "robot %s  (URControl %u.x, state #%llu, controller time %.3f s)\n", s.robot_id().c_str(),
                s.controller_major(), static_cast<unsigned long long>(s.seq()), s.controller_time_s());
  out << head;
  out << "  robot mode       " << robot_mode_name(s.robot_mode()) << " (" << s.robot_mode() << ")\n";
  out << "  safety mode      " << safety_mode_name(s.safety_mode()) << " (" << s.safety_mode() << ")"
      << (s.protective_stop() ? "  -- protective stop: `pbd robot unlock` after checking its cause" : "") << "\n";
  out << "  program          " << runtime_state_name(s.runtime_state()) << " (" << s.runtime_state() << ")\n";
  out << "  freedrive        " << (s.freedrive() ? "on" : "off") << "\n";
  char sp[128];
  std::snprintf(sp, sizeof sp, "  speed slider     %.0f %%   (speed scaling %.0f %%)\n", 100 * s.target_speed_fraction(),
                100 * s.speed_scaling());
  out << sp;
  out << "  q [deg]          " << joints(s.q(), deg, 2) << "\n";
  out << "  qd [deg/s]       " << joints(s.qd(), deg, 2) << "\n";
  const auto& p = s.tcp_pose().position();
  const auto& r = s.tcp_pose().rotation();
  out << "  tcp [m | rad]    " << vec({p.x(), p.y(), p.z()}, 4) << "  |  " << vec({r.x(), r.y(), r.z()}, 4) << "\n";
  const auto& l = s.tcp_twist().linear();
  const auto& w = s.tcp_twist().angular();
  out << "  tcp speed        " << vec({l.x(), l.y(), l.z()}, 4) << "  |  " << vec({w.x(), w.y(), w.z()}, 4) << "\n";
  const auto& to = s.tcp_offset().position();
  const auto& tr = s.tcp_offset().rotation();
  out << "  tcp offset       " << vec({to.x(), to.y(), to.z()}, 4) << "  |  " << vec({tr.x(), tr.y(), tr.z()}, 4) << "\n";
  out << "  payload          " << vec({s.payload_mass()}, 3) << " kg at " << vec({s.payload_cog().x(), s.payload_cog().y(), s.payload_cog().z()}, 4)
      << " m\n";
  out << "  temperature [C]  " << joints(s.joint_temperature(), 1.0, 1) << "\n";
  out << "  current [A]      " << joints(s.joint_current(), 1.0, 2) << "\n";
  char bits[128];
  std::snprintf(bits, sizeof bits, "  status bits      robot 0x%x  safety 0x%x\n", s.robot_status_bits(), s.safety_status_bits());
  out << bits;
}

int status(Session& s, const std::string& robot_id, double wait) {
  fdds::Topic* t = topic<pbd::msg::RobotStatePubSubType>(s, "robot/state");
  fdds::Subscriber* sub = s.p()->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;   // QosSpec::state_stream()
  rq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 1;
  fdds::DataReader* reader = sub ? sub->create_datareader(t, rq) : nullptr;
  if (!reader) throw std::runtime_error("cannot create a reader of robot/state");
  pbd::msg::RobotState st;
  fdds::SampleInfo info;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait);
  while (std::chrono::steady_clock::now() < end) {
    if (!reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000))) continue;
    while (reader->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || (!robot_id.empty() && st.robot_id() != robot_id)) continue;
      if (st.schema_version() != 0 && st.schema_version() != pbd::msg::RobotState_SCHEMA_VERSION) {
        std::cerr << "pbd robot: robot/state has schema_version " << st.schema_version() << ", this build reads "
                  << pbd::msg::RobotState_SCHEMA_VERSION << " (use `pbd echo robot/state`)\n";
        return 1;
      }
      print_state(st, std::cout);
      return 0;
    }
  }
  std::cerr << "pbd robot: no robot/state sample of robot `" << robot_id << "` within " << wait
            << " s (is the bridge running on this domain?)\n";
  return 1;
}

int send(Session& s, pbd::msg::RobotControl m, const std::string& what, double wait) {
  fdds::Topic* t = topic<pbd::msg::RobotControlPubSubType>(s, "robot/control");
  fdds::Publisher* pub = s.p()->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;   // QosSpec::event()
  wq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 10;
  fdds::DataWriter* writer = pub ? pub->create_datawriter(t, wq) : nullptr;
  if (!writer) throw std::runtime_error("cannot create a writer of robot/control");
  const bool matched = wait_until(wait, [&] {
    fdds::PublicationMatchedStatus st;
    writer->get_publication_matched_status(st);
    return st.current_count > 0;
  });
  if (!matched) {
    std::cerr << "pbd robot: nobody reads robot/control within " << wait << " s (is the bridge running on this domain?)\n";
    return 1;
  }
  m.schema_version(pbd::msg::RobotControl_SCHEMA_VERSION);
  m.seq(1);
  m.stamp_ns(pbd::SystemClock().now_ns());
  m.source("pbd robot");
  if (!writer->write(&m)) throw std::runtime_error("robot/control: write failed");
  const double ack_s = std::max(1.0, wait);
  const auto secs = static_cast<int32_t>(ack_s);
  if (writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(secs, static_cast<uint32_t>((ack_s - secs) * 1e9))) !=
      ReturnCode_t::RETCODE_OK) {
    std::cerr << "pbd robot: " << what << " sent to `" << m.robot_id() << "` but not acknowledged within " << ack_s << " s\n";
    return 1;
  }
  std::cout << what << " -> " << m.robot_id() << " (robot/control; the bridge logs what it did)\n";
  return 0;
}

double number(const std::string& name, const std::string& v) {
  double x = 0;
  if (!fw::to_double(v, x) || !std::isfinite(x)) throw UsageError(name + ": `" + v + "` is not a number");
  return x;
}

int run(const Args& all) {
  for (const auto& a : all) {
    if (a == "--help" || a == "-h") {
      std::cout << reg.summary << "\nusage:\n" << reg.usage << "\n";
      return 0;
    }
  }
  inspect::Target target;
  Args args;
  int rc = 0;
  if (!fw::target_options(reg, all, target, args, rc)) return rc;
  std::string robot_id = "ur10";
  double wait = 5;
  bool degrees = false;
  Args pos;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--robot-id") {
      auto v = fw::value(reg, args, i, rc);
      if (!v) return rc;
      robot_id = *v;
    } else if (a == "--wait") {
      auto v = fw::value(reg, args, i, rc);
      if (!v || !fw::seconds(reg, "--wait", *v, wait, rc)) return rc;
    } else if (a == "--deg") {
      degrees = true;
    } else if (a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) && a[1] != '.') {
      throw UsageError("unknown option " + a);
    } else {
      pos.push_back(a);
    }
  }
  if (pos.empty()) throw UsageError("which command? (status, start, stop, freedrive, move-joints, unlock, speed, power, ...)");
  const std::string sub = pos[0];
  auto want = [&](size_t n) {
    if (pos.size() != n + 1) throw UsageError(sub + " takes " + std::to_string(n) + " argument" + (n == 1 ? "" : "s"));
  };
  pbd::msg::RobotControl m;
  m.robot_id(robot_id);
  std::string what;
  if (sub == "status") {
    want(0);
  } else if (sub == "start" || sub == "stop" || sub == "unlock" || sub == "brake-release") {
    want(0);
    m.command(sub == "start" ? pbd::msg::ROBOT_START
              : sub == "stop" ? pbd::msg::ROBOT_STOP
              : sub == "unlock" ? pbd::msg::ROBOT_UNLOCK_PROTECTIVE_STOP
                                : pbd::msg::ROBOT_BRAKE_RELEASE);
    what = sub == "unlock" ? "UNLOCK_PROTECTIVE_STOP" : sub == "brake-release" ? "BRAKE_RELEASE" : sub == "start" ? "START" : "STOP";
  } else if (sub == "freedrive" || sub == "power") {
    want(1);
    if (pos[1] != "on" && pos[1] != "off") throw UsageError(sub + " on|off, not `" + pos[1] + "`");
    const bool on = pos[1] == "on";
    if (sub == "freedrive") {
      m.command(on ? pbd::msg::ROBOT_FREEDRIVE_ON : pbd::msg::ROBOT_FREEDRIVE_OFF);
      what = on ? "FREEDRIVE_ON" : "FREEDRIVE_OFF";
    } else {
      m.command(on ? pbd::msg::ROBOT_POWER_ON : pbd::msg::ROBOT_POWER_OFF);
      what = on ? "POWER_ON" : "POWER_OFF";
    }
  } else if (sub == "speed") {
    want(1);
    const double f = number("speed", pos[1]);
    if (f < 0 || f > 1) throw UsageError("speed: F in [0, 1], not " + pos[1]);
    m.command(pbd::msg::ROBOT_SPEED_SLIDER);
    m.value(f);
    what = "SPEED_SLIDER " + pos[1];
  } else if (sub == "move-joints") {
    want(6);
    std::array<double, 6> q{};
    for (size_t j = 0; j < 6; ++j) q[j] = number("move-joints Q" + std::to_string(j + 1), pos[j + 1]) * (degrees ? M_PI / 180 : 1.0);
    m.command(pbd::msg::ROBOT_MOVE_JOINTS);
    m.joints(q);
    what = "MOVE_JOINTS [" + joints(q, 1.0, 4) + "] rad";
  } else if (sub == "tcp") {
    want(6);
    double v[6];
    for (size_t j = 0; j < 6; ++j) v[j] = number("tcp", pos[j + 1]);
    m.command(pbd::msg::ROBOT_SET_TCP);
    m.tcp_offset().position().x(v[0]);
    m.tcp_offset().position().y(v[1]);
    m.tcp_offset().position().z(v[2]);
    m.tcp_offset().rotation().x(v[3]);
    m.tcp_offset().rotation().y(v[4]);
    m.tcp_offset().rotation().z(v[5]);
    what = "SET_TCP";
  } else if (sub == "payload") {
    if (pos.size() != 2 && pos.size() != 5) throw UsageError("payload M [CX CY CZ]");
    m.command(pbd::msg::ROBOT_SET_PAYLOAD);
    m.payload_mass(number("payload M", pos[1]));
    if (pos.size() == 5) {
      m.payload_cog().x(number("payload CX", pos[2]));
      m.payload_cog().y(number("payload CY", pos[3]));
      m.payload_cog().z(number("payload CZ", pos[4]));
    }
    what = "SET_PAYLOAD";
  } else {
    throw UsageError("unknown robot command `" + sub + "`");
  }
  if (degrees && sub != "move-joints") throw UsageError("--deg is for move-joints");
  Session s(target);
  if (sub == "status") return status(s, robot_id, wait);
  return send(s, m, what, wait);
}

}  // namespace
}  // namespace pbd::cli::robot
