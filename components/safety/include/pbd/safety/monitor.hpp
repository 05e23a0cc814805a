// pbd::safety — the Kinect speed-and-separation monitor core (no DDS).
//
// Per frame: depth -> points (intrinsics, camera-to-base extrinsic) -> background removal -> robot
// self-filter (link capsules from forward kinematics of the current joint positions, inflated by a margin,
// so the arm never triggers a stop) -> cells of cell_size x cell_size pixels; each cell is the segment of
// its ray from the nearest foreground point to the background behind it (space hidden behind a foreground
// object counts as occupied), and, with a monitored_space, the precomputed cells of space the camera cannot
// see behind the background (furniture) inside it -> the smallest distance between those segments and the arm's capsules ->
// v_max from the separation formula with v_r the arm's speed toward the person -> zone (hysteresis, dwell)
// and speed scale (immediate decrease, ramped increase) -> SafetyResult.
//
// Faults latch (zone Stop, scale 0) until restart(): no fresh valid frame within max_missed_periods frame
// periods, too many invalid pixels, processing over its deadline, stale or missing robot state, a frame of
// the wrong size or unit.
//
// Threading: one instance is used by one thread (the adapter's callback). process() and tick() are
// noexcept and allocate nothing: all buffers are sized at construction. Setup errors (constructor,
// background) throw std::invalid_argument naming the field, the value and the limit.
//
// NOT a safety function: an additional layer above the robot's own safety functions (protective stop,
// reduced mode) and the bridge's short speedl horizon, following the ISO/TS 15066 formula; a Kinect is
// not a safety-rated sensor and this is no conforming ISO/TS 15066 / ISO 10218-2:2025 implementation.
#pragma once

#include "pbd/safety/depth.hpp"
#include "pbd/safety/separation.hpp"

#include <pbd/ur/kinematics.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace pbd::safety {

/// Mirrors pbd::msg::SafetyZone (same order).
enum class Zone : std::uint8_t { Clear = 0, Slow = 1, Stop = 2 };
const char* zone_name(Zone zone) noexcept;

enum class Fault : std::uint8_t {
  None,
  NoFrame,           ///< no fresh valid frame within max_missed_periods periods
  InvalidPixels,     ///< valid fraction below min_valid_fraction
  Deadline,          ///< processing took longer than processing_deadline
  StaleRobotState,   ///< robot state missing or older than robot_state_max_age
  BadFrame,          ///< wrong size, unit or null data
};
const char* fault_name(Fault fault) noexcept;

/// What the decision is based on (the SafetyStatus reason text says it in words).
enum class Reason : std::uint8_t {
  Clear,            ///< nobody seen
  Person,           ///< the nearest foreground point limits the speed
  Occluded,         ///< space hidden behind a foreground object limits the speed
  Unobserved,       ///< space in the monitored space hidden behind the background (furniture) limits the speed
  Dwell,            ///< distance allows more, waiting for the dwell time
  Ramp,             ///< speed ramping up
  WaitingForFrame,  ///< no frame yet since start / restart (not latched until the frame timeout)
  NoBackground,     ///< background model not ready
  Fault,            ///< latched fault (see Fault)
};

/// The robot's state as the adapter last received it.
struct RobotState {
  ur::Vec6 q{};                ///< joint positions [rad]
  ur::Vec6 qd{};               ///< joint speeds [rad/s]
  std::int64_t stamp_ns = 0;   ///< when it was measured [ns, the monitor's clock]
  bool valid = false;          ///< false: never received
};

struct FilterParams {
  double foreground_margin = 0.03;    ///< a pixel is foreground when nearer than background - margin - noise [m]
  double noise_sigmas = 3.0;          ///< noise sigmas added to foreground and self-filter margins [-]
  double self_filter_margin = 0.05;   ///< points within capsule radius + this (+ noise) are the arm [m]
  int cell_size = 4;                  ///< cell edge [px]; 640 and 480 must be multiples
  int min_cell_pixels = 2;            ///< foreground pixels a cell needs to count (isolated noise ignored)
  double min_range = 0.4;             ///< readings nearer are ignored [m]
  double max_range = 6.0;             ///< readings farther are ignored; unknown background = this [m]
  bool occlusion = true;              ///< count the space behind foreground objects as occupied
  int background_min_frames = 1;      ///< a pixel's background needs this many valid non-arm readings
};

