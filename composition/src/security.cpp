// pbd::security — identities, governance and permissions documents, keystore layout and check
// (see security.hpp). The OpenSSL part is security_pki.cpp.
#include <pbd/security.hpp>

#include <pbd/component.hpp>
#include <pbd/runtime.hpp>

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fnmatch.h>
#include <fstream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace pbd {

const char* to_string(Protection p) {
  switch (p) {
    case Protection::None: return "none";
    case Protection::Sign: return "sign";
    case Protection::Encrypt: return "encrypt";
  }
  return "?";
}

namespace security {

namespace {

bool is_pattern(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

/// A command topic: one of c.security.command_topics, also under a namespace ("lab1/robot/cmd_twist").
bool is_command_topic(const Composition& c, const std::string& topic) {
  for (const auto& p : c.security.command_topics) {
    if (fnmatch(p.c_str(), topic.c_str(), 0) == 0) return true;
    const std::string under = "*/" + p;
    if (fnmatch(under.c_str(), topic.c_str(), 0) == 0) return true;
  }
  return false;
}

void sort_unique(std::vector<std::string>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

/// Adds a grant's topics: a pattern written for writing is denied the command topics.
void add_grant(const Composition& c, const TopicGrant& g, IdentityPlan& id) {
  for (const auto& w : g.writes) {
    id.publish.push_back(w);
    if (is_pattern(w)) {
      for (const auto& p : c.security.command_topics) {
        id.deny_publish.push_back(p);
        id.deny_publish.push_back("*/" + p);
      }
    }
  }
  for (const auto& r : g.reads) id.subscribe.push_back(r);
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += ch;
    }
  }
  return o;
}

std::string iso_time(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

const char* kind_xml(Protection p) {
  switch (p) {
    case Protection::None: return "NONE";
    case Protection::Sign: return "SIGN";
    case Protection::Encrypt: return "ENCRYPT";
  }
  return "NONE";
}

void topic_rule(std::ostringstream& o, const std::string& expr, Protection p) {
  const bool ac = p != Protection::None;
  o << "        <topic_rule>\n"
    << "          <topic_expression>" << xml_escape(expr) << "</topic_expression>\n"
    << "          <enable_discovery_protection>" << (ac ? "true" : "false") << "</enable_discovery_protection>\n"
    << "          <enable_liveliness_protection>false</enable_liveliness_protection>\n"
    << "          <enable_read_access_control>" << (ac ? "true" : "false") << "</enable_read_access_control>\n"
    << "          <enable_write_access_control>" << (ac ? "true" : "false") << "</enable_write_access_control>\n"
    << "          <metadata_protection_kind>" << kind_xml(p) << "</metadata_protection_kind>\n"
    // `sign`: the whole submessage (payload included) carries an AES-GMAC tag (metadata protection); the
    // payload itself is not transformed again (Fast DDS 2.9 fails to decode SIGN payload protection:
    // "Error decoding encoded payload"). `encrypt`: payload and submessage both AES-GCM.
    << "          <data_protection_kind>" << (p == Protection::Sign ? "NONE" : kind_xml(p)) << "</data_protection_kind>\n"
    << "        </topic_rule>\n";
}

void topics_xml(std::ostringstream& o, const char* what, const std::vector<std::string>& topics) {
  if (topics.empty()) return;
  o << "        <" << what << ">\n          <topics>\n";
  for (const auto& t : topics) o << "            <topic>" << xml_escape(t) << "</topic>\n";
  o << "          </topics>\n        </" << what << ">\n";
}

/// The document without its <validity> element (dates are chosen when signing).
std::string without_validity(const std::string& doc) {
  const size_t b = doc.find("<validity>");
  const size_t e = doc.find("</validity>");
  if (b == std::string::npos || e == std::string::npos || e < b) return doc;
  return doc.substr(0, b) + doc.substr(e + 11);
}

bool others_can_read(const std::string& path, mode_t& mode) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return false;
  mode = st.st_mode & 07777;
  return (st.st_mode & S_IROTH) != 0;
}

std::string octal(mode_t m) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04o", static_cast<unsigned>(m));
  return buf;
}

}  // namespace

