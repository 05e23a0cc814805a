// pbd::recorder — the DDS-free logic of the demo recorder: robot state samples and control actions in,
// demonstrations (or refusals, by demo index and with the reason) out, each accepted one written at once to a
// dataset folder in the project's CSV format (pbd::seds io.hpp).
//
//   DemoRecorder rec(config);                         // throws std::invalid_argument naming a bad parameter
//   rec.feed(sample);                                 // every robot/state sample: never throws
//   rec.control({Action::Start, "angle", -1});        // recorder/control, `pbd teach` keys
//   for (Outcome& o : rec.take_outcomes()) ...        // publish o.demo on demos/raw when o.kind == Saved
//
// Segmentation. A take starts and stops by control actions (always), and, hands-free, either
//  * TeachButton: while the teach-button bit of robot_status_bits is held (stable for button_debounce_s), or
//  * Motion: when the TCP speed (the norm of the low-passed velocity Δp/Δt, time constant speed_filter_s) stays above onset_speed for
//    onset_time_s (the take starts at the first sample of that run), and stops when it stays below still_speed
//    (< onset_speed: hysteresis) for still_time_s (the take ends at the first sample of the still run). Motion
//    onset only counts in freedrive (unless allow_outside_freedrive), so an executed motion never starts a take.
//    A motion take that ends farther than return_distance from the mean end point of the dataset's accepted
//    demonstrations is the teacher moving the arm back to the start: it is refused as ReturnMove, not recorded.
//  A manual Start always wins: a take started by control ends only by control (or a refusal condition).
//
// Refusals (checked when a take ends; Outcome::reason, Outcome::detail names the sample and value):
//   too short (fewer than min_samples or shorter than min_duration_s), too long (max_duration_s: the buffer
//   bound), a gap in the state stream (two consecutive sample times more than max_gap_s apart), time not
//   increasing, a sample outside freedrive (unless allow_outside_freedrive), a non-finite value, a protective
//   stop during the take (ends the take at once), a return move (Motion only, see above).
// A refused take does not use up its index: the next take gets the same one, so a dataset's indices stay 0..N−1.
//
// Files (dataset_dir set): <dataset_dir>/<dataset>/demo_NNNN.csv holds the TCP positions (`demo,t,x,y,z`, t from
// the first sample [s], base frame [m]: `pbd train <dataset_dir>/<dataset>` reads the folder as it is);
// joints/demo_NNNN.csv the joint positions (`x1..x6` [rad]) and orientation/demo_NNNN.csv the TCP rotation
// vectors (`x1..x3` [rad], as RTDE reports them) on the same time stamps. Each file starts with a `#` comment
// line naming what it holds (the CSV reader skips it) and is written to a temporary name and renamed, so a crash
// never leaves half a file. The next free index of a dataset counts the files already in its folder, so a
// restarted recorder does not overwrite. A discarded saved demonstration's files move to <dataset>/discarded/.
//
// Threading: not thread-safe; the adapter calls it from the component's callbacks (which never run concurrently).
// feed() reserves max_duration_s × expected_rate_hz samples per take, so it does not allocate while recording
// unless the state comes faster than expected.
#pragma once

#include <pbd/seds/types.hpp>

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace pbd::recorder {

/// One robot/state sample: the RobotState fields the recorder uses, 1:1.
struct StateSample {
  double time_s = 0;                 ///< RobotState.controller_time_s [s]: the sample clock gaps are judged on
  int64_t stamp_ns = 0;              ///< RobotState.stamp_ns [ns since the Unix epoch]
  std::array<double, 6> tcp_pose{};  ///< RobotState.tcp_pose: position [m] + rotation vector [rad], base frame
  std::array<double, 6> q{};         ///< RobotState.q [rad]
  uint32_t robot_status_bits = 0;    ///< RobotState.robot_status_bits (bit `teach_button_bit`: teach button)
  bool freedrive = false;            ///< RobotState.freedrive
  bool protective_stop = false;      ///< RobotState.protective_stop
};

/// How takes are started and stopped besides control actions.
enum class Segmentation { Manual, TeachButton, Motion };
const char* to_string(Segmentation s);
/// "manual", "teach_button", "motion"; throws std::invalid_argument otherwise.
Segmentation parse_segmentation(const std::string& name);

/// Parameters (the component's, 1:1). Lengths [m], times [s], speeds [m/s].
struct RecorderConfig {
  std::string dataset = "demo";      ///< dataset of hands-free takes and of controls that name none; non-empty
  std::string robot_id;              ///< copied into every demonstration
  std::string dataset_dir;           ///< root folder of the datasets; empty = no files
  Segmentation segmentation = Segmentation::Manual;
  bool auto_save = true;             ///< save (write + publish) each accepted take at once; false: wait for Save
  bool allow_outside_freedrive = false;  ///< accept samples taken outside freedrive
  int min_samples = 10;              ///< fewest samples of a take, ≥ 3
  double min_duration_s = 0.5;       ///< shortest take [s], ≥ 0
  double max_duration_s = 120.0;     ///< longest take [s], > min_duration_s
  double max_gap_s = 0.05;           ///< largest allowed time between consecutive samples [s], > 0
  double expected_rate_hz = 500.0;   ///< state rate the buffers are reserved for [Hz], > 0
  int teach_button_bit = 2;          ///< bit of robot_status_bits that is the teach button, 0..31
  double button_debounce_s = 0.05;   ///< the bit must hold a new value this long to count [s], ≥ 0
  double onset_speed = 0.02;         ///< Motion: speed above which motion starts [m/s], > still_speed
  double onset_time_s = 0.1;         ///< Motion: for this long [s], ≥ 0
  double still_speed = 0.005;        ///< Motion: speed below which the arm is still [m/s], > 0
  double still_time_s = 0.5;         ///< Motion: for this long [s], > 0
  double speed_filter_s = 0.03;      ///< Motion: time constant of the speed low-pass [s], ≥ 0 (0 = raw)
  double return_distance = 0.05;     ///< Motion: a take ending farther from the dataset's mean end is a return move
                                     ///< [m]; 0 = off, ≥ 0
};
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const RecorderConfig& config);

