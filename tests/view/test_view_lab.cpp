// `pbd view` on the running simulated lab (config/compositions/sim_lab.yaml through `pbd launch`, domain 43, ursim
// ports + 2060, view port 2006), watched by Foxglove's own client (@foxglove/ws-protocol, npm fixture
// view_npm_install) from the start of the lab to its end: the five demonstrations the scripted teacher gives, the
// learned model's streamlines (each ending at the attractor), the executor running and converging, the TCP path,
// robot/state decoded by Foxglove's omgidl decoder; nothing dropped; `pbd view` ends with 0 on Ctrl-C.
// Holds the CTest lock `sim_lab` (one lockstep lab at a time).
#include "../common/host_test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// `pbd ARGS...` in `cwd` with `env` added, output to `log`.
pid_t spawn(const std::vector<std::string>& args, const std::string& cwd, const std::string& log,
            const std::map<std::string, std::string>& env) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(cwd.c_str()) != 0) ::_exit(126);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    FILE* f = std::freopen(log.c_str(), "w", stdout);
    (void)f;
    ::dup2(::fileno(stdout), 2);
    std::vector<char*> argv;
    std::string bin = PBD_CLI;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid, std::chrono::seconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  int st = 0;
  while (::waitpid(pid, &st, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > end) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      return -2;
    }
    std::this_thread::sleep_for(20ms);
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST(ViewLab, FoxgloveClientWatchesTheSimulatedLabBeingTaughtAndRun) {
  {
    std::ifstream f(std::string(PBD_VIEW_NODE_DIR) + "/STATUS");
    std::string st;
    std::getline(f, st);
    if (st != "ok") GTEST_SKIP() << "Foxglove's npm client is not installed: " << st;
  }
  const std::string dir = ::testing::TempDir() + "pbd-view-lab";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::map<std::string, std::string> env{{"PBD_LAB_DOMAIN", "43"}, {"PBD_LAB_PORT_BASE", "2060"}};
  const std::string lab = std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab.yaml";
  // every child ends with the test, also when an assertion fails
  struct Children {
    pid_t view = -1, launch = -1;
    FILE* client = nullptr;
    ~Children() {
      for (pid_t p : {launch, view})
        if (p > 0 && ::kill(p, SIGKILL) == 0) ::waitpid(p, nullptr, 0);
      if (client) ::pclose(client);   // node ends at its idle time or its timeout
    }
  } children;
  const pid_t view = children.view = spawn({"view", "--composition", lab, "--machine", "lab_pc", "--port", "2006", "--address", "127.0.0.1"},
                           dir, dir + "/view.log", env);
  ASSERT_TRUE(pbd::test::eventually([&] { return slurp(dir + "/view.log").find("serving domain 43") != std::string::npos; }, 20s))
      << slurp(dir + "/view.log");
  // the client subscribes to the views before the lab starts (robot/state once it appears) and ends 3 s after the
  // last message (the lab ended)
  FILE* client = children.client = ::popen(("cd '" + std::string(PBD_VIEW_NODE_DIR) +
                          "' && exec node client.js ws://127.0.0.1:2006 --topic robot/state --topic view/tcp_path "
                          "--topic view/demonstrations --topic view/model --topic view/target --topic view/executor "
                          "--count 1 --print 0 --all view/demonstrations --all view/model --all view/executor "
                          "--idle 3 --timeout 170 > '" + dir + "/client.out' 2>&1")
                             .c_str(),
                         "r");
  ASSERT_TRUE(pbd::test::eventually([&] { return slurp(dir + "/client.out").find("\"subscription\":4") != std::string::npos; }, 20s))
      << slurp(dir + "/client.out");
  const pid_t launch = children.launch = spawn({"launch", lab}, dir, dir + "/launch.log", env);
  const int lab_rc = wait_exit(launch, 150s);
  children.launch = -1;
  const int client_rc = WEXITSTATUS(::pclose(client));
  children.client = nullptr;
  ::kill(view, SIGINT);
  const int view_rc = wait_exit(view, 20s);
  children.view = -1;
  const std::string view_log = slurp(dir + "/view.log");
  ASSERT_EQ(lab_rc, 0) << slurp(dir + "/launch.log").substr(0, 4000);
  ASSERT_EQ(client_rc, 0) << slurp(dir + "/client.out").substr(0, 4000);
  EXPECT_EQ(view_rc, 0) << view_log;
  EXPECT_NE(view_log.find("0 dropped for slow clients, 0 client messages refused"), std::string::npos) << view_log;

  json last_demos, last_model, target, done;
  std::set<std::string> states;
  std::istringstream in(slurp(dir + "/client.out"));
  std::string line;
  while (std::getline(in, line)) {
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded()) continue;
    if (j.value("event", "") == "done") done = j;
    if (j.value("event", "") != "message") continue;
    if (j["topic"] == "view/demonstrations") last_demos = j["decoded"];
    if (j["topic"] == "view/model") last_model = j["decoded"];
    if (j["topic"] == "view/executor") states.insert(j["decoded"]["state"].get<std::string>());
  }
  ASSERT_TRUE(done.is_object());
  for (const char* t : {"robot/state", "view/tcp_path", "view/target"}) EXPECT_GT(done["received"][t].get<int>(), 0) << t;
  EXPECT_GT(done["received"]["robot/state"].get<int>(), 1000);   // 125 Hz for the whole lab
  EXPECT_EQ(done["failed"]["robot/state"], 0);                   // every one decoded by Foxglove's omgidl decoder
  ASSERT_TRUE(last_demos.is_object());
  EXPECT_EQ(last_demos["entities"].size(), 5u) << "the scripted teacher's five demonstrations";
  ASSERT_TRUE(last_model.is_object());
  const json& lines = last_model["entities"][0]["lines"];
  EXPECT_EQ(lines.size(), 36u);
  // the streamlines end together (at the attractor on the demonstration plane)
  const json& p0 = lines[0]["points"].back();
  for (const auto& l : lines) {
    const json& p = l["points"].back();
    EXPECT_LT(std::hypot(p["x"].get<double>() - p0["x"].get<double>(), p["y"].get<double>() - p0["y"].get<double>(),
                         p["z"].get<double>() - p0["z"].get<double>()),
              5e-3);
  }
  EXPECT_TRUE(states.count("RUNNING")) << "executor states seen: " << states.size();
  EXPECT_TRUE(states.count("CONVERGED"));
}

}  // namespace
