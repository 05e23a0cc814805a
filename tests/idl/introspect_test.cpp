// pbd::idl_introspect alone: the IDL subset, error messages with file:line, CDR layout details.
#include "test_fill.hpp"

#include <pbd/idl/introspect.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace {

using pbd::idl::Error;
using pbd::idl::Kind;
using pbd::idl::TypeLibrary;
using pbd::idl::Value;

std::string parse_error(const std::string& text, const std::string& origin = "t.idl") {
  TypeLibrary lib;
  try {
    lib.parse_string(text, origin);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kSubset = R"(
// a comment
/* a block
   comment */
module a {
  const long N = 2 * 3 + 1;          // 7
  const unsigned short V = 0x10;
  const string NAME = "x";
  const double HALF = 1.0 / 2;
  enum Color { RED, GREEN, BLUE };
  typedef sequence<long, N> Bounded;
  typedef double M33[3][3];
  module b {
    @appendable
    struct Inner {
      @key string<8> id;             // identifier
      Color c;
    };
  };
  struct Outer {
    unsigned short schema_version;   // version
    b::Inner inner;                  // nested
    ::a::b::Inner inners[2];
    sequence<b::Inner> many;
    Bounded bounded;
    M33 m;
    sequence<sequence<float> > nested;
    boolean f1; char f2; octet f3; short f4; unsigned short f5; long f6; unsigned long f7;
    long long f8; unsigned long long f9; float f10; double f11; int8 f12; uint8 f13; int64 f14;
    @key long k1, k2;
  };
};
)";

TEST(IdlParser, ParsesTheSubset) {
  TypeLibrary lib;
  lib.parse_string(kSubset, "subset.idl");
  const auto& o = lib.at("a::Outer");
  EXPECT_EQ(o.kind, Kind::Struct);
  EXPECT_EQ(o.line, 20);
  EXPECT_EQ(o.file, "subset.idl");
  ASSERT_EQ(o.members.size(), 23u);
  EXPECT_EQ(o.members[0].comment, "version");
  EXPECT_EQ(o.members[1].type->name, "a::b::Inner");
  EXPECT_EQ(o.members[2].type->kind, Kind::Array);
  EXPECT_EQ(o.members[2].type->bound, 2u);
  EXPECT_EQ(o.members[4].type->kind, Kind::Alias);
  EXPECT_EQ(o.members[4].type->resolved().bound, 7u);
  const auto& m = o.members[5].type->resolved();
  EXPECT_EQ(m.kind, Kind::Array);
  EXPECT_EQ(m.bound, 3u);
  EXPECT_EQ(m.element->bound, 3u);
  EXPECT_EQ(o.members[6].type->resolved().element->kind, Kind::Sequence);
  EXPECT_TRUE(o.members[21].key);
  EXPECT_TRUE(o.members[22].key);
  EXPECT_EQ(o.members[22].name, "k2");
  EXPECT_TRUE(o.keyed());
  const auto& in = lib.at("a::b::Inner");
  EXPECT_EQ(in.extensibility, "appendable");
  EXPECT_EQ(in.members[0].type->bound, 8u);
  EXPECT_EQ(in.members[0].comment, "identifier");
  EXPECT_EQ(lib.at("a::Color").enumerators.size(), 3u);
  EXPECT_EQ(lib.find_constant("a::N")->i, 7);
  EXPECT_EQ(lib.find_constant("a::V")->i, 16);
  EXPECT_EQ(lib.find_constant("a::NAME")->text, "x");
  EXPECT_EQ(lib.find_constant("a::HALF")->f, 0.5);
  EXPECT_EQ(lib.find("Outer"), &o);           // unqualified, unique
  EXPECT_EQ(lib.find("a/Outer"), &o);         // ROS-style separators
  EXPECT_EQ(lib.find("::a::Outer"), &o);
  EXPECT_EQ(lib.find("a::Missing"), nullptr);
  EXPECT_EQ(lib.struct_names(), (std::vector<std::string>{"a::b::Inner", "a::Outer"}));
  // parsing the same text again (two schemas sharing a file) is accepted
  lib.parse_string(kSubset, "again.idl");
  EXPECT_EQ(&lib.at("a::Outer"), &o);
}

TEST(IdlParser, SubsetRoundTripsThroughEncodeDecode) {
  TypeLibrary lib;
  lib.parse_string(kSubset, "subset.idl");
  const auto& o = lib.at("a::Outer");
  uint64_t seed = 5;
  Value v = pbd::idl::test::fill(o, seed);
  for (bool le : {true, false}) {
    auto bytes = pbd::idl::encode(o, v, le);
    Value back = pbd::idl::decode(o, bytes, {true});
    std::string where;
    EXPECT_TRUE(pbd::idl::test::same(v, back, where)) << where;
  }
  std::string text = pbd::idl::to_text(pbd::idl::decode(o, pbd::idl::encode(o, v)));
  EXPECT_NE(text.find("inner:\n  id: \""), std::string::npos) << text;
  EXPECT_NE(text.find("inners:\n  - id: "), std::string::npos) << text;
  EXPECT_NE(text.find("m: [["), std::string::npos) << text;
}

TEST(IdlParser, ErrorsNameFileAndLine) {
  EXPECT_EQ(parse_error("module m {\n  struct S {\n    long a\n  };\n};\n"),
            "t.idl:4: expected `;` after member `a`, found `}`");
  EXPECT_EQ(parse_error("module m {\n struct S { Unknown u; };\n};\n"), "t.idl:2: unknown type `Unknown`");
  EXPECT_EQ(parse_error("module m {\n\n struct S { wchar c; };\n};\n"),
            "t.idl:3: `wchar` is not supported (Fast CDR 1.0 writes wide characters non-portably)");
  EXPECT_EQ(parse_error("module m {\n struct S { long double d; };\n};\n"),
            "t.idl:2: `long double` is not supported (Fast CDR 1.0 writes it non-portably)");
  EXPECT_EQ(parse_error("module m { union U switch (long) { case 1: long a; }; };"),
            "t.idl:1: `union` is not supported by the pbd IDL subset");
  EXPECT_EQ(parse_error("module m {\n @mutable struct S { long a; };\n};"),
            "t.idl:2: @mutable is not supported (Fast CDR 1.0 / fastddsgen 2.3 do not handle it)");
  EXPECT_EQ(parse_error("module m {\n struct S { long a; long a; };\n};"), "t.idl:2: duplicate member `a` in struct `S`");
  EXPECT_EQ(parse_error("module m {\n struct S { long a; };\n struct S { short a; };\n};"),
            "t.idl:3: `m::S` is already defined differently at t.idl:2");
  EXPECT_EQ(parse_error("module m {\n struct S { long a[0]; };\n};"), "t.idl:2: array size must be a positive integer");
  EXPECT_EQ(parse_error("module m {\n const long X = Y;\n};"), "t.idl:2: unknown constant `Y`");
  EXPECT_EQ(parse_error("module m {\n struct S { long a; };\n"), "t.idl:3: module `m` is not closed (missing `}`)");
  EXPECT_EQ(parse_error("#if 0\n"), "t.idl:1: unsupported preprocessor directive `#if`");
  EXPECT_EQ(parse_error("/* open"), "t.idl:1: unterminated /* comment");
  EXPECT_EQ(parse_error("module m { struct S { string s; }; };\nmodule m { const string S = 3; };"),
            "t.idl:2: constant `S`: expected a string value");
}

TEST(IdlParser, IncludesResolveOnceAndErrorsNameTheIncludedFile) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("pbd_idl_test_" + std::to_string(::getpid()));
  fs::create_directories(dir / "sub");
  auto write = [&](const fs::path& p, const std::string& text) { std::ofstream(p) << text; };
  write(dir / "Base.idl", "#ifndef BASE\n#define BASE\nmodule m { struct V { double x; }; };\n#endif\n");
  write(dir / "sub" / "Mid.idl", "#include \"Base.idl\"\nmodule m { struct W { V v; }; };\n");
  write(dir / "Top.idl", "#include \"Base.idl\"\n#include \"sub/Mid.idl\"\nmodule m { struct T { W w; V v; }; };\n");
  write(dir / "Bad.idl", "module m {\n  struct B {\n    V v;\n    Nope n;\n  };\n};\n");
  write(dir / "UsesBad.idl", "#include \"Base.idl\"\n#include \"Bad.idl\"\n");
  write(dir / "Missing.idl", "\n\n#include \"Gone.idl\"\n");
  TypeLibrary lib;
  lib.include_dirs.push_back(dir.string());  // sub/Mid.idl finds Base.idl through the include path
  lib.parse_file((dir / "Top.idl").string());
  EXPECT_EQ(lib.files().size(), 3u);
  EXPECT_EQ(lib.at("m::T").members[0].type->name, "m::W");
  try {
    TypeLibrary l2;
    l2.parse_file((dir / "UsesBad.idl").string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "Bad.idl").string() + ":4: unknown type `Nope`");
  }
  try {
    TypeLibrary l3;
    l3.parse_file((dir / "Missing.idl").string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "Missing.idl").string() + ":3: #include \"Gone.idl\": file not found");
  }
  EXPECT_THROW(TypeLibrary().parse_file((dir / "None.idl").string()), Error);
  fs::remove_all(dir);
}

TEST(CdrDecode, AlignmentMatchesXcdr1) {
  TypeLibrary lib;
  lib.parse_string("module m { struct S { octet a; double b; short c; long d; string s; long long e; }; };");
  const auto& t = lib.at("m::S");
  // LE: header, a@0, pad to 8, b@8, c@16, pad, d@20, s len@24 ("hi\0") chars@28..30, pad to 32, e@32
  std::vector<uint8_t> bytes = {0, 1, 0, 0,
                                0xAB, 0, 0, 0, 0, 0, 0, 0,
                                0, 0, 0, 0, 0, 0, 0xF0, 0x3F,   // 1.0
                                0xFE, 0xFF, 0, 0,               // -2, pad
                                7, 0, 0, 0,
                                3, 0, 0, 0, 'h', 'i', 0, 0,
                                9, 0, 0, 0, 0, 0, 0, 0};
  Value v = pbd::idl::decode(t, bytes, {true});
  EXPECT_EQ(v["a"].as_uint(), 0xABu);
  EXPECT_EQ(v["b"].as_double(), 1.0);
  EXPECT_EQ(v["c"].as_int(), -2);
  EXPECT_EQ(v["d"].as_int(), 7);
  EXPECT_EQ(v["s"].as_string(), "hi");
  EXPECT_EQ(v["e"].as_int(), 9);
  EXPECT_EQ(pbd::idl::encode(t, v), bytes);
}

