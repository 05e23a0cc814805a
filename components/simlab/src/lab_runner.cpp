// The `lab_runner` component: the run phase of the simulated lab, and its report.
// Once a model is on models/ds (and the demonstrations on demos/raw), it moves the arm to each of several new start
// poses (robot/control START + MOVE_JOINTS to the joints of start = first demo's start + offset, holding the
// demonstrated orientation; the joints come from damped-least-squares IK from the current configuration), starts the
// executor (executor/control EXECUTOR_START) and records the TCP path until executor/status says CONVERGED (or a
// failure / timeout). Then it writes the report: per start the time to converge, the final error and the deviation
// from the demonstrations (mean and max distance of the executed path to the nearest demonstrated sample), as a
// Markdown table in <report_dir>/report.md and the log, and a PNG plot (demonstrations, streamlines, executed
// paths; pbd::seds plot.hpp) in <report_dir>/sim_lab.png. `exit_when_done`: then its process ends (ctx().exit_process)
// with exit code 0 when every execution converged, 1 otherwise; in sim_lab.yaml that process has `ends_launch: true`,
// so `pbd launch` stops the rest of the lab (on every machine) and exits with that code.
//
// A joint-space model (d = 6, frame "joints": the executor's `space: joint`) runs the same way; its final error is
// reported in joint terms (‖q − q*‖ [rad], the executor's own convergence measure) next to the TCP error (‖TCP −
// FK(q*)‖ [m]), and the plot shows the demonstrations and executed paths in the two joints that move most.
//
// All waiting is on the process clock (the simulator's, in lockstep): the result does not depend on the load.
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Robot.h>
#include <pbd/seds/plot.hpp>
#include <pbd/topic_traits.hpp>
#include <pbd/ur/kinematics.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

