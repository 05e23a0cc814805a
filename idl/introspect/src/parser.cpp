// IDL subset parser of pbd::idl_introspect (see introspect.hpp for the subset).
#include <pbd/idl/introspect.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_map>

namespace fs = std::filesystem;

namespace pbd::idl {

const char* to_string(Kind k) {
  switch (k) {
    case Kind::Bool: return "boolean";
    case Kind::Octet: return "octet";
    case Kind::Char: return "char";
    case Kind::Int8: return "int8";
    case Kind::UInt8: return "uint8";
    case Kind::Int16: return "int16";
    case Kind::UInt16: return "uint16";
    case Kind::Int32: return "int32";
    case Kind::UInt32: return "uint32";
    case Kind::Int64: return "int64";
    case Kind::UInt64: return "uint64";
    case Kind::Float32: return "float32";
    case Kind::Float64: return "float64";
    case Kind::String: return "string";
    case Kind::Enum: return "enum";
    case Kind::Struct: return "struct";
    case Kind::Sequence: return "sequence";
    case Kind::Array: return "array";
    case Kind::Alias: return "typedef";
  }
  return "?";
}

bool is_primitive(Kind k) { return static_cast<int>(k) <= static_cast<int>(Kind::Float64); }

const Type& Type::resolved() const {
  const Type* t = this;
  for (int guard = 0; t->kind == Kind::Alias && t->element && guard < 1000; ++guard) t = t->element;
  return *t;
}

bool Type::keyed() const {
  const Type& r = resolved();
  if (r.kind != Kind::Struct) return false;
  for (const auto& m : r.members) {
    if (m.key) return true;
  }
  return false;
}

const Member* Type::find_member(const std::string& n) const {
  const Type& r = resolved();
  for (const auto& m : r.members) {
    if (m.name == n) return &m;
  }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------------

struct TypeLibrary::Impl {
  std::vector<std::unique_ptr<Type>> owned;
  std::unordered_map<std::string, Type*> named;            // qualified name -> type
  std::vector<std::string> struct_order;
  std::unordered_map<std::string, Type*> anonymous;        // spelling -> type
  std::unordered_map<std::string, Constant> constants;     // qualified name -> constant
  std::vector<std::string> files;                          // parsed, in order
  std::set<std::string> file_set;                          // canonical paths parsed
  Type* builtin[static_cast<int>(Kind::Float64) + 2] = {}; // primitives + unbounded string

  Impl() {
    for (int k = 0; k <= static_cast<int>(Kind::Float64); ++k) {
      auto t = std::make_unique<Type>();
      t->kind = static_cast<Kind>(k);
      t->name = to_string(t->kind);
      builtin[k] = t.get();
      owned.push_back(std::move(t));
    }
    auto s = std::make_unique<Type>();
    s->kind = Kind::String;
    s->name = "string";
    builtin[static_cast<int>(Kind::Float64) + 1] = s.get();
    owned.push_back(std::move(s));
  }
  Type* prim(Kind k) { return builtin[static_cast<int>(k)]; }
  Type* string_type() { return builtin[static_cast<int>(Kind::Float64) + 1]; }

  Type* anon(Kind k, const Type* element, uint32_t bound, const std::string& spelling) {
    auto it = anonymous.find(spelling);
    if (it != anonymous.end()) return it->second;
    auto t = std::make_unique<Type>();
    t->kind = k;
    t->element = element;
    t->bound = bound;
    t->name = spelling;
    Type* p = t.get();
    owned.push_back(std::move(t));
    anonymous.emplace(spelling, p);
    return p;
  }

  void parse_text(const std::string& text, const std::string& origin, const std::string& dir);
  void parse_path(const std::string& path, const std::string& from_file, int from_line,
                  const std::string& from_dir, const std::vector<std::string>& include_dirs);
  std::vector<std::string> include_dirs;
};

namespace {

enum class Tok { Ident, Int, Float, Str, Char, Punct, Include, End };

struct Token {
  Tok kind = Tok::End;
  std::string text;   // identifier, punctuation, string contents, include path
  uint64_t ival = 0;
  double fval = 0.0;
  int line = 0;
};

struct Lexer {
  const std::string& src;
  std::string file;
  size_t pos = 0;
  int line = 1;
  bool line_start = true;
  std::unordered_map<int, std::string> comments;  // line -> `//` comment text

  Lexer(const std::string& s, std::string f) : src(s), file(std::move(f)) {}

  [[noreturn]] void fail(int at_line, const std::string& msg) const {
    throw Error(file + ":" + std::to_string(at_line) + ": " + msg);
  }

  static std::string trim(const std::string& s) {
    size_t a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) return "";
    size_t b = s.find_last_not_of(" \t\r");
    return s.substr(a, b - a + 1);
  }

  Token next() {
    for (;;) {
      if (pos >= src.size()) {
        Token t;
        t.kind = Tok::End;
        t.line = line;
        return t;
      }
      char c = src[pos];
      if (c == '\n') {
        ++line;
        ++pos;
        line_start = true;
        continue;
      }
      if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++pos;
        continue;
      }
      if (c == '/' && pos + 1 < src.size() && src[pos + 1] == '/') {
        size_t e = src.find('\n', pos);
        if (e == std::string::npos) e = src.size();
        std::string text = trim(src.substr(pos + 2, e - pos - 2));
        if (!comments.count(line)) comments[line] = text;
        pos = e;
        continue;
      }
      if (c == '/' && pos + 1 < src.size() && src[pos + 1] == '*') {
        int start = line;
        size_t e = src.find("*/", pos + 2);
        if (e == std::string::npos) fail(start, "unterminated /* comment");
        line += static_cast<int>(std::count(src.begin() + static_cast<long>(pos), src.begin() + static_cast<long>(e), '\n'));
        pos = e + 2;
        continue;
      }
      if (c == '#' && line_start) {
        size_t e = src.find('\n', pos);
        if (e == std::string::npos) e = src.size();
        std::string dir = trim(src.substr(pos + 1, e - pos - 1));
        int at = line;
        pos = e;
        std::string word = dir.substr(0, dir.find_first_of(" \t<\""));
        if (word == "include") {
          std::string rest = trim(dir.substr(7));
          if (rest.size() < 2 || !((rest.front() == '"' && rest.back() == '"') || (rest.front() == '<' && rest.back() == '>')))
            fail(at, "malformed #include (expected #include \"file.idl\")");
          Token t;
          t.kind = Tok::Include;
          t.text = rest.substr(1, rest.size() - 2);
          t.line = at;
          return t;
        }
        if (word == "ifndef" || word == "ifdef" || word == "define" || word == "endif" || word == "pragma") continue;
        fail(at, "unsupported preprocessor directive `#" + word + "`");
      }
      line_start = false;
      Token t;
      t.line = line;
      if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
        size_t b = pos;
        while (pos < src.size() && (std::isalnum(static_cast<unsigned char>(src[pos])) || src[pos] == '_')) ++pos;
        t.kind = Tok::Ident;
        t.text = src.substr(b, pos - b);
        return t;
      }
      if (std::isdigit(static_cast<unsigned char>(c)) ||
          (c == '.' && pos + 1 < src.size() && std::isdigit(static_cast<unsigned char>(src[pos + 1])))) {
        size_t b = pos;
        bool is_float = false;
        if (c == '0' && pos + 1 < src.size() && (src[pos + 1] == 'x' || src[pos + 1] == 'X')) {
          pos += 2;
          while (pos < src.size() && std::isxdigit(static_cast<unsigned char>(src[pos]))) ++pos;
        } else {
          while (pos < src.size()) {
            char d = src[pos];
            if (std::isdigit(static_cast<unsigned char>(d))) {
              ++pos;
            } else if (d == '.') {
              is_float = true;
              ++pos;
            } else if (d == 'e' || d == 'E') {
              is_float = true;
              ++pos;
              if (pos < src.size() && (src[pos] == '+' || src[pos] == '-')) ++pos;
            } else {
              break;
            }
          }
        }
        std::string num = src.substr(b, pos - b);
        while (pos < src.size() && std::isalpha(static_cast<unsigned char>(src[pos]))) ++pos;  // suffixes (d, l, u)
        errno = 0;
        char* end = nullptr;
        if (is_float) {
          t.kind = Tok::Float;
          t.fval = std::strtod(num.c_str(), &end);
        } else {
          t.kind = Tok::Int;
          int base = (num.size() > 1 && num[0] == '0' && (num[1] == 'x' || num[1] == 'X')) ? 16
                     : (num.size() > 1 && num[0] == '0') ? 8 : 10;
          t.ival = std::strtoull(num.c_str(), &end, base);
        }
        if (errno == ERANGE || end == num.c_str()) fail(t.line, "bad number `" + num + "`");
        t.text = num;
        return t;
      }
      if (c == '"' || c == '\'') {
        char q = c;
        ++pos;
        std::string s;
        while (pos < src.size() && src[pos] != q) {
          if (src[pos] == '\n') fail(t.line, "unterminated literal");
          if (src[pos] == '\\' && pos + 1 < src.size()) {
            char e = src[pos + 1];
            switch (e) {
              case 'n': s += '\n'; break;
              case 't': s += '\t'; break;
              case 'r': s += '\r'; break;
              case '0': s += '\0'; break;
              default: s += e; break;
            }
            pos += 2;
            continue;
          }
          s += src[pos++];
        }
        if (pos >= src.size()) fail(t.line, "unterminated literal");
        ++pos;
        t.kind = q == '"' ? Tok::Str : Tok::Char;
        t.text = s;
        return t;
      }
      if (c == ':' && pos + 1 < src.size() && src[pos + 1] == ':') {
        pos += 2;
        t.kind = Tok::Punct;
        t.text = "::";
        return t;
      }
      if (std::string("{}();,<>[]=@:+-*/%~|&^").find(c) != std::string::npos) {
        ++pos;
        t.kind = Tok::Punct;
        t.text = std::string(1, c);
        return t;
      }
      fail(line, std::string("unexpected character `") + c + "`");
    }
  }
};

