// pbd runtime — executors (tasks, timers, fixed-rate loops, fd watches), component contexts, ports.
#include "runtime_core.hpp"

#include <pbd/raw.hpp>

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastrtps/rtps/common/Guid.h>

#include <pthread.h>
#include <sched.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <sstream>

namespace pbd::detail {

namespace {

// The executors the current thread is inside (innermost last). Fixed size: no allocation.
constexpr int kMaxDepth = 32;
thread_local const ExecutorCore* t_stack[kMaxDepth];
thread_local int t_depth = 0;

bool on_stack(const ExecutorCore* e) {
  for (int i = 0; i < t_depth && i < kMaxDepth; ++i) {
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

int64_t mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

constexpr int64_t kNever = std::numeric_limits<int64_t>::max();

}  // namespace

// ------------------------------------------------------------------------------------------------
// LatencyHistogram

int LatencyHistogram::bucket(int64_t ns) {
  if (ns < 16) {
    return ns < 0 ? 0 : static_cast<int>(ns);
  }
  const int e = 63 - __builtin_clzll(static_cast<unsigned long long>(ns));   // >= 4
  const int sub = static_cast<int>((ns >> (e - 3)) & 7);
  return std::min(16 + (e - 4) * 8 + sub, kBuckets - 1);
}

int64_t LatencyHistogram::bucket_upper(int b) {
  if (b < 16) {
    return b;
  }
  const int e = (b - 16) / 8 + 4;
  const int sub = (b - 16) % 8;
  return (static_cast<int64_t>(8 + sub + 1) << (e - 3)) - 1;
}

void LatencyHistogram::add(int64_t ns) {
  ++counts_[static_cast<size_t>(bucket(ns))];
  ++count_;
  max_ = std::max(max_, ns);
}

int64_t LatencyHistogram::percentile(double p) const {
  if (count_ == 0) {
    return 0;
  }
  const auto target = static_cast<uint64_t>(std::ceil(p * static_cast<double>(count_)));
  uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[static_cast<size_t>(b)];
    if (seen >= std::max<uint64_t>(target, 1)) {
      return std::min(bucket_upper(b), max_);
    }
  }
  return max_;
}

// ------------------------------------------------------------------------------------------------
// Loops

struct Loop {
  TimerId id = 0;
  int64_t period = 0;
  int64_t first_deadline = 0;
  std::function<void()> fn;
  std::atomic<bool> cancelled{false};
  std::atomic<bool> done{false};      // its thread has returned (joining it does not block)
  bool stepped = false;               // driven by a stepped clock (no thread)
  std::thread thread;
  mutable std::mutex stats_mutex;
  LatencyHistogram late;
  uint64_t iterations = 0, overruns = 0, skipped = 0;

  void record(int64_t lateness, bool overrun, uint64_t skipped_n) {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++iterations;
    late.add(lateness);
    overruns += overrun ? 1 : 0;
    skipped += skipped_n;
  }
  LoopStats stats() const {
    std::lock_guard<std::mutex> lock(stats_mutex);
    LoopStats s;
    s.iterations = iterations;
    s.overruns = overruns;
    s.skipped = skipped;
    s.late_p50_ns = late.percentile(0.50);
    s.late_p99_ns = late.percentile(0.99);
    s.late_max_ns = late.max();
    s.period_ns = period;
    return s;
  }
};

// ------------------------------------------------------------------------------------------------
// ExecutorCore

ExecutorCore::ExecutorCore(ComponentCore& owner, const Clock& clock, SteppedClock* stepped, bool concurrent,
                           RtSettings rt, size_t post_capacity)
    : owner_(owner), clock_(clock), stepped_(stepped), concurrent_(concurrent), rt_(rt), post_capacity_(post_capacity) {
  if (stepped_) {
    stepped_->attach(this);
  }
}

ExecutorCore::~ExecutorCore() { stop(); }

void ExecutorCore::start() {
  std::lock_guard<std::mutex> lock(q_mutex_);
  if (!started_ && !stop_) {
    started_ = true;
    thread_ = std::thread([this] { loop_main(); });
  }
}

void ExecutorCore::stop() {
  Released r;
  {
    std::unique_lock<std::mutex> lock(q_mutex_);
    stop_ = true;
    for (auto& l : loops_) {
      l->cancelled.store(true);
      r.joins.push_back(std::move(l));
    }
    loops_.clear();
    for (auto& l : retired_) {
      r.joins.push_back(std::move(l));
    }
    retired_.clear();
    for (auto& [id, w] : watches_) {
      r.watches.emplace_back(id, w);
    }
    watches_.clear();
  }
  cv_.notify_all();
  loop_cv_.notify_all();
  fired_cv_.notify_all();
  release(r);
  if (thread_.joinable() && thread_.get_id() != std::this_thread::get_id()) {
    thread_.join();
  }
  if (stepped_) {
    stepped_->detach(this);
    stepped_ = nullptr;
  }
  std::lock_guard<std::mutex> lock(q_mutex_);
  busy_.fetch_sub(tasks_.size());
  tasks_.clear();
  component_tasks_ = 0;
  timers_.clear();
}

bool ExecutorCore::callbacks_allowed() const {
  const auto s = owner_.state();
  return s != LifecycleState::Error && s != LifecycleState::Finalized;
}

bool ExecutorCore::post(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    if (stop_ || !callbacks_allowed() || component_tasks_ >= post_capacity_) {
      posts_dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    busy_.fetch_add(1, std::memory_order_acq_rel);
    tasks_.push_back(Task{std::move(fn), false});
    ++component_tasks_;
  }
  cv_.notify_one();
  return true;
}

bool ExecutorCore::post_internal(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    if (stop_) {
      return false;
    }
    busy_.fetch_add(1, std::memory_order_acq_rel);
    tasks_.push_back(Task{std::move(fn), true});
  }
  cv_.notify_one();
  return true;
}

int64_t ExecutorCore::lock_at_now(std::unique_lock<std::mutex>& lock) {
  // The clock is read before q_mutex_ (lock order: clock, then executor). Under a stepped clock a rebase()
  // may move the time and shift the registered deadlines in between: a deadline computed from the old time
  // and inserted after the shift would sit on the old timeline (a burst of late iterations, or a long wait).
  // So: no rebase in progress when the time is read, and none started before the lock is held; one that
  // starts later shifts what is inserted under the lock.
  for (;;) {
    const uint64_t seq = stepped_ ? stepped_->rebase_seq_.load(std::memory_order_acquire) : 0;
    if (seq & 1) {
      std::this_thread::yield();
      continue;
    }
    const int64_t now = clock_.monotonic_ns();
    std::unique_lock<std::mutex> l(q_mutex_);
    if (!stepped_ || stepped_->rebase_seq_.load(std::memory_order_acquire) == seq) {
      lock = std::move(l);
      return now;
    }
  }
}

TimerId ExecutorCore::add_timer(std::chrono::nanoseconds first, std::chrono::nanoseconds period,
                                std::function<void()> fn) {
  TimerId id;
  {
    std::unique_lock<std::mutex> lock;
    const int64_t now = lock_at_now(lock);
    id = next_id_++;
    Timer t;
    t.due = now + first.count();
    t.period = period.count();
    t.fn = std::make_shared<std::function<void()>>(std::move(fn));
    timers_.emplace(id, std::move(t));
  }
  cv_.notify_one();
  return id;
}

TimerId ExecutorCore::add_self_timer(int64_t due, std::function<int64_t(int64_t)> fn) {
  TimerId id;
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    id = next_id_++;
    Timer t;
    t.due = due;
    t.self = std::make_shared<std::function<int64_t(int64_t)>>(std::move(fn));
    timers_.emplace(id, std::move(t));
  }
  cv_.notify_one();
  return id;
}

void ExecutorCore::rearm(TimerId id, int64_t due) {
  bool earlier = false;
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    auto it = timers_.find(id);
    if (it == timers_.end()) {
      return;
    }
    earlier = due < it->second.due;
    it->second.due = due;
  }
  if (earlier) {
    cv_.notify_one();
  }
}

TimerId ExecutorCore::add_loop(std::chrono::nanoseconds period, std::function<void()> fn) {
  auto l = std::make_unique<Loop>();
  l->period = period.count();
  l->fn = std::move(fn);
  std::unique_lock<std::mutex> lock;
  const int64_t now = lock_at_now(lock);
  // Loops cancelled from inside a callback whose threads have ended: join them now (never blocks).
  for (auto it = retired_.begin(); it != retired_.end();) {
    if (((*it)->stepped && (*it)->id != firing_id_) || (*it)->done.load()) {   // never one still running
      if ((*it)->thread.joinable()) {
        (*it)->thread.join();
      }
      keep_final_stats(**it);
      it = retired_.erase(it);
    } else {
      ++it;
    }
  }
  const TimerId id = next_id_++;
  l->id = id;
  Loop* raw = l.get();
  if (stepped_) {
    raw->stepped = true;
    Timer t;
    t.due = now + raw->period;
    t.period = raw->period;
    t.loop = raw;
    timers_.emplace(id, std::move(t));
    loops_.push_back(std::move(l));
  } else {
    raw->first_deadline = now + raw->period;
    loops_.push_back(std::move(l));
    if (!stop_) {
      raw->thread = std::thread([this, raw] { loop_thread_main(raw); });
    }
  }
  cv_.notify_one();
  return id;
}

LoopStats ExecutorCore::loop_stats(TimerId id) const {
  std::lock_guard<std::mutex> lock(q_mutex_);
  for (const auto& l : loops_) {
    if (l->id == id) {
      return l->stats();
    }
  }
  for (const auto& l : retired_) {
    if (l->id == id) {
      return l->stats();
    }
  }
  for (const auto& [fid, st] : final_stats_) {
    if (fid == id) {
      return st;
    }
  }
  return {};
}

LoopStats ExecutorCore::first_loop_stats() const {
  std::lock_guard<std::mutex> lock(q_mutex_);
  return loops_.empty() ? LoopStats{} : loops_.front()->stats();
}

void ExecutorCore::loop_thread_main(Loop* l) {
  struct Done {
    Loop* l;
    ~Done() { l->done.store(true); }
  } done{l};
  if (rt_.priority > 0) {
    sched_param sp{};
    sp.sched_priority = rt_.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc != 0) {
      owner_.fail("loop: the process's SCHED_FIFO priority " + std::to_string(rt_.priority) +
                  " was refused: " + std::strerror(rc));
      return;
    }
  }
  int64_t deadline = l->first_deadline;
  for (;;) {
    {  // Sleep until 2 ms before the deadline on a condition variable (a cancel wakes it) ...
      std::unique_lock<std::mutex> lock(q_mutex_);
      for (;;) {
        if (stop_ || l->cancelled.load()) {
          return;
        }
        const int64_t left = deadline - mono_now();
        if (left <= 2'000'000) {
          break;
        }
        loop_cv_.wait_for(lock, std::chrono::nanoseconds(left - 1'000'000));
      }
    }
    // ... and the rest with an absolute sleep on CLOCK_MONOTONIC.
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(deadline % 1'000'000'000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    if (l->cancelled.load()) {
      return;
    }
    const int64_t start = mono_now();
    enter();
    const bool run = !l->cancelled.load() && callbacks_allowed();
    if (run) {
      owner_.guarded("loop", l->fn);
    }
    leave();
    const int64_t end = mono_now();
    int64_t next = deadline + l->period;
    uint64_t skipped = 0;
    const bool overrun = end > next;
    if (overrun) {   // deadlines that passed while this iteration ran are skipped, not run late
      skipped = static_cast<uint64_t>((end - next) / l->period) + 1;
      next += static_cast<int64_t>(skipped) * l->period;
    }
    if (run) {
      l->record(start - deadline, overrun, skipped);
    }
    deadline = next;
  }
}

TimerId ExecutorCore::add_watch(FdPoller& poller, int fd, uint32_t events, std::function<void(uint32_t)> fn) {
  TimerId id;
  {
    std::lock_guard<std::mutex> lock(q_mutex_);
    id = next_id_++;
    Watch w;
    w.poller = &poller;
    w.fd = fd;
    w.events = events;
    w.fn = std::make_shared<std::function<void(uint32_t)>>(std::move(fn));
    watches_.emplace(id, std::move(w));
  }
  try {
    poller.add(this, id, fd, events);
  } catch (...) {
    std::lock_guard<std::mutex> lock(q_mutex_);
    watches_.erase(id);
    throw;
  }
  return id;
}

