// pbd::view — views in Foxglove's JSON schemas (see views.hpp).
#include <pbd/view/views.hpp>

#include <pbd/lab/conversions.hpp>
#include <pbd/seds/ds.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace pbd::view {

namespace {

using json = nlohmann::json;

// JSON Schemas of the subset of Foxglove's message schemas these views write (field names and meanings as
// Foxglove documents foxglove.SceneUpdate; written here, not copied).
const char* const kSceneUpdateSchema = R"js({
  "title": "foxglove.SceneUpdate",
  "description": "An update to the entities of a 3D scene (pbd view: the subset it writes)",
  "$defs": {
    "time": {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}},
    "vector3": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}},
    "quaternion": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}},
    "pose": {"type": "object", "properties": {"position": {"$ref": "#/$defs/vector3"}, "orientation": {"$ref": "#/$defs/quaternion"}}},
    "color": {"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}},
    "line": {"type": "object", "properties": {
      "type": {"type": "integer", "description": "0 line strip, 1 line loop, 2 line list"},
      "pose": {"$ref": "#/$defs/pose"}, "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
      "points": {"type": "array", "items": {"$ref": "#/$defs/vector3"}}, "color": {"$ref": "#/$defs/color"},
      "colors": {"type": "array", "items": {"$ref": "#/$defs/color"}}, "indices": {"type": "array", "items": {"type": "integer"}}}},
    "sphere": {"type": "object", "properties": {"pose": {"$ref": "#/$defs/pose"}, "size": {"$ref": "#/$defs/vector3"}, "color": {"$ref": "#/$defs/color"}}},
    "text": {"type": "object", "properties": {"pose": {"$ref": "#/$defs/pose"}, "billboard": {"type": "boolean"}, "font_size": {"type": "number"},
      "scale_invariant": {"type": "boolean"}, "color": {"$ref": "#/$defs/color"}, "text": {"type": "string"}}},
    "entity": {"type": "object", "properties": {
      "timestamp": {"$ref": "#/$defs/time"}, "frame_id": {"type": "string"}, "id": {"type": "string"},
      "lifetime": {"$ref": "#/$defs/time"}, "frame_locked": {"type": "boolean"},
      "metadata": {"type": "array", "items": {"type": "object", "properties": {"key": {"type": "string"}, "value": {"type": "string"}}}},
      "arrows": {"type": "array", "items": {"type": "object"}}, "cubes": {"type": "array", "items": {"type": "object"}},
      "spheres": {"type": "array", "items": {"$ref": "#/$defs/sphere"}}, "cylinders": {"type": "array", "items": {"type": "object"}},
      "lines": {"type": "array", "items": {"$ref": "#/$defs/line"}}, "triangles": {"type": "array", "items": {"type": "object"}},
      "texts": {"type": "array", "items": {"$ref": "#/$defs/text"}}, "models": {"type": "array", "items": {"type": "object"}}}}
  },
  "type": "object",
  "properties": {
    "deletions": {"type": "array", "items": {"type": "object", "properties": {
      "timestamp": {"$ref": "#/$defs/time"}, "type": {"type": "integer", "description": "0 matching id, 1 all"}, "id": {"type": "string"}}}},
    "entities": {"type": "array", "items": {"$ref": "#/$defs/entity"}}
  }
})js";

const char* const kSafetySchema = R"js({
  "title": "pbd.view.Safety",
  "description": "The safety monitor's verdict (safety/status), for plots and indicators",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
    "robot_id": {"type": "string"},
    "monitor": {"type": "string"},
    "person_seen": {"type": "boolean", "description": "false: nobody in view (min_distance_m is then null)"},
    "min_distance_m": {"type": ["number", "null"], "description": "smallest person-robot distance [m]"},
    "protective_distance_m": {"type": "number", "description": "protective separation distance at the current speed [m]"},
    "max_speed_m_s": {"type": "number", "description": "largest safe robot speed [m/s]"},
    "speed_scale": {"type": "number", "description": "speed scale the executor applies [0, 1]"},
    "zone": {"type": "string", "enum": ["CLEAR", "SLOW", "STOP"]},
    "zone_level": {"type": "integer", "description": "0 clear, 1 slow, 2 stop"},
    "sensor_ok": {"type": "boolean"},
    "reason": {"type": "string"}
  }
})js";

