// config/compositions/sim_lab_record.yaml is sim_lab.yaml plus a `recording` process: the same processes,
// machines, clocks and component parameters, so a recorded run is the main job's run.
#include <pbd/composition_loader.hpp>

#include <gtest/gtest.h>

namespace {

TEST(SimLabRecord, IsSimLabPlusTheRecordingProcess) {
  const std::string dir = std::string(PBD_SOURCE_DIR) + "/config/compositions/";
  const pbd::Composition lab = pbd::load_composition(dir + "sim_lab.yaml");
  const pbd::Composition rec = pbd::load_composition(dir + "sim_lab_record.yaml");
  ASSERT_EQ(rec.processes.size(), lab.processes.size() + 1);
  EXPECT_EQ(rec.processes.front().name, "recording");
  ASSERT_EQ(rec.processes.front().components.size(), 1u);
  EXPECT_EQ(rec.processes.front().components.front().type, "mcap_recorder");
  EXPECT_EQ(rec.dds.domain, lab.dds.domain);
  EXPECT_EQ(rec.machines.size(), lab.machines.size());
  for (size_t i = 0; i < lab.processes.size(); ++i) {
    const pbd::ProcessSpec& a = lab.processes[i];
    const pbd::ProcessSpec& b = rec.processes[i + 1];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.machine, b.machine) << a.name;
    EXPECT_EQ(a.ends_launch, b.ends_launch) << a.name;
    ASSERT_EQ(a.components.size(), b.components.size()) << a.name;
    for (size_t k = 0; k < a.components.size(); ++k) {
      EXPECT_EQ(a.components[k].type, b.components[k].type) << a.name;
      EXPECT_EQ(a.components[k].name, b.components[k].name) << a.name;
      EXPECT_TRUE(a.components[k].params == b.components[k].params) << a.name << "/" << a.components[k].name;
    }
  }
}

}  // namespace
