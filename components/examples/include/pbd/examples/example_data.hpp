// pbd examples — the deterministic content of example samples: every value and payload byte is a
// function of (seed, seq), so a sink anywhere (other process, other machine) can check what it got.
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

}  // namespace pbd::examples