// A constant expression's value.
struct Num {
  bool is_float = false;
  bool is_string = false;
  int64_t i = 0;
  double f = 0.0;
  std::string s;
  double as_f() const { return is_float ? f : static_cast<double>(i); }
};

struct Annotations {
  bool key = false;
  std::string extensibility;
};

class Parser {
public:
  Parser(TypeLibrary::Impl& lib, const std::string& text, const std::string& file, const std::string& dir)
      : lib_(lib), lex_(text, file), dir_(dir) {
    advance();
  }

  void parse() {
    while (tok_.kind != Tok::End) definition();
  }

private:
  TypeLibrary::Impl& lib_;
  Lexer lex_;
  std::string dir_;
  Token tok_;
  Token peek_;
  bool has_peek_ = false;
  std::vector<std::string> scope_;

  [[noreturn]] void fail(const std::string& msg) const { lex_.fail(tok_.line, msg); }
  [[noreturn]] void fail_at(int line, const std::string& msg) const { lex_.fail(line, msg); }

  void advance() {
    if (has_peek_) {
      tok_ = peek_;
      has_peek_ = false;
    } else {
      tok_ = lex_.next();
    }
  }
  const Token& peek() {
    if (!has_peek_) {
      peek_ = lex_.next();
      has_peek_ = true;
    }
    return peek_;
  }
  static std::string describe(const Token& t) {
    switch (t.kind) {
      case Tok::End: return "end of file";
      case Tok::Str: return "string \"" + t.text + "\"";
      case Tok::Include: return "#include";
      default: return "`" + t.text + "`";
    }
  }
  bool is_punct(const char* p) const { return tok_.kind == Tok::Punct && tok_.text == p; }
  bool is_ident(const char* w) const { return tok_.kind == Tok::Ident && tok_.text == w; }
  void expect(const char* p) {
    if (!is_punct(p)) fail(std::string("expected `") + p + "`, found " + describe(tok_));
    advance();
  }
  std::string ident(const char* what) {
    if (tok_.kind != Tok::Ident) fail(std::string("expected ") + what + ", found " + describe(tok_));
    std::string s = tok_.text;
    advance();
    return s;
  }
  std::string qualify(const std::string& n) const {
    std::string q;
    for (const auto& s : scope_) q += s + "::";
    return q + n;
  }

