// pbd runtime — internal: the per-component executor, context and ports (not installed).
#pragma once

#include <pbd/runtime.hpp>

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <limits>
#include <map>
#include <thread>

namespace pbd::detail {

class ComponentCore;

/// A serial executor: one thread, a task queue, timers; plus the serialisation lock that inline
/// deliveries and lifecycle hooks also take.
class ExecutorCore {
public:
  ExecutorCore(ComponentCore& owner, const Clock& clock, FakeClock* fake, bool concurrent);
  ~ExecutorCore();

  void start();
  void stop();                        ///< joins the thread; pending tasks are dropped
  void post(std::function<void()> fn);
  TimerId add_timer(std::chrono::nanoseconds first, std::chrono::nanoseconds period, std::function<void()> fn);
  void cancel(TimerId id);

  /// Inline entry for a delivery from a foreign thread: succeeds only when the component is idle (no
  /// task queued or running, not already inside it on this thread, lock free). Pair with leave().
  bool try_enter();
  void enter();                       ///< blocking entry (host thread, FakeClock advance)
  void leave();
  bool concurrent() const { return concurrent_; }

  // FakeClock driving:
  int64_t next_due() const;           ///< earliest timer due time, INT64_MAX when none
  void fire_one_due(int64_t now);     ///< runs the earliest timer due at or before now

private:
  struct Timer {
    int64_t due = 0;
    int64_t period = 0;               // 0: one-shot
    std::shared_ptr<std::function<void()>> fn;
  };
  void loop();
  void run_serial(const std::function<void()>& fn);
  bool pop_due_timer(int64_t now, std::shared_ptr<std::function<void()>>& fn);

  ComponentCore& owner_;
  const Clock& clock_;
  FakeClock* fake_;
  const bool concurrent_;
  std::mutex run_mutex_;              // held while a callback of a serial component runs
  mutable std::mutex q_mutex_;        // guards tasks_, timers_, stop_
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  std::map<TimerId, Timer> timers_;
  TimerId next_timer_ = 1;
  std::atomic<size_t> busy_{0};       // tasks queued or running
  bool stop_ = false;
  bool started_ = false;
  std::thread thread_;
};

class ReaderPort;
class WriterPort;

/// Everything the host keeps per component.
class ComponentCore final : public Context, public Logger {
public:
  ComponentCore(const ComponentSpec& spec, const ComponentInstance& instance, const std::string& process,
                const Clock& clock, FakeClock* fake, const LogSink& sink, Logger::Level min_level,
                std::function<void()> on_change);
  ~ComponentCore() override;

  // Context
  const std::string& name() const override { return instance_.name; }
  const std::string& process() const override { return process_; }
  Logger& log() override { return *this; }
  const Clock& clock() const override { return clock_; }
  TimerId every(std::chrono::nanoseconds period, std::function<void()> fn) override;
  TimerId after(std::chrono::nanoseconds delay, std::function<void()> fn) override;
  void cancel(TimerId id) override { executor_.cancel(id); }
  void post(std::function<void()> fn) override;
  void fail(const std::string& reason) override;
  // Logger
  void log(Level level, const std::string& message) override;

  /// Runs a lifecycle hook under the serialisation; true if it returned and the state is not Error.
  bool run_hook(const char* what, void (Component::*hook)());
  bool configure();
  bool activate();
  void deactivate();
  void shutdown();
  void schedule_drains();             ///< lets readers deliver what they kept (latched inputs)

  /// Calls fn(), turning an escaping exception into fail(). Never throws.
  template <class F>
  void guarded(const char* what, F&& fn) noexcept {
    try {
      fn();
    } catch (const std::exception& e) {
      fail(std::string(what) + ": " + e.what());
    } catch (...) {
      fail(std::string(what) + ": unknown exception");
    }
  }

