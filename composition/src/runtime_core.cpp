// pbd runtime — executors, component contexts, reader/writer ports.
#include "runtime_core.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastrtps/rtps/common/Guid.h>

#include <cstring>
#include <sstream>

namespace pbd::detail {

namespace {

// The executors the current thread is inside (innermost last). Fixed size: no allocation.
constexpr int kMaxDepth = 32;
thread_local const ExecutorCore* t_stack[kMaxDepth];
thread_local int t_depth = 0;

bool on_stack(const ExecutorCore* e) {
  for (int i = 0; i < t_depth; ++i) {
    if (t_stack[i] == e) {
      return true;
    }
  }
  return false;
}

void push(const ExecutorCore* e) {
  if (t_depth < kMaxDepth) {
    t_stack[t_depth] = e;
  }
  ++t_depth;
}

void pop() { --t_depth; }

int64_t to_ns(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<int64_t>(t.seconds()) * 1'000'000'000 + static_cast<int64_t>(t.nanosec());
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// ExecutorCore

ExecutorCore::ExecutorCore(ComponentCore& owner, const Clock& clock, FakeClock* fake, bool concurrent)
    : owner_(owner), clock_(clock), fake_(fake), concurrent_(concurrent) {
  if (fake_) {
    fake_->attach(this);
  }
}

ExecutorCore::~ExecutorCore() { stop(); }

void ExecutorCore::start() {
  std::lock_guard<std::mutex> lock(q_mutex_);
  if (!started_) {
    started_ = true;
    thread_ = std::thread([this] { loop(); });
  }
}

void ExecutorCore::stop() {
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) {
    thread_.join();
  }
  if (fake_) {
    fake_->detach(this);
    fake_ = nullptr;
  }
  std::lock_guard<std::mutex> lock(q_mutex_);
  busy_.fetch_sub(tasks_.size());
  tasks_.clear();
  timers_.clear();
}

void ExecutorCore::post(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    if (stop_) {
      return;
    }
    busy_.fetch_add(1, std::memory_order_acq_rel);
    tasks_.push_back(std::move(fn));
  }
  cv_.notify_one();
}

TimerId ExecutorCore::add_timer(std::chrono::nanoseconds first, std::chrono::nanoseconds period,
                                std::function<void()> fn) {
  TimerId id;
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    id = next_timer_++;
    Timer t;
    t.due = clock_.now_ns() + first.count();
    t.period = period.count();
    t.fn = std::make_shared<std::function<void()>>(std::move(fn));
    timers_.emplace(id, std::move(t));
  }
  cv_.notify_one();
  return id;
}

void ExecutorCore::cancel(TimerId id) {
  std::lock_guard<std::mutex> lock(q_mutex_);
  timers_.erase(id);
}

bool ExecutorCore::try_enter() {
  if (on_stack(this) || busy_.load(std::memory_order_acquire) != 0) {
    return false;
  }
  if (!run_mutex_.try_lock()) {
    return false;
  }
  push(this);
  return true;
}

void ExecutorCore::enter() {
  if (!concurrent_) {
    run_mutex_.lock();
  }
  push(this);
}

void ExecutorCore::leave() {
  pop();
  if (!concurrent_) {
    run_mutex_.unlock();
  }
}

void ExecutorCore::run_serial(const std::function<void()>& fn) {
  enter();
  owner_.guarded("callback", fn);
  leave();
}

int64_t ExecutorCore::next_due() const {
  std::lock_guard<std::mutex> lock(q_mutex_);
  int64_t best = std::numeric_limits<int64_t>::max();
  for (const auto& [id, t] : timers_) {
    best = std::min(best, t.due);
  }
  return best;
}

bool ExecutorCore::pop_due_timer(int64_t now, std::shared_ptr<std::function<void()>>& fn) {
  // q_mutex_ held by the caller.
  auto best = timers_.end();
  for (auto it = timers_.begin(); it != timers_.end(); ++it) {
    if (it->second.due <= now && (best == timers_.end() || it->second.due < best->second.due)) {
      best = it;
    }
  }
  if (best == timers_.end()) {
    return false;
  }
  fn = best->second.fn;
  if (best->second.period > 0) {
    best->second.due += best->second.period;
    if (!fake_ && best->second.due <= now) {
      best->second.due = now + best->second.period;   // real time fell behind: no burst of catch-up calls
    }
  } else {
    timers_.erase(best);
  }
  return true;
}

void ExecutorCore::fire_one_due(int64_t now) {
  std::shared_ptr<std::function<void()>> fn;
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    if (stop_ || !pop_due_timer(now, fn)) {
      return;
    }
  }
  const auto s = owner_.state();
  if (s == LifecycleState::Error || s == LifecycleState::Finalized) {
    return;
  }
  run_serial(*fn);
}

