// pbd::scene — the YAML scene description (see scene_file.hpp). yaml-cpp marks give the line of each key.
#include <pbd/scene/scene_file.hpp>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <stdexcept>

namespace pbd::scene {
namespace {

class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}

  [[noreturn]] void fail(const YAML::Node& n, const std::string& key, const std::string& what) const {
    std::ostringstream m;
    m << name_;
    if (n.IsDefined() && n.Mark().line >= 0) m << ":" << n.Mark().line + 1;
    m << ": key `" << key << "`: " << what;
    throw std::runtime_error(m.str());
  }

  void only(const YAML::Node& map, const std::string& where, std::initializer_list<const char*> keys) const {
    if (!map.IsMap()) fail(map, where, "must be a map");
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>();
      bool known = false;
      std::string list;
      for (const char* a : keys) {
        known = known || k == a;
        list += (list.empty() ? "" : ", ") + std::string(a);
      }
      if (!known) fail(kv.first, join(where, k), "unknown key (known: " + list + ")");
    }
  }

  static std::string join(const std::string& where, const std::string& k) { return where.empty() ? k : where + "." + k; }

  double number(const YAML::Node& n, const std::string& key, double lo, double hi) const {
    if (!n.IsScalar()) fail(n, key, "must be a number");
    double v;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, key, "`" + n.Scalar() + "` is not a number");
    }
    if (!std::isfinite(v)) fail(n, key, "must be finite");
    if (v < lo) fail(n, key, "value " + n.Scalar() + " is below the minimum " + fmt(lo));
    if (v > hi) fail(n, key, "value " + n.Scalar() + " is above the maximum " + fmt(hi));
    return v;
  }
  bool boolean(const YAML::Node& n, const std::string& key) const {
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, key, "must be true or false");
    }
  }
  std::string text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "must be a string");
    return n.Scalar();
  }
  template <size_t N>
  std::array<double, N> vec(const YAML::Node& n, const std::string& key, double lo = -1e3, double hi = 1e3) const {
    if (!n.IsSequence() || n.size() != N) fail(n, key, "needs " + std::to_string(N) + " numbers");
    std::array<double, N> v{};
    for (size_t i = 0; i < N; ++i) v[i] = number(n[i], key + "[" + std::to_string(i) + "]", lo, hi);
    return v;
  }

 private:
  static std::string fmt(double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  }
  std::string name_;
};

}  // namespace