const char* const kExecutorSchema = R"js({
  "title": "pbd.view.Executor",
  "description": "The DS policy executor's state (executor/status), for plots and indicators",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
    "robot_id": {"type": "string"},
    "executor": {"type": "string"},
    "state": {"type": "string", "enum": ["IDLE", "RUNNING", "CONVERGED", "HELD_BY_SAFETY", "STALE_INPUT", "ERROR", "CHECKING", "LATCHED", "UNKNOWN"]},
    "state_code": {"type": "integer"},
    "model": {"type": "string"},
    "distance_to_target_m": {"type": "number"},
    "commanded_speed_m_s": {"type": "number"},
    "speed_scale": {"type": "number"},
    "commands": {"type": "integer"},
    "reason": {"type": "string"}
  }
})js";

json time_json(int64_t ns) {
  if (ns < 0) ns = 0;
  return {{"sec", ns / 1000000000}, {"nsec", ns % 1000000000}};
}
json vec(const Eigen::Vector3d& p) { return {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}}; }
json color(double r, double g, double b, double a = 1.0) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }
json pose_at(const Eigen::Vector3d& p) {
  return {{"position", vec(p)}, {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}, {"w", 1.0}}}};
}
json identity_pose() { return pose_at(Eigen::Vector3d::Zero()); }

json entity(const std::string& id, const std::string& frame, int64_t time_ns) {
  return {{"timestamp", time_json(time_ns)}, {"frame_id", frame}, {"id", id}, {"lifetime", time_json(0)},
          {"frame_locked", false}, {"metadata", json::array()}, {"arrows", json::array()},
          {"cubes", json::array()}, {"spheres", json::array()}, {"cylinders", json::array()},
          {"lines", json::array()}, {"triangles", json::array()}, {"texts", json::array()},
          {"models", json::array()}};
}
json line_strip(const std::vector<Eigen::Vector3d>& pts, double thickness, const json& c) {
  json points = json::array();
  for (const auto& p : pts) points.push_back(vec(p));
  return {{"type", 0}, {"pose", identity_pose()}, {"thickness", thickness}, {"scale_invariant", false},
          {"points", std::move(points)}, {"color", c}, {"colors", json::array()}, {"indices", json::array()}};
}
json sphere(const Eigen::Vector3d& p, double d, const json& c) {
  return {{"pose", pose_at(p)}, {"size", vec(Eigen::Vector3d(d, d, d))}, {"color", c}};
}
json text(const Eigen::Vector3d& p, const std::string& t, const json& c) {
  return {{"pose", pose_at(p)}, {"billboard", true}, {"font_size", 14.0}, {"scale_invariant", true}, {"color", c},
          {"text", t}};
}
/// A SceneUpdate that first deletes every entity of the channel, then has `entities` (so an update replaces).
std::string scene_update(int64_t time_ns, json entities, bool delete_all) {
  json del = json::array();
  if (delete_all) del.push_back({{"timestamp", time_json(time_ns)}, {"type", 1}, {"id", ""}});
  return json{{"deletions", std::move(del)}, {"entities", std::move(entities)}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}
json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Colours of demonstrations by index (distinct, colour-blind friendly set).
json demo_color(int32_t index) {
  static const double k[6][3] = {{0.00, 0.45, 0.70}, {0.34, 0.71, 0.91}, {0.00, 0.62, 0.45},
                                 {0.80, 0.47, 0.65}, {0.94, 0.89, 0.26}, {0.60, 0.60, 0.60}};
  const auto& c = k[static_cast<size_t>(std::abs(index)) % 6];
  return color(c[0], c[1], c[2], 0.9);
}

const char* executor_state_name(pbd::msg::ExecutorState s) {
  switch (s) {
    case pbd::msg::EXECUTOR_IDLE: return "IDLE";
    case pbd::msg::EXECUTOR_RUNNING: return "RUNNING";
    case pbd::msg::EXECUTOR_CONVERGED: return "CONVERGED";
    case pbd::msg::EXECUTOR_HELD_BY_SAFETY: return "HELD_BY_SAFETY";
    case pbd::msg::EXECUTOR_STALE_INPUT: return "STALE_INPUT";
    case pbd::msg::EXECUTOR_ERROR: return "ERROR";
    case pbd::msg::EXECUTOR_CHECKING: return "CHECKING";
    case pbd::msg::EXECUTOR_LATCHED: return "LATCHED";
  }
  return "UNKNOWN";
}

const char* zone_name(pbd::msg::SafetyZone z) {
  switch (z) {
    case pbd::msg::ZONE_CLEAR: return "CLEAR";
    case pbd::msg::ZONE_SLOW: return "SLOW";
    case pbd::msg::ZONE_STOP: return "STOP";
  }
  return "STOP";
}

bool finite(const Eigen::Vector3d& p) { return p.allFinite(); }

}  // namespace