struct ZoneParams {
  double hysteresis = 0.10;   ///< a higher zone needs this much more distance than its boundary [m]
  double dwell = 1.0;         ///< ... held this long [s]
  double ramp_rate = 0.5;     ///< speed scale increase per second [1/s]
  /// Stop when the arm's measured speed toward the person exceeds v_max(d) by more than this [m/s]
  /// (d < S_p(v_r)): the lag of a robot following a lowered scale within its reaction time.
  double overspeed_tolerance = 0.1;
};

struct FaultParams {
  double frame_period = 1.0 / 30.0;    ///< [s]
  double max_missed_periods = 3.0;     ///< frame timeout = this * frame_period
  double min_valid_fraction = 0.5;     ///< [0, 1]
  double processing_deadline = 0.020;  ///< [s]
  double robot_state_max_age = 0.05;   ///< [s]
};

/// An axis-aligned box in the robot's base frame [m]. Empty (all 0, the default): not set.
struct Box {
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0, z_min = 0, z_max = 0;
  bool empty() const noexcept { return !(x_max > x_min && y_max > y_min && z_max > z_min); }
  bool contains(const ur::Vec3& p) const noexcept {
    return p[0] >= x_min && p[0] <= x_max && p[1] >= y_min && p[1] <= y_max && p[2] >= z_min && p[2] <= z_max;
  }
};

struct MonitorConfig {
  Intrinsics intrinsics{};
  ur::Transform camera_to_base{};      ///< x_base = R x_camera + p (from the calibration)
  DepthUnit unit = DepthUnit::RawDisparity;
  int width = kDepthWidth;
  int height = kDepthHeight;
  ur::Model model = ur::Model::UR10;
  ur::Vec6 tcp{};                      ///< TCP offset in the flange frame [m, rad]
  double tool_radius = 0;              ///< > 0: a tool capsule flange->TCP is part of the arm [m]
  SeparationParams separation{};
  SensorParams sensor{};               ///< sensor.calibration_residual is required
  FilterParams filter{};
  /// The watched volume (base frame): inside it, the space the camera cannot see behind the learned
  /// background (furniture, pillars: along each background pixel's ray from just behind its depth to where
  /// the ray leaves the box) counts as occupied. The floor and the walls bound it, so their shadows fall
  /// outside. Empty: not watched (only the space behind foreground objects counts).
  Box monitored_space{};
  ZoneParams zones{};
  FaultParams faults{};
};

/// Throws std::invalid_argument (field, value, limit) for any bad field.
void validate(const MonitorConfig& config);

/// One decision. Distances in the base frame [m], speeds [m/s].
struct SafetyResult {
  std::uint64_t frame_seq = 0;
  std::int64_t frame_stamp_ns = 0;
  std::int64_t stamp_ns = 0;               ///< the `now` it was computed at
  double min_distance = std::numeric_limits<double>::infinity();   ///< arm surface to nearest occupied point
  double sensor_uncertainty = 0;           ///< Z_d used at that point (includes the calibration residual)
  double protective_distance = 0;          ///< S_p at the current v_r
  double max_speed = 0;                    ///< v_max(min_distance)
  double robot_speed = 0;                  ///< v_r: the arm's speed toward the person (or its largest point speed if nobody)
  double person_speed = 0;                 ///< v_h used
  double speed_scale = 0;                  ///< what the executor must apply [0, 1]
  Zone zone = Zone::Stop;
  Reason reason = Reason::WaitingForFrame;
  Fault fault = Fault::None;               ///< != None: latched
  bool sensor_ok = false;
  double valid_fraction = 0;
  double processing_time = 0;              ///< [s]
  int foreground_pixels = 0;               ///< after background removal, before the self-filter
  int arm_pixels = 0;                      ///< removed by the self-filter
  int occupied_cells = 0;                  ///< cells that count
  bool closest_occluded = false;           ///< the nearest occupied point is hidden space, not a surface
  bool closest_unobserved = false;         ///< ... hidden behind the background (monitored_space)
  int unobserved_cells = 0;                ///< static cells of unobserved space (monitored_space)
  ur::Vec3 closest_point{};                ///< nearest occupied point (base frame)
  ur::Vec3 closest_arm_point{};            ///< nearest point on the arm's capsule axes (base frame)
  int closest_capsule = -1;                ///< 0..7 ur::capsule_name, 8 the tool
  char reason_text[160] = "waiting for the first frame";
};

