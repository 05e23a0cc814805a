// Helpers shared by the tests that host components in the test process (tests/ur10/bridge, tests/ur10/simnode,
// tests/lab): waiting for a condition on the wall clock, and host options that keep the logs quiet.
#pragma once

#include <pbd/runtime.hpp>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <thread>

namespace pbd::test {

/// Polls `pred` every 2 ms until it holds (true) or `timeout` of wall time has passed (its last value). Only a
/// bound on waiting for something that must happen: no test outcome is decided by it running out.
inline bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return pred();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

/// Errors only (PBD_TEST_VERBOSE set: everything), heartbeats every 0.5 s.
inline pbd::HostOptions quiet_host_options() {
  pbd::HostOptions o;
  o.min_level = std::getenv("PBD_TEST_VERBOSE") ? pbd::Logger::Level::Debug : pbd::Logger::Level::Error;
  o.heartbeat_period_s = 0.5;
  return o;
}

}  // namespace pbd::test
