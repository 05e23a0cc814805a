// CDR (XCDR1, as Fast CDR 1.0.26 writes it) decoder and text rendering of pbd::idl_introspect.
#include <pbd/idl/introspect.hpp>

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

namespace pbd::idl {

// ---- Value accessors ------------------------------------------------------------------------------

const Value& Value::operator[](const std::string& member) const {
  if (tag != Tag::Struct) throw Error("value is not a struct (looking up member `" + member + "`)");
  for (const auto& fld : fields)
    if (fld.first == member) return fld.second;
  throw Error("struct `" + (type ? type->name : std::string("?")) + "` has no member `" + member + "`");
}

const Value& Value::operator[](size_t index) const {
  if (tag != Tag::List) throw Error("value is not a list (index " + std::to_string(index) + ")");
  if (index >= items.size())
    throw Error("index " + std::to_string(index) + " out of range (" + std::to_string(items.size()) + " items kept, " +
                std::to_string(count) + " on the wire)");
  return items[index];
}

const Value* Value::find(const std::string& member) const {
  if (tag != Tag::Struct) return nullptr;
  for (const auto& fld : fields)
    if (fld.first == member) return &fld.second;
  return nullptr;
}

double Value::as_double() const {
  switch (tag) {
    case Tag::Bool: return b ? 1.0 : 0.0;
    case Tag::Int: case Tag::Enum: return static_cast<double>(i);
    case Tag::UInt: return static_cast<double>(u);
    case Tag::Float: return f;
    default: throw Error("value is not a number");
  }
}

int64_t Value::as_int() const {
  switch (tag) {
    case Tag::Bool: return b ? 1 : 0;
    case Tag::Int: case Tag::Enum: return i;
    case Tag::UInt:
      if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) throw Error("value does not fit int64");
      return static_cast<int64_t>(u);
    default: throw Error("value is not an integer");
  }
}

uint64_t Value::as_uint() const {
  switch (tag) {
    case Tag::Bool: return b ? 1 : 0;
    case Tag::UInt: return u;
    case Tag::Int: case Tag::Enum:
      if (i < 0) throw Error("value is negative");
      return static_cast<uint64_t>(i);
    default: throw Error("value is not an integer");
  }
}

const std::string& Value::as_string() const {
  if (tag != Tag::String && tag != Tag::Enum) throw Error("value is not a string");
  return s;
}

// ---- decoder ------------------------------------------------------------------------------------

size_t cdr_primitive_size(Kind k) {
  switch (k) {
    case Kind::Bool: case Kind::Octet: case Kind::Char: case Kind::Int8: case Kind::UInt8: return 1;
    case Kind::Int16: case Kind::UInt16: return 2;
    case Kind::Int32: case Kind::UInt32: case Kind::Float32: case Kind::Enum: return 4;
    case Kind::Int64: case Kind::UInt64: case Kind::Float64: return 8;
    default: return 0;
  }
}

namespace {

// Smallest number of bytes a value of t can take on the wire (ignoring alignment): bounds allocation.
uint64_t min_wire_size(const Type& t0, int depth = 0) {
  const Type& t = t0.resolved();
  if (depth > 64) return 0;
  switch (t.kind) {
    case Kind::String: case Kind::Sequence: return 4;
    case Kind::Array: return static_cast<uint64_t>(t.bound) * min_wire_size(*t.element, depth + 1);
    case Kind::Struct: {
      uint64_t s = 0;
      for (const auto& m : t.members) s += min_wire_size(*m.type, depth + 1);
      return s;
    }
    default: return cdr_primitive_size(t.kind);
  }
}

class Reader {
public:
  Reader(const uint8_t* data, size_t size, size_t origin_offset, bool le, const DecodeOptions& opt)
      : d_(data), n_(size), origin_(origin_offset), le_(le), opt_(opt) {}