  // ---- definitions -----------------------------------------------------------------------------
  void definition() {
    if (tok_.kind == Tok::Include) {
      Token inc = tok_;
      if (!scope_.empty()) fail("#include inside a module is not supported");
      advance();
      lib_.parse_path(inc.text, lex_.file, inc.line, dir_, lib_.include_dirs);
      return;
    }
    Annotations ann = annotations();
    if (is_punct(";")) {  // stray semicolon
      advance();
      return;
    }
    if (tok_.kind != Tok::Ident) fail("expected a definition, found " + describe(tok_));
    const std::string w = tok_.text;
    if (w == "module") return module_def();
    if (w == "struct") return struct_def(ann);
    if (w == "enum") return enum_def();
    if (w == "typedef") return typedef_def();
    if (w == "const") return const_def();
    if (w == "union" || w == "bitset" || w == "bitmask" || w == "interface" || w == "exception" ||
        w == "valuetype" || w == "native" || w == "component" || w == "abstract" || w == "local")
      fail("`" + w + "` is not supported by the pbd IDL subset");
    fail("expected a definition (module, struct, enum, typedef, const), found " + describe(tok_));
  }

  Annotations annotations() {
    Annotations a;
    while (is_punct("@")) {
      int line = tok_.line;
      advance();
      std::string name = ident("an annotation name");
      while (is_punct("::")) {
        advance();
        name = ident("an annotation name");
      }
      std::string args;
      if (is_punct("(")) {
        int depth = 0;
        do {
          if (tok_.kind == Tok::End) fail_at(line, "unterminated annotation @" + name);
          if (is_punct("(")) ++depth;
          if (is_punct(")")) --depth;
          if (depth > 0 && !is_punct("(")) args += tok_.text;
          advance();
        } while (depth > 0);
      }
      if (name == "key" || name == "Key") {
        a.key = !(args == "FALSE" || args == "false");
      } else if (name == "appendable" || name == "final") {
        a.extensibility = name;
      } else if (name == "extensibility") {
        if (args == "APPENDABLE") a.extensibility = "appendable";
        else if (args == "FINAL") a.extensibility = "final";
        else fail_at(line, "@extensibility(" + args + ") is not supported (Fast CDR 1.0 writes only final/appendable as XCDR1)");
      } else if (name == "mutable" || name == "optional" || name == "external" || name == "bit_bound") {
        fail_at(line, "@" + name + " is not supported (Fast CDR 1.0 / fastddsgen 2.3 do not handle it)");
      }
      // other annotations (@id, @default, @unit, @range, @nested, @topic, @verbatim, ...) are ignored
    }
    return a;
  }

  void module_def() {
    advance();
    std::string name = ident("a module name");
    expect("{");
    scope_.push_back(name);
    while (!is_punct("}")) {
      if (tok_.kind == Tok::End) fail("module `" + name + "` is not closed (missing `}`)");
      definition();
    }
    advance();
    scope_.pop_back();
    expect(";");
  }

  void check_new(const std::string& qname, int line) {
    auto it = lib_.named.find(qname);
    if (it != lib_.named.end() && !it->second->members.empty())
      fail_at(line, "`" + qname + "` is already defined at " + it->second->file + ":" + std::to_string(it->second->line));
    if (lib_.constants.count(qname)) fail_at(line, "`" + qname + "` is already defined as a constant");
  }

  static bool same_definition(const Type& a, const Type& b) {
    if (a.kind != b.kind || a.bound != b.bound || a.enumerators != b.enumerators) return false;
    if ((a.element == nullptr) != (b.element == nullptr)) return false;
    if (a.element && a.element->name != b.element->name) return false;
    if (a.members.size() != b.members.size()) return false;
    for (size_t i = 0; i < a.members.size(); ++i) {
      if (a.members[i].name != b.members[i].name || a.members[i].key != b.members[i].key ||
          a.members[i].type->name != b.members[i].type->name)
        return false;
    }
    return true;
  }

  // Registers a named type; an identical redefinition (the same file text inlined in two schemas) is
  // accepted and the earlier definition kept.
  Type* register_named(std::unique_ptr<Type> t) {
    auto it = lib_.named.find(t->name);
    if (it != lib_.named.end()) {
      Type* old = it->second;
      bool forward = old->kind == Kind::Struct && old->members.empty() && old->line < 0;
      if (forward) {
        // complete a forward declaration in place
        int keep_line = t->line;
        *old = std::move(*t);
        old->line = keep_line;
        lib_.struct_order.push_back(old->name);
        return old;
      }
      if (same_definition(*old, *t)) return old;
      fail_at(t->line, "`" + t->name + "` is already defined differently at " + old->file + ":" + std::to_string(old->line));
    }
    if (lib_.constants.count(t->name)) fail_at(t->line, "`" + t->name + "` is already defined as a constant");
    Type* p = t.get();
    lib_.owned.push_back(std::move(t));
    lib_.named.emplace(p->name, p);
    if (p->kind == Kind::Struct) lib_.struct_order.push_back(p->name);
    return p;
  }

