// The writer's add_message() path does not allocate once warm: only calls that close a chunk may allocate
// (the chunk index entry, compression output growth).
#include "mcap_test_util.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<uint64_t> g_allocations{0};
}  // namespace

// Counting replacements of the global allocation functions (malloc/free underneath, as a pair).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

using namespace pbd::mcap;
using namespace pbd::mcap::test;

namespace {

TEST(McapWriter, AddMessageDoesNotAllocateOnceWarm) {
  auto dir = temp_dir("alloc");
  for (Compression c : {Compression::None, Compression::Lz4, Compression::Zstd}) {
    WriterOptions o;
    o.compression = c;
    o.chunk_size = 256 * 1024;
    o.durability = Durability::None;
    Writer w((dir / "a.mcap").string(), o);
    const uint16_t state = w.add_channel(w.add_schema("pbd::msg::RobotState", "omgidl", std::string("struct X {};")), "robot/state", "cdr");
    const uint16_t depth = w.add_channel(0, "kinect/depth", "cdr");
    std::vector<uint8_t> small(600, 1), big(614400, 2);
    uint64_t t = 0, allocating_calls = 0, calls = 0;
    for (int i = 0; i < 3000; ++i) {
      const bool frame = i % 17 == 0;
      const uint32_t chunks_before = w.statistics().chunk_count;
      const uint64_t a0 = g_allocations.load();
      t += 2'000'000;
      w.add_message(frame ? depth : state, uint32_t(i), t, t, frame ? big.data() : small.data(), frame ? big.size() : small.size());
      const uint64_t a1 = g_allocations.load();
      const bool closed = w.statistics().chunk_count != chunks_before;
      if (i >= 1000) {  // warm
        ++calls;
        if (!closed && a1 != a0) ++allocating_calls;
      }
    }
    EXPECT_EQ(allocating_calls, 0u) << compression_name(c) << ": " << allocating_calls << " of " << calls << " calls allocated";
    w.close();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
