// pbd::view::Views without DDS: the demonstration plane, the learned field's streamlines on it (they end at the
// attractor, lie on the plane, follow a moved target), the TCP path's sampling and period on a made-up clock, the
// demonstrations as lines, the safety and executor views' fields, and the JSON in Foxglove's SceneUpdate shape.
#include "../common/linear_ds_model.hpp"

#include <pbd/lab/conversions.hpp>
#include <pbd/view/views.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>

namespace pbd::view {
namespace {

using json = nlohmann::json;

const Eigen::Vector3d kTarget(0.5, -0.2, 0.3);
const Eigen::Vector3d kU(1, 0, 0);
const Eigen::Vector3d kV = Eigen::Vector3d(0, 1, -1).normalized();
const Eigen::Vector3d kN = kU.cross(kV);

/// Demonstration `index` of dataset "ds": a curve in the tilted plane (kU, kV) through kTarget, ending there.
pbd::msg::Demonstration demo(int index, size_t n = 200) {
  pbd::msg::Demonstration d;
  d.dataset("ds");
  d.index(index);
  d.frame("base");
  d.units("m");
  d.dim(3);
  d.length(static_cast<uint32_t>(n));
  const double a0 = -0.3 + 0.05 * index, b0 = 0.2 - 0.1 * index;
  for (size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / static_cast<double>(n - 1);
    const double a = a0 * (1 - s), b = b0 * (1 - s) * (1 - s);
    const Eigen::Vector3d p = kTarget + a * kU + b * kV;
    d.time_s().push_back(0.01 * static_cast<double>(i));
    for (int k = 0; k < 3; ++k) d.positions().push_back(p(k));
  }
  return d;
}

pbd::msg::DsModel model_msg(const Eigen::Vector3d& target) {
  return pbd::lab::to_msg(pbd::test::linear_ds_model("reach", {target.x(), target.y(), target.z()}), "ds", 1);
}

const ViewMessage* find(const std::vector<ViewMessage>& out, ViewId id) {
  const ViewMessage* last = nullptr;
  for (const auto& m : out)
    if (m.view == id) last = &m;
  return last;
}

TEST(ViewViews, SpecsNameFoxgloveSchemas) {
  const auto& s = view_specs();
  ASSERT_EQ(s.size(), static_cast<size_t>(ViewId::Count));
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(static_cast<size_t>(s[i].id), i);
    const json schema = json::parse(s[i].schema);   // valid JSON Schema text
    EXPECT_EQ(schema["title"], s[i].schema_name);
  }
  EXPECT_EQ(s[0].topic, "view/tcp_path");
  EXPECT_EQ(s[0].schema_name, "foxglove.SceneUpdate");
  EXPECT_EQ(s[4].schema_name, "pbd.view.Safety");
}

TEST(ViewViews, PlaneOfPointsOnATiltedPlane) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 3; ++i) {
    const auto d = demo(i);
    for (size_t k = 0; k < d.length(); ++k)
      pts.emplace_back(d.positions()[3 * k], d.positions()[3 * k + 1], d.positions()[3 * k + 2]);
  }
  const auto pl = fit_plane(pts);
  ASSERT_TRUE(pl);
  EXPECT_GT(std::abs(pl->normal.dot(kN)), 1 - 1e-9);
  for (const auto& p : pts) EXPECT_NEAR((p - pl->origin).dot(pl->normal), 0.0, 1e-9);
  EXPECT_GT(pl->a_max - pl->a_min, 0.2);
  EXPECT_FALSE(fit_plane({pts[0], pts[1]}));
}