namespace pbd::simlab {

namespace {
using V3 = std::array<double, 3>;
double dist(const V3& a, const V3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

/// One execution of the report.
struct RunResult {
  V3 start{};
  bool converged = false;
  double time_to_converge_s = 0;     // from EXECUTOR_START to CONVERGED (check included) [s]
  double final_error_m = 0;          // ‖TCP − target‖ when converged [m] (joint model: target = FK(q*))
  double final_joint_error_rad = std::numeric_limits<double>::quiet_NaN();   // joint model: ‖q − q*‖ [rad]
  double mean_deviation_m = 0;       // mean distance of the path to the nearest demonstrated sample [m]
  double max_deviation_m = 0;
  std::string outcome;               // "converged", or what went wrong
  std::vector<V3> path;
  std::vector<std::array<double, 6>> joint_path;   // q along the execution [rad]
};

struct LabRunnerParams {
  std::string robot_id = "ur10";
  std::string arm = "ur10";
  std::string model_name;
  std::vector<double> start_offsets{0.05, -0.04, 0.0, -0.04, 0.05, 0.03, 0.08, 0.06, -0.03, -0.06, -0.05, 0.04};
  double move_timeout_s = 20.0;
  double run_timeout_s = 40.0;
  double settle_s = 0.3;
  std::string report_dir;
  bool exit_when_done = false;
  bool hold_last = false;
  double wait_for_restart_s = 0;
};

class LabRunner : public pbd::ComponentWith<LabRunnerParams> {
public:
  static void declare(pbd::Declare<LabRunner>& d) {
    d.type("lab_runner", "Simulated lab: runs the learned motion from several new start poses (MOVE_JOINTS, then "
                         "EXECUTOR_START) and writes the report (table per start, PNG plot)")
        .param("robot_id", &Params::robot_id, "robot moved")
        .choice("arm", &Params::arm, {"ur10", "ur10e"}, "kinematics of the start poses' joints")
        .param("model_name", &Params::model_name, "model to run (empty: the first on models/ds)")
        .param("start_offsets", &Params::start_offsets, "m", -1.0, 1.0,
               "new starts relative to the first demonstration's start, 3 values (x, y, z) per start")
        .param("move_timeout_s", &Params::move_timeout_s, "s", 1.0, 600.0, "reaching a start pose may take this long")
        .param("run_timeout_s", &Params::run_timeout_s, "s", 1.0, 600.0, "one execution may take this long")
        .param("settle_s", &Params::settle_s, "s", 0.0, 10.0, "after CONVERGED, the final error is measured this much later")
        .param("report_dir", &Params::report_dir, "report.md, report.csv and sim_lab.png go here (empty: log only)")
        .param("wait_for_restart_s", &Params::wait_for_restart_s, "s", 0.0, 600.0,
               "a stopped execution (stale input, latched) waits this long for an operator's restart (a perturbation "
               "schedule) before it counts as failed; 0: it fails at once")
        .param("hold_last", &Params::hold_last, "leave the executor holding the target after the last start (benchmarks)")
        .param("exit_when_done", &Params::exit_when_done,
               "when the report is written, end this process: exit code 0 if every execution converged, else 1")
        .read("state", &LabRunner::state_in_, "robot/state", pbd::QosSpec::state_stream(), "the arm's state")
        .read("model", &LabRunner::model_in_, "models/ds", pbd::QosSpec::latched(), "the learned model")
        .read("demos", &LabRunner::demos_in_, "demos/raw", pbd::QosSpec::latched(), "the demonstrations")
        .read("status", &LabRunner::status_in_, "executor/status", pbd::QosSpec::event(), "the executor's status")
        .write("control", &LabRunner::control_out_, "robot/control", pbd::QosSpec::event(), "START, MOVE_JOINTS")
        .write("executor", &LabRunner::exec_out_, "executor/control", pbd::QosSpec::event(), "EXECUTOR_START / STOP");
  }

  /// The results so far (tests); thread-safe copy.
  std::vector<RunResult> results() const {
    std::lock_guard<std::mutex> l(mu_);
    return results_;
  }
  bool finished() const {
    std::lock_guard<std::mutex> l(mu_);
    return finished_;
  }
  std::string report() const {
    std::lock_guard<std::mutex> l(mu_);
    return report_;
  }

  void on_configure() override {
    if (params().start_offsets.empty() || params().start_offsets.size() % 3 != 0)
      throw std::invalid_argument("start_offsets needs 3 values (x, y, z) per start, got " +
                                  std::to_string(params().start_offsets.size()));
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      state_ = s;
      have_state_ = true;
      if (phase_ == Phase::Run) {
        const auto& p = s.tcp_pose().position();
        current_.path.push_back({p.x(), p.y(), p.z()});
        std::array<double, 6> q{};
        for (int i = 0; i < 6; ++i) q[i] = s.q()[i];
        current_.joint_path.push_back(q);
      }
    });
    model_in_.on_sample([this](const pbd::msg::DsModel& m, const pbd::SampleInfo&) {
      if (!params().model_name.empty() && m.name() != params().model_name) return;
      if (have_model_) return;   // the first model is the lab's
      try {
        model_ = pbd::lab::from_msg(m);
        have_model_ = true;
        model_wall_ = std::chrono::steady_clock::now();
        model_sim_ = now();
        log().info("model " + m.name() + " received (K = " + std::to_string(m.k()) + ")");
      } catch (const std::exception& e) {
        log().warn(std::string("model refused: ") + e.what());
      }
    });
    demos_in_.on_sample([this](const pbd::msg::Demonstration& m, const pbd::SampleInfo&) {
      if (m.dim() != 3 || m.length() == 0) {
        demos_.erase(m.index());
        return;
      }
      demos_[m.index()] = m;
      last_demo_wall_ = std::chrono::steady_clock::now();
      last_demo_sim_ = now();
    });
    status_in_.on_sample([this](const pbd::msg::ExecutorStatus& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      status_ = s;
      status_seen_ = true;
      status_stamp_ = clock().now_s();
    });
  }

  void on_activate() override {
    phase_ = Phase::WaitModel;
    timer_ = ctx().loop(std::chrono::milliseconds(8), [this] { tick(); });
  }
  void on_deactivate() override { ctx().cancel(timer_); }

private:
  enum class Phase { WaitModel, Move, Settle, Run, Final, Done };

  double now() const { return clock().now_s(); }
  bool joint_model() const { return model_.model.d == 6; }
  const pbd::ur::Arm& arm() const {
    return pbd::ur::arm(params().arm == "ur10e" ? pbd::ur::Model::UR10e : pbd::ur::Model::UR10);
  }
  V3 tcp() const {
    const auto& p = state_.tcp_pose().position();
    return {p.x(), p.y(), p.z()};
  }
  void enter(Phase p) {
    phase_ = p;
    t0_ = now();
  }

