// pbd::security — the lab CA with OpenSSL's C API: EC P-256 keys, self-signed CA, CSRs, certificates,
// S/MIME signatures of the governance and permissions documents (security.hpp).
#include <pbd/security.hpp>

#include <pbd/component.hpp>

#include <openssl/bio.h>
#include <openssl/ec.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

namespace fs = std::filesystem;

namespace pbd::security {

namespace {

template <typename T, void (*F)(T*)>
struct Del {
  void operator()(T* p) const { F(p); }
};
using Bio = std::unique_ptr<BIO, Del<BIO, BIO_free_all>>;
using Key = std::unique_ptr<EVP_PKEY, Del<EVP_PKEY, EVP_PKEY_free>>;
using Cert = std::unique_ptr<X509, Del<X509, X509_free>>;
using Req = std::unique_ptr<X509_REQ, Del<X509_REQ, X509_REQ_free>>;
using P7 = std::unique_ptr<PKCS7, Del<PKCS7, PKCS7_free>>;
using Store = std::unique_ptr<X509_STORE, Del<X509_STORE, X509_STORE_free>>;
using Name = std::unique_ptr<X509_NAME, Del<X509_NAME, X509_NAME_free>>;

std::string ssl_error() {
  std::string s;
  while (unsigned long e = ERR_get_error()) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    s += (s.empty() ? "" : "; ") + std::string(buf);
  }
  return s.empty() ? "unknown OpenSSL error" : s;
}

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw ConfigError(file + ": " + what + " (" + ssl_error() + ")");
}

Bio open_read(const std::string& file) {
  if (!fs::exists(file)) throw ConfigError(file + ": missing");
  Bio b(BIO_new_file(file.c_str(), "rb"));
  if (!b) fail(file, "cannot open");
  return b;
}

/// Writes `data` to `file` (created with `mode`, replaced atomically through FILE.tmp).
void write_file(const std::string& file, const std::string& data, mode_t mode) {
  fs::create_directories(fs::path(file).parent_path());
  const std::string tmp = file + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) throw ConfigError(file + ": cannot write it");
  ::fchmod(fd, mode);
  size_t off = 0;
  while (off < data.size()) {
    const ssize_t n = ::write(fd, data.data() + off, data.size() - off);
    if (n <= 0) {
      ::close(fd);
      throw ConfigError(file + ": write failed");
    }
    off += static_cast<size_t>(n);
  }
  ::close(fd);
  fs::rename(tmp, file);
}

std::string bio_text(BIO* b) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(b, &data);
  return n > 0 ? std::string(data, static_cast<size_t>(n)) : std::string();
}

Key read_key(const std::string& file) {
  Bio b = open_read(file);
  Key k(PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr));
  if (!k) fail(file, "not a PEM private key");
  return k;
}

Cert read_x509(const std::string& file) {
  Bio b = open_read(file);
  Cert c(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
  if (!c) fail(file, "not a PEM certificate");
  return c;
}

/// "CN=a,O=b c" → X509_NAME (values may contain spaces, not commas).
Name parse_subject(const std::string& subject) {
  Name n(X509_NAME_new());
  size_t start = 0;
  while (start < subject.size()) {
    size_t comma = subject.find(',', start);
    if (comma == std::string::npos) comma = subject.size();
    const std::string part = subject.substr(start, comma - start);
    const size_t eq = part.find('=');
    if (eq == std::string::npos) throw ConfigError("subject `" + subject + "`: `" + part + "` is not FIELD=VALUE");
    const std::string field = part.substr(0, eq), value = part.substr(eq + 1);
    if (!X509_NAME_add_entry_by_txt(n.get(), field.c_str(), MBSTRING_UTF8,
                                    reinterpret_cast<const unsigned char*>(value.c_str()), -1, -1, 0)) {
      throw ConfigError("subject `" + subject + "`: unknown field `" + field + "`");
    }
    start = comma + 1;
  }
  return n;
}

/// RFC 2253 order is most specific first; we keep the order as written ("CN=..,O=..") by printing the
/// entries in insertion order.
std::string name_text(const X509_NAME* n) {
  std::string s;
  for (int i = 0; i < X509_NAME_entry_count(n); ++i) {
    const X509_NAME_ENTRY* e = X509_NAME_get_entry(n, i);
    const int nid = OBJ_obj2nid(X509_NAME_ENTRY_get_object(e));
    const ASN1_STRING* v = X509_NAME_ENTRY_get_data(e);
    unsigned char* utf8 = nullptr;
    const int len = ASN1_STRING_to_UTF8(&utf8, v);
    s += (s.empty() ? "" : ",") + std::string(OBJ_nid2sn(nid)) + "=" +
         (len > 0 ? std::string(reinterpret_cast<char*>(utf8), static_cast<size_t>(len)) : std::string());
    OPENSSL_free(utf8);
  }
  return s;
}

std::time_t asn1_time(const ASN1_TIME* t) {
  std::tm tm{};
  if (!ASN1_TIME_to_tm(t, &tm)) return 0;
  return timegm(&tm);
}

void random_serial(X509* c) {
  unsigned char bytes[16];
  RAND_bytes(bytes, sizeof bytes);
  bytes[0] &= 0x7f;
  BIGNUM* bn = BN_bin2bn(bytes, sizeof bytes, nullptr);
  BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(c));
  BN_free(bn);
}

