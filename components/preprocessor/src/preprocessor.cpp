#include "pbd/preprocessor/preprocessor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace pbd::preprocessor {

namespace {

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string exact(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

[[noreturn]] void bad(const char* field, double value, const std::string& limit) {
  throw std::invalid_argument(std::string("preprocessor parameter ") + field + " = " + num(value) + ": must be " + limit);
}

template <class T>
T most_common(const std::vector<T>& v) {
  T best{};
  size_t best_n = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const size_t n = static_cast<size_t>(std::count(v.begin(), v.end(), v[i]));
    if (n > best_n) {
      best_n = n;
      best = v[i];
    }
  }
  return best;
}

struct Candidate {
  int32_t index = 0;
  pbd::seds::Demo demo;
};

std::string who(const std::string& dataset, int32_t index) {
  return "demo " + std::to_string(index) + " of " + dataset + " refused: ";
}

const char* velocity_name(pbd::seds::VelocityMethod m) {
  switch (m) {
    case pbd::seds::VelocityMethod::ForwardDifference: return "forward_difference";
    case pbd::seds::VelocityMethod::SavitzkyGolay: return "savitzky_golay";
    case pbd::seds::VelocityMethod::Recorded: return "recorded";
  }
  return "?";
}
const char* resample_name(pbd::seds::ResampleMode m) {
  switch (m) {
    case pbd::seds::ResampleMode::None: return "none";
    case pbd::seds::ResampleMode::Time: return "time";
    case pbd::seds::ResampleMode::ArcLength: return "arc_length";
  }
  return "?";
}
const char* scale_name(pbd::seds::ScaleMode m) {
  switch (m) {
    case pbd::seds::ScaleMode::None: return "none";
    case pbd::seds::ScaleMode::Rms: return "rms";
    case pbd::seds::ScaleMode::MaxDistance: return "max_distance";
    case pbd::seds::ScaleMode::Fixed: return "fixed";
  }
  return "?";
}

}  // namespace

const char* to_string(Reason r) {
  switch (r) {
    case Reason::WrongDimension: return "wrong dimension";
    case Reason::BadLayout: return "bad layout";
    case Reason::TooShort: return "too short";
    case Reason::NonFinite: return "non-finite value";
    case Reason::TimeBackwards: return "time going backwards";
    case Reason::WrongUnits: return "other units";
    case Reason::WrongFrame: return "other frame";
    case Reason::EndsFar: return "ends far from the others";
    case Reason::Preprocessing: return "preprocessing failed";
  }
  return "?";
}

const char* to_string(Input i) { return i == Input::Joints ? "joints" : "positions"; }

Input parse_input(const std::string& name) {
  if (name == "positions") return Input::Positions;
  if (name == "joints") return Input::Joints;
  throw std::invalid_argument("preprocessor parameter input = '" + name + "': must be 'positions' or 'joints'");
}

void validate(const PreprocessorConfig& c) {
  if (c.input == Input::Joints && c.expected_dim != 0 && c.expected_dim != 6)
    bad("expected_dim", c.expected_dim, "0 or 6 with input = joints");
  if (c.expected_dim < 0 || c.expected_dim > 7) bad("expected_dim", c.expected_dim, "0 (automatic) or 1..7");
  if (c.min_points < 3) bad("min_points", c.min_points, ">= 3");
  if (c.min_demos < 1) bad("min_demos", c.min_demos, ">= 1");
  if (std::isnan(c.max_end_distance) || std::isinf(c.max_end_distance)) bad("max_end_distance", c.max_end_distance, "finite");
  const auto& o = c.options;
  if (o.trim_speed < 0 || o.trim_speed >= 1 || !std::isfinite(o.trim_speed)) bad("trim_speed", o.trim_speed, "in [0, 1)");
  if (o.resample != pbd::seds::ResampleMode::None && o.resample_points < 3)
    bad("resample_points", o.resample_points, ">= 3 when resampling");
  if (o.subsample < 1) bad("subsample", o.subsample, ">= 1");
  if (o.velocity == pbd::seds::VelocityMethod::SavitzkyGolay) {
    if (o.sg_order < 1 || o.sg_order > 6) bad("sg_order", o.sg_order, "in 1..6");
    if (o.sg_window % 2 == 0 || o.sg_window < o.sg_order + 2)
      bad("sg_window", o.sg_window, "odd and >= sg_order + 2 (" + std::to_string(o.sg_order + 2) + ")");
  }
  if (o.scale_mode == pbd::seds::ScaleMode::Fixed && !(o.fixed_scale > 0)) bad("fixed_scale", o.fixed_scale, "> 0");
}