/// The segmentation parameters that every demonstration source shares (the `demo_recorder` and the
/// `vision_demo_capture` components: one declaration block, `pbd/recorder/segmentation_params.hpp`). A component's
/// parameter struct derives from it and may change the defaults in its constructor; these are RecorderConfig's.
struct SegmentationParams {
  std::string dataset = "demo";
  std::string dataset_dir;
  std::string segmentation = "manual";   ///< parse_segmentation()
  bool auto_save = true;
  int64_t min_samples = 10;
  double min_duration_s = 0.5;
  double max_duration_s = 120.0;
  double max_gap_s = 0.05;
  double onset_speed = 0.02;
  double onset_time_s = 0.1;
  double still_speed = 0.005;
  double still_time_s = 0.5;
  double speed_filter_s = 0.03;
  double return_distance = 0.05;
};
/// `base` with its segmentation fields set from `params` (the others, robot_id, allow_outside_freedrive,
/// expected_rate_hz, teach button, kept). Throws std::invalid_argument for an unknown segmentation; validate()
/// checks the rest when the recorder is constructed.
RecorderConfig recorder_config(const SegmentationParams& params, RecorderConfig base = {});

/// A recorded demonstration (the IDL Demonstration's fields, plus orientation and joints). Sample-major arrays:
/// element (sample i, coordinate c) at i*dim + c.
struct Demonstration {
  std::string dataset;
  int32_t index = 0;
  std::string robot_id;
  std::string frame = "base";
  std::string units = "m";
  int64_t start_stamp_ns = 0;        ///< stamp_ns of the first sample
  std::vector<double> time_s;        ///< from the first sample [s], N values, increasing
  std::vector<double> positions;     ///< TCP positions [m], N*3
  std::vector<double> orientations;  ///< TCP rotation vectors [rad], N*3
  std::vector<double> joints;        ///< joint positions [rad], N*6
  std::string source = "demo_recorder";
  size_t length() const { return time_s.size(); }
};

/// What a demonstration is turned into for the learning core (Demo::pos: 3×N positions or 6×N joints).
enum class Space { Tcp, Joints };
pbd::seds::Demo to_seds_demo(const Demonstration& demo, Space space = Space::Tcp);

enum class Refusal {
  None,
  TooShort,
  TooLong,
  Gap,
  TimeNotIncreasing,
  OutsideFreedrive,
  NonFinite,
  ProtectiveStop,
  ReturnMove
};
const char* to_string(Refusal r);

enum class OutcomeKind {
  Accepted,   ///< checked and kept in memory (auto_save off): waits for Save
  Saved,      ///< written (unless no dataset_dir or write_error) and to be published on demos/raw
  Refused,    ///< not kept: reason and detail say why; its index is free again
  Discarded   ///< dropped by a Discard; was_saved: its files moved to discarded/ (dispose its demos/raw instance)
};
const char* to_string(OutcomeKind k);

struct Outcome {
  OutcomeKind kind = OutcomeKind::Refused;
  std::string dataset;
  int32_t index = 0;
  Refusal reason = Refusal::None;
  std::string detail;                ///< one sentence: "demo 3 refused: gap of 0.12 s > max_gap_s 0.05 s at sample 41"
  Demonstration demo;                ///< Accepted / Saved: the demonstration; Refused: what was recorded
  std::vector<std::string> files;    ///< Saved: files written (positions, joints, orientation)
  std::string write_error;           ///< Saved: why the files could not be written (the demo is still published)
  bool was_saved = false;            ///< Discarded: it had been saved (and published) before
};

