// pbd — DDS-Security from the composition (docs/security.md): who may write and read which topic, derived
// from the components' declared ports; the governance and permissions documents; the keystore layout; the
// participant properties of one identity; the keystore check; the lab CA (OpenSSL). No DDS here: the
// participant code (runtime_participant.cpp) adds security_properties() to its QoS.
#pragma once

#include <pbd/composition.hpp>

#include <ctime>
#include <string>
#include <utility>
#include <vector>

namespace pbd {

class Registry;

namespace security {

/// What one identity (a process, a machine's launcher, a tool) may do on the composition's domain.
struct IdentityPlan {
  enum class Kind { Process, Launcher, Extra };
  std::string name;                       ///< identity name: process name, "launcher.MACHINE", or the extra's name
  Kind kind = Kind::Process;
  std::string machine;                    ///< where its private key is made and used
  std::vector<std::string> publish;       ///< topics / patterns it may write, sorted, unique
  std::vector<std::string> subscribe;     ///< topics / patterns it may read, sorted, unique
  std::vector<std::string> deny_publish;  ///< command topics its patterns must not grant (deny rules first)
};

/// Every identity of the composition with its topics: each component process (its components' ports after
/// remapping + system/heartbeat + system/status, reading system/*; under `clock: topic` reading the clock
/// topic and writing its `_ack`; plus `security.grants.PROCESS`: a clock source such as ursim or the
/// player is granted its clock topic there, e.g. `writes: [system/clock]`); each
/// machine's launcher (writes system/launch, reads system/*); each `security.identities` entry. Command
/// processes (`command:`) get none. Types are looked up in `registry` (nullptr: the global one).
std::vector<IdentityPlan> plan(const Composition& c, const Registry* registry = nullptr);

/// The governance document (XML) of the composition: one domain rule for dds.domain, unauthenticated
/// participants refused, discovery and liveliness encrypted, one topic rule per `protect` entry and a last
/// `*` rule for the default protection.
std::string governance_xml(const Composition& c);

/// The permissions document (XML) of one identity: a grant for subject `subject` (the certificate's
/// subject, "CN=NAME.COMPOSITION"), valid [not_before, not_after], deny rules for its
/// deny_publish topics, then the allow rule, default DENY.
std::string permissions_xml(const Composition& c, const IdentityPlan& id, const std::string& subject,
                            std::time_t not_before, std::time_t not_after);

/// The subject name of an identity's certificate.
std::string subject_of(const Composition& c, const std::string& identity);

/// Where the keystore keeps each file (all under SecuritySpec::keystore).
struct Paths {
  std::string root;                ///< the keystore folder
  std::string ca_cert;             ///< ROOT/ca.cert.pem: the lab CA (identity CA and permissions CA)
  std::string ca_key;              ///< ROOT/private/ca.key.pem: only on the CA's machine, mode 0600
  std::string governance_xml;      ///< ROOT/governance.xml (generated, for reading)
  std::string governance;          ///< ROOT/governance.p7s (signed by the CA)
  std::string identity_dir(const std::string& id) const;    ///< ROOT/identities/ID
  std::string key(const std::string& id) const;             ///< .../key.pem (made on its machine, 0600)
  std::string csr(const std::string& id) const;             ///< .../csr.pem (to the CA)
  std::string cert(const std::string& id) const;            ///< .../cert.pem (from the CA)
  std::string permissions_xml(const std::string& id) const; ///< .../permissions.xml
  std::string permissions(const std::string& id) const;     ///< .../permissions.p7s (from the CA)
};
Paths paths(const Composition& c);

/// The participant properties (name, value) for `identity`: dds.sec.auth/access/crypto plugins and
/// file: URIs of the keystore's files. Empty when security is off. Does not look at the files.
std::vector<std::pair<std::string, std::string>> properties(const Composition& c, const std::string& identity);

/// One problem of the keystore, naming the file.
struct Problem {
  std::string file;      ///< the offending file (or folder)
  std::string message;   ///< what is wrong and what to run
  std::string str() const { return file + ": " + message; }
};

/// Checks what `identity` needs to join (empty identity: every identity of `machine`; empty machine too:
/// every identity): the keystore not readable by others, the CA certificate, each identity's key
/// (present, mode 0600 or stricter), certificate (present, issued by the CA, for its subject, not expired
/// at `now`), permissions (signed by the CA, equal to what the composition gives now), the governance
/// (signed by the CA, equal to the composition's). Empty: all well.
std::vector<Problem> check(const Composition& c, const std::string& identity, const std::string& machine,
                           const Registry* registry = nullptr, std::time_t now = std::time(nullptr));

/// check() for one identity, thrown as one ConfigError (every problem, one per line) when it fails; the
/// participant code calls it before giving Fast DDS the files (Fast DDS only logs why it refuses).
void require(const Composition& c, const std::string& identity, const Registry* registry = nullptr);

// ---- the lab CA and signing (OpenSSL); errors throw ConfigError naming the file -------------------------

/// A new EC P-256 key (PEM, PKCS#8) written to `key_file` with mode 0600.
void make_key(const std::string& key_file);
/// A self-signed CA certificate for `key_file`'s key, subject "CN=pbdds lab CA NAME", `days` valid.
void make_ca_cert(const std::string& key_file, const std::string& cert_file, const std::string& name, int days);
/// A certificate signing request for `key_file`'s key with `subject` ("CN=...,O=...").
void make_csr(const std::string& key_file, const std::string& csr_file, const std::string& subject);
/// The CA signs `csr_file` (after checking its self-signature and that its subject is `expected_subject`):
/// a certificate valid from now for `days`, written to `cert_file`.
void sign_csr(const std::string& ca_cert, const std::string& ca_key, const std::string& csr_file,
              const std::string& expected_subject, const std::string& cert_file, int days);
/// S/MIME (PKCS#7, detached, text) signature of `text` by the CA, written to `out_file`, as the DDS-Security
/// specification wants for governance and permissions documents.
void smime_sign(const std::string& ca_cert, const std::string& ca_key, const std::string& text,
                const std::string& out_file);
/// Verifies an S/MIME file against the CA; returns the signed text. Throws naming the file on failure.
std::string smime_verify(const std::string& ca_cert, const std::string& smime_file);

/// What a certificate says.
struct CertInfo {
  std::string subject;     ///< "CN=control.sim_lab" (attributes in the order written)
  std::time_t not_before = 0;
  std::time_t not_after = 0;
  bool issued_by_ca = false;   ///< its signature verifies with the CA certificate given to read_cert
};
/// Reads `cert_file` (and verifies it against `ca_cert` when not empty).
CertInfo read_cert(const std::string& cert_file, const std::string& ca_cert);
/// The subject of a CSR (RFC 2253 form); throws when its self-signature does not verify.
std::string read_csr_subject(const std::string& csr_file);

}  // namespace security
}  // namespace pbd