std::vector<IdentityPlan> plan(const Composition& c, const Registry* registry) {
  const Registry& reg = registry ? *registry : Registry::global();
  std::vector<IdentityPlan> out;
  for (const auto& p : c.processes) {
    if (p.is_command()) continue;
    IdentityPlan id;
    id.name = p.name;
    id.kind = IdentityPlan::Kind::Process;
    id.machine = p.machine;
    for (const auto& ci : p.components) {
      const ComponentSpec* spec = reg.find(ci.type);
      if (!spec) continue;
      for (const auto& port : spec->ports) {
        (port.direction == Direction::Write ? id.publish : id.subscribe).push_back(ci.topic_of(port));
      }
    }
    id.publish.push_back(status_topic());
    id.publish.push_back(legacy_status_topic());
    id.subscribe.push_back("system/*");
    if (p.clock.kind == ClockKind::Topic) {   // a follower reads the clock and acknowledges each tick
      id.subscribe.push_back(p.clock.topic);
      id.publish.push_back(p.clock.topic + "_ack");
    }
    if (auto g = c.security.grants.find(p.name); g != c.security.grants.end()) add_grant(c, g->second, id);
    out.push_back(std::move(id));
  }
  for (const auto& m : c.machines) {
    IdentityPlan id;
    id.name = "launcher." + m.name;
    id.kind = IdentityPlan::Kind::Launcher;
    id.machine = m.name;
    id.publish = {"system/launch"};
    id.subscribe = {"system/*"};
    out.push_back(std::move(id));
  }
  for (const auto& x : c.security.identities) {
    IdentityPlan id;
    id.name = x.name;
    id.kind = IdentityPlan::Kind::Extra;
    id.machine = x.machine;
    add_grant(c, x.grant, id);
    out.push_back(std::move(id));
  }
  for (auto& id : out) {
    sort_unique(id.publish);
    sort_unique(id.subscribe);
    sort_unique(id.deny_publish);
  }
  return out;
}

std::string governance_xml(const Composition& c) {
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- Generated by `pbd keys sign` from composition `" << xml_escape(c.name)
    << "`; regenerate after changing it. -->\n"
    << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd\">\n"
    << "  <domain_access_rules>\n    <domain_rule>\n"
    << "      <domains>\n        <id>" << c.dds.domain << "</id>\n      </domains>\n"
    << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
    << "      <enable_join_access_control>true</enable_join_access_control>\n"
    << "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
    << "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
    << "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
    << "      <topic_access_rules>\n";
  for (const auto& t : c.security.protect) topic_rule(o, t.pattern, t.protection);
  topic_rule(o, "*", c.security.default_protection);
  o << "      </topic_access_rules>\n    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return o.str();
}

std::string subject_of(const Composition& c, const std::string& identity) {
  // One attribute: Fast DDS versions differ in whether they compare a name's attributes in order.
  return "CN=" + identity + "." + c.name;
}

std::string permissions_xml(const Composition& c, const IdentityPlan& id, const std::string& subject,
                            std::time_t not_before, std::time_t not_after) {
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- Generated by `pbd keys sign` from composition `" << xml_escape(c.name) << "` for identity `"
    << xml_escape(id.name) << "`; regenerate after changing it. -->\n"
    << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n"
    << "  <permissions>\n    <grant name=\"" << xml_escape(id.name) << "\">\n"
    << "      <subject_name>" << xml_escape(subject) << "</subject_name>\n"
    << "      <validity>\n        <not_before>" << iso_time(not_before) << "</not_before>\n"
    << "        <not_after>" << iso_time(not_after) << "</not_after>\n      </validity>\n";
  if (!id.deny_publish.empty()) {
    // Rules apply in order, the first match decides: the command topics named exactly are allowed before
    // the deny rule that keeps the patterns from granting them.
    std::vector<std::string> named;
    for (const auto& t : id.publish) {
      if (!is_pattern(t) && is_command_topic(c, t)) named.push_back(t);
    }
    if (!named.empty()) {
      o << "      <allow_rule>\n        <domains>\n          <id>" << c.dds.domain << "</id>\n        </domains>\n";
      topics_xml(o, "publish", named);
      o << "      </allow_rule>\n";
    }
    o << "      <deny_rule>\n        <domains>\n          <id>" << c.dds.domain << "</id>\n        </domains>\n";
    topics_xml(o, "publish", id.deny_publish);
    o << "      </deny_rule>\n";
  }
  o << "      <allow_rule>\n        <domains>\n          <id>" << c.dds.domain << "</id>\n        </domains>\n";
  topics_xml(o, "publish", id.publish);
  topics_xml(o, "subscribe", id.subscribe);
  o << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
  return o.str();
}

