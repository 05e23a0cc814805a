// The `demo_player` component: demonstrations from files instead of the robot — it replaces the demo_recorder on the
// real topics (per-component replacement). On activation it reads a dataset (a folder or file in the project's CSV
// format, LASA .mat too: pbd::seds read_demos; the recorder's folder layout works as is, its orientation/ sub-folder
// is used when present) and publishes every demonstration on demos/raw (reliable, transient-local, keyed by dataset
// and index), `period_s` apart on the process clock; then, with `train`, one trainer/request.
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Training.h>
#include <pbd/seds/io.hpp>
#include <pbd/topic_traits.hpp>

#include <chrono>
#include <filesystem>

namespace pbd::simlab {

struct DemoPlayerParams {
  std::string path;
  std::string dataset = "arc";
  std::string robot_id = "ur10";
  double period_s = 0.1;
  bool train = true;
  std::string model_name;
};

class DemoPlayer : public pbd::ComponentWith<DemoPlayerParams> {
public:
  static void declare(pbd::Declare<DemoPlayer>& d) {
    d.type("demo_player", "Publishes the demonstrations of a dataset folder or file on demos/raw (replaces the "
                          "demo_recorder), then optionally one trainer/request")
        .param("path", &Params::path, "dataset folder or file (project CSV, LASA .mat)")
        .param("dataset", &Params::dataset, "dataset name on demos/raw")
        .param("robot_id", &Params::robot_id, "robot_id written into the demonstrations")
        .param("period_s", &Params::period_s, "s", 0.0, 60.0, "time between two published demonstrations")
        .param("train", &Params::train, "after the last one, send a trainer/request for the dataset")
        .param("model_name", &Params::model_name, "model name of the request (empty: the dataset)")
        .write("demos", &DemoPlayer::demos_out_, "demos/raw", pbd::QosSpec::latched(), "the demonstrations")
        .write("request", &DemoPlayer::request_out_, "trainer/request", pbd::QosSpec::latched(), "the train request");
  }

  void on_configure() override {
    const Params& p = params();
    if (p.path.empty()) throw std::invalid_argument("path: a dataset folder or file is required");
    demos_ = pbd::seds::read_demos(p.path);   // throws pbd::seds::Error naming file and row
    const std::filesystem::path orient = std::filesystem::path(p.path) / "orientation";
    if (std::filesystem::is_directory(orient)) {
      try {
        orientations_ = pbd::seds::read_demos(orient.string());
      } catch (const std::exception& e) {
        log().warn(std::string("orientation/ not used: ") + e.what());
      }
    }
    log().info(p.path + ": " + std::to_string(demos_.demos.size()) + " demonstrations of dimension " +
               std::to_string(demos_.demos.empty() ? 0 : demos_.demos[0].pos.rows()));
  }

  void on_activate() override {
    next_ = 0;
    timer_ = ctx().every(std::chrono::nanoseconds(std::max<int64_t>(1000000, static_cast<int64_t>(params().period_s * 1e9))),
                         [this] { tick(); });
  }
  void on_deactivate() override { ctx().cancel(timer_); }

private:
  void tick() {
    const Params& p = params();
    if (next_ < demos_.demos.size()) {
      if (demos_out_.matched() == 0) return;   // nobody to replay to yet (latched anyway: a late reader gets it)
      const pbd::seds::Demo& dm = demos_.demos[next_];
      pbd::msg::Demonstration m;
      m.schema_version(pbd::TopicTraits<pbd::msg::Demonstration>::schema_version);
      m.dataset(p.dataset);
      m.index(static_cast<int32_t>(next_));
      m.robot_id(p.robot_id);
      m.frame(demos_.frame);
      m.units(demos_.units);
      m.dim(static_cast<uint32_t>(dm.pos.rows()));
      m.length(static_cast<uint32_t>(dm.pos.cols()));
      m.start_stamp_ns(clock().now_ns());
      std::vector<double> t(dm.t.begin(), dm.t.end());
      for (double& x : t) x -= dm.t.front();
      m.time_s(t);
      std::vector<double> pos(static_cast<size_t>(dm.pos.size()));
      for (Eigen::Index i = 0; i < dm.pos.cols(); ++i)
        for (Eigen::Index c = 0; c < dm.pos.rows(); ++c) pos[static_cast<size_t>(i * dm.pos.rows() + c)] = dm.pos(c, i);
      m.positions(pos);
      if (next_ < orientations_.demos.size() && orientations_.demos[next_].pos.rows() == 3 &&
          orientations_.demos[next_].pos.cols() == dm.pos.cols()) {
        const auto& o = orientations_.demos[next_].pos;
        std::vector<double> rv(static_cast<size_t>(o.size()));
        for (Eigen::Index i = 0; i < o.cols(); ++i)
          for (Eigen::Index c = 0; c < 3; ++c) rv[static_cast<size_t>(i * 3 + c)] = o(c, i);
        m.orientations(rv);
      }
      m.source("demo_player:" + p.path);
      demos_out_.write(m);
      ++next_;
      if (next_ == demos_.demos.size()) log().info("published " + std::to_string(next_) + " demonstrations on demos/raw");
      return;
    }
    if (p.train && !requested_) {
      pbd::msg::TrainRequest r;
      r.schema_version(pbd::TopicTraits<pbd::msg::TrainRequest>::schema_version);
      r.request_id(p.dataset + "-player-" + std::to_string(demos_.demos.size()));
      r.dataset(p.dataset);
      r.model_name(p.model_name.empty() ? p.dataset : p.model_name);
      r.stamp_ns(clock().now_ns());
      request_out_.write(r);
      requested_ = true;
      log().info("requested " + r.request_id());
    }
    ctx().cancel(timer_);
  }

  pbd::Output<pbd::msg::Demonstration> demos_out_;
  pbd::Output<pbd::msg::TrainRequest> request_out_;
  pbd::seds::DemoSet demos_, orientations_;
  size_t next_ = 0;
  bool requested_ = false;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::simlab

PBD_REGISTER_COMPONENT(pbd::simlab::DemoPlayer)
