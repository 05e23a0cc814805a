#include "test_components.hpp"

#include <cstdlib>
#include <stdexcept>

namespace pbd::test {

namespace {
/// A port member of TestProbe as a member of the derived class C (Declare<C> wants `M C::*`).
template <class C, class M>
M C::*member(M TestProbe::*m) {
  return static_cast<M C::*>(m);
}
}  // namespace

template <class C>
void TestProbe::declare_probe(Declare<C>& d, const char* type, bool inline_in) {
  d.type(type, "Records what reaches it (runtime tests)")
      .param("work_us", &Params::work_us, "us", 0.0, 1e6, "busy time per callback")
      .param("throw_at", &Params::throw_at, "1", -1.0, std::nullopt, "throw in the callback of this seq")
      .param("fail_activate", &Params::fail_activate, "on_activate throws")
      .param("throw_deactivate", &Params::throw_deactivate, "on_deactivate throws")
      .param("throw_shutdown", &Params::throw_shutdown, "on_shutdown throws")
      .param("timer_ms", &Params::timer_ms, "ms", 0.0, 1e6, "period of a counting timer (0: none)")
      .param("gains", &Params::gains, "1", 0.0, 10.0, "a list parameter")
      .param("tags", &Params::tags, "a list of strings")
      .param("ratio", &Params::ratio, "1", 0.0, 100.0, "an int parameter")
      .read("in", member<C>(&TestProbe::in_), "example/samples", QosSpec::event(), "samples to record");
  if (inline_in) {
    d.inline_delivery();
  }
  d.read("latched_in", member<C>(&TestProbe::latched_in_), "test/latched", QosSpec::latched(), "latched samples")
      .read("state_in", member<C>(&TestProbe::state_in_), "test/state", QosSpec::state_stream(), "a best-effort state stream")
      .write("out", member<C>(&TestProbe::out_), "test/out", QosSpec::event(), "samples on demand");
}

void TestProbe::declare(Declare<TestProbe>& d) { declare_probe(d, "test_probe", false); }
void TestInlineProbe::declare(Declare<TestInlineProbe>& d) { declare_probe(d, "test_inline_probe", true); }

void TestProbe::on_deactivate() {
  if (params().throw_deactivate) {
    throw std::runtime_error("deactivation refused by parameter");
  }
}

void TestProbe::on_shutdown() {
  if (params().throw_shutdown) {
    throw std::runtime_error("shutdown refused by parameter");
  }
}

std::vector<int64_t> TestProbe::latencies_ns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latencies_;
}

void TestCommander::declare(Declare<TestCommander>& d) {
  d.type("test_commander", "Commands motion every 5 ms once started (runtime tests)")
      .read("start", &TestCommander::start_, "test/start", QosSpec::event(), "explicit start: arms motion")
      .read("crash", &TestCommander::crash_, "test/crash", QosSpec::event(), "throws in its callback")
      .write("cmd", &TestCommander::cmd_, "test/cmd", QosSpec::command(), "motion commands")
      .motion();
}

void TestCommander::on_configure() {
  start_.on_sample([this](const msg::ExampleSample&, const SampleInfo&) { ctx().arm_motion(true); });
  crash_.on_sample([](const msg::ExampleSample&, const SampleInfo&) { throw std::runtime_error("commander crashed"); });
}

void TestCommander::on_activate() {
  ctx().every(std::chrono::milliseconds(5), [this] {
    buf_.seq(buf_.seq() + 1);
    const WriteResult r = cmd_.write(buf_);
    if (r == WriteResult::Ok) {
      ok_.fetch_add(1);
    } else if (r == WriteResult::NotArmed) {
      not_armed_.fetch_add(1);
    }
  });
}

void TestStaleProbe::declare(Declare<TestStaleProbe>& d) {
  d.type("test_stale_probe", "An input with a max age of 100 ms (runtime tests)")
      .read("in", &TestStaleProbe::in_, "example/samples", QosSpec::event(), "samples that must stay fresh")
      .max_age(std::chrono::milliseconds(100));
}

void TestStaleProbe::on_configure() {
  in_.on_sample([this](const msg::ExampleSample&, const SampleInfo&) { received_.fetch_add(1); });
  in_.on_stale([this] { stale_.fetch_add(1); });
  in_.on_fresh([this] { fresh_.fetch_add(1); });
}

void TestProbe::enter() {
  if (inside_.fetch_add(1) != 0) {
    overlaps_.fetch_add(1);
  }
  if (params().work_us > 0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(params().work_us);
    while (std::chrono::steady_clock::now() < until) {
    }
  }
}

void TestProbe::leave() { inside_.fetch_sub(1); }

void TestProbe::on_configure() {
  configures_.fetch_add(1);
  in_.on_sample([this](const msg::ExampleSample& s, const SampleInfo& info) {
    const int64_t now = SystemClock().now_ns();
    enter();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latencies_.push_back(now - info.source_timestamp_ns);
      seqs_.push_back(s.seq());
      versions_.push_back(s.schema_version());
      threads_.push_back(std::this_thread::get_id());
    }
    leave();
    if (params().throw_at >= 0 && s.seq() == static_cast<uint64_t>(params().throw_at)) {
      throw std::runtime_error("probe refuses seq " + std::to_string(s.seq()));
    }
  });
  latched_in_.on_sample([this](const msg::ExampleSample& s, const SampleInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    latched_.push_back(s.seq());
  });
  state_in_.on_sample([this](const msg::ExampleSample& s, const SampleInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    state_.push_back(s.seq());
  });
  if (params().timer_ms > 0) {
    ctx().every(std::chrono::nanoseconds(static_cast<int64_t>(params().timer_ms * 1e6)), [this] {
      enter();
      ticks_.fetch_add(1);
      leave();
    });
  }
}

