// pbd — the supervisor state machine (no fork, no sleep, no clock of its own: see launcher.hpp).
#include <pbd/launcher.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace pbd::launch {

std::string ExitStatus::str() const {
  if (signaled) {
    const char* d = strsignal(code);
    return "signal " + std::to_string(code) + (d ? std::string(" (") + d + ")" : std::string());
  }
  return "exit code " + std::to_string(code);
}

const char* to_string(ProcState s) {
  switch (s) {
    case ProcState::Pending: return "pending";
    case ProcState::Running: return "running";
    case ProcState::Backoff: return "backoff";
    case ProcState::Stopping: return "stopping";
    case ProcState::Exited: return "exited";
    case ProcState::Failed: return "failed";
  }
  return "?";
}

static std::string secs(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g s", s);
  return b;
}

Supervisor::Supervisor(std::vector<SupervisedProcess> processes, Spawner& spawner, const MonotonicClock& clock,
                       double stop_timeout_s)
    : procs_(std::move(processes)), spawner_(spawner), clock_(clock), stop_timeout_s_(stop_timeout_s) {
  for (const auto& p : procs_) {
    ProcessStatus s;
    s.name = p.name;
    status_.push_back(s);
  }
}

double Supervisor::backoff_s(const RestartPolicy& p, size_t n) {
  const double d = p.backoff_initial_s * std::pow(2.0, static_cast<double>(std::min<size_t>(n, 60)));
  return std::min(d, p.backoff_max_s);
}

void Supervisor::start() {
  started_ = true;
  for (size_t i = 0; i < procs_.size(); ++i) {
    if (status_[i].state == ProcState::Pending && !deps_ready(i)) {
      std::string names;
      for (size_t d : procs_[i].depends_on) {
        if (!status_[d].ready) names += (names.empty() ? "`" : ", `") + procs_[d].name + "`";
      }
      event("`" + procs_[i].name + "` waits until " + names + " ready");
    }
  }
  start_waiting();
}

bool Supervisor::deps_ready(size_t i) const {
  for (size_t d : procs_[i].depends_on) {
    if (d >= status_.size() || !status_[d].ready) return false;
  }
  return true;
}

void Supervisor::start_waiting() {
  // Launching one may make it ready at once (no readiness check), which may unblock earlier ones.
  for (bool progress = true; progress && !shutting_down_;) {
    progress = false;
    for (size_t i = 0; i < procs_.size() && !shutting_down_; ++i) {
      if (status_[i].state == ProcState::Pending && status_[i].pid == 0 && deps_ready(i)) {
        launch(i);
        progress = true;
      }
    }
  }
}

void Supervisor::on_ready(size_t i) {
  if (i >= status_.size() || status_[i].state != ProcState::Running || status_[i].ready) return;
  became_ready(i);
}

void Supervisor::became_ready(size_t i) {
  status_[i].ready = true;
  if (procs_[i].wait_ready) event("process `" + procs_[i].name + "` is ready");
  if (started_) start_waiting();
}

void Supervisor::launch(size_t i) {
  ProcessStatus& s = status_[i];
  if (std::find(start_order_.begin(), start_order_.end(), i) == start_order_.end()) {
    start_order_.push_back(i);
  }
  std::string err;
  const int pid = spawner_.spawn(i, s.restarts, err);
  if (pid <= 0) {
    s.pid = 0;
    ended(i, ExitStatus{false, 127}, "could not be started: " + err);
    return;
  }
  s.pid = pid;
  s.state = ProcState::Running;
  s.ready = false;
  s.ready_deadline_s = clock_.now_s() + procs_[i].ready_timeout_s;
  if (on_started) on_started(i, pid);
  if (!procs_[i].wait_ready) became_ready(i);
}