  Value value(const Type& t0) {
    const Type& t = t0.resolved();
    Value v;
    v.type = &t;
    switch (t.kind) {
      case Kind::Struct:
        v.tag = Value::Tag::Struct;
        v.fields.reserve(t.members.size());
        for (const auto& m : t.members) {
          path_.push_back(m.name);
          v.fields.emplace_back(m.name, value(*m.type));
          path_.pop_back();
        }
        return v;
      case Kind::String: {
        uint32_t len = u32("string length");
        if (len == 0) {  // tolerated: some writers send 0 for an empty string
          v.tag = Value::Tag::String;
          return v;
        }
        need(len, "string of " + std::to_string(len) + " bytes");
        const char* p = reinterpret_cast<const char*>(d_ + pos_);
        if (p[len - 1] != '\0') fail("string of " + std::to_string(len) + " bytes is not NUL-terminated", pos_);
        if (t.bound && len - 1 > t.bound)
          fail("string of " + std::to_string(len - 1) + " characters exceeds its bound " + std::to_string(t.bound), pos_);
        v.tag = Value::Tag::String;
        v.s.assign(p, len - 1);
        pos_ += len;
        return v;
      }
      case Kind::Enum: {
        size_t at = pos_;
        uint32_t e = u32("enum");
        (void)at;
        v.tag = Value::Tag::Enum;
        v.i = e;
        if (e < t.enumerators.size()) v.s = t.enumerators[e];
        return v;
      }
      case Kind::Sequence: {
        size_t at = pos_;
        uint32_t cnt = u32("sequence length");
        if (t.bound && cnt > t.bound)
          fail("sequence length " + std::to_string(cnt) + " exceeds its bound " + std::to_string(t.bound), at);
        return list(v, *t.element, cnt, at);
      }
      case Kind::Array:
        return list(v, *t.element, t.bound, pos_);
      case Kind::Alias:
        break;  // resolved() never returns an alias
      default:
        return scalar(v, t.kind);
    }
    fail("unresolved alias", pos_);
  }

  size_t pos() const { return pos_; }

  [[noreturn]] void fail(const std::string& what, size_t at) const {
    std::string p;
    for (const auto& s : path_) {
      if (!p.empty() && s[0] != '[') p += '.';
      p += s;
    }
    throw Error("CDR decode error at byte " + std::to_string(at + origin_) + (p.empty() ? "" : " (field `" + p + "`)") +
                ": " + what + " (payload " + std::to_string(n_ + origin_) + " bytes)");
  }

private:
  const uint8_t* d_;
  size_t n_;
  size_t origin_;  // bytes before d_ in the payload (the encapsulation header), for offsets in messages
  bool le_;
  const DecodeOptions& opt_;
  size_t pos_ = 0;
  std::vector<std::string> path_;

  void align(size_t a) {
    size_t p = (pos_ + a - 1) & ~(a - 1);
    if (p > n_) fail("truncated payload (alignment padding)", pos_);
    pos_ = p;
  }
  void need(uint64_t bytes, const std::string& what) {
    if (bytes > n_ - pos_) fail("truncated payload: " + what + " needs " + std::to_string(bytes) + " bytes, " +
                                    std::to_string(n_ - pos_) + " left",
                                pos_);
  }
  uint64_t raw(size_t size, const char* what) {
    align(size);
    need(size, what);
    uint64_t r = 0;
    if (le_) {
      for (size_t k = size; k-- > 0;) r = (r << 8) | d_[pos_ + k];
    } else {
      for (size_t k = 0; k < size; ++k) r = (r << 8) | d_[pos_ + k];
    }
    pos_ += size;
    return r;
  }
  uint32_t u32(const char* what) { return static_cast<uint32_t>(raw(4, what)); }

  Value& scalar(Value& v, Kind k) {
    uint64_t r = raw(cdr_primitive_size(k), to_string(k));
    switch (k) {
      case Kind::Bool: v.tag = Value::Tag::Bool; v.b = r != 0; break;
      case Kind::Octet: case Kind::UInt8: case Kind::UInt16: case Kind::UInt32: case Kind::UInt64:
        v.tag = Value::Tag::UInt;
        v.u = r;
        break;
      case Kind::Char: case Kind::Int8: v.tag = Value::Tag::Int; v.i = static_cast<int8_t>(r); break;
      case Kind::Int16: v.tag = Value::Tag::Int; v.i = static_cast<int16_t>(r); break;
      case Kind::Int32: v.tag = Value::Tag::Int; v.i = static_cast<int32_t>(r); break;
      case Kind::Int64: v.tag = Value::Tag::Int; v.i = static_cast<int64_t>(r); break;
      case Kind::Float32: {
        uint32_t b32 = static_cast<uint32_t>(r);
        float fl;
        std::memcpy(&fl, &b32, 4);
        v.tag = Value::Tag::Float;
        v.f = fl;
        break;
      }
      case Kind::Float64: {
        double db;
        std::memcpy(&db, &r, 8);
        v.tag = Value::Tag::Float;
        v.f = db;
        break;
      }
      default: fail("not a primitive", pos_);
    }
    return v;
  }

