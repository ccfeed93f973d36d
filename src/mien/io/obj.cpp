#include "mien/io/obj.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>
#include <vector>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {
namespace {

struct LineParser {
  const char* p;
  const char* end;
  const std::string& name;
  int line;

  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInput(name + ":" + std::to_string(line) + ": " + what);
  }
  void skip_ws() {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  }
  bool at_end() {
    skip_ws();
    return p >= end;
  }
  double number() {
    skip_ws();
    double v = 0;
    auto [q, ec] = std::from_chars(p, end, v);
    if (ec != std::errc()) fail("expected a number");
    p = q;
    return v;
  }
  // One face corner "v", "v/vt", "v//vn" or "v/vt/vn"; OBJ ids are 1-based, negatives relative.
  void corner(int nv, int nuv, int& v, int& vt) {
    skip_ws();
    long a = 0;
    auto [q, ec] = std::from_chars(p, end, a);
    if (ec != std::errc()) fail("bad face corner");
    p = q;
    vt = -1;
    if (p < end && *p == '/') {
      ++p;
      if (p < end && *p != '/') {
        long b = 0;
        auto [q2, ec2] = std::from_chars(p, end, b);
        if (ec2 != std::errc()) fail("bad texture index");
        p = q2;
        // Range-check in 64 bits before narrowing: 4294967297 must not wrap to 1.
        const long t = b < 0 ? nuv + b : b - 1;
        if (t < 0 || t >= nuv) fail("texture index " + std::to_string(b) + " out of range");
        vt = static_cast<int>(t);
      }
      if (p < end && *p == '/') {  // normal index: read and ignore
        ++p;
        long c = 0;
        auto [q3, ec3] = std::from_chars(p, end, c);
        if (ec3 == std::errc()) p = q3;
      }
    }
    const long w = a < 0 ? nv + a : a - 1;
    if (w < 0 || w >= nv) fail("vertex index " + std::to_string(a) + " out of range");
    v = static_cast<int>(w);
    if (p < end && *p != ' ' && *p != '\t' && *p != '\r') fail("bad face corner");
  }
};

}  // namespace

Eigen::MatrixXi Mesh::triangles() const { return triangles(0, num_faces()); }

Eigen::MatrixXi Mesh::triangles(int first, int last) const {
  int nt = 0;
  for (int f = first; f < last; ++f) nt += face_start[f + 1] - face_start[f] - 2;
  Eigen::MatrixXi T(nt, 3);
  int t = 0;
  for (int f = first; f < last; ++f) {
    const int s = face_start[f], n = face_start[f + 1] - s;
    for (int k = 1; k + 1 < n; ++k) T.row(t++) << corner_v[s], corner_v[s + k], corner_v[s + k + 1];
  }
  return T;
}

Mesh parse_obj(const std::string& text, const std::string& name) {
  Mesh m;
  std::vector<double> pos, uv;
  pos.reserve(1 << 17);
  const char* p = text.data();
  const char* end = p + text.size();
  int line = 0;
  while (p < end) {
    const char* eol = static_cast<const char*>(memchr(p, '\n', end - p));
    if (!eol) eol = end;
    ++line;
    LineParser lp{p, eol, name, line};
    lp.skip_ws();
    if (lp.p + 1 < eol && lp.p[0] == 'v' && (lp.p[1] == ' ' || lp.p[1] == '\t')) {
      lp.p += 2;
      for (int k = 0; k < 3; ++k) pos.push_back(lp.number());
    } else if (lp.p + 2 < eol && lp.p[0] == 'v' && lp.p[1] == 't' && lp.p[2] == ' ') {
      lp.p += 3;
      uv.push_back(lp.number());
      uv.push_back(lp.number());
    } else if (lp.p + 1 < eol && lp.p[0] == 'f' && lp.p[1] == ' ') {
      lp.p += 2;
      const int nv = static_cast<int>(pos.size() / 3), nuv = static_cast<int>(uv.size() / 2);
      int count = 0;
      while (!lp.at_end()) {
        int v, vt;
        lp.corner(nv, nuv, v, vt);
        m.corner_v.push_back(v);
        m.corner_uv.push_back(vt);
        ++count;
      }
      if (count < 3) lp.fail("face with fewer than 3 corners");
      m.face_start.push_back(static_cast<int>(m.corner_v.size()));
    } else if (std::string_view(lp.p, eol - lp.p).starts_with("usemtl")) {
      std::string mat(lp.p + 6, eol);
      while (!mat.empty() && (mat.front() == ' ' || mat.front() == '\t')) mat.erase(0, 1);
      while (!mat.empty() && (mat.back() == '\r' || mat.back() == ' ')) mat.pop_back();
      m.groups.push_back({mat, m.num_faces()});
    } else if (std::string_view(lp.p, eol - lp.p).starts_with("mtllib")) {
      std::string lib(lp.p + 6, eol);
      while (!lib.empty() && (lib.front() == ' ' || lib.front() == '\t')) lib.erase(0, 1);
      while (!lib.empty() && (lib.back() == '\r' || lib.back() == ' ')) lib.pop_back();
      m.mtllib = lib;
    }
    p = eol + 1;
  }
  if (pos.empty()) throw InvalidInput(name + ": no vertices (not an OBJ file?)");
  m.V = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(pos.data(),
                                                                              pos.size() / 3, 3);
  if (!uv.empty())
    m.UV = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(uv.data(),
                                                                                uv.size() / 2, 2);
  return m;
}

