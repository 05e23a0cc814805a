// Teach → learn → run through the four DDS-free cores, linked only by the plain structs that mirror the IDL topics
// (what the DDS adapters will carry): a simulated teacher guides a kinematic UR10 in freedrive through three
// demonstrations of a curved motion (and back to the start after each), the recorder segments them by motion onset
// and stillness, the preprocessor makes the training set, the trainer fits and verifies a model on its own thread,
// and the executor runs it from new start poses to within 1 mm of the target, holding the demonstrated orientation.
#include <pbd/executor/ds_policy.hpp>
#include <pbd/preprocessor/preprocessor.hpp>
#include <pbd/recorder/demo_recorder.hpp>
#include <pbd/trainer/trainer.hpp>
#include <pbd/ur/kinematics.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <random>
#include <unistd.h>

namespace ur = pbd::ur;
namespace fs = std::filesystem;

namespace {

const ur::Vec6 kHome{0.3, -1.9, 1.9, -1.57, -1.57, 0.2};

// A kinematic arm: a desired TCP position is tracked with the damped pseudo-inverse (the simulated hand in
// freedrive), or a commanded twist / joint velocity is integrated (speedl / speedj).
struct Arm {
  const ur::Arm& arm = ur::arm(ur::Model::UR10);
  ur::Vec6 q = kHome;
  ur::Vec3 hold{};
  double t = 50.0;
  double dt = 0.002;
  Arm() {
    const ur::Vec6 p = ur::forward_pose(arm, q);
    hold = {p[3], p[4], p[5]};
  }
  ur::Vec6 pose() const { return ur::forward_pose(arm, q); }
  void apply_twist(const ur::Vec6& twist) {
    const ur::Vec6 qd = ur::solve_dls(ur::jacobian(arm, q), twist).qd;
    for (int i = 0; i < 6; ++i) q[i] += qd[i] * dt;
  }
  // moves the TCP towards p (one period), orientation held
  void guide_to(const ur::Vec3& p) {
    const ur::Vec6 cur = pose();
    const ur::Vec3 e = ur::matrix_to_rotvec(
        ur::multiply(ur::rotvec_to_matrix(hold), ur::transpose(ur::rotvec_to_matrix({cur[3], cur[4], cur[5]}))));
    ur::Vec6 tw{};
    for (int i = 0; i < 3; ++i) {
      tw[i] = (p[i] - cur[i]) / dt;
      tw[3 + i] = 2.0 * e[i];
    }
    apply_twist(tw);
  }
  pbd::recorder::StateSample sample(bool freedrive) const {
    pbd::recorder::StateSample s;
    s.time_s = t;
    s.stamp_ns = static_cast<int64_t>(t * 1e9);
    s.tcp_pose = pose();
    s.q = q;
    s.freedrive = freedrive;
    return s;
  }
};

ur::Vec3 bezier(const ur::Vec3& a, const ur::Vec3& c, const ur::Vec3& b, double s) {
  ur::Vec3 p;
  for (int i = 0; i < 3; ++i) p[i] = (1 - s) * (1 - s) * a[i] + 2 * s * (1 - s) * c[i] + s * s * b[i];
  return p;
}

// The recorder's Demonstration as the demos/raw sample the preprocessor receives (the adapters' 1:1 mapping).
pbd::preprocessor::RawDemo to_raw(const pbd::recorder::Demonstration& d) {
  pbd::preprocessor::RawDemo r;
  r.dataset = d.dataset;
  r.index = d.index;
  r.robot_id = d.robot_id;
  r.frame = d.frame;
  r.units = d.units;
  r.dim = 3;
  r.length = static_cast<uint32_t>(d.length());
  r.start_stamp_ns = d.start_stamp_ns;
  r.time_s = d.time_s;
  r.positions = d.positions;
  r.source = d.source;
  return r;
}

}  // namespace

