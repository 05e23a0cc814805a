// pbd::view — views that help at the robot: the lab's topics turned into channels in Foxglove's own JSON
// schemas, so Foxglove Studio's 3D, plot and indicator panels show them without a custom decoder.
// Plain C++ (IDL structs in, JSON text out); no DDS entity, no socket; tested alone.
//
//   channel                schema                 from                 shows
//   view/tcp_path          foxglove.SceneUpdate   robot/state          the TCP's path (the last tcp_path_points points,
//                                                                       one per tcp_path_step_m of motion) and the TCP
//   view/demonstrations    foxglove.SceneUpdate   demos/raw            every demonstration as a line (by dataset, index)
//   view/model             foxglove.SceneUpdate   models/ds            the learned field's streamlines on the
//                                                  (+ demos/raw,        demonstration plane (the plane fitted through
//                                                   task/target)        the model's dataset's demonstrations)
//   view/target            foxglove.SceneUpdate   task/target,         the attractor
//                                                  models/ds
//   view/safety            pbd.view.Safety        safety/status        distance, protective distance, zone, speed scale
//   view/executor          pbd.view.Executor      executor/status      state (by name), distance to target, speed
// Positions are metres in the frame `frame` ("base"); JSON times are {sec, nsec}.
#pragma once

#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Sensing.h>
#include <pbd/msg/Training.h>

#include <Eigen/Dense>

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pbd::seds {
class DsEvaluator;
}  // namespace pbd::seds

namespace pbd::view {

enum class ViewId : size_t { TcpPath, Demonstrations, Model, Target, Safety, Executor, Count };

/// One view channel: topic, Foxglove schema name and JSON Schema text; latched = a late subscriber gets the last.
struct ViewSpec {
  ViewId id;
  std::string topic;
  std::string schema_name;
  std::string schema;
  bool latched = false;
};
/// Every view, in ViewId order.
const std::vector<ViewSpec>& view_specs();

struct ViewMessage {
  ViewId view;
  std::string json;
};

struct ViewOptions {
  std::string frame = "base";          ///< frame_id of the scene entities
  size_t tcp_path_points = 1500;       ///< points kept of the TCP's path, 2..100000
  double tcp_path_step_m = 0.002;      ///< a path point per this much motion [m], > 0
  double tcp_period_s = 0.125;         ///< at most one view/tcp_path per this much time [s], >= 0
  int streamline_seeds = 6;            ///< seeds per side of the grid on the demonstration plane, 1..50
  double streamline_dt_s = 0.05;       ///< integration step of the streamlines [s], > 0
  size_t streamline_max_points = 300;  ///< points per streamline, 2..10000
  double plane_margin = 0.25;          ///< the grid reaches this fraction of the demonstrations' extent beyond it, 0..10
  size_t demo_max_points = 1000;       ///< points drawn per demonstration (evenly decimated), 2..100000
};
/// Throws std::invalid_argument naming the option, its value and the limit.
void validate(const ViewOptions& o);

/// A plane in 3-D: origin + a·u + b·v, with the extent of the points it was fitted to (in a, b).
struct Plane {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY(), normal = Eigen::Vector3d::UnitZ();
  double a_min = 0, a_max = 0, b_min = 0, b_max = 0;
  bool fitted = false;                 ///< false: no points (the horizontal plane through the target)
};
/// The least-squares plane of `points` (its normal is the direction of least spread); nullopt for fewer than 3.
std::optional<Plane> fit_plane(const std::vector<Eigen::Vector3d>& points);

class Views {
public:
  explicit Views(ViewOptions options = {});   ///< validates the options
  ~Views();
  Views(const Views&) = delete;
  Views& operator=(const Views&) = delete;

  /// Each appends the view messages the input changes to `out`; `time_ns` is the message time (ns since the epoch).
  void robot_state(const pbd::msg::RobotState& m, int64_t time_ns, std::vector<ViewMessage>& out);
  void demonstration(const pbd::msg::Demonstration& m, int64_t time_ns, std::vector<ViewMessage>& out);
  void model(const pbd::msg::DsModel& m, int64_t time_ns, std::vector<ViewMessage>& out);
  void target(const pbd::msg::Target& m, int64_t time_ns, std::vector<ViewMessage>& out);
  void safety(const pbd::msg::SafetyStatus& m, int64_t time_ns, std::vector<ViewMessage>& out);
  void executor(const pbd::msg::ExecutorStatus& m, int64_t time_ns, std::vector<ViewMessage>& out);

  /// What the views hold now (tests, logs).
  const std::deque<Eigen::Vector3d>& tcp_path() const { return path_; }
  const std::vector<std::vector<Eigen::Vector3d>>& streamlines() const { return streamlines_; }
  std::optional<Plane> plane() const { return plane_; }
  /// Why the model view shows no streamlines ("" when it shows them).
  const std::string& model_note() const { return model_note_; }
  size_t demonstrations() const { return demos_.size(); }

private:
  void emit_demos(int64_t time_ns, std::vector<ViewMessage>& out) const;
  void emit_model(int64_t time_ns, std::vector<ViewMessage>& out);
  void emit_target(int64_t time_ns, std::vector<ViewMessage>& out) const;
  void compute_streamlines();

  ViewOptions o_;
  std::deque<Eigen::Vector3d> path_;
  int64_t last_tcp_emit_ns_ = 0;
  bool tcp_emitted_ = false;
  std::map<std::pair<std::string, int32_t>, std::vector<Eigen::Vector3d>> demos_;
  std::unique_ptr<pbd::seds::DsEvaluator> ds_;
  std::string model_name_, model_dataset_, model_note_;
  bool have_model_ = false;
  std::optional<Eigen::Vector3d> target_;
  std::optional<Plane> plane_;
  std::vector<std::vector<Eigen::Vector3d>> streamlines_;
};

}  // namespace pbd::view
