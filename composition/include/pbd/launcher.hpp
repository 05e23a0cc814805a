// pbd — the launcher: starts the processes of a composition that belong to one machine (all of them on
// one host), supervises them (restart policy with exponential backoff, prefixed logs), and stops them in
// reverse start order on SIGINT/SIGTERM (SIGTERM, then SIGKILL after a timeout).
//
// The supervision logic is the plain class Supervisor: it never forks, sleeps or reads the time itself,
// it is driven by a Spawner (fork/exec in the real launcher, a fake in tests) and a MonotonicClock.
#pragma once

#include <pbd/composition.hpp>

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace pbd::launch {

/// How a child ended.
struct ExitStatus {
  bool signaled = false;   ///< killed by a signal (then `code` is the signal number)
  int code = 0;            ///< exit code, or signal number when `signaled`
  bool success() const { return !signaled && code == 0; }   ///< exit code 0
  std::string str() const;                                  ///< "exit code 3", "signal 9 (Killed)"
};

/// Seconds on a monotonic clock (steady_clock in the launcher, a fake in tests).
class MonotonicClock {
public:
  virtual ~MonotonicClock() = default;
  virtual double now_s() const = 0;   ///< monotonic time [s]
};

/// Starts and signals the supervised processes (fork/exec in the launcher, a fake in tests).
class Spawner {
public:
  virtual ~Spawner() = default;
  /// Starts process `index` (its `restarts`-th restart); returns its pid (> 0) or -1 when it cannot start
  /// (`error` says why).
  virtual int spawn(size_t index, int restarts, std::string& error) = 0;
  /// Sends SIGTERM (kill = false) or SIGKILL (kill = true) to the process (and its process group).
  virtual void signal(int pid, bool kill) = 0;
};

/// One process under supervision.
struct SupervisedProcess {
  std::string name;            ///< process name (log prefix)
  RestartPolicy restart;       ///< what to do when it exits
  bool auxiliary = false;      ///< a helper (discovery server): it alone does not keep the launch alive
  std::vector<size_t> depends_on;   ///< indices of processes that must be ready before this one starts
  bool wait_ready = false;     ///< ready only when on_ready() says so (else as soon as it is started)
  double ready_timeout_s = 30; ///< wait_ready: not ready this long after a start → the launch fails [s]
  bool ends_launch = false;    ///< `ends_launch: true`: its ending for good stops the launch (launch_code())
};

/// Why and how a launch was ended by an `ends_launch` process (here, or on another machine).
struct LaunchEnd {
  std::string process;         ///< the process that ended
  std::string machine;         ///< its machine (empty: here)
  int code = 0;                ///< its exit code; 128 + signal number when killed by a signal
  std::string how;             ///< "exit code 0", "signal 9 (Killed)"
};

enum class ProcState {
  Pending,    ///< not started yet
  Running,    ///< started, has a pid
  Backoff,    ///< exited, restart scheduled at `restart_at_s`
  Stopping,   ///< SIGTERM sent during shutdown, SIGKILL at `kill_at_s`
  Exited,     ///< ended and will not be restarted (cleanly, or cancelled by shutdown)
  Failed      ///< ended badly and will not be restarted (policy never, gave up, or killed at shutdown)
};
const char* to_string(ProcState s);

/// The supervision state of one process.
struct ProcessStatus {
  std::string name;              ///< process name
  ProcState state = ProcState::Pending;   ///< current state
  int pid = 0;                   ///< current (or last) pid, 0 if never started
  int restarts = 0;              ///< restarts so far (all time)
  std::vector<double> restart_times;   ///< when restarts were scheduled, inside the current window [s]
  double restart_at_s = 0;       ///< Backoff: when the restart is due [s]
  double kill_at_s = 0;          ///< Stopping: when SIGKILL is sent [s]
  bool killed = false;           ///< Stopping: SIGKILL already sent
  ExitStatus last_exit;          ///< how the last run ended
  std::string failure;           ///< Failed: why
  bool ready = false;            ///< its dependents may start (reset when it ends)
  double ready_deadline_s = 0;   ///< Running and not ready: when the wait for readiness fails [s]
};

/// The restart and shutdown state machine.
class Supervisor {
public:
  /// `stop_timeout_s`: time between SIGTERM and SIGKILL at shutdown, per process.
  Supervisor(std::vector<SupervisedProcess> processes, Spawner& spawner, const MonotonicClock& clock,
             double stop_timeout_s = 5.0);

  /// Starts every process whose dependencies are ready, in order; the others when they become ready.
  void start();
  /// Process `index` is ready (its components are configured, its port accepts, its topic has a writer):
  /// the processes waiting for it start. Ignored unless it is running and not ready yet.
  void on_ready(size_t index);
  /// Index order in which processes were first started (the reverse is the shutdown order).
  const std::vector<size_t>& started_order() const { return start_order_; }
  /// A child ended (from waitpid). Unknown pids are ignored.
  void on_exit(int pid, const ExitStatus& status);
  /// Stops everything: cancels pending restarts, then SIGTERMs running processes one by one in reverse
  /// start order (the next one when the previous has exited or been SIGKILLed).
  void shutdown(const std::string& why);
  /// An `ends_launch` process of another machine ended (its launcher said so on `system/launch`): stops
  /// everything here as shutdown() does; exit_code() is then that process's code. Ignored while shutting down.
  void end_launch(const LaunchEnd& end);
  /// Set when an `ends_launch` process (here or remote) ended the launch: which one, with which code.
  const std::optional<LaunchEnd>& ended_by() const { return ended_by_; }
  /// Called once, at the moment an `ends_launch` process of THIS launcher ends for good (before the others
  /// are stopped): the launcher tells the other machines.
  std::function<void(const LaunchEnd&)> on_launch_end;
  /// Acts on due deadlines (restarts, SIGKILLs, next shutdown step). Returns the seconds until the next
  /// deadline, or a negative value when nothing is scheduled.
  double poll();

  bool finished() const;          ///< every process has ended and none will be restarted
  bool shutting_down() const { return shutting_down_; }   ///< shutdown() was called (or everything ended)
  bool failed() const;            ///< some process is Failed
  /// The launch's exit code: the code of the `ends_launch` process that ended it when non-zero; otherwise
  /// 1 when a process failed (also while stopping), else 0.
  int exit_code() const;
  const std::vector<ProcessStatus>& status() const { return status_; }   ///< one per process, in order
  /// Restart delay after `n` restarts in the window: backoff_initial_s * 2^n, at most backoff_max_s.
  static double backoff_s(const RestartPolicy& p, size_t n);

  /// Called with one line per event ("restarting `x` in 0.4 s (restart 2 of 5 within 60 s)").
  std::function<void(const std::string&)> on_event;
  /// Called after each (re)start of a process: index, pid.
  std::function<void(size_t, int)> on_started;

private:
  void launch(size_t i);
  void start_waiting();              // launches the pending processes whose dependencies are ready
  void became_ready(size_t i);
  bool deps_ready(size_t i) const;
  void ended(size_t i, const ExitStatus& st, const std::string& what);
  void advance_shutdown();
  void event(const std::string& s) {
    if (on_event) on_event(s);
  }

  std::vector<SupervisedProcess> procs_;
  std::vector<ProcessStatus> status_;
  std::vector<size_t> start_order_;   // indices by first start
  Spawner& spawner_;
  const MonotonicClock& clock_;
  double stop_timeout_s_;
  bool shutting_down_ = false;
  bool started_ = false;
  bool ready_failed_ = false;        // some process was not ready in time
  std::optional<LaunchEnd> ended_by_;   // the `ends_launch` process that ended the launch
};

/// Options of `pbd launch`.
struct LaunchOptions {
  std::string file;               ///< composition file given on the command line; empty: the embedded default
  std::string machine;            ///< run only this machine's processes; empty: every process
  double duration_s = 0;          ///< stop after this long [s]; 0: until SIGINT/SIGTERM or all ended
  double stop_timeout_s = 5.0;    ///< SIGTERM → SIGKILL delay at shutdown [s]
  std::string self_exe;           ///< program to exec for containers; empty: /proc/self/exe
  std::string fastdds = "fastdds";   ///< the fastdds CLI (discovery server), looked up in PATH
};

/// Runs a validated composition: starts the processes of `options.machine` (and the discovery server
/// when it runs here), prints where each component runs, supervises, shuts down on SIGINT/SIGTERM or
/// after the duration. Returns the exit code (0: no process failed). Messages go to `out`.
int run_launch(const Composition& c, const LaunchOptions& options, std::ostream& out);

/// Command line of the container of process `process` ({exe, "container", FILE|--embedded, "--process", NAME}).
std::vector<std::string> container_command(const std::string& exe, const std::string& file, const std::string& process);

}  // namespace pbd::launch
