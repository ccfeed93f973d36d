#include "mien/import/ply.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "mien/core/errors.h"

namespace mien {
namespace {

[[noreturn]] void bad(const std::string& name, const std::string& what) { throw InvalidInput(name + ": " + what); }

enum class Type { I8, U8, I16, U16, I32, U32, F32, F64 };

bool type_from_name(std::string_view s, Type& t) {
  static const std::pair<const char*, Type> names[] = {
      {"char", Type::I8},    {"int8", Type::I8},     {"uchar", Type::U8},   {"uint8", Type::U8},
      {"short", Type::I16},  {"int16", Type::I16},   {"ushort", Type::U16}, {"uint16", Type::U16},
      {"int", Type::I32},    {"int32", Type::I32},   {"uint", Type::U32},   {"uint32", Type::U32},
      {"float", Type::F32},  {"float32", Type::F32}, {"double", Type::F64}, {"float64", Type::F64}};
  for (const auto& [n, v] : names)
    if (s == n) { t = v; return true; }
  return false;
}

uint64_t size_of(Type t) {
  switch (t) {
    case Type::I8: case Type::U8: return 1;
    case Type::I16: case Type::U16: return 2;
    case Type::I32: case Type::U32: case Type::F32: return 4;
    case Type::F64: return 8;
  }
  return 1;
}

bool is_integer(Type t) { return t != Type::F32 && t != Type::F64; }

struct Property {
  std::string name;
  Type type = Type::F32;       // of the value, or of each list item
  bool list = false;
  Type count_type = Type::U8;  // of a list's length
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> props;
};

enum class Format { Ascii, Little, Big };

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> t;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > b) t.push_back(line.substr(b, i - b));
  }
  return t;
}

// Reads the values of the body one at a time. Each read consumes at least one byte or throws,
// so no declared count can make a loop outlast the data.
class Body {
 public:
  Body(std::string_view data, Format f, const std::string& name) : p_(data.data()), end_(data.data() + data.size()), f_(f), name_(name) {}

  uint64_t left() const { return static_cast<uint64_t>(end_ - p_); }

  double value(Type t) {
    if (f_ == Format::Ascii) return ascii(t);
    const uint64_t n = size_of(t);
    if (left() < n) fail("the data ends before the elements the header declares");
    unsigned char b[8];
    std::memcpy(b, p_, n);
    p_ += n;
    if ((f_ == Format::Big) != (std::endian::native == std::endian::big)) std::reverse(b, b + n);
    switch (t) {
      case Type::I8: { int8_t v; std::memcpy(&v, b, 1); return v; }
      case Type::U8: return b[0];
      case Type::I16: { int16_t v; std::memcpy(&v, b, 2); return v; }
      case Type::U16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
      case Type::I32: { int32_t v; std::memcpy(&v, b, 4); return v; }
      case Type::U32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
      case Type::F32: { float v; std::memcpy(&v, b, 4); return v; }
      case Type::F64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }

  // A list's length: an integer ≥ 0.
  uint64_t count(Type t) {
    const double v = value(t);
    if (!(v >= 0)) fail("a list has a negative length");
    return static_cast<uint64_t>(v);
  }

  [[noreturn]] void fail(const std::string& what) const { bad(name_, what); }

 private:
  double ascii(Type t) {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\r' || *p_ == '\n')) ++p_;
    if (p_ >= end_) fail("the data ends before the elements the header declares");
    const char* b = p_;
    if (*b == '+') ++b;  // from_chars takes no '+'
    const char* q;
    double v = 0;
    if (is_integer(t)) {
      long long i = 0;
      auto r = std::from_chars(b, end_, i);
      q = r.ptr;
      if (r.ec != std::errc()) q = b;
      v = static_cast<double>(i);
      const double lo = t == Type::I8 ? -128 : t == Type::I16 ? -32768 : t == Type::I32 ? -2147483648.0 : 0;
      const double hi = t == Type::I8 ? 127 : t == Type::U8 ? 255 : t == Type::I16 ? 32767 : t == Type::U16 ? 65535
                        : t == Type::I32 ? 2147483647.0 : 4294967295.0;
      if (q != b && (v < lo || v > hi)) fail("value " + printable(std::string_view(p_, q - p_)) + " does not fit its type");
    } else {
      auto r = std::from_chars(b, end_, v);
      q = r.ptr;
      if (r.ec != std::errc()) q = b;
      if (t == Type::F32) v = static_cast<float>(v);  // what the type holds, as in a binary file
    }
    if (q == b || (q < end_ && *q != ' ' && *q != '\t' && *q != '\r' && *q != '\n')) {
      const char* e = p_;
      while (e < end_ && *e != ' ' && *e != '\t' && *e != '\r' && *e != '\n') ++e;
      fail("'" + printable(std::string_view(p_, e - p_)) + "' is not a number of its type");
    }
    p_ = q;
    return v;
  }

  const char* p_;
  const char* end_;
  Format f_;
  const std::string& name_;
};

}  // namespace

