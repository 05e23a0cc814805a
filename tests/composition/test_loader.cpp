// Composition loader and validator: a valid file with defaults and remaps, every malformed file in bad/
// refused with the expected FILE:LINE:COL: key `K`: message, several errors collected in one pass.
#include "test_registry.hpp"

#include <pbd/composition_loader.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;
using namespace pbd;

namespace {

const std::string kDir = PBD_COMPOSITION_TEST_DIR;

class Loader : public ::testing::Test {
protected:
  void SetUp() override { test::register_test_types(); }
};

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// One `# expect: LINE KEY | PHRASE` line of a bad file.
struct Expect {
  int line;
  std::string key;
  std::string phrase;
};

std::vector<Expect> expectations(const std::string& path) {
  std::vector<Expect> out;
  std::ifstream in(path);
  std::string l;
  const std::regex re(R"(^# expect: (\d+) (\S+) \| (.*)$)");
  while (std::getline(in, l)) {
    std::smatch m;
    if (std::regex_match(l, m, re)) out.push_back({std::stoi(m[1]), m[2] == "-" ? "" : std::string(m[2]), m[3]});
  }
  return out;
}

}  // namespace

TEST_F(Loader, ValidCompositionHasDefaultsAndRemaps) {
  const std::string file = kDir + "/good/valid.yaml";
  const Composition c = load_composition(file);
  EXPECT_EQ(c.name, "valid-test");
  EXPECT_EQ(c.file, file);
  EXPECT_EQ(c.dds.domain, 150);
  EXPECT_EQ(c.dds.discovery, DiscoveryMode::Unicast);
  EXPECT_DOUBLE_EQ(c.dds.lease_announcement_s, 0.25);
  ASSERT_EQ(c.machines.size(), 2u);
  EXPECT_EQ(c.machine("vision-pc")->address, "127.0.0.2");
  ASSERT_EQ(c.processes.size(), 2u);

  const ProcessSpec& control = c.processes[0];
  EXPECT_EQ(control.name, "control");
  EXPECT_EQ(control.machine, "robot-pc");
  EXPECT_EQ(control.restart.when, RestartPolicy::When::Always);
  EXPECT_EQ(control.restart.max_restarts, 3);
  EXPECT_DOUBLE_EQ(control.restart.window_s, 10);
  EXPECT_DOUBLE_EQ(control.restart.backoff_initial_s, 0.1);
  EXPECT_DOUBLE_EQ(control.restart.backoff_max_s, 1);
  EXPECT_EQ(c.processes[1].restart.when, RestartPolicy::When::Never);

  const ComponentInstance& src = control.components[0];
  EXPECT_EQ(src.name, "src");
  EXPECT_EQ(std::get<double>(src.params.at("rate_hz")), 250.0);
  EXPECT_EQ(std::get<int64_t>(src.params.at("count")), 10);           // default
  EXPECT_EQ(std::get<std::string>(src.params.at("mode")), "fast");
  EXPECT_EQ(std::get<bool>(src.params.at("enabled")), true);          // default
  EXPECT_EQ(std::get<std::vector<double>>(src.params.at("gains")), (std::vector<double>{1, 2.5}));
  EXPECT_EQ(std::get<std::vector<std::string>>(src.params.at("tags")), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(src.params.size(), 6u);
  EXPECT_EQ(src.param_where.at("rate_hz").line, 17);
  EXPECT_EQ(src.param_where.count("count"), 0u);

  const ComponentSpec* src_spec = Registry::global().find("ctest_source");
  const ComponentSpec* sink_spec = Registry::global().find("ctest_sink");
  EXPECT_EQ(src.topic_of(*src_spec->find_port("out")), "lab/samples");                      // by port name
  EXPECT_EQ(control.components[1].topic_of(*sink_spec->find_port("in")), "lab/samples");   // by logical topic
  EXPECT_EQ(control.components[1].topic_of(*sink_spec->find_port("aux")), "test/aux");

  const ComponentInstance& src2 = c.processes[1].components[0];
  EXPECT_EQ(std::get<int64_t>(src2.params.at("count")), 7);
  EXPECT_EQ(std::get<bool>(src2.params.at("enabled")), false);
  EXPECT_EQ(std::get<double>(src2.params.at("rate_hz")), 100.0);     // default

  const auto topics = composition_topics(c);
  ASSERT_EQ(topics.size(), 3u);   // lab/samples, test/aux, test/samples
  EXPECT_EQ(topics[0].topic, "lab/samples");
  EXPECT_EQ(topics[0].writers.size(), 1u);
  EXPECT_EQ(topics[0].readers.size(), 1u);
  EXPECT_EQ(topics[0].type_name, "pbd::msg::A");
  EXPECT_EQ(topics[2].topic, "test/samples");
  EXPECT_EQ(topics[2].writers.front().str(), "src2.out");
  EXPECT_EQ(processes_on(c, "vision-pc").size(), 1u);
  EXPECT_EQ(processes_on(c, "").size(), 2u);
  // test/aux is read by two sinks and written by nobody: warnings, not errors.
  EXPECT_EQ(c.warnings.size(), 2u);
}

TEST_F(Loader, WarnsAboutAnInputNobodyWrites) {
  const Composition c = load_composition(kDir + "/good/warning.yaml");
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("warning.yaml:6:"), std::string::npos) << c.warnings[0];
  EXPECT_NE(c.warnings[0].find("key `processes[0].components[1]`"), std::string::npos) << c.warnings[0];
  EXPECT_NE(c.warnings[0].find("warning: input snk.aux: nobody in the composition writes topic `test/aux`"),
            std::string::npos)
      << c.warnings[0];
  // No machines given: one implicit localhost, and the process runs there.
  ASSERT_EQ(c.machines.size(), 1u);
  EXPECT_EQ(c.machines[0].name, "localhost");
  EXPECT_EQ(c.processes[0].machine, "localhost");
  EXPECT_EQ(c.name, "warning");   // file stem
}