Result process(const std::string& dataset, const std::vector<RawDemo>& raw, const PreprocessorConfig& cfg) {
  Result r;
  try {
    // 0. joint space: the joints are the trajectory (a demo without them has a bad layout, refused below)
    std::vector<RawDemo> in_joints;
    if (cfg.input == Input::Joints) {
      in_joints.reserve(raw.size());
      for (const RawDemo& d : raw) {
        RawDemo j;
        j.dataset = d.dataset;
        j.index = d.index;
        j.robot_id = d.robot_id;
        j.frame = kJointFrame;
        j.units = "rad";
        j.dim = 6;
        j.length = d.length;
        j.start_stamp_ns = d.start_stamp_ns;
        j.time_s = d.time_s;
        j.positions = d.joints;   // sizes checked with the layout below (length × 6)
        j.source = d.source;
        in_joints.push_back(std::move(j));
      }
    }
    const std::vector<RawDemo>& demos = cfg.input == Input::Joints ? in_joints : raw;
    // 1. per-demo checks
    std::vector<int> dims;
    for (const RawDemo& d : demos) dims.push_back(static_cast<int>(d.dim));
    const int dim = cfg.expected_dim > 0 ? cfg.expected_dim : (dims.empty() ? 0 : most_common(dims));
    std::vector<std::string> units, frames;
    for (const RawDemo& d : demos)
      if (static_cast<int>(d.dim) == dim) {
        units.push_back(d.units);
        frames.push_back(d.frame);
      }
    const std::string unit = units.empty() ? std::string("m") : most_common(units);
    const std::string frame = frames.empty() ? std::string("base") : most_common(frames);
    std::vector<Candidate> cands;
    auto refuse = [&](int32_t index, Reason reason, const std::string& why) {
      r.refused.push_back({index, reason, who(dataset, index) + to_string(reason) + ": " + why});
    };
    for (const RawDemo& d : demos) {
      const size_t n = d.time_s.size();
      if (static_cast<int>(d.dim) != dim) {
        refuse(d.index, Reason::WrongDimension, "dim = " + std::to_string(d.dim) + ", the dataset's is " + std::to_string(dim));
        continue;
      }
      if (cfg.input == Input::Joints && d.positions.size() != n * 6) {
        refuse(d.index, Reason::BadLayout, "input = joints: " + std::to_string(d.positions.size()) +
                                               " joint values for " + std::to_string(n) + " samples (expected " +
                                               std::to_string(n * 6) + ": length × 6)");
        continue;
      }
      if (dim < 1 || dim > 7 || n != d.length || d.positions.size() != n * d.dim ||
          !(d.velocities.empty() || d.velocities.size() == n * d.dim)) {
        refuse(d.index, Reason::BadLayout,
               "length " + std::to_string(d.length) + ", " + std::to_string(n) + " time stamps, " +
                   std::to_string(d.positions.size()) + " position values, " + std::to_string(d.velocities.size()) +
                   " velocity values for dim " + std::to_string(d.dim) + " (expected length × dim)");
        continue;
      }
      if (d.units != unit) {
        refuse(d.index, Reason::WrongUnits, "units '" + d.units + "', the dataset's are '" + unit + "'");
        continue;
      }
      if (d.frame != frame) {
        refuse(d.index, Reason::WrongFrame, "frame '" + d.frame + "', the dataset's is '" + frame + "'");
        continue;
      }
      std::string bad_value;
      for (size_t i = 0; i < n && bad_value.empty(); ++i) {
        if (!std::isfinite(d.time_s[i])) bad_value = "time_s = " + num(d.time_s[i]) + " at sample " + std::to_string(i);
        for (uint32_t c = 0; c < d.dim && bad_value.empty(); ++c) {
          const double p = d.positions[i * d.dim + c];
          if (!std::isfinite(p))
            bad_value = "position[" + std::to_string(c) + "] = " + num(p) + " at sample " + std::to_string(i);
          else if (!d.velocities.empty() && !std::isfinite(d.velocities[i * d.dim + c]))
            bad_value = "velocity[" + std::to_string(c) + "] = " + num(d.velocities[i * d.dim + c]) + " at sample " +
                        std::to_string(i);
        }
      }
      if (!bad_value.empty()) {
        refuse(d.index, Reason::NonFinite, bad_value);
        continue;
      }
      // samples, dropping a repeated time stamp
      std::vector<size_t> keep;
      std::string backwards;
      for (size_t i = 0; i < n; ++i) {
        if (!keep.empty()) {
          const double prev = d.time_s[keep.back()];
          if (d.time_s[i] == prev) continue;
          if (d.time_s[i] < prev) {
            backwards = "time_s = " + num(d.time_s[i]) + " s at sample " + std::to_string(i) + " < " + num(prev) +
                        " s before it";
            break;
          }
        }
        keep.push_back(i);
      }
      if (!backwards.empty()) {
        refuse(d.index, Reason::TimeBackwards, backwards);
        continue;
      }
      if (keep.size() < static_cast<size_t>(cfg.min_points)) {
        refuse(d.index, Reason::TooShort, std::to_string(keep.size()) + " samples < min_points " + std::to_string(cfg.min_points));
        continue;
      }
      Candidate c;
      c.index = d.index;
      c.demo.source = dataset + " demo " + std::to_string(d.index);
      c.demo.t.reserve(keep.size());
      c.demo.pos.resize(dim, static_cast<Eigen::Index>(keep.size()));
      const bool vel = !d.velocities.empty();
      if (vel) c.demo.vel.resize(dim, static_cast<Eigen::Index>(keep.size()));
      for (size_t j = 0; j < keep.size(); ++j) {
        c.demo.t.push_back(d.time_s[keep[j]]);
        for (int k = 0; k < dim; ++k) {
          c.demo.pos(k, static_cast<Eigen::Index>(j)) = d.positions[keep[j] * d.dim + k];
          if (vel) c.demo.vel(k, static_cast<Eigen::Index>(j)) = d.velocities[keep[j] * d.dim + k];
        }
      }
      cands.push_back(std::move(c));
    }

    // 2. end points: each against the coordinate-wise median of the others'
    if (cfg.max_end_distance > 0 && cands.size() >= 2) {
      std::vector<bool> far(cands.size(), false);
      std::vector<std::string> why(cands.size());
      for (size_t a = 0; a < cands.size(); ++a) {
        Eigen::VectorXd med(dim);
        for (int k = 0; k < dim; ++k) {
          std::vector<double> v;
          for (size_t b = 0; b < cands.size(); ++b)
            if (b != a) v.push_back(cands[b].demo.pos(k, cands[b].demo.pos.cols() - 1));
          std::sort(v.begin(), v.end());
          const size_t m = v.size();
          med[k] = m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
        }
        const double dist = (cands[a].demo.pos.rightCols(1) - med).norm();
        if (dist > cfg.max_end_distance) {
          far[a] = true;
          why[a] = "ends " + num(dist) + " " + unit + " from the median end of the others > max_end_distance " +
                   num(cfg.max_end_distance) + " " + unit;
        }
      }
      std::vector<Candidate> kept;
      for (size_t a = 0; a < cands.size(); ++a) {
        if (far[a]) refuse(cands[a].index, Reason::EndsFar, why[a]);
        else kept.push_back(std::move(cands[a]));
      }
      cands.swap(kept);
    }

    // 3. the learning core's preprocessing; a demo it refuses alone is refused, the rest go through
    pbd::seds::PreprocessOptions opt = cfg.options;
    opt.end_tolerance = 0.0;   // replaced by max_end_distance above
    auto make_set = [&](const std::vector<Candidate>& cs) {
      pbd::seds::DemoSet s;
      s.name = dataset;
      s.units = unit;
      s.frame = frame;
      for (const Candidate& c : cs) s.demos.push_back(c.demo);
      return s;
    };
    pbd::seds::TrainingSet ts;
    bool done = false;
    if (static_cast<int>(cands.size()) >= cfg.min_demos) {
      try {
        ts = pbd::seds::preprocess(make_set(cands), opt);
        done = true;
      } catch (const pbd::seds::Error&) {
        Eigen::VectorXd target = opt.target;
        if (target.size() == 0) {
          target = Eigen::VectorXd::Zero(dim);
          for (const Candidate& c : cands) target += c.demo.pos.rightCols(1);
          target /= static_cast<double>(cands.size());
        }
        std::vector<Candidate> kept;
        for (Candidate& c : cands) {
          pbd::seds::PreprocessOptions one = opt;
          one.target = target;
          try {
            pbd::seds::preprocess(make_set({c}), one);
            kept.push_back(std::move(c));
          } catch (const pbd::seds::Error& e) {
            refuse(c.index, Reason::Preprocessing, e.what());
          }
        }
        cands.swap(kept);
        if (static_cast<int>(cands.size()) >= cfg.min_demos) {
          try {
            ts = pbd::seds::preprocess(make_set(cands), opt);
            done = true;
          } catch (const pbd::seds::Error& e) {
            r.summary = dataset + ": preprocessing failed: " + e.what();
          }
        }
      }
    }
    std::sort(r.refused.begin(), r.refused.end(), [](const Refusal& a, const Refusal& b) { return a.index < b.index; });
    if (!done) {
      if (r.summary.empty())
        r.summary = dataset + ": " + std::to_string(cands.size()) + " demonstration(s) left of " +
                    std::to_string(demos.size()) + " < min_demos " + std::to_string(cfg.min_demos) + "; " +
                    std::to_string(r.refused.size()) + " refused";
      return r;
    }

    // 4. the message
    TrainingSetMsg& m = r.message;
    m.dataset = dataset;
    m.frame = frame;
    m.units = unit;
    m.dim = static_cast<uint32_t>(dim);
    m.target.assign(ts.target.data(), ts.target.data() + dim);
    double dt_sum = 0;
    for (size_t n = 0; n < cands.size(); ++n) {
      m.lengths.push_back(static_cast<uint32_t>(ts.lengths[n]));
      m.demo_indices.push_back(cands[n].index);
      r.accepted.push_back(cands[n].index);
      const auto& t = ts.t[n];
      for (double v : t) m.time_s.push_back(v);
      if (t.size() > 1) dt_sum += (t.back() - t.front()) / static_cast<double>(t.size() - 1);
    }
    m.positions.reserve(static_cast<size_t>(ts.size()) * dim);
    m.velocities.reserve(static_cast<size_t>(ts.size()) * dim);
    for (int j = 0; j < ts.size(); ++j)
      for (int k = 0; k < dim; ++k) {
        m.positions.push_back(ts.x(k, j) * ts.scale);
        m.velocities.push_back(ts.xd(k, j) * ts.scale);
      }
    if (opt.resample == pbd::seds::ResampleMode::Time && !cands.empty()) m.dt_s = dt_sum / static_cast<double>(cands.size());
    m.preprocessing = {{"input", to_string(cfg.input)},
                       {"velocity", velocity_name(opt.velocity)},
                       {"trim_speed", num(opt.trim_speed)},
                       {"resample", resample_name(opt.resample)},
                       {"resample_points", std::to_string(opt.resample_points)},
                       {"scale_mode", scale_name(opt.scale_mode)},
                       {"scale", exact(ts.scale)},
                       {"subsample", std::to_string(opt.subsample)},
                       {"max_end_distance_" + unit, num(cfg.max_end_distance)},
                       {"refused_indices", ""},
                       {"record", ts.preprocessing}};
    std::string refused;
    for (const Refusal& f : r.refused) refused += (refused.empty() ? "" : ",") + std::to_string(f.index);
    m.preprocessing[9].second = refused;
    r.training = std::move(ts);
    r.ok = true;
    r.summary = dataset + ": " + std::to_string(r.accepted.size()) + " demonstration(s) preprocessed, " +
                std::to_string(r.refused.size()) + " refused";
  } catch (const std::exception& e) {
    r.ok = false;
    r.summary = dataset + ": " + e.what();
  }
  return r;
}

