// pbd runtime — internal: the per-component executor, context and ports (not installed).
#pragma once

#include <pbd/runtime.hpp>

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>

#include <array>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <limits>
#include <list>
#include <map>
#include <set>
#include <thread>

namespace pbd::detail {

class ComponentCore;
class FdPoller;
struct Loop;   // a fixed-rate loop (runtime_core.cpp)

/// Lateness histogram of a loop: log-linear buckets (8 per power of two), exact maximum. No allocation.
class LatencyHistogram {
public:
  void add(int64_t ns);
  int64_t percentile(double p) const;   ///< upper bound of the bucket holding the p-quantile [ns]
  int64_t max() const { return max_; }
  uint64_t count() const { return count_; }

private:
  static constexpr int kBuckets = 16 + 44 * 8;
  static int bucket(int64_t ns);
  static int64_t bucket_upper(int b);
  std::array<uint64_t, kBuckets> counts_{};
  uint64_t count_ = 0;
  int64_t max_ = 0;
};

/// Real-time settings handed to executors (from the composition's `realtime:`).
struct RtSettings {
  int priority = 0;   ///< SCHED_FIFO priority of loop threads (0: none)
};

/// A serial executor: one thread, a bounded task queue, timers, fixed-rate loops, fd watches; plus the
/// serialisation lock that inline deliveries, loop threads and lifecycle hooks also take.
class ExecutorCore {
public:
  ExecutorCore(ComponentCore& owner, const Clock& clock, SteppedClock* stepped, bool concurrent, RtSettings rt,
               size_t post_capacity);
  ~ExecutorCore();

  void start();
  void stop();                        ///< joins the threads; pending tasks are dropped
  /// A task of the component (ctx().post): false when the queue is full, stopped or in error.
  bool post(std::function<void()> fn);
  /// A task of the runtime (drains, fd events): bounded by construction, always queued until stop()
  /// (false: stopped, not queued).
  bool post_internal(std::function<void()> fn);
  TimerId add_timer(std::chrono::nanoseconds first, std::chrono::nanoseconds period, std::function<void()> fn);
  /// Reads the clock and takes q_mutex_ with no stepped-clock rebase in between (see the definition).
  int64_t lock_at_now(std::unique_lock<std::mutex>& lock);
  /// A runtime timer that reschedules itself: fn(now) returns the next due time, or -1 to stop.
  TimerId add_self_timer(int64_t due, std::function<int64_t(int64_t now)> fn);
  /// Moves a timer's due time (no allocation; the executor picks it up at its next wake-up).
  void rearm(TimerId id, int64_t due);
  TimerId add_loop(std::chrono::nanoseconds period, std::function<void()> fn);
  LoopStats loop_stats(TimerId id) const;
  LoopStats first_loop_stats() const;
  TimerId add_watch(FdPoller& poller, int fd, uint32_t events, std::function<void(uint32_t)> fn);
  void fd_ready(TimerId id, uint32_t events);   ///< from the poller thread
  /// Cancels a timer, loop or watch; after it returns the callback never runs again.
  void cancel(TimerId id);
  /// Cancels every timer, loop and watch and drops every queued component task (error, cleanup).
  void clear_component_work();
  uint64_t posts_dropped() const { return posts_dropped_.load(std::memory_order_relaxed); }
  bool busy() const { return busy_.load(std::memory_order_acquire) != 0; }   ///< a task queued or running

  /// Inline entry for a delivery from a foreign thread: succeeds only when the component is idle (no
  /// task queued or running, not already inside it on this thread, lock free). Pair with leave().
  bool try_enter();
  void enter();                       ///< blocking entry (host thread, loop threads, stepped clocks)
  void leave();
  bool inside() const;                ///< the calling thread is inside this executor
  bool concurrent() const { return concurrent_; }

