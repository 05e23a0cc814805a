// A one-Gaussian linear DS toward `target` (A = -1.5 I, parametrised stability, rate shaping near the target):
// the model the executor tests publish on models/ds when what they test is not the learning.
#pragma once

#include <pbd/seds/model_io.hpp>
#include <pbd/ur/kinematics.hpp>

#include <string>

namespace pbd::test {

inline pbd::seds::ModelFile linear_ds_model(const std::string& name, const pbd::ur::Vec3& target) {
  pbd::seds::ModelFile f;
  auto& m = f.model;
  m.name = name;
  m.d = 3;
  m.priors = Eigen::VectorXd::Ones(1);
  m.mu = Eigen::MatrixXd::Zero(3, 1);
  m.sigma = {Eigen::MatrixXd::Identity(3, 3)};
  m.A = {-1.5 * Eigen::MatrixXd::Identity(3, 3)};
  m.P = Eigen::MatrixXd::Identity(3, 3);
  m.target = Eigen::Vector3d(target[0], target[1], target[2]);
  m.scale = 0.1;
  m.stability = pbd::seds::StabilityMode::Parametrised;
  m.shaping.min_rate = 1.0;
  m.shaping.rate_radius = 0.02;
  m.stability_margin = -3.0;
  return f;
}

}  // namespace pbd::test
