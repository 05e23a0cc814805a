// CDR encoder of pbd::idl_introspect (the inverse of decode(): same layout as Fast CDR 1.0.26).
#include <pbd/idl/introspect.hpp>

#include <cstring>
#include <limits>

namespace pbd::idl {

namespace {

class Encoder {
public:
  explicit Encoder(bool le) : le_(le) {
    out_ = {0x00, static_cast<uint8_t>(le ? 0x01 : 0x00), 0x00, 0x00};
  }
  std::vector<uint8_t> take() { return std::move(out_); }

  void value(const Type& t0, const Value& v) {
    const Type& t = t0.resolved();
    switch (t.kind) {
      case Kind::Struct: {
        if (v.tag != Value::Tag::Struct) fail("expected a struct value for " + t.name);
        for (const auto& m : t.members) {
          const Value* f = v.find(m.name);
          path_.push_back(m.name);
          if (!f) fail("member missing");
          value(*m.type, *f);
          path_.pop_back();
        }
        return;
      }
      case Kind::String: {
        if (v.tag != Value::Tag::String) fail("expected a string");
        if (t.bound && v.s.size() > t.bound) fail("string longer than its bound " + std::to_string(t.bound));
        put(4, static_cast<uint64_t>(v.s.size() + 1));
        out_.insert(out_.end(), v.s.begin(), v.s.end());
        out_.push_back(0);
        return;
      }
      case Kind::Enum: {
        int64_t e = v.i;
        if (v.tag == Value::Tag::String || (v.tag == Value::Tag::Enum && !v.s.empty())) {
          e = -1;
          for (size_t k = 0; k < t.enumerators.size(); ++k)
            if (t.enumerators[k] == v.s) e = static_cast<int64_t>(k);
          if (e < 0) fail("`" + v.s + "` is not an enumerator of " + t.name);
        } else if (v.tag != Value::Tag::Enum && v.tag != Value::Tag::Int && v.tag != Value::Tag::UInt) {
          fail("expected an enumerator of " + t.name);
        } else if (v.tag == Value::Tag::UInt) {
          e = static_cast<int64_t>(v.u);
        }
        if (e < 0 || e > std::numeric_limits<uint32_t>::max()) fail("enum value out of range");
        put(4, static_cast<uint64_t>(e));
        return;
      }
      case Kind::Sequence: {
        if (v.tag != Value::Tag::List) fail("expected a list");
        if (t.bound && v.items.size() > t.bound) fail("sequence longer than its bound " + std::to_string(t.bound));
        put(4, v.items.size());
        items(*t.element, v);
        return;
      }
      case Kind::Array:
        if (v.tag != Value::Tag::List) fail("expected a list");
        if (v.items.size() != t.bound)
          fail("array needs " + std::to_string(t.bound) + " elements, has " + std::to_string(v.items.size()));
        items(*t.element, v);
        return;
      default:
        scalar(t.kind, v);
    }
  }

private:
  bool le_;
  std::vector<uint8_t> out_;
  std::vector<std::string> path_;

  [[noreturn]] void fail(const std::string& what) const {
    std::string p;
    for (const auto& s : path_) {
      if (!p.empty() && s[0] != '[') p += '.';
      p += s;
    }
    throw Error("CDR encode error" + (p.empty() ? std::string() : " (field `" + p + "`)") + ": " + what);
  }

  void items(const Type& el, const Value& v) {
    for (size_t k = 0; k < v.items.size(); ++k) {
      path_.push_back("[" + std::to_string(k) + "]");
      value(el, v.items[k]);
      path_.pop_back();
    }
  }

  void put(size_t size, uint64_t r) {
    size_t body = out_.size() - 4;
    size_t padn = (size - body % size) % size;
    out_.insert(out_.end(), padn, 0);
    for (size_t k = 0; k < size; ++k) {
      size_t shift = le_ ? k : size - 1 - k;
      out_.push_back(static_cast<uint8_t>(r >> (8 * shift)));
    }
  }