SceneFile parse_scene(const std::string& yaml, const std::string& name) {
  Reader r(name);
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  SceneFile f;
  f.source = name;
  if (!root.IsDefined() || root.IsNull()) throw std::runtime_error(name + ": empty scene file");
  r.only(root, "", {"seed", "rate_hz", "duration_s", "camera_id", "room", "boxes", "camera", "intrinsics", "sensor", "robot", "people"});
  Scene& s = f.scene;
  if (root["seed"]) f.seed = static_cast<std::uint64_t>(r.number(root["seed"], "seed", 0, 9.0e15));
  if (root["rate_hz"]) f.rate_hz = r.number(root["rate_hz"], "rate_hz", 0.1, 100);
  if (root["duration_s"]) f.duration_s = r.number(root["duration_s"], "duration_s", 0.001, 86400);
  if (root["camera_id"]) f.camera_id = r.text(root["camera_id"], "camera_id");
  if (const auto n = root["room"]) {
    r.only(n, "room", {"min", "max"});
    if (n["min"]) s.room.min = r.vec<3>(n["min"], "room.min");
    if (n["max"]) s.room.max = r.vec<3>(n["max"], "room.max");
    for (int i = 0; i < 3; ++i)
      if (!(s.room.min[i] < s.room.max[i])) r.fail(n, "room", "min must be below max on every axis");
  }
  if (const auto n = root["boxes"]) {
    if (!n.IsSequence()) r.fail(n, "boxes", "must be a list");
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string k = "boxes[" + std::to_string(i) + "]";
      r.only(n[i], k, {"min", "max"});
      if (!n[i]["min"] || !n[i]["max"]) r.fail(n[i], k, "needs min and max");
      Box b{r.vec<3>(n[i]["min"], k + ".min"), r.vec<3>(n[i]["max"], k + ".max")};
      for (int a = 0; a < 3; ++a)
        if (!(b.min[a] < b.max[a])) r.fail(n[i], k, "min must be below max on every axis");
      s.boxes.push_back(b);
    }
  }
  if (const auto n = root["camera"]) {
    r.only(n, "camera", {"eye", "target", "pose"});
    if (n["pose"]) {
      if (n["eye"] || n["target"]) r.fail(n, "camera", "give either pose or eye + target");
      s.sensor.camera_to_base = ur::pose_to_transform(r.vec<6>(n["pose"], "camera.pose"));
    } else {
      if (!n["eye"] || !n["target"]) r.fail(n, "camera", "needs pose, or eye and target");
      const auto eye = r.vec<3>(n["eye"], "camera.eye");
      const auto target = r.vec<3>(n["target"], "camera.target");
      const double dx = target[0] - eye[0], dy = target[1] - eye[1], dz = target[2] - eye[2];
      if (dx * dx + dy * dy + dz * dz < 1e-6) r.fail(n["target"], "camera.target", "must differ from camera.eye");
      if (dx * dx + dy * dy < 1e-9) r.fail(n["target"], "camera.target", "straight above or below the eye: no image up");
      s.sensor.camera_to_base = look_at(eye, target);
    }
  } else {
    r.fail(root, "camera", "missing (camera: { eye: [x, y, z], target: [x, y, z] } or { pose: [x, y, z, rx, ry, rz] })");
  }
  if (const auto n = root["intrinsics"]) {
    r.only(n, "intrinsics", {"fx", "fy", "cx", "cy"});
    auto& in = s.sensor.intrinsics;
    if (n["fx"]) in.fx = r.number(n["fx"], "intrinsics.fx", 1, 1e5);
    if (n["fy"]) in.fy = r.number(n["fy"], "intrinsics.fy", 1, 1e5);
    if (n["cx"]) in.cx = r.number(n["cx"], "intrinsics.cx", 0, s.sensor.width);
    if (n["cy"]) in.cy = r.number(n["cy"], "intrinsics.cy", 0, s.sensor.height);
  }
  if (const auto n = root["sensor"]) {
    r.only(n, "sensor", {"min_range", "max_range", "noise", "dropout", "shadows"});
    if (n["min_range"]) s.sensor.min_range = r.number(n["min_range"], "sensor.min_range", 0, 20);
    if (n["max_range"]) s.sensor.max_range = r.number(n["max_range"], "sensor.max_range", 0.1, 20);
    if (n["noise"]) s.sensor.noise_coefficient = r.number(n["noise"], "sensor.noise", 0, 0.1);
    if (n["dropout"]) s.sensor.dropout = r.number(n["dropout"], "sensor.dropout", 0, 1);
    if (n["shadows"]) s.sensor.shadows = r.boolean(n["shadows"], "sensor.shadows");
    if (!(s.sensor.min_range < s.sensor.max_range)) r.fail(n, "sensor", "min_range must be below max_range");
  }
  if (const auto n = root["robot"]) {
    r.only(n, "robot", {"model", "q", "visible", "tool_radius", "tcp"});
    if (n["model"]) {
      const std::string m = r.text(n["model"], "robot.model");
      if (m == "ur10") s.robot.model = ur::Model::UR10;
      else if (m == "ur10e") s.robot.model = ur::Model::UR10e;
      else r.fail(n["model"], "robot.model", "`" + m + "` is not one of ur10, ur10e");
    }
    if (n["q"]) s.robot.q = r.vec<6>(n["q"], "robot.q", -7, 7);
    if (n["visible"]) s.robot.visible = r.boolean(n["visible"], "robot.visible");
    if (n["tool_radius"]) s.robot.tool_radius = r.number(n["tool_radius"], "robot.tool_radius", 0, 0.5);
    if (n["tcp"]) s.robot.tcp = r.vec<6>(n["tcp"], "robot.tcp", -7, 7);
  }
  if (const auto n = root["people"]) {
    if (!n.IsSequence()) r.fail(n, "people", "must be a list");
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string k = "people[" + std::to_string(i) + "]";
      const YAML::Node& pn = n[i];
      r.only(pn, k, {"path", "speed", "start_time", "height", "torso_radius", "limb_radius", "reach", "arm_length"});
      Person p;
      const auto path = pn["path"];
      if (!path || !path.IsSequence() || path.size() == 0) r.fail(pn, k + ".path", "needs at least one point [x, y, z]");
      for (size_t j = 0; j < path.size(); ++j) p.path.push_back(r.vec<3>(path[j], k + ".path[" + std::to_string(j) + "]"));
      if (pn["speed"]) p.speed = r.number(pn["speed"], k + ".speed", 0.01, 5);
      if (pn["start_time"]) p.start_time = r.number(pn["start_time"], k + ".start_time", 0, 86400);
      if (pn["height"]) p.height = r.number(pn["height"], k + ".height", 0.3, 2.5);
      if (pn["torso_radius"]) p.torso_radius = r.number(pn["torso_radius"], k + ".torso_radius", 0.02, 0.5);
      if (pn["limb_radius"]) p.limb_radius = r.number(pn["limb_radius"], k + ".limb_radius", 0.01, 0.3);
      if (pn["arm_length"]) p.arm_length = r.number(pn["arm_length"], k + ".arm_length", 0.1, 1.2);
      if (pn["reach"]) {
        p.reaching = true;
        p.reach_target = r.vec<3>(pn["reach"], k + ".reach");
      }
      s.people.push_back(p);
    }
  }
  return f;
}

SceneFile load_scene_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scene(ss.str(), path);
}

ur::Vec6 camera_pose(const Scene& scene) noexcept { return ur::transform_to_pose(scene.sensor.camera_to_base); }

}  // namespace pbd::scene
