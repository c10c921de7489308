// wire::check: a small reader of the LCM type language (the subset messages/*.lcm use: package,
// struct, const, primitive and struct fields, fixed and variable array dimensions, comments),
// parsed once from the sources compiled in, and a walk of a message's bytes against it.
#include "chore/wire.hpp"

#include <cctype>
#include <cstring>
#include <map>
#include <string_view>
#include <vector>

namespace chore::wire {

extern const char* const kLcmSources[];  // generated: every messages/*.lcm, null-terminated
extern const int kLcmSourceCount;

namespace {

enum class Prim { Int8, Int16, Int32, Int64, Float, Double, Bool, Byte, String, Struct };

struct Dim {
  int fixed = -1;     // a constant length, else
  int field = -1;     // the index of the integer field holding it
};
struct Field {
  std::string name;
  Prim prim = Prim::Int8;
  std::string type;   // Struct: its type name
  std::vector<Dim> dims;
};
struct Type {
  std::string name;
  std::vector<Field> fields;
};

int primSize(Prim p) {
  switch (p) {
    case Prim::Int8: case Prim::Bool: case Prim::Byte: return 1;
    case Prim::Int16: return 2;
    case Prim::Int32: case Prim::Float: return 4;
    case Prim::Int64: case Prim::Double: return 8;
    default: return 0;
  }
}

// tokens: identifiers/numbers, and single punctuation characters; comments skipped
std::vector<std::string> tokenize(const char* s) {
  std::vector<std::string> t;
  for (size_t i = 0, n = std::strlen(s); i < n;) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) { ++i; continue; }
    if (c == '/' && i + 1 < n && s[i + 1] == '/') { while (i < n && s[i] != '\n') ++i; continue; }
    if (c == '/' && i + 1 < n && s[i + 1] == '*') {
      i += 2;
      while (i + 1 < n && !(s[i] == '*' && s[i + 1] == '/')) ++i;
      i += 2;
      continue;
    }
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-') {
      size_t j = i;
      while (j < n && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '_' || s[j] == '.' || s[j] == '-')) ++j;
      t.emplace_back(s + i, j - i);
      i = j;
      continue;
    }
    t.emplace_back(1, c);
    ++i;
  }
  return t;
}

bool primOf(const std::string& t, Prim* p) {
  static const std::map<std::string, Prim> m = {{"int8_t", Prim::Int8},   {"int16_t", Prim::Int16}, {"int32_t", Prim::Int32},
                                                {"int64_t", Prim::Int64}, {"float", Prim::Float},   {"double", Prim::Double},
                                                {"boolean", Prim::Bool},  {"byte", Prim::Byte},     {"string", Prim::String}};
  const auto it = m.find(t);
  if (it == m.end()) return false;
  *p = it->second;
  return true;
}

std::string shortName(const std::string& t) {
  const size_t dot = t.rfind('.');
  return dot == std::string::npos ? t : t.substr(dot + 1);
}

// Every struct of every source. A source the reader cannot follow ends the program's checks
// for it: such a type is unknown and check() refuses its messages (a test parses them all).
std::map<std::string, Type, std::less<>> parseAll() {
  std::map<std::string, Type, std::less<>> types;
  for (int k = 0; k < kLcmSourceCount; ++k) {
    const std::vector<std::string> t = tokenize(kLcmSources[k]);
    size_t i = 0;
    auto at = [&](const char* s) { return i < t.size() && t[i] == s; };
    while (i < t.size()) {
      if (at("package")) { while (i < t.size() && !at(";")) ++i; ++i; continue; }
      if (!at("struct") || i + 2 >= t.size() || t[i + 2] != "{") break;
      Type ty;
      ty.name = t[i + 1];
      i += 3;
      bool ok = true;
      while (ok && i < t.size() && !at("}")) {
        if (at("const")) { while (i < t.size() && !at(";")) ++i; ++i; continue; }
        if (i + 1 >= t.size()) { ok = false; break; }
        Field f;
        f.type = t[i];
        if (!primOf(f.type, &f.prim)) f.prim = Prim::Struct, f.type = shortName(f.type);
        f.name = t[i + 1];
        i += 2;
        while (ok && at("[")) {
          if (i + 2 >= t.size() || t[i + 2] != "]") { ok = false; break; }
          Dim d;
          const std::string& v = t[i + 1];
          if (std::isdigit(static_cast<unsigned char>(v[0]))) {
            d.fixed = std::atoi(v.c_str());
          } else {
            for (size_t j = 0; j < ty.fields.size(); ++j)
              if (ty.fields[j].name == v && ty.fields[j].dims.empty() && ty.fields[j].prim != Prim::String && ty.fields[j].prim != Prim::Struct &&
                  ty.fields[j].prim != Prim::Float && ty.fields[j].prim != Prim::Double)
                d.field = static_cast<int>(j);
            if (d.field < 0) ok = false;
          }
          f.dims.push_back(d);
          i += 3;
        }
        if (!ok || !at(";")) { ok = false; break; }
        ++i;
        ty.fields.push_back(f);
      }
      if (!ok || !at("}")) break;
      ++i;
      types[ty.name] = ty;
    }
  }
  return types;
}

