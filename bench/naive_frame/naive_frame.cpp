// The naive reference frame for the studio's speed (issue 14): what a program that does nothing
// clever costs on this machine, measured beside mien-studio in the same run
// (bench/studio_vs_naive.sh). Every frame, for every face:
//   CPU positions of all #V vertices (rest + Σ wᵢΔEᵢ, the weights animated), area-weighted
//   normals of all vertices, one upload of the whole vertex buffer, one draw call per face,
//   no culling, per-pixel lighting;
// plus an ImGui frame of two windows: 30 buttons, and a canvas of 71 dots and 400 lines.
// The faces go side by side into the studio's 3D-view rectangle (the right 48% of the window),
// drawn with the studio's triangles (no eyelashes or occlusion shells).
// Run: xvfb-run -a -s "-screen 0 1280x800x24" build/apps/studio/mien_naive_frame --faces 4
#include <epoxy/gl.h>
// GLFW after epoxy (epoxy provides the GL declarations).
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "mien/core/paths.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"

using namespace mien;

namespace {

using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_mvp;
out vec3 v_normal;
out vec3 v_pos;
void main() { v_normal = a_normal; v_pos = a_pos; gl_Position = u_mvp * vec4(a_pos, 1.0); }
)";

// Per-pixel lighting: a key light, a fill, Blinn-Phong specular, a rim (about the studio's cost).
const char* kFragment = R"(#version 330 core
in vec3 v_normal;
in vec3 v_pos;
uniform vec3 u_eye;
out vec4 frag;
void main() {
  vec3 n = normalize(v_normal);
  vec3 v = normalize(u_eye - v_pos);
  if (dot(n, v) < 0.0) n = -n;
  vec3 key = normalize(vec3(-0.5, 0.6, 0.0) + v), fill = normalize(vec3(0.8, 0.1, 0.0) + 0.6 * v);
  float spec = pow(max(dot(n, normalize(key + v)), 0.0), 40.0) * 0.18;
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.25;
  vec3 skin = vec3(0.80, 0.62, 0.52);
  vec3 c = skin * (0.16 + 0.62 * max(dot(n, key), 0.0)) + skin * 0.2 * max(dot(n, fill), 0.0) + vec3(spec + rim);
  frag = vec4(pow(c, vec3(1.0 / 1.1)), 1.0);
}
)";

unsigned compile(GLenum type, const char* src) {
  const unsigned sh = glCreateShader(type);
  glShaderSource(sh, 1, &src, nullptr);
  glCompileShader(sh);
  int ok = 0;
  glGetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (!ok) throw std::runtime_error("shader compile failed");
  return sh;
}

