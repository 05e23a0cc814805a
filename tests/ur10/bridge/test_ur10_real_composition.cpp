// config/compositions/ur10_real.yaml: loads and validates against the registered ur10_bridge, with the robot
// address (and model, rate, command path) from environment variables or their defaults; the loader's
// `${NAME:-default}` expansion that it relies on.
#include <pbd/composition_loader.hpp>

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace {

const std::string kFile = std::string(PBD_SOURCE_DIR) + "/config/compositions/ur10_real.yaml";

/// Sets or unsets environment variables for one scope.
struct Env {
  explicit Env(std::initializer_list<std::pair<const char*, const char*>> vars) {
    for (const auto& [k, v] : vars) {
      names.emplace_back(k);
      if (v) setenv(k, v, 1);
      else unsetenv(k);
    }
  }
  ~Env() {
    for (const auto& n : names) unsetenv(n.c_str());
  }
  std::vector<std::string> names;
};

const pbd::ComponentInstance& bridge_of(const pbd::Composition& c) {
  const pbd::ProcessSpec* p = c.process("robot");
  EXPECT_NE(p, nullptr);
  EXPECT_EQ(p->components.size(), 1u);
  return p->components.at(0);
}

TEST(Ur10RealComposition, DefaultsDriveASimulatorOnThisMachine) {
  Env env{{"PBD_ROBOT_HOST", nullptr}, {"PBD_ROBOT_MODEL", nullptr}, {"PBD_ROBOT_HZ", nullptr},
          {"PBD_COMMAND_PATH", nullptr}, {"PBD_DOMAIN", nullptr}, {"PBD_ROBOT_ID", nullptr}};
  const pbd::Composition c = pbd::load_composition(kFile);
  EXPECT_EQ(c.dds.domain, 30);
  const pbd::ComponentInstance& b = bridge_of(c);
  EXPECT_EQ(b.type, "ur10_bridge");
  EXPECT_EQ(std::get<std::string>(b.params.at("host")), "127.0.0.1");
  EXPECT_EQ(std::get<std::string>(b.params.at("model")), "ur10");
  EXPECT_EQ(std::get<std::string>(b.params.at("robot_id")), "ur10");
  EXPECT_EQ(std::get<std::string>(b.params.at("command_path")), "rtde_registers");
  EXPECT_DOUBLE_EQ(std::get<double>(b.params.at("frequency")), 125.0);
  EXPECT_EQ(c.process("robot")->on_component_error, pbd::ErrorPolicy::Recover);
}

TEST(Ur10RealComposition, TheRobotAddressAndModelComeFromTheEnvironment) {
  Env env{{"PBD_ROBOT_HOST", "192.168.56.101"}, {"PBD_ROBOT_MODEL", "ur10e"}, {"PBD_ROBOT_HZ", "500"},
          {"PBD_COMMAND_PATH", "script_lines"}, {"PBD_DOMAIN", "31"}, {"PBD_ROBOT_ID", "left"}};
  const pbd::Composition c = pbd::load_composition(kFile);
  EXPECT_EQ(c.dds.domain, 31);
  const pbd::ComponentInstance& b = bridge_of(c);
  EXPECT_EQ(std::get<std::string>(b.params.at("host")), "192.168.56.101");
  EXPECT_EQ(std::get<std::string>(b.params.at("model")), "ur10e");
  EXPECT_EQ(std::get<std::string>(b.params.at("robot_id")), "left");
  EXPECT_EQ(std::get<std::string>(b.params.at("command_path")), "script_lines");
  EXPECT_DOUBLE_EQ(std::get<double>(b.params.at("frequency")), 500.0);
}

TEST(Ur10RealComposition, ABadValueIsRefusedWhereItIsUsed) {
  Env env{{"PBD_ROBOT_MODEL", "ur5"}, {"PBD_ROBOT_HZ", "2000"}};
  try {
    pbd::load_composition(kFile);
    FAIL() << "loaded with model ur5 and 2000 Hz";
  } catch (const pbd::CompositionError& e) {
    std::string all;
    for (const auto& d : e.errors()) all += d.str() + "\n";
    EXPECT_NE(all.find("ur10_real.yaml:"), std::string::npos) << all;
    EXPECT_NE(all.find("params.model"), std::string::npos) << all;
    EXPECT_NE(all.find("params.frequency"), std::string::npos) << all;
  }
}

TEST(CompositionVariables, ExpandedOutsideCommentsWithDefaultsAndNamedWhenMissing) {
  Env env{{"PBD_TEST_VAR_SET", "7"}, {"PBD_TEST_VAR_UNSET", nullptr}};
  const std::string ok =
      "# ${PBD_TEST_VAR_UNSET} in a comment is left alone\n"
      "name: vars\n"
      "dds: { domain: ${PBD_TEST_VAR_SET} }\n"
      "machines: { local: { address: '${PBD_TEST_VAR_UNSET:-127.0.0.1}' } }\n"
      "processes:\n"
      "  - name: p\n"
      "    machine: local\n"
      "    components: [ { type: ur10_bridge, name: b, params: { host: 'h${PBD_TEST_VAR_SET}' } } ]\n";
  const pbd::Composition c = pbd::load_composition_text(ok, "vars");
  EXPECT_EQ(c.dds.domain, 7);
  EXPECT_EQ(c.machines.at(0).address, "127.0.0.1");
  EXPECT_EQ(std::get<std::string>(c.processes.at(0).components.at(0).params.at("host")), "h7");
  EXPECT_EQ(c.text, ok);   // the text as written

  const std::string missing = "name: vars\ndds: { domain: ${PBD_TEST_VAR_UNSET} }\n";
  try {
    pbd::load_composition_text(missing, "vars");
    FAIL() << "loaded with an unset variable";
  } catch (const pbd::CompositionError& e) {
    const pbd::Diagnostic* d = nullptr;
    for (const auto& x : e.errors()) {
      if (x.message.find("`PBD_TEST_VAR_UNSET` is not set") != std::string::npos) d = &x;
    }
    ASSERT_NE(d, nullptr);
    EXPECT_EQ(d->where.line, 2);
    EXPECT_EQ(d->where.column, 16);
  }
}

}  // namespace