  // Stepped-clock driving:
  int64_t next_due() const;           ///< earliest timer due time, INT64_MAX when none
  void fire_one_due(int64_t now);     ///< runs the earliest timer due at or before now
  void shift(int64_t delta);          ///< moves every due time by delta (rebase)

private:
  struct Timer {
    int64_t due = 0;
    int64_t period = 0;               // 0: one-shot (or self-rescheduling)
    std::shared_ptr<std::function<void()>> fn;
    std::shared_ptr<std::function<int64_t(int64_t)>> self;   // self-rescheduling runtime timer
    Loop* loop = nullptr;      // a loop stepped by a driven clock
  };
  struct Task {
    std::function<void()> fn;
    bool internal = false;
  };
  struct Watch {
    FdPoller* poller = nullptr;
    int fd = -1;
    uint32_t events = 0;
    std::shared_ptr<std::function<void(uint32_t)>> fn;
  };
  void loop_main();
  void loop_thread_main(Loop* l);
  void run_timer(TimerId id, const Timer& t, int64_t now, std::unique_lock<std::mutex>& lock);
  bool pop_due_timer(int64_t now, TimerId& id, Timer& out);
  void run_serial(const std::function<void()>& fn, const char* what);
  bool callbacks_allowed() const;
  struct Released {   // what cancel/clear release after dropping q_mutex_ (lock order: poller → executor)
    std::vector<std::unique_ptr<Loop>> joins;
    std::vector<std::pair<TimerId, Watch>> watches;
  };
  void cancel_locked(TimerId id, std::unique_lock<std::mutex>& lock, Released& out);
  void release(Released& r);
  void keep_final_stats(const Loop& l);

  ComponentCore& owner_;
  const Clock& clock_;
  SteppedClock* stepped_;
  const bool concurrent_;
  const RtSettings rt_;
  const size_t post_capacity_;
  std::mutex run_mutex_;              // held while a callback of a serial component runs
  mutable std::mutex q_mutex_;        // guards everything below
  std::condition_variable cv_;
  std::condition_variable fired_cv_;  // a firing timer finished
  std::condition_variable loop_cv_;   // wakes sleeping loop threads (cancel, stop)
  std::deque<Task> tasks_;
  size_t component_tasks_ = 0;        // tasks_ entries that are not internal
  std::map<TimerId, Timer> timers_;
  std::map<TimerId, Watch> watches_;
  std::list<std::unique_ptr<Loop>> loops_;
  std::vector<std::unique_ptr<Loop>> retired_;   // cancelled from inside: joined at stop()
  std::deque<std::pair<TimerId, LoopStats>> final_stats_;   // of the last cancelled loops (bounded)
  TimerId next_id_ = 1;
  TimerId firing_id_ = 0;             // timer popped and about to run / running
  TimerId watch_firing_id_ = 0;       // fd watch whose callback is running
  bool firing_cancelled_ = false;
  std::atomic<size_t> busy_{0};       // tasks queued or running
  std::atomic<uint64_t> posts_dropped_{0};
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
                const Clock& clock, SteppedClock* stepped, const LogSink& sink, Logger::Level min_level,
                RtSettings rt, FdPoller* poller, std::function<void()> on_change);
  ~ComponentCore() override;

  // Context
  const std::string& name() const override { return instance_.name; }
  const std::string& process() const override { return process_; }
  Logger& log() override { return *this; }
  const Clock& clock() const override { return clock_; }
  TimerId every(std::chrono::nanoseconds period, std::function<void()> fn) override;
  TimerId after(std::chrono::nanoseconds delay, std::function<void()> fn) override;
  TimerId loop(std::chrono::nanoseconds period, std::function<void()> fn) override;
  LoopStats loop_stats(TimerId id) const override { return executor_.loop_stats(id); }
  void cancel(TimerId id) override { executor_.cancel(id); }
  bool post(std::function<void()> fn) override;
  TimerId watch_fd(int fd, uint32_t events, std::function<void(uint32_t)> fn) override;
  void arm_motion(bool armed) override;
  bool motion_armed() const override { return armed_.load(std::memory_order_acquire); }
  void fail(const std::string& reason) override;
  void exit_process(int exit_code, const std::string& why) override;
  /// Set by the host: where exit_process requests go (the host's HostOptions::on_exit_request, once).
  void set_exit_handler(std::function<void(int, const std::string&)> h) { exit_handler_ = std::move(h); }
  std::unique_ptr<ClockPublisher> make_clock_publisher(const std::string& topic, const std::string& source) override;
  /// Set by the host once its participant exists (make_clock_publisher needs it).
  void set_participant(eprosima::fastdds::dds::DomainParticipant* p) { participant_ = p; }
  eprosima::fastdds::dds::DomainParticipant* participant() const { return participant_; }
  /// Set by the host with its participant: the composition and machine it joined with (raw::own_domain).
  void set_dds_target(const Composition* composition, const std::string& machine) {
    composition_ = composition;
    machine_ = machine;
  }
  const Composition* composition() const { return composition_; }
  const std::string& machine() const { return machine_; }
  // Logger
  void log(Level level, const std::string& message) override;

