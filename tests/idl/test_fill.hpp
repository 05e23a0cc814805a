// Deterministic, non-trivial sample values built from an introspection type (test helper).
#pragma once

#include <pbd/idl/introspect.hpp>

#include <string>

namespace pbd::idl::test {

/// Fills every field of `t` with values derived from `seed` (strings, enums, sequences of 1..5 elements,
/// full arrays, nested structs); different members get different values.
inline Value fill(const Type& t0, uint64_t& seed) {
  const Type& t = t0.resolved();
  Value v;
  v.type = &t;
  ++seed;
  switch (t.kind) {
    case Kind::Struct:
      v.tag = Value::Tag::Struct;
      for (const auto& m : t.members) v.fields.emplace_back(m.name, fill(*m.type, seed));
      break;
    case Kind::String: {
      v.tag = Value::Tag::String;
      v.s = "s" + std::to_string(seed) + (seed % 3 == 0 ? " with \"quotes\"" : "");
      if (t.bound && v.s.size() > t.bound) v.s.resize(t.bound);
      break;
    }
    case Kind::Enum:
      v.tag = Value::Tag::Enum;
      v.i = static_cast<int64_t>(seed % t.enumerators.size());
      v.s = t.enumerators[static_cast<size_t>(v.i)];
      break;
    case Kind::Sequence: {
      v.tag = Value::Tag::List;
      uint64_t n = 1 + seed % 5;
      if (t.bound && n > t.bound) n = t.bound;
      for (uint64_t k = 0; k < n; ++k) v.items.push_back(fill(*t.element, seed));
      v.count = n;
      break;
    }
    case Kind::Array:
      v.tag = Value::Tag::List;
      for (uint32_t k = 0; k < t.bound; ++k) v.items.push_back(fill(*t.element, seed));
      v.count = t.bound;
      break;
    case Kind::Bool: v.tag = Value::Tag::Bool; v.b = seed % 2 == 1; break;
    case Kind::Char: v.tag = Value::Tag::Int; v.i = 'a' + static_cast<int64_t>(seed % 26); break;
    case Kind::Int8: v.tag = Value::Tag::Int; v.i = static_cast<int64_t>(seed % 100) - 50; break;
    case Kind::Int16: v.tag = Value::Tag::Int; v.i = -static_cast<int64_t>(seed * 37 % 30000); break;
    case Kind::Int32: v.tag = Value::Tag::Int; v.i = -static_cast<int64_t>(seed * 1000003 % 2000000000); break;
    case Kind::Int64: v.tag = Value::Tag::Int; v.i = -static_cast<int64_t>(seed * 1234567891011ULL); break;
    case Kind::Octet: case Kind::UInt8: v.tag = Value::Tag::UInt; v.u = (seed * 7) % 256; break;
    case Kind::UInt16: v.tag = Value::Tag::UInt; v.u = (seed * 37) % 65536; break;
    case Kind::UInt32: v.tag = Value::Tag::UInt; v.u = (seed * 2654435761ULL) % 4294967296ULL; break;
    case Kind::UInt64: v.tag = Value::Tag::UInt; v.u = seed * 0x9E3779B97F4A7C15ULL; break;
    case Kind::Float32: v.tag = Value::Tag::Float; v.f = static_cast<double>(seed) * 0.25 + 0.5; break;
    case Kind::Float64: v.tag = Value::Tag::Float; v.f = static_cast<double>(seed) * 0.1 + 1.0 / 3.0; break;
    case Kind::Alias: break;
  }
  return v;
}

/// Structural equality of two value trees; on a difference `where` names the path.
inline bool same(const Value& a, const Value& b, std::string& where, const std::string& path = "") {
  auto bad = [&](const std::string& what) {
    where = (path.empty() ? "<root>" : path) + ": " + what;
    return false;
  };
  if (a.tag != b.tag) return bad("tag differs");
  switch (a.tag) {
    case Value::Tag::Bool: return a.b == b.b || bad("bool differs");
    case Value::Tag::Int: return a.i == b.i || bad(std::to_string(a.i) + " != " + std::to_string(b.i));
    case Value::Tag::UInt: return a.u == b.u || bad(std::to_string(a.u) + " != " + std::to_string(b.u));
    case Value::Tag::Float: return a.f == b.f || bad(std::to_string(a.f) + " != " + std::to_string(b.f));
    case Value::Tag::String: return a.s == b.s || bad("\"" + a.s + "\" != \"" + b.s + "\"");
    case Value::Tag::Enum: return (a.i == b.i && a.s == b.s) || bad("enum " + a.s + " != " + b.s);
    case Value::Tag::Struct:
      if (a.fields.size() != b.fields.size()) return bad("member count differs");
      for (size_t k = 0; k < a.fields.size(); ++k) {
        if (a.fields[k].first != b.fields[k].first) return bad("member name differs");
        if (!same(a.fields[k].second, b.fields[k].second, where, path + "." + a.fields[k].first)) return false;
      }
      return true;
    case Value::Tag::List:
      if (a.items.size() != b.items.size()) return bad("list size differs");
      for (size_t k = 0; k < a.items.size(); ++k)
        if (!same(a.items[k], b.items[k], where, path + "[" + std::to_string(k) + "]")) return false;
      return true;
  }
  return false;
}

}  // namespace pbd::idl::test
