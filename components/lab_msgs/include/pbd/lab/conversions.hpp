// pbd::lab — the one place where the lab components' DDS-free cores meet the IDL topic types (issue 9).
//
// Every adapter (demo_recorder, preprocessor, trainer, ds_policy_executor, the simulated lab) converts through
// these functions and nowhere else, so the conventions that differ between the IDL and pbd::seds are handled once:
//
//  * DsModel.scale (IDL) is model coordinates per unit: x̃ = (x − target) · scale_idl.
//    pbd::seds::DsModel::scale is units per normalised unit: x = target + scale_seds · x̃.   scale_idl = 1 / scale_seds.
//  * DsModel.stability_margin (IDL) is min_k −λmax(A_kᵀP + P A_k) (> 0: stable);
//    pbd::seds::DsModel::stability_margin is max_k λmax(...) (< 0: stable).               margin_idl = −margin_seds.
//  * DsModel.means / covariances (IDL) are the joint (x, ẋ) GMM, K × 2d and K × 2d × 2d; the SEDS gating keeps only
//    the position marginal: to_msg writes the x block (mu, sigma, normalised) and zeros elsewhere, from_msg reads the
//    x block.
//  * DsModel v2 carries `model_file` (the YAML model file, bit for bit) and the velocity shaping; from_msg parses
//    model_file when it is there (it is authoritative: the file format re-verifies stability on load), else it
//    rebuilds the model from the fields (and refuses an unstable one).
#pragma once

#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Training.h>
#include <pbd/preprocessor/preprocessor.hpp>
#include <pbd/recorder/demo_recorder.hpp>
#include <pbd/seds/model_io.hpp>
#include <pbd/trainer/trainer.hpp>

#include <string>

namespace pbd::lab {

/// recorder → demos/raw: positions (dim 3, or the joints with dim 6, units rad, frame "joints" when
/// `joints_as_positions`), orientations, joints.
pbd::msg::Demonstration to_msg(const pbd::recorder::Demonstration& demo, bool joints_as_positions = false);
/// demos/raw → the preprocessor's input (joints included: the preprocessor's `input: joints` trains on them).
pbd::preprocessor::RawDemo from_msg(const pbd::msg::Demonstration& msg);

/// preprocessor → demos/processed (the scale is taken from the preprocessing record's `scale` entry).
pbd::msg::TrainingSet to_msg(const pbd::preprocessor::TrainingSetMsg& set, int64_t stamp_ns);
/// demos/processed → the trainer's view of it.
pbd::preprocessor::TrainingSetMsg from_msg(const pbd::msg::TrainingSet& msg);

/// trainer/request → the trainer core's request (objective enum → name, stability, options).
pbd::trainer::TrainRequest from_msg(const pbd::msg::TrainRequest& msg);
/// The trainer core's progress → trainer/progress.
void to_msg(const pbd::trainer::Progress& p, int64_t stamp_ns, pbd::msg::TrainProgress& out);

/// A model file → models/ds (v2: every field of the file, and the file itself in `model_file`).
pbd::msg::DsModel to_msg(const pbd::seds::ModelFile& file, const std::string& dataset, int64_t stamp_ns,
                         const std::string& trainer_version = "pbdds-trainer 1");
/// models/ds → a model file. Throws pbd::seds::Error (a malformed or unstable model).
pbd::seds::ModelFile from_msg(const pbd::msg::DsModel& msg);

}  // namespace pbd::lab