Eigen::Matrix4f look_at_perspective(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, float aspect) {
  const Eigen::Vector3f f = (target - eye).normalized(), r = f.cross(Eigen::Vector3f(0, 1, 0)).normalized(),
                        u = r.cross(f);
  Eigen::Matrix4f view = Eigen::Matrix4f::Identity();
  view.block<1, 3>(0, 0) = r.transpose();
  view.block<1, 3>(1, 0) = u.transpose();
  view.block<1, 3>(2, 0) = -f.transpose();
  view(0, 3) = -r.dot(eye), view(1, 3) = -u.dot(eye), view(2, 3) = f.dot(eye);
  const float fov = 0.6f, n = 1.0f, fa = 500.0f, t = 1.0f / std::tan(fov / 2);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = t / aspect, p(1, 1) = t, p(2, 2) = (fa + n) / (n - fa), p(2, 3) = 2 * fa * n / (n - fa), p(3, 2) = -1;
  return p * view;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"mien_naive_frame: the naive reference frame for the studio's speed (see bench/studio_vs_naive.sh)"};
  int faces = 1, frames = 120, width = 1280, height = 800;
  std::string data = default_data_dir();
  cli.add_option("--faces", faces, "faces drawn side by side")->check(CLI::Range(1, 8))->capture_default_str();
  cli.add_option("--frames", frames, "frames timed (after 5 warm-up frames)")->capture_default_str();
  cli.add_option("--data", data, "data folder (face kit)")->capture_default_str();
  cli.add_option("--width", width)->capture_default_str();
  cli.add_option("--height", height)->capture_default_str();
  CLI11_PARSE(cli, argc, argv);
  try {
    const FaceKit kit = FaceKit::load(data + "/ICT-FaceKit/FaceXModel", 8);
    const Layout portrait = read_layout(default_layout_dir() + "/portrait.csv");
    const Mesh& mesh = kit.neutral();
    const int nv = kit.num_vertices();
    // The studio's triangles: skin, mouth, teeth, eyes; not the lashes and shells.
    std::vector<unsigned> tris;
    for (size_t g = 0; g < mesh.groups.size(); ++g) {
      const std::string& m = mesh.groups[g].material;
      const bool drawn = m == "M_Face" || m == "M_BackHead" || m == "M_GumsTongue" || m == "M_Teeth" ||
                         m.starts_with("M_Sclera") || m.starts_with("M_Iris");
      const int last = g + 1 < mesh.groups.size() ? mesh.groups[g + 1].first_face : mesh.num_faces();
      if (!drawn) continue;
      const Eigen::MatrixXi T = mesh.triangles(mesh.groups[g].first_face, last);
      for (Eigen::Index t = 0; t < T.rows(); ++t)
        for (int k = 0; k < 3; ++k) tris.push_back(static_cast<unsigned>(T(t, k)));
    }
    const int nt = static_cast<int>(tris.size() / 3);
    std::vector<Eigen::MatrixXd> rest;
    for (int i = 0; i < faces; ++i) {
      Eigen::VectorXd c = Eigen::VectorXd::Zero(kit.num_identities());
      if (i > 0) c(i % c.size()) = 1.5;
      rest.push_back(kit.identity_shape(c));
    }

    if (!glfwInit()) throw std::runtime_error("cannot open the display (run under xvfb-run)");
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GL_TRUE);
    GLFWwindow* win = glfwCreateWindow(width, height, "naive frame", nullptr, nullptr);
    if (!win) throw std::runtime_error("cannot create an OpenGL 3.3 window");
    glfwMakeContextCurrent(win);
    glfwSwapInterval(0);
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui_ImplGlfw_InitForOpenGL(win, true);
    ImGui_ImplOpenGL3_Init("#version 330 core");

    const unsigned prog = glCreateProgram();
    glAttachShader(prog, compile(GL_VERTEX_SHADER, kVertex));
    glAttachShader(prog, compile(GL_FRAGMENT_SHADER, kFragment));
    glLinkProgram(prog);
    unsigned vao, vbo, ebo;
    glGenVertexArrays(1, &vao);
    glGenBuffers(1, &vbo);
    glGenBuffers(1, &ebo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<size_t>(faces) * nv * 6 * sizeof(float), nullptr, GL_DYNAMIC_DRAW);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, tris.size() * sizeof(unsigned), tris.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));

    std::vector<float> buf(static_cast<size_t>(faces) * nv * 6);
    std::vector<Eigen::Vector3d> normal(nv);
    Eigen::VectorXd w = Eigen::VectorXd::Constant(kit.num_expressions(), 0.05);  // every shape in use: dense
    const int smile = std::max(0, kit.expression_index("mouthSmile_L"));
    std::vector<double> cpu, upload, raster, ui, swap, total;
    for (int frame = 0; frame < frames + 5; ++frame) {
      glfwPollEvents();
      const auto t0 = Clock::now();
      w(smile) = 0.5 + 0.5 * std::sin(0.1 * frame);  // something moves every frame
      for (int i = 0; i < faces; ++i) {
        const Eigen::MatrixXd V = kit.pose(rest[i], w);
        std::fill(normal.begin(), normal.end(), Eigen::Vector3d::Zero());
        for (int t = 0; t < nt; ++t) {
          const unsigned a = tris[3 * t], b = tris[3 * t + 1], c = tris[3 * t + 2];
          const Eigen::Vector3d pa = V.row(a).transpose(), pb = V.row(b).transpose(), pc = V.row(c).transpose();
          const Eigen::Vector3d n = (pb - pa).cross(pc - pa);
          normal[a] += n, normal[b] += n, normal[c] += n;
        }
        float* out = buf.data() + static_cast<size_t>(i) * nv * 6;
        for (int v = 0; v < nv; ++v) {
          const Eigen::Vector3d n = normal[v].normalized();
          for (int k = 0; k < 3; ++k) out[6 * v + k] = static_cast<float>(V(v, k)), out[6 * v + 3 + k] = static_cast<float>(n(k));
        }
      }
      const auto t1 = Clock::now();
      glBindBuffer(GL_ARRAY_BUFFER, vbo);
      glBufferSubData(GL_ARRAY_BUFFER, 0, buf.size() * sizeof(float), buf.data());
      const auto t2 = Clock::now();
      int fw, fh;
      glfwGetFramebufferSize(win, &fw, &fh);
      glViewport(0, 0, fw, fh);
      glClearColor(0.1f, 0.1f, 0.12f, 1);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      glEnable(GL_DEPTH_TEST);
      glDisable(GL_CULL_FACE);
      glUseProgram(prog);
      glBindVertexArray(vao);
      const int x0 = static_cast<int>(0.52 * fw), vw = fw - x0, vh = fh - 70;
      const Eigen::Vector3f target(0, 0, 0), eye(0, 2, 60);
      for (int i = 0; i < faces; ++i) {
        const int a = x0 + i * vw / faces, b = x0 + (i + 1) * vw / faces;
        glViewport(a, 35, b - a, vh);
        const Eigen::Matrix4f M = look_at_perspective(eye, target, float(b - a) / float(vh));
        glUniformMatrix4fv(glGetUniformLocation(prog, "u_mvp"), 1, GL_FALSE, M.data());
        glUniform3f(glGetUniformLocation(prog, "u_eye"), eye.x(), eye.y(), eye.z());
        glDrawElementsBaseVertex(GL_TRIANGLES, static_cast<int>(tris.size()), GL_UNSIGNED_INT, nullptr, i * nv);
      }
      glFinish();
      glDisable(GL_DEPTH_TEST);
      const auto t3 = Clock::now();
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      ImGui::SetNextWindowPos(ImVec2(0, 0));
      ImGui::SetNextWindowSize(ImVec2(0.19f * fw, float(fh)));
      ImGui::Begin("Buttons");
      for (int i = 0; i < 30; ++i) {
        ImGui::PushID(i);
        ImGui::Button("component", ImVec2(70, 40));
        if (i % 3 != 2) ImGui::SameLine();
        ImGui::PopID();
      }
      ImGui::End();
      ImGui::SetNextWindowPos(ImVec2(0.19f * fw, 0));
      ImGui::SetNextWindowSize(ImVec2(0.33f * fw, float(fh)));
      ImGui::Begin("Portrait");
      ImDrawList* dl = ImGui::GetWindowDrawList();
      const ImVec2 p0 = ImGui::GetCursorScreenPos();
      const float sc = 18.0f, cx = p0.x + 0.165f * fw, cy = p0.y + 0.45f * fh;
      std::vector<ImVec2> pts;
      for (const auto& lp : portrait.points)
        pts.push_back(ImVec2(cx + sc * float(mesh.V(lp.vertex, 0)), cy - sc * float(mesh.V(lp.vertex, 1))));
      for (int i = 0; i < 400; ++i)
        dl->AddLine(pts[i % pts.size()], pts[(7 * i + 1) % pts.size()], IM_COL32(30, 30, 40, 255), 1.5f);
      for (const ImVec2& p : pts) dl->AddCircleFilled(p, 4.0f, IM_COL32(50, 110, 200, 255), 16);
      ImGui::End();
      ImGui::Render();
      glViewport(0, 0, fw, fh);
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      glFinish();
      const auto t4 = Clock::now();
      glfwSwapBuffers(win);
      const auto t5 = Clock::now();
      if (frame < 5) continue;
      cpu.push_back(ms(t0, t1)), upload.push_back(ms(t1, t2)), raster.push_back(ms(t2, t3));
      ui.push_back(ms(t3, t4)), swap.push_back(ms(t4, t5)), total.push_back(ms(t0, t4));
    }
    const nlohmann::json j = {{"program", "naive"},
                              {"faces", faces},
                              {"frames", total.size()},
                              {"frame_ms_median", median(total)},
                              {"positions_normals_ms_median", median(cpu)},
                              {"upload_ms_median", median(upload)},
                              {"raster_3d_ms_median", median(raster)},
                              {"ui_ms_median", median(ui)},
                              {"swap_ms_median", median(swap)},
                              {"gl_renderer", reinterpret_cast<const char*>(glGetString(GL_RENDERER))}};
    std::printf("%s\n", j.dump(1).c_str());
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(win);
    glfwTerminate();
  } catch (const std::exception& e) {
    std::cerr << "mien_naive_frame: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