Mesh parse_ply(std::string_view data, const std::string& name, long max_vertices) {
  auto fail = [&](const std::string& what) { bad(name, what); };
  // ---- header: lines up to "end_header" ----
  size_t pos = 0;
  int line_no = 0;
  auto next_line = [&](std::string_view& line) {
    if (pos >= data.size()) return false;
    size_t e = data.find('\n', pos);
    if (e == std::string_view::npos) e = data.size();
    line = data.substr(pos, e - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = std::min(e + 1, data.size());
    ++line_no;
    return true;
  };
  std::string_view line;
  if (!next_line(line) || line != "ply") fail("not a PLY file (it does not start with \"ply\")");
  bool have_format = false, ended = false;
  Format format = Format::Ascii;
  std::vector<Element> elements;
  while (next_line(line)) {
    const auto t = tokens(line);
    const std::string at = "header line " + std::to_string(line_no) + ": ";
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") {
      ended = true;
      break;
    }
    if (t[0] == "format") {
      if (have_format || t.size() != 3) fail(at + "a second or malformed format line");
      if (t[1] == "ascii") format = Format::Ascii;
      else if (t[1] == "binary_little_endian") format = Format::Little;
      else if (t[1] == "binary_big_endian") format = Format::Big;
      else fail(at + "unknown format '" + printable(t[1]) + "'");
      if (t[2] != "1.0" && t[2] != "1") fail(at + "unknown PLY version '" + printable(t[2]) + "'");
      have_format = true;
    } else if (t[0] == "element") {
      if (t.size() != 3) fail(at + "expected \"element NAME COUNT\"");
      Element e;
      e.name = std::string(t[1]);
      auto r = std::from_chars(t[2].data(), t[2].data() + t[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != t[2].data() + t[2].size())
        fail(at + "element count '" + printable(t[2]) + "' is not a number");
      elements.push_back(std::move(e));
    } else if (t[0] == "property") {
      if (elements.empty()) fail(at + "a property before any element");
      Property p;
      bool ok;
      if (t.size() == 5 && t[1] == "list") {
        p.list = true;
        ok = type_from_name(t[2], p.count_type) && is_integer(p.count_type) && type_from_name(t[3], p.type);
        p.name = std::string(t[4]);
      } else {
        ok = t.size() == 3 && type_from_name(t[1], p.type);
        if (ok) p.name = std::string(t[2]);
      }
      if (!ok) fail(at + "malformed property '" + printable(line) + "'");
      for (const Property& q : elements.back().props)
        if (q.name == p.name) fail(at + "property '" + printable(p.name) + "' declared twice");
      elements.back().props.push_back(std::move(p));
    } else {
      fail(at + "unknown header line '" + printable(line) + "'");
    }
  }
  if (!ended) fail("no end_header line (a truncated or malformed PLY header)");
  if (!have_format) fail("no format line in the header");

  // ---- the declared counts against the bytes present, before anything is allocated ----
  // Each element needs at least one byte per property (ascii: a digit; binary: the value or
  // the list length), so the counts times those bytes cannot exceed the body.
  const std::string_view body = data.substr(pos);
  uint64_t need = 0;
  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& e : elements) {
    if (e.count > 0 && e.props.empty()) fail("element '" + printable(e.name) + "' has no properties");
    uint64_t per = 0;
    for (const Property& p : e.props) per += format == Format::Ascii ? 1 : size_of(p.list ? p.count_type : p.type);
    if (per && e.count > (body.size() - std::min<uint64_t>(need, body.size())) / per)
      fail("element '" + printable(e.name) + "' declares " + std::to_string(e.count) +
           " entries, more than the file's " + std::to_string(body.size()) + " bytes of data can hold");
    need += e.count * per;
    if (e.name == "vertex" && !vertex) vertex = &e;
    if (e.name == "face" && !face) face = &e;
  }
  if (!vertex) fail("no vertex element");
  if (vertex->count > static_cast<uint64_t>(max_vertices))
    fail("more than " + std::to_string(max_vertices) + " vertices (" + std::to_string(vertex->count) +
         "; a head needs far fewer)");
  const long nv = static_cast<long>(vertex->count);
  // Corner ids are ints (Mesh): at most 16 corners per allowed vertex, and never past INT_MAX.
  const uint64_t max_corners = std::min<uint64_t>(16 * static_cast<uint64_t>(std::clamp(max_vertices, 1L, 1L << 40)),
                                                  std::numeric_limits<int>::max());

  // Which property of the vertex is what (-1: absent).
  auto find = [](const Element& e, std::initializer_list<const char*> names) {
    for (const char* n : names)
      for (size_t i = 0; i < e.props.size(); ++i)
        if (!e.props[i].list && e.props[i].name == n) return static_cast<int>(i);
    return -1;
  };
  const int px = find(*vertex, {"x"}), py = find(*vertex, {"y"}), pz = find(*vertex, {"z"});
  if (px < 0 || py < 0 || pz < 0) fail("the vertex element has no x, y and z");
  const int pu = find(*vertex, {"u", "s", "texture_u", "texture_s"});
  const int pv = find(*vertex, {"v", "t", "texture_v", "texture_t"});
  const bool uv = pu >= 0 && pv >= 0;
  int pidx = -1;
  if (face)
    for (size_t i = 0; i < face->props.size(); ++i)
      if (face->props[i].list && (face->props[i].name == "vertex_indices" || face->props[i].name == "vertex_index")) {
        pidx = static_cast<int>(i);
        break;
      }
  if (face && face->count > 0 && pidx < 0) fail("the face element has no vertex_indices list");

  // ---- the body, element by element in header order ----
  Mesh m;
  m.V.resize(nv, 3);
  if (uv) m.UV.resize(nv, 2);
  std::vector<double> vals;
  Body in(body, format, name);
  for (const Element& e : elements) {
    const bool is_v = &e == vertex, is_f = &e == face;
    vals.assign(e.props.size(), 0);
    for (uint64_t i = 0; i < e.count; ++i) {
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (!p.list) {
          vals[k] = in.value(p.type);
          continue;
        }
        const uint64_t n = in.count(p.count_type);
        if (!is_f || static_cast<int>(k) != pidx) {
          for (uint64_t j = 0; j < n; ++j) in.value(p.type);  // skipped; each read takes a byte
          continue;
        }
        if (n > in.left()) in.fail("face " + std::to_string(i) + " declares " + std::to_string(n) + " corners, past the end of the data");
        const size_t first = m.corner_v.size();
        for (uint64_t j = 0; j < n; ++j) {
          const double v = in.value(p.type);
          if (!(v >= 0 && v < static_cast<double>(nv)) || v != std::floor(v))
            in.fail("face " + std::to_string(i) + ": vertex index " + std::to_string(static_cast<long long>(v)) +
                    " out of range (" + std::to_string(nv) + " vertices)");
          m.corner_v.push_back(static_cast<int>(v));
        }
        if (n < 3) {
          m.corner_v.resize(first);  // a point or an edge: no surface
          continue;
        }
        if (m.corner_v.size() > max_corners)
          in.fail("more than " + std::to_string(max_corners) + " polygon corners (16 per allowed vertex)");
        m.face_start.push_back(static_cast<int>(m.corner_v.size()));
      }
      if (is_v) {
        m.V.row(static_cast<Eigen::Index>(i)) << vals[px], vals[py], vals[pz];
        if (uv) m.UV.row(static_cast<Eigen::Index>(i)) << vals[pu], vals[pv];
      }
    }
  }
  m.corner_uv = uv ? m.corner_v : std::vector<int>(m.corner_v.size(), -1);  // UVs are per vertex
  return m;
}

}  // namespace mien