TEST(ViewViews, StreamlinesLieOnTheDemonstrationPlaneAndEndAtTheTarget) {
  ViewOptions o;
  o.streamline_seeds = 4;
  Views v(o);
  std::vector<ViewMessage> out;
  for (int i = 0; i < 3; ++i) v.demonstration(demo(i), 10, out);
  v.model(model_msg(kTarget), 20, out);
  ASSERT_TRUE(v.model_note().empty()) << v.model_note();
  ASSERT_TRUE(v.plane());
  EXPECT_TRUE(v.plane()->fitted);
  EXPECT_GT(std::abs(v.plane()->normal.dot(kN)), 1 - 1e-9);
  ASSERT_EQ(v.streamlines().size(), 16u);
  for (const auto& l : v.streamlines()) {
    ASSERT_GE(l.size(), 2u);
    for (const auto& p : l) EXPECT_NEAR((p - kTarget).dot(kN), 0.0, 1e-9);
    EXPECT_LT((l.back() - kTarget).norm(), 2e-3);
    EXPECT_GT((l.front() - kTarget).norm(), 0.05);   // seeds spread over the plane
  }
  const ViewMessage* m = find(out, ViewId::Model);
  ASSERT_TRUE(m);
  const json j = json::parse(m->json);
  ASSERT_EQ(j["deletions"].size(), 1u);
  EXPECT_EQ(j["deletions"][0]["type"], 1);
  ASSERT_EQ(j["entities"].size(), 1u);
  EXPECT_EQ(j["entities"][0]["id"], "model/reach");
  EXPECT_EQ(j["entities"][0]["frame_id"], "base");
  EXPECT_EQ(j["entities"][0]["timestamp"]["nsec"], 20);
  EXPECT_EQ(j["entities"][0]["lines"].size(), 16u);
  EXPECT_EQ(j["entities"][0]["lines"][0]["type"], 0);
  EXPECT_EQ(j["entities"][0]["lines"][0]["points"].size(), v.streamlines()[0].size());
  // the target view shows the model's attractor
  const ViewMessage* t = find(out, ViewId::Target);
  ASSERT_TRUE(t);
  const json tj = json::parse(t->json);
  EXPECT_DOUBLE_EQ(tj["entities"][0]["spheres"][0]["pose"]["position"]["x"].get<double>(), kTarget.x());

  // a moved target (on the plane): the streamlines end there now, and the target view follows
  const Eigen::Vector3d moved = kTarget + 0.1 * kU - 0.05 * kV;
  pbd::msg::Target tm;
  tm.position({moved.x(), moved.y(), moved.z()});
  out.clear();
  v.target(tm, 30, out);
  ASSERT_TRUE(find(out, ViewId::Model));
  ASSERT_TRUE(find(out, ViewId::Target));
  for (const auto& l : v.streamlines()) EXPECT_LT((l.back() - moved).norm(), 2e-3);
  EXPECT_DOUBLE_EQ(json::parse(find(out, ViewId::Target)->json)["entities"][0]["spheres"][0]["pose"]["position"]["y"]
                       .get<double>(),
                   moved.y());
}

TEST(ViewViews, ModelWithoutDemonstrationsUsesTheHorizontalPlaneThroughTheTarget) {
  Views v;
  std::vector<ViewMessage> out;
  v.model(model_msg(kTarget), 1, out);
  ASSERT_TRUE(v.plane());
  EXPECT_FALSE(v.plane()->fitted);
  ASSERT_FALSE(v.streamlines().empty());
  for (const auto& l : v.streamlines()) {
    for (const auto& p : l) EXPECT_NEAR(p.z(), kTarget.z(), 1e-12);
    EXPECT_LT((l.back() - kTarget).norm(), 2e-3);
  }
}

TEST(ViewViews, JointSpaceAndBrokenModelsAreNotedNotDrawn) {
  Views v;
  std::vector<ViewMessage> out;
  auto f = pbd::test::linear_ds_model("joints", {0, 0, 0});
  auto& m = f.model;
  m.d = 6;
  m.mu = Eigen::MatrixXd::Zero(6, 1);
  m.sigma = {Eigen::MatrixXd::Identity(6, 6)};
  m.A = {-1.5 * Eigen::MatrixXd::Identity(6, 6)};
  m.P = Eigen::MatrixXd::Identity(6, 6);
  m.target = Eigen::VectorXd::Zero(6);
  m.frame = "joints";
  m.units = "rad";
  v.model(pbd::lab::to_msg(f, "ds", 1), 1, out);
  EXPECT_NE(v.model_note().find("dimension 6"), std::string::npos) << v.model_note();
  EXPECT_TRUE(v.streamlines().empty());
  ASSERT_TRUE(find(out, ViewId::Model));   // replaces an earlier model's drawing
  EXPECT_TRUE(json::parse(find(out, ViewId::Model)->json)["entities"][0]["lines"].empty());

  pbd::msg::DsModel broken = model_msg(kTarget);
  broken.model_file("");
  broken.priors({});
  out.clear();
  v.model(broken, 2, out);
  EXPECT_NE(v.model_note().find("not drawn"), std::string::npos) << v.model_note();
  EXPECT_TRUE(v.streamlines().empty());
}

