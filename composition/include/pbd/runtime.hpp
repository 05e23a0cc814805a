// pbd — the process host: runs the components of one process of a composition on ONE DomainParticipant.
//
//   pbd::ProcessHost host(composition, "control", options);   // participant, components, ports (throws ConfigError)
//   auto report = host.start();                                // configure all, then activate all (all or nothing)
//   if (!report.ok) { std::cerr << report.str(); return 1; }
//   ... wait for SIGINT/SIGTERM ...
//   host.shutdown();                                           // deactivate + shut down in reverse order
//
// Threading: every component has a serial executor (one thread: a task queue and its timers). A sample
// arriving on a Fast DDS thread runs inline when the component is idle, otherwise it is queued; a
// component never runs two of its callbacks at once unless it is declared `.concurrent()`.
#pragma once

#include <pbd/component.hpp>
#include <pbd/composition.hpp>

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace eprosima::fastdds::dds {
class DomainParticipant;
}  // namespace eprosima::fastdds::dds

namespace pbd {

namespace detail {
class ExecutorCore;
}

/// The wall clock (std::chrono::system_clock). Timers wait on the steady clock.
class SystemClock : public Clock {
public:
  int64_t now_ns() const override;
};

/// A manual clock for tests and replay: time only moves with advance(); advance() runs every timer that
/// falls due, in due-time order, on the calling thread (each under its component's serialisation).
class FakeClock : public Clock {
public:
  explicit FakeClock(int64_t start_ns = 1'700'000'000'000'000'000);
  ~FakeClock() override;
  int64_t now_ns() const override;
  /// Moves time forward by dt, firing due timers of every component that uses this clock.
  void advance(std::chrono::nanoseconds dt);

private:
  friend class detail::ExecutorCore;
  void attach(detail::ExecutorCore* e);
  void detach(detail::ExecutorCore* e);
  mutable std::mutex mutex_;
  std::mutex advance_mutex_;
  int64_t now_ns_;
  std::vector<detail::ExecutorCore*> executors_;
};

/// Receives every log line: level, "[process/component]" prefix and the message.
using LogSink = std::function<void(Logger::Level level, const std::string& prefix, const std::string& message)>;
/// The default sink: "[process/component] LEVEL message" on stderr, one write per line.
void stderr_log_sink(Logger::Level level, const std::string& prefix, const std::string& message);
const char* to_string(Logger::Level level);

struct HostOptions {
  std::shared_ptr<Clock> clock;                 ///< null: SystemClock; a FakeClock drives timers by advance()
  LogSink log_sink;                             ///< null: stderr_log_sink
  Logger::Level min_level = Logger::Level::Info; ///< lines below it are dropped
  std::string machine;                          ///< empty: the machine the process is assigned to
  double heartbeat_period_s = 1.0;              ///< period of system/status heartbeats [s] (also on every change)
  bool load_plugins = true;                     ///< dlopen the composition's plugins before resolving types
  uint32_t restarts = 0;                        ///< restarts so far (reported in heartbeats; set by the launcher)
};

/// What start() did: ok, or the failures (component and reason), each on one line.
struct StartReport {
  bool ok = true;                               ///< every component is active
  std::vector<std::string> failures;            ///< "component `x`: configure failed: reason"
  std::string str() const;                      ///< failures joined by newlines
};

/// A snapshot of one hosted component (what its heartbeat says).
struct ComponentStatusView {
  std::string name;                             ///< component name in the composition
  std::string type;                             ///< registered type
  LifecycleState state = LifecycleState::Unconfigured;  ///< current state
  std::string reason;                           ///< why (error message), or empty
  uint64_t samples_in = 0;                      ///< samples delivered to callbacks
  uint64_t samples_out = 0;                     ///< samples written
  uint64_t samples_refused = 0;                 ///< samples received but not delivered
  uint64_t writes_refused = 0;                  ///< writes refused (not active / error)
  uint64_t errors = 0;                          ///< errors (exceptions, fail())
};

/// The QoS of topic `system/status` (reliable, transient-local, keep-last 1 per component).
QosSpec status_qos();
/// The topic of the component heartbeats.
inline const char* status_topic() { return "system/status"; }

/// Loads the composition's XML QoS file into the DomainParticipantFactory (once per file and process);
/// throws ConfigError naming the file when Fast DDS refuses it. Called by make_participant_qos.
void load_qos_profiles(const Composition& composition);

/// The participant QoS with which a process on `machine` (a key of composition.machines; may be empty
/// for Multicast) joins the composition's domain: XML default participant profile, then discovery mode,
/// locators and lease announcement from composition.dds. `introspection` (CLI tools such as
/// `pbd topics`) makes a discovery-server client a SUPER_CLIENT so that it sees every endpoint.
/// `participant_id` (-1: automatic) fixes the RTPS participant id; in Unicast mode the initial peers
/// are the well-known ports of ids 0 .. processes + 7 on every machine, so a process host uses its
/// process index and a tool (id -1) gets one of the 8 ids after the processes.
eprosima::fastdds::dds::DomainParticipantQos make_participant_qos(const Composition& composition,
                                                                  const std::string& machine,
                                                                  const std::string& participant_name = "pbd",
                                                                  bool introspection = false,
                                                                  int participant_id = -1);

/// Creates the participant with make_participant_qos (throws ConfigError when Fast DDS refuses).
eprosima::fastdds::dds::DomainParticipant* create_participant(const Composition& composition,
                                                              const std::string& machine,
                                                              const std::string& participant_name,
                                                              bool introspection = false,
                                                              int participant_id = -1);

/// Runs the components of one process. Not copyable; destroying it shuts down.
class ProcessHost {
public:
  /// Resolves every component type (loading plugins), creates the participant, the components, their
  /// parameters and ports. Throws ConfigError listing every problem (unknown type with the known
  /// ones, bad parameter, missing QoS profile, topic type clash).
  ProcessHost(const Composition& composition, const std::string& process, HostOptions options = {});
  ~ProcessHost();
  ProcessHost(const ProcessHost&) = delete;
  ProcessHost& operator=(const ProcessHost&) = delete;

  /// Configures every component (in order), then activates every one (in order). If any step fails,
  /// the components already activated are deactivated again (reverse order) and ok is false.
  StartReport start();
  /// The first half of start(): configures every Unconfigured component (inputs declared
  /// when_inactive flow, outputs declared when_inactive write). ok is false if any failed.
  StartReport configure_all();
  /// The second half of start(): activates every Inactive component in order, all or nothing.
  StartReport activate_all();
  /// Deactivates every Active component, in reverse order.
  void deactivate_all();
  /// Deactivate (reverse order), stop executors, on_shutdown (reverse order), publish Finalized
  /// heartbeats, delete every DDS entity. Idempotent; the destructor calls it.
  void shutdown();

  /// The hosted component `name` (nullptr when unknown); for tests and in-process tools.
  Component* component(const std::string& name);
  /// Snapshots of every component, in composition order.
  std::vector<ComponentStatusView> status() const;
  /// True once any component is in Error (the launcher may use it for its restart policy).
  bool any_error() const;
  /// The participant of this process (owned by the host).
  eprosima::fastdds::dds::DomainParticipant* participant();
  const std::string& process() const;           ///< process name
  const std::string& machine() const;           ///< machine name

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd
