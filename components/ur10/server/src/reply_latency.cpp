// pbd::ursim::ReplyLatency — see reply_latency.hpp.
#include "pbd/ursim/reply_latency.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pbd::ursim {

ReplyLatency::ReplyLatency(double period_s, std::size_t capacity, std::size_t idle_after)
    : period_s_(period_s), idle_after_(idle_after), capacity_(capacity) {
  if (!(period_s > 0) || !std::isfinite(period_s)) {
    throw std::invalid_argument("ReplyLatency: period_s = " + std::to_string(period_s) + " must be > 0");
  }
  if (capacity < 1) throw std::invalid_argument("ReplyLatency: capacity = 0 must be at least 1");
  if (idle_after < 1) throw std::invalid_argument("ReplyLatency: idle_after = 0 must be at least 1");
  latency_s_.reserve(capacity);
  jitter_s_.reserve(capacity);
}

void ReplyLatency::close_cycle() noexcept {
  if (last_emit_s_ < 0) return;
  if (reply_s_ < 0) {
    ++unanswered_run_;
    return;
  }
  // An answered cycle ends the run of unanswered ones before it: short run = missed, long run = idle.
  bool excluded = false;
  if (unanswered_run_ > 0) {
    if (streamed_ && unanswered_run_ <= idle_after_) {
      missed_ += unanswered_run_;
      excluded = true;   // this reply may be the late reply to the missed cycle
    } else {
      idle_ += unanswered_run_;
    }
    unanswered_run_ = 0;
  }
  streamed_ = true;
  if (excluded) {
    ++excluded_;
  } else if (latency_s_.size() < capacity_) {
    latency_s_.push_back(reply_s_ - last_emit_s_);
    ++answered_;
  } else {
    ++dropped_;
  }
}

void ReplyLatency::emitted(double t_s) noexcept {
  close_cycle();
  if (last_emit_s_ >= 0 && jitter_s_.size() < capacity_) jitter_s_.push_back(std::abs(t_s - last_emit_s_ - period_s_));
  last_emit_s_ = t_s;
  reply_s_ = -1;
  ++steps_;
}

void ReplyLatency::command(double t_s) noexcept {
  if (last_emit_s_ < 0 || reply_s_ >= 0) return;
  reply_s_ = std::max(t_s, last_emit_s_);
}

namespace {
void percentiles(std::vector<double> v, double& p50, double& p99, double& mx) {
  if (v.empty()) {
    p50 = p99 = mx = 0;
    return;
  }
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))]; };
  p50 = at(0.5) * 1e6;
  p99 = at(0.99) * 1e6;
  mx = v.back() * 1e6;
}
}  // namespace

ReplyLatency::Summary ReplyLatency::summary() const {
  Summary s;
  s.answered = answered_;
  s.missed = missed_;
  s.excluded = excluded_;
  s.idle = idle_;
  s.dropped = dropped_;
  s.steps = steps_;
  // A trailing run of unanswered cycles: the client stopped streaming (long run) or missed (short run).
  if (!streamed_ || unanswered_run_ > idle_after_) s.idle += unanswered_run_;
  else s.missed += unanswered_run_;
  percentiles(latency_s_, s.p50_us, s.p99_us, s.max_us);
  percentiles(jitter_s_, s.jitter_p50_us, s.jitter_p99_us, s.jitter_max_us);
  return s;
}

}  // namespace pbd::ursim