const std::vector<ViewSpec>& view_specs() {
  static const std::vector<ViewSpec> specs = {
      {ViewId::TcpPath, "view/tcp_path", "foxglove.SceneUpdate", kSceneUpdateSchema, true},
      {ViewId::Demonstrations, "view/demonstrations", "foxglove.SceneUpdate", kSceneUpdateSchema, true},
      {ViewId::Model, "view/model", "foxglove.SceneUpdate", kSceneUpdateSchema, true},
      {ViewId::Target, "view/target", "foxglove.SceneUpdate", kSceneUpdateSchema, true},
      {ViewId::Safety, "view/safety", "pbd.view.Safety", kSafetySchema, true},
      {ViewId::Executor, "view/executor", "pbd.view.Executor", kExecutorSchema, true},
  };
  return specs;
}

void validate(const ViewOptions& o) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("view options: " + what); };
  if (o.tcp_path_points < 2 || o.tcp_path_points > 100000)
    bad("tcp_path_points = " + std::to_string(o.tcp_path_points) + " outside 2..100000");
  if (!(o.tcp_path_step_m > 0) || !std::isfinite(o.tcp_path_step_m))
    bad("tcp_path_step_m = " + std::to_string(o.tcp_path_step_m) + " must be > 0");
  if (!(o.tcp_period_s >= 0) || !std::isfinite(o.tcp_period_s))
    bad("tcp_period_s = " + std::to_string(o.tcp_period_s) + " must be >= 0");
  if (o.streamline_seeds < 1 || o.streamline_seeds > 50)
    bad("streamline_seeds = " + std::to_string(o.streamline_seeds) + " outside 1..50");
  if (!(o.streamline_dt_s > 0) || !std::isfinite(o.streamline_dt_s))
    bad("streamline_dt_s = " + std::to_string(o.streamline_dt_s) + " must be > 0");
  if (o.streamline_max_points < 2 || o.streamline_max_points > 10000)
    bad("streamline_max_points = " + std::to_string(o.streamline_max_points) + " outside 2..10000");
  if (!(o.plane_margin >= 0 && o.plane_margin <= 10))
    bad("plane_margin = " + std::to_string(o.plane_margin) + " outside 0..10");
  if (o.demo_max_points < 2 || o.demo_max_points > 100000)
    bad("demo_max_points = " + std::to_string(o.demo_max_points) + " outside 2..100000");
}

std::optional<Plane> fit_plane(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);   // eigenvalues ascending
  Plane pl;
  pl.origin = mean;
  pl.u = es.eigenvectors().col(2).normalized();
  pl.normal = es.eigenvectors().col(0).normalized();
  pl.v = pl.normal.cross(pl.u).normalized();
  pl.a_min = pl.b_min = std::numeric_limits<double>::infinity();
  pl.a_max = pl.b_max = -std::numeric_limits<double>::infinity();
  for (const auto& p : points) {
    const double a = (p - mean).dot(pl.u), b = (p - mean).dot(pl.v);
    pl.a_min = std::min(pl.a_min, a);
    pl.a_max = std::max(pl.a_max, a);
    pl.b_min = std::min(pl.b_min, b);
    pl.b_max = std::max(pl.b_max, b);
  }
  pl.fitted = true;
  return pl;
}

Views::Views(ViewOptions options) : o_(std::move(options)) { validate(o_); }
Views::~Views() = default;