void Supervisor::ended(size_t i, const ExitStatus& st, const std::string& what) {
  ProcessStatus& s = status_[i];
  const RestartPolicy& p = procs_[i].restart;
  s.last_exit = st;
  s.ready = false;   // a restarted process must become ready again (its running dependents are left alone)
  const double now = clock_.now_s();
  bool restart = false;
  switch (p.when) {
    case RestartPolicy::When::Never: restart = false; break;
    case RestartPolicy::When::OnFailure: restart = !st.success(); break;
    case RestartPolicy::When::Always: restart = true; break;
  }
  if (!restart) {
    if (st.success()) {
      s.state = ProcState::Exited;
      event("process `" + s.name + "` " + what);
    } else {
      s.state = ProcState::Failed;
      s.failure = what + " (restart: " + to_string(p.when) + ")";
      event("process `" + s.name + "` failed: " + s.failure);
    }
  } else {
    // Count the restarts inside the sliding window; give up at max_restarts.
    auto& t = s.restart_times;
    t.erase(std::remove_if(t.begin(), t.end(), [&](double x) { return x <= now - p.window_s; }), t.end());
    if (static_cast<int>(t.size()) >= p.max_restarts) {
      s.state = ProcState::Failed;
      s.failure = what + "; gave up after " + std::to_string(t.size()) + " restarts within " + secs(p.window_s);
      event("process `" + s.name + "` failed: " + s.failure);
    } else {
      const double delay = backoff_s(p, t.size());
      t.push_back(now);
      s.state = ProcState::Backoff;
      s.restart_at_s = now + delay;
      event("process `" + s.name + "` " + what + "; restarting in " + secs(delay) + " (restart " +
            std::to_string(t.size()) + " of at most " + std::to_string(p.max_restarts) + " within " +
            secs(p.window_s) + ")");
    }
  }
  // `ends_launch`: its ending for good ends the launch, with its exit code.
  if (!shutting_down_ && procs_[i].ends_launch && (s.state == ProcState::Failed || s.state == ProcState::Exited)) {
    LaunchEnd end;
    end.process = s.name;
    end.code = st.signaled ? 128 + st.code : st.code;
    end.how = st.str();
    ended_by_ = end;
    if (on_launch_end) on_launch_end(end);
    shutdown("`" + s.name + "` ended (" + end.how + ") and ends the launch (ends_launch: true)");
    return;
  }
  // A process that will not run again leaves its waiting dependents without a start: stop everything.
  if (!shutting_down_ && (s.state == ProcState::Failed || s.state == ProcState::Exited)) {
    for (size_t k = 0; k < procs_.size(); ++k) {
      const auto& deps = procs_[k].depends_on;
      if (status_[k].state == ProcState::Pending && status_[k].pid == 0 &&
          std::find(deps.begin(), deps.end(), i) != deps.end()) {
        if (s.state == ProcState::Exited) {
          s.state = ProcState::Failed;
          s.failure = what + " before it was ready, and `" + procs_[k].name + "` depends on it";
        }
        shutdown("`" + procs_[k].name + "` cannot start: `" + s.name + "` " +
                 (s.state == ProcState::Failed ? "failed" : "ended"));
        return;
      }
    }
  }
  // When every main process has ended, stop the helpers too.
  if (!shutting_down_) {
    bool all_main_ended = true;
    bool any_main = false;
    for (size_t k = 0; k < procs_.size(); ++k) {
      if (procs_[k].auxiliary) continue;
      any_main = true;
      if (status_[k].state != ProcState::Exited && status_[k].state != ProcState::Failed) all_main_ended = false;
    }
    if (any_main && all_main_ended) shutdown("every process has ended");
  }
}

void Supervisor::on_exit(int pid, const ExitStatus& st) {
  for (size_t i = 0; i < status_.size(); ++i) {
    ProcessStatus& s = status_[i];
    if (s.pid != pid || (s.state != ProcState::Running && s.state != ProcState::Stopping)) continue;
    if (s.state == ProcState::Stopping || shutting_down_) {
      s.last_exit = st;
      const bool clean = st.success() || (st.signaled && !s.killed && (st.code == 15 || st.code == 2));
      if (s.killed) {
        s.state = ProcState::Failed;
        s.failure = "did not stop within " + secs(stop_timeout_s_) + " of SIGTERM; killed";
        event("process `" + s.name + "` " + s.failure);
      } else if (!clean) {
        s.state = ProcState::Failed;
        s.failure = "ended with " + st.str() + " while stopping";
        event("process `" + s.name + "` failed: " + s.failure);
      } else {
        s.state = ProcState::Exited;
        event("process `" + s.name + "` stopped");
      }
      advance_shutdown();
    } else {
      ended(i, st, "ended with " + st.str());
    }
    return;
  }
}