  /// Runs a lifecycle hook under the serialisation; true if it returned and the state is not Error.
  bool run_hook(const char* what, void (Component::*hook)());
  bool configure();
  bool activate();
  void deactivate();
  bool cleanup();                     ///< Inactive or Error → Unconfigured (on_cleanup)
  void shutdown();
  void schedule_drains();             ///< lets readers deliver what they kept (latched inputs)
  /// Enables (announces) the DDS readers of the inputs that accept from now on; false (and fail()) if
  /// Fast DDS refused one.
  bool enable_readers(bool when_inactive_only);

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
  /// Inputs deliver: accepting, and no lifecycle transition is waiting to enter (a deactivation or
  /// shutdown must not wait behind a long queue of samples).
  bool delivering(bool when_inactive) const {
    return accepting(when_inactive) && !inputs_closed_.load(std::memory_order_acquire);
  }
  LifecycleState state() const { return state_.load(std::memory_order_acquire); }
  std::string reason() const;
  int64_t state_since_ns() const { return state_since_ns_.load(); }
  void set_state(LifecycleState s);
  /// from → to only if the state is still `from` (a concurrent fail() wins); true if it moved.
  bool transition(LifecycleState from, LifecycleState to);

  const ComponentSpec& spec() const { return spec_; }
  const ComponentInstance& instance() const { return instance_; }
  Component& component() { return *component_; }
  ExecutorCore& executor() { return executor_; }
  std::vector<std::unique_ptr<ReaderPort>>& readers() { return readers_; }
  std::vector<std::unique_ptr<WriterPort>>& writers() { return writers_; }
  const std::vector<std::unique_ptr<ReaderPort>>& readers() const { return readers_; }
  uint32_t stale_inputs() const;

  std::atomic<uint64_t> samples_in{0};       // delivered to callbacks
  std::atomic<uint64_t> samples_out{0};      // written
  std::atomic<uint64_t> samples_refused{0};  // taken, not delivered
  std::atomic<uint64_t> samples_dropped{0};  // lost to full queues or unreadable versions
  std::atomic<uint64_t> samples_lost{0};     // never reached a reader (DDS SampleLost), all inputs
  std::atomic<uint64_t> writes_refused{0};   // write() != Ok
  std::atomic<uint64_t> errors{0};           // fail() calls
  std::atomic<uint64_t> recoveries{0};       // in-place recoveries

private:
  const ComponentSpec& spec_;
  ComponentInstance instance_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  const Composition* composition_ = nullptr;   // the host's (outlives the component)
  std::string machine_;
  std::string process_;
  const Clock& clock_;
  LogSink sink_;
  Logger::Level min_level_;
  std::string prefix_;
  FdPoller* poller_;
  std::function<void()> on_change_;
  std::atomic<LifecycleState> state_{LifecycleState::Unconfigured};
  std::atomic<int64_t> state_since_ns_{0};
  std::atomic<bool> armed_{false};
  std::atomic<bool> inputs_closed_{false};   // set while deactivate / shutdown waits to enter
  std::function<void(int, const std::string&)> exit_handler_;   // the host's, set before the executor starts
  mutable std::mutex reason_mutex_;
  std::string reason_;
  std::unique_ptr<Component> component_;
  std::vector<std::unique_ptr<ReaderPort>> readers_;
  std::vector<std::unique_ptr<WriterPort>> writers_;
  ExecutorCore executor_;   // last: destroyed (joined) first
};

/// The DDS reader of one Input port: a pool of preallocated samples (free → pending FIFO → in use →
/// latest), filled on the receiving thread and delivered on the component's executor (or inline).
class ReaderPort final : public ReaderBackend, public eprosima::fastdds::dds::DataReaderListener {
public:
  /// What the reader's effective QoS (the declared preset or the composition's XML profile) says.
  struct Effective {
    bool reliable = true;
    bool latched = false;   ///< transient-local
    int32_t depth = 1;      ///< history depth (KEEP_ALL: max samples per instance)
    bool keep_all = false;  ///< KEEP_ALL: a full queue leaves samples in the DDS history (back-pressure)
  };
  ReaderPort(ComponentCore& core, InputBase* input, std::string topic, const PortInfo& info,
             const ComponentSpec::PortBinding& binding, eprosima::fastdds::dds::TopicDataType* type, Effective qos);
  ~ReaderPort() override;
  int matched() const override;
  const std::string& topic() const override { return topic_; }
  uint64_t refused() const override { return refused_.load(std::memory_order_relaxed); }
  uint64_t dropped() const override { return dropped_.load(std::memory_order_relaxed); }
  uint64_t lost() const override { return lost_.load(std::memory_order_relaxed); }
  bool fresh() const override { return fresh_.load(std::memory_order_acquire); }
  bool with_latest(void (*fn)(const void*, void*), void* ctx) const override;

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  void on_requested_deadline_missed(eprosima::fastdds::dds::DataReader* reader,
                                    const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& status) override;
  void on_sample_lost(eprosima::fastdds::dds::DataReader* reader,
                      const eprosima::fastdds::dds::SampleLostStatus& status) override;

  /// A new DDS reader, created disabled (the host's subscriber does not auto-enable): enable() announces it.
  void set_reader(eprosima::fastdds::dds::DataReader* r) {
    enabled_.store(false);
    reader_.store(r);
  }
  /// Enables the DDS reader (once per reader): only now is it announced, matched by writers and fed.
  /// Called when the component starts accepting on this input (ComponentCore::configure for a
  /// `.when_inactive()` port, ComponentCore::activate for every port), so that a writer that has matched
  /// it (e.g. one that waits for its readers) never sends to an input that would take and refuse.
  /// False if Fast DDS refused.
  bool enable();
  bool when_inactive() const { return when_inactive_; }
  eprosima::fastdds::dds::DataReader* reader() const { return reader_.load(); }
  const PortInfo& info() const { return info_port_; }
  void schedule_drain();
  void close();                       ///< no more deliveries; waits for a running listener call
  void reopen();                      ///< after close(): deliveries again (a recreated reader)
  void reset();                       ///< drops pending samples (counted refused), staleness unknown again
  void start_staleness();             ///< at activation: the max_age watchdog (no-op without max_age)
  void stop_staleness();              ///< at deactivation
  bool stale() const { return has_max_age_ && !fresh_.load(std::memory_order_acquire); }

private:
  struct Slot {
    void* data = nullptr;
    int64_t source_ns = 0;
    int64_t reception_ns = 0;
    eprosima::fastrtps::rtps::InstanceHandle_t publication;
  };
  size_t fill(eprosima::fastdds::dds::DataReader* reader);  // DDS history → pending (any thread)
  size_t fill_locked(eprosima::fastdds::dds::DataReader* reader);
  size_t deliver_pending(size_t limit);                     // pending → callback (inside the executor)
  bool deliver(Slot& s);                                    // false: unreadable, not kept as latest
  void pump(eprosima::fastdds::dds::DataReader* reader);    // fill + deliver until both are idle
  int pop_free_locked();
  void make_latest_locked(int idx);
  int64_t on_stale_check(int64_t now);