void add_ext(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (ext) {
    X509_add_ext(cert, ext, -1);
    X509_EXTENSION_free(ext);
  }
}

}  // namespace

void make_key(const std::string& key_file) {
  Key k(EVP_EC_gen("prime256v1"));
  if (!k) fail(key_file, "cannot make an EC P-256 key");
  Bio mem(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_PrivateKey(mem.get(), k.get(), nullptr, nullptr, 0, nullptr, nullptr)) fail(key_file, "cannot encode the key");
  write_file(key_file, bio_text(mem.get()), 0600);
}

void make_ca_cert(const std::string& key_file, const std::string& cert_file, const std::string& name, int days) {
  Key k = read_key(key_file);
  Cert c(X509_new());
  X509_set_version(c.get(), 2);
  random_serial(c.get());
  X509_gmtime_adj(X509_getm_notBefore(c.get()), -60);
  X509_gmtime_adj(X509_getm_notAfter(c.get()), static_cast<long>(days) * 86400L);
  Name n = parse_subject("CN=pbdds lab CA " + name);
  X509_set_subject_name(c.get(), n.get());
  X509_set_issuer_name(c.get(), n.get());
  X509_set_pubkey(c.get(), k.get());
  add_ext(c.get(), c.get(), NID_basic_constraints, "critical,CA:TRUE");
  add_ext(c.get(), c.get(), NID_key_usage, "critical,keyCertSign,cRLSign,digitalSignature");
  add_ext(c.get(), c.get(), NID_subject_key_identifier, "hash");
  if (!X509_sign(c.get(), k.get(), EVP_sha256())) fail(cert_file, "cannot sign the CA certificate");
  Bio mem(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509(mem.get(), c.get());
  write_file(cert_file, bio_text(mem.get()), 0644);
}

void make_csr(const std::string& key_file, const std::string& csr_file, const std::string& subject) {
  Key k = read_key(key_file);
  Req r(X509_REQ_new());
  X509_REQ_set_version(r.get(), 0);
  Name n = parse_subject(subject);
  X509_REQ_set_subject_name(r.get(), n.get());
  X509_REQ_set_pubkey(r.get(), k.get());
  if (!X509_REQ_sign(r.get(), k.get(), EVP_sha256())) fail(csr_file, "cannot sign the request");
  Bio mem(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509_REQ(mem.get(), r.get());
  write_file(csr_file, bio_text(mem.get()), 0644);
}

std::string read_csr_subject(const std::string& csr_file) {
  Bio b = open_read(csr_file);
  Req r(PEM_read_bio_X509_REQ(b.get(), nullptr, nullptr, nullptr));
  if (!r) fail(csr_file, "not a PEM certificate signing request");
  EVP_PKEY* pub = X509_REQ_get0_pubkey(r.get());
  if (!pub || X509_REQ_verify(r.get(), pub) != 1) fail(csr_file, "its self-signature does not verify");
  return name_text(X509_REQ_get_subject_name(r.get()));
}

void sign_csr(const std::string& ca_cert, const std::string& ca_key, const std::string& csr_file,
              const std::string& expected_subject, const std::string& cert_file, int days) {
  Cert ca = read_x509(ca_cert);
  Key key = read_key(ca_key);
  Bio b = open_read(csr_file);
  Req r(PEM_read_bio_X509_REQ(b.get(), nullptr, nullptr, nullptr));
  if (!r) fail(csr_file, "not a PEM certificate signing request");
  EVP_PKEY* pub = X509_REQ_get0_pubkey(r.get());
  if (!pub || X509_REQ_verify(r.get(), pub) != 1) fail(csr_file, "its self-signature does not verify");
  const std::string subject = name_text(X509_REQ_get_subject_name(r.get()));
  if (subject != expected_subject) {
    throw ConfigError(csr_file + ": asks for subject `" + subject + "`, but this identity's subject is `" +
                      expected_subject + "`; refused");
  }
  Cert c(X509_new());
  X509_set_version(c.get(), 2);
  random_serial(c.get());
  X509_gmtime_adj(X509_getm_notBefore(c.get()), -60);
  X509_gmtime_adj(X509_getm_notAfter(c.get()), static_cast<long>(days) * 86400L);
  X509_set_subject_name(c.get(), X509_REQ_get_subject_name(r.get()));
  X509_set_issuer_name(c.get(), X509_get_subject_name(ca.get()));
  X509_set_pubkey(c.get(), pub);
  add_ext(c.get(), ca.get(), NID_basic_constraints, "critical,CA:FALSE");
  add_ext(c.get(), ca.get(), NID_key_usage, "critical,digitalSignature,keyAgreement");
  if (!X509_sign(c.get(), key.get(), EVP_sha256())) fail(cert_file, "cannot sign the certificate");
  Bio mem(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509(mem.get(), c.get());
  write_file(cert_file, bio_text(mem.get()), 0644);
}

void smime_sign(const std::string& ca_cert, const std::string& ca_key, const std::string& text,
                const std::string& out_file) {
  Cert ca = read_x509(ca_cert);
  Key key = read_key(ca_key);
  Bio in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  const int flags = PKCS7_DETACHED | PKCS7_TEXT;
  P7 p7(PKCS7_sign(ca.get(), key.get(), nullptr, in.get(), flags));
  if (!p7) fail(out_file, "cannot sign");
  Bio in2(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  Bio out(BIO_new(BIO_s_mem()));
  if (!SMIME_write_PKCS7(out.get(), p7.get(), in2.get(), flags)) fail(out_file, "cannot write S/MIME");
  write_file(out_file, bio_text(out.get()), 0644);
}

std::string smime_verify(const std::string& ca_cert, const std::string& smime_file) {
  Cert ca = read_x509(ca_cert);
  Bio b = open_read(smime_file);
  BIO* content_raw = nullptr;
  P7 p7(SMIME_read_PKCS7(b.get(), &content_raw));
  Bio content(content_raw);
  if (!p7) fail(smime_file, "not an S/MIME signed document");
  Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca.get());
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) != 1) {
    fail(smime_file, "its signature does not verify with the lab CA " + ca_cert + " (signed by another CA, or altered)");
  }
  // S/MIME text is signed in canonical form (CRLF line ends): back to the document's LF.
  std::string text = bio_text(out.get());
  text.erase(std::remove(text.begin(), text.end(), '\r'), text.end());
  return text;
}

CertInfo read_cert(const std::string& cert_file, const std::string& ca_cert) {
  Cert c = read_x509(cert_file);
  CertInfo info;
  info.subject = name_text(X509_get_subject_name(c.get()));
  info.not_before = asn1_time(X509_get0_notBefore(c.get()));
  info.not_after = asn1_time(X509_get0_notAfter(c.get()));
  if (!ca_cert.empty()) {
    Cert ca = read_x509(ca_cert);
    EVP_PKEY* pub = X509_get0_pubkey(ca.get());
    info.issued_by_ca = pub && X509_verify(c.get(), pub) == 1 &&
                        X509_NAME_cmp(X509_get_issuer_name(c.get()), X509_get_subject_name(ca.get())) == 0;
    ERR_clear_error();
  }
  return info;
}

}  // namespace pbd::security
