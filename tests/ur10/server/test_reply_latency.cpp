// pbd::ursim::ReplyLatency on a scripted timeline (no sockets, no clock): answered cycles give exactly their
// latencies, a late reply is a miss and the cycle after it is excluded, long silences are idle, the step
// jitter is the baseline, and the per-cycle calls never allocate.
#include "../protocol/alloc_guard.hpp"

#include <pbd/ursim/reply_latency.hpp>

#include <gtest/gtest.h>

#include <stdexcept>

using pbd::ursim::ReplyLatency;

namespace {
constexpr double P = 0.002;   // 500 Hz
}

TEST(ReplyLatency, AnsweredCyclesGiveTheirLatencies) {
  ReplyLatency r(P, 1000);
  // 100 cycles, cycle k answered after (10 + k) µs; a second command in a cycle changes nothing
  for (int k = 0; k < 100; ++k) {
    const double t = 1.0 + k * P;
    r.emitted(t);
    r.command(t + (10 + k) * 1e-6);
    r.command(t + 500e-6);
  }
  r.emitted(1.0 + 100 * P);   // closes cycle 99
  const auto s = r.summary();
  EXPECT_EQ(s.answered, 100u);
  EXPECT_EQ(s.missed, 0u);
  EXPECT_EQ(s.excluded, 0u);
  EXPECT_EQ(s.idle, 0u);
  EXPECT_NEAR(s.p50_us, 60, 0.01);    // nearest rank of 10..109
  EXPECT_NEAR(s.p99_us, 108, 0.01);
  EXPECT_NEAR(s.max_us, 109, 0.01);
  EXPECT_NEAR(s.jitter_max_us, 0, 1e-6) << "emissions exactly one period apart";
  EXPECT_EQ(s.steps, 101u);
}

TEST(ReplyLatency, ALateReplyIsAMissAndTheNextCycleIsExcluded) {
  ReplyLatency r(P, 1000);
  double t = 1.0;
  auto cycle = [&](double reply_us) {   // reply_us < 0: no command in this cycle
    r.emitted(t);
    if (reply_us >= 0) r.command(t + reply_us * 1e-6);
    t += P;
  };
  cycle(20);
  cycle(20);
  cycle(-1);     // the reply to this state comes after the next state went out:
  cycle(100);    // ... it is the first arrival here, and would look like a 100 µs reply: excluded
  cycle(30);
  r.emitted(t);
  const auto s = r.summary();
  EXPECT_EQ(s.answered, 3u);
  EXPECT_EQ(s.missed, 1u);
  EXPECT_EQ(s.excluded, 1u);
  EXPECT_NEAR(s.max_us, 30, 1e-6) << "the excluded cycle is not in the percentiles";
}

TEST(ReplyLatency, SilencesLongerThanIdleAfterAreIdleNotMissed) {
  ReplyLatency r(P, 1000, 5);
  double t = 1.0;
  auto cycle = [&](bool answered) {
    r.emitted(t);
    if (answered) r.command(t + 40e-6);
    t += P;
  };
  for (int k = 0; k < 10; ++k) cycle(false);   // before the client streams: idle, whatever the length
  for (int k = 0; k < 3; ++k) cycle(true);
  for (int k = 0; k < 20; ++k) cycle(false);   // between executions: idle
  for (int k = 0; k < 3; ++k) cycle(true);
  for (int k = 0; k < 4; ++k) cycle(false);    // a short gap while streaming: 4 misses
  for (int k = 0; k < 3; ++k) cycle(true);     // the first of them excluded
  for (int k = 0; k < 2; ++k) cycle(false);    // trailing short run: missed
  r.emitted(t);
  const auto s = r.summary();
  EXPECT_EQ(s.idle, 30u);
  EXPECT_EQ(s.missed, 6u);
  EXPECT_EQ(s.excluded, 1u);
  EXPECT_EQ(s.answered, 8u);
}

TEST(ReplyLatency, StepJitterIsTheBaseline) {
  ReplyLatency r(P, 1000);
  r.emitted(1.0);
  r.emitted(1.0 + P + 300e-6);   // 300 µs late
  r.emitted(1.0 + 2 * P);        // 300 µs early
  r.emitted(1.0 + 3 * P + 5e-6);
  const auto s = r.summary();
  EXPECT_NEAR(s.jitter_max_us, 300, 1e-3);
  EXPECT_NEAR(s.jitter_p50_us, 300, 1e-3);
}

TEST(ReplyLatency, BeyondCapacityCyclesAreCountedNotStoredAndNothingAllocates) {
  ReplyLatency r(P, 10);
  pbd::ur10::test::AllocGuard guard;
  for (int k = 0; k < 50; ++k) {
    r.emitted(1.0 + k * P);
    r.command(1.0 + k * P + 1e-5);
  }
  if (pbd::ur10::test::AllocGuard::supported()) EXPECT_EQ(guard.count(), 0u);
  const auto s = r.summary();
  EXPECT_EQ(s.answered, 10u);
  EXPECT_EQ(s.dropped, 39u);   // cycle 49 is still open
}

TEST(ReplyLatency, BadSetupIsRefusedNamingTheField) {
  try {
    ReplyLatency r(0.0, 10);
    FAIL() << "period 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("period_s"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReplyLatency(P, 0), std::invalid_argument);
  EXPECT_THROW(ReplyLatency(P, 10, 0), std::invalid_argument);
}