  ComponentCore& core_;
  InputBase* input_;
  std::string topic_;
  PortInfo info_port_;
  bool when_inactive_;
  bool latched_;                      // transient-local: kept in the DDS history until accepted
  bool reliable_;
  bool keep_all_;
  bool inline_;
  bool has_max_age_;
  int64_t max_age_ns_;
  uint16_t schema_version_;
  uint16_t (*version_of_)(const void*);
  eprosima::fastdds::dds::TopicDataType* type_;   // creates / deletes the slots' samples
  std::atomic<eprosima::fastdds::dds::DataReader*> reader_{nullptr};
  std::atomic<uint64_t> refused_{0};
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> lost_{0};
  std::atomic<uint64_t> lost_logged_{0}; // lost_ when it was last logged (Fast DDS may call from several threads)
  std::atomic<bool> enabled_{false};     // reader_ enabled (announced)
  std::atomic<bool> drain_pending_{false};
  std::atomic<bool> closing_{false};
  std::atomic<int> inflight_{0};
  std::atomic<bool> fresh_{false};
  std::atomic<int64_t> last_rx_ns_{0};   // monotonic process time of the newest accepted sample
  bool stale_reported_ = false;          // executor-only
  std::mutex deliver_mutex_;             // concurrent components: one delivery per port at a time
  std::mutex fill_mutex_;                // one filler at a time (only try-locked: see fill())
  std::atomic<bool> fill_again_{false};
  TimerId stale_timer_ = 0;              // executor-only
  bool version_warned_ = false;
  mutable std::mutex ring_mutex_;        // guards the indices below
  std::vector<Slot> slots_;
  std::vector<int> free_;
  std::vector<int> pending_;             // FIFO ring of slot indices (no allocation while filling)
  size_t pending_head_ = 0;
  size_t pending_count_ = 0;
  size_t capacity_ = 1;                  // pending samples at most
  int in_use_ = -1;
  int latest_ = -1;
  int spare_ = -1;                       // taken into when the queue is full (fill_mutex_ held)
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
  bool motion_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

/// One epoll thread per process: watched descriptors become internal tasks of their component.
class FdPoller {
public:
  FdPoller();
  ~FdPoller();
  /// Registers (fd, events) for executor `e`'s watch `id`; throws ConfigError when epoll refuses.
  void add(ExecutorCore* e, TimerId id, int fd, uint32_t events);
  void rearm(ExecutorCore* e, TimerId id, int fd, uint32_t events);
  void remove(ExecutorCore* e, TimerId id, int fd);
  void stop();

private:
  void run();
  uint64_t key_of(ExecutorCore* e, TimerId id);
  int epfd_ = -1;
  int wake_fd_ = -1;
  std::mutex mutex_;
  std::map<uint64_t, std::pair<ExecutorCore*, TimerId>> entries_;
  std::map<std::pair<ExecutorCore*, TimerId>, uint64_t> keys_;
  uint64_t next_key_ = 1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace pbd::detail

namespace pbd::detail {

/// The clock of a `clock: topic` process: follows pbd::msg::ClockTick samples, fires what falls due
/// (on its own thread, each callback under its component's serialisation), then acknowledges the tick
/// with a pbd::msg::ClockAck so a lockstep publisher can go on.
class TopicClock final : public SteppedClock {
public:
  using LogFn = std::function<void(Logger::Level, const std::string&)>;
  TopicClock(int64_t start_ns, LogFn log);
  ~TopicClock() override;
  ClockKind kind() const override { return ClockKind::Topic; }
  /// Creates the tick reader and the ack writer on `participant` and starts following. Throws ConfigError.
  void start(eprosima::fastdds::dds::DomainParticipant* participant, const std::string& topic,
             const std::string& follower, double lost_after_s);
  /// Stops following (before the participant's entities are deleted).
  void stop();
  uint64_t ticks() const { return ticks_.load(); }
  bool lost() const { return lost_.load(); }

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LogFn log_;
  std::atomic<uint64_t> ticks_{0};
  std::atomic<bool> lost_{false};
};

/// The topic `name` of `participant` with type `type_name` (registered from `make_type` when missing):
/// looked up first, so the host, a topic clock and a clock publisher can share one participant.
eprosima::fastdds::dds::Topic* find_or_create_topic(eprosima::fastdds::dds::DomainParticipant* participant,
                                                    const std::string& name, const std::string& type_name,
                                                    const std::function<eprosima::fastdds::dds::TopicDataType*()>& make_type);

}  // namespace pbd::detail