Preprocessor::Preprocessor(PreprocessorConfig config) : cfg_(std::move(config)) { validate(cfg_); }

void Preprocessor::add(RawDemo demo) {
  auto& set = demos_[demo.dataset];
  const int32_t index = demo.index;
  set[index] = std::move(demo);
}

bool Preprocessor::remove(const std::string& dataset, int32_t index) {
  auto it = demos_.find(dataset);
  if (it == demos_.end()) return false;
  return it->second.erase(index) > 0;
}

size_t Preprocessor::size(const std::string& dataset) const {
  auto it = demos_.find(dataset);
  return it == demos_.end() ? 0 : it->second.size();
}

std::vector<std::string> Preprocessor::datasets() const {
  std::vector<std::string> v;
  for (const auto& kv : demos_) v.push_back(kv.first);
  return v;
}

Result Preprocessor::process(const std::string& dataset) const {
  std::vector<RawDemo> v;
  auto it = demos_.find(dataset);
  if (it != demos_.end())
    for (const auto& kv : it->second) v.push_back(kv.second);
  return pbd::preprocessor::process(dataset, v, cfg_);
}

pbd::seds::DemoSet to_demo_set(const TrainingSetMsg& m) {
  const int d = static_cast<int>(m.dim);
  if (d < 1 || d > 7) throw pbd::seds::Error("training set '" + m.dataset + "': dim = " + std::to_string(d) + ": must be 1..7");
  size_t total = 0;
  for (uint32_t n : m.lengths) total += n;
  if (m.time_s.size() != total || m.positions.size() != total * d || m.velocities.size() != total * d ||
      m.target.size() != static_cast<size_t>(d) || m.demo_indices.size() != m.lengths.size())
    throw pbd::seds::Error("training set '" + m.dataset + "': array sizes do not match lengths × dim");
  pbd::seds::DemoSet s;
  s.name = m.dataset;
  s.units = m.units;
  s.frame = m.frame;
  size_t off = 0;
  for (size_t n = 0; n < m.lengths.size(); ++n) {
    pbd::seds::Demo dm;
    const Eigen::Index N = m.lengths[n];
    dm.source = m.dataset + " demo " + std::to_string(m.demo_indices[n]);
    dm.pos.resize(d, N);
    dm.vel.resize(d, N);
    for (Eigen::Index j = 0; j < N; ++j) {
      dm.t.push_back(m.time_s[off + static_cast<size_t>(j)]);
      for (int k = 0; k < d; ++k) {
        dm.pos(k, j) = m.target[k] + m.positions[(off + static_cast<size_t>(j)) * d + k];
        dm.vel(k, j) = m.velocities[(off + static_cast<size_t>(j)) * d + k];
      }
    }
    off += static_cast<size_t>(N);
    s.demos.push_back(std::move(dm));
  }
  return s;
}

}  // namespace pbd::preprocessor