void ExecutorCore::loop() {
  std::unique_lock<std::mutex> lock(q_mutex_);
  while (!stop_) {
    if (!tasks_.empty()) {
      std::function<void()> task = std::move(tasks_.front());
      tasks_.pop_front();
      lock.unlock();
      run_serial(task);
      task = nullptr;
      busy_.fetch_sub(1, std::memory_order_acq_rel);
      lock.lock();
      continue;
    }
    if (!fake_) {
      std::shared_ptr<std::function<void()>> fn;
      const int64_t now = clock_.now_ns();
      if (pop_due_timer(now, fn)) {
        busy_.fetch_add(1, std::memory_order_acq_rel);
        lock.unlock();
        const auto s = owner_.state();
        if (s != LifecycleState::Error && s != LifecycleState::Finalized) {
          run_serial(*fn);
        }
        busy_.fetch_sub(1, std::memory_order_acq_rel);
        lock.lock();
        continue;
      }
      int64_t due = std::numeric_limits<int64_t>::max();
      for (const auto& [id, t] : timers_) {
        due = std::min(due, t.due);
      }
      if (due != std::numeric_limits<int64_t>::max()) {
        cv_.wait_for(lock, std::chrono::nanoseconds(std::max<int64_t>(due - now, 0)));
        continue;
      }
    }
    cv_.wait(lock);
  }
}

// ------------------------------------------------------------------------------------------------
// ComponentCore

ComponentCore::ComponentCore(const ComponentSpec& spec, const ComponentInstance& instance, const std::string& process,
                             const Clock& clock, FakeClock* fake, const LogSink& sink, Logger::Level min_level,
                             std::function<void()> on_change)
    : spec_(spec),
      instance_(instance),
      process_(process),
      clock_(clock),
      sink_(sink),
      min_level_(min_level),
      prefix_("[" + process + "/" + instance.name + "]"),
      on_change_(std::move(on_change)),
      executor_(*this, clock, fake, spec.concurrent) {
  state_since_ns_ = clock_.now_ns();
  component_ = spec_.create();
  component_->ctx_ = this;
}

ComponentCore::~ComponentCore() { executor_.stop(); }

TimerId ComponentCore::every(std::chrono::nanoseconds period, std::function<void()> fn) {
  if (period.count() <= 0) {
    throw ConfigError(prefix_ + " every(): the period must be positive");
  }
  return executor_.add_timer(period, period, std::move(fn));
}

TimerId ComponentCore::after(std::chrono::nanoseconds delay, std::function<void()> fn) {
  return executor_.add_timer(delay, std::chrono::nanoseconds(0), std::move(fn));
}

void ComponentCore::post(std::function<void()> fn) { executor_.post(std::move(fn)); }

void ComponentCore::log(Level level, const std::string& message) {
  if (level >= min_level_ && sink_) {
    sink_(level, prefix_, message);
  }
}

void ComponentCore::set_state(LifecycleState s) {
  state_.store(s, std::memory_order_release);
  state_since_ns_ = clock_.now_ns();
  if (on_change_) {
    on_change_();
  }
}

std::string ComponentCore::reason() const {
  std::lock_guard<std::mutex> lock(reason_mutex_);
  return reason_;
}

void ComponentCore::fail(const std::string& reason) {
  errors.fetch_add(1, std::memory_order_relaxed);
  const auto s = state();
  if (s == LifecycleState::Finalized) {
    log(Level::Error, reason);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(reason_mutex_);
    reason_ = reason;
  }
  log(Level::Error, "error: " + reason);
  set_state(LifecycleState::Error);
}

bool ComponentCore::run_hook(const char* what, void (Component::*hook)()) {
  executor_.enter();
  bool ok = false;
  guarded(what, [&] {
    (component_.get()->*hook)();
    ok = true;
  });
  executor_.leave();
  return ok && state() != LifecycleState::Error;
}

bool ComponentCore::configure() {
  if (state() != LifecycleState::Unconfigured) {
    return state() == LifecycleState::Inactive;
  }
  if (!run_hook("on_configure", &Component::on_configure)) {
    return false;
  }
  set_state(LifecycleState::Inactive);
  schedule_drains();
  return true;
}

bool ComponentCore::activate() {
  if (state() != LifecycleState::Inactive) {
    return state() == LifecycleState::Active;
  }
  // Outputs may write inside on_activate; samples arriving meanwhile are queued (we hold the lock).
  executor_.enter();
  set_state(LifecycleState::Active);
  bool ok = false;
  guarded("on_activate", [&] {
    component_->on_activate();
    ok = true;
  });
  executor_.leave();
  if (!ok || state() == LifecycleState::Error) {
    return false;
  }
  schedule_drains();
  return true;
}

void ComponentCore::deactivate() {
  if (state() != LifecycleState::Active) {
    return;
  }
  executor_.enter();
  guarded("on_deactivate", [&] { component_->on_deactivate(); });
  if (state() == LifecycleState::Active) {
    set_state(LifecycleState::Inactive);
  }
  executor_.leave();
}

void ComponentCore::shutdown() {
  if (state() == LifecycleState::Finalized) {
    return;
  }
  executor_.enter();
  guarded("on_shutdown", [&] { component_->on_shutdown(); });
  executor_.leave();
  set_state(LifecycleState::Finalized);
}

