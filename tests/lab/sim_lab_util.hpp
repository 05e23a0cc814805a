// Helpers of the tests that run a simulated-lab composition end to end (test_sim_lab.cpp, test_sim_lab_joint.cpp):
// a component's entry in a loaded composition, the lab runner's report.csv, and running every process of the
// composition as a ProcessHost of its own (its own participant, as under `pbd launch`) until the report appears.
#pragma once

#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace pbd::test {

inline pbd::HostOptions lab_host_options() {
  pbd::HostOptions o;
  o.min_level = std::getenv("PBD_TEST_VERBOSE") ? pbd::Logger::Level::Debug : pbd::Logger::Level::Warn;
  o.heartbeat_period_s = 1.0;
  return o;
}

inline pbd::ComponentInstance* find_component(pbd::Composition& c, const std::string& name) {
  for (auto& p : c.processes)
    for (auto& i : p.components)
      if (i.name == name) return &i;
  return nullptr;
}

/// The rows of a CSV file with a header line, split at commas.
inline std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);   // header
  while (std::getline(f, line)) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
    rows.push_back(cols);
  }
  return rows;
}

/// Starts every process of `c` in the composition's order (the simulator, the clock, first), waits until `report`
/// exists (a hang guard only: the lab runs on the simulated clock), then shuts them down in reverse order. Returns
/// whether the report appeared; a process that does not start fails the test.
inline bool run_lab_until_report(const pbd::Composition& c, const std::filesystem::path& report,
                                 std::chrono::seconds give_up_after = std::chrono::seconds(300)) {
  std::vector<std::unique_ptr<pbd::ProcessHost>> hosts;
  bool started = true;
  for (const auto& p : c.processes) {
    hosts.push_back(std::make_unique<pbd::ProcessHost>(c, p.name, lab_host_options()));
    const pbd::StartReport r = hosts.back()->start();
    EXPECT_TRUE(r.ok) << p.name << ": " << r.str();
    if (!r.ok) {
      started = false;
      break;
    }
  }
  const auto give_up = std::chrono::steady_clock::now() + give_up_after;
  while (started && !std::filesystem::exists(report) && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));   // report.md / the plot: written before report.csv closes
  for (auto it = hosts.rbegin(); it != hosts.rend(); ++it) (*it)->shutdown();
  return started && std::filesystem::exists(report);
}

}  // namespace pbd::test
