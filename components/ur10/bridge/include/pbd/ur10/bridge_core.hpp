// pbd::ur10_bridge — the DDS-free logic of the UR10 bridge: RTDE output package → pbd::msg::RobotState, and
// velocity commands (TwistCommand, JointVelocityCommand) → checked URScript `speedl` / `speedj` lines with a
// short horizon (the arm stops by itself when commands stop).
//
//   BridgeCore core(limits);                       // throws std::invalid_argument naming a bad limit
//   core.bind(session.output_recipe());            // once per connection: field indices (missing fields: zero)
//   core.fill_state(session.latest(), stamp_ns, controller_major, state);   // every package, no allocation
//   CommandResult r = core.twist_to_script(cmd, now_ns, line);              // refused: r.status, counted
//
// Nothing on the per-package and per-command paths throws or allocates once warm (the script line reuses its
// capacity); a refused command is a value (CommandResult) and is counted per reason (counters()).
#pragma once

#include <pbd/msg/Robot.h>
#include <pbd/ur/kinematics.hpp>
#include <pbd/ur10/rtde.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pbd::ur10 {

/// What the bridge allows a velocity command to do. Defaults are conservative teaching speeds.
struct BridgeLimits {
  std::string robot_id = "ur10";           ///< commands for another robot_id are refused (empty id: accepted)
  pbd::ur::Model model = pbd::ur::Model::UR10;   ///< joint speed limits come from its kinematics (arm(model))
  double max_linear_speed = 0.25;          ///< |v| of a twist [m/s], > 0
  double max_angular_speed = 1.0;          ///< |w| of a twist [rad/s], > 0
  double joint_speed_fraction = 1.0;       ///< fraction of the model's joint speed limits a command may use, (0, 1]
  double linear_acceleration = 1.0;        ///< speedl acceleration: default and upper bound [m/s^2], > 0
  double joint_acceleration = 2.0;         ///< speedj acceleration: default and upper bound [rad/s^2], > 0
  double horizon_s = 0.1;                  ///< horizon of a command that gives none (horizon_s = 0) [s], > 0
  double max_horizon_s = 0.2;              ///< longer horizons are cut to this [s], >= horizon_s
};

/// The RTDE outputs the bridge asks for (all exist on CB3 and e-Series).
const std::vector<std::string>& bridge_outputs();

// ---- the RTDE register command path (command_path: rtde_registers) ----
// A URScript program (register_program) runs on the controller and reads, every control cycle, the input
// registers the bridge writes over RTDE (register_inputs, in this order):
//   input_int_register_B       4 × epoch + mode (mode 0 hold, 1 speedl, 2 speedj: RegisterMode); the epoch is
//                              a literal of the uploaded program, so values left by an earlier upload or
//                              another client are never taken for a command
//   input_int_register_B+1     sequence: +1 per command; a changed value (of this epoch) is a new command
//   input_double_register_B..B+5   the twist [m/s, rad/s] or joint velocities [rad/s]
//   input_double_register_B+6  acceleration [m/s^2 or rad/s^2]
//   input_double_register_B+7  horizon t [s]
// It applies a new command with speedl/speedj(v, a, steptime) each cycle for t seconds after it arrived (the
// horizon watchdog), then decelerates at a to rest and holds; output_int_register_B echoes the applied sequence.
// Upload: write a hold package (epoch, sequence H), then the program with done_seq = H; a command written
// before the program runs is still applied when it starts.
enum class RegisterMode : int32_t { Hold = 0, SpeedL = 1, SpeedJ = 2 };
constexpr int kRegisterInts = 2, kRegisterDoubles = 8;
constexpr int32_t kMaxRegisterEpoch = (1 << 28) - 1;
/// The input recipe names for base B (0 ≤ B ≤ 40).
std::vector<std::string> register_inputs(int base);
/// The program text (`def pbd_rtde_control(): ... end`) for base B, epoch in [1, kMaxRegisterEpoch] and the
/// sequence of the hold package written before it.
std::string register_program(int base, int32_t epoch, int32_t done_seq);
/// Fills the values of the register_inputs recipe (types as the recipe: 2 INT32, 8 DOUBLE). No allocation.
void fill_register_inputs(std::vector<rtde::Value>& in, RegisterMode mode, int32_t epoch, int32_t seq,
                          const std::array<double, 6>& v, double a, double t);

enum class CommandStatus : uint8_t {
  Ok,            ///< accepted: the script line is in `out`
  NotStarted,    ///< no explicit start (robot/control START) yet, or stopped since
  Freedrive,     ///< the arm is in freedrive: velocity commands are refused
  WrongRobot,    ///< robot_id names another robot
  NonFinite,     ///< NaN or inf in a velocity, the acceleration or the horizon
  OverLimit,     ///< a speed above its limit
  BadValue,      ///< negative acceleration or horizon
  Stale,         ///< older than its horizon (or no stamp), or stamped in the future by more than it
  Count
};
const char* to_string(CommandStatus s);

