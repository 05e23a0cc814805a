// Component types used by the composition tests (registered by hand, no DDS): ctest_source writes
// pbd::msg::A on test/samples, ctest_other_source writes pbd::msg::B on the same topic, ctest_sink reads
// A (required) and an optional aux topic.
#pragma once

#include <pbd/component.hpp>

namespace pbd::test {

inline ParamInfo param(std::string name, ParamKind kind, std::string unit, std::optional<double> lo,
                       std::optional<double> hi, ParamValue def, std::vector<std::string> choices = {}) {
  ParamInfo p;
  p.name = std::move(name);
  p.kind = kind;
  p.unit = std::move(unit);
  p.min = lo;
  p.max = hi;
  p.default_value = std::move(def);
  p.choices = std::move(choices);
  p.description = "test parameter";
  return p;
}

inline PortInfo port(std::string name, std::string topic, std::string type, Direction dir, bool required = false) {
  PortInfo p;
  p.name = std::move(name);
  p.topic = std::move(topic);
  p.type_name = std::move(type);
  p.direction = dir;
  p.required = required;
  p.description = "test port";
  return p;
}

/// Registers the test types once in Registry::global().
inline void register_test_types() {
  static bool done = false;
  if (done) return;
  done = true;
  ComponentSpec src;
  src.type = "ctest_source";
  src.description = "test source";
  src.params = {param("rate_hz", ParamKind::Double, "Hz", 1, 500, 100.0),
                param("count", ParamKind::Int, "1", 0, 1e6, int64_t{10}),
                param("mode", ParamKind::String, "", std::nullopt, std::nullopt, std::string("slow"), {"fast", "slow"}),
                param("enabled", ParamKind::Bool, "", std::nullopt, std::nullopt, true),
                param("gains", ParamKind::DoubleList, "1", 0, 10, std::vector<double>{1.0}),
                param("tags", ParamKind::StringList, "", std::nullopt, std::nullopt, std::vector<std::string>{})};
  src.ports = {port("out", "test/samples", "pbd::msg::A", Direction::Write)};
  Registry::global().add(src);

  ComponentSpec other;
  other.type = "ctest_other_source";
  other.description = "writes another type on the same topic";
  other.ports = {port("out", "test/samples", "pbd::msg::B", Direction::Write)};
  Registry::global().add(other);

  ComponentSpec sink;
  sink.type = "ctest_sink";
  sink.description = "test sink";
  sink.params = {param("expected", ParamKind::Int, "1", 0, std::nullopt, int64_t{5})};
  sink.ports = {port("in", "test/samples", "pbd::msg::A", Direction::Read, true),
                port("aux", "test/aux", "pbd::msg::A", Direction::Read, false)};
  Registry::global().add(sink);
  // QoS checks: a best-effort source and a sink that asks for reliable, transient-local, 0.1 s deadline.
  ComponentSpec be;
  be.type = "ctest_be_source";
  be.description = "best-effort source";
  be.ports = {port("out", "test/samples", "pbd::msg::A", Direction::Write)};
  be.ports[0].qos = QosSpec::state_stream();
  Registry::global().add(be);
  ComponentSpec strict;
  strict.type = "ctest_strict_sink";
  strict.description = "sink with strict QoS";
  strict.ports = {port("in", "test/samples", "pbd::msg::A", Direction::Read)};
  strict.ports[0].qos = QosSpec::latched();
  strict.ports[0].qos.deadline_s = 0.1;
  Registry::global().add(strict);
}

}  // namespace pbd::test