void Supervisor::shutdown(const std::string& why) {
  if (shutting_down_) return;
  shutting_down_ = true;
  event("shutting down: " + why);
  for (auto& s : status_) {
    if (s.state == ProcState::Pending || s.state == ProcState::Backoff) {
      s.state = ProcState::Exited;   // a pending restart is cancelled, not a failure
    }
  }
  advance_shutdown();
}

void Supervisor::end_launch(const LaunchEnd& end) {
  if (shutting_down_) return;
  ended_by_ = end;
  shutdown("`" + end.process + "`" + (end.machine.empty() ? std::string() : " on machine `" + end.machine + "`") +
           " ended (" + end.how + ") and ends the launch (ends_launch: true)");
}

int Supervisor::exit_code() const {
  if (ended_by_ && ended_by_->code != 0) return ended_by_->code;
  return failed() ? 1 : 0;
}

void Supervisor::advance_shutdown() {
  if (!shutting_down_) return;
  for (const auto& s : status_) {
    if (s.state == ProcState::Stopping) return;   // one at a time
  }
  for (auto it = start_order_.rbegin(); it != start_order_.rend(); ++it) {
    ProcessStatus& s = status_[*it];
    if (s.state == ProcState::Running) {
      s.state = ProcState::Stopping;
      s.kill_at_s = clock_.now_s() + stop_timeout_s_;
      s.killed = false;
      event("stopping `" + s.name + "` (pid " + std::to_string(s.pid) + ")");
      spawner_.signal(s.pid, false);
      return;
    }
  }
}

double Supervisor::poll() {
  const double now = clock_.now_s();
  double next = -1;
  auto consider = [&](double t) {
    const double d = std::max(0.0, t - now);
    if (next < 0 || d < next) next = d;
  };
  for (size_t i = 0; i < status_.size(); ++i) {
    ProcessStatus& s = status_[i];
    if (s.state == ProcState::Backoff && !shutting_down_) {
      if (s.restart_at_s <= now) {
        ++s.restarts;
        event("restarting `" + s.name + "` (restart " + std::to_string(s.restarts) + ")");
        launch(i);
        if (s.state == ProcState::Backoff) consider(s.restart_at_s);
      } else {
        consider(s.restart_at_s);
      }
    } else if (s.state == ProcState::Running && !s.ready && procs_[i].wait_ready && !shutting_down_) {
      if (s.ready_deadline_s <= now) {
        ready_failed_ = true;
        s.failure = "not ready within " + secs(procs_[i].ready_timeout_s) + " of its start";
        event("process `" + s.name + "` " + s.failure);
        shutdown("`" + s.name + "` was not ready in time");
        return 0;
      }
      consider(s.ready_deadline_s);
    } else if (s.state == ProcState::Stopping && !s.killed) {
      if (s.kill_at_s <= now) {
        event("`" + s.name + "` still running " + secs(stop_timeout_s_) + " after SIGTERM: SIGKILL");
        s.killed = true;
        spawner_.signal(s.pid, true);
      } else {
        consider(s.kill_at_s);
      }
    }
  }
  return next;
}

bool Supervisor::finished() const {
  for (const auto& s : status_) {
    if (s.state != ProcState::Exited && s.state != ProcState::Failed) return false;
  }
  return true;
}

bool Supervisor::failed() const {
  if (ready_failed_) return true;
  for (const auto& s : status_) {
    if (s.state == ProcState::Failed) return true;
  }
  return false;
}

}  // namespace pbd::launch
