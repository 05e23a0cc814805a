// pbd — the process host: runs the components of one process of a composition on ONE DomainParticipant.
//
//   pbd::ProcessHost host(composition, "control", options);   // participant, components, ports (throws ConfigError)
//   auto report = host.start();                                // configure all, then activate all (all or nothing)
//   if (!report.ok) { std::cerr << report.str(); return 1; }
//   ... wait for SIGINT/SIGTERM ...
//   host.shutdown();                                           // deactivate + shut down in reverse order
//
// Threading: every component has a serial executor (one thread: a bounded task queue and its timers).
// Samples are queued to it (an input declared `.inline_delivery()` runs on the delivering thread when
// the component is idle); fixed-rate loops have their own thread under the system clock. A component
// never runs two of its callbacks at once unless it is declared `.concurrent()`.
#pragma once

#include <pbd/component.hpp>
#include <pbd/composition.hpp>

#include <algorithm>
#include <atomic>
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

/// The wall clock (std::chrono::system_clock) for stamps; timers, loops and ages run on CLOCK_MONOTONIC,
/// so a step of the wall clock (NTP, an operator) never stalls or bursts them.
class SystemClock : public Clock {
public:
  int64_t now_ns() const override;
  int64_t monotonic_ns() const override;   ///< CLOCK_MONOTONIC [ns]
  ClockKind kind() const override { return ClockKind::System; }
};

/// A clock whose time is moved by its owner: advance_to() runs every timer and loop iteration that falls
/// due, in due-time order, on the calling thread (each under its component's serialisation).
class SteppedClock : public Clock {
public:
  explicit SteppedClock(int64_t start_ns);
  ~SteppedClock() override;
  int64_t now_ns() const override;
  /// Moves time to t (never backwards: an earlier t only re-bases, see rebase), firing due timers of
  /// every component that uses this clock. Must not be called from inside a component callback.
  void advance_to(int64_t t_ns);
  /// Jumps to t without firing anything: every timer and loop deadline moves by the same amount (the
  /// first tick of a topic clock, a replay that loops back).
  void rebase(int64_t t_ns);
  /// Waits until every component executor on this clock has run the tasks queued before the call (sample
  /// deliveries, posted work): true, or false when `timeout` of wall time passed first. A topic clock calls it
  /// before a lockstep tick and before time goes back (a replay's loop), so what arrived before the tick is
  /// handled at the time before it. Idle executors are not waited for.
  bool flush(std::chrono::milliseconds timeout);

private:
  friend class detail::ExecutorCore;
  void attach(detail::ExecutorCore* e);
  void detach(detail::ExecutorCore* e);
  mutable std::mutex mutex_;
  std::mutex advance_mutex_;
  int64_t now_ns_;
  std::vector<detail::ExecutorCore*> executors_;
  /// Odd while a rebase() moves the time and the deadlines: a timer registered meanwhile waits for it, so it
  /// lands on the new timeline exactly once (read in ExecutorCore).
  std::atomic<uint64_t> rebase_seq_{0};
};

/// A manual clock for tests: time only moves with advance().
class FakeClock : public SteppedClock {
public:
  explicit FakeClock(int64_t start_ns = 1'700'000'000'000'000'000) : SteppedClock(start_ns) {}
  ClockKind kind() const override { return ClockKind::Manual; }
  /// Moves time forward by dt, firing due timers of every component that uses this clock.
  void advance(std::chrono::nanoseconds dt) { advance_to(now_ns() + std::max<int64_t>(dt.count(), 0)); }
};