  void struct_def(const Annotations& ann) {
    advance();
    int line = tok_.line;
    std::string name = ident("a struct name");
    std::string qname = qualify(name);
    if (is_punct(";")) {  // forward declaration
      advance();
      if (!lib_.named.count(qname)) {
        auto t = std::make_unique<Type>();
        t->kind = Kind::Struct;
        t->name = qname;
        t->file = lex_.file;
        t->line = -line;
        Type* p = t.get();
        lib_.owned.push_back(std::move(t));
        lib_.named.emplace(qname, p);
      }
      return;
    }
    if (is_punct(":")) fail("struct inheritance is not supported by the pbd IDL subset");
    expect("{");
    auto t = std::make_unique<Type>();
    t->kind = Kind::Struct;
    t->name = qname;
    t->file = lex_.file;
    t->line = line;
    if (!ann.extensibility.empty()) t->extensibility = ann.extensibility;
    std::set<std::string> seen;
    while (!is_punct("}")) {
      if (tok_.kind == Tok::End) fail_at(line, "struct `" + name + "` is not closed (missing `}`)");
      Annotations ma = annotations();
      int mline = tok_.line;
      const Type* base = type_spec();
      do {
        int nline = tok_.line;
        std::string mname = ident("a member name");
        if (!seen.insert(mname).second) fail_at(nline, "duplicate member `" + mname + "` in struct `" + name + "`");
        Member m;
        m.name = mname;
        m.type = array_dims(base);
        m.key = ma.key;
        m.line = nline;
        auto c = lex_.comments.find(nline);
        if (c != lex_.comments.end()) m.comment = c->second;
        t->members.push_back(std::move(m));
        if (!is_punct(",")) break;
        advance();
      } while (true);
      (void)mline;
      if (!is_punct(";")) fail("expected `;` after member `" + t->members.back().name + "`, found " + describe(tok_));
      // the comment may follow the `;` on the same line
      int semiline = tok_.line;
      advance();
      auto c = lex_.comments.find(semiline);
      if (c != lex_.comments.end() && t->members.back().comment.empty()) t->members.back().comment = c->second;
    }
    advance();
    expect(";");
    register_named(std::move(t));
  }

  void enum_def() {
    advance();
    int line = tok_.line;
    std::string name = ident("an enum name");
    auto t = std::make_unique<Type>();
    t->kind = Kind::Enum;
    t->name = qualify(name);
    t->file = lex_.file;
    t->line = line;
    expect("{");
    while (true) {
      annotations();
      std::string e = ident("an enumerator");
      if (std::find(t->enumerators.begin(), t->enumerators.end(), e) != t->enumerators.end())
        fail("duplicate enumerator `" + e + "`");
      t->enumerators.push_back(e);
      if (is_punct(",")) {
        advance();
        if (is_punct("}")) break;  // trailing comma
        continue;
      }
      break;
    }
    expect("}");
    expect(";");
    if (t->enumerators.empty()) fail_at(line, "enum `" + name + "` has no enumerators");
    Type* p = register_named(std::move(t));
    // enumerators are constants of the enclosing scope (usable in const expressions)
    for (size_t i = 0; i < p->enumerators.size(); ++i) {
      Constant c;
      c.name = qualify(p->enumerators[i]);
      c.type = p;
      c.i = static_cast<int64_t>(i);
      c.file = lex_.file;
      c.line = line;
      lib_.constants.emplace(c.name, c);
    }
  }

  void typedef_def() {
    advance();
    const Type* base = type_spec();
    do {
      int line = tok_.line;
      std::string name = ident("a typedef name");
      auto t = std::make_unique<Type>();
      t->kind = Kind::Alias;
      t->name = qualify(name);
      t->file = lex_.file;
      t->line = line;
      t->element = array_dims(base);
      register_named(std::move(t));
      if (!is_punct(",")) break;
      advance();
    } while (true);
    expect(";");
  }

  void const_def() {
    advance();
    int line = tok_.line;
    const Type* t = type_spec();
    std::string name = ident("a constant name");
    expect("=");
    Num v = expr();
    expect(";");
    Constant c;
    c.name = qualify(name);
    c.type = t;
    c.file = lex_.file;
    c.line = line;
    const Type& r = t->resolved();
    if (r.kind == Kind::String) {
      if (!v.is_string) fail_at(line, "constant `" + name + "`: expected a string value");
      c.is_string = true;
      c.text = v.s;
    } else if (r.kind == Kind::Float32 || r.kind == Kind::Float64) {
      if (v.is_string) fail_at(line, "constant `" + name + "`: expected a number");
      c.is_float = true;
      c.f = v.as_f();
    } else {
      if (v.is_string || v.is_float) fail_at(line, "constant `" + name + "`: expected an integer value");
      c.i = v.i;
    }
    auto old = lib_.constants.find(c.name);
    if (old != lib_.constants.end()) {
      if (old->second.i == c.i && old->second.f == c.f && old->second.text == c.text) return;  // identical redefinition
      fail_at(line, "constant `" + c.name + "` is already defined at " + old->second.file + ":" + std::to_string(old->second.line));
    }
    if (lib_.named.count(c.name)) fail_at(line, "`" + c.name + "` is already defined as a type");
    lib_.constants.emplace(c.name, c);
  }

  // ---- types -----------------------------------------------------------------------------------
  const Type* array_dims(const Type* base) {
    std::vector<uint32_t> dims;
    std::vector<int> lines;
    while (is_punct("[")) {
      int line = tok_.line;
      advance();
      Num n = expr();
      expect("]");
      if (n.is_float || n.is_string || n.i <= 0 || n.i > 0x7fffffff) fail_at(line, "array size must be a positive integer");
      dims.push_back(static_cast<uint32_t>(n.i));
    }
    const Type* t = base;
    for (size_t k = dims.size(); k-- > 0;) {
      std::string spelling = t->name + "[" + std::to_string(dims[k]) + "]";
      t = lib_.anon(Kind::Array, t, dims[k], spelling);
    }
    return t;
  }

  uint32_t bound_expr() {
    int line = tok_.line;
    Num n = expr();
    if (n.is_float || n.is_string || n.i <= 0 || n.i > 0x7fffffff) fail_at(line, "bound must be a positive integer");
    return static_cast<uint32_t>(n.i);
  }

  const Type* type_spec() {
    if (tok_.kind != Tok::Ident && !is_punct("::")) fail("expected a type, found " + describe(tok_));
    int line = tok_.line;
    std::string w = tok_.kind == Tok::Ident ? tok_.text : "";
    auto simple = [&](Kind k) {
      advance();
      return lib_.prim(k);
    };
    if (w == "boolean") return simple(Kind::Bool);
    if (w == "octet") return simple(Kind::Octet);
    if (w == "char") return simple(Kind::Char);
    if (w == "int8") return simple(Kind::Int8);
    if (w == "uint8") return simple(Kind::UInt8);
    if (w == "int16") return simple(Kind::Int16);
    if (w == "uint16") return simple(Kind::UInt16);
    if (w == "int32") return simple(Kind::Int32);
    if (w == "uint32") return simple(Kind::UInt32);
    if (w == "int64") return simple(Kind::Int64);
    if (w == "uint64") return simple(Kind::UInt64);
    if (w == "float") return simple(Kind::Float32);
    if (w == "double") return simple(Kind::Float64);
    if (w == "short") return simple(Kind::Int16);
    if (w == "long") {
      advance();
      if (is_ident("long")) return simple(Kind::Int64);
      if (is_ident("double")) fail_at(line, "`long double` is not supported (Fast CDR 1.0 writes it non-portably)");
      return lib_.prim(Kind::Int32);
    }
    if (w == "unsigned") {
      advance();
      if (is_ident("short")) return simple(Kind::UInt16);
      if (is_ident("long")) {
        advance();
        if (is_ident("long")) return simple(Kind::UInt64);
        return lib_.prim(Kind::UInt32);
      }
      fail("expected `short` or `long` after `unsigned`");
    }
    if (w == "wchar" || w == "wstring")
      fail_at(line, "`" + w + "` is not supported (Fast CDR 1.0 writes wide characters non-portably)");
    if (w == "map" || w == "any" || w == "fixed" || w == "Object")
      fail_at(line, "`" + w + "` is not supported by the pbd IDL subset");
    if (w == "string") {
      advance();
      if (!is_punct("<")) return lib_.string_type();
      advance();
      uint32_t b = bound_expr();
      expect(">");
      return lib_.anon(Kind::String, nullptr, b, "string<" + std::to_string(b) + ">");
    }
    if (w == "sequence") {
      advance();
      expect("<");
      const Type* el = type_spec();
      uint32_t b = 0;
      if (is_punct(",")) {
        advance();
        b = bound_expr();
      }
      expect(">");
      std::string spelling = "sequence<" + el->name + (b ? ", " + std::to_string(b) : std::string()) + ">";
      return lib_.anon(Kind::Sequence, el, b, spelling);
    }
    // scoped name
    std::string name = scoped_name();
    const Type* t = lookup_type(name);
    if (!t) fail_at(line, "unknown type `" + name + "`");
    if (t->kind == Kind::Struct && t->line < 0) fail_at(line, "struct `" + name + "` is only forward-declared");
    return t;
  }