std::string Paths::identity_dir(const std::string& id) const { return root + "/identities/" + id; }
std::string Paths::key(const std::string& id) const { return identity_dir(id) + "/key.pem"; }
std::string Paths::csr(const std::string& id) const { return identity_dir(id) + "/csr.pem"; }
std::string Paths::cert(const std::string& id) const { return identity_dir(id) + "/cert.pem"; }
std::string Paths::permissions_xml(const std::string& id) const { return identity_dir(id) + "/permissions.xml"; }
std::string Paths::permissions(const std::string& id) const { return identity_dir(id) + "/permissions.p7s"; }

Paths paths(const Composition& c) {
  Paths p;
  p.root = c.security.keystore;
  p.ca_cert = p.root + "/ca.cert.pem";
  p.ca_key = p.root + "/private/ca.key.pem";
  p.governance_xml = p.root + "/governance.xml";
  p.governance = p.root + "/governance.p7s";
  return p;
}

std::vector<std::pair<std::string, std::string>> properties(const Composition& c, const std::string& identity) {
  if (!c.security.enabled) return {};
  const Paths p = paths(c);
  auto uri = [](const std::string& f) { return "file://" + fs::absolute(f).lexically_normal().string(); };
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", uri(p.ca_cert)},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(p.cert(identity))},
      {"dds.sec.auth.builtin.PKI-DH.private_key", uri(p.key(identity))},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(p.ca_cert)},
      {"dds.sec.access.builtin.Access-Permissions.governance", uri(p.governance)},
      {"dds.sec.access.builtin.Access-Permissions.permissions", uri(p.permissions(identity))},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