  Value& list(Value& v, const Type& el0, uint64_t cnt, size_t at) {
    const Type& el = el0.resolved();
    v.tag = Value::Tag::List;
    v.count = cnt;
    size_t ps = cdr_primitive_size(el.kind);
    bool prim = is_primitive(el.kind) || el.kind == Kind::Enum;
    if (cnt == 0) return v;
    // never allocate for more elements than the remaining bytes can hold
    if (prim) {
      align(ps);
      if (cnt > (n_ - pos_) / ps)
        fail("truncated payload: " + std::to_string(cnt) + " elements of " + el.name + " need " +
                 std::to_string(cnt * ps) + " bytes, " + std::to_string(n_ - pos_) + " left",
             at);
    } else {
      uint64_t m = min_wire_size(el);
      if (m > 0 && cnt > (n_ - pos_) / m)
        fail("truncated payload: " + std::to_string(cnt) + " elements of " + el.name + " cannot fit in the " +
                 std::to_string(n_ - pos_) + " bytes left",
             at);
      if (m == 0 && cnt > (1u << 24)) fail("implausible element count " + std::to_string(cnt), at);
    }
    uint64_t keep = std::min<uint64_t>(cnt, opt_.keep_items);
    v.items.reserve(static_cast<size_t>(keep));
    for (uint64_t k = 0; k < cnt; ++k) {
      if (prim && k >= keep) {  // skip the rest in one step
        pos_ += static_cast<size_t>((cnt - k) * ps);
        break;
      }
      path_.push_back("[" + std::to_string(k) + "]");
      Value e = value(el);
      path_.pop_back();
      if (k < keep) v.items.push_back(std::move(e));
    }
    return v;
  }
};

}  // namespace

Value decode_body(const Type& type, const uint8_t* data, size_t size, bool little_endian, const DecodeOptions& opt) {
  Reader r(data, size, 0, little_endian, opt);
  Value v = r.value(type);
  if (opt.require_all_bytes && size - r.pos() > 3)
    r.fail(std::to_string(size - r.pos()) + " bytes left after the value", r.pos());
  return v;
}

Value decode(const Type& type, const uint8_t* data, size_t size, const DecodeOptions& opt) {
  if (size < 4 || data == nullptr)
    throw Error("CDR decode error at byte 0: payload of " + std::to_string(size) +
                " bytes is shorter than the 4-byte encapsulation header");
  if (data[0] != 0 || data[1] > 1) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "0x%02x 0x%02x", data[0], data[1]);
    throw Error(std::string("CDR decode error at byte 0: unsupported encapsulation ") + buf +
                " (expected 0x00 0x00 CDR_BE or 0x00 0x01 CDR_LE; PL_CDR/XCDR2 are not supported)");
  }
  Reader r(data + 4, size - 4, 4, data[1] == 1, opt);
  Value v = r.value(type);
  if (opt.require_all_bytes && size - 4 - r.pos() > 3)
    r.fail(std::to_string(size - 4 - r.pos()) + " bytes left after the value", r.pos());
  return v;
}

Value decode(const Type& type, const std::vector<uint8_t>& bytes, const DecodeOptions& opt) {
  return decode(type, bytes.data(), bytes.size(), opt);
}

// ---- text ---------------------------------------------------------------------------------------

namespace {

std::string quote(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      case '\r': o += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char b[8];
          std::snprintf(b, sizeof b, "\\x%02x", c);
          o += b;
        } else {
          o += static_cast<char>(c);
        }
    }
  }
  return o + "\"";
}

std::string fmt_double(double d, bool single) {
  if (std::isnan(d)) return ".nan";
  if (std::isinf(d)) return d > 0 ? ".inf" : "-.inf";
  char buf[64];
  std::to_chars_result r = single ? std::to_chars(buf, buf + sizeof buf, static_cast<float>(d))
                                  : std::to_chars(buf, buf + sizeof buf, d);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // keep it visibly a float
  return s;
}

bool is_scalar(const Value& v) { return v.tag != Value::Tag::Struct && v.tag != Value::Tag::List; }

bool all_scalar(const Value& v) {
  for (const auto& e : v.items)
    if (!is_scalar(e)) return false;
  return true;
}

struct Writer {
  const TextOptions& opt;
  std::string out;

  std::string pad(int level) const { return std::string(static_cast<size_t>(level * opt.indent), ' '); }

  size_t shown(const Value& v) const {
    size_t n = v.items.size();
    return opt.max_items ? std::min(n, opt.max_items) : n;
  }
  std::string more(const Value& v, size_t shown_n) const {
    if (v.count <= shown_n) return "";
    return "... (" + std::to_string(v.count - shown_n) + " more, " + std::to_string(v.count) + " total)";
  }

