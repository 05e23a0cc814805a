// pbd::perturb — the relay's policy: what happens to each sample of a relayed topic (DDS-free).
//
// A relay sits between a topic's writers and some of its readers (the composition remaps those readers to the
// relay's output). With no perturbation active every sample passes at once. A temporal perturbation is active on
// [from, until) of the composition's clock:
//   delay   each sample is released delay_s after it arrived
//   jitter  delay_s + a uniform draw in [0, jitter_s] (seeded); release order is the arrival order
//   drop    each sample is dropped with `probability` (seeded Bernoulli draws, one per sample)
//   stall   every sample is dropped: the sender is silent
// Samples held when a delay ends are still released at their time, and later ones never overtake them.
// Times are the composition clock's [ns]; in lockstep the relay sees them at the resolution of its ticks.
#pragma once

#include "pbd/perturb/schedule.hpp"

#include <cstdint>
#include <deque>
#include <random>
#include <utility>

namespace pbd::perturb {

/// What the relay does with one arriving sample.
struct Decision {
  enum class Action { Forward, Hold, Drop } action = Action::Forward;
  int64_t release_ns = 0;   ///< Hold: when to release it
};

class RelayPolicy {
public:
  /// Activates a temporal perturbation (kind delay/jitter/drop/stall) from `from_ns` for its duration_s; it
  /// replaces the one active before. The random draws restart from the event's seed.
  void activate(const Event& e, int64_t from_ns);
  /// Ends any active perturbation now (samples already held keep their release time).
  void clear() { until_ns_ = 0; }
  bool active(int64_t now_ns) const { return now_ns >= from_ns_ && now_ns < until_ns_; }
  /// The decision for a sample arriving at `now_ns`.
  Decision arrive(int64_t now_ns);

  uint64_t forwarded() const { return forwarded_; }   ///< passed at once
  uint64_t held() const { return held_; }             ///< delayed
  uint64_t dropped() const { return dropped_; }       ///< dropped (drop, stall)

private:
  Kind kind_ = Kind::Delay;
  double delay_s_ = 0, jitter_s_ = 0, probability_ = 0;
  int64_t from_ns_ = 0, until_ns_ = 0;
  int64_t last_release_ns_ = 0;   // order: a later sample is never released before an earlier one
  std::mt19937_64 rng_{1};
  uint64_t forwarded_ = 0, held_ = 0, dropped_ = 0;
};

/// Samples held by a relay, released in order when due.
template <class T>
class DelayLine {
public:
  void hold(T sample, int64_t release_ns) { q_.emplace_back(release_ns, std::move(sample)); }
  /// Calls fn(sample) for every held sample due at `now_ns`, oldest first; returns how many.
  template <class F>
  size_t release_due(int64_t now_ns, F&& fn) {
    size_t n = 0;
    while (!q_.empty() && q_.front().first <= now_ns) {
      fn(q_.front().second);
      q_.pop_front();
      ++n;
    }
    return n;
  }
  bool empty() const { return q_.empty(); }
  size_t size() const { return q_.size(); }

private:
  std::deque<std::pair<int64_t, T>> q_;
};

}  // namespace pbd::perturb