struct CommandResult {
  CommandStatus status = CommandStatus::Ok;
  const char* field = "";   ///< "twist.linear", "qd", "acceleration", "horizon_s", "stamp_ns", "robot_id"
  int element = -1;         ///< joint index for qd, -1 otherwise
  double value = 0;         ///< the refused value (speed norm, joint speed, age [s])
  double limit = 0;         ///< the limit it broke
  bool ok() const { return status == CommandStatus::Ok; }
  std::string to_string() const;   ///< "over limit: twist.linear = 0.5 > 0.25" (allocates: logging only)
};

class BridgeCore {
public:
  explicit BridgeCore(BridgeLimits limits = {});

  const BridgeLimits& limits() const { return limits_; }
  /// The joint speed limits commands are checked against [rad/s] (model limits × joint_speed_fraction).
  const std::array<double, 6>& joint_speed_max() const { return joint_speed_max_; }

  // ---- state ----
  /// Looks the fields up in `recipe` (missing ones are reported as zero). Call once per connection.
  void bind(const rtde::Recipe& recipe);
  /// Fills every field of `out` from one output package (values in recipe order); seq advances by one.
  void fill_state(const std::vector<rtde::Value>& values, int64_t stamp_ns, uint32_t controller_major,
                  pbd::msg::RobotState& out);
  uint64_t states() const { return seq_; }   ///< states filled so far (the next seq)

  // ---- modes the component tracks ----
  void set_started(bool s) { started_ = s; }
  bool started() const { return started_; }
  /// The bridge sent freedrive_mode() (true) or ended it / sent a motion (false). CB3 RTDE does not report
  /// script freedrive; the teach-button bit (robot_status_bits bit 2) counts too.
  void set_script_freedrive(bool f) { script_freedrive_ = f; }
  bool script_freedrive() const { return script_freedrive_; }
  bool freedrive() const { return script_freedrive_ || teach_button_; }

  // ---- commands ----
  /// Checks `cmd` at `now_ns` [ns, same clock as the command stamps] and appends a `speedl` line to `out`.
  CommandResult twist_to_script(const pbd::msg::TwistCommand& cmd, int64_t now_ns, std::string& out);
  CommandResult joint_velocity_to_script(const pbd::msg::JointVelocityCommand& cmd, int64_t now_ns, std::string& out);
  /// The same checks without the script text (the RTDE register path): the checked velocity and the
  /// acceleration and horizon the script line would carry. Counted like the above.
  CommandResult check_twist(const pbd::msg::TwistCommand& cmd, int64_t now_ns, std::array<double, 6>& xd, double& a,
                            double& t);
  CommandResult check_joint_velocity(const pbd::msg::JointVelocityCommand& cmd, int64_t now_ns,
                                     std::array<double, 6>& qd, double& a, double& t);
  /// Counted results, indexed by CommandStatus (Ok included).
  const std::array<uint64_t, static_cast<size_t>(CommandStatus::Count)>& counters() const { return counters_; }
  uint64_t count(CommandStatus s) const { return counters_[static_cast<size_t>(s)]; }
  uint64_t refused() const;   ///< every non-Ok result

private:
  CommandResult check_common(const char* robot_id, int64_t stamp_ns, double acceleration, double horizon_s,
                             double accel_limit, int64_t now_ns, double& a, double& t) const;
  CommandResult counted(CommandResult r);

  BridgeLimits limits_;
  std::array<double, 6> joint_speed_max_{};
  // field indices into the output recipe (-1: absent)
  int i_timestamp_ = -1, i_q_ = -1, i_qd_ = -1, i_tcp_pose_ = -1, i_tcp_speed_ = -1, i_target_q_ = -1,
      i_target_qd_ = -1, i_current_ = -1, i_temp_ = -1, i_force_ = -1, i_robot_mode_ = -1, i_safety_mode_ = -1,
      i_runtime_ = -1, i_robot_bits_ = -1, i_safety_bits_ = -1, i_scaling_ = -1, i_fraction_ = -1,
      i_target_pose_ = -1, i_tcp_offset_ = -1, i_payload_ = -1, i_payload_cog_ = -1;
  uint64_t seq_ = 0;
  bool started_ = false;
  bool script_freedrive_ = false;
  bool teach_button_ = false;
  std::array<uint64_t, static_cast<size_t>(CommandStatus::Count)> counters_{};
};

}  // namespace pbd::ur10
