// pbd — key hashes of the contract's keyed types computed from their CDR bytes, for raw readers of
// writers that send no key hash inline (other vendors need not). The layout comes from the IDL text
// embedded in the build (pbd::idl::idl_text) through pbd::idl_introspect; the hash is the one Fast DDS's
// generated types compute: the @key members serialized big-endian (CDR), zero-padded to 16 bytes when
// their maximum size fits, else their MD5.
#include <pbd/idl/idl_text.hpp>
#include <pbd/idl/introspect.hpp>
#include <pbd/raw.hpp>

#include <fastrtps/utils/md5.h>

#include <cstring>
#include <map>
#include <memory>
#include <mutex>

namespace pbd::raw {

namespace {

const idl::Type* resolved(const idl::Type* t) {
  while (t && t->kind == idl::Kind::Alias) t = t->element;
  return t;
}

/// True when the type has no fixed maximum size (a string or sequence anywhere in it).
bool unbounded(const idl::Type* t) {
  t = resolved(t);
  if (!t) return true;
  switch (t->kind) {
    case idl::Kind::String:
    case idl::Kind::Sequence: return true;
    case idl::Kind::Array: return unbounded(t->element);
    case idl::Kind::Struct:
      for (const auto& m : t->members) {
        if (unbounded(m.type)) return true;
      }
      return false;
    default: return false;
  }
}

/// What is known of one keyed type: its library and a struct of its key members only.
struct KeyedType {
  idl::TypeLibrary lib;
  const idl::Type* type = nullptr;
  idl::Type key;                     // synthetic struct: the @key members, in order
  bool md5 = false;                  // the key's maximum serialized size exceeds 16 bytes
};

std::mutex g_mutex;
std::map<std::string, std::unique_ptr<KeyedType>> g_types;   // nullptr: not in the contract / not keyed

KeyedType* keyed_type(const std::string& name) {
  std::lock_guard<std::mutex> l(g_mutex);
  auto it = g_types.find(name);
  if (it != g_types.end()) return it->second.get();
  std::unique_ptr<KeyedType> k;
  if (const char* text = idl::idl_text(name)) {
    k = std::make_unique<KeyedType>();
    try {
      k->lib.parse_string(text, name);
      k->type = &k->lib.at(name);
      k->key.kind = idl::Kind::Struct;
      k->key.name = name + " (key)";
      for (const auto& m : k->type->members) {
        if (m.key) k->key.members.push_back(m);
      }
      if (k->key.members.empty()) {
        k.reset();
      } else {
        k->md5 = unbounded(&k->key);
        if (!k->md5) {
          // Fixed size: the size of the default key, the same for every value.
          idl::Value v = idl::default_value(k->key);
          k->md5 = idl::encode(k->key, v, false).size() - 4 > 16;
        }
      }
    } catch (const std::exception&) {
      k.reset();
    }
  }
  return (g_types[name] = std::move(k)).get();
}

}  // namespace

KeyFunction cdr_key_function() {
  return [](const std::string& type, const uint8_t* cdr, size_t size, KeyHash& key) {
    KeyedType* k = keyed_type(type);
    if (!k) return false;
    try {
      // Keys are small top-level members: long lists (a 307,200-value depth image) are checked but not kept,
      // or a large keyed sample would hold the reader's lock for tens of ms (and with it every topic's delivery).
      idl::DecodeOptions o;
      o.keep_items = 256;
      const idl::Value v = idl::decode(*k->type, cdr, size, o);
      idl::Value kv;
      kv.tag = idl::Value::Tag::Struct;
      kv.type = &k->key;
      for (const auto& m : k->key.members) {
        const idl::Value* f = v.find(m.name);
        if (!f) return false;
        kv.fields.emplace_back(m.name, *f);
      }
      const std::vector<uint8_t> be = idl::encode(k->key, kv, /*little_endian=*/false);
      key.fill(0);
      if (k->md5) {
        MD5 md5;
        md5.init();
        md5.update(reinterpret_cast<const char*>(be.data() + 4), static_cast<unsigned int>(be.size() - 4));
        md5.finalize();
        std::memcpy(key.data(), md5.digest, 16);
      } else {
        std::memcpy(key.data(), be.data() + 4, std::min<size_t>(16, be.size() - 4));
      }
      return true;
    } catch (const std::exception&) {
      return false;
    }
  };
}

}  // namespace pbd::raw
