// pbd — the component API. A component declares, in one static block, its type name, its typed
// parameters (default, unit, bounds, one-line description) and every topic it reads and writes
// (logical name, IDL type, direction, QoS). The runtime, `pbd components`, the docs and the composition
// validator all read that declaration (ComponentSpec); nothing else describes a component.
//
//   struct SinkParams {
//     int64_t expected = 100;   // samples the sink expects
//   };
//   class Sink : public pbd::ComponentWith<SinkParams> {
//   public:
//     static void declare(pbd::Declare<Sink>& d) {
//       d.type("example_sink", "Checks the samples it receives")
//        .param("expected", &SinkParams::expected, "1", 0, 1e9, "samples to expect")
//        .read("in", &Sink::in_, "example/samples", pbd::QosSpec::event(), "samples to check");
//     }
//     void on_configure() override { in_.on_sample([this](const pbd::msg::ExampleSample& s, const pbd::SampleInfo&) { ... }); }
//   private:
//     pbd::Input<pbd::msg::ExampleSample> in_;
//   };
//   PBD_REGISTER_COMPONENT(Sink)
//
// Threading: callbacks (samples, timers, lifecycle hooks) of one component never run concurrently
// with each other unless the component declares `.concurrent()`.
// Lifecycle: unconfigured → configure → inactive → activate → active → deactivate → inactive; an
// exception escaping a hook or callback puts the component in `error`; the process's
// `on_component_error` policy then recovers it (cleanup → unconfigured → configure → activate, with
// backoff), exits the process, or leaves it in error. Its neighbours keep running in every case.
// Delivery: samples are queued to the component's executor by default (a slow component never
// stalls another); `.inline_delivery()` opts one input into running on the delivering thread when
// the component is idle (hot paths). Queues are bounded; overflow is counted, never silent.
// The runtime enforces it: an Output writes only while active (unless declared `.when_inactive()`),
// an Input delivers only while active (unless declared `.when_inactive()`); refused writes return
// WriteResult::NotActive and refused samples are counted, never silently lost.
#pragma once