  void tick() {
    if (!have_state_) return;
    const Params& p = params();
    const double t = now() - t0_;
    switch (phase_) {
      case Phase::WaitModel:
        if (have_model_ && !demos_.empty() && !state_.freedrive()) {
          const auto& d0 = demos_.begin()->second;
          first_start_ = {d0.positions()[0], d0.positions()[1], d0.positions()[2]};
          if (d0.orientations().size() >= 3) {
            hold_ = {d0.orientations()[0], d0.orientations()[1], d0.orientations()[2]};
          } else {
            const auto& r = state_.tcp_pose().rotation();
            hold_ = {r.x(), r.y(), r.z()};
          }
          log().info("running the model from " + std::to_string(p.start_offsets.size() / 3) + " new start poses");
          next_start();
        }
        return;
      case Phase::Move: {
        double e = 0, qd = 0;
        for (int i = 0; i < 6; ++i) {
          e = std::max(e, std::abs(state_.q()[i] - q_goal_[i]));
          qd = std::max(qd, std::abs(state_.qd()[i]));
        }
        if (e < 2e-3 && qd < 1e-3) {
          enter(Phase::Settle);
        } else if (t > 2.0 && qd < 1e-6 && e > 2e-3 && resent_ < 3) {   // the move did not start: ask again
          ++resent_;
          robot(pbd::msg::ROBOT_START);
          move_joints();
        } else if (t > p.move_timeout_s) {
          finish_run("start pose not reached within " + fmt("%.0f", p.move_timeout_s) + " s");
        }
        return;
      }
      case Phase::Settle:
        if (t >= 0.2) {
          current_.path.clear();
          current_.joint_path.clear();
          executor(pbd::msg::EXECUTOR_START);
          status_seen_ = false;
          stopped_since_ = -1;
          run_start_ = now();
          enter(Phase::Run);
        }
        return;
      case Phase::Run: {
        if (status_seen_ && status_stamp_ >= run_start_) {
          if (status_.state() == pbd::msg::EXECUTOR_CONVERGED) {
            current_.converged = true;
            current_.time_to_converge_s = now() - run_start_;
            enter(Phase::Final);   // the final error is measured once the commanded ramp-down has settled
            return;
          }
          const bool stopped = status_.state() == pbd::msg::EXECUTOR_LATCHED || status_.state() == pbd::msg::EXECUTOR_STALE_INPUT;
          if (!stopped) stopped_since_ = -1;
          if (stopped && p.wait_for_restart_s > 0) {   // an operator (the perturbation injector) may start it again
            if (stopped_since_ < 0) stopped_since_ = now();
            if (now() - stopped_since_ > p.wait_for_restart_s) finish_run("executor: " + status_.reason() + " (not restarted)");
            return;
          }
          if (status_.state() == pbd::msg::EXECUTOR_LATCHED || status_.state() == pbd::msg::EXECUTOR_ERROR ||
              status_.state() == pbd::msg::EXECUTOR_STALE_INPUT ||
              (status_.state() == pbd::msg::EXECUTOR_IDLE && t > 0.5 && !status_.reason().empty() &&
               status_.reason().find("not started") == std::string::npos && status_.reason().find("stopped by request") == std::string::npos)) {
            finish_run("executor: " + status_.reason());
            return;
          }
        }
        if (t > p.run_timeout_s) finish_run("not converged within " + fmt("%.0f", p.run_timeout_s) + " s");
        return;
      }
      case Phase::Final: {
        // The final error is measured on a state taken settle_s after CONVERGED, not merely the latest state
        // received by then: across machines robot/state may arrive later than the clock's ticks (both stamps are
        // on the same clock), and the error of a state from the approach would be reported as the final one.
        const double state_t = static_cast<double>(state_.stamp_ns()) * 1e-9;
        const bool settled_state = state_t >= t0_ + params().settle_s;
        if (t >= params().settle_s && !settled_state && t >= params().settle_s + 5.0) {
          log().warn("no robot/state stamped after the settle time within 5 s: the final error is from the state of " +
                     fmt("%.3f", state_t - t0_) + " s after CONVERGED");
        }
        if (t >= params().settle_s && (settled_state || t >= params().settle_s + 5.0)) {
          const auto& tg = status_.target();
          if (joint_model() && tg.size() == 6) {   // q* → the TCP target by forward kinematics
            pbd::ur::Vec6 qt;
            double e2 = 0;
            for (int i = 0; i < 6; ++i) {
              qt[i] = tg[i];
              e2 += (state_.q()[i] - tg[i]) * (state_.q()[i] - tg[i]);
            }
            const pbd::ur::Vec6 x = pbd::ur::forward_pose(arm(), qt);
            current_.final_joint_error_rad = std::sqrt(e2);
            current_.final_error_m = dist(tcp(), {x[0], x[1], x[2]});
          } else {
            const V3 target{tg.size() >= 3 ? tg[0] : 0, tg.size() >= 3 ? tg[1] : 0, tg.size() >= 3 ? tg[2] : 0};
            current_.final_error_m = dist(tcp(), target);
          }
          finish_run("converged");
        }
        return;
      }
      case Phase::Done:
        return;
    }
  }