void TestProbe::on_activate() {
  if (params().fail_activate) {
    throw std::runtime_error("activation refused by parameter");
  }
}

WriteResult TestProbe::write_now(uint64_t seq) {
  msg::ExampleSample s;
  s.seq(seq);
  return out_.write(s);
}

void TestProbe::post_write(uint64_t seq) {
  ctx().post([this, seq] {
    buf_.seq(seq);
    buf_.source(ctx().name());
    out_.write(buf_);
  });
}

std::thread::id TestProbe::executor_thread() {
  std::promise<std::thread::id> p;
  auto f = p.get_future();
  ctx().post([&p] { p.set_value(std::this_thread::get_id()); });
  return f.get();
}

std::function<void()> TestProbe::block() {
  auto release = std::make_shared<std::promise<void>>();
  auto started = std::make_shared<std::promise<void>>();
  auto started_f = started->get_future();
  std::shared_future<void> released = release->get_future().share();
  ctx().post([started, released] {
    started->set_value();
    released.wait();
  });
  started_f.wait();
  return [release] { release->set_value(); };
}

std::vector<uint64_t> TestProbe::seqs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return seqs_;
}
std::vector<uint16_t> TestProbe::versions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return versions_;
}
std::vector<uint64_t> TestProbe::latched_seqs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latched_;
}
std::vector<uint64_t> TestProbe::state_seqs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}
std::vector<std::thread::id> TestProbe::threads() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return threads_;
}

void TestTalker::declare(Declare<TestTalker>& d) {
  d.type("test_talker", "Writes on demand (runtime tests)")
      .write("out", &TestTalker::out_, "example/samples", QosSpec::event(), "samples, also while inactive")
      .when_inactive()
      .write("latched_out", &TestTalker::latched_out_, "test/latched", QosSpec::latched(), "latched samples")
      .write("state_out", &TestTalker::state_out_, "test/state", QosSpec::state_stream(), "a best-effort state stream");
}

WriteResult TestTalker::state(uint64_t seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  buf_.seq(seq);
  return state_out_.write(buf_);
}

WriteResult TestTalker::say(uint64_t seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  buf_.seq(seq);
  return out_.write(buf_);
}

WriteResult TestTalker::say_with_version(uint64_t seq, uint16_t version) {
  std::lock_guard<std::mutex> lock(mutex_);
  buf_.seq(seq);
  buf_.schema_version(version);
  const WriteResult r = out_.write(buf_);
  buf_.schema_version(0);
  return r;
}

WriteResult TestTalker::latch(uint64_t seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  buf_.seq(seq);
  return latched_out_.write(buf_);
}

void StatusProbe::declare(Declare<StatusProbe>& d) {
  d.type("test_status_probe", "Collects heartbeats (runtime tests)")
      .read("status", &StatusProbe::in_, status_topic(), status_qos(), "heartbeats")
      .when_inactive();
}

void StatusProbe::on_configure() {
  in_.on_sample([this](const msg::ComponentHeartbeat& s, const SampleInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_[s.name()] = s;
  });
}

bool StatusProbe::get(const std::string& component, msg::ComponentHeartbeat& out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = last_.find(component);
  if (it == last_.end()) {
    return false;
  }
  out = it->second;
  return true;
}

bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return pred();
}

Composition make_composition(int domain, std::vector<ProcessSpec> processes) {
  Composition c;
  c.name = "runtime-test";
  c.dds.domain = domain;
  MachineSpec m;
  m.name = "local";
  m.address = "127.0.0.1";
  c.machines.push_back(m);
  c.processes = std::move(processes);
  return c;
}

ProcessSpec make_process(const std::string& name, std::vector<ComponentInstance> components) {
  ProcessSpec p;
  p.name = name;
  p.machine = "local";
  p.components = std::move(components);
  return p;
}

ComponentInstance make_instance(const std::string& type, const std::string& name,
                                std::map<std::string, ParamValue> params, std::map<std::string, std::string> remaps) {
  ComponentInstance i;
  i.type = type;
  i.name = name;
  i.params = std::move(params);
  i.remaps = std::move(remaps);
  return i;
}

HostOptions quiet_options() {
  HostOptions o;
  o.min_level = std::getenv("PBD_TEST_VERBOSE") ? Logger::Level::Debug : Logger::Level::Warn;
  o.heartbeat_period_s = 0.2;
  return o;
}

}  // namespace pbd::test

PBD_REGISTER_COMPONENT(pbd::test::TestProbe)
PBD_REGISTER_COMPONENT(pbd::test::TestTalker)
PBD_REGISTER_COMPONENT(pbd::test::StatusProbe)
PBD_REGISTER_COMPONENT(pbd::test::TestInlineProbe)
PBD_REGISTER_COMPONENT(pbd::test::TestCommander)
PBD_REGISTER_COMPONENT(pbd::test::TestStaleProbe)