  bool accepting(bool when_inactive) const {
    const auto s = state_.load(std::memory_order_acquire);
    return s == LifecycleState::Active || (when_inactive && s == LifecycleState::Inactive);
  }
  LifecycleState state() const { return state_.load(std::memory_order_acquire); }
  std::string reason() const;
  int64_t state_since_ns() const { return state_since_ns_.load(); }
  void set_state(LifecycleState s);

  const ComponentSpec& spec() const { return spec_; }
  const ComponentInstance& instance() const { return instance_; }
  Component& component() { return *component_; }
  ExecutorCore& executor() { return executor_; }
  std::vector<std::unique_ptr<ReaderPort>>& readers() { return readers_; }
  std::vector<std::unique_ptr<WriterPort>>& writers() { return writers_; }

  std::atomic<uint64_t> samples_in{0};       // delivered to callbacks
  std::atomic<uint64_t> samples_out{0};      // written
  std::atomic<uint64_t> samples_refused{0};  // taken, not delivered
  std::atomic<uint64_t> writes_refused{0};   // write() != Ok
  std::atomic<uint64_t> errors{0};           // fail() calls

private:
  const ComponentSpec& spec_;
  ComponentInstance instance_;
  std::string process_;
  const Clock& clock_;
  LogSink sink_;
  Logger::Level min_level_;
  std::string prefix_;
  std::function<void()> on_change_;
  std::atomic<LifecycleState> state_{LifecycleState::Unconfigured};
  std::atomic<int64_t> state_since_ns_{0};
  mutable std::mutex reason_mutex_;
  std::string reason_;
  std::unique_ptr<Component> component_;
  std::vector<std::unique_ptr<ReaderPort>> readers_;
  std::vector<std::unique_ptr<WriterPort>> writers_;
  ExecutorCore executor_;   // last: destroyed (joined) first
};

/// The DDS reader of one Input port.
class ReaderPort final : public ReaderBackend, public eprosima::fastdds::dds::DataReaderListener {
public:
  ReaderPort(ComponentCore& core, InputBase* input, std::string topic, const PortInfo& info);
  int matched() const override;
  const std::string& topic() const override { return topic_; }
  uint64_t refused() const override { return refused_.load(std::memory_order_relaxed); }
  std::recursive_mutex& buffer_mutex() const override { return buffer_mutex_; }

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  void on_requested_deadline_missed(eprosima::fastdds::dds::DataReader* reader,
                                    const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& status) override;

  void set_reader(eprosima::fastdds::dds::DataReader* r) { reader_.store(r); }
  eprosima::fastdds::dds::DataReader* reader() const { return reader_.load(); }
  void schedule_drain();
  void close();                       ///< no more deliveries; waits for a running listener call

private:
  void drain(eprosima::fastdds::dds::DataReader* reader);
  ComponentCore& core_;
  InputBase* input_;
  std::string topic_;
  bool when_inactive_;
  bool latched_;                      // transient-local: kept in the DDS history until accepted
  std::atomic<eprosima::fastdds::dds::DataReader*> reader_{nullptr};
  std::atomic<uint64_t> refused_{0};
  std::atomic<bool> drain_pending_{false};
  std::atomic<bool> closing_{false};
  std::atomic<int> inflight_{0};
  mutable std::recursive_mutex buffer_mutex_;
  eprosima::fastdds::dds::SampleInfo dds_info_;
  SampleInfo info_;
  eprosima::fastrtps::rtps::InstanceHandle_t last_writer_;
  uint64_t deadline_missed_ = 0;
};

/// The DDS writer of one Output port.
class WriterPort final : public WriterBackend {
public:
  WriterPort(ComponentCore& core, std::string topic, const PortInfo& info);
  WriteResult write(const void* sample) override;
  int matched() const override;
  const std::string& topic() const override { return topic_; }
  void set_writer(eprosima::fastdds::dds::DataWriter* w) { writer_ = w; }
  eprosima::fastdds::dds::DataWriter* writer() const { return writer_; }

private:
  ComponentCore& core_;
  std::string topic_;
  bool when_inactive_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

}  // namespace pbd::detail
