// pbd runtime — the component registry (one per process, in libpbd_runtime.so) and plugin loading.
#include <pbd/component.hpp>

#include <dlfcn.h>
#include <limits.h>
#include <stdlib.h>

#include <cstdio>
#include <map>
#include <set>

namespace pbd {

struct Registry::Impl {
  mutable std::mutex mutex;                       // guards everything below
  std::map<std::string, std::unique_ptr<ComponentSpec>> specs;
  std::vector<std::string> static_errors;         // built-in registration errors
  std::mutex load_mutex;                          // one plugin load at a time
  std::set<std::string> loaded;                   // canonical paths of loaded plugins
  const std::string* loading = nullptr;           // plugin being loaded (origin of new specs)
  std::vector<std::string> loading_errors;        // errors of the plugin being loaded
  int loading_added = 0;                          // types the plugin being loaded added
};

Registry::Registry() : impl_(std::make_unique<Impl>()) {}
Registry::~Registry() = default;

Registry& Registry::global() {
  static Registry registry;
  return registry;
}

void Registry::add(ComponentSpec spec) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->loading) {
    spec.origin = *impl_->loading;
  }
  auto it = impl_->specs.find(spec.type);
  if (it != impl_->specs.end()) {
    throw ConfigError("component type `" + spec.type + "` is registered twice (first from " + it->second->origin +
                      ", again from " + spec.origin + ")");
  }
  const std::string type = spec.type;
  impl_->specs.emplace(type, std::make_unique<ComponentSpec>(std::move(spec)));
  if (impl_->loading) {
    ++impl_->loading_added;
  }
}

const ComponentSpec* Registry::find(const std::string& type) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  auto it = impl_->specs.find(type);
  return it == impl_->specs.end() ? nullptr : it->second.get();
}

const ComponentSpec& Registry::get(const std::string& type) const {
  if (const auto* s = find(type)) {
    return *s;
  }
  std::string known;
  for (const auto& t : types()) {
    known += (known.empty() ? "" : ", ") + t;
  }
  throw ConfigError("unknown component type `" + type + "` (known types: " + (known.empty() ? "none" : known) +
                    "; a plugin's types are known once it is listed under `plugins:`)");
}

std::vector<std::string> Registry::types() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<std::string> out;
  for (const auto& [name, spec] : impl_->specs) {
    out.push_back(name);
  }
  return out;
}

std::vector<std::string> Registry::registration_errors() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->static_errors;
}

bool Registry::register_static(ComponentSpec (*make)(), const char* class_name) noexcept {
  Registry& r = global();
  std::string error;
  try {
    r.add(make());
    return true;
  } catch (const std::exception& e) {
    error = std::string("PBD_REGISTER_COMPONENT(") + class_name + "): " + e.what();
  } catch (...) {
    error = std::string("PBD_REGISTER_COMPONENT(") + class_name + "): unknown exception";
  }
  try {
    std::lock_guard<std::mutex> lock(r.impl_->mutex);
    if (r.impl_->loading) {
      r.impl_->loading_errors.push_back(error);
    } else {
      r.impl_->static_errors.push_back(error);
      std::fprintf(stderr, "pbd: %s\n", error.c_str());
    }
  } catch (...) {
  }
  return false;
}

void Registry::load_plugin(const std::string& path) {
  std::lock_guard<std::mutex> load_lock(impl_->load_mutex);
  char resolved[PATH_MAX];
  if (::realpath(path.c_str(), resolved) == nullptr) {
    throw ConfigError("plugin `" + path + "`: cannot load: file not found");
  }
  const std::string canonical = resolved;
  if (impl_->loaded.count(canonical)) {
    return;
  }
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->loading = &path;
    impl_->loading_errors.clear();
    impl_->loading_added = 0;
  }
  void* handle = ::dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
  const char* dl_error = handle ? nullptr : ::dlerror();
  std::vector<std::string> errors;
  int added = 0;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->loading = nullptr;
    errors.swap(impl_->loading_errors);
    added = impl_->loading_added;
  }
  if (!handle) {
    throw ConfigError("plugin `" + path + "`: cannot load: " + (dl_error ? dl_error : "unknown dlopen error"));
  }
  impl_->loaded.insert(canonical);   // stays loaded: its specs (and code) may be in use
  if (!errors.empty()) {
    std::string all;
    for (const auto& e : errors) {
      all += "\n  " + e;
    }
    throw ConfigError("plugin `" + path + "`: registration failed:" + all);
  }
  if (added == 0) {
    throw ConfigError("plugin `" + path +
                      "`: registered no component type (it needs a PBD_REGISTER_COMPONENT line and must link "
                      "pbd::runtime)");
  }
}

}  // namespace pbd
