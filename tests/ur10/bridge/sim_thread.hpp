// The simulated controller (UR10, CB3, 125 Hz) on a thread of a test, over real TCP on 127.0.0.1: one step
// per period on absolute deadlines, I/O served in between; ground truth and state copied after every step.
#pragma once

#include <pbd/ur10/socket.hpp>
#include <pbd/ursim/server.hpp>
#include <pbd/ursim/sim_controller.hpp>

#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>

namespace pbd::ur10::test {

using pbd::ursim::GroundTruth;

/// The simulator on its own thread: one controller step per period on absolute deadlines, I/O served in
/// between; the ground truth and the reported state are copied after every step for the test to read.
class SimThread {
public:
  explicit SimThread(int port_base, pbd::ursim::SimOptions options = {}) : ctl_(pbd::ursim::Model::UR10, options) {
    pbd::ursim::ServerConfig cfg;
    cfg.port_base = port_base;
    server_ = std::make_unique<pbd::ursim::Server>(ctl_, cfg);
    truth_ = ctl_.ground_truth();
    th_ = std::thread([this] { run(); });
  }
  ~SimThread() {
    stop_.store(true);
    server_->request_stop();
    th_.join();
  }
  const pbd::ursim::Ports& ports() const { return server_->ports(); }
  GroundTruth truth() const {
    std::lock_guard<std::mutex> l(mu_);
    return truth_;
  }
  bool freedrive() const {
    std::lock_guard<std::mutex> l(mu_);
    return freedrive_;
  }
  /// What the controller reports (copied after every step).
  pbd::ursim::State state() const {
    std::lock_guard<std::mutex> l(mu_);
    return state_;
  }
  /// Simulated time of the last step in which a joint moved, and of the last URScript command received [s].
  double last_moving_time() const {
    std::lock_guard<std::mutex> l(mu_);
    return last_moving_;
  }
  double last_command_time() const {
    std::lock_guard<std::mutex> l(mu_);
    return last_command_;
  }
  /// The ground truth of the last step that executed a non-zero speedl/speedj command (what a stream of
  /// commands did, whenever the test looks: a stalled test thread lets the horizon stop the arm meanwhile).
  GroundTruth last_commanding_truth() const {
    std::lock_guard<std::mutex> l(mu_);
    return commanding_truth_;
  }
  /// Simulated time of the step after which input_int_register_25 (the register path's sequence) last changed.
  double last_register_time() const {
    std::lock_guard<std::mutex> l(mu_);
    return last_register_change_;
  }
  double period() const { return ctl_.period(); }
  /// Paused: the controller stops stepping (no state is sent) while the sockets stay open.
  void pause(bool p) { paused_.store(p); }

private:
  void run() {
    const double period = ctl_.period();
    double next = pbd::ur10::net::monotonic_now();
    while (!stop_.load()) {
      if (paused_.load()) {
        server_->poll_io(period);
        next = pbd::ur10::net::monotonic_now();
        continue;
      }
      server_->step_once();
      {
        std::lock_guard<std::mutex> l(mu_);
        const uint64_t commands = truth_.commands_received;
        truth_ = ctl_.ground_truth();
        freedrive_ = ctl_.state().freedrive;
        state_ = ctl_.state();
        for (double v : truth_.qd) {
          if (std::abs(v) > 1e-9) last_moving_ = truth_.time;
        }
        if (truth_.commands_received != commands) last_command_ = truth_.time;
        if (truth_.command == "speedl" || truth_.command == "speedj") {
          for (double x : truth_.commanded) {
            if (x != 0) {
              commanding_truth_ = truth_;
              break;
            }
          }
        }
        // the register path's sequence register (register_base 24 → input_int_register_25)
        const int32_t reg = ctl_.inputs().input_int_register[25];
        if (reg != last_register_) {
          last_register_ = reg;
          last_register_change_ = truth_.time;
        }
      }
      next += period;
      double now = pbd::ur10::net::monotonic_now();
      if (now > next + 0.25) next = now;   // far behind (a loaded machine): restart the schedule
      while (now < next && !stop_.load()) {
        server_->poll_io(next - now);
        now = pbd::ur10::net::monotonic_now();
      }
    }
  }

  pbd::ursim::SimController ctl_;
  std::unique_ptr<pbd::ursim::Server> server_;
  mutable std::mutex mu_;
  GroundTruth truth_, commanding_truth_;
  pbd::ursim::State state_;
  bool freedrive_ = false;
  double last_moving_ = 0, last_command_ = 0, last_register_change_ = 0;
  int32_t last_register_ = 0;
  std::atomic<bool> stop_{false}, paused_{false};
  std::thread th_;
};

}  // namespace pbd::ur10::test
