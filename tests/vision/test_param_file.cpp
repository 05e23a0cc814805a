// pbd::vision param_file: `pbd calibrate camera` writes the extrinsic and the residual into a composition's
// parameters in place (flow and block params, keys added or replaced), comments and ${...} kept.
#include <pbd/vision/param_file.hpp>

#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

using namespace pbd::vision;

namespace {

const char* kComposition = R"(# a lab with a safety monitor
name: lab
dds: { domain: ${PBD_LAB_DOMAIN:-0} }
processes:
  - name: safety
    components:
      - type: safety_monitor
        name: monitor
        params: { robot_id: ur10, extrinsic: [0, 0, 0, 0, 0, 0], port_base: ${PBD_PORT:-0} }   # calibrated
  - name: other
    components:
      - type: safety_monitor
        name: monitor2
        params:
          robot_id: ur10      # keep me
          calibration_residual: 0.5
      - type: safety_monitor
        name: bare
)";

const std::vector<std::pair<std::string, std::string>> kValues{
    {"extrinsic", "[0.1, -1.2, 1.5, 2.1, 0.3, -0.4]"}, {"calibration_residual", "0.0042"}};

YAML::Node params_of(const std::string& text, const std::string& name) {
  std::string masked = text;
  for (std::size_t i; (i = masked.find("${")) != std::string::npos;) masked.replace(i, masked.find('}', i) - i + 1, "0");
  for (const auto& p : YAML::Load(masked)["processes"])
    for (const auto& c : p["components"])
      if (c["name"].as<std::string>() == name) return c["params"];
  return {};
}

void expect_values(const YAML::Node& p) {
  ASSERT_TRUE(p && p["extrinsic"] && p["calibration_residual"]);
  ASSERT_EQ(p["extrinsic"].size(), 6u);
  EXPECT_DOUBLE_EQ(p["extrinsic"][1].as<double>(), -1.2);
  EXPECT_DOUBLE_EQ(p["calibration_residual"].as<double>(), 0.0042);
}

}  // namespace

TEST(ParamFile, FlowParamsReplacedAndAddedCommentsKept) {
  const std::string out = set_component_params(kComposition, "monitor", kValues);
  expect_values(params_of(out, "monitor"));
  EXPECT_EQ(params_of(out, "monitor")["robot_id"].as<std::string>(), "ur10");
  EXPECT_NE(out.find("port_base: ${PBD_PORT:-0} }   # calibrated"), std::string::npos) << out;
  EXPECT_NE(out.find("# a lab with a safety monitor"), std::string::npos);
  EXPECT_NE(out.find("dds: { domain: ${PBD_LAB_DOMAIN:-0} }"), std::string::npos);
  EXPECT_FALSE(params_of(out, "monitor2")["extrinsic"]);   // the others untouched
  // written twice: the same text (values replaced, not added again)
  EXPECT_EQ(set_component_params(out, "monitor", kValues), out);
}

TEST(ParamFile, BlockParamsAndNoParams) {
  const std::string out = set_component_params(kComposition, "monitor2", kValues);
  expect_values(params_of(out, "monitor2"));
  EXPECT_NE(out.find("robot_id: ur10      # keep me"), std::string::npos) << out;
  const std::string out2 = set_component_params(out, "bare", kValues);
  expect_values(params_of(out2, "bare"));
  expect_values(params_of(out2, "monitor2"));
}

TEST(ParamFile, ErrorsNameTheFileAndComponent) {
  try {
    set_component_params(kComposition, "nobody", kValues, "lab.yaml");
    FAIL();
  } catch (const ParamFileError& e) {
    EXPECT_NE(std::string(e.what()).find("lab.yaml: no component named `nobody`"), std::string::npos) << e.what();
  }
  try {
    set_component_params("processes: [\n", "x", kValues, "broken.yaml");
    FAIL();
  } catch (const ParamFileError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.yaml:"), std::string::npos) << e.what();
  }
  const std::string block_seq = "processes:\n  - name: p\n    components:\n      - type: t\n        name: m\n        params:\n"
                                "          extrinsic:\n            - 1\n            - 2\n";
  try {
    set_component_params(block_seq, "m", kValues, "seq.yaml");
    FAIL();
  } catch (const ParamFileError& e) {
    EXPECT_NE(std::string(e.what()).find("seq.yaml:8: m.extrinsic"), std::string::npos) << e.what();
  }
}