void ExecutorCore::fd_ready(TimerId id, uint32_t events) {
  post_internal([this, id, events] {
    // Runs under the component's serialisation. A cancel() from another thread waits until this call has
    // returned (watch_firing_id_), so the callback never runs after cancel() returned.
    std::shared_ptr<std::function<void(uint32_t)>> fn;
    {
      std::lock_guard<std::mutex> lock(q_mutex_);
      auto it = watches_.find(id);
      if (it == watches_.end()) {
        return;
      }
      fn = it->second.fn;
      watch_firing_id_ = id;
    }
    if (callbacks_allowed()) {
      owner_.guarded("fd watch", [&] { (*fn)(events); });
    }
    {
      std::lock_guard<std::mutex> lock(q_mutex_);
      watch_firing_id_ = 0;
    }
    fired_cv_.notify_all();
    FdPoller* poller = nullptr;
    int fd = -1;
    uint32_t ev = 0;
    {
      std::lock_guard<std::mutex> lock(q_mutex_);
      auto it = watches_.find(id);
      if (it == watches_.end()) {
        return;
      }
      poller = it->second.poller;
      fd = it->second.fd;
      ev = it->second.events;
    }
    poller->rearm(this, id, fd, ev);
  });
}

void ExecutorCore::cancel_locked(TimerId id, std::unique_lock<std::mutex>& lock, Released& out) {
  timers_.erase(id);
  auto w = watches_.find(id);
  if (w != watches_.end()) {
    out.watches.emplace_back(id, w->second);
    watches_.erase(w);
  }
  for (auto it = loops_.begin(); it != loops_.end(); ++it) {
    if ((*it)->id == id) {
      (*it)->cancelled.store(true);
      loop_cv_.notify_all();
      if ((*it)->stepped || inside() || (*it)->thread.get_id() == std::this_thread::get_id()) {
        retired_.push_back(std::move(*it));   // cannot join from inside: its thread exits by itself
      } else {
        out.joins.push_back(std::move(*it));
      }
      loops_.erase(it);
      break;
    }
  }
  if (firing_id_ == id) {
    firing_cancelled_ = true;
    if (!inside()) {   // from another thread: wait until a callback already running has returned
      fired_cv_.wait(lock, [&] { return firing_id_ != id || stop_; });
    }
  }
  if (watch_firing_id_ == id && !inside()) {
    fired_cv_.wait(lock, [&] { return watch_firing_id_ != id || stop_; });
  }
}

void ExecutorCore::keep_final_stats(const Loop& l) {
  // q_mutex_ held. loop_stats(id) still answers after the loop is gone (bounded history).
  final_stats_.emplace_back(l.id, l.stats());
  if (final_stats_.size() > 16) {
    final_stats_.pop_front();
  }
}

void ExecutorCore::release(Released& r) {
  for (auto& [id, w] : r.watches) {
    w.poller->remove(this, id, w.fd);
  }
  for (auto& l : r.joins) {
    if (l->thread.joinable()) {
      if (l->thread.get_id() == std::this_thread::get_id()) {
        l->thread.detach();
      } else {
        l->thread.join();
      }
    }
    std::lock_guard<std::mutex> lock(q_mutex_);
    keep_final_stats(*l);
  }
  r.joins.clear();
}

void ExecutorCore::cancel(TimerId id) {
  Released r;
  {
    std::unique_lock<std::mutex> lock(q_mutex_);
    cancel_locked(id, lock, r);
  }
  release(r);
}