  void next_start() {
    const Params& p = params();
    const size_t j = results_size();
    if (j >= p.start_offsets.size() / 3) {
      write_report();
      enter(Phase::Done);
      return;
    }
    current_ = RunResult{};
    for (int i = 0; i < 3; ++i) current_.start[i] = first_start_[i] + p.start_offsets[3 * j + i];
    // joints of the start pose: damped least squares from the current configuration (no IK branch change)
    const pbd::ur::Arm& arm = this->arm();
    pbd::ur::Vec6 q;
    for (int i = 0; i < 6; ++i) q[i] = state_.q()[i];
    for (int it = 0; it < 200; ++it) {
      const pbd::ur::Vec6 x = pbd::ur::forward_pose(arm, q);
      const pbd::ur::Vec3 e = pbd::ur::matrix_to_rotvec(pbd::ur::multiply(
          pbd::ur::rotvec_to_matrix(hold_), pbd::ur::transpose(pbd::ur::rotvec_to_matrix({x[3], x[4], x[5]}))));
      pbd::ur::Vec6 tw{current_.start[0] - x[0], current_.start[1] - x[1], current_.start[2] - x[2], e[0], e[1], e[2]};
      const pbd::ur::Vec6 dq = pbd::ur::solve_dls(pbd::ur::jacobian(arm, q), tw).qd;
      for (int i = 0; i < 6; ++i) q[i] += 0.5 * dq[i];
    }
    q_goal_ = q;
    executor(pbd::msg::EXECUTOR_STOP);
    robot(pbd::msg::ROBOT_START);
    move_joints();
    resent_ = 0;
    enter(Phase::Move);
  }

  void finish_run(const std::string& outcome) {
    current_.outcome = outcome;
    // deviation from the demonstrations: distance of each executed sample to the nearest demonstrated one
    double sum = 0, mx = 0;
    for (const V3& x : current_.path) {
      double best = 1e300;
      for (const auto& kv : demos_) {
        const auto& pos = kv.second.positions();
        for (size_t i = 0; i + 2 < pos.size(); i += 3) best = std::min(best, dist(x, {pos[i], pos[i + 1], pos[i + 2]}));
      }
      sum += best;
      mx = std::max(mx, best);
    }
    if (!current_.path.empty()) {
      current_.mean_deviation_m = sum / current_.path.size();
      current_.max_deviation_m = mx;
    }
    log().info("start " + std::to_string(results_size()) + ": " + outcome +
               (current_.converged ? " in " + fmt("%.2f", current_.time_to_converge_s) + " s, final error " +
                                         fmt("%.3f", 1000 * current_.final_error_m) + " mm" +
                                         (joint_model() ? " (" + fmt("%.2e", current_.final_joint_error_rad) + " rad in q)"
                                                        : std::string())
                                   : std::string()));
    const bool last = results_size() + 1 >= params().start_offsets.size() / 3;
    if (!(last && params().hold_last && current_.converged)) executor(pbd::msg::EXECUTOR_STOP);
    {
      std::lock_guard<std::mutex> l(mu_);
      results_.push_back(current_);
    }
    next_start();
  }

  size_t results_size() const {
    std::lock_guard<std::mutex> l(mu_);
    return results_.size();
  }

