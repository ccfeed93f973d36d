// Writes the fuzz targets' seed corpora from the default data: a small real database (the
// first frames of one take), the head of a take, portraits of real frames, a patch of the face
// mesh, the layouts and a real session. Usage: fuzz_seeds DATA LAYOUTS OUT.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "mien/database/database.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/portrait_csv.h"
#include "mien/core/image.h"
#include "mien/landmarks/exif.h"

#include <stb_image_write.h>

#include <cctype>
#include <cstring>

namespace fs = std::filesystem;
using namespace mien;

namespace {
void put(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: fuzz_seeds DATA LAYOUTS OUT\n";
    return 2;
  }
  const std::string data = argv[1], layouts = argv[2];
  const fs::path out = argv[3];
  try {
    const FaceKit kit = FaceKit::load(data + "/ICT-FaceKit/FaceXModel", 4);
    const Layout m = read_layout(layouts + "/markers.csv"), p = read_layout(layouts + "/portrait.csv");
    const std::string take_path = data + "/LiveLinkFace-takes/apfel.csv.gz";
    const std::string take_text = read_file(take_path);

    // Live Link: the header and the first 12 rows (drop-outs included when there are some).
    size_t cut = 0;
    for (int lines = 0; lines < 13 && cut != std::string::npos; ++lines) cut = take_text.find('\n', cut + 1);
    put(out / "livelink/apfel_head.csv", take_text.substr(0, cut == std::string::npos ? take_text.size() : cut + 1));

    // A database of the take's first 40 frames: the payload after the 24-byte header (the
    // harness writes the header and checksum itself).
    Take take = parse_livelink(take_text, take_path);
    const int n = std::min<int>(40, static_cast<int>(take.weights.rows()));
    take.weights = take.weights.topRows(n).eval();
    take.timecodes.resize(n);
    const Database db = build_database(kit, m, p, frames_from_take(kit, m, p, take), {6});
    const fs::path tmp = out / "tmp.db";
    save_database(tmp.string(), db);
    put(out / "database/apfel40.bin", read_file(tmp.string()).substr(24));
    fs::remove(tmp);

    // Portraits of 5 real frames.
    const fs::path pc = out / "portrait_csv/apfel5.csv";
    fs::create_directories(pc.parent_path());
    write_portraits(pc.string(), db.frames.portraits.topRows(5));

    // The face mesh's first 400 vertices and the faces among them, with UVs when they fit.
    const Mesh& mesh = kit.neutral();
    std::string obj = "mtllib m.mtl\n";
    const int nv = 400;
    for (int i = 0; i < nv; ++i)
      obj += "v " + std::to_string(mesh.V(i, 0)) + " " + std::to_string(mesh.V(i, 1)) + " " + std::to_string(mesh.V(i, 2)) + "\n";
    for (int i = 0; i < std::min<int>(nv, static_cast<int>(mesh.UV.rows())); ++i)
      obj += "vt " + std::to_string(mesh.UV(i, 0)) + " " + std::to_string(mesh.UV(i, 1)) + "\n";
    obj += "usemtl skin\n";
    for (int f = 0; f < mesh.num_faces(); ++f) {
      bool in = true;
      for (int c = mesh.face_start[f]; c < mesh.face_start[f + 1]; ++c)
        in = in && mesh.corner_v[c] < nv && mesh.corner_uv[c] < nv;
      if (!in) continue;
      obj += "f";
      for (int c = mesh.face_start[f]; c < mesh.face_start[f + 1]; ++c)
        obj += " " + std::to_string(mesh.corner_v[c] + 1) + (mesh.corner_uv[c] >= 0 ? "/" + std::to_string(mesh.corner_uv[c] + 1) : "");
      obj += "\n";
    }
    put(out / "obj/face_patch.obj", obj);

    // The patch as mien's glTF: one morph target (a jaw-ish offset) and a two-key animation.
    GltfMesh g = gltf_mesh_from_obj(parse_obj(obj, "patch.obj"));
    g.target_names = {"jawOpen"};
    g.targets = {Eigen::MatrixXd::Constant(g.V.rows(), 3, 0.1)};
    g.weights = Eigen::VectorXd::Constant(1, 0.5);
    g.animation.times = Eigen::Vector2d(0.0, 1.0);
    g.animation.weights = Eigen::MatrixXd::Identity(2, 1);
    put(out / "gltf/face_patch.glb", gltf_binary(g));
    g.animation.times.resize(0);
    put(out / "gltf/face_patch_dense.glb", gltf_binary(g, {.sparse = false}));

    // The float32 vertex file: 3 poses of 3 vertices (the harness's first byte 11 = 3 vertices).
    std::string f32(1, static_cast<char>(11));
    for (int k = 0; k < 27; ++k) {
      const float v = static_cast<float>(mesh.V(k / 3, k % 3));
      f32.append(reinterpret_cast<const char*>(&v), 4);
    }
    put(out / "vertices_f32/three_poses.bin", f32);

    // A session on the neutral portrait with two faces, as the studio saves it.
    nlohmann::json session = {
        {"format", "mien-studio-session"},
        {"version", 1},
        {"portrait", std::vector<double>(db.neutral_portrait.data(), db.neutral_portrait.data() + db.neutral_portrait.size())},
        {"faces", {{{"name", "default"}, {"identity", nlohmann::json::array()}}, {{"name", "b"}, {"identity", {0.5, -1.0, 0.25}}}}},
        {"toggles", {{"propagation", true}, {"symmetric", false}, {"show_neighbors", false}, {"wireframe", false},
                     {"show_markers", false}, {"outline", true}, {"deformer", "blendshapes"}, {"solver", "refine"}}},
        {"camera", {{"target", {0.0, 1.5, 0.0}}, {"yaw", 0.1}, {"pitch", -0.05}, {"distance", 60.0}}}};
    put(out / "session/two_faces.json", session.dump(1) + "\n");
    // The same with a reference photo (68 landmarks on a 512×512 image, two placed by hand).
    std::vector<double> lm;
    for (int i = 0; i < 68; ++i) lm.insert(lm.end(), {100.0 + 4.0 * i, 150.0 + 2.5 * (i % 17)});
    session["photo"] = {{"path", "/tmp/photo.png"}, {"landmarks", lm}, {"placed", {57, 66}}, {"opacity", 0.45}, {"show", true}};
    put(out / "session/with_photo.json", session.dump(1) + "\n");

    // Keys (mien animate --keys): the take's first frames as weights keys, by ARKit name in
    // both spellings and all three interpolations, and a portrait key (the neutral portrait).
    {
      nlohmann::json keys = nlohmann::json::array();
      const char* interp[] = {"cubic", "linear", "step"};
      for (int r = 0; r < 6 && r < take.weights.rows(); ++r) {
        nlohmann::json w = nlohmann::json::object();
        for (Eigen::Index c = 0; c < take.weights.cols(); c += 3) {
          std::string name = arkit_names()[c];
          if (r % 2) name[0] = static_cast<char>(std::tolower(name[0]));  // camelCase
          w[name] = take.weights(r, c);
        }
        keys.push_back({{"time", 0.25 * r}, {"weights", w}, {"interp", interp[r % 3]}});
      }
      put(out / "keys/apfel6.json", nlohmann::json{{"keys", keys}}.dump(1) + "\n");
      nlohmann::json pk = {{"time", 0.0},
                           {"portrait", std::vector<double>(db.neutral_portrait.data(),
                                                            db.neutral_portrait.data() + db.neutral_portrait.size())}};
      put(out / "keys/portrait.json", nlohmann::json{{"keys", {pk, {{"time", 1.5}, {"weights", {{"JawOpen", 0.5}}}}}}}.dump() + "\n");
    }

    // Images (mien photo): the neutral portrait's points on a 64×48 picture, in every format
    // stb writes, and a binary PPM.
    {
      RgbImage im(64, 48, 200);
      const Eigen::RowVectorXd& np = db.neutral_portrait;
      const double x0 = np(Eigen::seq(0, Eigen::last, 2)).minCoeff(), x1 = np(Eigen::seq(0, Eigen::last, 2)).maxCoeff();
      const double y0 = np(Eigen::seq(1, Eigen::last, 2)).minCoeff(), y1 = np(Eigen::seq(1, Eigen::last, 2)).maxCoeff();
      for (Eigen::Index i = 0; i + 1 < np.size(); i += 2) {
        const int x = static_cast<int>(4 + 55 * (np(i) - x0) / (x1 - x0)), y = static_cast<int>(43 - 39 * (np(i + 1) - y0) / (y1 - y0));
        std::uint8_t* px = im.at(x, y);
        px[0] = 30, px[1] = 20, px[2] = static_cast<std::uint8_t>(i);
      }
      auto sink = [](void* ctx, void* d, int n) { static_cast<std::string*>(ctx)->append(static_cast<const char*>(d), n); };
      std::string png, jpg, bmp, tga;
      stbi_write_png_to_func(sink, &png, im.width, im.height, 3, im.rgb.data(), im.width * 3);
      stbi_write_jpg_to_func(sink, &jpg, im.width, im.height, 3, im.rgb.data(), 80);
      stbi_write_bmp_to_func(sink, &bmp, im.width, im.height, 3, im.rgb.data());
      stbi_write_tga_to_func(sink, &tga, im.width, im.height, 3, im.rgb.data());
      put(out / "image/portrait.png", png);
      put(out / "image/portrait.jpg", jpg);
      put(out / "image/portrait.bmp", bmp);
      put(out / "image/portrait.tga", tga);
      // A phone's JPEGs and PNGs: each EXIF orientation, both byte orders (fuzz_exif reads the same).
      for (int o = 1; o <= 8; ++o)
        for (const bool big : {false, true}) {
          const std::string tagged = jpeg_with_orientation(jpg, o, big);
          const std::string name = "portrait-exif" + std::to_string(o) + (big ? "-mm" : "-ii") + ".jpg";
          put(out / "image" / name, tagged);
          put(out / "exif" / name, tagged);
          // And a PNG's eXIf chunk (fuzz_exif and fuzz_image read it too).
          const std::string png_name = "portrait-exif" + std::to_string(o) + (big ? "-mm" : "-ii") + ".png";
          const std::string png_tagged = png_with_orientation(png, o, big);
          put(out / "image" / png_name, png_tagged);
          put(out / "exif" / png_name, png_tagged);
        }
      put(out / "image/portrait.ppm", "P6\n64 48\n255\n" + std::string(im.rgb.begin(), im.rgb.end()));
    }

    // Mesh import: the first byte picks the reader (fuzz_import.cpp): 0 .glb, 1 .gltf, 2 .obj,
    // 3 .ply, 4 .stl; each holds the face patch.
    {
      GltfMesh gm = gltf_mesh_from_obj(parse_obj(obj, "patch.obj"));
      gm.target_names = {"jawOpen", "eyeBlinkLeft"};
      gm.targets = {Eigen::MatrixXd::Constant(gm.V.rows(), 3, 0.1), Eigen::MatrixXd::Constant(gm.V.rows(), 3, -0.05)};
      gm.weights = Eigen::VectorXd::Zero(2);
      const std::string glb = gltf_binary(gm);
      put(out / "import/patch.glb", std::string(1, '\0') + glb);
      // The same as .gltf: the GLB's JSON with its binary chunk as a base64 data URI.
      auto u32 = [&](size_t at) { uint32_t v; std::memcpy(&v, glb.data() + at, 4); return static_cast<size_t>(v); };
      const size_t jl = u32(12);
      nlohmann::json gj = nlohmann::json::parse(glb.substr(20, jl));
      const std::string bin = glb.substr(20 + jl + 8, u32(20 + jl));
      static const char* b64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
      std::string enc;
      for (size_t i = 0; i < bin.size(); i += 3) {
        const uint32_t n = (static_cast<uint8_t>(bin[i]) << 16) | (i + 1 < bin.size() ? static_cast<uint8_t>(bin[i + 1]) << 8 : 0) |
                           (i + 2 < bin.size() ? static_cast<uint8_t>(bin[i + 2]) : 0);
        enc += b64[(n >> 18) & 63];
        enc += b64[(n >> 12) & 63];
        enc += i + 1 < bin.size() ? b64[(n >> 6) & 63] : '=';
        enc += i + 2 < bin.size() ? b64[n & 63] : '=';
      }
      gj["buffers"][0]["uri"] = "data:application/octet-stream;base64," + enc;
      put(out / "import/patch.gltf", std::string(1, '\1') + gj.dump());
      put(out / "import/patch.obj", std::string(1, '\2') + obj);
      const Mesh pm = parse_obj(obj, "patch.obj");
      std::string ply = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(pm.V.rows()) +
                        "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                        std::to_string(pm.num_faces()) + "\nproperty list uchar int vertex_indices\nend_header\n";
      for (Eigen::Index i = 0; i < pm.V.rows(); ++i)
        ply += std::to_string(pm.V(i, 0)) + " " + std::to_string(pm.V(i, 1)) + " " + std::to_string(pm.V(i, 2)) + "\n";
      std::string stl = "solid patch\n";
      for (int f = 0; f < pm.num_faces(); ++f) {
        const int b = pm.face_start[f], e = pm.face_start[f + 1];
        ply += std::to_string(e - b);
        for (int c = b; c < e; ++c) ply += " " + std::to_string(pm.corner_v[c]);
        ply += "\n";
        if (f < 60) {
          stl += "facet normal 0 0 1\nouter loop\n";
          for (int c = b; c < b + 3 && c < e; ++c)
            stl += "vertex " + std::to_string(pm.V(pm.corner_v[c], 0)) + " " + std::to_string(pm.V(pm.corner_v[c], 1)) + " " +
                   std::to_string(pm.V(pm.corner_v[c], 2)) + "\n";
          stl += "endloop\nendfacet\n";
        }
      }
      put(out / "import/patch.ply", std::string(1, '\3') + ply);
      put(out / "import/patch.stl", std::string(1, '\4') + stl + "endsolid patch\n");
    }
  } catch (const std::exception& e) {
    std::cerr << "fuzz_seeds: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
