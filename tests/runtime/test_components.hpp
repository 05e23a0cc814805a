// Components used by the runtime tests (registered in runtime_tests itself).
#pragma once

#include <pbd/component.hpp>
#include <pbd/msg/Example.h>
#include <pbd/msg/System.h>
#include <pbd/runtime.hpp>

#include <atomic>
#include <chrono>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

namespace pbd::test {

struct ProbeParams {
  int64_t work_us = 0;                  // busy time per callback [us]
  int64_t throw_at = -1;                // throw in the callback of this seq (-1: never)
  bool fail_activate = false;           // on_activate throws
  bool throw_deactivate = false;        // on_deactivate throws
  bool throw_shutdown = false;          // on_shutdown throws
  double timer_ms = 0.0;                // period of a counting timer [ms] (0: none)
  std::vector<double> gains{1.0, 2.0};  // unused: a list parameter
  std::vector<std::string> tags;        // unused: a list-of-strings parameter
  int ratio = 3;                        // unused: a plain int parameter
};

/// Records everything that reaches it; detects overlapping callbacks.
class TestProbe : public ComponentWith<ProbeParams> {
public:
  static void declare(Declare<TestProbe>& d);
  void on_configure() override;
  void on_activate() override;
  void on_deactivate() override;
  void on_shutdown() override;

  WriteResult write_now(uint64_t seq);                   ///< from the calling thread
  void post_write(uint64_t seq);                          ///< from the probe's executor
  std::thread::id executor_thread();                      ///< the probe's executor thread
  /// Occupies the executor until the returned function is called.
  std::function<void()> block();

  std::vector<uint64_t> seqs() const;
  std::vector<uint16_t> versions() const;                 ///< schema_version of every sample on `in`
  std::vector<uint64_t> latched_seqs() const;
  std::vector<uint64_t> state_seqs() const;               ///< seqs received on the best-effort `state_in`
  uint64_t state_dropped() const { return state_in_.dropped(); }
  std::vector<std::thread::id> threads() const;
  std::vector<int64_t> latencies_ns() const;              ///< reception - source stamp of every sample on `in`
  int configures() const { return configures_.load(); }
  int overlaps() const { return overlaps_.load(); }
  int ticks() const { return ticks_.load(); }
  uint64_t refused_in() const { return in_.refused(); }
  int in_matched() const { return in_.matched(); }       ///< writers matched by `in`
  int out_matched() const { return out_.matched(); }     ///< readers matched by `out`
  void post_fn(std::function<void()> fn) { ctx().post(std::move(fn)); }
  Context& context() { return ctx(); }

protected:
  template <class C>
  static void declare_probe(Declare<C>& d, const char* type, bool inline_in);

private:
  void enter();
  void leave();
  Input<msg::ExampleSample> in_;
  Input<msg::ExampleSample> latched_in_;
  Input<msg::ExampleSample> state_in_;
  Output<msg::ExampleSample> out_;
  msg::ExampleSample buf_;
  mutable std::mutex mutex_;
  std::vector<uint64_t> seqs_, latched_, state_;
  std::vector<uint16_t> versions_;
  std::vector<std::thread::id> threads_;
  std::vector<int64_t> latencies_;
  std::atomic<int> inside_{0}, overlaps_{0}, ticks_{0}, configures_{0};
};

/// A TestProbe whose `in` is declared `.inline_delivery()`.
class TestInlineProbe : public TestProbe {
public:
  static void declare(Declare<TestInlineProbe>& d);
};

/// Commands "motion" on test/cmd every 5 ms once active; `start` arms it, `crash` throws.
class TestCommander : public Component {
public:
  static void declare(Declare<TestCommander>& d);
  void on_configure() override;
  void on_activate() override;
  int ok() const { return ok_.load(); }
  int not_armed() const { return not_armed_.load(); }

private:
  Input<msg::ExampleSample> start_, crash_;
  Output<msg::ExampleSample> cmd_;
  msg::ExampleSample buf_;
  std::atomic<int> ok_{0}, not_armed_{0};
};

/// An input with a 100 ms max age: counts on_stale / on_fresh.
class TestStaleProbe : public Component {
public:
  static void declare(Declare<TestStaleProbe>& d);
  void on_configure() override;
  int stale() const { return stale_.load(); }
  int fresh() const { return fresh_.load(); }
  bool input_fresh() const { return in_.fresh(); }
  uint64_t received() const { return received_.load(); }

private:
  Input<msg::ExampleSample> in_;
  std::atomic<int> stale_{0}, fresh_{0};
  std::atomic<uint64_t> received_{0};
};

/// Writes on demand; its `out` also writes while inactive.
class TestTalker : public Component {
public:
  static void declare(Declare<TestTalker>& d);
  WriteResult say(uint64_t seq);
  WriteResult latch(uint64_t seq);
  WriteResult say_with_version(uint64_t seq, uint16_t version);   ///< `out` with this schema_version
  WriteResult state(uint64_t seq);                                 ///< `state_out` (best-effort keep-last 1)

private:
  Output<msg::ExampleSample> out_;
  Output<msg::ExampleSample> latched_out_;
  Output<msg::ExampleSample> state_out_;
  msg::ExampleSample buf_;
  std::mutex mutex_;
};

/// Collects the heartbeats of system/heartbeat (also while inactive).
class StatusProbe : public Component {
public:
  static void declare(Declare<StatusProbe>& d);
  void on_configure() override;
  bool get(const std::string& component, msg::ComponentHeartbeat& out) const;

private:
  Input<msg::ComponentHeartbeat> in_;
  mutable std::mutex mutex_;
  std::map<std::string, msg::ComponentHeartbeat> last_;
};

/// Polls pred every 2 ms until it holds or timeout passes.
bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout = std::chrono::seconds(10));

/// A composition with one machine `local` (127.0.0.1) and the given processes.
Composition make_composition(int domain, std::vector<ProcessSpec> processes);
ProcessSpec make_process(const std::string& name, std::vector<ComponentInstance> components);
ComponentInstance make_instance(const std::string& type, const std::string& name,
                                std::map<std::string, ParamValue> params = {},
                                std::map<std::string, std::string> remaps = {});
/// Host options that keep the test log quiet (warnings and errors only) unless PBD_TEST_VERBOSE is set.
HostOptions quiet_options();

}  // namespace pbd::test
