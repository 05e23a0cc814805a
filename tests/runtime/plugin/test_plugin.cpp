// A component plugin built in the tree, loaded by runtime_tests with dlopen().
#include <pbd/component.hpp>
#include <pbd/msg/Example.h>

namespace {

struct EchoParams {
  std::string tag = "plugin";   // copied into every echoed sample's source
};

/// Re-publishes every ExampleSample it reads, with `source` set to its tag.
class PluginEcho : public pbd::ComponentWith<EchoParams> {
public:
  static void declare(pbd::Declare<PluginEcho>& d) {
    d.type("test_plugin_echo", "Test plugin: echoes example samples with another source")
        .param("tag", &Params::tag, "source written into the echoes")
        .read("in", &PluginEcho::in_, "example/samples", pbd::QosSpec::event(), "samples to echo")
        .write("out", &PluginEcho::out_, "plugin/echo", pbd::QosSpec::event(), "the echoes");
  }
  void on_configure() override {
    in_.on_sample([this](const pbd::msg::ExampleSample& s, const pbd::SampleInfo&) {
      echo_ = s;
      echo_.source(params().tag);
      out_.write(echo_);
    });
  }

private:
  pbd::Input<pbd::msg::ExampleSample> in_;
  pbd::Output<pbd::msg::ExampleSample> out_;
  pbd::msg::ExampleSample echo_;
};

}  // namespace

PBD_REGISTER_COMPONENT(PluginEcho)