Mesh read_obj(const std::string& path) { return parse_obj(read_file(path), path); }

namespace {
// The first line of every .mtl write_obj writes: the one kind it may replace.
constexpr std::string_view kMtlMark = "# written by mien";

bool written_by_mien(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(kMtlMark.size(), '\0');
  return in.read(head.data(), static_cast<std::streamsize>(head.size())) && head == kMtlMark;
}

// OBJ and MTL names end at whitespace (`mtllib a b.mtl` names two files, `usemtl a b` one material a).
std::string one_word(std::string s) {
  for (char& c : s)
    if (std::isspace(static_cast<unsigned char>(c))) c = '_';
  return s;
}
}  // namespace

void refuse_foreign_mtl(const std::string& mtl_path, const std::string& used_by) {
  namespace fs = std::filesystem;
  // An .mtl we did not write (the user's, another exporter's) is never replaced: refuse before
  // writing anything rather than lose it or leave an OBJ naming someone else's materials.
  std::error_code ec;
  if (fs::exists(fs::symlink_status(mtl_path, ec)) && !written_by_mien(mtl_path))
    throw InvalidInput(mtl_path + ": exists and was not written by mien; not replacing it (move it, "
                       "or write " + fs::path(used_by).filename().string() + " elsewhere)");
}

std::string check_obj_writable(const std::string& path, const Mesh& mesh) {
  namespace fs = std::filesystem;
  if (!mesh.mtllib.empty() || mesh.groups.empty()) return {};
  const std::string mtl_path = (fs::path(path).parent_path() / one_word(fs::path(path).stem().string() + ".mtl")).string();
  refuse_foreign_mtl(mtl_path, path);
  return mtl_path;
}

std::string write_obj(const std::string& path, const Mesh& mesh, const Eigen::MatrixXd& Vin) {
  const Eigen::MatrixXd& V = Vin.size() ? Vin : mesh.V;
  if (V.rows() != mesh.V.rows() || V.cols() != 3)
    throw InvalidInput(path + ": vertex count does not match the mesh");
  // Material groups with no .mtl (a glTF's or FBX's materials, e.g. Blender's "Default OBJ"): a
  // .mtl beside the OBJ names each, or importers warn (assimp) or drop them; names made one word.
  const bool own_mtl = mesh.mtllib.empty() && !mesh.groups.empty();
  const auto material = [&](const std::string& name) {
    return own_mtl ? one_word(name.empty() ? "default" : name) : name;
  };
  const std::string mtl_path = check_obj_writable(path, mesh);
  const std::string mtllib = own_mtl ? std::filesystem::path(mtl_path).filename().string() : mesh.mtllib;
  if (own_mtl) {
    namespace fs = std::filesystem;
    std::string mtl = std::string(kMtlMark) + ": the materials of " + fs::path(path).filename().string() + "\n";
    std::vector<std::string> seen;
    for (const auto& g : mesh.groups) {
      const std::string name = material(g.material);
      if (std::find(seen.begin(), seen.end(), name) != seen.end()) continue;
      seen.push_back(name);
      mtl += "newmtl " + name + "\nKa 0 0 0\nKd 0.8 0.8 0.8\nKs 0 0 0\nillum 1\n";
    }
    write_file_atomic(mtl_path, mtl);
  }
  write_file_atomic(path, [&](std::ostream& o) {
    std::string buf;
    buf.reserve(1 << 22);
    char tmp[128];
    buf += "# written by mien\n";
    if (!mtllib.empty()) buf += "mtllib " + mtllib + "\n";
    for (int i = 0; i < V.rows(); ++i) {
      int n = std::snprintf(tmp, sizeof tmp, "v %.6g %.6g %.6g\n", V(i, 0), V(i, 1), V(i, 2));
      buf.append(tmp, n);
    }
    for (int i = 0; i < mesh.UV.rows(); ++i) {
      int n = std::snprintf(tmp, sizeof tmp, "vt %.6g %.6g\n", mesh.UV(i, 0), mesh.UV(i, 1));
      buf.append(tmp, n);
    }
    size_t g = 0;
    for (int f = 0; f < mesh.num_faces(); ++f) {
      while (g < mesh.groups.size() && mesh.groups[g].first_face == f)
        buf += "usemtl " + material(mesh.groups[g++].material) + "\n";
      buf += 'f';
      for (int c = mesh.face_start[f]; c < mesh.face_start[f + 1]; ++c) {
        int n = mesh.corner_uv[c] >= 0
                    ? std::snprintf(tmp, sizeof tmp, " %d/%d", mesh.corner_v[c] + 1, mesh.corner_uv[c] + 1)
                    : std::snprintf(tmp, sizeof tmp, " %d", mesh.corner_v[c] + 1);
        buf.append(tmp, n);
      }
      buf += '\n';
    }
    o.write(buf.data(), buf.size());
  });
  return mtl_path;
}

}  // namespace mien
