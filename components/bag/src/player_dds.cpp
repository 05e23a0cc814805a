// pbd::bag::Replay — the DDS side of the MCAP player (see player_dds.hpp).
#include "pbd/bag/player_dds.hpp"

#include <pbd/runtime.hpp>

#include <algorithm>
#include <cmath>

namespace pbd::bag {

namespace {
int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

struct Replay::SinkImpl : PlayerSink {
  explicit SinkImpl(Replay& replay)
      : r(replay), warned(replay.writers_.size(), false), wrote(replay.writers_.size(), false) {}
  bool sample(const PlayerEvent& e) override {
    const size_t i = static_cast<size_t>(e.topic - r.player_->topics().data());
    raw::Writer& w = *r.writers_[i];
    const raw::Sample* s = e.sample;
    if (e.topic->info.qos.lifespan_s > 0) {   // stamped now: an old source timestamp would expire on arrival
      copy = *s;
      copy.source_time_ns = 0;
      s = &copy;
    }
    std::string err;
    if (w.write(*s, &err)) {
      wrote[i] = true;
      return true;
    }
    if (!warned[i]) {
      warned[i] = true;
      if (r.log_) r.log_("write refused on `" + e.topic->out_topic + "` (reported once per topic): " + err);
    }
    return false;
  }
  void clock(int64_t t) override {
    if (!r.clock_) return;
    if (r.opt_.lockstep) {   // what was written before this tick reaches its readers first
      for (size_t i = 0; i < wrote.size(); ++i) {
        if (wrote[i]) {
          r.writers_[i]->wait_acknowledged(r.opt_.clock_timeout);
          wrote[i] = false;
        }
      }
    }
    r.clock_->publish(t, r.opt_.lockstep, r.opt_.clock_timeout);
  }
  Replay& r;
  std::vector<bool> warned;
  std::vector<bool> wrote;   // since the last tick
  raw::Sample copy;
};

Replay::Replay(raw::Domain& domain, ClockPublisher* clock, const std::string& path, ReplayOptions options, LogFn log)
    : domain_(domain), clock_(clock), opt_(std::move(options)), log_(std::move(log)) {
  if (!clock_) opt_.player.clock = false;
  if (opt_.history_depth < 1 || opt_.latched_depth < 1) {
    throw Error("replay history_depth / latched_depth must be >= 1 (got " + std::to_string(opt_.history_depth) + " / " +
                std::to_string(opt_.latched_depth) + ")");
  }
  player_ = std::make_unique<Player>(path, opt_.player);
  for (const ReplayTopic& t : player_->topics()) {
    writers_.push_back(domain_.writer(t.out_topic, t.info.type, t.info.keyed, t.info.qos,
                                      t.info.qos.transient_local ? opt_.latched_depth : opt_.history_depth));
  }
  sink_ = std::make_unique<SinkImpl>(*this);
}

Replay::~Replay() { stop(); }

raw::Writer* Replay::writer(const std::string& out_topic) const {
  for (size_t i = 0; i < writers_.size(); ++i) {
    if (player_->topics()[i].out_topic == out_topic) return writers_[i].get();
  }
  return nullptr;
}

void Replay::start() {
  std::lock_guard<std::mutex> l(mu_);
  if (started_) return;
  started_ = true;
  stats_paused_ = opt_.player.start_paused;
  thread_ = std::thread([this] { run(); });
}

void Replay::stop() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Replay::pause() {
  std::lock_guard<std::mutex> l(mu_);
  pause_req_ = true;
  resume_req_ = false;
  cv_.notify_all();
}

void Replay::resume() {
  std::lock_guard<std::mutex> l(mu_);
  resume_req_ = true;
  pause_req_ = false;
  cv_.notify_all();
}

bool Replay::step() {
  std::lock_guard<std::mutex> l(mu_);
  if (finished_ || !(pause_req_ || (stats_paused_ && !resume_req_))) return false;
  ++steps_;
  cv_.notify_all();
  return true;
}

bool Replay::paused() const {
  std::lock_guard<std::mutex> l(mu_);
  return pause_req_ || (stats_paused_ && !resume_req_);
}

bool Replay::wait_finished(std::chrono::nanoseconds timeout) const {
  std::unique_lock<std::mutex> l(mu_);
  return cv_.wait_for(l, timeout, [&] { return finished_; });
}

bool Replay::finished() const {
  std::lock_guard<std::mutex> l(mu_);
  return finished_;
}

std::string Replay::error() const {
  std::lock_guard<std::mutex> l(mu_);
  return error_;
}

PlayerStats Replay::stats() const {
  std::lock_guard<std::mutex> l(mu_);
  return stats_;
}

void Replay::run() {
  // Readers of the replayed topics first (a volatile sample written before its reader matched is lost).
  if (opt_.wait_readers_s > 0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                              std::chrono::duration<double>(opt_.wait_readers_s));
    for (const auto& w : writers_) {
      const auto left = until - std::chrono::steady_clock::now();
      if (left <= std::chrono::nanoseconds(0)) break;
      w->wait_matched(1, left);
      std::lock_guard<std::mutex> l(mu_);
      if (stop_) break;
    }
  }
  Player& p = *player_;
  const int64_t hb = std::max<int64_t>(1000000, static_cast<int64_t>(std::llround(opt_.paused_tick_period_s * 1e9)));
  int64_t last_hb = 0;
  std::string error;
  try {
    p.start(mono_ns());
  } catch (const std::exception& e) {
    error = e.what();
  }
  while (error.empty() && !p.done()) {
    int steps = 0;
    {
      std::unique_lock<std::mutex> l(mu_);
      if (stop_) break;
      if (pause_req_) p.pause(mono_ns());
      if (resume_req_) p.resume(mono_ns());
      pause_req_ = resume_req_ = false;
      steps = steps_;
      steps_ = 0;
    }
    try {
      for (; steps > 0 && p.step(mono_ns(), *sink_); --steps) {
      }
      p.poll(mono_ns(), *sink_, 256);
      if (p.paused() && clock_ && opt_.player.clock && p.last_tick() != 0 && mono_ns() - last_hb >= hb) {
        clock_->publish(p.last_tick(), opt_.lockstep, opt_.clock_timeout);   // time stands still, followers hear it
        last_hb = mono_ns();
      }
    } catch (const std::exception& e) {
      error = e.what();
      break;
    }
    if (p.done()) break;
    std::unique_lock<std::mutex> l(mu_);
    stats_ = p.stats();
    stats_paused_ = p.paused();
    const int64_t now = mono_ns();
    int64_t wake = p.next_due();
    if (p.paused()) wake = std::min(wake, last_hb + hb);
    wake = std::min(wake, now + 100000000);   // re-check at least every 100 ms
    if (wake > now) {
      cv_.wait_for(l, std::chrono::nanoseconds(wake - now),
                   [&] { return stop_ || pause_req_ || resume_req_ || steps_ > 0; });
    }
  }
  // What was written reaches its reliable readers before the replay counts as finished (`pbd replay` exits
  // then, and a participant deleted at once would take the last samples with it). Bounded by the clock timeout.
  for (const auto& w : writers_) w->wait_acknowledged(opt_.clock_timeout);
  if (log_ && !error.empty()) log_("replay stopped: " + error);   // before finished: a waiter sees the line
  {
    std::lock_guard<std::mutex> l(mu_);
    stats_ = p.stats();
    stats_paused_ = false;
    error_ = error;
    finished_ = true;
  }
  cv_.notify_all();
}

}  // namespace pbd::bag