  void scalar(Kind k, const Value& v) {
    const size_t n = cdr_primitive_size(k);
    if (n == 0) fail(std::string("not a primitive: ") + to_string(k));
    if (k == Kind::Float32 || k == Kind::Float64) {
      double d;
      if (v.tag == Value::Tag::Float) d = v.f;
      else if (v.tag == Value::Tag::Int) d = static_cast<double>(v.i);
      else if (v.tag == Value::Tag::UInt) d = static_cast<double>(v.u);
      else fail("expected a number");
      uint64_t r = 0;
      if (k == Kind::Float32) {
        float f = static_cast<float>(d);
        uint32_t b;
        std::memcpy(&b, &f, 4);
        r = b;
      } else {
        std::memcpy(&r, &d, 8);
      }
      put(n, r);
      return;
    }
    if (k == Kind::Bool) {
      if (v.tag == Value::Tag::Bool) put(1, v.b ? 1 : 0);
      else if (v.tag == Value::Tag::Int || v.tag == Value::Tag::UInt) put(1, (v.i || v.u) ? 1 : 0);
      else fail("expected a boolean");
      return;
    }
    bool is_signed = k == Kind::Char || k == Kind::Int8 || k == Kind::Int16 || k == Kind::Int32 || k == Kind::Int64;
    if (v.tag != Value::Tag::Int && v.tag != Value::Tag::UInt && v.tag != Value::Tag::Bool)
      fail(std::string("expected an integer for ") + to_string(k));
    if (is_signed) {
      int64_t x = v.tag == Value::Tag::Int ? v.i : static_cast<int64_t>(v.tag == Value::Tag::Bool ? v.b : v.u);
      if (v.tag == Value::Tag::UInt && v.u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
        fail("integer out of range");
      if (n < 8) {
        int64_t lo = -(int64_t{1} << (8 * n - 1)), hi = (int64_t{1} << (8 * n - 1)) - 1;
        if (x < lo || x > hi) fail(std::to_string(x) + " out of range for " + to_string(k));
      }
      put(n, static_cast<uint64_t>(x));
    } else {
      if (v.tag == Value::Tag::Int && v.i < 0) fail("negative value for " + std::string(to_string(k)));
      uint64_t x = v.tag == Value::Tag::UInt ? v.u : static_cast<uint64_t>(v.tag == Value::Tag::Bool ? v.b : v.i);
      if (n < 8 && x > ((uint64_t{1} << (8 * n)) - 1)) fail(std::to_string(x) + " out of range for " + to_string(k));
      put(n, x);
    }
  }
};

}  // namespace

std::vector<uint8_t> encode(const Type& type, const Value& value, bool little_endian) {
  Encoder e(little_endian);
  e.value(type, value);
  return e.take();
}

Value default_value(const Type& t0) {
  const Type& t = t0.resolved();
  Value v;
  v.type = &t;
  switch (t.kind) {
    case Kind::Struct:
      v.tag = Value::Tag::Struct;
      for (const auto& m : t.members) v.fields.emplace_back(m.name, default_value(*m.type));
      break;
    case Kind::String: v.tag = Value::Tag::String; break;
    case Kind::Enum:
      v.tag = Value::Tag::Enum;
      v.s = t.enumerators.empty() ? "" : t.enumerators[0];
      break;
    case Kind::Sequence: v.tag = Value::Tag::List; break;
    case Kind::Array:
      v.tag = Value::Tag::List;
      v.count = t.bound;
      v.items.assign(t.bound, default_value(*t.element));
      break;
    case Kind::Bool: v.tag = Value::Tag::Bool; break;
    case Kind::Float32: case Kind::Float64: v.tag = Value::Tag::Float; break;
    case Kind::Char: case Kind::Int8: case Kind::Int16: case Kind::Int32: case Kind::Int64: v.tag = Value::Tag::Int; break;
    default: v.tag = Value::Tag::UInt; break;
  }
  return v;
}

}  // namespace pbd::idl
