// pbd::lab — conversions between the lab cores and the IDL topic types (see the header for the conventions).
#include "pbd/lab/conversions.hpp"

#include <pbd/seds/ds.hpp>
#include <pbd/topic_traits.hpp>

#include <cmath>
#include <cstdlib>
#include <limits>

namespace pbd::lab {

namespace {
template <class T>
std::vector<double> vec(const T& s) {
  return std::vector<double>(s.begin(), s.end());
}
double metric(const pbd::seds::ModelFile& f, const char* key, double fallback) {
  auto it = f.metrics.find(key);
  return it == f.metrics.end() ? fallback : it->second;
}
}  // namespace

pbd::msg::Demonstration to_msg(const pbd::recorder::Demonstration& d, bool joints_as_positions) {
  pbd::msg::Demonstration m;
  m.schema_version(pbd::TopicTraits<pbd::msg::Demonstration>::schema_version);
  m.dataset(d.dataset);
  m.index(d.index);
  m.robot_id(d.robot_id);
  m.frame(joints_as_positions ? pbd::preprocessor::kJointFrame : d.frame);
  m.units(joints_as_positions ? "rad" : d.units);
  m.dim(joints_as_positions ? 6 : 3);
  m.length(static_cast<uint32_t>(d.length()));
  m.start_stamp_ns(d.start_stamp_ns);
  m.time_s(d.time_s);
  m.positions(joints_as_positions ? d.joints : d.positions);
  m.source(d.source);
  m.orientations(d.orientations);
  m.joints(d.joints);
  return m;
}

pbd::preprocessor::RawDemo from_msg(const pbd::msg::Demonstration& m) {
  pbd::preprocessor::RawDemo r;
  r.dataset = m.dataset();
  r.index = m.index();
  r.robot_id = m.robot_id();
  r.frame = m.frame();
  r.units = m.units();
  r.dim = m.dim();
  r.length = m.length();
  r.start_stamp_ns = m.start_stamp_ns();
  r.time_s = m.time_s();
  r.positions = m.positions();
  r.velocities = m.velocities();
  r.source = m.source();
  r.joints = m.joints();
  return r;
}

pbd::msg::TrainingSet to_msg(const pbd::preprocessor::TrainingSetMsg& s, int64_t stamp_ns) {
  pbd::msg::TrainingSet m;
  m.schema_version(pbd::TopicTraits<pbd::msg::TrainingSet>::schema_version);
  m.dataset(s.dataset);
  m.frame(s.frame);
  m.units(s.units);
  m.dim(s.dim);
  m.lengths(s.lengths);
  m.demo_indices(s.demo_indices);
  m.time_s(s.time_s);
  m.positions(s.positions);
  m.velocities(s.velocities);
  m.target(s.target);
  m.dt_s(s.dt_s);
  double scale = 0;
  for (const auto& kv : s.preprocessing) {
    pbd::msg::KeyValue k;
    k.key(kv.first);
    k.value(kv.second);
    m.preprocessing().push_back(k);
    if (kv.first == "scale") scale = std::strtod(kv.second.c_str(), nullptr);
  }
  m.scale(scale);
  m.stamp_ns(s.stamp_ns != 0 ? s.stamp_ns : stamp_ns);
  return m;
}

pbd::preprocessor::TrainingSetMsg from_msg(const pbd::msg::TrainingSet& m) {
  pbd::preprocessor::TrainingSetMsg s;
  s.dataset = m.dataset();
  s.frame = m.frame();
  s.units = m.units();
  s.dim = m.dim();
  s.lengths = m.lengths();
  s.demo_indices = m.demo_indices();
  s.time_s = m.time_s();
  s.positions = m.positions();
  s.velocities = m.velocities();
  s.target = m.target();
  s.dt_s = m.dt_s();
  for (const auto& kv : m.preprocessing()) s.preprocessing.emplace_back(kv.key(), kv.value());
  s.stamp_ns = m.stamp_ns();
  return s;
}

pbd::trainer::TrainRequest from_msg(const pbd::msg::TrainRequest& m) {
  pbd::trainer::TrainRequest r;
  r.request_id = m.request_id();
  r.dataset = m.dataset();
  r.model_name = m.model_name();
  // OBJECTIVE_LIKELIHOOD is 0, the enum's default: a request that names no objective keeps the composition's,
  // unless an option says otherwise ("objective" = "likelihood").
  r.objective = m.objective() == pbd::msg::OBJECTIVE_MSE ? "mse" : "";
  r.solver = m.solver();
  r.k = m.k();
  r.k_max = m.k_max();
  r.max_iterations = m.max_iterations();
  r.tolerance = m.tolerance();
  r.stability_margin = m.stability_margin();
  r.seed = m.seed();
  for (const auto& kv : m.options()) {
    if (kv.key() == "objective") r.objective = kv.value();
    else r.options.emplace_back(kv.key(), kv.value());
  }
  if (!m.stability().empty()) r.options.emplace_back("stability", m.stability());
  r.stamp_ns = m.stamp_ns();
  return r;
}

void to_msg(const pbd::trainer::Progress& p, int64_t stamp_ns, pbd::msg::TrainProgress& m) {
  m.schema_version(pbd::TopicTraits<pbd::msg::TrainProgress>::schema_version);
  m.request_id(p.request_id);
  m.model_name(p.model_name);
  m.phase(static_cast<pbd::msg::TrainPhase>(static_cast<int>(p.phase)));   // same order: Queued .. Cancelled
  m.k(p.k);
  m.iteration(p.iteration);
  m.max_iterations(p.max_iterations);
  m.cost(p.cost);
  m.constraint_violation(p.constraint_violation);
  m.elapsed_s(p.elapsed_s);
  m.stamp_ns(stamp_ns);
  m.message(p.message);
}

pbd::msg::DsModel to_msg(const pbd::seds::ModelFile& f, const std::string& dataset, int64_t stamp_ns,
                         const std::string& trainer_version) {
  const pbd::seds::DsModel& md = f.model;
  const int d = md.d, K = md.k(), D = 2 * d;
  pbd::msg::DsModel m;
  m.schema_version(pbd::TopicTraits<pbd::msg::DsModel>::schema_version);
  m.name(md.name);
  m.dataset(dataset);
  m.dim(static_cast<uint32_t>(d));
  m.k(static_cast<uint32_t>(K));
  std::vector<double> priors(K), means(static_cast<size_t>(K) * D, 0.0), covs(static_cast<size_t>(K) * D * D, 0.0),
      a(static_cast<size_t>(K) * d * d), p(static_cast<size_t>(d) * d), target(d);
  for (int k = 0; k < K; ++k) {
    priors[k] = md.priors(k);
    for (int i = 0; i < d; ++i) {
      means[static_cast<size_t>(k) * D + i] = md.mu(i, k);
      for (int j = 0; j < d; ++j) {
        covs[(static_cast<size_t>(k) * D + i) * D + j] = md.sigma[k](i, j);
        a[(static_cast<size_t>(k) * d + i) * d + j] = md.A[k](i, j);
      }
    }
  }
  for (int i = 0; i < d; ++i) {
    target[i] = md.target(i);
    for (int j = 0; j < d; ++j) p[static_cast<size_t>(i) * d + j] = md.P.size() ? md.P(i, j) : (i == j ? 1.0 : 0.0);
  }
  m.priors(priors);
  m.means(means);
  m.covariances(covs);
  m.a_matrices(a);
  m.p_matrix(p);
  m.target(target);
  m.scale(1.0 / md.scale);                                   // IDL: model coordinates per unit
  m.frame(md.frame);
  m.units(md.units);
  m.objective(md.objective == pbd::seds::Objective::Mse ? pbd::msg::OBJECTIVE_MSE : pbd::msg::OBJECTIVE_LIKELIHOOD);
  m.solver(md.solver);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  m.fit().log_likelihood(nan);
  m.fit().mse(nan);
  m.fit().velocity_rmse(metric(f, "vrmse", nan));
  m.fit().final_cost(nan);
  m.fit().training_time_s(metric(f, "training_time_s", nan));
  m.fit().iterations(0);
  m.fit().samples(0);
  m.fit().converged(metric(f, "converged", 0) > 0);
  m.stability_margin(-pbd::seds::stability_margin(md));      // IDL: > 0 stable
  m.stamp_ns(stamp_ns);
  m.trainer_version(trainer_version);
  m.stability(pbd::seds::to_string(md.stability));
  m.shaping().min_rate(md.shaping.min_rate);
  m.shaping().rate_radius(md.shaping.rate_radius);
  m.shaping().max_speed(md.shaping.max_speed);
  m.shaping().speed_onset(md.shaping.speed_onset);
  m.shaping().approach_rate(md.shaping.approach_rate);
  m.model_file(pbd::seds::format_model(f));
  return m;
}

pbd::seds::ModelFile from_msg(const pbd::msg::DsModel& m) {
  if (!m.model_file().empty()) return pbd::seds::parse_model(m.model_file(), "models/ds " + m.name());
  const int d = static_cast<int>(m.dim()), K = static_cast<int>(m.k()), D = 2 * d;
  auto need = [&](const char* field, size_t have, size_t want) {
    if (have != want)
      throw pbd::seds::Error("models/ds " + m.name() + ": `" + field + "` has " + std::to_string(have) +
                             " values, expected " + std::to_string(want));
  };
  need("priors", m.priors().size(), static_cast<size_t>(K));
  need("means", m.means().size(), static_cast<size_t>(K) * D);
  need("covariances", m.covariances().size(), static_cast<size_t>(K) * D * D);
  need("a_matrices", m.a_matrices().size(), static_cast<size_t>(K) * d * d);
  need("p_matrix", m.p_matrix().size(), static_cast<size_t>(d) * d);
  need("target", m.target().size(), static_cast<size_t>(d));
  if (!(m.scale() > 0) || !std::isfinite(m.scale()))
    throw pbd::seds::Error("models/ds " + m.name() + ": scale " + std::to_string(m.scale()) + " is not > 0");
  pbd::seds::ModelFile f;
  pbd::seds::DsModel& md = f.model;
  md.name = m.name();
  md.d = d;
  md.priors.resize(K);
  md.mu.resize(d, K);
  md.sigma.assign(K, Eigen::MatrixXd(d, d));
  md.A.assign(K, Eigen::MatrixXd(d, d));
  md.P.resize(d, d);
  md.target.resize(d);
  for (int k = 0; k < K; ++k) {
    md.priors(k) = m.priors()[k];
    for (int i = 0; i < d; ++i) {
      md.mu(i, k) = m.means()[static_cast<size_t>(k) * D + i];
      for (int j = 0; j < d; ++j) {
        md.sigma[k](i, j) = m.covariances()[(static_cast<size_t>(k) * D + i) * D + j];
        md.A[k](i, j) = m.a_matrices()[(static_cast<size_t>(k) * d + i) * d + j];
      }
    }
  }
  for (int i = 0; i < d; ++i) {
    md.target(i) = m.target()[i];
    for (int j = 0; j < d; ++j) md.P(i, j) = m.p_matrix()[static_cast<size_t>(i) * d + j];
  }
  md.scale = 1.0 / m.scale();
  md.units = m.units();
  md.frame = m.frame();
  md.objective = m.objective() == pbd::msg::OBJECTIVE_MSE ? pbd::seds::Objective::Mse : pbd::seds::Objective::Likelihood;
  md.stability = m.stability().empty() ? pbd::seds::StabilityMode::Constraint : pbd::seds::parse_stability_mode(m.stability());
  md.solver = m.solver();
  md.shaping.min_rate = m.shaping().min_rate();
  md.shaping.rate_radius = m.shaping().rate_radius();
  md.shaping.max_speed = m.shaping().max_speed();
  md.shaping.speed_onset = m.shaping().speed_onset();
  md.shaping.approach_rate = m.shaping().approach_rate();
  pbd::seds::validate(md);
  md.stability_margin = pbd::seds::stability_margin(md);
  if (!(md.stability_margin < 0))
    throw pbd::seds::Error("models/ds " + m.name() + ": not stable (max_k lambda_max = " +
                           std::to_string(md.stability_margin) + ", must be < 0)");
  return f;
}

}  // namespace pbd::lab
