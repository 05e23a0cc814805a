// Files written by pbd::mcap read by the independent @mcap/core (npm): its indexed reader (summary, chunk and
// message indexes, CRCs) and its stream reader must see exactly the messages, topics, timestamps, payloads,
// schemas, attachments and metadata that were written. The npm packages are installed into the build tree by
// the CTest fixture mcap_npm_install (tests/mcap/conformance/npm_install.sh); without node/npm or a reachable
// registry the test is skipped with the reason.
#include "mcap_test_util.hpp"

#include <cstdio>
#include <sstream>

using namespace pbd::mcap;
using namespace pbd::mcap::test;

namespace {

std::string hex(const std::vector<uint8_t>& d) {
  if (d.empty()) return "-";
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (uint8_t b : d) {
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}
std::string line(const std::string& kind, const Msg& m) {
  return kind + " " + m.topic + " " + std::to_string(m.seq) + " " + std::to_string(m.log_time) + " " +
         std::to_string(m.publish_time) + " " + hex(m.data);
}

std::string node_status() {
  std::ifstream f(std::string(PBD_MCAP_NODE_DIR) + "/STATUS");
  std::string s;
  std::getline(f, s);
  return s;
}

std::vector<std::string> run_node(const std::string& args) {
  const std::string cmd = "cd '" + std::string(PBD_MCAP_NODE_DIR) + "' && node check_mcap.js " + args + " 2>&1";
  std::vector<std::string> out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  std::string cur;
  char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) {
    for (size_t i = 0; i < n; ++i) {
      if (buf[i] == '\n') { out.push_back(cur); cur.clear(); } else { cur += buf[i]; }
    }
  }
  if (!cur.empty()) out.push_back(cur);
  ::pclose(p);
  return out;
}

std::vector<std::string> with_prefix(const std::vector<std::string>& lines, const std::string& p) {
  std::vector<std::string> r;
  for (const auto& l : lines)
    if (l.rfind(p + " ", 0) == 0) r.push_back(l);
  return r;
}

class Conformance : public ::testing::TestWithParam<Compression> {};

TEST_P(Conformance, McapCoreReadsWhatWeWrite) {
  const std::string status = node_status();
  if (status.empty()) GTEST_SKIP() << "the npm packages are not installed: run through CTest (the fixture mcap_npm_install installs them into " << PBD_MCAP_NODE_DIR << ")";
  if (status != "ok") GTEST_SKIP() << "@mcap/core " << status;
  auto dir = temp_dir("conf");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.compression = GetParam();
  o.chunk_size = 4096;
  Sample s = write_sample(path, o, 400, 77, 300);

  // Our own filtered read, to compare with @mcap/core's.
  Reader r(path);
  ReadOptions f;
  f.topics = {"robot/state"};
  f.start_time = s.messages[100].log_time;
  f.end_time = s.messages[300].log_time;
  std::vector<std::string> ours_filtered;
  for (const auto& m : sorted(read_all(r, f))) ours_filtered.push_back(line("FILTER", m));

  auto out = run_node("'" + path + "' robot/state " + std::to_string(f.start_time) + " " + std::to_string(f.end_time));
  ASSERT_FALSE(out.empty());
  ASSERT_TRUE(with_prefix(out, "ERROR").empty()) << out.back();
  ASSERT_EQ(with_prefix(out, "DONE"), std::vector<std::string>{"DONE true"}) << "the stream reader did not reach a valid footer";
  EXPECT_EQ(with_prefix(out, "STATS"),
            std::vector<std::string>{"STATS " + std::to_string(s.messages.size()) + " " + std::to_string(r.summary().chunk_indexes.size()) +
                                     " 3 2 " + std::to_string(r.summary().chunk_indexes.size())});

  std::vector<std::string> expect_stream, expect_indexed;
  for (const auto& m : s.messages) expect_stream.push_back(line("STREAM", m));
  // @mcap/core's indexed reader yields log-time order; ties keep file order, as in sorted().
  for (const auto& m : sorted(s.messages)) expect_indexed.push_back(line("INDEXED", m));
  auto indexed = with_prefix(out, "INDEXED");
  EXPECT_EQ(indexed.size(), s.messages.size());
  EXPECT_EQ(indexed, expect_indexed);
  EXPECT_EQ(with_prefix(out, "STREAM"), expect_stream);
  auto filtered = with_prefix(out, "FILTER");
  EXPECT_FALSE(filtered.empty());
  EXPECT_EQ(filtered, ours_filtered);

  std::vector<std::string> att;
  for (const auto& a : s.attachments) att.push_back("ATTACHMENT " + a.name + " " + a.media_type + " " + std::to_string(a.log_time) + " " + hex(a.data));
  EXPECT_EQ(with_prefix(out, "ATTACHMENT"), att);
  std::vector<std::string> md;
  for (const auto& m : s.metadata) {
    std::string l = "METADATA " + m.name + " ";
    bool first = true;
    for (const auto& [k, v] : m.metadata) { l += (first ? "" : ";") + k + "=" + v; first = false; }
    md.push_back(l);
  }
  EXPECT_EQ(with_prefix(out, "METADATA"), md);
  auto channels = with_prefix(out, "CHANNEL");
  ASSERT_EQ(channels.size(), 3u);
  const auto& sc = r.summary().schemas.at(1);
  EXPECT_EQ(channels[0], "CHANNEL 1 robot/state cdr pbd::msg::RobotState omgidl " + hex(sc.data));
  EXPECT_EQ(channels[2], "CHANNEL 3 raw/bytes  - - -");
  std::filesystem::remove_all(dir);
}

TEST_P(Conformance, McapCoreReadsARecoveredFile) {
  const std::string status = node_status();
  if (status.empty()) GTEST_SKIP() << "the npm packages are not installed: run through CTest (fixture mcap_npm_install)";
  if (status != "ok") GTEST_SKIP() << "@mcap/core " << status;
  auto dir = temp_dir("confrec");
  const std::string path = (dir / "a.mcap").string(), cut = (dir / "cut.mcap").string(), rec = (dir / "rec.mcap").string();
  WriterOptions o;
  o.compression = GetParam();
  o.chunk_size = 2048;
  write_sample(path, o, 300, 78, 200);
  auto bytes = read_file(path);
  write_file(cut, bytes.data(), bytes.size() * 2 / 3);
  RecoverReport rr = recover(cut, rec, o);
  ASSERT_GT(rr.messages, 0u);
  auto out = run_node("'" + rec + "'");
  ASSERT_TRUE(with_prefix(out, "ERROR").empty()) << out.back();
  EXPECT_EQ(with_prefix(out, "DONE"), std::vector<std::string>{"DONE true"});
  EXPECT_EQ(with_prefix(out, "INDEXED").size(), rr.messages);
  EXPECT_EQ(with_prefix(out, "STREAM").size(), rr.messages);
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Mcap, Conformance, ::testing::Values(Compression::None, Compression::Lz4, Compression::Zstd),
                         [](const ::testing::TestParamInfo<Compression>& i) {
                           return std::string(i.param == Compression::None ? "none" : compression_name(i.param));
                         });

}  // namespace