void Views::robot_state(const pbd::msg::RobotState& m, int64_t time_ns, std::vector<ViewMessage>& out) {
  const auto& p = m.tcp_pose().position();
  const Eigen::Vector3d x(p.x(), p.y(), p.z());
  if (!finite(x)) return;
  if (path_.empty() || (x - path_.back()).norm() >= o_.tcp_path_step_m) {
    path_.push_back(x);
    while (path_.size() > o_.tcp_path_points) path_.pop_front();
  }
  if (tcp_emitted_ && time_ns - last_tcp_emit_ns_ < static_cast<int64_t>(o_.tcp_period_s * 1e9)) return;
  tcp_emitted_ = true;
  last_tcp_emit_ns_ = time_ns;
  json e = entity("tcp_path", o_.frame, time_ns);
  const std::vector<Eigen::Vector3d> pts(path_.begin(), path_.end());
  if (pts.size() >= 2) e["lines"].push_back(line_strip(pts, 0.004, color(1.0, 0.55, 0.0, 1.0)));
  json tcp = entity("tcp", o_.frame, time_ns);
  tcp["spheres"].push_back(sphere(x, 0.025, m.freedrive() ? color(0.2, 0.8, 0.2) : color(1.0, 0.55, 0.0)));
  if (m.freedrive()) tcp["texts"].push_back(text(x + Eigen::Vector3d(0, 0, 0.05), "freedrive", color(0.2, 0.8, 0.2)));
  json list = json::array({std::move(e), std::move(tcp)});
  out.push_back({ViewId::TcpPath, scene_update(time_ns, std::move(list), true)});
}

void Views::demonstration(const pbd::msg::Demonstration& m, int64_t time_ns, std::vector<ViewMessage>& out) {
  const size_t dim = m.dim(), n = m.length();
  if (m.frame() == "joints" || dim < 2 || n == 0 || m.positions().size() < n * dim) return;   // not task space
  std::vector<Eigen::Vector3d> pts;
  const size_t step = std::max<size_t>(1, (n + o_.demo_max_points - 1) / o_.demo_max_points);
  for (size_t i = 0; i < n; i += step) {
    const double* q = m.positions().data() + i * dim;
    Eigen::Vector3d x(q[0], q[1], dim >= 3 ? q[2] : 0.0);
    if (finite(x)) pts.push_back(x);
  }
  const double* last = m.positions().data() + (n - 1) * dim;
  const Eigen::Vector3d xe(last[0], last[1], dim >= 3 ? last[2] : 0.0);
  if ((n - 1) % step != 0 && finite(xe)) pts.push_back(xe);
  demos_[{m.dataset(), m.index()}] = std::move(pts);
  emit_demos(time_ns, out);
  if (have_model_) emit_model(time_ns, out);   // the demonstration plane may have changed
}

void Views::emit_demos(int64_t time_ns, std::vector<ViewMessage>& out) const {
  json list = json::array();
  for (const auto& [key, pts] : demos_) {
    json e = entity("demo/" + key.first + "/" + std::to_string(key.second), o_.frame, time_ns);
    e["metadata"].push_back({{"key", "dataset"}, {"value", key.first}});
    e["metadata"].push_back({{"key", "index"}, {"value", std::to_string(key.second)}});
    if (pts.size() >= 2) e["lines"].push_back(line_strip(pts, 0.003, demo_color(key.second)));
    if (!pts.empty()) e["spheres"].push_back(sphere(pts.front(), 0.015, demo_color(key.second)));
    list.push_back(std::move(e));
  }
  out.push_back({ViewId::Demonstrations, scene_update(time_ns, std::move(list), true)});
}

void Views::model(const pbd::msg::DsModel& m, int64_t time_ns, std::vector<ViewMessage>& out) {
  model_name_ = m.name();
  model_dataset_ = m.dataset();
  have_model_ = true;
  ds_.reset();
  try {
    const pbd::seds::ModelFile f = pbd::lab::from_msg(m);
    if (f.model.frame == "joints" || f.model.d < 2 || f.model.d > 3) {
      model_note_ = "model `" + m.name() + "` has dimension " + std::to_string(f.model.d) + " (frame `" +
                    f.model.frame + "`): streamlines are drawn for task-space models of dimension 2 or 3";
    } else {
      ds_ = std::make_unique<pbd::seds::DsEvaluator>(f.model);
      if (!target_) {
        const auto& t = f.model.target;
        target_ = Eigen::Vector3d(t(0), t(1), f.model.d >= 3 ? t(2) : 0.0);
      } else {
        Eigen::VectorXd t(f.model.d);
        for (int i = 0; i < f.model.d; ++i) t(i) = (*target_)(i);
        ds_->set_target(t);
      }
      model_note_.clear();
    }
  } catch (const std::exception& e) {
    model_note_ = "model `" + m.name() + "` not drawn: " + e.what();
  }
  emit_model(time_ns, out);
  emit_target(time_ns, out);
}