void ExecutorCore::clear_component_work() {
  Released r;
  {
    std::unique_lock<std::mutex> lock(q_mutex_);
    if (firing_id_ != 0) {
      firing_cancelled_ = true;
    }
    timers_.clear();
    for (auto& [id, w] : watches_) {
      r.watches.emplace_back(id, w);
    }
    watches_.clear();
    for (auto& l : loops_) {
      l->cancelled.store(true);
      if (l->stepped || inside() || l->thread.get_id() == std::this_thread::get_id()) {
        retired_.push_back(std::move(l));
      } else {
        r.joins.push_back(std::move(l));
      }
    }
    loops_.clear();
    loop_cv_.notify_all();
    size_t removed = 0;
    for (auto it = tasks_.begin(); it != tasks_.end();) {
      if (!it->internal) {
        it = tasks_.erase(it);
        ++removed;
      } else {
        ++it;
      }
    }
    component_tasks_ = 0;
    busy_.fetch_sub(removed, std::memory_order_acq_rel);
    posts_dropped_.fetch_add(removed, std::memory_order_relaxed);
  }
  release(r);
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

bool ExecutorCore::inside() const { return on_stack(this); }

void ExecutorCore::run_serial(const std::function<void()>& fn, const char* what) {
  enter();
  owner_.guarded(what, fn);
  leave();
}

int64_t ExecutorCore::next_due() const {
  std::lock_guard<std::mutex> lock(q_mutex_);
  int64_t best = kNever;
  for (const auto& [id, t] : timers_) {
    best = std::min(best, t.due);
  }
  return best;
}

bool ExecutorCore::pop_due_timer(int64_t now, TimerId& id, Timer& out) {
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
  id = best->first;
  out = best->second;
  Timer& t = best->second;
  if (t.self) {
    t.due = kNever;   // parked until the callback says when next
  } else if (t.period > 0) {
    t.due += t.period;
    if (!stepped_ && !t.loop && t.due <= now) {
      t.due = now + t.period;   // real time fell behind: no burst of catch-up calls (every())
    }
  } else {
    timers_.erase(best);
  }
  return true;
}

void ExecutorCore::run_timer(TimerId id, const Timer& t, int64_t now, std::unique_lock<std::mutex>& lock) {
  // lock held on entry and on return.
  firing_id_ = id;
  firing_cancelled_ = false;
  busy_.fetch_add(1, std::memory_order_acq_rel);
  lock.unlock();
  enter();
  lock.lock();
  const bool cancelled = firing_cancelled_;
  lock.unlock();
  int64_t next = -1;
  bool ran = false;
  if (!cancelled && callbacks_allowed()) {
    ran = true;
    if (t.self) {
      owner_.guarded("timer", [&] { next = (*t.self)(now); });
    } else if (t.loop) {
      owner_.guarded("loop", t.loop->fn);
      t.loop->record(0, false, 0);
    } else {
      owner_.guarded("timer", *t.fn);
    }
  }
  leave();
  lock.lock();
  if (t.self) {
    auto it = timers_.find(id);
    if (it != timers_.end()) {
      if (!ran || next < 0) {
        timers_.erase(it);
      } else {
        it->second.due = next;
      }
    }
  }
  firing_id_ = 0;
  busy_.fetch_sub(1, std::memory_order_acq_rel);
  fired_cv_.notify_all();
}

void ExecutorCore::fire_one_due(int64_t now) {
  std::unique_lock<std::mutex> lock(q_mutex_);
  TimerId id = 0;
  Timer t;
  if (stop_ || !pop_due_timer(now, id, t)) {
    return;
  }
  run_timer(id, t, now, lock);
}

void ExecutorCore::shift(int64_t delta) {
  std::lock_guard<std::mutex> lock(q_mutex_);
  for (auto& [id, t] : timers_) {
    if (t.due != kNever) {
      t.due += delta;
    }
  }
}

void ExecutorCore::loop_main() {
  std::unique_lock<std::mutex> lock(q_mutex_);
  while (!stop_) {
    if (!tasks_.empty()) {
      Task task = std::move(tasks_.front());
      tasks_.pop_front();
      if (!task.internal) {
        --component_tasks_;
      }
      lock.unlock();
      if (task.internal || callbacks_allowed()) {
        run_serial(task.fn, task.internal ? "runtime task" : "posted task");
      } else {
        posts_dropped_.fetch_add(1, std::memory_order_relaxed);   // posted tasks never run in error
      }
      task.fn = nullptr;
      busy_.fetch_sub(1, std::memory_order_acq_rel);
      lock.lock();
      continue;
    }
    if (!stepped_) {
      const int64_t now = clock_.monotonic_ns();
      TimerId id = 0;
      Timer t;
      if (pop_due_timer(now, id, t)) {
        run_timer(id, t, now, lock);
        continue;
      }
      int64_t due = kNever;
      for (const auto& [tid, tm] : timers_) {
        due = std::min(due, tm.due);
      }
      if (due != kNever) {   // steady-clock wait (CLOCK_MONOTONIC): a wall-clock step does not move it
        cv_.wait_for(lock, std::chrono::nanoseconds(std::max<int64_t>(due - now, 0)));
        continue;
      }
    }
    cv_.wait(lock);
  }
}

// ------------------------------------------------------------------------------------------------
// FdPoller

FdPoller::FdPoller() = default;

FdPoller::~FdPoller() { stop(); }

uint64_t FdPoller::key_of(ExecutorCore* e, TimerId id) {
  auto it = keys_.find({e, id});
  return it == keys_.end() ? 0 : it->second;
}

void FdPoller::add(ExecutorCore* e, TimerId id, int fd, uint32_t events) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (epfd_ < 0) {
    epfd_ = epoll_create1(EPOLL_CLOEXEC);
    wake_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (epfd_ < 0 || wake_fd_ < 0) {
      throw ConfigError(std::string("watch_fd: cannot create the process's epoll: ") + std::strerror(errno));
    }
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = 0;
    epoll_ctl(epfd_, EPOLL_CTL_ADD, wake_fd_, &ev);
    thread_ = std::thread([this] { run(); });
  }
  const uint64_t key = next_key_++;
  epoll_event ev{};
  ev.events = EPOLLONESHOT | ((events & FdReadable) ? EPOLLIN | EPOLLRDHUP : 0u) | ((events & FdWritable) ? EPOLLOUT : 0u);
  ev.data.u64 = key;
  if (epoll_ctl(epfd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    throw ConfigError("watch_fd: epoll refused fd " + std::to_string(fd) + ": " + std::strerror(errno));
  }
  entries_[key] = {e, id};
  keys_[{e, id}] = key;
}

void FdPoller::rearm(ExecutorCore* e, TimerId id, int fd, uint32_t events) {
  std::lock_guard<std::mutex> lock(mutex_);
  const uint64_t key = key_of(e, id);
  if (key == 0 || epfd_ < 0) {
    return;
  }
  epoll_event ev{};
  ev.events = EPOLLONESHOT | ((events & FdReadable) ? EPOLLIN | EPOLLRDHUP : 0u) | ((events & FdWritable) ? EPOLLOUT : 0u);
  ev.data.u64 = key;
  epoll_ctl(epfd_, EPOLL_CTL_MOD, fd, &ev);
}

void FdPoller::remove(ExecutorCore* e, TimerId id, int fd) {
  std::lock_guard<std::mutex> lock(mutex_);
  const uint64_t key = key_of(e, id);
  if (key == 0) {
    return;
  }
  if (epfd_ >= 0) {
    epoll_ctl(epfd_, EPOLL_CTL_DEL, fd, nullptr);   // fails harmlessly when the fd was closed already
  }
  entries_.erase(key);
  keys_.erase({e, id});
}

void FdPoller::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
    if (wake_fd_ >= 0) {
      const uint64_t one = 1;
      ssize_t n = ::write(wake_fd_, &one, sizeof one);
      (void)n;
    }
  }
  if (thread_.joinable()) {
    thread_.join();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (epfd_ >= 0) {
    ::close(epfd_);
    epfd_ = -1;
  }
  if (wake_fd_ >= 0) {
    ::close(wake_fd_);
    wake_fd_ = -1;
  }
  entries_.clear();
  keys_.clear();
}

void FdPoller::run() {
  epoll_event events[16];
  while (!stop_.load()) {
    const int n = epoll_wait(epfd_, events, 16, -1);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      return;
    }
    for (int i = 0; i < n; ++i) {
      if (events[i].data.u64 == 0) {
        uint64_t v;
        ssize_t r = ::read(wake_fd_, &v, sizeof v);
        (void)r;
        continue;
      }
      uint32_t bits = 0;
      if (events[i].events & (EPOLLIN | EPOLLRDHUP)) bits |= FdReadable;
      if (events[i].events & EPOLLOUT) bits |= FdWritable;
      if (events[i].events & (EPOLLERR | EPOLLHUP)) bits |= FdError;
      // Under the lock: remove() cannot return while an event of its entry is being handed over.
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = entries_.find(events[i].data.u64);
      if (it != entries_.end()) {
        it->second.first->fd_ready(it->second.second, bits);
      }
    }
  }
}

