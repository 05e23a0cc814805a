// pbd::preprocessor — the DDS-free logic of the preprocessor: raw demonstrations (demos/raw, one per dataset + index)
// in, the learning core's training set (demos/processed) out, with pbd::seds preprocessing (preprocess.hpp: trimming,
// resampling, velocities, target, scale). Demonstrations of unequal lengths need nothing special.
//
//   Preprocessor pre(config);                     // throws std::invalid_argument naming a bad parameter
//   pre.add(raw);                                 // a demos/raw sample (same dataset + index replaces)
//   pre.remove(dataset, index);                   // a disposed instance
//   Result r = pre.process(dataset);              // never throws: refusals by index, the rest go through
//   if (r.ok) publish(r.message);                 // TrainingSetMsg maps 1:1 to the IDL TrainingSet
//
// Input::Joints (parameter `input: joints`): the demonstrations' joint positions (Demonstration.joints, N × 6) are
// the trajectory instead of `positions`: dim 6, units "rad", frame "joints" (kJointFrame), recorded velocities
// ignored (they are the TCP's); everything below then applies in joint space (max_end_distance in rad).
//
// Refusals (Result::refused, each with the demo index, the reason and a sentence naming the value and limit):
//   wrong dimension (dim differs from expected_dim, or from the most common one among the dataset's demos when
//   expected_dim = 0), bad layout (array sizes do not match length × dim), too short (< min_points samples),
//   non-finite values (time, position or velocity; the sample named), time going backwards (equal consecutive stamps
//   are allowed by the IDL: the later sample is dropped), other units or frame than the majority, ends far from the
//   others (the end point farther than max_end_distance [units] from the coordinate-wise median of the other checked
//   demos' end points), and anything the learning core's preprocessing refuses for that demo alone (e.g. a demo that
//   does not move when trimming is on). The remaining demos are preprocessed together (the target is their mean end
//   point unless given). Fewer than min_demos left: Result::ok is false and the message says why.
#pragma once

#include <pbd/seds/preprocess.hpp>
#include <pbd/seds/types.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace pbd::preprocessor {

/// A demos/raw sample (the IDL Demonstration, 1:1). Sample-major arrays: element (i, c) at i*dim + c.
struct RawDemo {
  std::string dataset;
  int32_t index = 0;
  std::string robot_id;
  std::string frame = "base";
  std::string units = "m";
  uint32_t dim = 0;
  uint32_t length = 0;
  int64_t start_stamp_ns = 0;
  std::vector<double> time_s;        ///< length values [s], non-decreasing
  std::vector<double> positions;     ///< length × dim [units]
  std::vector<double> velocities;    ///< length × dim [units/s], or empty
  std::string source;
  std::vector<double> joints;        ///< length × 6 joint positions [rad] on the same samples, or empty
};

/// The demos/processed sample (the IDL TrainingSet, 1:1).
struct TrainingSetMsg {
  std::string dataset;
  std::string frame = "base";
  std::string units = "m";
  uint32_t dim = 0;
  std::vector<uint32_t> lengths;     ///< samples per demonstration
  std::vector<int32_t> demo_indices; ///< RawDemo::index of each, same order
  std::vector<double> time_s;        ///< per sample, from the start of its demonstration [s]
  std::vector<double> positions;     ///< relative to the target [units], sum(lengths) × dim
  std::vector<double> velocities;    ///< [units/s], same layout
  std::vector<double> target;        ///< attractor [units], dim values
  double dt_s = 0;                   ///< resampling period [s] (mean over demos), 0 if not resampled in time
  std::vector<std::pair<std::string, std::string>> preprocessing;   ///< steps and settings, in order
  int64_t stamp_ns = 0;
};

/// What a demonstration's trajectory is taken from.
enum class Input {
  Positions,   ///< RawDemo::positions (dim, units and frame as recorded: the TCP position for a robot's demos)
  Joints       ///< RawDemo::joints: d = 6, units "rad", frame "joints" (a joint-space model); velocities re-estimated
};
const char* to_string(Input i);
/// "positions" / "joints"; throws std::invalid_argument naming the value otherwise.
Input parse_input(const std::string& name);

/// Frame name of joint-space data (TrainingSet / DsModel `frame` when the positions are joint positions [rad]).
inline constexpr const char* kJointFrame = "joints";

/// Parameters (the component's, 1:1).
struct PreprocessorConfig {
  Input input = Input::Positions;    ///< Joints: each demo's joint positions are its trajectory (a demo without
                                     ///< them is refused: bad layout); expected_dim must then be 0 or 6
  pbd::seds::PreprocessOptions options;   ///< the learning core's preprocessing (its end_tolerance check is replaced
                                          ///< by max_end_distance: a far demo is refused, not the whole set)
  int expected_dim = 0;              ///< 0 = the most common dimension of the dataset; else 1..7
  int min_points = 3;                ///< fewest samples of a demo, ≥ 3
  int min_demos = 1;                 ///< fewest accepted demos for a training set, ≥ 1
  double max_end_distance = 0.05;    ///< [units]; ≤ 0 = no end check
};
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const PreprocessorConfig& config);

enum class Reason { WrongDimension, BadLayout, TooShort, NonFinite, TimeBackwards, WrongUnits, WrongFrame,
                    EndsFar, Preprocessing };
const char* to_string(Reason r);

struct Refusal {
  int32_t index = 0;
  Reason reason = Reason::BadLayout;
  std::string detail;                ///< "demo 3 of angle refused: ends 0.21 m from the others' median end ..."
};

struct Result {
  bool ok = false;                   ///< a training set was made
  std::string summary;               ///< one sentence: what went through, what was refused, or why nothing
  TrainingSetMsg message;            ///< ok: the demos/processed sample
  pbd::seds::TrainingSet training;   ///< ok: the same in the learning core's (normalised) form
  std::vector<int32_t> accepted;     ///< demo indices that went through, in order
  std::vector<Refusal> refused;      ///< by index
};

/// One call: checks each demo, preprocesses the rest. Never throws (an unexpected error is Result::summary).
Result process(const std::string& dataset, const std::vector<RawDemo>& demos, const PreprocessorConfig& config);

/// Holds the raw demonstrations per dataset as they arrive (the adapter's state).
class Preprocessor {
public:
  explicit Preprocessor(PreprocessorConfig config);
  const PreprocessorConfig& config() const { return cfg_; }
  /// Adds or replaces (same dataset and index) a demonstration.
  void add(RawDemo demo);
  /// Forgets one (a disposed instance); false if unknown.
  bool remove(const std::string& dataset, int32_t index);
  size_t size(const std::string& dataset) const;
  std::vector<std::string> datasets() const;
  /// process() over the dataset's demos in index order.
  Result process(const std::string& dataset) const;

private:
  PreprocessorConfig cfg_;
  std::map<std::string, std::map<int32_t, RawDemo>> demos_;
};

/// The training set of a message for the learning core: the demos in original units (target + positions) with the
/// message's velocities as recorded velocities — what pbd::seds::train_motion takes with VelocityMethod::Recorded and
/// the message's target, so that training sees exactly the processed demos. Throws pbd::seds::Error on a malformed
/// message (sizes, dimension).
pbd::seds::DemoSet to_demo_set(const TrainingSetMsg& message);

}  // namespace pbd::preprocessor
