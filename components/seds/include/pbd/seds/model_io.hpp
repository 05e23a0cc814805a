// pbd::seds — versioned YAML model files.
//
//   format: pbdds-ds-model
//   version: 2
//   name, d, k, units, frame, scale, target [d], objective (likelihood|mse),
//   stability (constraint|parametrised|lyapunov), solver, stability_margin,
//   priors [K], components: [{mu: [d], sigma: [[row]...], A: [[row]...]}...], P: [[row]...],
//   shaping: {min_rate, rate_radius, max_speed, speed_onset, approach_rate}   (version 2; types.hpp: VelocityShaping)
//   training: {k, seed, objective, stability, solver, preprocessing, options: {string: string}},
//   metrics: {name: number}
//
// Version rules: a build writes kModelFileVersion and reads every version from 1 up to it; a newer version only
// adds keys, and a key missing from an older file means the behaviour of that version (version 1 has no
// `shaping`: the learned field is executed as is). A file of a newer version than the build is refused (its
// keys could change the motion), as is a key that its version does not have.
//
// Every double is written with max_digits10 significant digits (%.17g; ±.inf/.nan as YAML spells them) so
// save → load reproduces the model bit for bit. Load errors name file, line (1-based) and key.
#pragma once

#include "pbd/seds/types.hpp"

#include <cstdint>
#include <map>
#include <string>

namespace pbd::seds {

/// The model-file version this build writes (it reads 1..kModelFileVersion).
inline constexpr int kModelFileVersion = 2;

/// How a model was trained (free-form where the trainer needs it).
struct TrainingInfo {
  int k = 0;                                    ///< number of Gaussians used
  std::uint64_t seed = 0;                       ///< seed of k-means/EM/optimiser
  std::string objective;                        ///< "likelihood" or "mse"
  std::string stability;                        ///< "constraint", "parametrised" or "lyapunov"
  std::string solver;                           ///< e.g. "ipopt", "nlopt:slsqp"
  std::string preprocessing;                    ///< TrainingSet::preprocessing record
  std::map<std::string, std::string> options;   ///< any further settings (solver options, tolerances, data files)
};

/// Everything a model file holds.
struct ModelFile {
  DsModel model;                                ///< the dynamical system (with target, scale, units, frame)
  TrainingInfo training;                        ///< training settings
  std::map<std::string, double> metrics;        ///< named figures (e.g. "vrmse": 8.1, units of the model)
};

/// Serialises to YAML text. Throws Error if the model is invalid (validate(DsModel)) or not stable
/// (stability_margin(model) ≥ 0). The stored stability_margin is recomputed from A_k (and P), not copied.
std::string format_model(const ModelFile& file);
/// Parses YAML text; `source` names it in errors ("file.yaml:12: key 'components[2].A': ..."). The stability
/// margin is recomputed from the stored A_k and P (ds.hpp: stability_margin), never taken from the file: a model
/// that is not stable (margin ≥ 0) is refused with an error naming the component, its λmax and the limit 0.
ModelFile parse_model(const std::string& text, const std::string& source = "<string>");
/// Writes a model file (throws Error if it cannot be written).
void save_model(const std::string& path, const ModelFile& file);
/// Reads and validates a model file.
ModelFile load_model(const std::string& path);

/// "likelihood"/"mse" and "constraint"/"parametrised"/"lyapunov" names of the enums (parse throws Error).
std::string to_string(Objective o);
std::string to_string(StabilityMode s);
Objective parse_objective(const std::string& s);
StabilityMode parse_stability_mode(const std::string& s);

}  // namespace pbd::seds