std::vector<Problem> check(const Composition& c, const std::string& identity, const std::string& machine,
                           const Registry* registry, std::time_t now) {
  std::vector<Problem> out;
  if (!c.security.enabled) return out;
  const Paths p = paths(c);
  auto problem = [&](const std::string& f, std::string m) { out.push_back({f, std::move(m)}); };
  if (!fs::is_directory(p.root)) {
    problem(p.root, "the keystore folder does not exist (run `pbd keys init " + c.file + "` on the CA's machine)");
    return out;
  }
  mode_t mode = 0;
  if (others_can_read(p.root, mode)) {
    problem(p.root, "the keystore is readable by every user (mode " + octal(mode) + "); run `chmod o-rwx " + p.root + "`");
  }
  const bool have_ca = fs::exists(p.ca_cert);
  if (!have_ca) {
    problem(p.ca_cert, "missing: the lab CA's certificate (`pbd keys init` makes it; copy it from the CA's machine)");
  } else {
    try {
      const CertInfo ca = read_cert(p.ca_cert, "");
      if (ca.not_after < now) problem(p.ca_cert, "the CA certificate expired on " + iso_time(ca.not_after) + " UTC");
    } catch (const std::exception& e) {
      problem(p.ca_cert, e.what());
    }
  }
  if (!fs::exists(p.governance)) {
    problem(p.governance, "missing: the signed governance (`pbd keys sign " + c.file + "` on the CA's machine)");
  } else if (have_ca) {
    try {
      const std::string text = smime_verify(p.ca_cert, p.governance);
      if (text != governance_xml(c)) {
        problem(p.governance, "does not match the composition " + c.file +
                                  " (changed since it was signed?): run `pbd keys sign " + c.file + "`");
      }
    } catch (const std::exception& e) {
      problem(p.governance, e.what());
    }
  }
  const auto ids = plan(c, registry);
  bool found = identity.empty();
  for (const auto& id : ids) {
    if (!identity.empty() ? id.name != identity : (!machine.empty() && id.machine != machine)) continue;
    found = true;
    const std::string key = p.key(id.name), cert = p.cert(id.name), perm = p.permissions(id.name);
    if (!fs::exists(key)) {
      problem(key, "missing: identity `" + id.name + "`'s private key (run `pbd keys request " + c.file +
                       " --machine " + id.machine + "` on machine `" + id.machine + "`)");
    } else if (others_can_read(key, mode) || (mode & 0077) != 0) {
      problem(key, "the private key is readable by other users (mode " + octal(mode) + "); run `chmod 600 " + key + "`");
    }
    if (!fs::exists(cert)) {
      problem(cert, "missing: identity `" + id.name + "`'s certificate (the CA signs its csr.pem with `pbd keys sign " +
                        c.file + "`)");
    } else if (have_ca) {
      try {
        const CertInfo ci = read_cert(cert, p.ca_cert);
        if (!ci.issued_by_ca) problem(cert, "not issued by the lab CA " + p.ca_cert);
        if (ci.not_after < now) {
          problem(cert, "expired on " + iso_time(ci.not_after) + " UTC (run `pbd keys sign " + c.file + "` again)");
        } else if (ci.not_before > now) {
          problem(cert, "not valid before " + iso_time(ci.not_before) + " UTC (is this machine's clock right?)");
        }
        if (ci.subject != subject_of(c, id.name)) {
          problem(cert, "is for `" + ci.subject + "`, not for identity `" + subject_of(c, id.name) + "`");
        }
      } catch (const std::exception& e) {
        problem(cert, e.what());
      }
    }
    if (!fs::exists(perm)) {
      problem(perm, "missing: identity `" + id.name + "`'s signed permissions (`pbd keys sign " + c.file + "`)");
    } else if (have_ca) {
      try {
        const std::string text = smime_verify(p.ca_cert, perm);
        const std::string want = permissions_xml(c, id, subject_of(c, id.name), 0, 0);
        if (without_validity(text) != without_validity(want)) {
          problem(perm, "does not match the composition " + c.file + " (its topics changed since it was signed?): "
                        "run `pbd keys sign " + c.file + "`");
        }
        // The validity inside the document.
        const size_t a = text.find("<not_after>");
        if (a != std::string::npos) {
          std::tm tm{};
          if (strptime(text.c_str() + a + 11, "%Y-%m-%dT%H:%M:%S", &tm)) {
            const std::time_t until = timegm(&tm);
            if (until < now) problem(perm, "expired on " + iso_time(until) + " UTC (run `pbd keys sign` again)");
          }
        }
      } catch (const std::exception& e) {
        problem(perm, e.what());
      }
    }
  }
  if (!found) {
    std::string known;
    for (const auto& id : ids) known += (known.empty() ? "" : ", ") + id.name;
    problem(p.root, "identity `" + identity + "` is not one of the composition's identities (" + known + ")");
  }
  return out;
}

void require(const Composition& c, const std::string& identity, const Registry* registry) {
  if (!c.security.enabled) return;
  if (identity.empty()) {
    throw ConfigError(c.security.where.str() + ": security is on but this program has no identity");
  }
  const auto problems = check(c, identity, "", registry);
  if (problems.empty()) return;
  std::string msg = "DDS-Security identity `" + identity + "` of " + c.file + " cannot join:";
  for (const auto& p : problems) msg += "\n  " + p.str();
  throw ConfigError(msg);
}

}  // namespace security
}  // namespace pbd