  std::string scoped_name() {
    std::string n;
    if (is_punct("::")) {
      n = "::";
      advance();
    }
    n += ident("a name");
    while (is_punct("::")) {
      advance();
      n += "::" + ident("a name");
    }
    return n;
  }

  template <class Map>
  auto lookup(const Map& m, const std::string& name) const -> decltype(&m.begin()->second) {
    if (name.rfind("::", 0) == 0) {
      auto it = m.find(name.substr(2));
      return it == m.end() ? nullptr : &it->second;
    }
    for (size_t depth = scope_.size() + 1; depth-- > 0;) {
      std::string q;
      for (size_t i = 0; i < depth; ++i) q += scope_[i] + "::";
      auto it = m.find(q + name);
      if (it != m.end()) return &it->second;
    }
    return nullptr;
  }
  const Type* lookup_type(const std::string& name) const {
    auto p = lookup(lib_.named, name);
    return p ? *p : nullptr;
  }

  // ---- constant expressions: | ^ & + - * / % unary - + ~, parentheses, literals, constant names ----
  Num expr() { return expr_or(); }
  Num expr_or() {
    Num a = expr_add();
    while (is_punct("|") || is_punct("&") || is_punct("^")) {
      char op = tok_.text[0];
      int line = tok_.line;
      advance();
      Num b = expr_add();
      if (a.is_float || b.is_float || a.is_string || b.is_string) fail_at(line, "bit operations need integers");
      a.i = op == '|' ? (a.i | b.i) : op == '&' ? (a.i & b.i) : (a.i ^ b.i);
    }
    return a;
  }
  Num expr_add() {
    Num a = expr_mul();
    while (is_punct("+") || is_punct("-")) {
      char op = tok_.text[0];
      int line = tok_.line;
      advance();
      Num b = expr_mul();
      if (a.is_string || b.is_string) fail_at(line, "arithmetic on a string");
      if (a.is_float || b.is_float) {
        a.f = op == '+' ? a.as_f() + b.as_f() : a.as_f() - b.as_f();
        a.is_float = true;
      } else {
        a.i = op == '+' ? a.i + b.i : a.i - b.i;
      }
    }
    return a;
  }
  Num expr_mul() {
    Num a = expr_unary();
    while (is_punct("*") || is_punct("/") || is_punct("%")) {
      char op = tok_.text[0];
      int line = tok_.line;
      advance();
      Num b = expr_unary();
      if (a.is_string || b.is_string) fail_at(line, "arithmetic on a string");
      if (a.is_float || b.is_float) {
        if (op == '%') fail_at(line, "`%` needs integers");
        a.f = op == '*' ? a.as_f() * b.as_f() : a.as_f() / b.as_f();
        a.is_float = true;
      } else {
        if (op != '*' && b.i == 0) fail_at(line, "division by zero in a constant expression");
        a.i = op == '*' ? a.i * b.i : op == '/' ? a.i / b.i : a.i % b.i;
      }
    }
    return a;
  }
  Num expr_unary() {
    if (is_punct("-") || is_punct("+") || is_punct("~")) {
      char op = tok_.text[0];
      advance();
      Num v = expr_unary();
      if (v.is_string) fail("unary operator on a string");
      if (op == '-') {
        if (v.is_float) v.f = -v.f;
        else v.i = -v.i;
      } else if (op == '~') {
        if (v.is_float) fail("`~` needs an integer");
        v.i = ~v.i;
      }
      return v;
    }
    return expr_primary();
  }
  Num expr_primary() {
    Num v;
    if (is_punct("(")) {
      advance();
      v = expr();
      expect(")");
      return v;
    }
    if (tok_.kind == Tok::Int) {
      v.i = static_cast<int64_t>(tok_.ival);
      advance();
      return v;
    }
    if (tok_.kind == Tok::Float) {
      v.is_float = true;
      v.f = tok_.fval;
      advance();
      return v;
    }
    if (tok_.kind == Tok::Str) {
      v.is_string = true;
      while (tok_.kind == Tok::Str) {  // adjacent literals concatenate
        v.s += tok_.text;
        advance();
      }
      return v;
    }
    if (tok_.kind == Tok::Char) {
      v.i = tok_.text.empty() ? 0 : static_cast<unsigned char>(tok_.text[0]);
      advance();
      return v;
    }
    if (is_ident("TRUE") || is_ident("FALSE")) {
      v.i = is_ident("TRUE") ? 1 : 0;
      advance();
      return v;
    }
    if (tok_.kind == Tok::Ident || is_punct("::")) {
      int line = tok_.line;
      std::string n = scoped_name();
      const Constant* c = lookup(lib_.constants, n);
      if (!c) fail_at(line, "unknown constant `" + n + "`");
      v.is_string = c->is_string;
      v.is_float = c->is_float;
      v.i = c->i;
      v.f = c->f;
      v.s = c->text;
      return v;
    }
    fail("expected a constant expression, found " + describe(tok_));
  }
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open IDL file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

void TypeLibrary::Impl::parse_text(const std::string& text, const std::string& origin, const std::string& dir) {
  Parser p(*this, text, origin, dir);
  p.parse();
}

void TypeLibrary::Impl::parse_path(const std::string& path, const std::string& from_file, int from_line,
                                   const std::string& from_dir, const std::vector<std::string>& dirs) {
  std::vector<std::string> candidates;
  if (fs::path(path).is_absolute()) {
    candidates.push_back(path);
  } else {
    if (!from_dir.empty()) candidates.push_back((fs::path(from_dir) / path).string());
    for (const auto& d : dirs) candidates.push_back((fs::path(d) / path).string());
    if (from_dir.empty()) candidates.push_back(path);
  }
  std::string found;
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) {
      found = c;
      break;
    }
  }
  if (found.empty()) {
    if (from_file.empty()) throw Error(path + ": cannot open IDL file");
    throw Error(from_file + ":" + std::to_string(from_line) + ": #include \"" + path + "\": file not found");
  }
  std::error_code ec;
  std::string canon = fs::weakly_canonical(found, ec).string();
  if (ec) canon = found;
  if (!file_set.insert(canon).second) return;
  files.push_back(found);
  std::string text = read_file(found);
  parse_text(text, found, fs::path(found).parent_path().string());
}

