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
// exception escaping a hook or callback puts the component in `error` (its process keeps running).
// The runtime enforces it: an Output writes only while active (unless declared `.when_inactive()`),
// an Input delivers only while active (unless declared `.when_inactive()`); refused writes return
// WriteResult::NotActive and refused samples are counted, never silently lost.
#pragma once

#include <pbd/topic_traits.hpp>   // pbd::TopicTraits<T> for every IDL topic type (generated in the build tree)

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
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
  std::string description;
};

/// Metadata delivered with every sample.
struct SampleInfo {
  int64_t source_timestamp_ns = 0;    ///< writer's clock when written [ns since the Unix epoch]
  int64_t reception_timestamp_ns = 0; ///< local clock at reception [ns since the Unix epoch]
  std::string writer;                 ///< GUID of the writer, as text (tells two publishers apart)
};

enum class WriteResult { Ok, NotActive, NotBound, Error };
const char* to_string(WriteResult r);

namespace detail {
class ReaderBackend;
class WriterBackend;
}  // namespace detail

/// A typed input port. Bound by the runtime before on_configure.
template <class T>
class Input {
public:
  using Callback = std::function<void(const T&, const SampleInfo&)>;
  /// Installs the sample callback (call it in on_configure). Runs on the component's executor.
  void on_sample(Callback cb) { callback_ = std::move(cb); }
  /// Copies the newest sample received so far (also without a callback); false if none yet.
  bool latest(T& out) const;
  /// Samples received but not delivered because the component was not active (or had no callback).
  uint64_t refused() const;
  /// Number of matched writers right now.
  int matched() const;
  const std::string& topic() const;   ///< the topic after remapping

private:
  friend class detail::ReaderBackend;
  Callback callback_;
  detail::ReaderBackend* backend_ = nullptr;
};

/// A typed output port. Bound by the runtime before on_configure.
template <class T>
class Output {
public:
  /// Writes one sample. Never throws, never blocks longer than the QoS's max blocking time.
  WriteResult write(const T& sample);
  int matched() const;                ///< number of matched readers right now
  const std::string& topic() const;   ///< the topic after remapping

private:
  friend class detail::WriterBackend;
  detail::WriterBackend* backend_ = nullptr;
};

// ---------------------------------------------------------------------------------------------------
// What the runtime gives a component

/// Time source: real (steady + wall) or fake/replayed. All component time goes through it.
class Clock {
public:
  virtual ~Clock() = default;
  virtual int64_t now_ns() const = 0;            ///< ns since the Unix epoch (wall or simulated)
  double now_s() const { return static_cast<double>(now_ns()) * 1e-9; }
};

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

/// The services of the runtime, handed to each component (no globals).
class Context {
public:
  virtual ~Context() = default;
  virtual const std::string& name() const = 0;          ///< component name in the composition
  virtual const std::string& process() const = 0;       ///< process name
  virtual Logger& log() = 0;
  virtual const Clock& clock() const = 0;
  /// Calls fn every period on the component's executor (first call one period from now).
  virtual TimerId every(std::chrono::nanoseconds period, std::function<void()> fn) = 0;
  /// Calls fn once after delay on the component's executor.
  virtual TimerId after(std::chrono::nanoseconds delay, std::function<void()> fn) = 0;
  virtual void cancel(TimerId id) = 0;
  /// Runs fn on the component's executor (e.g. from a worker thread the component owns).
  virtual void post(std::function<void()> fn) = 0;
  /// Puts the component in the error state with this reason (as an escaping exception would).
  virtual void fail(const std::string& reason) = 0;
};

enum class LifecycleState { Unconfigured, Inactive, Active, Error, Finalized };
const char* to_string(LifecycleState s);

/// Base class of every component. Hooks are optional; an exception escaping one puts the component in
/// LifecycleState::Error with the exception's message as the reason.
class Component {
public:
  virtual ~Component() = default;
  virtual void on_configure() {}      ///< open devices, install callbacks; inputs marked when_inactive flow after it
  virtual void on_activate() {}       ///< outputs may write from now on
  virtual void on_deactivate() {}     ///< stop commanding; outputs refuse writes after it
  virtual void on_shutdown() {}       ///< release everything (called from any state but Finalized)

  Context& ctx() { return *ctx_; }
  Logger& log() { return ctx_->log(); }
  const Clock& clock() const { return ctx_->clock(); }

private:
  friend class Runtime;
  friend class ComponentHost;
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
  std::vector<ParamInfo> params;
  std::vector<PortInfo> ports;
  bool concurrent = false;            ///< callbacks may run concurrently
  std::string origin = "built-in";    ///< "built-in" or the plugin file it came from

  // Used by the runtime:
  std::function<std::unique_ptr<Component>()> create;
  /// Sets parameter `index` of a created component (value already checked against params[index]).
  std::vector<std::function<void(Component&, const ParamValue&)>> set_param;
  /// Binds port `index` of a created component to a backend the runtime made for it.
  struct PortBinding {
    std::function<void(Component&, detail::ReaderBackend*)> bind_reader;
    std::function<void(Component&, detail::WriterBackend*)> bind_writer;
    std::function<void*()> make_type_support;   ///< new eprosima::fastdds::dds::TopicDataType (owned by caller)
    std::function<void(const void* sample, void* callback_owner, const SampleInfo&)> deliver;
  };
  std::vector<PortBinding> bindings;

  const ParamInfo* find_param(const std::string& name) const;
  const PortInfo* find_port(const std::string& name) const;
};

template <class C>
class Declare {
public:
  explicit Declare(ComponentSpec& spec) : spec_(spec) {}

  Declare& type(std::string name, std::string description);
  Declare& concurrent();

  /// A parameter bound to a field of C::Params. `unit`: "Hz", "m", "s", "1", "" (strings).
  template <class F>
  Declare& param(std::string name, F C::Params::*field, std::string unit, std::optional<double> min,
                 std::optional<double> max, std::string description);
  /// A string parameter restricted to `choices`.
  Declare& choice(std::string name, std::string C::Params::*field, std::vector<std::string> choices,
                  std::string description);

  template <class T>
  Declare& read(std::string port, Input<T> C::*member, std::string topic, QosSpec qos, std::string description);
  template <class T>
  Declare& write(std::string port, Output<T> C::*member, std::string topic, QosSpec qos, std::string description);
  /// Modifiers for the port declared last.
  Declare& when_inactive();
  Declare& required();

private:
  ComponentSpec& spec_;
};

/// All component types known to this process (built-ins, then plugins as they are loaded).
class Registry {
public:
  static Registry& global();
  void add(ComponentSpec spec);                              ///< throws ConfigError on a duplicate type
  const ComponentSpec* find(const std::string& type) const;
  std::vector<std::string> types() const;                    ///< sorted
  /// dlopen()s a plugin; its PBD_REGISTER_COMPONENT lines add its types. Throws ConfigError naming the
  /// file and dlerror() when it cannot be loaded. Loading the same file twice is a no-op.
  void load_plugin(const std::string& path);
};

template <class C>
ComponentSpec make_spec();

}  // namespace pbd

/// Registers a component class (which has `static void declare(pbd::Declare<C>&)`) by its declared type.
#define PBD_REGISTER_COMPONENT(Class) /* implemented in component_impl.hpp */

#include <pbd/detail/component_impl.hpp>
