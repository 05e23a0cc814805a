// pbd launch — runs a composition: one child per process of this machine, supervised (launcher.hpp).
// pbd container — one process of a composition, in this process (what `pbd launch` execs per process).
#include "common.hpp"

#include <pbd/security.hpp>

#include <pbd/launcher.hpp>
#include <pbd/runtime.hpp>

#include <atomic>
#include <csignal>
#include <pthread.h>
#include <unistd.h>

namespace {

int run_launch(const pbd::cli::Args& args);
int run_container(const pbd::cli::Args& args);

const pbd::cli::Command launch_cmd{
    "launch", "run a composition: start, supervise and stop its processes on this machine",
    "  pbd launch [FILE] [--machine NAME] [--duration S] [--stop-timeout S]\n"
    "    FILE            composition (default: the embedded simulated lab, config/compositions/sim_lab.yaml)\n"
    "    --machine NAME  start only the processes of machine NAME (default: every process, on this host)\n"
    "    --duration S    stop everything after S seconds (default: until SIGINT/SIGTERM or all ended)\n"
    "    --stop-timeout S  SIGTERM -> SIGKILL delay per process at shutdown (default 5)",
    &run_launch};

const pbd::cli::Command container_cmd{
    "container", "run one process of a composition in this process (used by `pbd launch`)",
    "  pbd container FILE|--embedded --process NAME [--machine NAME]", &run_container};

int run_launch(const pbd::cli::Args& args) {
  pbd::launch::LaunchOptions o;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--machine") {
      auto v = pbd::cli::fw::value(launch_cmd, args, i, rc);
      if (!v) return rc;
      o.machine = *v;
    } else if (a == "--duration" || a == "--stop-timeout") {
      auto v = pbd::cli::fw::value(launch_cmd, args, i, rc);
      if (!v) return rc;
      double d = 0;
      if (!pbd::cli::fw::to_double(*v, d) || d <= 0) return pbd::cli::usage_error(launch_cmd, a + " needs seconds > 0, got " + *v);
      (a == "--duration" ? o.duration_s : o.stop_timeout_s) = d;
    } else if (a == "-h" || a == "--help") {
      std::cout << launch_cmd.usage << "\n";
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(launch_cmd, "unknown option " + a);
    } else if (o.file.empty()) {
      o.file = a;
    } else {
      return pbd::cli::usage_error(launch_cmd, "one FILE only");
    }
  }
  auto c = pbd::cli::fw::load(o.file);
  if (!c) return 1;
  // DDS-Security: every identity of this machine (its processes, its launcher) checked before anything
  // starts, each problem naming its file (docs/security.md).
  if (c->security.enabled) {
    const auto problems = pbd::security::check(*c, "", o.machine);
    for (const auto& p : problems) std::cerr << p.str() << "\n";
    if (!problems.empty()) {
      std::cerr << "pbd launch: " << problems.size() << " DDS-Security problem" << (problems.size() == 1 ? "" : "s")
                << " in keystore " << c->security.keystore << " (`pbd keys check " << o.file << "`): nothing started\n";
      return 1;
    }
  }
  try {
    return pbd::launch::run_launch(*c, o, std::cout);
  } catch (const pbd::ConfigError& e) {
    std::cerr << "pbd launch: " << e.what() << "\n";
    return 1;
  }
}

int run_container(const pbd::cli::Args& args) {
  std::string file, process, machine;
  bool embedded = false;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--process" || a == "--machine") {
      auto v = pbd::cli::fw::value(container_cmd, args, i, rc);
      if (!v) return rc;
      (a == "--process" ? process : machine) = *v;
    } else if (a == "--embedded") {
      embedded = true;
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(container_cmd, "unknown option " + a);
    } else {
      file = a;
    }
  }
  if (process.empty() || (file.empty() && !embedded)) return pbd::cli::usage_error(container_cmd, "FILE|--embedded and --process are required");
  // Block the stop signals before any thread exists (DDS threads inherit the mask); sigwait takes them.
  // SIGUSR1 is the host's own request to exit (on_component_error: exit, or recoveries exhausted).
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  sigaddset(&stop, SIGUSR1);
  sigaddset(&stop, SIGUSR2);   // a component asked the process to end (ctx().exit_process)
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);

  auto c = pbd::cli::fw::load(embedded ? std::string() : file);
  if (!c) return 1;
  if (!c->process(process)) {
    std::cerr << "pbd container: no process `" << process << "` in " << c->file << "\n";
    return 1;
  }
  if (c->process(process)->is_command()) {
    std::cerr << "pbd container: process `" << process << "` of " << c->file << " is a `command` process (`pbd launch` runs it)\n";
    return 1;
  }
  pbd::HostOptions opt;
  opt.machine = machine;
  opt.on_fatal = [](const std::string&) { ::kill(::getpid(), SIGUSR1); };
  static std::atomic<int> exit_code{0};
  opt.on_exit_request = [](int code, const std::string&) {
    exit_code.store(code);
    ::kill(::getpid(), SIGUSR2);
  };
  if (const char* r = std::getenv("PBD_RESTARTS")) opt.restarts = static_cast<uint32_t>(std::strtoul(r, nullptr, 10));
  try {
    pbd::ProcessHost host(*c, process, opt);
    auto report = host.configure_all();
    // Configured: the launcher may start the processes that depend on this one (PBD_READY_FD).
    if (const char* fd = std::getenv("PBD_READY_FD"); fd && report.ok) {
      const int ready_fd = std::atoi(fd);
      ssize_t n = ::write(ready_fd, "ready\n", 6);
      (void)n;
      ::close(ready_fd);
    }
    if (report.ok) report = host.activate_all();
    if (!report.ok) {
      std::cerr << "pbd container: process `" << process << "` did not start:\n" << report.str() << "\n";
      host.shutdown();
      return 1;
    }
    int sig = 0;
    sigwait(&stop, &sig);
    const uint64_t errors = host.error_count();
    host.shutdown();
    if (sig == SIGUSR1) {
      std::cerr << "pbd container: process `" << process << "` exits: a component failed for good (see above)\n";
      return 2;
    }
    if (errors > 0) {   // errors during the run make the launch fail at the end, recovered or not
      std::cerr << "pbd container: process `" << process << "`: " << errors
                << " component error(s) during the run (see above)\n";
      return 3;
    }
    if (sig == SIGUSR2) return exit_code.load();   // a component's exit_process(code)
  } catch (const pbd::ConfigError& e) {
    std::cerr << "pbd container: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace
