// pbd::idl_introspect — a DDS-free reader of our topic IDL and of the CDR payloads written with it.
//
//   pbd::idl::TypeLibrary lib;
//   lib.parse_file("idl/Robot.idl");                   // or lib.parse_string(mcap_schema_text, "robot/state");
//   const pbd::idl::Type& t = lib.at("pbd::msg::RobotState");
//   pbd::idl::Value v = pbd::idl::decode(t, bytes.data(), bytes.size());   // bytes incl. 4-byte encapsulation
//   double x = v["tcp_pose"]["position"]["x"].as_double();
//   std::cout << pbd::idl::to_text(v);                 // YAML-like, one field per line
//
// IDL subset: modules, structs (with @key / @appendable / @final members and annotations), enums, typedefs,
// sequence<T[,N]>, string[<N>], multi-dimensional arrays, every integer/float/char/boolean/octet type,
// consts (integer, float, string, boolean expressions), `//` and `/* */` comments, #include "file" (each
// file once; #ifndef/#define/#endif/#pragma lines are ignored). Rejected with a file:line error because
// Fast CDR 1.0 does not write them portably or the contract does not use them: unions, wchar/wstring,
// long double, @mutable, @optional, maps, bitsets, interfaces.
//
// CDR: the 4-byte encapsulation header (0x00 0x00 big-endian CDR, 0x00 0x01 little-endian CDR; the
// PL_CDR/XCDR2 ids are rejected), then XCDR1 / plain CDR as Fast CDR 1.0.26 writes it: primitives aligned
// to their size (8 at most) relative to the first byte after the header, enums as uint32, booleans and
// chars as 1 byte, strings as uint32 length (including the NUL) + bytes + NUL, sequences as uint32 count +
// elements, arrays as elements only, structs (final or appendable) as their members in order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pbd::idl {

/// Every error of this library: parse errors start with "FILE:LINE: ", decode errors name the byte offset
/// and the field path ("truncated payload at byte 36 (field `tcp_pose.position.x`, float64): ...").
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

enum class Kind {
  Bool, Octet, Char, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64,  // primitives
  String,    ///< string or string<N>
  Enum,      ///< enum (serialized as uint32)
  Struct,    ///< struct
  Sequence,  ///< sequence<T> or sequence<T, N>
  Array,     ///< T name[N]...: one Array per dimension, outermost first
  Alias      ///< typedef
};

/// Bytes of a primitive or enum on the wire (XCDR1, also its alignment); 0 for every other kind.
size_t cdr_primitive_size(Kind k);
const char* to_string(Kind k);   ///< "int32", "float64", "string", "struct", ...
bool is_primitive(Kind k);       ///< Bool .. Float64

struct Type;

/// One member of a struct.
struct Member {
  std::string name;           ///< member name
  const Type* type = nullptr; ///< member type (owned by the TypeLibrary)
  bool key = false;           ///< annotated @key
  std::string comment;        ///< the `//` comment on the member's line (trimmed), or empty
  int line = 0;               ///< line in `Type::file`
};

/// One IDL type. Named types (struct, enum, alias) have a fully qualified name; anonymous ones
/// (sequence, array, bounded string) are named by their spelling ("sequence<double>").
struct Type {
  Kind kind = Kind::Int32;              ///< what it is
  std::string name;                     ///< "pbd::msg::RobotState", "float64", "sequence<double, 10>"
  std::string file;                     ///< defining file (named types), empty for built-ins
  int line = 0;                         ///< defining line (named types)
  uint32_t bound = 0;                   ///< String/Sequence: maximum length (0 unbounded); Array: element count
  const Type* element = nullptr;        ///< Sequence/Array: element type; Alias: aliased type
  std::vector<Member> members;          ///< Struct: members in declaration (= wire) order
  std::vector<std::string> enumerators; ///< Enum: names, value = index
  std::string extensibility = "final";  ///< Struct: "final" or "appendable" (identical on the XCDR1 wire)

  const Type& resolved() const;         ///< follows Alias chains
  bool keyed() const;                   ///< Struct with at least one @key member of its own
  const Member* find_member(const std::string& n) const;
};

/// A constant (`const unsigned short X_SCHEMA_VERSION = 1;`).
struct Constant {
  std::string name;           ///< fully qualified
  const Type* type = nullptr; ///< declared type
  bool is_string = false;     ///< string constant (text in `text`)
  bool is_float = false;      ///< floating-point constant (value in `f`)
  int64_t i = 0;              ///< integer and boolean value
  double f = 0.0;             ///< floating value
  std::string text;           ///< string value
  std::string file;           ///< defining file
  int line = 0;               ///< defining line
};

/// The types of one or more IDL files. Owns every Type; pointers stay valid while it lives.
class TypeLibrary {
public:
  TypeLibrary();
  ~TypeLibrary();
  TypeLibrary(TypeLibrary&&) noexcept;
  TypeLibrary& operator=(TypeLibrary&&) noexcept;
  TypeLibrary(const TypeLibrary&) = delete;
  TypeLibrary& operator=(const TypeLibrary&) = delete;

  /// Directories searched (after the including file's directory) for #include "x.idl".
  std::vector<std::string> include_dirs;

  /// Parses a file (and what it includes; a file already parsed is skipped). Throws Error "FILE:LINE: ...".
  void parse_file(const std::string& path);
  /// Parses IDL text (e.g. an MCAP omgidl schema); `origin` names it in errors. #include is resolved
  /// against include_dirs (and the current directory).
  void parse_string(const std::string& text, const std::string& origin = "<string>");

  /// A type by fully qualified name ("pbd::msg::RobotState"; "pbd/msg/RobotState" and a leading "::" also
  /// work) or, if unique, by its unqualified name ("RobotState"). nullptr if unknown.
  const Type* find(const std::string& name) const;
  /// As find(), but throws Error "unknown type `X` (known: ...)".
  const Type& at(const std::string& name) const;
  const Constant* find_constant(const std::string& name) const;

  std::vector<std::string> struct_names() const;  ///< fully qualified, in definition order
  std::vector<std::string> files() const;         ///< files parsed, in order

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

/// A decoded value (a generic tree). Structs keep their members in order.
struct Value {
  enum class Tag { Bool, Int, UInt, Float, String, Enum, Struct, List };
  Tag tag = Tag::Int;
  const Type* type = nullptr;         ///< the (resolved) IDL type it was decoded as
  bool b = false;                     ///< Bool
  int64_t i = 0;                      ///< Int (signed types, char), Enum (numeric value)
  uint64_t u = 0;                     ///< UInt (unsigned types, octet)
  double f = 0.0;                     ///< Float
  std::string s;                      ///< String text, Enum enumerator name (empty if out of range)
  std::vector<std::pair<std::string, Value>> fields;  ///< Struct members in order
  std::vector<Value> items;           ///< List (sequence or array) elements (at most DecodeOptions::keep_items)
  uint64_t count = 0;                 ///< List: true element count on the wire (>= items.size())

  /// Struct member by name; throws Error if this is not a struct or has no such member.
  const Value& operator[](const std::string& member) const;
  /// List element; throws Error if not a list or out of range.
  const Value& operator[](size_t index) const;
  const Value* find(const std::string& member) const;   ///< nullptr if absent
  size_t size() const { return tag == Tag::List ? items.size() : fields.size(); }

  double as_double() const;           ///< any numeric (Bool, Int, UInt, Float, Enum) as double
  int64_t as_int() const;             ///< any integer-like value (throws for Float, String, ...)
  uint64_t as_uint() const;           ///< any integer-like value >= 0
  const std::string& as_string() const;  ///< String or Enum name
};

/// Decoding limits (a corrupt or hostile payload never makes the decoder allocate unboundedly).
struct DecodeOptions {
  bool require_all_bytes = false;     ///< error if bytes remain after the value (padding up to 3 bytes excepted)
  size_t keep_items = SIZE_MAX;       ///< lists keep at most this many elements in Value::items (the rest are
                                      ///< checked and skipped; Value::count has the true length)
};

/// Decodes a serialized sample: 4-byte encapsulation header, then CDR. Throws Error on truncation, a
/// sequence/string length beyond the payload or bound, a missing string terminator, a bad header.
Value decode(const Type& type, const uint8_t* data, size_t size, const DecodeOptions& opt = {});
Value decode(const Type& type, const std::vector<uint8_t>& bytes, const DecodeOptions& opt = {});

/// Decodes CDR without encapsulation header (body only) with the given byte order.
Value decode_body(const Type& type, const uint8_t* data, size_t size, bool little_endian,
                  const DecodeOptions& opt = {});

/// A value of `type` with every field zero / empty / the first enumerator (arrays have their full size).
Value default_value(const Type& type);

/// Serializes a value tree (as decode() produces, or built by hand from default_value()) to a payload with
/// the 4-byte encapsulation header, exactly as Fast CDR 1.0.26 writes it. Struct members are matched by
/// name (all must be present); Value::count is ignored (items.size() is written). Throws Error naming the
/// field path on a mismatch (wrong kind, array size, sequence or string bound, out-of-range integer).
std::vector<uint8_t> encode(const Type& type, const Value& value, bool little_endian = true);

/// Text rendering.
struct TextOptions {
  size_t max_items = 16;      ///< list elements shown before "... (N more)"; 0 = all
  int indent = 2;             ///< spaces per nesting level
  bool comments = false;      ///< append the member's IDL comment ("  # [m]") to scalar lines
};

/// YAML-like text, one field per line; lists of scalars inline `[1, 2, 3]`, abbreviated
/// `[1, 2, ... (98 more, 100 total)]`; lists of structs as `- ` blocks; strings quoted; enums by name.
std::string to_text(const Value& v, const TextOptions& opt = {});
/// decode() then to_text().
std::string decode_to_text(const Type& type, const uint8_t* data, size_t size, const TextOptions& opt = {});

/// Scalar rendering used by to_text (shortest round-trip doubles, .nan/.inf, quoted strings).
std::string scalar_text(const Value& v);

}  // namespace pbd::idl