enum class Action { Start, Stop, Discard, Save };
const char* to_string(Action a);
/// "start", "stop", "discard", "save" (what `pbd teach` flags and keys map to); throws std::invalid_argument otherwise.
Action parse_action(const std::string& name);

/// A recorder/control sample, 1:1.
struct Control {
  Action action = Action::Start;
  std::string dataset;               ///< empty: RecorderConfig::dataset (Start) / the current dataset
  int32_t demo_index = -1;           ///< Start: index to record, < 0 = the next free one
};

struct ControlResult {
  bool ok = false;
  std::string message;               ///< what was done, or why nothing was
};

/// What a feed() did (the adapter drains take_outcomes() when finished is set).
struct FeedResult {
  bool recording = false;            ///< a take is in progress after this sample
  bool started = false;              ///< this sample started a take
  bool finished = false;             ///< a take ended (an outcome is waiting)
};

class DemoRecorder {
public:
  explicit DemoRecorder(RecorderConfig config);

  const RecorderConfig& config() const { return cfg_; }

  /// One state sample. Never throws (a write error is reported in the outcome).
  FeedResult feed(const StateSample& sample) noexcept;
  /// One control action. Never throws.
  ControlResult control(const Control& control) noexcept;

  /// Moves out the outcomes since the last call, oldest first.
  std::vector<Outcome> take_outcomes();

  bool recording() const { return recording_ && !tentative_; }
  const std::string& current_dataset() const { return rec_dataset_; }
  int32_t current_index() const { return rec_index_; }
  size_t samples_in_take() const { return take_.length(); }
  double filtered_speed() const { return speed_; }   ///< the Motion segmentation's speed estimate [m/s]
  /// The index the next take of `dataset` gets (counting the files in its folder too).
  int32_t next_free_index(const std::string& dataset);
  /// Demonstrations accepted and not yet saved (auto_save off).
  size_t pending() const { return pending_.size(); }

private:
  enum class Trigger { Control, Button, Motion };
  void begin(const std::string& dataset, int32_t index, Trigger trigger, bool tentative) noexcept;
  void append(const StateSample& s, bool in_freedrive) noexcept;
  void truncate(size_t n) noexcept;
  void drop() noexcept;
  void finish(Refusal forced, const std::string& forced_detail) noexcept;
  Outcome check(Demonstration&& demo, Trigger trigger) const;
  void save(Outcome& o) noexcept;
  void scan_dataset(const std::string& dataset);

  RecorderConfig cfg_;
  size_t reserve_ = 0;
  // current take
  bool recording_ = false;
  Trigger trigger_ = Trigger::Control;
  std::string rec_dataset_;
  int32_t rec_index_ = 0;
  Demonstration take_;
  std::vector<uint8_t> take_freedrive_;   // per sample: in freedrive
  double take_start_time_ = 0;
  double last_time_ = 0;
  bool protective_stop_seen_ = false;
  bool bad_time_ = false;
  size_t bad_time_sample_ = 0;
  // segmentation state
  bool have_last_ = false;
  StateSample last_{};
  double speed_ = 0;
  std::array<double, 3> vel_{};          // low-passed TCP velocity [m/s]
  bool button_ = false;                  // debounced teach button
  bool button_raw_ = false;
  double button_change_time_ = 0;
  double moving_since_ = -1;             // Motion: time the speed went above onset_speed (−1: not)
  double still_since_ = -1;              // Motion: time the speed went below still_speed while recording
  size_t still_sample_ = 0;
  bool tentative_ = false;               // the take is not confirmed yet (motion onset / button debounce)
  bool rearm_needed_ = false;            // hands-free start waits for the button released / the arm still
  size_t button_release_sample_ = 0;     // Button: samples up to the release (raw) are kept
  bool button_released_ = false;
  std::string active_dataset_;
  bool have_last_saved_ = false;
  std::string last_saved_dataset_;
  int32_t last_saved_index_ = 0;
  // datasets
  std::map<std::string, int32_t> next_index_;
  std::map<std::string, std::vector<std::array<double, 3>>> end_points_;   // accepted demos' end points
  std::vector<Outcome> pending_;
  std::vector<Outcome> out_;
};

/// Writes one demonstration into <dir>/<dataset>/ (layout above) and returns the files written. Throws
/// pbd::seds::Error if a file cannot be written.
std::vector<std::string> write_demonstration(const std::string& dir, const Demonstration& demo);
/// The file name of a demonstration index: "demo_0003.csv".
std::string demo_file_name(int32_t index);

}  // namespace pbd::recorder
