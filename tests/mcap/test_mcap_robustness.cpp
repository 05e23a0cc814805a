// pbd::mcap on untrusted input: truncation at every offset, seeded fuzzing, hostile lengths, recovery of cut
// files and of files left by a killed writer.
#include "mcap_test_util.hpp"

#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>

using namespace pbd::mcap;
using namespace pbd::mcap::test;

namespace {

bool is_prefix(const std::vector<Msg>& p, const std::vector<Msg>& all) {
  return p.size() <= all.size() && std::equal(p.begin(), p.end(), all.begin());
}

// A cut file: the reader either refuses it with an Error (cut inside the magic/header) or reads a prefix of the
// messages, ending with an Error that names a byte offset; recover() turns it into a complete indexed file with
// exactly that prefix.
void check_cut(const std::vector<uint8_t>& bytes, const std::string& rec_path, const std::vector<Msg>& all, uint64_t cut,
               uint64_t full, bool do_recover) {
  std::unique_ptr<Reader> r;
  try {
    r = std::make_unique<Reader>(bytes.data(), size_t(cut));
  } catch (const Error& e) {
    ASSERT_LT(cut, 200u) << "refused a file cut at " << cut << ": " << e.what();
    ASSERT_NE(std::string(e.what()).find("at byte"), std::string::npos);
    return;
  }
  ReadOptions o;
  o.tolerate_errors = true;
  ScanReport rep;
  auto got = read_all(*r, o, &rep);
  if (cut == full) {
    ASSERT_TRUE(rep.indexed);
    ASSERT_EQ(sorted(got), sorted(all));
    return;
  }
  ASSERT_FALSE(r->has_summary() && rep.indexed && got.size() != all.size()) << "cut " << cut;
  if (!rep.indexed) {
    ASSERT_TRUE(is_prefix(got, all)) << "cut " << cut << ": " << got.size() << " messages, not a prefix";
    if (!rep.complete) {
      ASSERT_TRUE(rep.error.has_value()) << "cut " << cut;
      ASSERT_NE(std::string(rep.error->what()).find("at byte"), std::string::npos);
      ASSERT_LE(rep.error->offset(), cut);
    }
    // strict reading throws the same kind of error (or succeeds when the data section is complete)
    std::vector<Msg> strict;
    try {
      strict = read_all(*r);
      ASSERT_TRUE(rep.complete);
    } catch (const Error& e) {
      ASSERT_FALSE(rep.complete) << e.what();
    }
  }
  if (!do_recover) return;
  RecoverReport rr = recover(*r, rec_path);
  Reader back(rec_path);
  ASSERT_TRUE(back.has_summary()) << back.summary_problem();
  auto rec = read_all(back);
  ASSERT_EQ(rr.messages, rec.size());
  if (!rep.indexed) {
    ASSERT_EQ(sorted(rec), sorted(got)) << "cut " << cut;
  }
}

TEST(McapUntrusted, TruncationAtEveryOffsetOfASmallFile) {
  auto dir = temp_dir("trunc");
  const std::string path = (dir / "a.mcap").string(), cut = (dir / "cut.mcap").string(), rec = (dir / "rec.mcap").string();
  for (Compression c : {Compression::None, Compression::Zstd}) {
    WriterOptions o;
    o.compression = c;
    o.chunk_size = 400;
    Sample s = write_sample(path, o, 40, 21, 60);
    auto bytes = read_file(path);
    ASSERT_LT(bytes.size(), 12000u);
    for (uint64_t n = 0; n <= bytes.size(); ++n) {
      check_cut(bytes, rec, s.messages, n, bytes.size(), n % 4 == 0);
      if (HasFatalFailure()) return;
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(McapUntrusted, TruncationAtRandomOffsetsOfALargerFileAndRecovery) {
  auto dir = temp_dir("trunc2");
  const std::string path = (dir / "a.mcap").string(), cut = (dir / "cut.mcap").string(), rec = (dir / "rec.mcap").string();
  for (Compression c : {Compression::Lz4, Compression::Zstd}) {
    WriterOptions o;
    o.compression = c;
    o.chunk_size = 16 * 1024;
    Sample s = write_sample(path, o, 1000, 23, 1500);
    auto bytes = read_file(path);
    std::mt19937_64 rng(99);
    for (int i = 0; i < 60; ++i) {
      uint64_t n = rng() % (bytes.size() + 1);
      if (i == 0) {  // once through a real file too
        write_file(cut, bytes.data(), size_t(n));
        Reader f(cut);
        EXPECT_FALSE(f.has_summary());
      }
      check_cut(bytes, rec, s.messages, n, bytes.size(), true);
      if (HasFatalFailure()) return;
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(McapUntrusted, RecoverKeepsEverythingOfACompleteFile) {
  auto dir = temp_dir("recfull");
  const std::string path = (dir / "a.mcap").string(), rec = (dir / "rec.mcap").string();
  WriterOptions o;
  o.chunk_size = 3000;
  Sample s = write_sample(path, o, 500, 31);
  RecoverReport rr = recover(path, rec);
  EXPECT_TRUE(rr.input_complete);
  EXPECT_TRUE(rr.stopped_because.empty()) << rr.stopped_because;
  EXPECT_EQ(rr.messages, s.messages.size());
  EXPECT_EQ(rr.attachments, 2u);
  EXPECT_EQ(rr.metadata, 2u);
  Reader r(rec);
  ASSERT_TRUE(r.has_summary());
  ReadOptions lin;
  lin.mode = ReadOptions::Mode::Linear;
  EXPECT_EQ(read_all(r, lin), s.messages);
  EXPECT_EQ(r.read_attachments().size(), 2u);
  EXPECT_EQ(r.read_metadata()[1].metadata, s.metadata[1].metadata);
  EXPECT_EQ(r.summary().channels.at(1).metadata.at("host"), "lab-pc");
  std::filesystem::remove_all(dir);
}

// The writer is "killed" at arbitrary points: the file as it is on disk then (copied while writing) holds every
// message of every chunk closed so far (Durability::Flush), and recover() makes it a complete file.
TEST(McapUntrusted, KilledWriterLeavesAFileReadableUpToItsLastCompleteChunk) {
  auto dir = temp_dir("killed");
  const std::string path = (dir / "a.mcap").string(), copy = (dir / "copy.mcap").string(), rec = (dir / "rec.mcap").string();
  for (Durability d : {Durability::Flush, Durability::FlushAndSync}) {
    WriterOptions o;
    o.compression = Compression::Zstd;
    o.chunk_size = 8 * 1024;
    o.durability = d;
    uint64_t added = 0, durable_messages = 0, durable_size = 0, callbacks = 0;
    o.on_chunk_durable = [&](uint64_t size) {
      durable_messages = added;
      durable_size = size;
      ++callbacks;
    };
    Writer w(path, o);
    uint16_t ch = w.add_channel(w.add_schema("S", "omgidl", std::string("struct S { long x; };")), "robot/state", "cdr");
    std::mt19937 rng(5);
    std::vector<uint8_t> payload(600);
    int copies = 0;
    for (uint32_t i = 0; i < (d == Durability::Flush ? 2500u : 400u); ++i) {
      for (auto& b : payload) b = uint8_t(rng());
      ++added;
      w.add_message(ch, i, 1000 + uint64_t(i) * 2'000'000, 1000 + uint64_t(i) * 2'000'000, payload.data(), payload.size());
      if (rng() % 61 == 0) {
        std::filesystem::copy_file(path, copy, std::filesystem::copy_options::overwrite_existing);
        ++copies;
        EXPECT_EQ(std::filesystem::file_size(copy), durable_size > 0 ? durable_size : std::filesystem::file_size(copy));
        Reader r(copy);
        EXPECT_FALSE(r.has_summary());
        ReadOptions tol;
        tol.tolerate_errors = true;
        ScanReport rep;
        auto got = read_all(r, tol, &rep);
        ASSERT_EQ(got.size(), durable_messages) << "copy at message " << i;
        ASSERT_TRUE(rep.error.has_value());
        EXPECT_NE(std::string(rep.error->what()).find("without Data End"), std::string::npos) << rep.error->what();
        RecoverReport rr = recover(copy, rec);
        EXPECT_EQ(rr.messages, durable_messages);
        Reader back(rec);
        ASSERT_TRUE(back.has_summary());
        EXPECT_EQ(read_all(back).size(), durable_messages);
      }
    }
    w.close();
    EXPECT_GT(copies, 3);
    EXPECT_GT(callbacks, 10u);
  }
  std::filesystem::remove_all(dir);
}

TEST(McapUntrusted, HostileLengthsGiveErrorsNamingOffsetAndRecord) {
  auto dir = temp_dir("hostile");
  const std::string path = (dir / "a.mcap").string();
  WriterOptions o;
  o.compression = Compression::None;
  o.chunk_size = 1 << 20;
  o.summary = false;
  write_sample(path, o, 20, 3, 40);
  const auto good = read_file(path);
  auto expect_error = [&](std::vector<uint8_t> b, const std::string& needle, ReaderOptions ro = {}) {
    write_file(path, b.data(), b.size());
    try {
      Reader r(b.data(), b.size(), ro);
      read_all(r);
      r.read_attachments();
      FAIL() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  auto b = good;
  store_u64(b.data() + 9, ~uint64_t(0));  // Header length
  expect_error(b, "at byte 8, Header (0x01) record: record length");
  // find the chunk: the first 0x06 record after the schema/channel records
  uint64_t pos = 8;
  while (good[pos] != uint8_t(Op::Chunk)) pos += 9 + load_u64(good.data() + pos + 1);
  b = good;
  store_u64(b.data() + pos + 1, uint64_t(1) << 40);
  expect_error(b, "at byte " + std::to_string(pos) + ", Chunk (0x06) record: record length 1099511627776 exceeds the file");
  b = good;
  store_u64(b.data() + pos + 9 + 16, uint64_t(1) << 62);  // uncompressed_size
  expect_error(b, "exceeds the cap max_chunk_uncompressed_size");
  b = good;
  b[pos + 9 + 31] = 0xFF;  // compression string length (high byte)
  expect_error(b, "string 'compression'");
  b = good;
  b[0] = 'X';
  expect_error(b, "at byte 0: not an MCAP file");
  ReaderOptions small;
  small.max_record_size = 100;
  expect_error(good, "exceeds the cap max_record_size", small);
  std::filesystem::remove_all(dir);
}

// Seeded mutation fuzzing: >= 100,000 mutated files (bit flips, byte overwrites, length fields set to extreme
// values, truncation, insertion, duplication of spans) through every read path. Any outcome but an Error or a
// clean read fails the test (a crash or hang fails the run; ASan/UBSan builds catch more).
TEST(McapUntrusted, FuzzedFilesGiveErrorsNeverCrashes) {
  auto dir = temp_dir("fuzz");
  std::vector<std::vector<uint8_t>> seeds;
  int k = 0;
  for (Compression c : {Compression::None, Compression::Lz4, Compression::Zstd}) {
    for (bool summary : {true, false}) {
      const std::string p = (dir / ("seed" + std::to_string(k++) + ".mcap")).string();
      WriterOptions o;
      o.compression = c;
      o.chunk_size = 300;
      o.summary = summary;
      write_sample(p, o, 12, uint32_t(40 + k), 40);
      seeds.push_back(read_file(p));
    }
  }
  std::mt19937_64 rng(20261215);
  const int iterations = 100000;
  uint64_t errors = 0, clean = 0, messages = 0;
  std::vector<uint8_t> b;
  const auto t0 = std::chrono::steady_clock::now();
  for (int it = 0; it < iterations; ++it) {
    b = seeds[size_t(it) % seeds.size()];
    const int mutations = 1 + int(rng() % 4);
    for (int m = 0; m < mutations; ++m) {
      const size_t at = size_t(rng() % b.size());
      switch (rng() % 8) {
        case 0: b[at] ^= uint8_t(1u << (rng() % 8)); break;
        case 1: b[at] = uint8_t(rng()); break;
        case 2: {  // a length-like field set to an extreme or off-by-some value
          static const uint64_t vals[] = {0, 1, 0xFFFFFFFFull, 0xFFFFFFFFFFFFFFFFull, 1ull << 31, 1ull << 40, 1ull << 63, 9, 17};
          if (at + 8 <= b.size()) store_u64(b.data() + at, rng() % 3 ? vals[rng() % 9] : load_u64(b.data() + at) + (rng() % 33) - 16);
          break;
        }
        case 3: if (at + 4 <= b.size()) { uint32_t v = uint32_t(rng() % 2 ? rng() % 64 : rng()); std::memcpy(b.data() + at, &v, 4); } break;
        case 4: b.resize(std::max<size_t>(at, 1)); break;
        case 5: b.insert(b.begin() + long(at), size_t(1 + rng() % 16), uint8_t(rng())); break;
        case 6: { size_t len = std::min<size_t>(1 + rng() % 64, b.size() - at); std::vector<uint8_t> span(b.begin() + long(at), b.begin() + long(at + len)); b.insert(b.begin() + long(rng() % b.size()), span.begin(), span.end()); break; }
        default: b.erase(b.begin() + long(at), b.begin() + long(std::min(b.size(), at + 1 + size_t(rng() % 32)))); break;
      }
      if (b.empty()) b.push_back(0);
    }
    ReaderOptions ro;
    ro.verify_crcs = it % 2 == 0;  // without CRCs the mutations reach the record parsers
    ro.max_chunk_uncompressed_size = 1 << 20;
    ro.max_record_size = 1 << 20;
    try {
      Reader r(b.data(), b.size(), ro);
      auto count = [&](const MessageView& mv) { messages += mv.size ? 1 : 1; };
      try { r.read_messages({}, count); } catch (const Error&) { ++errors; }
      ReadOptions lin;
      lin.mode = ReadOptions::Mode::Linear;
      lin.tolerate_errors = it % 3 == 0;
      try { r.read_messages(lin, count); } catch (const Error&) { ++errors; }
      try { r.read_attachments(); r.read_metadata(); } catch (const Error&) { ++errors; }
      ++clean;
    } catch (const Error& e) {
      ++errors;
      if (std::string(e.what()).find("at byte") == std::string::npos) FAIL() << e.what();
    }
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("fuzz: %d files in %.1f s, %llu errors, %llu opened, %llu messages delivered\n", iterations, s,
              (unsigned long long)errors, (unsigned long long)clean, (unsigned long long)messages);
  EXPECT_GT(errors, uint64_t(iterations) / 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