// ------------------------------------------------------------------------------------------------
// ComponentCore

namespace {
constexpr size_t kPostCapacity = 10000;   // tasks a component may have queued through ctx().post
}

ComponentCore::ComponentCore(const ComponentSpec& spec, const ComponentInstance& instance, const std::string& process,
                             const Clock& clock, SteppedClock* stepped, const LogSink& sink, Logger::Level min_level,
                             RtSettings rt, FdPoller* poller, std::function<void()> on_change)
    : spec_(spec),
      instance_(instance),
      process_(process),
      clock_(clock),
      sink_(sink),
      min_level_(min_level),
      prefix_("[" + process + "/" + instance.name + "]"),
      poller_(poller),
      on_change_(std::move(on_change)),
      executor_(*this, clock, stepped, spec.concurrent, rt, kPostCapacity) {
  state_since_ns_ = clock_.now_ns();
  component_ = spec_.create();
  component_->ctx_ = this;
}

ComponentCore::~ComponentCore() { executor_.stop(); }

TimerId ComponentCore::every(std::chrono::nanoseconds period, std::function<void()> fn) {
  if (period.count() <= 0) {
    throw ConfigError(prefix_ + " every(): the period must be positive, got " + std::to_string(period.count()) + " ns");
  }
  return executor_.add_timer(period, period, std::move(fn));
}

TimerId ComponentCore::after(std::chrono::nanoseconds delay, std::function<void()> fn) {
  return executor_.add_timer(std::max(delay, std::chrono::nanoseconds(0)), std::chrono::nanoseconds(0), std::move(fn));
}

TimerId ComponentCore::loop(std::chrono::nanoseconds period, std::function<void()> fn) {
  if (period.count() <= 0) {
    throw ConfigError(prefix_ + " loop(): the period must be positive, got " + std::to_string(period.count()) + " ns");
  }
  return executor_.add_loop(period, std::move(fn));
}

bool ComponentCore::post(std::function<void()> fn) { return executor_.post(std::move(fn)); }

TimerId ComponentCore::watch_fd(int fd, uint32_t events, std::function<void(uint32_t)> fn) {
  if (fd < 0) {
    throw ConfigError(prefix_ + " watch_fd(): invalid file descriptor " + std::to_string(fd));
  }
  if ((events & (FdReadable | FdWritable)) == 0) {
    throw ConfigError(prefix_ + " watch_fd(): events must include FdReadable or FdWritable");
  }
  if (!poller_) {
    throw ConfigError(prefix_ + " watch_fd(): no fd poller in this host");
  }
  return executor_.add_watch(*poller_, fd, events, std::move(fn));
}

std::unique_ptr<ClockPublisher> ComponentCore::make_clock_publisher(const std::string& topic, const std::string& source) {
  if (!participant_) {
    throw ConfigError(prefix_ + " make_clock_publisher(): the process has no DDS participant yet");
  }
  if (topic.empty()) {
    throw ConfigError(prefix_ + " make_clock_publisher(): empty topic name");
  }
  return std::make_unique<ClockPublisher>(participant_, source.empty() ? process_ + "/" + instance_.name : source, topic);
}

void ComponentCore::arm_motion(bool armed) {
  const bool was = armed_.exchange(armed && state() == LifecycleState::Active, std::memory_order_acq_rel);
  if (was != armed_.load()) {
    log(Level::Info, armed_.load() ? "motion armed (explicit start)" : "motion disarmed");
    if (on_change_) {
      on_change_();
    }
  }
}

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

bool ComponentCore::transition(LifecycleState from, LifecycleState to) {
  // A fail() from another thread (Error) always wins over a transition that checked the state before.
  if (!state_.compare_exchange_strong(from, to, std::memory_order_acq_rel)) {
    return false;
  }
  state_since_ns_ = clock_.now_ns();
  if (on_change_) {
    on_change_();
  }
  return true;
}

std::string ComponentCore::reason() const {
  std::lock_guard<std::mutex> lock(reason_mutex_);
  return reason_;
}

void ComponentCore::exit_process(int exit_code, const std::string& why) {
  const int code = std::clamp(exit_code, 0, 125);
  if (!exit_handler_) {
    log(Level::Warn, "asks its process to exit (code " + std::to_string(code) + ": " + why +
                         "), but this host has no exit handler: going on");
    return;
  }
  log(Level::Info, "asks its process to exit with code " + std::to_string(code) + ": " + why);
  exit_handler_(code, name() + ": " + why);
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
  log(Level::Error, reason);
  armed_.store(false, std::memory_order_release);
  set_state(LifecycleState::Error);     // before clearing: nothing new starts; the host hears of it now
  executor_.clear_component_work();     // (may join loop threads; the state is never stored again after it)
}

bool ComponentCore::run_hook(const char* what, void (Component::*hook)()) {
  const uint64_t errors_before = errors.load();
  executor_.enter();
  bool ok = false;
  guarded(what, [&] {
    (component_.get()->*hook)();
    ok = true;
  });
  executor_.leave();
  return ok && errors.load() == errors_before;
}

bool ComponentCore::configure() {
  if (state() != LifecycleState::Unconfigured) {
    return state() == LifecycleState::Inactive;
  }
  if (!run_hook("on_configure", &Component::on_configure)) {
    return false;
  }
  if (!transition(LifecycleState::Unconfigured, LifecycleState::Inactive)) {
    return false;
  }
  if (!enable_readers(/*when_inactive_only=*/true)) {
    return false;
  }
  schedule_drains();
  return true;
}

bool ComponentCore::activate() {
  if (state() != LifecycleState::Inactive) {
    return state() == LifecycleState::Active;
  }
  // Every activation comes up disarmed: motion needs an explicit start. Samples arriving meanwhile are
  // queued (we hold the lock); staleness watchdogs start before the first delivery.
  armed_.store(false, std::memory_order_release);
  const uint64_t errors_before = errors.load();
  executor_.enter();
  for (auto& r : readers_) {
    r->start_staleness();
  }
  if (!transition(LifecycleState::Inactive, LifecycleState::Active)) {
    executor_.leave();
    return false;
  }
  guarded("on_activate", [&] { component_->on_activate(); });
  executor_.leave();
  if (errors.load() != errors_before || state() == LifecycleState::Error) {
    return false;
  }
  if (!enable_readers(/*when_inactive_only=*/false)) {
    return false;
  }
  schedule_drains();
  return true;
}

