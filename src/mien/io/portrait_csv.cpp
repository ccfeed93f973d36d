#include "mien/io/portrait_csv.h"

#include <charconv>
#include <cstdio>
#include <vector>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {

Eigen::MatrixXd parse_portraits(const std::string& text, const std::string& name) {
  std::vector<double> vals;
  size_t pos = 0, width = 0;
  int line = 0;
  long rows = 0;
  while (pos < text.size()) {
    size_t e = text.find('\n', pos);
    if (e == std::string::npos) e = text.size();
    std::string_view row(text.data() + pos, e - pos);
    pos = e + 1;
    ++line;
    while (!row.empty() && (row.back() == '\r' || row.back() == ' ')) row.remove_suffix(1);
    if (row.empty()) continue;
    auto fail = [&](const std::string& w) { throw InvalidInput(name + ":" + std::to_string(line) + ": " + w); };
    if (line == 1) {
      // Header: x0,y0,x1,y1,...
      size_t n = 0, s = 0;
      while (s <= row.size()) {
        size_t c = row.find(',', s);
        std::string_view f = row.substr(s, c == std::string_view::npos ? std::string_view::npos : c - s);
        const std::string want = std::string(n % 2 ? "y" : "x").append(std::to_string(n / 2));  // (not "y" + string: GCC 12's false -Wrestrict)
        if (f != want) fail("not a portrait CSV (header field " + std::to_string(n) + " is '" + printable(f) + "', expected '" + want + "')");
        ++n;
        if (c == std::string_view::npos) break;
        s = c + 1;
      }
      if (n % 2) fail("header has an odd number of columns");
      width = n;
      continue;
    }
    size_t n = 0;
    const char* p = row.data();
    const char* end = row.data() + row.size();
    while (p <= end) {
      double v;
      while (p < end && *p == ' ') ++p;
      auto [q, ec] = std::from_chars(p, end, v);
      if (ec != std::errc() || !std::isfinite(v)) fail("bad number in column " + std::to_string(n));
      vals.push_back(v);
      ++n;
      p = q;
      if (p == end) break;
      if (*p != ',') fail("bad separator in column " + std::to_string(n));
      ++p;
    }
    if (n != width) fail("row has " + std::to_string(n) + " values, header has " + std::to_string(width));
    ++rows;
  }
  if (width == 0) throw InvalidInput(name + ": empty portrait CSV");
  if (rows == 0) throw InvalidInput(name + ": no portrait rows");
  return Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(vals.data(), rows, width);
}

Eigen::MatrixXd read_portraits(const std::string& path) { return parse_portraits(read_file(path), path); }

void write_portraits(const std::string& path, const Eigen::MatrixXd& P) {
  write_file_atomic(path, [&](std::ostream& o) {
    std::string buf;
    for (Eigen::Index c = 0; c < P.cols(); ++c)
      buf.append(c ? "," : "").append(c % 2 ? "y" : "x").append(std::to_string(c / 2));
    buf += '\n';
    char tmp[32];
    for (Eigen::Index r = 0; r < P.rows(); ++r) {
      for (Eigen::Index c = 0; c < P.cols(); ++c) {
        int n = std::snprintf(tmp, sizeof tmp, c ? ",%.9g" : "%.9g", P(r, c));
        buf.append(tmp, n);
      }
      buf += '\n';
    }
    o.write(buf.data(), buf.size());
  });
}

void write_vertices_f32_row(std::ostream& o, const Eigen::MatrixXd& V) {
  std::vector<float> buf(V.size());
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int k = 0; k < 3; ++k) buf[3 * i + k] = static_cast<float>(V(i, k));
  o.write(reinterpret_cast<const char*>(buf.data()), buf.size() * sizeof(float));
}

void write_vertices_f32(const std::string& path, const std::vector<Eigen::MatrixXd>& poses) {
  write_file_atomic(path, [&](std::ostream& o) {
    for (const auto& V : poses) write_vertices_f32_row(o, V);
  });
}

std::vector<Eigen::MatrixXd> read_vertices_f32(const std::string& path, int nv) {
  const std::string bytes = read_file(path);
  const size_t pose_bytes = static_cast<size_t>(nv) * 3 * sizeof(float);
  if (nv <= 0 || bytes.size() % pose_bytes)
    throw InvalidInput(path + ": size is not a whole number of " + std::to_string(nv) + "-vertex poses");
  std::vector<Eigen::MatrixXd> out;
  for (size_t off = 0; off < bytes.size(); off += pose_bytes) {
    const float* f = reinterpret_cast<const float*>(bytes.data() + off);
    Eigen::MatrixXd V(nv, 3);
    for (int i = 0; i < nv; ++i)
      for (int k = 0; k < 3; ++k) V(i, k) = f[3 * i + k];
    out.push_back(std::move(V));
  }
  return out;
}

}  // namespace mien