  std::string inline_list(const Value& v) const {
    std::string s = "[";
    size_t n = shown(v);
    for (size_t k = 0; k < n; ++k) {
      if (k) s += ", ";
      s += inline_value(v.items[k]);
    }
    std::string m = more(v, n);
    if (!m.empty()) s += (n ? ", " : "") + m;
    return s + "]";
  }
  std::string inline_value(const Value& v) const {
    if (v.tag == Value::Tag::List) return inline_list(v);
    return scalar_text(v);
  }

  static std::string comment_of(const Type* owner, const std::string& member) {
    if (!owner) return "";
    const Member* m = owner->find_member(member);
    return m ? m->comment : "";
  }

  // Writes the fields of a struct; the first line gets `first_prefix` instead of the indentation.
  void fields(const Value& v, int level, const std::string& first_prefix) {
    bool first = true;
    if (v.fields.empty()) {
      out += first_prefix.empty() ? pad(level) + "{}\n" : first_prefix + "{}\n";
      return;
    }
    for (const auto& [name, f] : v.fields) {
      std::string lead = first && !first_prefix.empty() ? first_prefix : pad(level);
      first = false;
      field(lead, name, f, level, comment_of(v.type, name));
    }
  }

  void field(const std::string& lead, const std::string& name, const Value& f, int level, const std::string& comment) {
    std::string c = opt.comments && !comment.empty() ? "  # " + comment : "";
    if (is_scalar(f)) {
      out += lead + name + ": " + scalar_text(f) + c + "\n";
    } else if (f.tag == Value::Tag::List && (f.count == 0 || all_scalar(f) || nested_scalar_lists(f))) {
      out += lead + name + ": " + inline_list(f) + c + "\n";
    } else if (f.tag == Value::Tag::List) {
      out += lead + name + ":" + c + "\n";
      items(f, level + 1);
    } else {
      out += lead + name + ":" + c + "\n";
      fields(f, level + 1, "");
    }
  }

  static bool nested_scalar_lists(const Value& v) {  // short matrices like double m[3][3]
    for (const auto& e : v.items) {
      if (e.tag != Value::Tag::List || !all_scalar(e) || e.items.size() > 16) return false;
    }
    return v.items.size() <= 16;
  }

  void items(const Value& v, int level) {
    size_t n = shown(v);
    for (size_t k = 0; k < n; ++k) {
      const Value& e = v.items[k];
      if (e.tag == Value::Tag::Struct) {
        fields(e, level + 1, pad(level) + "- ");
      } else if (e.tag == Value::Tag::List && !(all_scalar(e) || e.count == 0)) {
        out += pad(level) + "-\n";
        items(e, level + 1);
      } else {
        out += pad(level) + "- " + inline_value(e) + "\n";
      }
    }
    std::string m = more(v, n);
    if (!m.empty()) out += pad(level) + "- " + m + "\n";
  }
};

}  // namespace

std::string scalar_text(const Value& v) {
  switch (v.tag) {
    case Value::Tag::Bool: return v.b ? "true" : "false";
    case Value::Tag::Int:
      if (v.type && v.type->kind == Kind::Char) {
        if (v.i >= 0x20 && v.i < 0x7f) return std::string("'") + static_cast<char>(v.i) + "'";
        return std::to_string(v.i);
      }
      return std::to_string(v.i);
    case Value::Tag::UInt: return std::to_string(v.u);
    case Value::Tag::Float: return fmt_double(v.f, v.type && v.type->kind == Kind::Float32);
    case Value::Tag::String: return quote(v.s);
    case Value::Tag::Enum: return v.s.empty() ? std::to_string(v.i) + " (invalid enumerator)" : v.s;
    case Value::Tag::List: return "[list of " + std::to_string(v.count) + "]";
    case Value::Tag::Struct: return "{struct}";
  }
  return "?";
}

std::string to_text(const Value& v, const TextOptions& opt) {
  Writer w{opt, {}};
  if (v.tag == Value::Tag::Struct) {
    w.fields(v, 0, "");
  } else if (v.tag == Value::Tag::List) {
    w.items(v, 0);
  } else {
    w.out = scalar_text(v) + "\n";
  }
  return w.out;
}

std::string decode_to_text(const Type& type, const uint8_t* data, size_t size, const TextOptions& opt) {
  DecodeOptions d;
  if (opt.max_items) d.keep_items = opt.max_items;
  return to_text(decode(type, data, size, d), opt);
}

}  // namespace pbd::idl