/// The time source of topic-clock processes: publishes pbd::msg::ClockTick on `topic` and, in lockstep,
/// waits until every follower process has run what fell due (a pbd::msg::ClockAck per process). The UR
/// simulator and the player own one; tests use one directly.
class ClockPublisher {
public:
  /// On an existing participant (e.g. ProcessHost::participant()); `source` names the publisher.
  ClockPublisher(eprosima::fastdds::dds::DomainParticipant* participant, std::string source,
                 std::string topic = "system/clock");
  ~ClockPublisher();
  ClockPublisher(const ClockPublisher&) = delete;
  ClockPublisher& operator=(const ClockPublisher&) = delete;
  /// Follower processes matched right now (their ack writers).
  int followers() const;
  /// Publishes time t. lockstep: waits (at most `timeout` of wall time) until every follower matched at
  /// publication has acknowledged it, sending the same tick again every `resend` meanwhile (a follower whose
  /// reader matched the tick writer after the writer matched it drops the first copy); returns the number
  /// of acknowledgements (== followers: in step). Followers handle a repeated tick once and acknowledge it again.
  int publish(int64_t t_ns, bool lockstep = true, std::chrono::milliseconds timeout = std::chrono::milliseconds(2000),
              std::chrono::milliseconds resend = std::chrono::milliseconds(50));
  uint64_t ticks() const;          ///< ticks published
  uint64_t timeouts() const;       ///< lockstep waits that ended by timeout
  uint64_t resends() const;        ///< ticks sent again because an acknowledgement was late

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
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
  double heartbeat_period_s = 1.0;              ///< period of system/heartbeat heartbeats [s] (also on every change)
  bool load_plugins = true;                     ///< dlopen the composition's plugins before resolving types
  uint32_t restarts = 0;                        ///< restarts so far (reported in heartbeats; set by the launcher)
  /// Called (from a runtime thread) when the process should exit non-zero: a component failed under
  /// `on_component_error: exit`, or its recoveries were exhausted. The container exits; tests observe.
  std::function<void(const std::string& why)> on_fatal;
  /// Called (from a component's thread, once) when a component asks its process to end (ctx().exit_process):
  /// the container shuts the host down and exits with `exit_code`. Null: the request is logged, nothing else.
  std::function<void(int exit_code, const std::string& why)> on_exit_request;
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
  uint64_t writes_refused = 0;                  ///< writes refused (not active / error / not armed)
  uint64_t errors = 0;                          ///< errors (exceptions, fail())
  uint64_t samples_dropped = 0;                 ///< samples lost to full input queues or unreadable versions
  uint64_t samples_lost = 0;                    ///< samples that never reached an input (DDS SampleLost: writer sequence gaps)
  uint64_t posts_dropped = 0;                   ///< ctx().post() calls refused (queue full, error)
  uint64_t recoveries = 0;                      ///< in-place recoveries (cleanup + configure + activate)
  uint32_t stale_inputs = 0;                    ///< inputs with max_age that are stale right now
  bool motion_armed = false;                    ///< motion outputs are armed
  LoopStats loop;                               ///< the component's (first) fixed-rate loop, if any
};

/// The QoS of the heartbeat topic (reliable, transient-local, keep-last 1 per component).
QosSpec status_qos();
/// The topic of the component heartbeats (pbd::msg::ComponentHeartbeat, keyed by composition, host,
/// machine, process and component).
inline const char* status_topic() { return "system/heartbeat"; }
/// Where builds before ComponentHeartbeat published pbd::msg::ComponentStatus (keyed by the component name
/// alone); `pbd status` still reads it, so peers of older builds show.
inline const char* legacy_status_topic() { return "system/status"; }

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

/// Name of the flow controller make_participant_qos adds for `dds.transport.async_publishing`.
inline const char* flow_controller_name() { return "pbd.flow"; }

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
  /// Errors of all components since the host was created (a container exits non-zero when > 0).
  uint64_t error_count() const;
  /// The process's clock (SystemClock, the FakeClock of the options, or the topic clock).
  const Clock& clock() const;
  /// The participant of this process (owned by the host).
  eprosima::fastdds::dds::DomainParticipant* participant();
  const std::string& process() const;           ///< process name
  const std::string& machine() const;           ///< machine name

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd
