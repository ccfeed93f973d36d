#include "renderer.h"

#include <epoxy/gl.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mien/core/errors.h"

namespace mien::studio {

namespace {

const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_color;
uniform mat4 u_mvp;
uniform float u_point_size;
uniform float u_depth_bias;
out vec3 v_normal;
out vec3 v_pos;
out vec3 v_color;
void main() {
  v_normal = a_normal;
  v_pos = a_pos;
  v_color = a_color;
  gl_Position = u_mvp * vec4(a_pos, 1.0);
  gl_Position.z -= u_depth_bias * gl_Position.w;
  gl_PointSize = u_point_size;
}
)";

const char* kFragment = R"(#version 330 core
in vec3 v_normal;
in vec3 v_pos;
in vec3 v_color;
uniform vec3 u_eye;
uniform vec4 u_flat;   // a > 0: flat colour (wireframe, markers)
uniform int u_round;   // 1: round points
out vec4 frag;
void main() {
  if (u_round == 1 && length(gl_PointCoord - vec2(0.5)) > 0.5) discard;
  if (u_flat.a > 0.0) { frag = u_flat; return; }
  vec3 n = normalize(v_normal);
  vec3 v = normalize(u_eye - v_pos);
  if (dot(n, v) < 0.0) n = -n;
  // Key light from the upper left of the viewer, a cool fill from the right, a rim from behind.
  vec3 fwd = -v;
  vec3 right = normalize(cross(fwd, vec3(0.0, 1.0, 0.0)));
  vec3 up = cross(right, fwd);
  vec3 key = normalize(-0.55 * right + 0.6 * up + v);
  vec3 fill = normalize(0.8 * right + 0.1 * up + 0.6 * v);
  float dk = max(dot(n, key), 0.0);
  float df = max(dot(n, fill), 0.0);
  float wrap = 0.5 * (dot(n, key) + 1.0);
  vec3 h = normalize(key + v);
  float spec = pow(max(dot(n, h), 0.0), 40.0) * 0.18;
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.25;
  vec3 c = v_color * (0.16 + 0.62 * dk + 0.12 * wrap) + v_color * vec3(0.55, 0.62, 0.75) * 0.22 * df;
  c += vec3(spec) + vec3(0.55, 0.6, 0.7) * rim;
  frag = vec4(pow(c, vec3(1.0 / 1.1)), 1.0);
}
)";

const char* kBgVertex = R"(#version 330 core
out float v_t;
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  v_t = p.y * 0.5 + 0.5;
  gl_Position = vec4(p, 0.999, 1.0);
}
)";

const char* kBgFragment = R"(#version 330 core
in float v_t;
out vec4 frag;
void main() {
  vec3 bottom = vec3(0.115, 0.12, 0.135), top = vec3(0.23, 0.245, 0.28);
  frag = vec4(mix(bottom, top, clamp(v_t, 0.0, 1.0)), 1.0);
}
)";

unsigned compile(GLenum type, const char* src) {
  const unsigned sh = glCreateShader(type);
  glShaderSource(sh, 1, &src, nullptr);
  glCompileShader(sh);
  int ok = 0;
  glGetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(sh, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("shader compile failed: ") + log);
  }
  return sh;
}

unsigned link(const char* vs, const char* fs) {
  const unsigned p = glCreateProgram();
  const unsigned a = compile(GL_VERTEX_SHADER, vs), b = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, a);
  glAttachShader(p, b);
  glLinkProgram(p);
  glDeleteShader(a);
  glDeleteShader(b);
  int ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("shader link failed: ") + log);
  }
  return p;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Renderer::GeometryGL::GeometryGL(FaceGeometry g) : geo(std::move(g)) {
  glGenBuffers(1, &color_vbo);
  glBindBuffer(GL_ARRAY_BUFFER, color_vbo);
  glBufferData(GL_ARRAY_BUFFER, geo.colors.size() * sizeof(float), geo.colors.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &ebo);
  glGenBuffers(1, &marker_ebo);
  // The element buffers are bound per VAO later; upload through GL_ARRAY_BUFFER to stay VAO-neutral.
  glBindBuffer(GL_ARRAY_BUFFER, ebo);
  glBufferData(GL_ARRAY_BUFFER, geo.tris.size() * sizeof(int), geo.tris.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ARRAY_BUFFER, marker_ebo);
  glBufferData(GL_ARRAY_BUFFER, geo.marker_ids.size() * sizeof(unsigned), geo.marker_ids.data(), GL_STATIC_DRAW);
  lod_ebos.resize(geo.lods.size());
  if (!lod_ebos.empty()) glGenBuffers(static_cast<int>(lod_ebos.size()), lod_ebos.data());
  for (size_t l = 0; l < geo.lods.size(); ++l) {
    glBindBuffer(GL_ARRAY_BUFFER, lod_ebos[l]);
    glBufferData(GL_ARRAY_BUFFER, geo.lods[l].size() * sizeof(int), geo.lods[l].data(), GL_STATIC_DRAW);
  }
  glBindBuffer(GL_ARRAY_BUFFER, 0);
}

Renderer::GeometryGL::~GeometryGL() {
  glDeleteBuffers(1, &color_vbo);
  glDeleteBuffers(1, &ebo);
  glDeleteBuffers(1, &marker_ebo);
  if (!lod_ebos.empty()) glDeleteBuffers(static_cast<int>(lod_ebos.size()), lod_ebos.data());
}

Renderer::Renderer(const FaceKit& kit, const Layout& markers, int msaa, bool cull, float interactive_scale,
                   float interactive_lod)
    : msaa_(msaa),
      cull_(cull),
      interactive_scale_(std::clamp(interactive_scale, 0.05f, 1.0f)),
      interactive_lod_(std::clamp(interactive_lod, 0.01f, 1.0f)) {
  kit_ = std::make_shared<GeometryGL>(FaceGeometry::of_kit(kit, markers, interactive_lod_));
  program_ = link(kVertex, kFragment);
  {  // The faces' own program: no discard (the round points' only), so llvmpipe tests depth
     // before shading and skips hidden fragments (teeth behind the lips, the far eye shells).
    std::string f = kFragment;
    const std::string point_discard = "  if (u_round == 1 && length(gl_PointCoord - vec2(0.5)) > 0.5) discard;\n";
    f.erase(f.find(point_discard), point_discard.size());
    surface_program_ = link(kVertex, f.c_str());
  }
  bg_program_ = link(kBgVertex, kBgFragment);
  glGenVertexArrays(1, &bg_vao_);

  glGenFramebuffers(1, &fbo_);
  glGenTextures(1, &color_tex_);
  glGenRenderbuffers(1, &depth_rb_);
  if (msaa_ > 1) {
    glGenFramebuffers(1, &ms_fbo_);
    glGenRenderbuffers(1, &ms_color_rb_);
    glGenRenderbuffers(1, &ms_depth_rb_);
  }
  resize(64, 64);
}

Renderer::~Renderer() {
  for (Slot& sl : slots_) {
    glDeleteVertexArrays(1, &sl.vao);
    glDeleteBuffers(1, &sl.vbo);
    glDeleteVertexArrays(1, &sl.lod_vao);
    glDeleteBuffers(1, &sl.lod_vbo);
    glDeleteBuffers(1, &sl.front_ebo);
  }
  slots_.clear();
  characters_.clear();
  kit_.reset();
  glDeleteVertexArrays(1, &bg_vao_);
  glDeleteProgram(program_);
  glDeleteProgram(surface_program_);
  glDeleteProgram(bg_program_);
  glDeleteFramebuffers(1, &fbo_);
  glDeleteTextures(1, &color_tex_);
  glDeleteRenderbuffers(1, &depth_rb_);
  if (ms_fbo_) {
    glDeleteFramebuffers(1, &ms_fbo_);
    glDeleteRenderbuffers(1, &ms_color_rb_);
    glDeleteRenderbuffers(1, &ms_depth_rb_);
  }
}

void Renderer::resize(int w, int h) {
  if (w == width_ && h == height_) return;
  width_ = w, height_ = h;
  glBindTexture(GL_TEXTURE_2D, color_tex_);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_rb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_tex_, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("the faces' framebuffer is incomplete");
  if (ms_fbo_) {
    glBindRenderbuffer(GL_RENDERBUFFER, ms_color_rb_);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, msaa_, GL_RGBA8, w, h);
    glBindRenderbuffer(GL_RENDERBUFFER, ms_depth_rb_);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, msaa_, GL_DEPTH_COMPONENT24, w, h);
    glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, ms_color_rb_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, ms_depth_rb_);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("the faces' multisampled framebuffer is incomplete");
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);
}

void Renderer::rebuild_slots(const AppState& s) {
  for (Slot& sl : slots_) {
    glDeleteVertexArrays(1, &sl.vao);
    glDeleteBuffers(1, &sl.vbo);
    glDeleteVertexArrays(1, &sl.lod_vao);
    glDeleteBuffers(1, &sl.lod_vbo);
    glDeleteBuffers(1, &sl.front_ebo);
  }
  slots_.clear();
  std::map<std::shared_ptr<const FaceRig>, std::shared_ptr<GeometryGL>> characters;
  for (size_t i = 0; i < s.poser->faces().size(); ++i) {
    const Face& face = s.poser->faces()[i];
    Slot sl;
    if (kit_topology(s, static_cast<int>(i))) {
      sl.gl = kit_;
    } else {  // a character: its own mesh, built once per rig
      auto it = characters_.find(face.rig);
      sl.gl = it != characters_.end() ? it->second : std::make_shared<GeometryGL>(FaceGeometry::of_rig(*face.rig, interactive_lod_));
      characters[face.rig] = sl.gl;
    }
    const int nv = sl.gl->geo.num_vertices;
    glGenBuffers(1, &sl.front_ebo);
    // Two vertex buffers: the full mesh's normals, and the decimated level's own (drawn while
    // the view moves); each brought up to date only when it is drawn.
    for (auto [vao, vbo] : {std::pair{&sl.vao, &sl.vbo}, std::pair{&sl.lod_vao, &sl.lod_vbo}}) {
      glGenVertexArrays(1, vao);
      glGenBuffers(1, vbo);
      glBindVertexArray(*vao);
      glBindBuffer(GL_ARRAY_BUFFER, *vbo);
      glBufferData(GL_ARRAY_BUFFER, 6 * nv * sizeof(float), nullptr, GL_DYNAMIC_DRAW);
      glEnableVertexAttribArray(0);
      glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
      glEnableVertexAttribArray(1);
      glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
      glBindBuffer(GL_ARRAY_BUFFER, sl.gl->color_vbo);
      glEnableVertexAttribArray(2);
      glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, sl.gl->ebo);
      glBindVertexArray(0);
    }
    upload(sl, face.posed, true);
    sl.lod_buf = sl.buf;  // a full update: update_lod then writes only what moves
    slots_.push_back(std::move(sl));
  }
  characters_ = std::move(characters);  // geometries of rigs no face holds any more go
}

void Renderer::upload(Slot& sl, const Eigen::MatrixXd& V, bool full, int level) {
  const auto t0 = std::chrono::steady_clock::now();
  if (level < 0) sl.gl->geo.update(sl.buf, sl.tri_normal, V, full);
  else sl.gl->geo.update_lod(sl.lod_buf, V, level);
  normals_ms_ += ms_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<float>& buf = level < 0 ? sl.buf : sl.lod_buf;
  glBindBuffer(GL_ARRAY_BUFFER, level < 0 ? sl.vbo : sl.lod_vbo);
  glBufferSubData(GL_ARRAY_BUFFER, 0, buf.size() * sizeof(float), buf.data());
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  upload_ms_ += ms_since(t1);
}