bool ComponentCore::enable_readers(bool when_inactive_only) {
  // Only now are the inputs announced: a reader that writers have matched takes every sample it gets,
  // and before this point the component would refuse them (a reliable writer that saw the match,
  // `wait_for_readers` for instance, would have lost its first samples for good).
  for (auto& r : readers_) {
    if ((!when_inactive_only || r->when_inactive()) && !r->enable()) {
      fail("Fast DDS refused to enable the reader of `" + r->topic() + "`");
      return false;
    }
  }
  return true;
}

void ComponentCore::deactivate() {
  if (state() != LifecycleState::Active) {
    return;
  }
  inputs_closed_.store(true, std::memory_order_release);   // queued samples are refused, not worked off
  executor_.enter();
  guarded("on_deactivate", [&] { component_->on_deactivate(); });
  armed_.store(false, std::memory_order_release);
  transition(LifecycleState::Active, LifecycleState::Inactive);
  for (auto& r : readers_) {
    r->stop_staleness();
  }
  inputs_closed_.store(false, std::memory_order_release);   // only now: latched samples stay in DDS
  executor_.leave();
}

bool ComponentCore::cleanup() {
  const auto s = state();
  if (s == LifecycleState::Unconfigured) {
    return true;
  }
  if (s != LifecycleState::Inactive && s != LifecycleState::Error) {
    return false;
  }
  executor_.clear_component_work();
  const uint64_t errors_before = errors.load();
  executor_.enter();
  for (auto& r : readers_) {
    r->reset();
  }
  guarded("on_cleanup", [&] { component_->on_cleanup(); });
  executor_.leave();
  if (errors.load() != errors_before) {
    return false;
  }
  return transition(s, LifecycleState::Unconfigured);
}

