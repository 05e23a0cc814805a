// pbd runtime — clocks and the default log sink.
#include "runtime_core.hpp"

#include <algorithm>
#include <cstdio>

namespace pbd {

int64_t SystemClock::now_ns() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

FakeClock::FakeClock(int64_t start_ns) : now_ns_(start_ns) {}

FakeClock::~FakeClock() = default;

int64_t FakeClock::now_ns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return now_ns_;
}

void FakeClock::attach(detail::ExecutorCore* e) {
  std::lock_guard<std::mutex> lock(mutex_);
  executors_.push_back(e);
}

void FakeClock::detach(detail::ExecutorCore* e) {
  std::lock_guard<std::mutex> advancing(advance_mutex_);
  std::lock_guard<std::mutex> lock(mutex_);
  executors_.erase(std::remove(executors_.begin(), executors_.end(), e), executors_.end());
}

void FakeClock::advance(std::chrono::nanoseconds dt) {
  std::lock_guard<std::mutex> advancing(advance_mutex_);
  int64_t target;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    target = now_ns_ + std::max<int64_t>(dt.count(), 0);
  }
  for (;;) {
    detail::ExecutorCore* next = nullptr;
    int64_t due = std::numeric_limits<int64_t>::max();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto* e : executors_) {   // first executor wins a tie: attach order = composition order
        const int64_t d = e->next_due();
        if (d < due) {
          due = d;
          next = e;
        }
      }
      if (!next || due > target) {
        now_ns_ = target;
        return;
      }
      now_ns_ = std::max(now_ns_, due);
    }
    next->fire_one_due(due);
  }
}

const char* to_string(Logger::Level level) {
  switch (level) {
    case Logger::Level::Debug: return "debug";
    case Logger::Level::Info: return "info";
    case Logger::Level::Warn: return "warn";
    case Logger::Level::Error: return "error";
  }
  return "?";
}

void stderr_log_sink(Logger::Level level, const std::string& prefix, const std::string& message) {
  std::string line = prefix;
  line += ' ';
  line += to_string(level);
  line += ": ";
  line += message;
  line += '\n';
  std::fwrite(line.data(), 1, line.size(), stderr);   // one write per line: lines of processes do not mix
}

}  // namespace pbd