void Views::target(const pbd::msg::Target& m, int64_t time_ns, std::vector<ViewMessage>& out) {
  const auto& p = m.position();
  if (p.size() < 2) return;
  const Eigen::Vector3d t(p[0], p[1], p.size() >= 3 ? p[2] : 0.0);
  if (!finite(t)) return;
  target_ = t;
  if (ds_) {
    Eigen::VectorXd x(ds_->dim());
    for (int i = 0; i < ds_->dim(); ++i) x(i) = t(i);
    ds_->set_target(x);
    emit_model(time_ns, out);
  }
  emit_target(time_ns, out);
}

void Views::compute_streamlines() {
  streamlines_.clear();
  plane_.reset();
  if (!ds_) return;
  // the demonstration plane: the model's dataset's demonstrations, else every demonstration
  std::vector<Eigen::Vector3d> pts;
  for (const auto& [key, d] : demos_)
    if (key.first == model_dataset_) pts.insert(pts.end(), d.begin(), d.end());
  if (pts.size() < 3)
    for (const auto& [key, d] : demos_) pts.insert(pts.end(), d.begin(), d.end());
  const int dim = ds_->dim();
  const Eigen::Vector3d target = target_.value_or(Eigen::Vector3d::Zero());
  std::optional<Plane> pl = dim == 3 ? fit_plane(pts) : std::nullopt;
  if (!pl) {   // no demonstrations (or a planar model): the horizontal plane through the target, 0.5 m around it
    Plane h;
    h.origin = target;
    h.a_min = h.b_min = -0.25;
    h.a_max = h.b_max = 0.25;
    if (dim == 2 && pts.size() >= 1) {
      for (const auto& p : pts) {
        h.a_min = std::min(h.a_min, p.x() - target.x());
        h.a_max = std::max(h.a_max, p.x() - target.x());
        h.b_min = std::min(h.b_min, p.y() - target.y());
        h.b_max = std::max(h.b_max, p.y() - target.y());
      }
    }
    pl = h;
  }
  // a degenerate direction (collinear demonstrations) gets half the long extent
  const double ea = pl->a_max - pl->a_min, eb = pl->b_max - pl->b_min;
  if (eb < 0.1 * ea) {
    const double mid = 0.5 * (pl->b_min + pl->b_max);
    pl->b_min = mid - 0.25 * ea;
    pl->b_max = mid + 0.25 * ea;
  }
  plane_ = pl;
  const double ma = o_.plane_margin * (pl->a_max - pl->a_min), mb = o_.plane_margin * (pl->b_max - pl->b_min);
  const double a0 = pl->a_min - ma, a1 = pl->a_max + ma, b0 = pl->b_min - mb, b1 = pl->b_max + mb;
  const int n = o_.streamline_seeds;
  const double h = o_.streamline_dt_s;
  // in-plane field: the model's velocity at the plane point, projected on the plane
  Eigen::VectorXd x(dim), xd(dim);
  auto field = [&](const Eigen::Vector2d& ab) -> Eigen::Vector2d {
    const Eigen::Vector3d p = pl->origin + ab(0) * pl->u + ab(1) * pl->v;
    for (int i = 0; i < dim; ++i) x(i) = p(i);
    ds_->velocity(x, xd);
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    for (int i = 0; i < dim; ++i) f(i) = xd(i);
    return {f.dot(pl->u), f.dot(pl->v)};
  };
  const Eigen::Vector3d tp = target - pl->normal * (target - pl->origin).dot(pl->normal);   // target on the plane
  const double stop = 1e-3 + 1e-3 * std::max(a1 - a0, b1 - b0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      Eigen::Vector2d ab(n == 1 ? 0.5 * (a0 + a1) : a0 + (a1 - a0) * i / (n - 1),
                         n == 1 ? 0.5 * (b0 + b1) : b0 + (b1 - b0) * j / (n - 1));
      std::vector<Eigen::Vector3d> line;
      for (size_t s = 0; s < o_.streamline_max_points; ++s) {
        const Eigen::Vector3d p = pl->origin + ab(0) * pl->u + ab(1) * pl->v;
        if (!finite(p)) break;
        line.push_back(p);
        if ((p - tp).norm() < stop) break;
        const Eigen::Vector2d k1 = field(ab), k2 = field(ab + 0.5 * h * k1), k3 = field(ab + 0.5 * h * k2),
                              k4 = field(ab + h * k3);
        const Eigen::Vector2d step = h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
        if (!step.allFinite() || step.norm() < 1e-9) break;
        ab += step;
      }
      if (line.size() >= 2) streamlines_.push_back(std::move(line));
    }
  }
}

