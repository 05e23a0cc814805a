// pbd::mcap round trips: every record kind, each compression, indexed vs linear reads, summary-less files.
#include "mcap_test_util.hpp"

#include <cstring>
#include <set>

using namespace pbd::mcap;
using namespace pbd::mcap::test;

namespace {

class Compressions : public ::testing::TestWithParam<Compression> {};

std::string name_of(const ::testing::TestParamInfo<Compression>& i) {
  return i.param == Compression::None ? "none" : compression_name(i.param);
}

TEST_P(Compressions, RoundTripsEveryRecordKind) {
  auto dir = temp_dir("rt");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.compression = GetParam();
  o.chunk_size = 4096;
  o.profile = "pbdds";
  Sample s = write_sample(path, o, 600, 7);

  Reader r(path);
  ASSERT_TRUE(r.has_summary()) << r.summary_problem();
  EXPECT_EQ(r.header().profile, "pbdds");
  EXPECT_EQ(r.header().library, "pbdds-mcap");
  const Summary& sum = r.summary();
  ASSERT_EQ(sum.schemas.size(), 2u);
  EXPECT_EQ(sum.schemas.at(1).name, "pbd::msg::RobotState");
  EXPECT_EQ(sum.schemas.at(1).encoding, "omgidl");
  EXPECT_NE(std::string(sum.schemas.at(2).data.begin(), sum.schemas.at(2).data.end()).find("DepthFrame"), std::string::npos);
  ASSERT_EQ(sum.channels.size(), 3u);
  EXPECT_EQ(sum.channels.at(1).topic, "robot/state");
  EXPECT_EQ(sum.channels.at(1).message_encoding, "cdr");
  EXPECT_EQ(sum.channels.at(1).metadata.at("qos"), "reliable");
  EXPECT_EQ(sum.channels.at(3).schema_id, 0);
  ASSERT_TRUE(sum.statistics);
  EXPECT_EQ(sum.statistics->message_count, s.messages.size());
  EXPECT_EQ(sum.statistics->schema_count, 2);
  EXPECT_EQ(sum.statistics->channel_count, 3u);
  EXPECT_EQ(sum.statistics->attachment_count, 2u);
  EXPECT_EQ(sum.statistics->metadata_count, 2u);
  EXPECT_EQ(sum.statistics->chunk_count, sum.chunk_indexes.size());
  EXPECT_GT(sum.chunk_indexes.size(), 5u);
  uint64_t per_channel = 0;
  for (const auto& [id, n] : sum.statistics->channel_message_counts) per_channel += n;
  EXPECT_EQ(per_channel, s.messages.size());
  auto [mn, mx] = std::minmax_element(s.messages.begin(), s.messages.end(),
                                      [](const Msg& a, const Msg& b) { return a.log_time < b.log_time; });
  EXPECT_EQ(sum.statistics->message_start_time, mn->log_time);
  EXPECT_EQ(sum.statistics->message_end_time, mx->log_time);
  for (const auto& ci : sum.chunk_indexes) {
    EXPECT_EQ(ci.compression, compression_name(GetParam()));
    EXPECT_FALSE(ci.message_index_offsets.empty());
    EXPECT_GT(ci.message_index_length, 0u);
    if (GetParam() == Compression::None) {
      EXPECT_EQ(ci.compressed_size, ci.uncompressed_size);
    }
  }
  std::set<uint8_t> groups;
  for (const auto& g : sum.summary_offsets) groups.insert(g.group_opcode);
  EXPECT_EQ(groups, (std::set<uint8_t>{uint8_t(Op::Schema), uint8_t(Op::Channel), uint8_t(Op::Statistics), uint8_t(Op::ChunkIndex),
                                       uint8_t(Op::AttachmentIndex), uint8_t(Op::MetadataIndex)}));

  ScanReport rep;
  auto indexed = read_all(r, {}, &rep);
  EXPECT_TRUE(rep.indexed);
  EXPECT_EQ(sorted(indexed), sorted(s.messages));
  ReadOptions lin;
  lin.mode = ReadOptions::Mode::Linear;
  auto linear = read_all(r, lin, &rep);
  EXPECT_FALSE(rep.indexed);
  EXPECT_TRUE(rep.complete);
  EXPECT_EQ(linear, s.messages);  // file order = write order

  auto att = r.read_attachments();
  ASSERT_EQ(att.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(att[i].name, s.attachments[i].name);
    EXPECT_EQ(att[i].media_type, s.attachments[i].media_type);
    EXPECT_EQ(att[i].log_time, s.attachments[i].log_time);
    EXPECT_EQ(att[i].create_time, s.attachments[i].create_time);
    EXPECT_EQ(att[i].data, s.attachments[i].data);
  }
  auto md = r.read_metadata();
  ASSERT_EQ(md.size(), 2u);
  EXPECT_EQ(md[0].name, s.metadata[0].name);
  EXPECT_EQ(md[1].metadata, s.metadata[1].metadata);
  std::filesystem::remove_all(dir);
}

TEST_P(Compressions, IndexedAndLinearReadsAgreeOnTimeRangesAndTopics) {
  auto dir = temp_dir("range");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.compression = GetParam();
  o.chunk_size = 2048;
  Sample s = write_sample(path, o, 800, 11);
  Reader r(path);
  ASSERT_TRUE(r.has_summary());
  std::mt19937 rng(3);
  const uint64_t t0 = s.messages.front().log_time - 5000, t1 = s.messages.back().log_time + 5000;
  const std::vector<std::vector<std::string>> topic_sets = {{}, {"robot/state"}, {"kinect/depth", "raw/bytes"}, {"nope"}};
  uint64_t indexed_chunks = 0, linear_chunks = 0;
  for (int q = 0; q < 120; ++q) {
    ReadOptions o2;
    o2.start_time = t0 + rng() % (t1 - t0);
    o2.end_time = q % 10 == 0 ? UINT64_MAX : o2.start_time + rng() % ((t1 - t0) / 4);
    o2.topics = topic_sets[size_t(q) % topic_sets.size()];
    std::vector<Msg> expect;
    for (const auto& m : s.messages)
      if (m.log_time >= o2.start_time && (o2.end_time == UINT64_MAX || m.log_time < o2.end_time) &&
          (o2.topics.empty() || std::count(o2.topics.begin(), o2.topics.end(), m.topic)))
        expect.push_back(m);
    ScanReport ri, rl;
    auto a = read_all(r, o2, &ri);
    o2.mode = ReadOptions::Mode::Linear;
    auto b = read_all(r, o2, &rl);
    ASSERT_TRUE(ri.indexed);
    ASSERT_EQ(sorted(a), sorted(expect)) << "query " << q;
    ASSERT_EQ(b, expect) << "query " << q;
    // the index reads log-time order within each chunk
    indexed_chunks += ri.chunks;
    linear_chunks += rl.chunks;
  }
  EXPECT_LT(indexed_chunks, linear_chunks / 2) << "the index should skip most chunks of narrow queries";
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Mcap, Compressions, ::testing::Values(Compression::None, Compression::Lz4, Compression::Zstd), name_of);

TEST(Mcap, FileWithoutSummaryIsScannedLinearly) {
  auto dir = temp_dir("nosum");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.summary = false;
  o.chunk_size = 3000;
  Sample s = write_sample(path, o, 300, 5);
  Reader r(path);
  EXPECT_FALSE(r.has_summary());
  EXPECT_NE(r.summary_problem().find("no summary"), std::string::npos) << r.summary_problem();
  ScanReport rep;
  EXPECT_EQ(read_all(r, {}, &rep), s.messages);
  EXPECT_FALSE(rep.indexed);
  ReadOptions f;
  f.topics = {"raw/bytes"};
  auto raw = read_all(r, f);
  EXPECT_EQ(size_t(std::count_if(s.messages.begin(), s.messages.end(), [](const Msg& m) { return m.topic == "raw/bytes"; })), raw.size());
  EXPECT_EQ(r.read_attachments().size(), 2u);
  EXPECT_EQ(r.read_metadata().size(), 2u);
  ReadOptions ix;
  ix.mode = ReadOptions::Mode::Indexed;
  EXPECT_THROW(read_all(r, ix), Error);
  std::filesystem::remove_all(dir);
}

TEST(Mcap, ChunksWithoutMessageIndexesAreStillReadThroughTheChunkIndex) {
  auto dir = temp_dir("noidx");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.message_indexes = false;
  o.summary_offsets = false;
  o.chunk_size = 2000;
  Sample s = write_sample(path, o, 300, 9);
  Reader r(path);
  ASSERT_TRUE(r.has_summary());
  EXPECT_TRUE(r.summary().summary_offsets.empty());
  ScanReport rep;
  EXPECT_EQ(sorted(read_all(r, {}, &rep)), sorted(s.messages));
  EXPECT_TRUE(rep.indexed);
  std::filesystem::remove_all(dir);
}

TEST(Mcap, BrokenSummaryFallsBackToALinearScan) {
  auto dir = temp_dir("broken");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.chunk_size = 2000;
  Sample s = write_sample(path, o, 300, 13);
  auto bytes = read_file(path);
  uint64_t summary_start = 0;
  std::memcpy(&summary_start, bytes.data() + bytes.size() - 37 + 9, 8);
  bytes[size_t(summary_start) + 12] ^= 0x5A;  // inside the first summary record
  write_file(path, bytes.data(), bytes.size());
  Reader r(path);
  EXPECT_FALSE(r.has_summary());
  EXPECT_NE(r.summary_problem().find("summary CRC mismatch"), std::string::npos) << r.summary_problem();
  EXPECT_EQ(read_all(r), s.messages);
  std::filesystem::remove_all(dir);
}

TEST(Mcap, EmptyFileAndEmptyPayloads) {
  auto dir = temp_dir("empty");
  const std::string path = (dir / "a.mcap").string();
  { Writer w(path); }
  Reader r(path);
  ASSERT_TRUE(r.has_summary()) << r.summary_problem();
  EXPECT_TRUE(read_all(r).empty());
  EXPECT_EQ(r.summary().statistics->message_count, 0u);
  ReadOptions lin;
  lin.mode = ReadOptions::Mode::Linear;
  ScanReport rep;
  EXPECT_TRUE(read_all(r, lin, &rep).empty());
  EXPECT_TRUE(rep.complete);
  std::filesystem::remove_all(dir);
}

TEST(Mcap, ChunkDurationClosesChunks) {
  auto dir = temp_dir("dur");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.chunk_size = 1 << 30;
  o.chunk_duration_ns = 10'000'000;  // 10 ms
  {
    Writer w(path, o);
    uint16_t c = w.add_channel(0, "t", "");
    for (uint32_t i = 0; i < 100; ++i) w.add_message(c, i, uint64_t(i) * 1'000'000, 0, &i, sizeof i);
  }
  Reader r(path);
  EXPECT_EQ(r.summary().chunk_indexes.size(), 10u);
  std::filesystem::remove_all(dir);
}

TEST(Mcap, Crc32MatchesTheStandardCheckValue) {
  EXPECT_EQ(crc32(0, "123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32(crc32(0, "1234", 4), "56789", 5), 0xCBF43926u);
}

}  // namespace