TEST_F(Loader, EveryBadFileIsRefusedWithFileLineAndKey) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(kDir + "/bad")) {
    if (e.path().extension() == ".yaml") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 12u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.filename().string());
    const auto expect = expectations(f.string());
    ASSERT_FALSE(expect.empty()) << "no `# expect:` line";
    try {
      load_composition(f.string());
      ADD_FAILURE() << "accepted";
    } catch (const CompositionError& e) {
      ASSERT_FALSE(e.errors().empty());
      for (const auto& x : expect) {
        bool found = false;
        for (const auto& d : e.errors()) {
          if (d.where.line == x.line && d.where.key == x.key && d.message.find(x.phrase) != std::string::npos) {
            found = true;
            // The rendered text is FILE:LINE:COL: key `K`: message.
            const std::string prefix = f.string() + ":" + std::to_string(x.line) + ":";
            EXPECT_EQ(d.str().rfind(prefix, 0), 0u) << d.str();
            if (!x.key.empty()) {
              EXPECT_NE(d.str().find(" key `" + x.key + "`: "), std::string::npos) << d.str();
            }
            EXPECT_GT(d.where.column, 0) << d.str();
          }
        }
        EXPECT_TRUE(found) << "expected line " << x.line << " key `" << x.key << "`: " << x.phrase << "\ngot:\n"
                           << e.what();
      }
    }
  }
}

TEST_F(Loader, CollectsEveryErrorOfAFile) {
  try {
    load_composition(kDir + "/bad/several_errors.yaml");
    FAIL() << "accepted";
  } catch (const CompositionError& e) {
    EXPECT_EQ(e.errors().size(), 5u) << e.what();
    // Sorted by place in the file, one line each in what().
    for (size_t i = 1; i < e.errors().size(); ++i) EXPECT_LE(e.errors()[i - 1].where.line, e.errors()[i].where.line);
    const std::string all = e.what();
    EXPECT_EQ(std::count(all.begin(), all.end(), '\n'), 4);
  }
}

TEST_F(Loader, TextLoaderNamesTheEmbeddedSource) {
  try {
    load_composition_text("processes:\n  - name: p\n    components: [{ type: ctest_source, params: { rate_hz: 0 } }]\n",
                          "<embedded:unit>");
    FAIL() << "accepted";
  } catch (const CompositionError& e) {
    ASSERT_EQ(e.errors().size(), 1u);
    EXPECT_EQ(e.errors()[0].str(),
              "<embedded:unit>:3:59: key `processes[0].components[0].params.rate_hz`: value 0 is below the minimum 1 "
              "[Hz] of `rate_hz`");
  }
}

TEST_F(Loader, UnknownTypeListsRegisteredTypes) {
  try {
    load_composition_text("processes:\n  - { name: p, components: [{ type: nope }] }\n", "t");
    FAIL();
  } catch (const CompositionError& e) {
    ASSERT_EQ(e.errors().size(), 1u);
    EXPECT_NE(e.errors()[0].message.find("ctest_other_source, ctest_sink, ctest_source"), std::string::npos) << e.what();
  }
}

TEST_F(Loader, UnreadableFileIsAConfigError) {
  EXPECT_THROW(load_composition(kDir + "/does_not_exist.yaml"), ConfigError);
}

TEST(EmbeddedDefault, MatchesSimLabYaml) {
  EXPECT_EQ(std::string(default_composition_text()), read(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab.yaml"))
      << "the embedded default must be generated from config/compositions/sim_lab.yaml";
  EXPECT_STREQ(default_composition_name(), "sim_lab");
}

TEST_F(Loader, CommandProcessesWithDependenciesAndReadiness) {
  const std::string text = R"(
processes:
  - name: bridge
    depends_on: [sim]
    components: [{ type: ctest_sink }]
  - name: sim
    command: [ursim, --port-base, "31000"]
    env: { SIM_SPEED: "2", MODE: fast }
    cwd: .
    ready: { tcp: "31001", timeout_s: 5 }
  - name: viewer
    depends_on: [bridge, sim]
    command: [viewer]
    ready: { topic: robot/state }
  - name: source
    components: [{ type: ctest_source }]
)";
  const Composition c = load_composition_text(text, "deps.yaml", {}, kDir);
  const ProcessSpec* sim = c.process("sim");
  ASSERT_NE(sim, nullptr);
  EXPECT_TRUE(sim->is_command());
  EXPECT_EQ(sim->command, (std::vector<std::string>{"ursim", "--port-base", "31000"}));
  EXPECT_EQ(sim->env.at("SIM_SPEED"), "2");
  EXPECT_TRUE(fs::equivalent(sim->cwd, kDir)) << sim->cwd;
  EXPECT_EQ(sim->ready.tcp_host, "127.0.0.1");
  EXPECT_EQ(sim->ready.tcp_port, 31001);
  EXPECT_DOUBLE_EQ(sim->ready.timeout_s, 5.0);
  EXPECT_TRUE(sim->components.empty());
  EXPECT_EQ(c.process("viewer")->ready.topic, "robot/state");
  EXPECT_EQ(c.process("bridge")->depends_on, std::vector<std::string>{"sim"});
  std::vector<const ProcessSpec*> all;
  for (const auto& p : c.processes) all.push_back(&p);
  std::vector<std::string> order;
  for (const ProcessSpec* p : start_order(c, all)) order.push_back(p->name);
  EXPECT_EQ(order, (std::vector<std::string>{"sim", "bridge", "viewer", "source"}));
}
