// The `preprocessor` component: a thin DDS adapter over pbd::preprocessor::Preprocessor.
//   demos/raw → demos/processed (reliable, transient-local, keyed by dataset), debounced: a training set is made
//   `debounce_s` after the last arrival of a dataset, so N demonstrations arriving together give one set.
// A demos/raw instance of length 0 is a withdrawn (discarded) demonstration: its index is forgotten.
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/preprocessor/preprocessor.hpp>

#include <chrono>
#include <memory>
#include <set>

namespace pbd::preprocessor {

struct PreprocessorParams {
  std::string dataset;                 // empty: every dataset
  std::string input = "positions";
  std::string velocity = "savitzky_golay";
  int64_t sg_window = 9;
  double trim_speed = 0.02;
  std::string resample = "none";
  int64_t resample_points = 100;
  int64_t subsample = 1;
  std::string scale = "rms";
  int64_t expected_dim = 0;
  int64_t min_points = 10;
  int64_t min_demos = 1;
  double max_end_distance = 0.05;
  double debounce_s = 0.3;
};

class PreprocessorComponent : public pbd::ComponentWith<PreprocessorParams> {
public:
  static void declare(pbd::Declare<PreprocessorComponent>& d) {
    d.type("preprocessor", "Turns the raw demonstrations of a dataset into a training set (the learning core's "
                           "preprocessing); bad demonstrations are refused by index with the reason, the rest go through")
        .param("dataset", &Params::dataset, "only this dataset (empty: every dataset)")
        .choice("input", &Params::input, {"positions", "joints"},
                "trajectory of a demo: its positions (TCP), or its joint positions (d = 6, rad, frame joints: a "
                "joint-space model)")
        .choice("velocity", &Params::velocity, {"forward_difference", "savitzky_golay"}, "velocity estimator")
        .param("sg_window", &Params::sg_window, "samples", 5.0, 101.0, "Savitzky-Golay window (odd)")
        .param("trim_speed", &Params::trim_speed, "1", 0.0, 1.0, "trim still ends below this fraction of the peak speed")
        .choice("resample", &Params::resample, {"none", "time", "arc_length"}, "resampling of each demonstration")
        .param("resample_points", &Params::resample_points, "samples", 3.0, 100000.0, "samples per demo when resampling")
        .param("subsample", &Params::subsample, "1", 1.0, 1000.0, "keep every n-th sample (and the last)")
        .choice("scale", &Params::scale, {"none", "rms", "max_distance"}, "normalisation scale")
        .param("expected_dim", &Params::expected_dim, "1", 0.0, 7.0, "dimension of the demos (0: the dataset's most common)")
        .param("min_points", &Params::min_points, "samples", 3.0, 1e7, "fewest samples of a demonstration")
        .param("min_demos", &Params::min_demos, "1", 1.0, 1000.0, "fewest accepted demonstrations for a training set")
        .param("max_end_distance", &Params::max_end_distance, "units", 0.0, 100.0,
               "a demo ending farther than this from the others' median end is refused (0: no check)")
        .param("debounce_s", &Params::debounce_s, "s", 0.0, 60.0, "wait this long after the last arrival of a dataset")
        .read("demos", &PreprocessorComponent::demos_in_, "demos/raw", pbd::QosSpec::latched(), "raw demonstrations")
        .write("processed", &PreprocessorComponent::out_, "demos/processed", pbd::QosSpec::latched(),
               "the training set of each dataset (key: dataset)");
  }

  void on_configure() override {
    const Params& p = params();
    PreprocessorConfig c;
    using pbd::seds::ResampleMode;
    using pbd::seds::ScaleMode;
    using pbd::seds::VelocityMethod;
    c.options.velocity = p.velocity == "forward_difference" ? VelocityMethod::ForwardDifference : VelocityMethod::SavitzkyGolay;
    c.options.sg_window = static_cast<int>(p.sg_window) | 1;
    c.options.trim_speed = p.trim_speed;
    c.options.resample = p.resample == "time" ? ResampleMode::Time
                         : p.resample == "arc_length" ? ResampleMode::ArcLength : ResampleMode::None;
    c.options.resample_points = static_cast<int>(p.resample_points);
    c.options.subsample = static_cast<int>(p.subsample);
    c.options.scale_mode = p.scale == "none" ? ScaleMode::None : p.scale == "max_distance" ? ScaleMode::MaxDistance : ScaleMode::Rms;
    c.input = parse_input(p.input);
    c.expected_dim = static_cast<int>(p.expected_dim);
    c.min_points = static_cast<int>(p.min_points);
    c.min_demos = static_cast<int>(p.min_demos);
    c.max_end_distance = p.max_end_distance;
    pre_ = std::make_unique<Preprocessor>(c);   // throws std::invalid_argument naming the field
    demos_in_.on_sample([this](const pbd::msg::Demonstration& m, const pbd::SampleInfo&) {
      if (!params().dataset.empty() && m.dataset() != params().dataset) return;
      if (m.length() == 0 && m.time_s().empty()) {
        pre_->remove(m.dataset(), m.index());
        log().info("demo " + std::to_string(m.index()) + " of " + m.dataset() + " withdrawn");
      } else {
        pre_->add(pbd::lab::from_msg(m));
      }
      dirty_.insert(m.dataset());
      if (timer_) ctx().cancel(timer_);
      timer_ = ctx().after(std::chrono::nanoseconds(static_cast<int64_t>(params().debounce_s * 1e9)), [this] { flush(); });
    });
  }

  void on_activate() override {
    if (!dirty_.empty()) flush();
  }
  void on_cleanup() override {
    pre_.reset();
    timer_ = 0;
  }

private:
  void flush() {
    timer_ = 0;
    for (const std::string& ds : dirty_) {
      const Result r = pre_->process(ds);
      for (const Refusal& f : r.refused) log().warn(f.detail);
      if (!r.ok) {
        log().warn(ds + ": no training set: " + r.summary);
        continue;
      }
      const pbd::WriteResult w = out_.write(pbd::lab::to_msg(r.message, clock().now_ns()));
      log().info(ds + ": " + r.summary + " (" + pbd::to_string(w) + ")");
    }
    dirty_.clear();
  }

  pbd::Input<pbd::msg::Demonstration> demos_in_;
  pbd::Output<pbd::msg::TrainingSet> out_;
  std::unique_ptr<Preprocessor> pre_;
  std::set<std::string> dirty_;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::preprocessor

PBD_REGISTER_COMPONENT(pbd::preprocessor::PreprocessorComponent)