TypeLibrary::TypeLibrary() : impl_(std::make_unique<Impl>()) {}
TypeLibrary::~TypeLibrary() = default;
TypeLibrary::TypeLibrary(TypeLibrary&&) noexcept = default;
TypeLibrary& TypeLibrary::operator=(TypeLibrary&&) noexcept = default;

void TypeLibrary::parse_file(const std::string& path) {
  impl_->include_dirs = include_dirs;
  impl_->parse_path(path, "", 0, "", include_dirs);
}

void TypeLibrary::parse_string(const std::string& text, const std::string& origin) {
  impl_->include_dirs = include_dirs;
  impl_->files.push_back(origin);
  impl_->parse_text(text, origin, "");
}

const Type* TypeLibrary::find(const std::string& name_in) const {
  std::string name = name_in;
  for (std::string::size_type p = 0; (p = name.find('/', p)) != std::string::npos;) name.replace(p, 1, "::");
  if (name.rfind("::", 0) == 0) name = name.substr(2);
  auto it = impl_->named.find(name);
  if (it != impl_->named.end()) return it->second;
  if (name.find("::") != std::string::npos) return nullptr;
  const Type* hit = nullptr;
  for (const auto& [q, t] : impl_->named) {
    if (q.size() > name.size() + 2 && q.compare(q.size() - name.size() - 2, std::string::npos, "::" + name) == 0) {
      if (hit) return nullptr;  // ambiguous
      hit = t;
    }
  }
  return hit;
}

const Type& TypeLibrary::at(const std::string& name) const {
  const Type* t = find(name);
  if (!t) {
    std::string known;
    for (const auto& s : impl_->struct_order) known += (known.empty() ? "" : ", ") + s;
    throw Error("unknown type `" + name + "` (known structs: " + (known.empty() ? "none" : known) + ")");
  }
  return *t;
}

const Constant* TypeLibrary::find_constant(const std::string& name) const {
  std::string n = name.rfind("::", 0) == 0 ? name.substr(2) : name;
  auto it = impl_->constants.find(n);
  return it == impl_->constants.end() ? nullptr : &it->second;
}

std::vector<std::string> TypeLibrary::struct_names() const { return impl_->struct_order; }
std::vector<std::string> TypeLibrary::files() const { return impl_->files; }

}  // namespace pbd::idl
