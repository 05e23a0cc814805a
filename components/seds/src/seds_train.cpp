#include "pbd/seds/seds.hpp"
namespace pbd::seds {
const char* to_string(TrainStatus) { return ""; }
const char* to_string(Solver) { return ""; }
SedsResult train_seds(const TrainingSet&, const Gmm&, const SedsOptions&, const ProgressCallback&) { return {}; }
}