  void write_report() {
    std::vector<RunResult> rs = results();
    std::ostringstream o;
    const bool joint = joint_model();
    o << "| start | start position [m] | outcome | time to converge [s] | final error [mm] |"
      << (joint ? " final error in q [mrad] |" : "") << " deviation from the demos mean / max [mm] |\n"
      << "|---|---|---|---|---|---|" << (joint ? "---|" : "") << "\n";
    int converged = 0;
    for (size_t j = 0; j < rs.size(); ++j) {
      const RunResult& r = rs[j];
      converged += r.converged;
      o << "| " << j << " | (" << fmt("%.3f", r.start[0]) << ", " << fmt("%.3f", r.start[1]) << ", " << fmt("%.3f", r.start[2])
        << ") | " << r.outcome << " | " << (r.converged ? fmt("%.2f", r.time_to_converge_s) : "-") << " | "
        << (r.converged ? fmt("%.3f", 1000 * r.final_error_m) : "-") << " | "
        << (joint ? (r.converged ? fmt("%.3f", 1000 * r.final_joint_error_rad) : std::string("-")) + " | " : std::string())
        << fmt("%.1f", 1000 * r.mean_deviation_m)
        << " / " << fmt("%.1f", 1000 * r.max_deviation_m) << " |\n";
    }
    const std::string table = o.str();
    std::string head = "Simulated lab: " + std::to_string(demos_.size()) + " demonstrations, model " + model_.model.name +
                       " (K = " + std::to_string(model_.model.k()) +
                       (joint ? ", joint space: d = 6 [rad]" : "") + "), " + std::to_string(converged) + " of " +
                       std::to_string(rs.size()) + " executions converged; last demonstration → model published: " +
                       fmt("%.2f", std::chrono::duration<double>(model_wall_ - last_demo_wall_).count()) + " s wall (" +
                       fmt("%.2f", model_sim_ - last_demo_sim_) + " s simulated)\n\n";
    std::string files;
    const std::string& dir = params().report_dir;
    if (!dir.empty()) {
      try {
        std::filesystem::create_directories(dir);
        std::ofstream(dir + "/report.md") << "# " << head << table;
        std::ofstream csv(dir + "/report.csv");
        csv << "start,x,y,z,converged,time_to_converge_s,final_error_m,mean_deviation_m,max_deviation_m,"
               "final_joint_error_rad,outcome\n";
        for (size_t j = 0; j < rs.size(); ++j) {
          const RunResult& r = rs[j];
          csv << j << "," << r.start[0] << "," << r.start[1] << "," << r.start[2] << "," << r.converged << ","
              << r.time_to_converge_s << "," << r.final_error_m << "," << r.mean_deviation_m << "," << r.max_deviation_m << ","
              << r.final_joint_error_rad << "," << r.outcome << "\n";
        }
        // the plot in the model's space: TCP positions, or joint positions for a joint model
        const int d = joint ? 6 : 3;
        pbd::seds::DemoSet demos;
        demos.name = model_.model.name;
        demos.units = model_.model.units;
        demos.frame = model_.model.frame;
        for (const auto& kv : demos_) {
          pbd::seds::Demo dm;
          const auto& m = kv.second;
          const size_t n = m.length();
          if (joint && m.joints().size() != 6 * n) continue;
          dm.pos.resize(d, static_cast<Eigen::Index>(n));
          dm.t = m.time_s();
          for (size_t i = 0; i < n; ++i)
            for (int c = 0; c < d; ++c)
              dm.pos(c, static_cast<Eigen::Index>(i)) = joint ? m.joints()[6 * i + c] : m.positions()[3 * i + c];
          dm.source = "demo " + std::to_string(kv.first);
          demos.demos.push_back(std::move(dm));
        }
        std::vector<Eigen::MatrixXd> paths;
        for (const RunResult& r : rs) {
          const size_t n = joint ? r.joint_path.size() : r.path.size();
          Eigen::MatrixXd x(d, static_cast<Eigen::Index>(n));
          for (size_t i = 0; i < n; ++i)
            for (int c = 0; c < d; ++c) x(c, static_cast<Eigen::Index>(i)) = joint ? r.joint_path[i][c] : r.path[i][c];
          if (n >= 2) paths.push_back(x);
        }
        pbd::seds::PlotOptions po;
        if (joint) {   // the two joints that move most over the demonstrations
          std::array<double, 6> range{};
          for (const auto& dm : demos.demos)
            for (int c = 0; c < 6; ++c) range[c] = std::max(range[c], dm.pos.row(c).maxCoeff() - dm.pos.row(c).minCoeff());
          int a = 0;
          for (int c = 1; c < 6; ++c)
            if (range[c] > range[a]) a = c;
          int b = a == 0 ? 1 : 0;
          for (int c = 0; c < 6; ++c)
            if (c != a && range[c] > range[b]) b = c;
          po.dims = {{std::min(a, b), std::max(a, b)}};
        }
        po.title = "sim_lab: demonstrations (" + std::to_string(demos.demos.size()) + "), streamlines, executed paths (" +
                   std::to_string(paths.size()) + ")";
        po.reproductions_label = "executed robot paths (new starts)";
        pbd::seds::plot_model(model_.model, demos, paths, po, dir + "/sim_lab.png");
        files = "\nreport: " + dir + "/report.md, " + dir + "/report.csv, plot: " + dir + "/sim_lab.png";
      } catch (const std::exception& e) {
        files = std::string("\nreport files not written: ") + e.what();
      }
    }
    {
      std::lock_guard<std::mutex> l(mu_);
      report_ = head + table;
      finished_ = true;
    }
    log().info("\n" + head + table + files);
    if (params().exit_when_done) {
      const bool all = converged == static_cast<int>(rs.size());
      ctx().exit_process(all ? 0 : 1, all ? "lab done, every execution converged"
                                          : "lab done, " + std::to_string(rs.size() - static_cast<size_t>(converged)) +
                                                " execution(s) did not converge");
    }
  }