/// The setup report (finish_background, unobserved_report): how near the space the camera cannot see comes
/// to the arm. Distances in the base frame [m].
struct UnobservedReport {
  bool watched = false;             ///< a monitored_space is set
  int cells = 0;                    ///< cells of unobserved space in the box (after finish_background)
  double volume = 0;                ///< their volume, approximately [m^3]
  double distance_to_arm = std::numeric_limits<double>::infinity();     ///< to the arm's capsules at the pose
  double distance_to_reach = std::numeric_limits<double>::infinity();   ///< to the reach sphere (shoulder, arm.reach)
  double sensor_uncertainty = 0;    ///< Z_d of the nearest cell
  double protective_distance = 0;   ///< S_p at robot_max_speed for that cell (v_h by its distance)
  double max_speed = 0;             ///< v_max(distance_to_arm) [m/s]
  bool within_protective = false;   ///< distance_to_arm <= S_p at robot_max_speed: the arm will be slowed / stopped
  ur::Vec3 point{};                 ///< nearest unobserved point
  int capsule = -1;                 ///< nearest capsule
  char text[512] = "no monitored_space: space hidden behind furniture is not watched";
};

class SafetyMonitor {
 public:
  /// Validates (throws std::invalid_argument) and allocates every buffer.
  explicit SafetyMonitor(const MonitorConfig& config, std::int64_t now_ns = 0);

  const MonitorConfig& config() const noexcept { return cfg_; }
  const Separation& separation() const noexcept { return sep_; }

  // ---- background model (setup) --------------------------------------------------------------------
  /// Forgets the background (process() then reports NoBackground).
  void reset_background() noexcept;
  /// Accumulates one frame of the empty workcell (nobody in view) with the arm at `robot`. Per pixel it
  /// keeps the mean of the readings away from the arm (outside the self-filter volume) and the farthest
  /// reading of all. Learn over a few arm poses (e.g. the base joint swept through its range) so that
  /// every pixel sees past the moving links. Returns false for a frame of the wrong size / unit.
  /// Allocation-free.
  bool add_background_frame(const DepthImageView& frame, const RobotState& robot) noexcept;
  /// Accumulates one frame of a background recording without robot state: a fakenect dump of the empty
  /// workcell with neither people nor the arm in view (`pbd scene FILE --background`). No self-filter: every
  /// reading is background. Returns false for a frame of the wrong size / unit. Allocation-free. Check it
  /// with robot_base_points() first: an arm in such a frame would hide whatever later stands behind it.
  bool add_empty_frame(const DepthImageView& frame) noexcept;
  /// Valid readings of `frame` on the robot's base: inside its link capsule (which no joint moves), inflated
  /// by 3 noise sigmas + one disparity step, and above the mounting plane by that much + 2 cm (the floor
  /// around the base is not the base). Near 0 when the arm is not in view; hundreds when it is.
  int robot_base_points(const DepthImageView& frame) const noexcept;
  /// Builds the per-pixel thresholds: the mean of the readings away from the arm where a pixel has
  /// background_min_frames of them; else the farthest reading seen (pixels always next to or behind the
  /// arm: the floor around the base, the base itself); else unknown (max_range: anything seen there is
  /// foreground). Throws std::invalid_argument if no frame was added.
  void finish_background();
  bool background_ready() const noexcept { return bg_ready_; }
  /// Fraction of pixels with a known background [0, 1].
  double background_coverage() const noexcept { return bg_coverage_; }
  /// Fraction of pixels whose background is only the farthest reading next to / on the arm [0, 1]: where
  /// the arm covered a pixel in every learning frame, a person behind that spot would be missed, so
  /// this should be little more than the static base's silhouette.
  double background_arm_fraction() const noexcept { return bg_arm_fraction_; }
  /// The setup report at joint positions `q` (not real-time: call at configure / activation): the nearest
  /// unobserved space in monitored_space to the arm at `q` and to its reach, and whether it is within the
  /// protective distance at robot_max_speed (then the operator should move the camera). Needs the background.
  UnobservedReport unobserved_report(const ur::Vec6& q) const noexcept;
  /// Cells of unobserved space (precomputed by finish_background): their ray segment in the base frame.
  struct StaticCell {
    ur::Vec3 near{}, far{};
    double z_d = 0;
  };
  const std::vector<StaticCell>& unobserved_cells() const noexcept { return static_cells_; }

