// Tests of pbd::seds::plot_model: the files are written, are valid PNG / SVG, and the drawing is where the
// layout says (demo pixels are dark, reproduction pixels red).
#include "pbd/seds/plot.hpp"
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace pbd::seds;

namespace {

fs::path temp_dir() {
  const fs::path p = fs::temp_directory_path() / ("pbd_test_plot_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p;
}

// A stable hand-made model: K = 2 Gaussians, A_k + A_kᵀ ≺ 0, target at (0.2, −0.1), scale 0.5.
DsModel model_of_dim(int d) {
  DsModel m;
  m.name = "handmade";
  m.d = d;
  m.priors = Eigen::Vector2d(0.5, 0.5);
  m.mu = Eigen::MatrixXd::Zero(d, 2);
  m.mu(0, 0) = -1.0;
  m.mu(1, 0) = 1.0;
  m.mu(0, 1) = -0.3;
  m.mu(1, 1) = 0.3;
  for (int k = 0; k < 2; ++k) {
    m.sigma.push_back(Eigen::MatrixXd::Identity(d, d) * (k == 0 ? 0.2 : 0.05));
    Eigen::MatrixXd A = -Eigen::MatrixXd::Identity(d, d);
    A(0, 1) = 0.5 * (k == 0 ? 1 : -1);
    A(1, 0) = -A(0, 1);
    m.A.push_back(A);
  }
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.target = Eigen::VectorXd::Zero(d);
  m.target(0) = 0.2;
  m.target(1) = -0.1;
  m.scale = 0.5;
  m.units = "m";
  m.solver = "test";
  return m;
}

DemoSet demos_of_dim(int d) {
  SyntheticOptions o;
  o.dim = d;
  o.n_demos = 3;
  o.points = 120;
  o.shape = SyntheticShape::SShape;
  o.target = model_of_dim(d).target;
  o.seed = 7;
  return make_synthetic_demos(o);
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// darkest pixel (sum of R+G+B) in a 3×3 neighbourhood
int darkest(const RgbaImage& img, double x, double y) {
  int best = 3 * 255;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int px = static_cast<int>(std::lround(x)) + dx, py = static_cast<int>(std::lround(y)) + dy;
      if (px < 0 || py < 0 || px >= img.width || py >= img.height) continue;
      const auto c = img.at(px, py);
      best = std::min(best, c[0] + c[1] + c[2]);
    }
  return best;
}

}  // namespace

TEST(Plot, PngIsValidAndDemoPixelsAreDrawn) {
  const DsModel m = model_of_dim(2);
  const DemoSet demos = demos_of_dim(2);
  const fs::path file = temp_dir() / "plot2d.png";
  PlotOptions opt;
  opt.width = 640;
  opt.height = 520;
  const PlotLayout L = plot_model(m, demos, {}, opt, file.string());
  ASSERT_TRUE(fs::exists(file));
  const std::string bytes = slurp(file);
  ASSERT_GT(bytes.size(), 1000u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const RgbaImage img = read_png(file.string());
  EXPECT_EQ(img.width, 640);
  EXPECT_EQ(img.height, 520);
  ASSERT_EQ(L.panels.size(), 1u);
  EXPECT_GT(L.streamlines, 10);
  int checked = 0, dark = 0;
  for (const auto& dm : demos.demos) {
    for (int j = 5; j < dm.pos.cols() - 5; j += 7) {
      const auto p = L.panels[0].to_pixel(dm.pos(0, j), dm.pos(1, j));
      ASSERT_GE(p[0], 0);
      ASSERT_LT(p[0], img.width);
      ++checked;
      if (darkest(img, p[0], p[1]) < 200) ++dark;  // demo colour is near black; white is 765
    }
  }
  ASSERT_GT(checked, 20);
  EXPECT_GE(dark, checked * 9 / 10) << dark << " of " << checked;
  // a corner of the canvas (outside the panel) stays white
  const auto c = img.at(2, img.height - 2);
  EXPECT_EQ(c[0] + c[1] + c[2], 3 * 255);
  // every demo point lies inside the panel's data range
  for (const auto& dm : demos.demos) {
    EXPECT_GE(dm.pos.row(0).minCoeff(), L.panels[0].xmin);
    EXPECT_LE(dm.pos.row(0).maxCoeff(), L.panels[0].xmax);
    EXPECT_GE(dm.pos.row(1).minCoeff(), L.panels[0].ymin);
    EXPECT_LE(dm.pos.row(1).maxCoeff(), L.panels[0].ymax);
  }
}

TEST(Plot, ReproductionsAreDrawnInRed) {
  const DsModel m = model_of_dim(2);
  DemoSet none;
  // a reproduction: a straight segment from (1, 1) to the target
  Eigen::MatrixXd r(2, 200);
  for (int j = 0; j < 200; ++j) {
    const double s = j / 199.0;
    r(0, j) = (1 - s) * 1.0 + s * m.target(0);
    r(1, j) = (1 - s) * 1.0 + s * m.target(1);
  }
  const fs::path file = temp_dir() / "repro.png";
  PlotOptions opt;
  opt.streamlines = false;
  opt.gaussians = false;
  opt.legend = false;
  const PlotLayout L = plot_model(m, none, {r}, opt, file.string());
  const RgbaImage img = read_png(file.string());
  int red = 0, n = 0;
  for (int j = 0; j < 180; j += 3) {
    const auto p = L.panels[0].to_pixel(r(0, j), r(1, j));
    const auto c = img.at(static_cast<int>(std::lround(p[0])), static_cast<int>(std::lround(p[1])));
    ++n;
    if (c[0] > 150 && c[1] < 120 && c[2] < 120) ++red;
  }
  // dashed line (7 on, 4 off): well over a third of the samples are on a dash
  EXPECT_GT(red, n / 3) << red << " of " << n;
}

TEST(Plot, SvgIsWritten) {
  const fs::path file = temp_dir() / "plot.svg";
  plot_model(model_of_dim(2), demos_of_dim(2), {}, PlotOptions{}, file.string());
  const std::string s = slurp(file);
  ASSERT_GT(s.size(), 1000u);
  EXPECT_EQ(s.rfind("<?xml", 0), 0u);
  EXPECT_NE(s.find("<svg"), std::string::npos);
  EXPECT_NE(s.find("</svg>"), std::string::npos);
}

TEST(Plot, ThreeDimensionsGiveTwoProjections) {
  const fs::path file = temp_dir() / "plot3d.png";
  PlotOptions opt;
  opt.width = 400;
  opt.height = 400;
  const PlotLayout L = plot_model(model_of_dim(3), demos_of_dim(3), {}, opt, file.string());
  ASSERT_EQ(L.panels.size(), 2u);
  EXPECT_EQ(L.panels[0].dims[1], 1);
  EXPECT_EQ(L.panels[1].dims[1], 2);
  EXPECT_GE(L.panels[1].x0, 400.0);
  const RgbaImage img = read_png(file.string());
  EXPECT_EQ(img.width, 800);
  EXPECT_EQ(img.height, 400);
}

TEST(Plot, HigherDimensionsUseChosenPair) {
  const fs::path file = temp_dir() / "plot5d.png";
  PlotOptions opt;
  opt.dims = {{1, 3}};
  const PlotLayout L = plot_model(model_of_dim(5), demos_of_dim(5), {}, opt, file.string());
  ASSERT_EQ(L.panels.size(), 1u);
  EXPECT_EQ(L.panels[0].dims[0], 1);
  EXPECT_EQ(L.panels[0].dims[1], 3);
  opt.dims = {{2, 2}};
  EXPECT_THROW(plot_model(model_of_dim(5), demos_of_dim(5), {}, opt, file.string()), Error);
}

TEST(Plot, ErrorsNameThePath) {
  const DsModel m = model_of_dim(2);
  try {
    plot_model(m, demos_of_dim(2), {}, PlotOptions{}, "/tmp/x.bmp");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/tmp/x.bmp"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plot_model(m, demos_of_dim(2), {}, PlotOptions{}, "/nonexistent-dir/x.png"), Error);
  EXPECT_THROW(plot_model(m, demos_of_dim(3), {}, PlotOptions{}, (temp_dir() / "y.png").string()), Error);
  EXPECT_THROW(read_png((temp_dir() / "missing.png").string()), Error);
}
