// config/compositions/vision_demo.yaml through `pbd launch` (the built pbd, domain 58): the synthetic person draws
// 4 takes, vision_demo_capture publishes the demonstrations on demos/raw (and writes them), the preprocessor and the
// trainer learn a model from them. Every captured sample lies within 10 mm of the drawn curve of its take (the
// ground truth of pbd::vision::HandDrawing), and the model's attractor is the drawn end point within 2 cm.
#include <pbd/seds/io.hpp>
#include <pbd/seds/model_io.hpp>
#include <pbd/vision/hand_scene.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <chrono>
#include <csignal>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace fs = std::filesystem;

TEST(VisionDemoLaunch, CapturedFromDepthAndLearnedByTheTrainer) {
  const fs::path dir = fs::path(::testing::TempDir()) / "vision_demo_launch";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // the launcher runs until the model file is there (at most 90 s), then is stopped like Ctrl-C
  const std::string cmd = "cd " + dir.string() + " && PBD_VISION_DOMAIN=58 exec " + PBD_CLI + " launch " + PBD_VISION_YAML +
                          " --duration 90 > launch.log 2>&1";
  const fs::path model = dir / "vision_demo_output/models/drawn.yaml";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto start = std::chrono::steady_clock::now();
  int st = 0;
  bool exited = false;
  while (std::chrono::steady_clock::now() - start < std::chrono::seconds(95)) {
    if (waitpid(pid, &st, WNOHANG) == pid) {
      exited = true;
      break;
    }
    if (fs::exists(model)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!exited) {
    kill(pid, SIGINT);
    waitpid(pid, &st, 0);
  }
  std::printf("launch ran %.1f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  ASSERT_TRUE(WIFEXITED(st)) << cmd;
  EXPECT_EQ(WEXITSTATUS(st), 0) << "see " << (dir / "launch.log");
  const fs::path demos = dir / "vision_demo_output/datasets/drawn";
  pbd::vision::HandDrawing d;   // the composition's drawing: the defaults, 4 takes (3 demonstrations needed)
  d.takes = 4;
  int last_take = -1;
  for (int k = 0; k < 3; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "demo_%04d.csv", k);
    ASSERT_TRUE(fs::exists(demos / name)) << (demos / name) << "; see " << (dir / "launch.log");
    const pbd::seds::DemoSet set = pbd::seds::read_csv((demos / name).string());
    ASSERT_EQ(set.demos.size(), 1u);
    const Eigen::MatrixXd& pos = set.demos[0].pos;
    ASSERT_EQ(pos.rows(), 3);
    ASSERT_GE(pos.cols(), 20);
    // distance of every sample to the curve of its take (sampled every 0.5 mm or finer): the take it matches best
    // (a refused take leaves its index to the next take)
    double worst = 1e9;
    int take = -1;
    for (int j = 0; j < 4; ++j) {
      double w = 0;
      for (Eigen::Index i = 0; i < pos.cols(); ++i) {
        double best = 1e9;
        for (int n = 0; n <= 2000; ++n) {
          const pbd::ur::Vec3 c = pbd::vision::hand_curve(d, j, n / 2000.0);
          best = std::min(best, std::sqrt(std::pow(pos(0, i) - c[0], 2) + std::pow(pos(1, i) - c[1], 2) + std::pow(pos(2, i) - c[2], 2)));
        }
        w = std::max(w, best);
      }
      if (w < worst) {
        worst = w;
        take = j;
      }
    }
    EXPECT_GT(take, last_take);
    last_take = take;
    const Eigen::Vector3d end(d.end[0], d.end[1], d.end[2]);
    std::printf("demo %d (take %d): %ld samples, worst distance to the drawn curve %.2f mm, end %.1f mm from the drawn end\n", k,
                take, static_cast<long>(pos.cols()), worst * 1000, (pos.col(pos.cols() - 1) - end).norm() * 1000);
    EXPECT_LT(worst, 0.010);
    EXPECT_LT((pos.col(pos.cols() - 1) - end).norm(), 0.03);
  }
  ASSERT_TRUE(fs::exists(model)) << "see " << (dir / "launch.log");
  const pbd::seds::ModelFile m = pbd::seds::load_model(model.string());
  const Eigen::Vector3d target = m.model.target;
  std::printf("model drawn: K = %d, attractor %.3f %.3f %.3f\n", m.model.k(), target[0], target[1], target[2]);
  EXPECT_LT((target - Eigen::Vector3d(d.end[0], d.end[1], d.end[2])).norm(), 0.02);
}