void ComponentCore::shutdown() {
  if (state() == LifecycleState::Finalized) {
    return;
  }
  inputs_closed_.store(true, std::memory_order_release);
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

uint32_t ComponentCore::stale_inputs() const {
  uint32_t n = 0;
  for (const auto& r : readers_) {
    n += r->stale() ? 1 : 0;
  }
  return n;
}

// ------------------------------------------------------------------------------------------------
// ReaderPort

ReaderPort::ReaderPort(ComponentCore& core, InputBase* input, std::string topic, const PortInfo& info,
                       const ComponentSpec::PortBinding& binding, eprosima::fastdds::dds::TopicDataType* type,
                       Effective qos)
    : core_(core),
      input_(input),
      topic_(std::move(topic)),
      info_port_(info),
      when_inactive_(info.when_inactive),
      latched_(qos.latched),
      reliable_(qos.reliable),
      keep_all_(qos.keep_all),
      inline_(info.inline_delivery),
      has_max_age_(info.max_age_s > 0),
      max_age_ns_(static_cast<int64_t>(std::llround(info.max_age_s * 1e9))),
      schema_version_(binding.schema_version),
      version_of_(binding.version_of),
      type_(type) {
  const size_t depth = static_cast<size_t>(std::max<int32_t>(qos.depth, 1));
  capacity_ = std::min<size_t>(depth * (binding.keyed ? 8 : 1), 1024);
  slots_.resize(capacity_ + 3);   // + the one being delivered + the latest + the spare
  free_.reserve(slots_.size());
  for (size_t i = 0; i < slots_.size(); ++i) {
    slots_[i].data = type_->createData();
  }
  spare_ = static_cast<int>(slots_.size() - 1);
  for (int i = spare_ - 1; i >= 0; --i) {
    free_.push_back(i);
  }
  pending_.assign(capacity_, -1);
  info_.writer.reserve(64);
}

ReaderPort::~ReaderPort() {
  for (auto& s : slots_) {
    if (s.data) {
      type_->deleteData(s.data);
    }
  }
}

bool ReaderPort::enable() {
  auto* r = reader_.load();
  if (!r || enabled_.exchange(true)) {
    return true;
  }
  if (r->enable() != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    enabled_.store(false);   // tried again at the next activation (a recovery)
    return false;
  }
  return true;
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

bool ReaderPort::with_latest(void (*fn)(const void*, void*), void* ctx) const {
  std::lock_guard<std::mutex> lock(ring_mutex_);
  if (latest_ < 0) {
    return false;
  }
  fn(slots_[static_cast<size_t>(latest_)].data, ctx);
  return true;
}

int ReaderPort::pop_free_locked() {
  if (free_.empty()) {
    return -1;
  }
  const int i = free_.back();
  free_.pop_back();
  return i;
}

void ReaderPort::make_latest_locked(int idx) {
  if (latest_ >= 0) {
    free_.push_back(latest_);
  }
  latest_ = idx;
}

void ReaderPort::on_data_available(eprosima::fastdds::dds::DataReader* reader) {
  inflight_.fetch_add(1);   // seq_cst with close(): either it sees us in flight or we see it closing
  if (!closing_.load()) {
    ExecutorCore& ex = core_.executor();
    if (ex.concurrent()) {
      std::lock_guard<std::mutex> lock(deliver_mutex_);
      pump(reader);
    } else if (inline_ && ex.try_enter()) {
      pump(reader);
      ex.leave();
    } else {
      fill(reader);
      schedule_drain();
    }
  }
  inflight_.fetch_sub(1);
}

void ReaderPort::on_requested_deadline_missed(eprosima::fastdds::dds::DataReader*,
                                              const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& status) {
  if (deadline_missed_ == 0 || status.total_count % 100 == 0) {
    core_.log(Logger::Level::Warn, "input on `" + topic_ + "` missed its deadline (" +
                                       std::to_string(status.total_count) + " times)");
  }
  deadline_missed_ = static_cast<uint64_t>(status.total_count);
}

void ReaderPort::on_sample_lost(eprosima::fastdds::dds::DataReader*,
                                const eprosima::fastdds::dds::SampleLostStatus& status) {
  if (status.total_count_change <= 0) {
    return;
  }
  const auto n = static_cast<uint64_t>(status.total_count_change);
  const uint64_t total = lost_.fetch_add(n, std::memory_order_relaxed) + n;
  core_.samples_lost.fetch_add(n, std::memory_order_relaxed);
  // Never silent: the first loss, then every time the count has doubled (a log line per loss would
  // flood at 30 Hz); the exact count is in Input::lost(), system/heartbeat and `pbd status`.
  uint64_t logged = lost_logged_.load(std::memory_order_relaxed);
  if ((logged == 0 || total >= 2 * logged) && lost_logged_.compare_exchange_strong(logged, total)) {
    core_.log(Logger::Level::Warn, "input on `" + topic_ + "`: " + std::to_string(total) +
                                       " sample(s) lost before reaching the reader (writer sequence gaps; "
                                       "counted in samples_lost)");
  }
}

void ReaderPort::schedule_drain() {
  if (closing_.load(std::memory_order_acquire)) {
    return;
  }
  if (!drain_pending_.exchange(true, std::memory_order_acq_rel)) {
    core_.executor().post_internal([this] {
      drain_pending_.store(false, std::memory_order_release);
      if (auto* r = reader_.load()) {
        if (!closing_.load(std::memory_order_acquire)) {
          pump(r);
        }
      }
    });
  }
}

void ReaderPort::close() {
  closing_.store(true);
  while (inflight_.load() != 0) {
    std::this_thread::yield();
  }
  std::lock_guard<std::mutex> lock(fill_mutex_);   // a filler on the executor has finished with the reader
}

void ReaderPort::reopen() { closing_.store(false, std::memory_order_release); }

void ReaderPort::reset() {
  std::lock_guard<std::mutex> lock(ring_mutex_);
  while (pending_count_ > 0) {
    free_.push_back(pending_[pending_head_]);
    pending_head_ = (pending_head_ + 1) % capacity_;
    --pending_count_;
    refused_.fetch_add(1, std::memory_order_relaxed);
    core_.samples_refused.fetch_add(1, std::memory_order_relaxed);
  }
  fresh_.store(false, std::memory_order_release);
  stale_timer_ = 0;
}

size_t ReaderPort::fill(eprosima::fastdds::dds::DataReader* reader) {
  // Lock order: Fast DDS may hold the reader's own mutex while it calls on_data_available, and
  // take_next_sample() needs that mutex. So nothing of ours is held across a Fast DDS call except
  // fill_mutex_, and that one is only ever try-locked: whoever fails leaves a note (fill_again_) for
  // the thread that holds it, which takes again after unlocking. One filler at a time keeps the order.
  size_t taken = 0;
  fill_again_.store(true);
  while (fill_again_.load()) {
    if (!fill_mutex_.try_lock()) {
      return taken;
    }
    fill_again_.store(false);
    taken += fill_locked(reader);
    fill_mutex_.unlock();
  }
  return taken;
}

size_t ReaderPort::fill_locked(eprosima::fastdds::dds::DataReader* reader) {
  using eprosima::fastrtps::types::ReturnCode_t;
  size_t taken = 0;
  while (!closing_.load(std::memory_order_acquire)) {
    const bool accept = core_.delivering(when_inactive_) && input_->has_callback();
    if (!accept && latched_) {
      break;   // a latched input keeps its history until the component accepts it
    }
    int idx = -1;
    bool replacing = false;   // the queue is full: take into the spare slot, then drop the oldest pending
    {
      std::lock_guard<std::mutex> lock(ring_mutex_);
      if (!accept || pending_count_ < capacity_) {
        idx = pop_free_locked();
      }
      if (idx < 0) {
        if ((keep_all_ && accept) || pending_count_ == 0) {
          break;   // KEEP_ALL back-pressure: the rest stays in the DDS history (the writer waits)
        }
        idx = spare_;
        replacing = true;
      }
    }
    Slot& s = slots_[static_cast<size_t>(idx)];   // ours alone until it is queued
    const bool got = reader->take_next_sample(s.data, &dds_info_) == ReturnCode_t::RETCODE_OK;
    if (!got || !dds_info_.valid_data) {
      if (!replacing) {
        std::lock_guard<std::mutex> lock(ring_mutex_);
        free_.push_back(idx);
      }
      if (got) {
        continue;   // a dispose / unregister notice: no data, go on
      }
      break;
    }
    if (replacing) {   // only now that a newer sample is in hand does the oldest pending one go, counted
      std::lock_guard<std::mutex> lock(ring_mutex_);
      spare_ = pending_[pending_head_];
      pending_head_ = (pending_head_ + 1) % capacity_;
      --pending_count_;
      if (accept) {
        dropped_.fetch_add(1, std::memory_order_relaxed);   // KEEP_LAST overflow: newest wins, counted
        core_.samples_dropped.fetch_add(1, std::memory_order_relaxed);
      } else {
        refused_.fetch_add(1, std::memory_order_relaxed);   // it would be refused on delivery anyway
        core_.samples_refused.fetch_add(1, std::memory_order_relaxed);
      }
    }
    ++taken;
    s.source_ns = to_ns(dds_info_.source_timestamp);
    s.reception_ns = to_ns(dds_info_.reception_timestamp);
    s.publication = dds_info_.publication_handle;
    last_rx_ns_.store(core_.clock().monotonic_ns(), std::memory_order_release);
    std::lock_guard<std::mutex> lock(ring_mutex_);
    if (!accept) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      core_.samples_refused.fetch_add(1, std::memory_order_relaxed);
      const uint16_t v = version_of_(s.data);
      if (v == 0 || v == schema_version_) {
        make_latest_locked(idx);
      } else {
        free_.push_back(idx);
      }
      continue;
    }
    pending_[(pending_head_ + pending_count_) % capacity_] = idx;
    ++pending_count_;
  }
  return taken;
}

size_t ReaderPort::deliver_pending(size_t limit) {
  size_t n = 0;
  while (n < limit) {
    int idx;
    {
      std::lock_guard<std::mutex> lock(ring_mutex_);
      if (pending_count_ == 0) {
        break;
      }
      idx = pending_[pending_head_];
      pending_head_ = (pending_head_ + 1) % capacity_;
      --pending_count_;
      in_use_ = idx;
    }
    const bool keep = deliver(slots_[static_cast<size_t>(idx)]);
    ++n;
    std::lock_guard<std::mutex> lock(ring_mutex_);
    if (keep) {
      make_latest_locked(idx);
    } else {
      free_.push_back(idx);
    }
    in_use_ = -1;
  }
  return n;
}

void ReaderPort::pump(eprosima::fastdds::dds::DataReader* reader) {
  // At most kBatch samples per call: the component's other inputs, timers and lifecycle transitions
  // get their turn; what is left is queued again.
  constexpr size_t kBatch = 32;
  size_t delivered = 0;
  for (;;) {
    const size_t taken = fill(reader);
    const size_t d = deliver_pending(kBatch - delivered);
    delivered += d;
    if (delivered >= kBatch) {
      schedule_drain();
      return;
    }
    if (taken == 0 && d == 0) {
      return;
    }
  }
}

bool ReaderPort::deliver(Slot& s) {
  const uint16_t v = version_of_(s.data);
  if (v != 0 && v != schema_version_) {   // idl/README.md: a reader drops and counts what it cannot read
    dropped_.fetch_add(1, std::memory_order_relaxed);
    core_.samples_dropped.fetch_add(1, std::memory_order_relaxed);
    if (!version_warned_) {
      version_warned_ = true;
      core_.log(Logger::Level::Warn, "input on `" + topic_ + "`: dropping samples of schema_version " +
                                         (v == 0xFFFF ? std::string("(unreadable payload)") : std::to_string(v)) +
                                         "; this build reads version " + std::to_string(schema_version_) +
                                         " (logged once; counted in samples_dropped)");
    }
    return false;
  }
  if (!core_.delivering(when_inactive_) || !input_->has_callback()) {
    refused_.fetch_add(1, std::memory_order_relaxed);
    core_.samples_refused.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  if (!fresh_.load(std::memory_order_acquire)) {
    fresh_.store(true, std::memory_order_release);
    if (has_max_age_) {
      stale_reported_ = false;
      if (stale_timer_ != 0) {
        core_.executor().rearm(stale_timer_, last_rx_ns_.load(std::memory_order_acquire) + max_age_ns_);
      }
      try {
        input_->notify_freshness(true);
      } catch (const std::exception& e) {
        core_.fail("on_fresh of input `" + topic_ + "`: " + e.what());
        return true;
      } catch (...) {
        core_.fail("on_fresh of input `" + topic_ + "`: unknown exception");
        return true;
      }
    }
  }
  info_.source_timestamp_ns = s.source_ns;
  info_.reception_timestamp_ns = s.reception_ns;
  if (!(s.publication == last_writer_)) {   // format the writer GUID only when it changes
    last_writer_ = s.publication;
    eprosima::fastrtps::rtps::GUID_t guid = eprosima::fastrtps::rtps::iHandle2GUID(last_writer_);
    std::ostringstream os;
    os << guid;
    info_.writer = os.str();
  }
  core_.samples_in.fetch_add(1, std::memory_order_relaxed);
  try {
    input_->invoke(s.data, info_);
  } catch (const std::exception& e) {
    core_.fail("callback of input `" + topic_ + "`: " + e.what());
  } catch (...) {
    core_.fail("callback of input `" + topic_ + "`: unknown exception");
  }
  return true;
}

void ReaderPort::stop_staleness() {
  if (stale_timer_ != 0) {
    core_.executor().cancel(stale_timer_);
    stale_timer_ = 0;
  }
}

void ReaderPort::start_staleness() {
  if (!has_max_age_) {
    return;
  }
  stop_staleness();
  fresh_.store(false, std::memory_order_release);
  stale_reported_ = false;
  stale_timer_ = core_.executor().add_self_timer(core_.clock().monotonic_ns() + max_age_ns_,
                                                 [this](int64_t now) { return on_stale_check(now); });
}

int64_t ReaderPort::on_stale_check(int64_t now) {
  if (fresh_.load(std::memory_order_acquire)) {
    const int64_t last = last_rx_ns_.load(std::memory_order_acquire);
    if (now - last < max_age_ns_) {
      return last + max_age_ns_;
    }
    fresh_.store(false, std::memory_order_release);
  } else if (stale_reported_) {
    return kNever;
  }
  stale_reported_ = true;
  input_->notify_freshness(false);   // inside the timer's guard: an exception fails the component
  return kNever;                     // parked until a sample makes the input fresh again (rearm)
}

// ------------------------------------------------------------------------------------------------
// WriterPort

WriterPort::WriterPort(ComponentCore& core, std::string topic, const PortInfo& info)
    : core_(core), topic_(std::move(topic)), when_inactive_(info.when_inactive), motion_(info.motion) {}

WriteResult WriterPort::write(const void* sample) {
  if (!core_.accepting(when_inactive_)) {
    core_.writes_refused.fetch_add(1, std::memory_order_relaxed);
    return WriteResult::NotActive;
  }
  if (motion_ && !core_.motion_armed()) {
    core_.writes_refused.fetch_add(1, std::memory_order_relaxed);
    return WriteResult::NotArmed;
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

namespace pbd::raw {

std::shared_ptr<Domain> process_domain(Context& ctx) {
  auto* core = dynamic_cast<detail::ComponentCore*>(&ctx);
  if (!core || !core->participant()) {
    throw ConfigError("raw::process_domain(): component `" + ctx.name() + "` has no DDS participant (yet)");
  }
  // One raw::Domain per participant (it installs the participant's listener), shared by its components.
  static std::mutex mutex;
  static std::map<eprosima::fastdds::dds::DomainParticipant*, std::weak_ptr<Domain>> domains;
  std::lock_guard<std::mutex> l(mutex);
  auto& w = domains[core->participant()];
  auto d = w.lock();
  if (!d) {
    d = std::make_shared<Domain>(core->participant());
    w = d;
  }
  return d;
}

std::shared_ptr<Domain> own_domain(Context& ctx, const std::string& participant_name, bool introspection) {
  auto* core = dynamic_cast<detail::ComponentCore*>(&ctx);
  if (!core || !core->composition()) {
    throw ConfigError("raw::own_domain(): component `" + ctx.name() + "` is not hosted by a process with a participant (yet)");
  }
  return std::make_shared<Domain>(*core->composition(), core->machine(), participant_name, introspection);
}

}  // namespace pbd::raw
