// pbd::ur10_bridge — the `ur10_bridge` component: a Universal Robots controller (UR10 CB3 / UR10e) on DDS.
//
//   configure  connects RTDE (state stream at `frequency`) and the URScript port; robot/state flows from now on
//   activate   sends stopl: the arm holds still; velocity commands are refused until robot/control START
//   START      arms motion: robot/cmd_twist → speedl, robot/cmd_joint_velocity → speedj (checked, short horizon),
//              through RTDE input registers read by an uploaded program (command_path rtde_registers, the
//              default) or as one URScript line per command (script_lines)
//   STOP       stopl, disarmed; deactivate does the same
//   tool       tcp_offset / payload parameters and robot/control SET_TCP / SET_PAYLOAD: a secondary program
//              at every connection and on request; power on/off and brake release through the dashboard
//   connection loss → the component fails with the reason; the runtime's recovery reconnects (cleanup →
//   configure → activate) and it is idle again until the next START.
#pragma once

#include <pbd/component.hpp>
#include <pbd/msg/Robot.h>
#include <pbd/ur10/bridge_core.hpp>
#include <pbd/ur10/rtde_connection.hpp>
#include <pbd/ur10/socket.hpp>

#include <array>
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace pbd::ur10 {

struct Ur10BridgeParams {
  std::string robot_id = "ur10";       // robot name: key of robot/state, accepted robot_id of commands
  std::string model = "ur10";          // arm model for the joint speed limits: ur10 (CB3) or ur10e
  std::string host = "127.0.0.1";      // controller address
  int64_t port_base = 0;               // added to every port below (a simulator on shifted ports)
  int64_t rtde_port = 30004;           // RTDE port
  int64_t script_port = 30003;         // URScript port: 30003 (real-time) or 30002 (secondary)
  int64_t dashboard_port = 29999;      // dashboard port (unlock protective stop)
  double frequency = 125;              // RTDE output frequency [Hz]: 125 (CB3), up to 500 (e-Series)
  double horizon_s = 0.1;              // horizon of commands that give none [s]
  double max_horizon_s = 0.2;          // longer command horizons are cut to this [s]
  double linear_acceleration = 1.0;    // speedl acceleration, default and bound [m/s^2]
  double joint_acceleration = 2.0;     // speedj acceleration, default and bound [rad/s^2]
  double stop_acceleration = 2.0;      // stopl deceleration [m/s^2]
  double max_linear_speed = 0.25;      // twist |v| limit [m/s]
  double max_angular_speed = 1.0;      // twist |w| limit [rad/s]
  double joint_speed_fraction = 1.0;   // fraction of the model's joint speed limits
  double move_joint_speed = 0.5;       // movej speed (MOVE_JOINTS) [rad/s]
  double move_linear_speed = 0.1;      // movel speed (MOVE_LINEAR) [m/s]
  double connect_timeout_s = 2.0;      // configure gives up connecting after this [s]
  double reconnect_backoff_s = 0.2;    // pause between connection attempts within connect_timeout_s [s]
  double data_timeout_s = 1.0;         // no RTDE package for this long: connection lost [s]
  bool speed_slider = true;            // set up the RTDE speed slider input (SPEED_SLIDER)
  std::string command_path = "rtde_registers";  // rtde_registers: an uploaded program reads RTDE input registers each
                                               // cycle (the default, by measurement); script_lines: a speedl/speedj line per command
  int64_t register_base = 24;          // rtde_registers: first input int/double register used (24..47: external clients)
  std::vector<double> tcp_offset;      // [x, y, z, rx, ry, rz] set_tcp at every connection (empty: leave the controller's)
  std::vector<double> payload;         // [mass, cog_x, cog_y, cog_z] set_payload at every connection (empty: leave it)
};

/// Counters a test or tool reads from any thread.
struct Ur10BridgeStats {
  uint64_t states = 0;            ///< RobotState samples written
  uint64_t commands_sent = 0;     ///< speedl / speedj lines sent
  uint64_t commands_refused = 0;  ///< velocity commands refused (any reason)
  uint64_t refused_not_started = 0, refused_non_finite = 0, refused_over_limit = 0, refused_stale = 0,
           refused_other = 0;
  uint64_t controls = 0;          ///< robot/control requests acted on
  uint64_t controls_refused = 0;  ///< robot/control requests refused (bad values, not started, ...)
  uint64_t tool_updates = 0;      ///< set_tcp / set_payload programs sent (connections and requests)
  uint64_t connects = 0;          ///< successful connections (configure)
  uint64_t program_uploads = 0;   ///< rtde_registers: command programs uploaded
  bool started = false;           ///< velocity commands are accepted
  bool connected = false;         ///< RTDE and URScript sockets open
};

class Ur10Bridge : public pbd::ComponentWith<Ur10BridgeParams> {
public:
  static void declare(pbd::Declare<Ur10Bridge>& d);
  void on_configure() override;
  void on_activate() override;
  void on_deactivate() override;
  void on_cleanup() override;
  void on_shutdown() override;

  Ur10BridgeStats stats() const;   ///< thread-safe snapshot

private:
  void connect();
  void disconnect();
  void on_rtde_readable();
  void on_script_readable();
  void publish(const std::vector<rtde::Value>& values);
  void lost(const std::string& why);
  bool send_script(const std::string& text);
  void stop_arm();
  void on_control(const pbd::msg::RobotControl& c);
  bool dashboard(const std::string& command, std::string& reply);
  void note(const CommandResult& r, const char* what);
  void refuse_control(const std::string& why);
  bool send_tool();   ///< a secondary program with set_tcp / set_payload for what is set (tcp_, payload_)
  void power(const char* command);
  /// rtde_registers: sends a velocity command through the registers (uploads the program first if needed).
  bool send_registers(RegisterMode mode, const std::array<double, 6>& v, double a, double t);
  bool upload_program();
  bool script_replaces_program(const std::string& text);   ///< send_script for anything that aborts the program
  uint16_t port(int64_t p) const { return static_cast<uint16_t>(p + params().port_base); }

  pbd::Output<pbd::msg::RobotState> state_out_;
  pbd::Input<pbd::msg::TwistCommand> twist_in_;
  pbd::Input<pbd::msg::JointVelocityCommand> joint_in_;
  pbd::Input<pbd::msg::RobotControl> control_in_;

  std::unique_ptr<BridgeCore> core_;
  std::unique_ptr<rtde::RtdeConnection> rtde_;
  net::Socket script_;
  pbd::TimerId rtde_watch_ = 0, script_watch_ = 0, watchdog_ = 0;
  pbd::msg::RobotState state_;
  std::string line_;
  uint8_t drain_[4096];
  double last_data_s_ = 0;
  bool failed_ = false;
  std::optional<std::array<double, 6>> tcp_;       // the TCP the bridge keeps (parameter, then ROBOT_SET_TCP)
  std::optional<std::array<double, 4>> payload_;   // mass [kg] + cog [m] (parameter, then ROBOT_SET_PAYLOAD)
  bool tool_from_params_ = false;
  bool registers_ = false;           // command_path == rtde_registers
  size_t register_recipe_ = 0;       // index of the register input recipe
  int32_t register_seq_ = 0;         // sequence written to input_int_register_B+1
  int32_t register_epoch_ = 0;       // epoch of the uploaded program (0: none yet)
  bool program_running_ = false;     // the register program is (believed) running
  bool program_seen_playing_ = false;   // a state showed it running since the upload
  double program_upload_time_s_ = 0;    // controller time of the newest state at the upload [s]
  uint64_t refused_logged_ = 0;

  std::atomic<uint64_t> states_{0}, sent_{0}, refused_{0}, refused_not_started_{0}, refused_non_finite_{0},
      refused_over_limit_{0}, refused_stale_{0}, refused_other_{0}, controls_{0}, connects_{0},
      controls_refused_{0}, tool_updates_{0}, program_uploads_{0};
  std::atomic<bool> started_{false}, connected_{false};
};

}  // namespace pbd::ur10