TEST(CdrDecode, BadInputsGiveClearErrors) {
  TypeLibrary lib;
  lib.parse_string("module m { struct S { sequence<double, 4> d; string<3> s; }; };");
  const auto& t = lib.at("m::S");
  auto err = [&](const std::vector<uint8_t>& b) {
    try {
      pbd::idl::decode(t, b);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(err({0, 1}), "CDR decode error at byte 0: payload of 2 bytes is shorter than the 4-byte encapsulation header");
  EXPECT_NE(err({0, 3, 0, 0}).find("unsupported encapsulation 0x00 0x03"), std::string::npos);
  EXPECT_EQ(err({0, 1, 0, 0, 5, 0, 0, 0}),
            "CDR decode error at byte 4 (field `d`): sequence length 5 exceeds its bound 4 (payload 8 bytes)");
  EXPECT_EQ(err({0, 1, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0}),
            "CDR decode error at byte 4 (field `d`): truncated payload: 2 elements of float64 need 16 bytes, 0 left (payload 12 bytes)");
  EXPECT_EQ(err({0, 1, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 'a', 'b'}),
            "CDR decode error at byte 12 (field `s`): string of 2 bytes is not NUL-terminated (payload 14 bytes)");
  EXPECT_EQ(err({0, 1, 0, 0, 0, 0, 0, 0, 6, 0, 0, 0, 'a', 'b', 'c', 'd', 'e', 0}),
            "CDR decode error at byte 12 (field `s`): string of 5 characters exceeds its bound 3 (payload 18 bytes)");
  EXPECT_EQ(err({0, 1, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0x7f}),
            "CDR decode error at byte 12 (field `s`): truncated payload: string of 2147483647 bytes needs 2147483647 bytes, 0 left (payload 12 bytes)");
  // a huge count of structs never allocates
  TypeLibrary l2;
  l2.parse_string("module m { struct E { long a; }; struct S { sequence<E> e; }; };");
  try {
    pbd::idl::decode(l2.at("m::S"), std::vector<uint8_t>{0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff, 1, 0, 0, 0});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("4294967295 elements of m::E cannot fit"), std::string::npos) << e.what();
  }
}

TEST(CdrDecode, EnumOutOfRangeIsShownNotFatal) {
  TypeLibrary lib;
  lib.parse_string("module m { enum E { A, B }; struct S { E e; }; };");
  Value v = pbd::idl::decode(lib.at("m::S"), std::vector<uint8_t>{0, 1, 0, 0, 9, 0, 0, 0});
  EXPECT_EQ(v["e"].as_int(), 9);
  EXPECT_EQ(pbd::idl::to_text(v), "e: 9 (invalid enumerator)\n");
}

TEST(CdrText, ScalarsAndComments) {
  TypeLibrary lib;
  lib.parse_string("module m { struct S {\n float f; // [m]\n double nan; char c; string s; boolean b; sequence<long> empty; }; };");
  const auto& t = lib.at("m::S");
  Value v = pbd::idl::default_value(t);
  v.fields[0].second.f = 0.1f;
  v.fields[1].second.f = std::numeric_limits<double>::quiet_NaN();
  v.fields[2].second.i = 'x';
  v.fields[3].second.s = "a\"b\n";
  v.fields[4].second.b = true;
  pbd::idl::TextOptions opt;
  opt.comments = true;
  EXPECT_EQ(pbd::idl::to_text(pbd::idl::decode(t, pbd::idl::encode(t, v)), opt),
            "f: 0.1  # [m]\nnan: .nan\nc: 'x'\ns: \"a\\\"b\\n\"\nb: true\nempty: []\n");
}

TEST(CdrEncode, MismatchesNameTheField) {
  TypeLibrary lib;
  lib.parse_string("module m { struct I { octet o; }; struct S { I i[1]; }; };");
  const auto& t = lib.at("m::S");
  Value v = pbd::idl::default_value(t);
  v.fields[0].second.items[0].fields[0].second.u = 300;
  try {
    pbd::idl::encode(t, v);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "CDR encode error (field `i[0].o`): 300 out of range for octet");
  }
}

}  // namespace