TEST(ViewViews, DemonstrationsAreLinesDecimatedAndJointDemosSkipped) {
  ViewOptions o;
  o.demo_max_points = 50;
  Views v(o);
  std::vector<ViewMessage> out;
  v.demonstration(demo(0, 1000), 1, out);
  v.demonstration(demo(1, 30), 2, out);
  v.demonstration(demo(1, 40), 3, out);   // same key: replaces
  pbd::msg::Demonstration joints = demo(2);
  joints.frame("joints");
  v.demonstration(joints, 4, out);
  EXPECT_EQ(v.demonstrations(), 2u);
  const json j = json::parse(find(out, ViewId::Demonstrations)->json);
  ASSERT_EQ(j["entities"].size(), 2u);
  EXPECT_EQ(j["entities"][0]["id"], "demo/ds/0");
  EXPECT_EQ(j["entities"][1]["id"], "demo/ds/1");
  const auto& p0 = j["entities"][0]["lines"][0]["points"];
  EXPECT_LE(p0.size(), 51u);
  EXPECT_GE(p0.size(), 49u);
  EXPECT_NEAR(p0.back()["x"].get<double>(), kTarget.x(), 1e-12);   // the end is kept
  EXPECT_EQ(j["entities"][1]["lines"][0]["points"].size(), 40u);
}