#include <pbd/topic_traits.hpp>   // pbd::TopicTraits<T> for every IDL topic type (generated in the build tree)

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace pbd {

// ---------------------------------------------------------------------------------------------------
// Errors

/// Setup errors (declaration, composition, configuration) throw this. The message names the input:
/// "FILE:LINE: key `processes[0].components[1].params.rate_hz`: value 0 is below the minimum 1".
class ConfigError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------------------------------
// Parameters

enum class ParamKind { Bool, Int, Double, String, DoubleList, StringList };
const char* to_string(ParamKind k);

/// A parameter value as read from a composition file (already checked against its ParamInfo).
using ParamValue = std::variant<bool, int64_t, double, std::string, std::vector<double>, std::vector<std::string>>;
std::string to_string(const ParamValue& v);   ///< YAML-like text: true, 3, 0.5, "abc", [1, 2]

struct ParamInfo {
  std::string name;                   ///< key in the composition's `params:` map
  ParamKind kind = ParamKind::Double;
  std::string unit;                   ///< "Hz", "m", "s", "m/s", "1" (dimensionless), "" for strings
  std::optional<double> min, max;     ///< inclusive bounds (Int, Double, each element of DoubleList)
  std::vector<std::string> choices;   ///< String: the allowed values (empty: any string)
  ParamValue default_value;
  std::string description;            ///< one line
};

// ---------------------------------------------------------------------------------------------------
// Topics

/// QoS of one port. The presets below are what the architecture prescribes per kind of traffic; a
/// composition can override any port with a named profile from its Fast DDS XML QoS file.
struct QosSpec {
  enum class Reliability { BestEffort, Reliable };
  enum class Durability { Volatile, TransientLocal };
  enum class History { KeepLast, KeepAll };
  Reliability reliability = Reliability::Reliable;
  Durability durability = Durability::Volatile;
  History history = History::KeepLast;
  int32_t depth = 10;
  double deadline_s = 0.0;            ///< 0: none. Readers are told when a writer misses it.
  double lifespan_s = 0.0;            ///< 0: infinite

  static QosSpec state_stream();      ///< best-effort, volatile, keep-last 1: 125–500 Hz robot state
  static QosSpec command();           ///< best-effort, volatile, keep-last 1: a stale command is useless
  static QosSpec event();             ///< reliable, volatile, keep-last 10: control messages, progress
  static QosSpec latched();           ///< reliable, transient-local, keep-last 1 per instance: models, demos
  static QosSpec large_frame();       ///< best-effort, volatile, keep-last 1: 600 KB depth frames
  static QosSpec heartbeat(double deadline_s); ///< best-effort keep-last 1 with a deadline (safety status)
  std::string describe() const;       ///< "reliable transient-local keep-last 1"
};

enum class Direction { Read, Write };

struct PortInfo {
  std::string name;                   ///< port name inside the component: "state"
  std::string topic;                  ///< default logical topic: "robot/state" (a composition may remap it)
  std::string type_name;              ///< IDL type name: "pbd::msg::RobotState"
  Direction direction = Direction::Read;
  QosSpec qos;
  bool when_inactive = false;         ///< also delivers / writes while inactive (a bridge's state output)
  bool required = false;              ///< a Read port whose topic must have a writer in the composition
  bool inline_delivery = false;       ///< Read: run the callback on the delivering thread when idle (hot path)
  double max_age_s = 0;               ///< Read: older than this (process clock) → on_stale; 0: no limit [s]
  bool motion = false;                ///< Write: commands robot motion; refused until the component arms it
  std::string description;
};

/// Metadata delivered with every sample.
struct SampleInfo {
  int64_t source_timestamp_ns = 0;    ///< writer's clock when written [ns since the Unix epoch]
  int64_t reception_timestamp_ns = 0; ///< local clock at reception [ns since the Unix epoch]
  std::string writer;                 ///< GUID of the writer, as text (tells two publishers apart)
};

enum class WriteResult {
  Ok,
  NotActive,   ///< the component is not active (and the port is not when_inactive)
  NotBound,    ///< the port is not bound to a writer (no runtime)
  Error,       ///< Fast DDS refused the write (e.g. a reliable keep-all history full past max blocking time)
  NotArmed     ///< a `.motion()` port of a component that has not been started (ctx().arm_motion)
};
const char* to_string(WriteResult r);

namespace detail {

/// What a typed port sees of the runtime (implemented in libpbd_runtime). Not for components.
class PortBackend {
public:
  virtual ~PortBackend() = default;
  virtual int matched() const = 0;                   ///< matched remote endpoints right now
  virtual const std::string& topic() const = 0;      ///< topic after remapping
};

class ReaderBackend : public PortBackend {
public:
  virtual uint64_t refused() const = 0;              ///< samples taken but not delivered (not active, no callback)
  virtual uint64_t dropped() const = 0;              ///< samples lost to a full queue or an unreadable schema_version
  virtual uint64_t lost() const = 0;                 ///< samples that never reached the reader (DDS SampleLost)
  virtual bool fresh() const = 0;                    ///< a sample arrived within max_age (true when no max_age)
  /// Calls fn(sample, ctx) with the newest sample taken so far, under the port's lock; false if none.
  virtual bool with_latest(void (*fn)(const void* sample, void* ctx), void* ctx) const = 0;
};

class WriterBackend : public PortBackend {
public:
  virtual WriteResult write(const void* sample) = 0; ///< sample: the IDL type of the port
};

/// Type-erased side of Input<T> used by the runtime: the callbacks.
class InputBase {
public:
  virtual ~InputBase() = default;
  virtual bool has_callback() const = 0;
  virtual void invoke(const void* sample, const SampleInfo& info) = 0;   ///< sample: a T
  virtual void notify_freshness(bool fresh) = 0;     ///< calls on_fresh / on_stale
  void bind(ReaderBackend* b) { backend_ = b; }

protected:
  ReaderBackend* backend_ = nullptr;
};

/// Type-erased side of Output<T>.
class OutputBase {
public:
  void bind(WriterBackend* b) { backend_ = b; }

protected:
  WriterBackend* backend_ = nullptr;
};

const std::string& empty_string();

}  // namespace detail

/// A typed input port. Bound by the runtime before on_configure. The runtime takes samples into a small
/// pool of preallocated T owned by the port (no allocation per sample once their sequences have grown)
/// and queues them to the component's executor; the pool holds `depth` pending samples (KEEP_LAST) —
/// a best-effort input that overflows drops its oldest pending sample and counts it, a reliable one
/// leaves the rest in the DDS history (the writer sees back-pressure).
template <class T>
class Input : public detail::InputBase {
public:
  using Callback = std::function<void(const T&, const SampleInfo&)>;
  /// Installs the sample callback (call it in on_configure). Runs on the component's executor.
  void on_sample(Callback cb) { callback_ = std::move(cb); }
  /// With `.max_age()` declared: called (on the executor) when no sample has arrived for max_age of the
  /// process clock — also once after activation if none arrives at all — and when one arrives again.
  void on_stale(std::function<void()> cb) { on_stale_ = std::move(cb); }
  void on_fresh(std::function<void()> cb) { on_fresh_ = std::move(cb); }
  /// A sample arrived within max_age (always true without max_age once one arrived).
  bool fresh() const { return backend_ && backend_->fresh(); }
  /// Copies the newest sample received so far (also without a callback); false if none yet.
  bool latest(T& out) const;
  /// Samples received but not delivered because the component was not active (or had no callback).
  uint64_t refused() const { return backend_ ? backend_->refused() : 0; }
  /// Samples lost: queue overflow (best-effort) or a schema_version this build cannot read.
  uint64_t dropped() const { return backend_ ? backend_->dropped() : 0; }
  /// Samples that never reached this reader: the writer's sequence numbers jumped (a best-effort sample
  /// lost on the wire, e.g. one fragment of a large sample, or overwritten in a keep-last writer before
  /// it was sent). Fast DDS's SampleLost status; samples lost after the last one received are not seen.
  uint64_t lost() const { return backend_ ? backend_->lost() : 0; }
  /// Number of matched writers right now.
  int matched() const { return backend_ ? backend_->matched() : 0; }
  const std::string& topic() const { return backend_ ? backend_->topic() : detail::empty_string(); }   ///< the topic after remapping

  bool has_callback() const override { return static_cast<bool>(callback_); }
  void invoke(const void* sample, const SampleInfo& info) override { callback_(*static_cast<const T*>(sample), info); }
  void notify_freshness(bool fresh) override {
    auto& cb = fresh ? on_fresh_ : on_stale_;
    if (cb) {
      cb();
    }
  }

private:
  Callback callback_;
  std::function<void()> on_stale_, on_fresh_;
};

/// A typed output port. Bound by the runtime before on_configure.
template <class T>
class Output : public detail::OutputBase {
public:
  /// Writes one sample. Never throws, never blocks longer than the QoS's max blocking time (100 ms).
  /// NotActive while the component is not active (unless the port is declared when_inactive).
  WriteResult write(const T& sample) { return backend_ ? backend_->write(&sample) : WriteResult::NotBound; }
  int matched() const { return backend_ ? backend_->matched() : 0; }   ///< number of matched readers right now
  const std::string& topic() const { return backend_ ? backend_->topic() : detail::empty_string(); }   ///< the topic after remapping
};

// ---------------------------------------------------------------------------------------------------
// What the runtime gives a component

/// How a process's time moves (see runtime.hpp and idl/README.md for what stamp_ns means under each).
enum class ClockKind {
  System,   ///< wall clock for stamps, CLOCK_MONOTONIC for timers, loops and ages
  Manual,   ///< a FakeClock moved by its owner (tests)
  Topic     ///< follows the time a simulator or player publishes on `system/clock` (lockstep)
};
const char* to_string(ClockKind k);   ///< "system", "manual", "topic"

/// Time source of a process. All component time goes through it.
class Clock {
public:
  virtual ~Clock() = default;
  virtual int64_t now_ns() const = 0;            ///< ns since the Unix epoch (wall, simulated or replayed)
  /// The timeline of timers, loops and input ages [ns]: CLOCK_MONOTONIC under the system clock (a wall
  /// clock step never stalls a timer), now_ns() under a driven clock.
  virtual int64_t monotonic_ns() const { return now_ns(); }
  virtual ClockKind kind() const = 0;
  double now_s() const { return static_cast<double>(now_ns()) * 1e-9; }
};

/// Statistics of one fixed-rate loop (ctx().loop): lateness = start of an iteration − its deadline.
struct LoopStats {
  uint64_t iterations = 0;      ///< iterations run
  uint64_t overruns = 0;        ///< iterations that ended after the next deadline
  uint64_t skipped = 0;         ///< deadlines skipped because an overrun passed them (never run late twice)
  int64_t late_p50_ns = 0;      ///< median lateness [ns]
  int64_t late_p99_ns = 0;      ///< 99th percentile lateness [ns]
  int64_t late_max_ns = 0;      ///< worst lateness [ns]
  int64_t period_ns = 0;        ///< the loop's period [ns]
};

/// Events of a watched file descriptor (ctx().watch_fd).
enum FdEvent : uint32_t { FdReadable = 1, FdWritable = 2, FdError = 4 };

class Logger {
public:
  virtual ~Logger() = default;
  enum class Level { Debug, Info, Warn, Error };
  virtual void log(Level level, const std::string& message) = 0;   ///< prefixed with the component name
  void debug(const std::string& m) { log(Level::Debug, m); }
  void info(const std::string& m) { log(Level::Info, m); }
  void warn(const std::string& m) { log(Level::Warn, m); }
  void error(const std::string& m) { log(Level::Error, m); }
};

using TimerId = uint64_t;
class ClockPublisher;   // <pbd/runtime.hpp>

/// The services of the runtime, handed to each component (no globals).
class Context {
public:
  virtual ~Context() = default;
  virtual const std::string& name() const = 0;          ///< component name in the composition
  virtual const std::string& process() const = 0;       ///< process name
  virtual Logger& log() = 0;
  virtual const Clock& clock() const = 0;
  /// Calls fn every period on the component's executor (first call one period from now). For
  /// housekeeping; a control loop uses loop().
  virtual TimerId every(std::chrono::nanoseconds period, std::function<void()> fn) = 0;
  /// Calls fn once after delay on the component's executor.
  virtual TimerId after(std::chrono::nanoseconds delay, std::function<void()> fn) = 0;
  /// A fixed-rate loop: fn runs at absolute deadlines t0 + k·period of the process clock (first one
  /// period from now), serialised with the component's other callbacks. Under the system clock it has
  /// its own thread sleeping with clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC (with the process's
  /// SCHED_FIFO priority when the composition sets one); an iteration that ends past the next deadline
  /// is an overrun and the deadlines it passed are skipped (counted). Under a topic clock it is stepped
  /// with the published time, every deadline in order. Statistics: loop_stats(), system/heartbeat.
  virtual TimerId loop(std::chrono::nanoseconds period, std::function<void()> fn) = 0;
  virtual LoopStats loop_stats(TimerId id) const = 0;
  /// Cancels a timer, loop or fd watch. After it returns, the callback never runs again (also when
  /// called from inside that callback).
  virtual void cancel(TimerId id) = 0;
  /// Runs fn on the component's executor (e.g. from a worker thread the component owns). The queue is
  /// bounded: false (and counted) when it is full or the component is in error / shut down.
  virtual bool post(std::function<void()> fn) = 0;
  /// Calls fn(events) on the executor when `fd` is readable / writable (FdEvent bits); it is watched
  /// again after fn returns (level-triggered, one call at a time). cancel(id) stops watching; the
  /// component still owns and closes the fd.
  virtual TimerId watch_fd(int fd, uint32_t events, std::function<void(uint32_t events)> fn) = 0;
  /// Motion outputs (ports declared `.motion()`) write only while armed. Every activation (start,
  /// restart, recovery) disarms: a component arms on an explicit start request, never by itself.
  virtual void arm_motion(bool armed) = 0;
  virtual bool motion_armed() const = 0;
  /// Puts the component in the error state with this reason (as an escaping exception would).
  virtual void fail(const std::string& reason) = 0;
  /// The component's work is done and its process should end (a lab runner that wrote its report, a
  /// one-shot tool): the process shuts down in order, as on SIGTERM, and exits with `exit_code` (0..125;
  /// component errors during the run still make a 0 exit non-zero). Returns at once; the first request
  /// counts. Under `pbd launch`, a process with `ends_launch: true` ending this way ends the whole launch.
  /// A host without an exit handler (a test's in-process host) logs the request and goes on.
  virtual void exit_process(int exit_code, const std::string& why) = 0;
  /// A publisher of simulated (or replayed) time on `topic`, on this process's participant: the clock of
  /// the processes of the composition that run `clock: topic` (a simulator or a player owns it; see
  /// pbd::ClockPublisher in <pbd/runtime.hpp>). Its ticks carry `source` (empty: "<process>/<component>").
  /// The component owns it and destroys it in on_cleanup / on_shutdown at the latest. Throws ConfigError.
  virtual std::unique_ptr<ClockPublisher> make_clock_publisher(const std::string& topic = "system/clock",
                                                               const std::string& source = "") = 0;
};

enum class LifecycleState { Unconfigured, Inactive, Active, Error, Finalized };
const char* to_string(LifecycleState s);

namespace detail {
class ComponentCore;
}

/// Base class of every component. Hooks are optional; an exception escaping one puts the component in
/// LifecycleState::Error with the exception's message as the reason.
class Component {
public:
  virtual ~Component() = default;
  virtual void on_configure() {}      ///< open devices, install callbacks; inputs marked when_inactive flow after it
  virtual void on_activate() {}       ///< outputs may write from now on
  virtual void on_deactivate() {}     ///< stop commanding; outputs refuse writes after it
  /// Back to unconfigured (from inactive or error, e.g. before a recovery): release what on_configure
  /// acquired (sockets, devices) so that on_configure can run again. Timers, loops and fd watches are
  /// already cancelled by the runtime.
  virtual void on_cleanup() {}
  virtual void on_shutdown() {}       ///< release everything (called from any state but Finalized)

  Context& ctx() { return *ctx_; }
  Logger& log() { return ctx_->log(); }
  const Clock& clock() const { return ctx_->clock(); }

private:
  friend class detail::ComponentCore;
  Context* ctx_ = nullptr;
};

/// A component with a typed parameter struct (filled from the composition before on_configure).
template <class P>
class ComponentWith : public Component {
public:
  using Params = P;
  const P& params() const { return params_; }

private:
  template <class C> friend class Declare;
  P params_{};
};

// ---------------------------------------------------------------------------------------------------
// The declaration

/// Everything about a component type, type-erased. Produced by Declare<C>; read by everything else.
struct ComponentSpec {
  std::string type;                   ///< registered type name: "ur10_bridge"
  std::string description;            ///< one line
  std::vector<ParamInfo> params;      ///< in declaration order
  std::vector<PortInfo> ports;        ///< in declaration order
  bool concurrent = false;            ///< callbacks may run concurrently
  std::string origin = "built-in";    ///< "built-in" or the plugin file it came from

  // Used by the runtime:
  std::function<std::unique_ptr<Component>()> create;   ///< a new instance, default parameters
  /// Sets parameter `index` of a created component; throws ConfigError when the value's kind is wrong.
  std::vector<std::function<void(Component&, const ParamValue&)>> set_param;
  /// How the runtime reaches port `index` of a created component.
  struct PortBinding {
    std::function<detail::InputBase*(Component&)> input;     ///< Read ports: the Input<T> member
    std::function<detail::OutputBase*(Component&)> output;   ///< Write ports: the Output<T> member
    std::function<void*()> make_type_support;   ///< new eprosima::fastdds::dds::TopicDataType (owned by caller)
    bool keyed = false;                         ///< the IDL type has @key members
    uint16_t schema_version = 0;                ///< TopicTraits<T>::schema_version of this build
    uint16_t (*version_of)(const void* sample) = nullptr;   ///< a T's schema_version()
    void (*set_version)(void* sample, uint16_t v) = nullptr; ///< sets a T's schema_version (marks unreadable samples)
  };
  std::vector<PortBinding> bindings;  ///< parallel to `ports`

  const ParamInfo* find_param(const std::string& name) const;
  const PortInfo* find_port(const std::string& name) const;
};

namespace detail {
struct NoParams {};   ///< Params of a component that derives from Component directly
template <class C, class = void>
struct params_of {
  using type = NoParams;
};
template <class C>
struct params_of<C, std::void_t<typename C::Params>> {
  using type = typename C::Params;
};
template <class C>
using params_of_t = typename params_of<C>::type;
}  // namespace detail

/// The builder a component's `static void declare(pbd::Declare<C>&)` fills. Every call throws
/// ConfigError on a malformed declaration (duplicate name, empty name, modifier without a port).
template <class C>
class Declare {
public:
  explicit Declare(ComponentSpec& spec) : spec_(spec) {}

  /// The registered type name (letters, digits, '_') and a one-line description.
  Declare& type(std::string name, std::string description);
  /// Callbacks of this component may run concurrently (no serialisation by the runtime).
  Declare& concurrent();

  /// A parameter bound to a field of C::Params; its kind follows the field type (bool, int/int64,
  /// double, std::string, std::vector<double>, std::vector<std::string>); its default is the field's
  /// in-class initialiser. `unit`: "Hz", "m", "s", "1", "" (strings).
  template <class F>
  Declare& param(std::string name, F detail::params_of_t<C>::*field, std::string unit, std::optional<double> min,
                 std::optional<double> max, std::string description);
  /// A parameter without unit or bounds (strings, lists, flags).
  template <class F>
  Declare& param(std::string name, F detail::params_of_t<C>::*field, std::string description) {
    return param(std::move(name), field, "", std::nullopt, std::nullopt, std::move(description));
  }
  /// A string parameter restricted to `choices`.
  Declare& choice(std::string name, std::string detail::params_of_t<C>::*field, std::vector<std::string> choices,
                  std::string description);

  /// An input port bound to a member Input<T> of C; T must be an IDL topic type.
  template <class T>
  Declare& read(std::string port, Input<T> C::*member, std::string topic, QosSpec qos, std::string description);
  /// An output port bound to a member Output<T> of C.
  template <class T>
  Declare& write(std::string port, Output<T> C::*member, std::string topic, QosSpec qos, std::string description);
  /// Modifiers for the port declared last.
  Declare& when_inactive();
  Declare& required();
  /// Read port: deliver on the receiving thread when the component is idle (hot path: no thread hop);
  /// otherwise samples are queued to the component's executor (the default).
  Declare& inline_delivery();
  /// Read port: the input is stale when no sample arrived for `age` of the process clock
  /// (Input::on_stale / on_fresh). Must be positive.
  Declare& max_age(std::chrono::nanoseconds age);
  /// Write port: it commands robot motion; writes are refused (WriteResult::NotArmed) until the
  /// component calls ctx().arm_motion(true) on an explicit start.
  Declare& motion();

private:
  void check_new_name(const std::string& what, const std::string& name) const;
  template <class T>
  void add_port(std::string port, std::string topic, Direction dir, QosSpec qos, std::string description,
                ComponentSpec::PortBinding binding);
  ComponentSpec& spec_;
};

/// All component types known to this process (built-ins, then plugins as they are loaded).
/// One instance per process, in libpbd_runtime.so.
class Registry {
public:
  static Registry& global();
  void add(ComponentSpec spec);                              ///< throws ConfigError on a duplicate type
  const ComponentSpec* find(const std::string& type) const;  ///< nullptr when unknown
  /// The spec of `type`; throws ConfigError "unknown component type `x` (known: a, b, c)" when unknown.
  const ComponentSpec& get(const std::string& type) const;
  std::vector<std::string> types() const;                    ///< sorted
  /// dlopen()s a plugin; its PBD_REGISTER_COMPONENT lines add its types. Throws ConfigError naming the
  /// file and dlerror() when it cannot be loaded, and when it registers nothing or a duplicate type.
  /// Loading the same file twice is a no-op.
  void load_plugin(const std::string& path);
  /// Errors of static registrations (built-in duplicates, malformed declarations), in order.
  std::vector<std::string> registration_errors() const;

  /// Used by PBD_REGISTER_COMPONENT: builds and adds a spec without throwing (errors are recorded).
  static bool register_static(ComponentSpec (*make)(), const char* class_name) noexcept;

  Registry();
  ~Registry();
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The spec of component class C (runs C::declare).
template <class C>
ComponentSpec make_spec();

}  // namespace pbd

#define PBD_DETAIL_CAT2(a, b) a##b
#define PBD_DETAIL_CAT(a, b) PBD_DETAIL_CAT2(a, b)

/// Registers a component class (which has `static void declare(pbd::Declare<C>&)`) by its declared
/// type, at load time of the program or plugin that contains the line. Use at namespace scope.
#define PBD_REGISTER_COMPONENT(Class)                                                              \
  namespace {                                                                                      \
  [[maybe_unused]] const bool PBD_DETAIL_CAT(pbd_registered_component_, __LINE__) =                \
      ::pbd::Registry::register_static(&::pbd::make_spec<Class>, #Class);                          \
  }

#include <pbd/detail/component_impl.hpp>