void Views::emit_model(int64_t time_ns, std::vector<ViewMessage>& out) {
  compute_streamlines();
  json e = entity("model/" + model_name_, o_.frame, time_ns);
  e["metadata"].push_back({{"key", "model"}, {"value", model_name_}});
  e["metadata"].push_back({{"key", "dataset"}, {"value", model_dataset_}});
  for (const auto& l : streamlines_) e["lines"].push_back(line_strip(l, 0.0015, color(0.55, 0.55, 0.6, 0.8)));
  if (!model_note_.empty() && target_)
    e["texts"].push_back(text(*target_ + Eigen::Vector3d(0, 0, 0.08), model_note_, color(0.9, 0.3, 0.3)));
  out.push_back({ViewId::Model, scene_update(time_ns, json::array({std::move(e)}), true)});
}

void Views::emit_target(int64_t time_ns, std::vector<ViewMessage>& out) const {
  if (!target_) return;
  json e = entity("target", o_.frame, time_ns);
  e["spheres"].push_back(sphere(*target_, 0.03, color(0.85, 0.1, 0.1, 0.9)));
  e["texts"].push_back(text(*target_ + Eigen::Vector3d(0, 0, 0.05), "target", color(0.85, 0.1, 0.1)));
  out.push_back({ViewId::Target, scene_update(time_ns, json::array({std::move(e)}), true)});
}

void Views::safety(const pbd::msg::SafetyStatus& m, int64_t time_ns, std::vector<ViewMessage>& out) {
  const bool seen = std::isfinite(m.min_distance());
  json j = {{"timestamp", time_json(time_ns)},
            {"robot_id", m.robot_id()},
            {"monitor", m.monitor()},
            {"person_seen", seen},
            {"min_distance_m", finite_or_null(m.min_distance())},
            {"protective_distance_m", finite_or_null(m.protective_distance())},
            {"max_speed_m_s", finite_or_null(m.max_speed())},
            {"speed_scale", finite_or_null(m.speed_scale())},
            {"zone", zone_name(m.zone())},
            {"zone_level", static_cast<int>(m.zone())},
            {"sensor_ok", m.sensor_ok()},
            {"reason", m.reason()}};
  out.push_back({ViewId::Safety, j.dump(-1, ' ', false, json::error_handler_t::replace)});
}

void Views::executor(const pbd::msg::ExecutorStatus& m, int64_t time_ns, std::vector<ViewMessage>& out) {
  json j = {{"timestamp", time_json(time_ns)},
            {"robot_id", m.robot_id()},
            {"executor", m.executor()},
            {"state", executor_state_name(m.state())},
            {"state_code", static_cast<int>(m.state())},
            {"model", m.model_name()},
            {"distance_to_target_m", finite_or_null(m.distance_to_target())},
            {"commanded_speed_m_s", finite_or_null(m.commanded_speed())},
            {"speed_scale", finite_or_null(m.speed_scale())},
            {"commands", m.commands()},
            {"reason", m.reason()}};
  out.push_back({ViewId::Executor, j.dump(-1, ' ', false, json::error_handler_t::replace)});
}

}  // namespace pbd::view