void ComponentCore::schedule_drains() {
  for (auto& r : readers_) {
    r->schedule_drain();
  }
}

// ------------------------------------------------------------------------------------------------
// Ports

ReaderPort::ReaderPort(ComponentCore& core, InputBase* input, std::string topic, const PortInfo& info)
    : core_(core),
      input_(input),
      topic_(std::move(topic)),
      when_inactive_(info.when_inactive),
      latched_(info.qos.durability == QosSpec::Durability::TransientLocal) {
  info_.writer.reserve(64);
}

int ReaderPort::matched() const {
  auto* r = reader_.load();
  if (!r) {
    return 0;
  }
  eprosima::fastdds::dds::SubscriptionMatchedStatus st;
  r->get_subscription_matched_status(st);
  return st.current_count;
}

void ReaderPort::on_data_available(eprosima::fastdds::dds::DataReader* reader) {
  inflight_.fetch_add(1, std::memory_order_acq_rel);
  if (!closing_.load(std::memory_order_acquire)) {
    ExecutorCore& ex = core_.executor();
    if (ex.concurrent()) {
      drain(reader);
    } else if (ex.try_enter()) {
      drain(reader);
      ex.leave();
    } else {
      schedule_drain();
    }
  }
  inflight_.fetch_sub(1, std::memory_order_acq_rel);
}

void ReaderPort::on_requested_deadline_missed(eprosima::fastdds::dds::DataReader*,
                                              const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& status) {
  if (deadline_missed_ == 0 || status.total_count % 100 == 0) {
    core_.log(Logger::Level::Warn, "input on `" + topic_ + "` missed its deadline (" +
                                       std::to_string(status.total_count) + " times)");
  }
  deadline_missed_ = static_cast<uint64_t>(status.total_count);
}

void ReaderPort::schedule_drain() {
  if (closing_.load(std::memory_order_acquire)) {
    return;
  }
  if (!drain_pending_.exchange(true, std::memory_order_acq_rel)) {
    core_.executor().post([this] {
      drain_pending_.store(false, std::memory_order_release);
      if (auto* r = reader_.load()) {
        drain(r);
      }
    });
  }
}

void ReaderPort::close() {
  closing_.store(true, std::memory_order_release);
  while (inflight_.load(std::memory_order_acquire) != 0) {
    std::this_thread::yield();
  }
}

void ReaderPort::drain(eprosima::fastdds::dds::DataReader* reader) {
  using eprosima::fastrtps::types::ReturnCode_t;
  std::lock_guard<std::recursive_mutex> lock(buffer_mutex_);
  while (!closing_.load(std::memory_order_acquire)) {
    const bool accept = core_.accepting(when_inactive_);
    if (!accept && latched_) {
      break;   // a latched input keeps its history until the component accepts it
    }
    if (reader->take_next_sample(input_->buffer(), &dds_info_) != ReturnCode_t::RETCODE_OK) {
      break;
    }
    if (!dds_info_.valid_data) {
      continue;
    }
    input_->mark_received();
    if (!accept || !input_->has_callback()) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      core_.samples_refused.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    info_.source_timestamp_ns = to_ns(dds_info_.source_timestamp);
    info_.reception_timestamp_ns = to_ns(dds_info_.reception_timestamp);
    if (!(dds_info_.publication_handle == last_writer_)) {   // format the writer GUID only when it changes
      last_writer_ = dds_info_.publication_handle;
      eprosima::fastrtps::rtps::GUID_t guid = eprosima::fastrtps::rtps::iHandle2GUID(last_writer_);
      std::ostringstream os;
      os << guid;
      info_.writer = os.str();
    }
    core_.samples_in.fetch_add(1, std::memory_order_relaxed);
    try {
      input_->invoke(info_);
    } catch (const std::exception& e) {
      core_.fail("callback of input `" + topic_ + "`: " + e.what());
    } catch (...) {
      core_.fail("callback of input `" + topic_ + "`: unknown exception");
    }
  }
}

WriterPort::WriterPort(ComponentCore& core, std::string topic, const PortInfo& info)
    : core_(core), topic_(std::move(topic)), when_inactive_(info.when_inactive) {}

WriteResult WriterPort::write(const void* sample) {
  if (!core_.accepting(when_inactive_)) {
    core_.writes_refused.fetch_add(1, std::memory_order_relaxed);
    return WriteResult::NotActive;
  }
  if (!writer_) {
    core_.writes_refused.fetch_add(1, std::memory_order_relaxed);
    return WriteResult::NotBound;
  }
  if (!writer_->write(const_cast<void*>(sample))) {   // Fast DDS 2.9: write(void*) returns bool
    core_.writes_refused.fetch_add(1, std::memory_order_relaxed);
    return WriteResult::Error;
  }
  core_.samples_out.fetch_add(1, std::memory_order_relaxed);
  return WriteResult::Ok;
}

int WriterPort::matched() const {
  if (!writer_) {
    return 0;
  }
  eprosima::fastdds::dds::PublicationMatchedStatus st;
  writer_->get_publication_matched_status(st);
  return st.current_count;
}

}  // namespace pbd::detail
