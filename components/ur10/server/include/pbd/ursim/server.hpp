// pbd::ursim::Server — the simulated controller's TCP servers over a pbd::ursim::Controller.
//
// One poll()-based, single-threaded object owns the listening sockets (default 127.0.0.1):
//   29999 + base  dashboard: greeting line, one reply line per command (Controller::dashboard)
//   30001 + base  primary:   version message on connect, robot state at 10 Hz, robot messages; URScript in
//   30002 + base  secondary: version message on connect, robot state at 10 Hz; URScript in
//   30003 + base  real-time: one package per control period (125 Hz CB3, 500 Hz e-Series); URScript in
//   30004 + base  RTDE v1/v2: output recipes decimated to their frequency (≤ the controller rate),
//                 input recipes (ids 1, 2, … per connection; IN_USE across clients), start/pause cycles,
//                 controller messages forwarded as text once a client is started
//
// Time is simulated and moves only when the server steps the controller, in one of two ways:
//   (a) free-running: run() steps by period()/speed on absolute monotonic deadlines until request_stop();
//   (b) externally stepped: step_once() processes pending input, steps one period, emits every output
//       that fell due, and flushes; wait_for_command(timeout) then serves I/O until a client sent a new
//       streaming command (a speedl/speedj/servoj/stopl/stopj statement or a changed RTDE input register)
//       after the last emitted state, so a lockstep driver runs the closed loop independent of load:
//         for (;;) { server.step_once(); server.wait_for_command(1.0); }
// A stalled or vanished client never blocks the server: each has a bounded send buffer and is dropped
// (and counted) when it overflows. Client input never crashes it.
#pragma once

#include "pbd/ursim/controller.hpp"

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace pbd::ursim {

struct ServerConfig {
  std::string address = "127.0.0.1";      ///< listening IPv4 address
  int port_base = 0;                      ///< added to every standard port; -1: every port ephemeral (see ports())
  std::size_t max_clients_per_port = 16;  ///< further connections are accepted and closed at once
  std::size_t max_send_buffer = 1 << 20;  ///< bytes queued for one client before it is dropped [bytes], ≥ 64 KiB
  std::size_t max_script_bytes = 1 << 20; ///< longest URScript program accepted from a client [bytes]
  double primary_rate = 10;               ///< primary/secondary state rate [Hz], (0, controller rate]
  bool command_on_any_input = false;      ///< wait_for_command: an unchanged RTDE input register counts too
};

/// The ports actually bound (after port_base or ephemeral binding).
struct Ports {
  uint16_t dashboard = 0;   ///< 29999 + port_base
  uint16_t primary = 0;     ///< 30001 + port_base
  uint16_t secondary = 0;   ///< 30002 + port_base
  uint16_t realtime = 0;    ///< 30003 + port_base
  uint16_t rtde = 0;        ///< 30004 + port_base
};

/// Counters (atomics: readable from another thread while the server runs).
struct ServerStats {
  std::atomic<uint64_t> steps{0};                 ///< controller steps taken
  std::atomic<uint64_t> clients_accepted{0};      ///< connections accepted (all ports)
  std::atomic<uint64_t> clients_refused{0};       ///< closed at once: max_clients_per_port reached
  std::atomic<uint64_t> clients_closed{0};        ///< disconnected by the peer (or quit)
  std::atomic<uint64_t> clients_dropped_slow{0};  ///< dropped: send buffer full
  std::atomic<uint64_t> clients_dropped_bad{0};   ///< dropped: unframeable input (bad size, over-long line/script)
  std::atomic<uint64_t> rtde_packages_in{0};      ///< RTDE packages received
  std::atomic<uint64_t> rtde_bad_packages{0};     ///< RTDE packages that did not decode (ignored)
  std::atomic<uint64_t> rtde_data_out{0};         ///< RTDE output data packages sent
  std::atomic<uint64_t> realtime_out{0};          ///< real-time packages sent
  std::atomic<uint64_t> primary_out{0};           ///< primary/secondary state packages sent
  std::atomic<uint64_t> scripts{0};               ///< URScript submissions passed to the controller
  std::atomic<uint64_t> dashboard_commands{0};    ///< dashboard lines answered
  std::atomic<uint64_t> commands{0};              ///< streaming commands seen (wait_for_command)
};

class Server {
public:
  /// Binds every port; throws pbd::ur10::net::ListenError naming address and port, std::invalid_argument
  /// for a bad config (naming the field, value and limit).
  Server(Controller& controller, ServerConfig config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  const Ports& ports() const;
  const ServerStats& stats() const;
  Controller& controller();
  double time() const;                 ///< simulated time: controller().state().timestamp [s]

  /// (a) Free-running: steps every period()/speed [s] of wall time on absolute deadlines (a late step
  /// is taken at once; more than 0.25 s behind, the schedule restarts) until request_stop().
  void run(double speed = 1.0);
  /// Thread-safe: makes run() / wait_for_command() return soon.
  void request_stop();
  bool stop_requested() const;

  /// (b) Externally stepped: pending input, one controller step, due outputs, flush.
  void step_once();
  /// Serves I/O only (accept, read, replies, flush) for up to `timeout` [s]; returns after the first
  /// batch of events (or the timeout).
  void poll_io(double timeout_s);
  /// Serves I/O until a streaming command arrives that is newer than the last emitted state (true), or
  /// (the last RTDE data package sent; the last real-time package when no RTDE client is started), or
  /// the wall-clock timeout [s] / request_stop() (false).
  bool wait_for_command(double timeout_s);
  uint64_t command_sequence() const;   ///< streaming commands received so far

  std::size_t client_count() const;    ///< connected clients, all ports
  std::size_t rtde_running_clients() const;   ///< RTDE clients that are started

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::ursim
