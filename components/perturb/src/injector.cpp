// pbd::perturb — the injector's core: executions, firing, restarts and the recovery figures.
#include "pbd/perturb/injector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace pbd::perturb {

namespace {
double dist(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
double secs(int64_t ns) { return static_cast<double>(ns) * 1e-9; }
int64_t nanos(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }
}  // namespace

Injector::Injector(Schedule schedule, InjectorOptions o) : schedule_(std::move(schedule)), o_(o) {}

double Injector::deviation(const Vec3& x) const {
  double best = std::numeric_limits<double>::infinity();
  for (const Vec3& d : demos_) best = std::min(best, dist(x, d));
  return best;
}

double Injector::progress() const {
  const double d0 = dist(start_, original_target_);
  if (!(d0 > 1e-9)) return 1.0;
  return 1.0 - dist(tcp_, original_target_) / d0;
}

void Injector::begin(int64_t now_ns) {
  active_ = true;
  ++n_;
  running_ = converged_ = ever_converged_ = error_ = ran_before_restart_ = restart_pending_ = false;
  jumped_ = false;
  run_start_ns_ = converged_ns_ = stop_ns_ = restart_ns_ = restart_due_ns_ = 0;
  max_dev_ = max_dev_base_ = 0;
  have_dev_ = false;
  path_.clear();
  due_ = schedule_.for_execution(n_ - 1);
  fired_.clear();
  stop_event_ = nullptr;
  wait_path_.clear();
  stops_ = restarts_ = 0;
  last_effect_end_ns_ = 0;
  min_sep_ = speed_at_min_ = ExecutionResult::kNaN;
  (void)now_ns;
}

void Injector::end(int64_t now_ns, bool stopped_after_converging) {
  if (!active_) return;
  active_ = false;
  ExecutionResult r;
  r.execution = n_ - 1;
  for (const Fired& f : fired_) r.scenario += (r.scenario.empty() ? "" : "+") + f.e->name;
  if (r.scenario.empty()) r.scenario = "baseline";
  for (const Event* e : due_) r.not_fired.push_back(e->name);
  r.converged = converged_;
  r.stable = converged_ && !error_;
  r.min_separation_m = min_sep_;
  r.speed_at_closest_mps = speed_at_min_;
  r.stops = stops_;
  r.restarts = restarts_;
  if (running_ && ever_converged_) r.time_to_converge_s = secs(converged_ns_ - run_start_ns_);
  int64_t from = restarts_ > 0 ? restart_ns_ : last_effect_end_ns_;
  if (!fired_.empty() && converged_ && converged_ns_ < from) {   // it lasted until convergence: from its onset
    from = fired_.back().at_ns;
    for (const Fired& f : fired_) from = std::min(from, f.at_ns);
    if (restarts_ > 0) from = restart_ns_;
  }
  if (!fired_.empty() && converged_ && converged_ns_ >= from) r.time_to_reconverge_s = secs(converged_ns_ - from);
  if (!baseline_.empty() && !path_.empty()) {
    double mx = 0;
    for (const Vec3& x : path_) {
      double best = std::numeric_limits<double>::infinity();
      for (const Vec3& b : baseline_) best = std::min(best, dist(x, b));
      mx = std::max(mx, best);
    }
    r.max_deviation_baseline_m = mx;
  }
  if (baseline_.empty() && fired_.empty() && due_.empty() && converged_ && !error_) baseline_ = path_;
  if (have_dev_ && !demos_.empty()) r.max_deviation_m = max_dev_;
  if (stopped_after_converging && have_tcp_ && have_target_) r.final_error_m = dist(tcp_, status_target_);

  // the verdict: every entry of this execution fired and the executor did what they expect
  std::string why;
  if (!r.not_fired.empty()) why = "not fired: " + r.not_fired.front();
  if (why.empty() && !r.converged) why = "did not converge";
  for (const Fired& f : fired_) {
    if (!why.empty()) break;
    if (f.e->expect == Expect::RideThrough) {
      if (stops_ > 0) why = "stopped (" + std::string(to_string(f.e->kind)) + " expected to be ridden through)";
      else if (f.e->max_deviation_m && !(r.max_deviation_m <= *f.e->max_deviation_m)) {
        char b[160];
        std::snprintf(b, sizeof b, "deviation %.1f mm above the bound %.1f mm", 1000 * r.max_deviation_m,
                      1000 * *f.e->max_deviation_m);
        why = b;
      }
    } else {
      if (stops_ == 0) why = "never stopped (expected: stop until started)";
      else if (ran_before_restart_) why = "ran again before it was started";
      else if (restarts_ == 0) why = "not restarted";
      else {
        // motion over the second half of the wait
        double moved = 0;
        const int64_t half = stop_ns_ + (restart_ns_ - stop_ns_) / 2;
        const Vec3* ref = nullptr;
        for (const auto& p : wait_path_) {
          if (p.first < half) continue;
          if (!ref) ref = &p.second;
          moved = std::max(moved, dist(*ref, p.second));
        }
        r.stopped_motion_m = moved;
        if (!ref) why = "no robot state while stopped";
        else if (moved > o_.still_tolerance_m) {
          char b[120];
          std::snprintf(b, sizeof b, "the arm moved %.2f mm while stopped", 1000 * moved);
          why = b;
        }
      }
    }
  }
  r.as_expected = why.empty();
  r.verdict = why.empty() ? "as expected" : why;
  results_.push_back(std::move(r));
  {
    Action a;
    a.type = Action::Type::EndExecution;
    a.execution = n_ - 1;
    pending_.push_back(a);
  }
  if (jumped_) {
    Action a;
    a.type = Action::Type::RestoreTarget;
    a.execution = n_ - 1;
    a.target = original_target_;
    pending_.push_back(a);
  }
  (void)now_ns;
}

void Injector::on_status(int64_t now_ns, ExecState s, const std::vector<double>& target) {
  if (target.size() >= 3) {
    status_target_ = {target[0], target[1], target[2]};
    have_target_ = true;
  }
  const ExecState prev = last_;
  last_ = s;
  if (s == ExecState::Checking && prev != ExecState::Checking) {
    if (active_ && restart_pending_ && restarts_ > 0) {
      restart_pending_ = false;   // the operator's restart: the same execution goes on
    } else {
      end(now_ns, false);
      begin(now_ns);
    }
    return;
  }
  if (!active_) return;
  switch (s) {
    case ExecState::Running:
    case ExecState::Held:
      if (!running_) {
        running_ = true;
        run_start_ns_ = now_ns;
        start_ = tcp_;
        original_target_ = status_target_;
      }
      if (stop_event_ && restarts_ == 0) ran_before_restart_ = true;
      converged_ = false;
      break;
    case ExecState::Converged:
      if (!converged_) converged_ns_ = now_ns;
      converged_ = ever_converged_ = true;
      break;
    case ExecState::Stale:
    case ExecState::Latched:
      if (prev != ExecState::Stale && prev != ExecState::Latched) {
        ++stops_;
        converged_ = false;
        if (!stop_event_) {
          for (const Fired& f : fired_)
            if (f.e->expect == Expect::StopUntilStarted) stop_event_ = f.e;
          if (stop_event_) {
            stop_ns_ = now_ns;
            restart_due_ns_ = now_ns + nanos(stop_event_->restart_after_s);
          }
        }
      }
      break;
    case ExecState::Error:
      error_ = true;
      converged_ = false;
      break;
    case ExecState::Idle:   // stopped by request (after converging, or given up): the execution is over
      if (prev != ExecState::Idle) end(now_ns, prev == ExecState::Converged || converged_);
      break;
    case ExecState::Checking:
      break;
  }
}

void Injector::on_separation(int64_t now_ns, double d) {
  (void)now_ns;
  if (!active_ || !running_ || std::isnan(d)) return;
  if (std::isnan(min_sep_) || d < min_sep_) {
    min_sep_ = d;
    speed_at_min_ = speed_;
  }
}

void Injector::on_tcp(int64_t now_ns, const Vec3& tcp) {
  if (have_tcp_ && now_ns > tcp_ns_) speed_ = dist(tcp, tcp_) / secs(now_ns - tcp_ns_);
  tcp_ns_ = now_ns;
  tcp_ = tcp;
  have_tcp_ = true;
  if (!active_ || !running_) return;
  if (!demos_.empty()) {
    max_dev_ = std::max(max_dev_, deviation(tcp));
    have_dev_ = true;
  }
  if (path_.size() < 100000) path_.push_back(tcp);
  if (stop_event_ && restarts_ == 0 && now_ns >= stop_ns_) wait_path_.emplace_back(now_ns, tcp);
}

std::vector<Action> Injector::tick(int64_t now_ns) {
  std::vector<Action> out;
  out.swap(pending_);
  if (!active_ || !running_) return out;
  const double t = secs(now_ns - run_start_ns_);
  const double p = progress();
  for (auto it = due_.begin(); it != due_.end();) {
    const Event* e = *it;
    const bool now = e->at_time_s ? t >= *e->at_time_s : (e->at_progress && p >= *e->at_progress);
    if (!now || converged_) {
      ++it;
      continue;
    }
    Action a;
    a.type = Action::Type::Fire;
    a.event = e;
    a.execution = n_ - 1;
    a.execution_time_s = t;
    a.progress = p;
    if (e->kind == Kind::TargetJump) {
      for (int i = 0; i < 3; ++i) a.target[i] = status_target_[i] + e->offset[i];
      jumped_ = true;
    }
    fired_.push_back({e, now_ns});
    last_effect_end_ns_ = std::max(last_effect_end_ns_, now_ns + nanos(e->duration_s));
    out.push_back(a);
    it = due_.erase(it);
  }
  if (stop_event_ && restarts_ == 0 && restart_due_ns_ > 0 && now_ns >= restart_due_ns_) {
    Action a;
    a.type = Action::Type::Restart;
    a.execution = n_ - 1;
    out.push_back(a);
    ++restarts_;
    restart_ns_ = now_ns;
    restart_pending_ = true;
  }
  return out;
}

const std::vector<ExecutionResult>& Injector::finish(int64_t now_ns) {
  end(now_ns, false);
  return results_;
}

namespace {
std::string num(const char* f, double v) {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

std::string results_markdown(const std::vector<ExecutionResult>& rs) {
  std::ostringstream o;
  o << "| execution | scenario | stayed stable | as expected | time to converge [s] | time to re-converge [s] | "
       "largest deviation from the demos [mm] | from the baseline path [mm] | final error [mm] | stops / restarts | min separation [m] | "
       "speed when closest [m/s] |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ExecutionResult& r : rs) {
    o << "| " << r.execution << " | " << r.scenario << " | " << (r.stable ? "yes" : "no") << " | "
      << (r.as_expected ? "yes" : "no: " + r.verdict) << " | " << num("%.2f", r.time_to_converge_s) << " | "
      << num("%.2f", r.time_to_reconverge_s) << " | " << num("%.1f", 1000 * r.max_deviation_m) << " | " << num("%.1f", 1000 * r.max_deviation_baseline_m) << " | "
      << num("%.3f", 1000 * r.final_error_m) << " | " << r.stops << " / " << r.restarts << " | "
      << (std::isinf(r.min_separation_m) ? std::string("nobody") : num("%.3f", r.min_separation_m)) << " | "
      << (std::isinf(r.min_separation_m) ? std::string("-") : num("%.3f", r.speed_at_closest_mps)) << " |\n";
  }
  return o.str();
}

std::string results_csv(const std::vector<ExecutionResult>& rs) {
  std::ostringstream o;
  o << "execution,scenario,converged,stable,as_expected,time_to_converge_s,time_to_reconverge_s,max_deviation_m,"
       "max_deviation_baseline_m,"
       "final_error_m,stopped_motion_m,stops,restarts,min_separation_m,speed_at_closest_mps,verdict\n";
  for (const ExecutionResult& r : rs) {
    o << r.execution << "," << r.scenario << "," << r.converged << "," << r.stable << "," << r.as_expected << ","
      << r.time_to_converge_s << "," << r.time_to_reconverge_s << "," << r.max_deviation_m << ","
      << r.max_deviation_baseline_m << "," << r.final_error_m << ","
      << r.stopped_motion_m << "," << r.stops << "," << r.restarts << "," << r.min_separation_m << ","
      << r.speed_at_closest_mps << "," << r.verdict << "\n";
  }
  return o.str();
}

}  // namespace pbd::perturb