void Renderer::render(const AppState& s, float fb_scale, bool interactive) {
  const int full_w = std::max(1, static_cast<int>(s.faces_rect.w * fb_scale));
  const int full_h = std::max(1, static_cast<int>(s.faces_rect.h * fb_scale));
  normals_ms_ = upload_ms_ = 0;
  if (generation_ != s.poser_generation || slots_.size() != s.poser->faces().size()) {
    rebuild_slots(s);
    generation_ = s.poser_generation;
    version_ = s.pose_version;
  } else if (version_ != s.pose_version) {
    // Brought up to date where drawn below: the full normals at rest, the level's while moving.
    for (Slot& sl : slots_) sl.full_stale = sl.lod_stale = true;
    version_ = s.pose_version;
  }
  const auto t1 = std::chrono::steady_clock::now();
  // The texture still shows exactly this? Then nothing to draw (idle frames, hovering).
  const Camera& c = s.camera;
  std::vector<float> key = {float(full_w), float(full_h), c.target.x(), c.target.y(), c.target.z(), c.yaw, c.pitch,
                            c.distance, float(s.doc.toggles.wireframe), float(s.doc.toggles.show_markers),
                            float(s.pose_version & 0xffffff), float(s.poser_generation & 0xffffff), float(slots_.size())};
  draw_ms_ = 0;
  // llvmpipe's cost follows the pixels shaded and the triangles set up: while the picture changes
  // frame after frame (a drag, playback) a smaller one of decimated heads is drawn and shown
  // stretched; once it rests, the same content is drawn again at full resolution with the full
  // meshes, so a picture at rest is always the full one.
  const bool changed = key != drawn_key_;
  const bool reduce = interactive && changed && (interactive_scale_ < 1.0f || interactive_lod_ < 1.0f);
  drew_ = changed || (reduced_ && !interactive);
  if (!drew_) return;
  drawn_key_ = std::move(key);
  triangles_ = 0;
  reduced_ = reduce;
  const float res = reduce ? interactive_scale_ : 1.0f;
  const int w = reduce ? std::max(1, static_cast<int>(std::lround(full_w * res))) : full_w;
  const int h = reduce ? std::max(1, static_cast<int>(std::lround(full_h * res))) : full_h;
  resize(w, h);
  glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo_ ? ms_fbo_ : fbo_);
  glViewport(0, 0, w, h);
  glDisable(GL_SCISSOR_TEST);
  glClearColor(0.12f, 0.125f, 0.14f, 1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  // Back faces never show (the head is closed and the mouth's inside faces inward): culling them
  // halves the triangles llvmpipe sets up and shades.
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glDisable(GL_BLEND);
  glEnable(GL_PROGRAM_POINT_SIZE);
  const int n = static_cast<int>(slots_.size());
  const int uni_mvp = glGetUniformLocation(program_, "u_mvp"), uni_eye = glGetUniformLocation(program_, "u_eye");
  const int uni_flat = glGetUniformLocation(program_, "u_flat"), uni_round = glGetUniformLocation(program_, "u_round");
  const int uni_ps = glGetUniformLocation(program_, "u_point_size"), uni_bias = glGetUniformLocation(program_, "u_depth_bias");
  for (int i = 0; i < n; ++i) {
    const int x0 = i * w / n, x1 = (i + 1) * w / n;
    glViewport(x0, 0, x1 - x0, h);
    glEnable(GL_SCISSOR_TEST);
    glScissor(x0, 0, x1 - x0, h);
    glDepthMask(GL_FALSE);
    glUseProgram(bg_program_);
    glBindVertexArray(bg_vao_);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDepthMask(GL_TRUE);
    const Eigen::Matrix4f M = camera_matrix(s.camera, float(x1 - x0) / float(h));
    const Eigen::Vector3f eye = camera_eye(s.camera);
    Slot& sl = slots_[i];
    const GeometryGL& g = *sl.gl;
    const bool cull = cull_ && g.geo.cull;
    if (cull) glEnable(GL_CULL_FACE);
    else glDisable(GL_CULL_FACE);
    glUseProgram(surface_program_);
    glUniformMatrix4fv(glGetUniformLocation(surface_program_, "u_mvp"), 1, GL_FALSE, M.data());
    glUniform3f(glGetUniformLocation(surface_program_, "u_eye"), eye.x(), eye.y(), eye.z());
    glUniform4f(glGetUniformLocation(surface_program_, "u_flat"), 0, 0, 0, 0);
    glUniform1i(glGetUniformLocation(surface_program_, "u_round"), 0);
    glUniform1f(glGetUniformLocation(surface_program_, "u_point_size"), 1);
    glUniform1f(glGetUniformLocation(surface_program_, "u_depth_bias"), 0);
    // Culled: only the triangles that may face the eye go to GL (its vertex stage then skips the
    // back of the head); GL's own culling still decides, so the pixels are the same.
    // The level for the head's size in the texture being drawn: pixels per cm at the camera's
    // distance (the projection's vertical scale, the same across).
    const int lod = reduce ? g.geo.lod_for(h / (2 * std::tan(s.camera.fov_y / 2) * s.camera.distance)) : -1;
    const Eigen::MatrixXd& posed = s.poser->faces()[i].posed;
    // The finest level with the full mesh's normals (seen as large as one face is, their detail
    // hides its larger triangles); coarser ones, for heads small on screen, with their own (the
    // full normals' detail would show as blotches across their triangles).
    const bool own_normals = lod >= 1;
    if (own_normals && (sl.lod_stale || sl.lod_level != lod)) {
      upload(sl, posed, false, lod);
      sl.lod_stale = false, sl.lod_level = lod;
    } else if (!own_normals && sl.full_stale) {
      upload(sl, posed, false);
      sl.full_stale = false;
    }
    glBindVertexArray(own_normals ? sl.lod_vao : sl.vao);
    int count = static_cast<int>(lod >= 0 ? g.geo.lods[lod].size() : g.geo.tris.size());
    if (cull) {
      if (lod >= 0) g.geo.lod_front_facing(own_normals ? sl.lod_buf : sl.buf, eye, lod, sl.front);
      else g.geo.front_facing(sl.buf, sl.tri_normal, eye, sl.front);
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, sl.front_ebo);
      glBufferData(GL_ELEMENT_ARRAY_BUFFER, sl.front.size() * sizeof(unsigned), sl.front.data(), GL_STREAM_DRAW);
      count = static_cast<int>(sl.front.size());
    } else {
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, lod >= 0 ? g.lod_ebos[lod] : g.ebo);
    }
    triangles_ += count / 3;
    glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, nullptr);
    glUseProgram(program_);
    glUniformMatrix4fv(uni_mvp, 1, GL_FALSE, M.data());
    glUniform3f(uni_eye, eye.x(), eye.y(), eye.z());
    glUniform4f(uni_flat, 0, 0, 0, 0);
    glUniform1i(uni_round, 0);
    glUniform1f(uni_ps, 1);
    glUniform1f(uni_bias, 0);
    if (s.doc.toggles.wireframe) {
      glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
      glEnable(GL_BLEND);
      // The texture stays opaque (alpha 1): the window draws nothing under it (compositor.h).
      glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
      glDepthMask(GL_FALSE);
      glUniform4f(uni_flat, 0.08f, 0.10f, 0.14f, 0.35f);
      glUniform1f(uni_bias, 0.00015f);
      glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, nullptr);
      glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
      glDepthMask(GL_TRUE);
      glDisable(GL_BLEND);
    }
    if (s.doc.toggles.show_markers && !g.geo.marker_ids.empty()) {
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.marker_ebo);
      glUniform4f(uni_flat, 0.15f, 0.85f, 0.95f, 1);
      glUniform1i(uni_round, 1);
      glUniform1f(uni_ps, 7.0f * fb_scale * res);
      glUniform1f(uni_bias, 0.002f);
      glDrawElements(GL_POINTS, static_cast<int>(g.geo.marker_ids.size()), GL_UNSIGNED_INT, nullptr);
    }
    glBindVertexArray(0);
  }
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_CULL_FACE);
  if (ms_fbo_) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, ms_fbo_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo_);
    glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDisable(GL_DEPTH_TEST);
  draw_ms_ = ms_since(t1);
}

}  // namespace mien::studio