  // ---- per frame (noexcept, allocation-free) --------------------------------------------------------
  /// Processes one frame with the robot state at `now_ns`. A frame whose seq is not above the last one
  /// or which is older than the frame timeout is not fresh: it is ignored (the returned result is the
  /// previous decision refreshed by tick()).
  const SafetyResult& process(const DepthImageView& frame, const RobotState& robot, std::int64_t now_ns) noexcept;
  /// Between frames: frame timeout and robot-state freshness, dwell and ramp progress.
  const SafetyResult& tick(const RobotState& robot, std::int64_t now_ns) noexcept;
  /// Clears a latched fault (an operator's explicit restart). The zone restarts at Stop, the frame
  /// timeout counts from now.
  void restart(std::int64_t now_ns) noexcept;
  bool latched() const noexcept { return fault_ != Fault::None; }
  const SafetyResult& last() const noexcept { return out_; }

  /// Processing-time clock (default: CLOCK_MONOTONIC). Tests inject a fake one.
  using ClockFn = std::int64_t (*)(void* context);
  void set_processing_clock(ClockFn clock, void* context) noexcept { clock_ = clock; clock_ctx_ = context; }

  /// The per-pixel classification of the last processed frame: 0 none/invalid/background, 1 person
  /// (counts), 2 arm (self-filtered). For tests and debugging views.
  const std::vector<std::uint8_t>& last_labels() const noexcept { return labels_; }

 private:
  struct Cell {
    float z_near;
    float z_far;
    int count;
  };
  struct Geometry {
    double distance = std::numeric_limits<double>::infinity();
    double z_d = 0;
    double effective = std::numeric_limits<double>::infinity();   // distance - z_d
    bool occluded = false;
    bool unobserved = false;   // a static cell (behind the background)
    ur::Vec3 point{}, arm_point{};
    int capsule = -1;
  };
  void arm_capsules(const ur::Vec6& q, std::array<ur::Capsule, 9>& out) const noexcept;
  void build_static_cells();
  bool frame_ok(const DepthImageView& frame) const noexcept;
  bool robot_fresh(const RobotState& robot, std::int64_t now_ns) const noexcept;
  void latch(Fault fault, std::int64_t now_ns, double value, double limit) noexcept;
  Zone zone_for(double distance, double z_d, double v_r) const noexcept;
  void decide(std::int64_t now_ns) noexcept;
  double robot_speed_toward(const RobotState& robot, const ur::Vec3& direction, bool any_direction) const noexcept;
  std::int64_t clock_now() const noexcept;

  MonitorConfig cfg_;
  Separation sep_;
  const ur::Arm* arm_;
  int n_capsules_ = 8;
  int cells_x_ = 0, cells_y_ = 0;
  std::vector<float> ray_x_, ray_y_;              // (u - cx) / fx per column, (v - cy) / fy per row
  std::vector<std::uint16_t> threshold_;          // foreground <=> value < threshold (valid values)
  std::vector<float> far_;                        // background depth (or max_range) [m]
  std::vector<float> bg_sum_;
  std::vector<std::uint16_t> bg_count_;
  std::vector<float> bg_max_;                     // farthest reading of all (arm or not) [m]
  std::vector<Cell> cells_;
  std::vector<StaticCell> static_cells_;          // unobserved space in monitored_space (finish_background)
  std::vector<std::uint8_t> labels_;
  std::vector<float> z_lut_;                      // value -> metres (0 invalid / out of range)
  std::uint16_t code_min_ = 0, code_max_ = 0;     // valid value range [code_min, code_max)
  int bg_frames_ = 0;
  bool bg_ready_ = false;
  double bg_coverage_ = 0;
  double bg_arm_fraction_ = 0;

  // decision state
  Geometry geom_{};
  bool have_geometry_ = false;
  double v_r_ = 0;
  Zone zone_ = Zone::Stop;
  std::int64_t up_since_ns_ = -1;
  double scale_ = 0;
  std::int64_t last_decision_ns_ = 0;
  std::int64_t last_fresh_ns_ = 0;        // now of the last fresh valid frame (or of start / restart)
  std::uint64_t last_seq_ = 0;
  bool any_frame_ = false;
  Fault fault_ = Fault::None;
  SafetyResult out_{};
  ClockFn clock_ = nullptr;
  void* clock_ctx_ = nullptr;
};

}  // namespace pbd::safety