TEST(ViewViews, TcpPathSamplesByDistanceAndEmitsByPeriod) {
  ViewOptions o;
  o.tcp_path_step_m = 0.002;
  o.tcp_period_s = 0.1;
  o.tcp_path_points = 30;
  Views v(o);
  std::vector<ViewMessage> out;
  size_t emitted = 0;
  for (int i = 0; i <= 100; ++i) {   // 1.5 mm and 1 ms apart: a path point every second state
    pbd::msg::RobotState s;
    s.tcp_pose().position().x(0.0015 * i);
    s.freedrive(i < 50);
    out.clear();
    v.robot_state(s, 1000000LL * i, out);
    emitted += out.size();
  }
  EXPECT_EQ(emitted, 2u);   // at 0 ms and at 100 ms
  ASSERT_EQ(v.tcp_path().size(), 30u);   // 51 points, capped to the last 30
  EXPECT_NEAR(v.tcp_path().back().x(), 0.150, 1e-12);
  EXPECT_NEAR(v.tcp_path().front().x(), 0.150 - 29 * 0.003, 1e-12);
  const json j = json::parse(out.at(0).json);
  EXPECT_EQ(j["entities"][0]["id"], "tcp_path");
  EXPECT_EQ(j["entities"][0]["lines"][0]["points"].size(), 30u);
  EXPECT_EQ(j["entities"][1]["id"], "tcp");
  EXPECT_TRUE(j["entities"][1]["texts"].empty());   // no longer in freedrive
  // non-finite poses are ignored
  pbd::msg::RobotState bad;
  bad.tcp_pose().position().x(std::numeric_limits<double>::quiet_NaN());
  out.clear();
  v.robot_state(bad, 1000000000LL, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(v.tcp_path().size(), 30u);
}

TEST(ViewViews, SafetyAndExecutorViewsNameZonesAndStates) {
  Views v;
  std::vector<ViewMessage> out;
  pbd::msg::SafetyStatus s;
  s.robot_id("ur10");
  s.min_distance(std::numeric_limits<double>::infinity());
  s.speed_scale(1.0);
  s.zone(pbd::msg::ZONE_CLEAR);
  s.sensor_ok(true);
  v.safety(s, 1500000000LL, out);
  s.min_distance(0.8);
  s.zone(pbd::msg::ZONE_SLOW);
  s.speed_scale(0.4);
  s.reason("person at 0.80 m");
  v.safety(s, 1600000000LL, out);
  pbd::msg::ExecutorStatus e;
  e.state(pbd::msg::EXECUTOR_HELD_BY_SAFETY);
  e.distance_to_target(0.12);
  v.executor(e, 1, out);
  ASSERT_EQ(out.size(), 3u);
  const json a = json::parse(out[0].json), b = json::parse(out[1].json), c = json::parse(out[2].json);
  EXPECT_FALSE(a["person_seen"].get<bool>());
  EXPECT_TRUE(a["min_distance_m"].is_null());
  EXPECT_EQ(a["zone"], "CLEAR");
  EXPECT_EQ(a["timestamp"]["sec"], 1);
  EXPECT_EQ(a["timestamp"]["nsec"], 500000000);
  EXPECT_TRUE(b["person_seen"].get<bool>());
  EXPECT_DOUBLE_EQ(b["min_distance_m"].get<double>(), 0.8);
  EXPECT_EQ(b["zone"], "SLOW");
  EXPECT_EQ(b["zone_level"], 1);
  EXPECT_DOUBLE_EQ(b["speed_scale"].get<double>(), 0.4);
  EXPECT_EQ(b["reason"], "person at 0.80 m");
  EXPECT_EQ(c["state"], "HELD_BY_SAFETY");
  EXPECT_EQ(c["state_code"], 3);
  EXPECT_DOUBLE_EQ(c["distance_to_target_m"].get<double>(), 0.12);
}

TEST(ViewViews, OptionsOutsideTheirRangeAreRefusedByName) {
  ViewOptions o;
  o.streamline_seeds = 0;
  try {
    Views v(o);
    FAIL() << "accepted streamline_seeds = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "view options: streamline_seeds = 0 outside 1..50");
  }
  o = ViewOptions{};
  o.tcp_path_step_m = 0;
  EXPECT_THROW(Views{o}, std::invalid_argument);
}

}  // namespace
}  // namespace pbd::view

namespace pbd::view {
namespace {

/// The shipped Foxglove layout names only channels and fields that exist (it cannot drift from the views).
TEST(ViewViews, ShippedLayoutNamesExistingViewsAndFields) {
  std::ifstream f(std::string(PBD_SOURCE_DIR) + "/config/foxglove/lab_layout.json");
  ASSERT_TRUE(f) << "config/foxglove/lab_layout.json";
  const json layout = json::parse(f);
  std::map<std::string, json> schemas;
  for (const auto& s : view_specs()) schemas[s.topic] = json::parse(s.schema);
  size_t checked = 0;
  auto check_path = [&](const std::string& path) {
    const auto dot = path.find('.');
    const std::string topic = path.substr(0, dot);
    ASSERT_TRUE(schemas.count(topic)) << path;
    if (dot != std::string::npos) {
      const std::string field = path.substr(dot + 1);
      EXPECT_TRUE(schemas[topic]["properties"].contains(field)) << path;
    }
    ++checked;
  };
  for (const auto& [id, cfg] : layout["configById"].items()) {
    if (cfg.contains("topics"))
      for (const auto& [topic, t] : cfg["topics"].items()) check_path(topic);
    if (cfg.contains("paths"))
      for (const auto& p : cfg["paths"]) check_path(p["value"]);
    if (cfg.contains("path")) check_path(cfg["path"]);
    if (cfg.contains("topicPath")) check_path(cfg["topicPath"]);
  }
  EXPECT_GE(checked, 12u);
  // every panel in the arrangement is configured
  std::function<void(const json&)> walk = [&](const json& n) {
    if (n.is_string()) {
      EXPECT_TRUE(layout["configById"].contains(n.get<std::string>())) << n;
    } else {
      walk(n["first"]);
      walk(n["second"]);
    }
  };
  walk(layout["layout"]);
}

}  // namespace
}  // namespace pbd::view