const std::map<std::string, Type, std::less<>>& schema() {
  static const std::map<std::string, Type, std::less<>> s = parseAll();
  return s;
}

struct Reader {
  const uint8_t* b;
  int64_t len, pos = 0;
  const char* err = nullptr;
  int64_t err_at = 0;
  bool fail(const char* e) {
    if (!err) err = e, err_at = pos;
    return false;
  }
  bool need(int64_t n) { return n <= len - pos ? true : fail("ends inside a field"); }
  int64_t readInt(int size) {  // big-endian, sign-extended
    uint64_t v = 0;
    for (int k = 0; k < size; ++k) v = (v << 8) | b[pos + k];
    pos += size;
    if (size < 8 && (v >> (8 * size - 1)) & 1) v |= ~uint64_t(0) << (8 * size);
    return static_cast<int64_t>(v);
  }
};

constexpr int kMaxDepth = 8;

bool walkStruct(Reader& r, const Type& ty, int depth);

bool walkElements(Reader& r, const Field& f, int64_t count, int depth) {
  if (f.prim == Prim::String) {
    for (int64_t e = 0; e < count; ++e) {
      if (!r.need(4)) return false;
      const int64_t sl = r.readInt(4);
      if (sl < 1) return r.fail("a string's length is below 1 (its NUL)");
      if (!r.need(sl)) return r.fail("a string runs past the message's end");
      if (r.b[r.pos + sl - 1] != 0) return r.fail("a string does not end in its NUL");
      r.pos += sl;
    }
    return true;
  }
  if (f.prim == Prim::Struct) {
    const auto it = schema().find(f.type);
    if (it == schema().end()) return r.fail("a field of an unknown type");
    for (int64_t e = 0; e < count; ++e)
      if (!walkStruct(r, it->second, depth + 1)) return false;
    return true;
  }
  const int64_t size = primSize(f.prim);
  if (count > (r.len - r.pos) / size) return r.fail("an array is longer than the bytes left");
  r.pos += count * size;
  return true;
}

bool walkStruct(Reader& r, const Type& ty, int depth) {
  if (depth > kMaxDepth) return r.fail("types nested too deep");
  int64_t ints[64];
  const size_t nf = ty.fields.size();
  if (nf > 64) return r.fail("a type with too many fields");
  for (size_t k = 0; k < nf; ++k) {
    const Field& f = ty.fields[k];
    int64_t count = 1;
    for (const Dim& d : f.dims) {
      const int64_t n = d.fixed >= 0 ? d.fixed : ints[d.field];
      if (n < 0) return r.fail("an array length is negative");
      if (n > r.len) return r.fail("an array length is larger than the message");
      count *= n;
      if (count > r.len) return r.fail("an array is longer than the bytes left");
    }
    ints[k] = 0;
    if (f.dims.empty() && f.prim != Prim::String && f.prim != Prim::Struct && f.prim != Prim::Float && f.prim != Prim::Double) {
      const int size = primSize(f.prim);
      if (!r.need(size)) return false;
      ints[k] = r.readInt(size);
      continue;
    }
    if (!walkElements(r, f, count, depth)) return false;
  }
  return true;
}

}  // namespace

bool check(const char* type_name, int64_t hash, const void* buf, int64_t len, std::string* why) {
  // (the reasons are built only when asked for: the 1 kHz handlers do not ask)
  auto no = [&](auto&& w) {
    if (why) *why = w();
    return false;
  };
  const auto it = schema().find(std::string_view(type_name ? type_name : ""));
  if (it == schema().end()) return no([&] { return std::string("unknown message type ") + (type_name ? type_name : "(none)"); });
  if (!buf || len < 8) return no([] { return std::string("shorter than its 8-byte fingerprint"); });
  if (len > (int64_t(1) << 30)) return no([] { return std::string("larger than 1 GiB"); });
  Reader r{static_cast<const uint8_t*>(buf), len};
  if (r.readInt(8) != hash) return no([&] { return "not a " + it->second.name + " (its fingerprint differs)"; });
  if (!walkStruct(r, it->second, 0)) return no([&] { return std::string(r.err) + " at byte " + std::to_string(r.err_at); });
  if (r.pos != len) return no([&] { return std::to_string(len - r.pos) + " bytes after the message's end"; });
  return true;
}

const char* const* typeNames(int* n) {
  static std::vector<const char*> names;
  if (names.empty())
    for (const auto& [k, v] : schema()) names.push_back(k.c_str());
  *n = static_cast<int>(names.size());
  return names.data();
}

}  // namespace chore::wire
