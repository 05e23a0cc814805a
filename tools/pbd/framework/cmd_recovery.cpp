// pbd recovery — the recovery figures (issue 10 item 6): runs the simulated lab with a perturbation schedule
// (config/compositions/sim_lab_perturb.yaml, config/perturbations/recovery.yaml) in this process, every process of
// the composition a ProcessHost of its own in lockstep on the simulator's clock, and prints the injector's table
// (one row per execution: stayed stable, time to re-converge, deviation, final error, ...). The person scenarios:
// --composition config/compositions/sim_lab_perturb_safety.yaml --schedule config/perturbations/recovery_person.yaml
// (a scene_camera and a safety_monitor; the minimum separation and the TCP speed when closest).
#include "common.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

namespace {

int run_recovery(const pbd::cli::Args& args);

const pbd::cli::Command recovery_cmd{
    "recovery", "run the simulated lab with a perturbation schedule and print the recovery table",
    "  pbd recovery [--composition FILE] [--schedule FILE] [--out DIR] [--domain N] [--port-base N] [--timeout S]\n"
    "    --composition FILE  the lab (default config/compositions/sim_lab_perturb.yaml; the person scenarios:\n"
    "                        config/compositions/sim_lab_perturb_safety.yaml with\n"
    "                        --schedule config/perturbations/recovery_person.yaml)\n"
    "    --schedule FILE     the perturbation schedule (default config/perturbations/recovery.yaml)\n"
    "    --out DIR           datasets, models, report.md and recovery.md/.csv (default recovery_output)\n"
    "    --domain N          DDS domain (default 0)   --port-base N  simulated controller ports + N (default 0)\n"
    "    --timeout S         give up after S seconds of wall time (default 600)\n"
    "  Exit code 0 when every execution did what its schedule entry expects, 1 otherwise.",
    &run_recovery};

pbd::ComponentInstance* by_type(pbd::Composition& c, const std::string& type) {
  for (auto& p : c.processes)
    for (auto& i : p.components)
      if (i.type == type) return &i;
  return nullptr;
}

int run_recovery(const pbd::cli::Args& args) {
  std::string file = "config/compositions/sim_lab_perturb.yaml", schedule = "config/perturbations/recovery.yaml";
  std::string out = "recovery_output";
  double domain = 0, port_base = 0, timeout = 600;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--composition" || a == "--schedule" || a == "--out") {
      auto v = pbd::cli::fw::value(recovery_cmd, args, i, rc);
      if (!v) return rc;
      (a == "--composition" ? file : a == "--schedule" ? schedule : out) = *v;
    } else if (a == "--domain" || a == "--port-base" || a == "--timeout") {
      auto v = pbd::cli::fw::value(recovery_cmd, args, i, rc);
      if (!v) return rc;
      double d = 0;
      if (!pbd::cli::fw::to_double(*v, d) || d < 0 || d != static_cast<double>(static_cast<int64_t>(d)) ||
          (a == "--domain" && d > 232) || (a == "--port-base" && d > 35000) || (a == "--timeout" && d < 1))
        return pbd::cli::usage_error(recovery_cmd, a + ": not a valid whole number: " + *v);
      (a == "--domain" ? domain : a == "--port-base" ? port_base : timeout) = d;
    } else if (a == "-h" || a == "--help") {
      std::cout << recovery_cmd.usage << "\n";
      return 0;
    } else {
      return pbd::cli::usage_error(recovery_cmd, "unknown argument " + a);
    }
  }
  if (!std::filesystem::exists(schedule)) {
    std::cerr << "pbd recovery: " << schedule << ": no such schedule file\n";
    return 1;
  }
  auto loaded = pbd::cli::fw::load(file);
  if (!loaded) return 1;
  pbd::Composition c = *loaded;
  pbd::ComponentInstance* sim = by_type(c, "ursim");
  pbd::ComponentInstance* bridge = by_type(c, "ur10_bridge");
  pbd::ComponentInstance* injector = by_type(c, "perturbation_injector");
  pbd::ComponentInstance* runner = by_type(c, "lab_runner");
  if (!sim || !bridge || !injector || !runner) {
    std::cerr << "pbd recovery: " << file << " needs a ursim, a ur10_bridge, a perturbation_injector and a lab_runner\n";
    return 1;
  }
  const std::string dir = std::filesystem::absolute(out).string();
  std::filesystem::remove(dir + "/report.csv");
  std::filesystem::remove(dir + "/recovery.csv");
  c.dds.domain = static_cast<int>(domain);
  sim->params["port_base"] = static_cast<int64_t>(port_base);
  bridge->params["port_base"] = static_cast<int64_t>(port_base);
  injector->params["schedule"] = std::filesystem::absolute(schedule).string();
  injector->params["report_dir"] = dir;
  runner->params["report_dir"] = dir;
  runner->params["exit_when_done"] = false;
  if (auto* rec = by_type(c, "demo_recorder")) rec->params["dataset_dir"] = dir + "/datasets";
  if (auto* tr = by_type(c, "trainer")) tr->params["model_dir"] = dir + "/models";

  std::cout << "pbd recovery: " << file << " with " << schedule << " (domain " << c.dds.domain << ", ports + "
            << static_cast<int64_t>(port_base) << "), output in " << dir << "\n" << std::flush;
  pbd::HostOptions ho;
  ho.min_level = pbd::Logger::Level::Warn;
  std::vector<std::unique_ptr<pbd::ProcessHost>> hosts;
  bool started = true;
  for (const auto& p : c.processes) {
    hosts.push_back(std::make_unique<pbd::ProcessHost>(c, p.name, ho));
    const pbd::StartReport r = hosts.back()->start();
    if (!r.ok) {
      std::cerr << "pbd recovery: process " << p.name << " did not start: " << r.str() << "\n";
      started = false;
      break;
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto give_up = t0 + std::chrono::seconds(static_cast<int64_t>(timeout));
  while (started && !std::filesystem::exists(dir + "/report.csv") && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const bool finished = started && std::filesystem::exists(dir + "/report.csv");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (auto it = hosts.rbegin(); it != hosts.rend(); ++it) (*it)->shutdown();   // the injector writes its table
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!finished) {
    std::cerr << "pbd recovery: the lab did not finish within " << timeout << " s\n";
    return 1;
  }
  std::ifstream md(dir + "/recovery.md");
  std::ifstream csv(dir + "/recovery.csv");
  if (!md || !csv) {
    std::cerr << "pbd recovery: no recovery table in " << dir << "\n";
    return 1;
  }
  std::cout << md.rdbuf() << "\n(" << static_cast<int>(wall) << " s wall; " << dir << "/recovery.csv)\n";
  std::string line;
  std::getline(csv, line);   // header
  bool all = true;
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    std::stringstream ss(line);
    std::string col;
    for (int k = 0; k < 5 && std::getline(ss, col, ','); ++k) {
    }
    if (col != "1") all = false;   // as_expected
  }
  return all && rows > 0 ? 0 : 1;
}

}  // namespace
