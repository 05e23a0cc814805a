// pbd examples — the deterministic content of example samples: every value and payload byte is a
// function of (seed, seq), so a sink anywhere (other process, other machine) can check what it got.
// Library pbd::examples_data (shared, exported with the package): plugins and tests link it instead of
// re-implementing the formula.
#pragma once

#include <pbd/msg/Example.h>

#include <cstdint>
#include <string>

namespace pbd::examples {

/// Number of entries of ExampleSample::values written by example_source.
constexpr size_t kExampleValues = 4;

/// A 64-bit mix of (seed, seq, index) (splitmix64 finaliser); the basis of every example value.
uint64_t example_mix(uint64_t seed, uint64_t seq, uint64_t index);
/// Value `k` of sample `seq`: uniform in [0, 1).
double example_value(uint64_t seed, uint64_t seq, size_t k);
/// Payload byte `j` of sample `seq`.
uint8_t example_payload_byte(uint64_t seed, uint64_t seq, size_t j);

/// Fills `s` in place (reuses its sequences' storage: no allocation once they have grown).
void fill_example_sample(pbd::msg::ExampleSample& s, const std::string& source, uint64_t seed, uint64_t seq,
                         size_t payload_bytes, int64_t stamp_ns);
/// Empty if `s` is what fill_example_sample makes for its seq with `seed` (any payload length),
/// otherwise what differs ("values[2] is 0.5, expected 0.25").
std::string check_example_sample(const pbd::msg::ExampleSample& s, uint64_t seed);

/// Content digest of one sample: FNV-1a (64 bit) over seq, the IEEE-754 bits of every value and the
/// payload (its length, then its bytes), all little-endian, finalised with the splitmix64 mixer. `source`,
/// `stamp_ns` and `schema_version` are not part of it (they differ between deployments of the same data).
uint64_t example_sample_digest(const pbd::msg::ExampleSample& s);

/// An order-independent digest of a multiset of samples: the sum (mod 2^64) of their digests. Two streams
/// have the same digest when they hold the same samples the same number of times, in any order (a
/// duplicate, a missing or a changed sample changes it).
class ExampleDigest {
public:
  void add(const pbd::msg::ExampleSample& s) {
    sum_ += example_sample_digest(s);
    ++count_;
  }
  uint64_t value() const { return sum_; }
  uint64_t count() const { return count_; }   ///< samples added

private:
  uint64_t sum_ = 0;
  uint64_t count_ = 0;
};

/// The digest of what example_source sends with `seed`: seq 0..count-1, `payload_bytes` each.
uint64_t expected_example_digest(uint64_t seed, uint64_t count, size_t payload_bytes);

/// "0x" and 16 lower-case hex digits.
std::string digest_hex(uint64_t digest);

}  // namespace pbd::examples