  void robot(pbd::msg::RobotCommand c) {
    pbd::msg::RobotControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::RobotControl>::schema_version);
    m.robot_id(params().robot_id);
    m.seq(++seq_);
    m.stamp_ns(clock().now_ns());
    m.command(c);
    m.source(ctx().name());
    control_out_.write(m);
  }
  void move_joints() {
    pbd::msg::RobotControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::RobotControl>::schema_version);
    m.robot_id(params().robot_id);
    m.seq(++seq_);
    m.stamp_ns(clock().now_ns());
    m.command(pbd::msg::ROBOT_MOVE_JOINTS);
    for (int i = 0; i < 6; ++i) m.joints()[i] = q_goal_[i];
    m.source(ctx().name());
    control_out_.write(m);
  }
  void executor(pbd::msg::ExecutorCommand c) {
    pbd::msg::ExecutorControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::ExecutorControl>::schema_version);
    m.robot_id(params().robot_id);
    m.command(c);
    m.seq(++seq_);
    m.stamp_ns(clock().now_ns());
    m.request_id(ctx().name());
    exec_out_.write(m);
  }

  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::DsModel> model_in_;
  pbd::Input<pbd::msg::Demonstration> demos_in_;
  pbd::Input<pbd::msg::ExecutorStatus> status_in_;
  pbd::Output<pbd::msg::RobotControl> control_out_;
  pbd::Output<pbd::msg::ExecutorControl> exec_out_;
  pbd::msg::RobotState state_;
  pbd::msg::ExecutorStatus status_;
  bool have_state_ = false, have_model_ = false, status_seen_ = false;
  double status_stamp_ = 0, run_start_ = 0, t0_ = 0, stopped_since_ = -1;
  pbd::seds::ModelFile model_;
  std::chrono::steady_clock::time_point model_wall_{}, last_demo_wall_{};
  double model_sim_ = 0, last_demo_sim_ = 0;
  std::map<int32_t, pbd::msg::Demonstration> demos_;
  Phase phase_ = Phase::WaitModel;
  V3 first_start_{};
  pbd::ur::Vec3 hold_{};
  pbd::ur::Vec6 q_goal_{};
  int resent_ = 0;
  RunResult current_;
  mutable std::mutex mu_;
  std::vector<RunResult> results_;
  bool finished_ = false;
  std::string report_;
  uint64_t seq_ = 0;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::simlab

PBD_REGISTER_COMPONENT(pbd::simlab::LabRunner)
