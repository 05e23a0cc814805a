// Helpers shared by the tests that host components in the test process or open participants (tests/ur10,
// tests/lab, tests/cli, tests/bag, tests/dds): waiting for a condition on the wall clock, host options that keep
// the logs quiet, and small compositions built in code (one machine at 127.0.0.1).
#pragma once

#include <pbd/runtime.hpp>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <utility>
#include <vector>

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

/// A composition `name` on DDS domain `domain` with one machine, `machine` at 127.0.0.1, and no process yet.
inline pbd::Composition local_composition(const std::string& name, int domain, const std::string& machine = "local") {
  pbd::Composition c;
  c.name = name;
  c.dds.domain = domain;
  pbd::MachineSpec m;
  m.name = machine;
  m.address = "127.0.0.1";
  c.machines.push_back(m);
  return c;
}

/// Appends a process `name` on the composition's first machine hosting `components` (in start order); returns it
/// for further settings (recovery, clock, ...). The reference is valid until the next process is added.
inline pbd::ProcessSpec& add_process(pbd::Composition& c, const std::string& name,
                                     std::vector<pbd::ComponentInstance> components) {
  pbd::ProcessSpec p;
  p.name = name;
  p.machine = c.machines.front().name;
  p.components = std::move(components);
  c.processes.push_back(std::move(p));
  return c.processes.back();
}

/// A component instance of `type` named `name` with `params`.
inline pbd::ComponentInstance component(const std::string& type, const std::string& name,
                                        std::map<std::string, pbd::ParamValue> params = {}) {
  pbd::ComponentInstance i;
  i.type = type;
  i.name = name;
  i.params = std::move(params);
  return i;
}

}  // namespace pbd::test