TEST(Pipeline, TeachLearnRunThroughTheFourCores) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_pipeline_" + std::to_string(::getpid()));
  fs::remove_all(dir);

  // ---- teach: three demonstrations by hand, segmented hands-free ----
  pbd::recorder::RecorderConfig rc;
  rc.dataset = "arc";
  rc.robot_id = "ur10";
  rc.dataset_dir = (dir / "datasets").string();
  rc.segmentation = pbd::recorder::Segmentation::Motion;
  pbd::recorder::DemoRecorder recorder(rc);
  Arm arm;
  const ur::Vec6 p0 = arm.pose();
  const ur::Vec3 goal{p0[0] + 0.2, p0[1] + 0.1, p0[2] - 0.1};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02);
  auto step = [&](bool freedrive) {
    recorder.feed(arm.sample(freedrive));
    arm.t += arm.dt;
  };
  auto still = [&](double seconds) {
    for (int k = 0; k < static_cast<int>(seconds / arm.dt); ++k) step(true);
  };
  auto move = [&](const ur::Vec3& to, const ur::Vec3& via, double seconds) {
    const ur::Vec6 c = arm.pose();
    const ur::Vec3 from{c[0], c[1], c[2]};
    const int n = static_cast<int>(seconds / arm.dt);
    for (int k = 1; k <= n; ++k) {
      const double s = static_cast<double>(k) / n, h = s * s * s * (10 - 15 * s + 6 * s * s);
      arm.guide_to(bezier(from, via, to, h));
      step(true);
    }
  };
  std::vector<ur::Vec3> starts;
  still(0.5);
  for (int demo = 0; demo < 3; ++demo) {
    ur::Vec3 start{p0[0], p0[1], p0[2]};
    if (demo > 0) {   // back to a start near the first one: a motion ending away from the goal, a return move
      start = {p0[0] + jitter(rng), p0[1] + jitter(rng), p0[2] + jitter(rng)};
      move(start, start, 1.5);
      still(1.0);
    }
    starts.push_back(start);
    const ur::Vec3 via{0.5 * (start[0] + goal[0]), 0.5 * (start[1] + goal[1]) - 0.08, 0.5 * (start[2] + goal[2]) + 0.12};
    move(goal, via, 2.0);
    still(1.0);
  }
  std::vector<pbd::preprocessor::RawDemo> raw;
  std::vector<ur::Vec3> end_orientation;
  for (const auto& o : recorder.take_outcomes()) {
    if (o.kind == pbd::recorder::OutcomeKind::Saved) {
      raw.push_back(to_raw(o.demo));
      const size_t n = o.demo.length();
      end_orientation.push_back({o.demo.orientations[3 * (n - 1)], o.demo.orientations[3 * (n - 1) + 1],
                                 o.demo.orientations[3 * (n - 1) + 2]});
    } else {
      EXPECT_TRUE(o.reason == pbd::recorder::Refusal::ReturnMove || o.reason == pbd::recorder::Refusal::None)
          << o.detail;
    }
  }
  ASSERT_EQ(raw.size(), 3u);
  std::printf("recorded %zu demonstrations of %u..%u samples\n", raw.size(), raw[0].length, raw[2].length);
  EXPECT_EQ(raw[2].index, 2);

  // ---- learn: preprocess, train, verify ----
  pbd::preprocessor::PreprocessorConfig pc;
  pc.options.trim_speed = 0.01;
  pbd::preprocessor::Preprocessor pre(pc);
  for (auto& r : raw) pre.add(r);
  const pbd::preprocessor::Result processed = pre.process("arc");
  ASSERT_TRUE(processed.ok) << processed.summary;
  EXPECT_TRUE(processed.refused.empty());

  pbd::trainer::TrainerConfig tc;
  tc.defaults.k = 3;
  tc.defaults.threads = 1;
  tc.model_dir = (dir / "models").string();
  std::mutex mu;
  std::condition_variable cv;
  std::vector<pbd::trainer::JobResult> results;
  pbd::trainer::TrainerCore trainer(tc, {}, [&](const pbd::trainer::JobResult& r) {
    std::lock_guard<std::mutex> lk(mu);
    results.push_back(r);
    cv.notify_all();
  });
  pbd::trainer::TrainRequest req;
  req.request_id = "arc-1";
  req.dataset = "arc";
  req.model_name = "arc";
  ASSERT_TRUE(trainer.submit(req, pbd::preprocessor::to_demo_set(processed.message)).accepted);
  {
    std::unique_lock<std::mutex> lk(mu);
    cv.wait(lk, [&] { return !results.empty(); });
  }
  ASSERT_TRUE(results[0].publishable) << results[0].message;
  const pbd::seds::DsModel model = results[0].model.model;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(model.target[i], goal[i], 0.002);

  // ---- run: from new start poses, converge within 1 mm, orientation held ----
  pbd::executor::ExecutorConfig ec;
  ec.converged_tolerance = 0.001;
  pbd::executor::DsPolicy policy(ec);
  policy.set_model(model, 1);
  ASSERT_TRUE(policy.set_hold_orientation(end_orientation[0]));
  const ur::Vec3 new_starts[] = {{p0[0] + 0.04, p0[1] - 0.03, p0[2]},
                                 {p0[0] - 0.03, p0[1] + 0.02, p0[2] + 0.03},
                                 {p0[0] + 0.08, p0[1] + 0.06, p0[2] - 0.02}};
  int run = 0;
  for (const ur::Vec3& s : new_starts) {
    for (int k = 0; k < 1500; ++k) arm.guide_to(s);   // the arm is moved to the new start
    ASSERT_TRUE(policy.start()) << policy.status().detail;
    int64_t now = 1'000'000'000;
    bool converged = false;
    int periods = 0;
    for (int k = 0; k < 30000 && !converged; ++k, ++periods) {
      pbd::executor::StepInput in;
      in.now_ns = now;
      in.state.stamp_ns = now;
      in.state.tcp_pose = arm.pose();
      in.state.q = arm.q;
      const pbd::executor::Command c = policy.step(in, arm.dt);
      if (c.publish) arm.apply_twist(c.twist);
      now += 2'000'000;
      converged = policy.state() == pbd::executor::State::Converged;
      ASSERT_NE(policy.state(), pbd::executor::State::Idle) << policy.status().detail;
      ASSERT_NE(policy.state(), pbd::executor::State::Stopped) << policy.status().detail;
    }
    ASSERT_TRUE(converged) << policy.status().detail;
    const ur::Vec6 p = arm.pose();
    double err = 0;
    for (int i = 0; i < 3; ++i) err += std::pow(p[i] - model.target[i], 2);
    EXPECT_LE(std::sqrt(err), 0.001);
    std::printf("start %d: converged in %.2f s (check predicted %.2f s), final error %.3f mm\n", run++,
                periods * arm.dt, policy.last_check().time_to_converge, 1000 * std::sqrt(err));
    const ur::Vec3 e = ur::matrix_to_rotvec(ur::multiply(ur::rotvec_to_matrix(end_orientation[0]),
                                                         ur::transpose(ur::rotvec_to_matrix({p[3], p[4], p[5]}))));
    EXPECT_LT(std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), 0.01);
    EXPECT_TRUE(policy.last_check().ok);
  }
  fs::remove_all(dir);
}
