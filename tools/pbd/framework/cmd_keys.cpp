// pbd keys init | request | sign | check FILE — the lab's DDS-Security keystore (docs/security.md):
// a lab CA; private keys and signing requests made on each machine; the CA signs the requests, the
// governance and each identity's permissions (generated from the composition); the check the launcher runs.
#include "common.hpp"

#include <pbd/security.hpp>

#include <sys/stat.h>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace {

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{
    "keys", "DDS-Security keystore of a composition: lab CA, keys, requests, signed permissions",
    "  pbd keys init FILE [--force]                   the lab CA (on the CA's machine) + signed governance\n"
    "  pbd keys request FILE --machine M [--identity ID] [--force]\n"
    "                                                 on machine M: private keys + signing requests of its identities\n"
    "  pbd keys sign FILE                             on the CA's machine: certificates for the requests, governance and\n"
    "                                                 permissions from the composition (again after changing it)\n"
    "  pbd keys check FILE [--machine M] [--identity ID]\n"
    "                                                 what `pbd launch` checks: files, modes, expiry, CA, match\n"
    "The keystore is the composition's `security.keystore`. Private keys never leave their machine: copy\n"
    "identities/*/csr.pem to the CA's machine, and back ca.cert.pem, governance.p7s, identities/*/cert.pem and\n"
    "identities/*/permissions.p7s.",
    &run};

void make_private_dir(const std::string& dir) {
  fs::create_directories(dir);
  ::chmod(dir.c_str(), 0700);
}

void write_text(const std::string& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) throw pbd::ConfigError(file + ": cannot write it");
}

/// Governance + every identity's permissions (when it has a certificate); returns the identities without
/// a request.
std::vector<std::string> sign_all(const pbd::Composition& c) {
  namespace sec = pbd::security;
  const sec::Paths p = sec::paths(c);
  const std::string gov = sec::governance_xml(c);
  write_text(p.governance_xml, gov);
  sec::smime_sign(p.ca_cert, p.ca_key, gov, p.governance);
  std::cout << "signed " << p.governance << "\n";
  std::vector<std::string> missing;
  const std::time_t now = std::time(nullptr);
  const std::time_t until = now + static_cast<std::time_t>(c.security.validity_days) * 86400;
  for (const auto& id : sec::plan(c)) {
    const std::string csr = p.csr(id.name);
    if (!fs::exists(csr)) {
      missing.push_back(id.name + " (machine " + id.machine + ")");
      continue;
    }
    sec::sign_csr(p.ca_cert, p.ca_key, csr, sec::subject_of(c, id.name), p.cert(id.name), c.security.validity_days);
    const std::string perm = sec::permissions_xml(c, id, sec::subject_of(c, id.name), now - 60, until);
    write_text(p.permissions_xml(id.name), perm);
    sec::smime_sign(p.ca_cert, p.ca_key, perm, p.permissions(id.name));
    std::cout << "signed " << p.cert(id.name) << " and " << p.permissions(id.name) << " (writes "
              << id.publish.size() << ", reads " << id.subscribe.size() << " topics/patterns)\n";
  }
  return missing;
}

int run(const pbd::cli::Args& args) {
  namespace sec = pbd::security;
  std::string verb, file, machine, identity;
  bool force = false;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::cout << cmd.usage << "\n";
      return 0;
    }
    if (a == "--machine" || a == "--identity") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      (a == "--machine" ? machine : identity) = *v;
    } else if (a == "--force") {
      force = true;
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(cmd, "unknown option " + a);
    } else if (verb.empty()) {
      verb = a;
    } else if (file.empty()) {
      file = a;
    } else {
      return pbd::cli::usage_error(cmd, "unexpected argument " + a);
    }
  }
  if (verb != "init" && verb != "request" && verb != "sign" && verb != "check") {
    return pbd::cli::usage_error(cmd, verb.empty() ? "init, request, sign or check?" : "unknown step `" + verb + "`");
  }
  if (file.empty()) return pbd::cli::usage_error(cmd, "FILE (the composition) is required");
  auto c = pbd::cli::fw::load(file);
  if (!c) return 1;
  if (!c->security.enabled) {
    std::cerr << "pbd keys: " << file << " has no `security:` section (or `enabled: false`): nothing to do\n";
    return 1;
  }
  if (!machine.empty() && !c->machine(machine)) {
    return pbd::cli::usage_error(cmd, "unknown machine `" + machine + "` in " + file);
  }
  const sec::Paths p = sec::paths(*c);
  try {
    if (verb == "init") {
      make_private_dir(p.root);
      make_private_dir(fs::path(p.ca_key).parent_path().string());
      if (fs::exists(p.ca_key) && !force) {
        std::cout << "the lab CA exists (" << p.ca_key << "); --force makes a new one (every identity then needs "
                                                           "new certificates)\n";
      } else {
        sec::make_key(p.ca_key);
        sec::make_ca_cert(p.ca_key, p.ca_cert, c->name, std::max(c->security.validity_days, 3650));
        std::cout << "made the lab CA: " << p.ca_cert << " (key " << p.ca_key << ", stays on this machine)\n";
      }
      sign_all(*c);
      return 0;
    }
    if (verb == "request") {
      if (machine.empty() && identity.empty()) return pbd::cli::usage_error(cmd, "request needs --machine M (or --identity ID)");
      make_private_dir(p.root);
      int made = 0;
      for (const auto& id : sec::plan(*c)) {
        if (!identity.empty() ? id.name != identity : id.machine != machine) continue;
        make_private_dir(p.identity_dir(id.name));
        if (!fs::exists(p.key(id.name)) || force) sec::make_key(p.key(id.name));
        sec::make_csr(p.key(id.name), p.csr(id.name), sec::subject_of(*c, id.name));
        std::cout << "identity " << id.name << ": key " << p.key(id.name) << ", request " << p.csr(id.name) << "\n";
        ++made;
      }
      if (made == 0) {
        std::cerr << "pbd keys request: no identity " << (identity.empty() ? "on machine `" + machine + "`" : "`" + identity + "`")
                  << " in " << file << "\n";
        return 1;
      }
      return 0;
    }
    if (verb == "sign") {
      if (!fs::exists(p.ca_key)) {
        std::cerr << p.ca_key << ": missing: sign runs on the CA's machine (`pbd keys init " << file << "` made it)\n";
        return 1;
      }
      for (const auto& m : sign_all(*c)) std::cout << "no request yet from identity " << m << "\n";
      return 0;
    }
    // check
    const auto problems = sec::check(*c, identity, machine);
    for (const auto& pr : problems) std::cerr << pr.str() << "\n";
    if (!problems.empty()) {
      std::cerr << problems.size() << " problem" << (problems.size() == 1 ? "" : "s") << " in keystore " << p.root << "\n";
      return 1;
    }
    std::cout << "keystore " << p.root << ": OK" << (machine.empty() ? "" : " for machine " + machine)
              << (identity.empty() ? "" : " for identity " + identity) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "pbd keys " << verb << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace
