// The relay's policy on a fake timeline (8 ms samples, as robot/state at 125 Hz): pass-through, delay, jitter (seeded,
// order kept), drop (seeded), stall; the delay line releases in order.
#include <pbd/perturb/relay.hpp>

#include <gtest/gtest.h>

#include <vector>

using namespace pbd::perturb;

namespace {
constexpr int64_t kMs = 1000000;
constexpr int64_t kPeriod = 8 * kMs;

Event temporal(Kind k, double duration_s) {
  Event e;
  e.kind = k;
  e.topic = "robot/state";
  e.duration_s = duration_s;
  return e;
}

/// Runs samples 0..n-1 arriving every 8 ms through `p` and a delay line released at each arrival and every 1 ms;
/// returns per sample its release time (-1: dropped).
std::vector<int64_t> run(RelayPolicy& p, int n, int64_t t0 = 0) {
  std::vector<int64_t> out(static_cast<size_t>(n), -1);
  DelayLine<int> line;
  const int64_t end = t0 + (n + 200) * kPeriod;
  int next = 0;
  for (int64_t t = t0; t <= end; t += kMs) {
    line.release_due(t, [&](int i) { out[static_cast<size_t>(i)] = t; });
    if (next < n && t == t0 + next * kPeriod) {
      const Decision d = p.arrive(t);
      if (d.action == Decision::Action::Forward) out[static_cast<size_t>(next)] = t;
      else if (d.action == Decision::Action::Hold) line.hold(next, d.release_ns);
      ++next;
    }
  }
  return out;
}
}  // namespace

TEST(Relay, WithoutAPerturbationEverySamplePassesAtOnce) {
  RelayPolicy p;
  const auto r = run(p, 50);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(r[i], i * kPeriod);
  EXPECT_EQ(p.forwarded(), 50u);
  EXPECT_EQ(p.held(), 0u);
}

TEST(Relay, ADelayHoldsEachSampleItsDelayThenPassesAgainInOrder) {
  RelayPolicy p;
  Event e = temporal(Kind::Delay, 0.2);
  e.delay_s = 0.03;
  p.activate(e, 10 * kPeriod);   // samples 10..34 arrive while it is active
  const auto r = run(p, 60);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(r[i], i * kPeriod) << i;
  for (int i = 10; i < 35; ++i) EXPECT_EQ(r[i], i * kPeriod + 30 * kMs) << i;
  // after the end: released at once, but never before the last held one
  for (int i = 35; i < 60; ++i) EXPECT_EQ(r[i], std::max<int64_t>(i * kPeriod, 34 * kPeriod + 30 * kMs)) << i;
  for (int i = 1; i < 60; ++i) EXPECT_GE(r[i], r[i - 1]);
}

TEST(Relay, JitterIsSeededWithinItsBoundsAndKeepsTheOrder) {
  auto jitter = [](uint64_t seed) {
    RelayPolicy p;
    Event e = temporal(Kind::Jitter, 10);
    e.delay_s = 0.01;
    e.jitter_s = 0.04;
    e.seed = seed;
    p.activate(e, 0);
    return run(p, 400);
  };
  const auto a = jitter(9), b = jitter(9), c = jitter(10);
  EXPECT_EQ(a, b);   // same seed, same releases
  EXPECT_NE(a, c);
  int64_t most = 0, least = 1000 * kMs;
  for (int i = 0; i < 400; ++i) {
    const int64_t lat = a[i] - i * kPeriod;
    if (i > 0) {
      EXPECT_GE(a[i], a[i - 1]) << i;   // order kept
    }
    EXPECT_GE(lat, 10 * kMs) << i;
    most = std::max(most, lat);
    least = std::min(least, lat);
  }
  // the largest latency: the 10 ms + up to 40 ms draw, or an earlier sample's release time it waits for
  EXPECT_LE(most, 50 * kMs + kMs);
  EXPECT_GT(most, 40 * kMs);
  EXPECT_LT(least, 20 * kMs);
}

TEST(Relay, DropsAreSeededAndNearTheirProbability) {
  auto drops = [](uint64_t seed, std::vector<int64_t>* out) {
    RelayPolicy p;
    Event e = temporal(Kind::Drop, 100);
    e.probability = 0.2;
    e.seed = seed;
    p.activate(e, 0);
    *out = run(p, 5000);
    return p.dropped();
  };
  std::vector<int64_t> a, b, c;
  const uint64_t na = drops(20, &a), nb = drops(20, &b), nc = drops(21, &c);
  EXPECT_EQ(a, b);
  EXPECT_EQ(na, nb);
  EXPECT_NE(a, c);
  // 5000 Bernoulli(0.2) draws: mean 1000, sd 28; 5 sd either way
  EXPECT_NEAR(static_cast<double>(na), 1000.0, 141.0);
  EXPECT_NEAR(static_cast<double>(nc), 1000.0, 141.0);
  for (int i = 0; i < 5000; ++i)
    if (a[i] >= 0) {
      EXPECT_EQ(a[i], i * kPeriod);   // what is not dropped passes at once
    }
}

TEST(Relay, AStalledSenderIsSilentForItsDurationOnly) {
  RelayPolicy p;
  p.activate(temporal(Kind::Stall, 0.1), 20 * kPeriod);   // samples 20..32 (t < 260 ms)
  const auto r = run(p, 60);
  for (int i = 0; i < 60; ++i) {
    const bool stalled = i >= 20 && i * kPeriod < 20 * kPeriod + 100 * kMs;
    EXPECT_EQ(r[i], stalled ? -1 : i * kPeriod) << i;
  }
  EXPECT_EQ(p.dropped(), 13u);
}

TEST(Relay, ClearEndsThePerturbationAndANewOneReplacesTheOld) {
  RelayPolicy p;
  p.activate(temporal(Kind::Stall, 10), 0);
  EXPECT_TRUE(p.active(kMs));
  EXPECT_EQ(p.arrive(kMs).action, Decision::Action::Drop);
  p.clear();
  EXPECT_FALSE(p.active(2 * kMs));
  EXPECT_EQ(p.arrive(2 * kMs).action, Decision::Action::Forward);
  Event d = temporal(Kind::Delay, 1);
  d.delay_s = 0.05;
  p.activate(d, 3 * kMs);
  const Decision h = p.arrive(3 * kMs);
  EXPECT_EQ(h.action, Decision::Action::Hold);
  EXPECT_EQ(h.release_ns, 53 * kMs);
}

TEST(Relay, TheDelayLineReleasesWhatIsDueOldestFirst) {
  DelayLine<int> l;
  l.hold(1, 10);
  l.hold(2, 20);
  l.hold(3, 20);
  std::vector<int> got;
  EXPECT_EQ(l.release_due(9, [&](int v) { got.push_back(v); }), 0u);
  EXPECT_EQ(l.release_due(20, [&](int v) { got.push_back(v); }), 3u);
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3}));
  EXPECT_TRUE(l.empty());
}
