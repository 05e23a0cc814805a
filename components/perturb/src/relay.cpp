// pbd::perturb — the relay's policy.
#include "pbd/perturb/relay.hpp"

#include <algorithm>
#include <cmath>

namespace pbd::perturb {

void RelayPolicy::activate(const Event& e, int64_t from_ns) {
  kind_ = e.kind;
  delay_s_ = e.delay_s;
  jitter_s_ = e.jitter_s;
  probability_ = e.probability;
  from_ns_ = from_ns;
  until_ns_ = from_ns + static_cast<int64_t>(std::llround(e.duration_s * 1e9));
  rng_.seed(e.seed);
}

Decision RelayPolicy::arrive(int64_t now_ns) {
  Decision d;
  if (!active(now_ns)) {   // nothing active: at once, unless earlier samples are still held
    if (last_release_ns_ > now_ns) {
      d.action = Decision::Action::Hold;
      d.release_ns = last_release_ns_;
      ++held_;
    } else {
      ++forwarded_;
    }
    return d;
  }
  switch (kind_) {
    case Kind::Stall:
      d.action = Decision::Action::Drop;
      ++dropped_;
      return d;
    case Kind::Drop: {
      const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng_);
      if (u < probability_) {
        d.action = Decision::Action::Drop;
        ++dropped_;
        return d;
      }
      if (last_release_ns_ > now_ns) {
        d.action = Decision::Action::Hold;
        d.release_ns = last_release_ns_;
        ++held_;
      } else {
        ++forwarded_;
      }
      return d;
    }
    case Kind::Delay:
    case Kind::Jitter: {
      double s = delay_s_;
      if (kind_ == Kind::Jitter) s += std::uniform_real_distribution<double>(0.0, jitter_s_)(rng_);
      const int64_t due = std::max(now_ns + static_cast<int64_t>(std::llround(s * 1e9)), last_release_ns_);
      last_release_ns_ = due;
      if (due <= now_ns) {
        ++forwarded_;
        return d;
      }
      d.action = Decision::Action::Hold;
      d.release_ns = due;
      ++held_;
      return d;
    }
    default:
      ++forwarded_;
      return d;
  }
}

}  // namespace pbd::perturb
