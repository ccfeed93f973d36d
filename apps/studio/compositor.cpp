#include "compositor.h"

#include <epoxy/gl.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace mien::studio {

Compositor::Compositor() {
  glGenFramebuffers(1, &fbo_);
  glGenTextures(1, &tex_);
}

Compositor::~Compositor() {
  glDeleteFramebuffers(1, &fbo_);
  glDeleteTextures(1, &tex_);
}

void Compositor::resize(int w, int h) {
  if (w == width_ && h == height_) return;
  width_ = w, height_ = h;
  glBindTexture(GL_TEXTURE_2D, tex_);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindTexture(GL_TEXTURE_2D, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex_, 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("the window image's framebuffer is incomplete");
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  tracker_.invalidate();
}

std::vector<PixelRect> Compositor::draw(ImDrawData* dd, std::vector<PixelRect> extra, const float bg[3],
                                        const char* timed_owner) {
  const int w = static_cast<int>(dd->DisplaySize.x * dd->FramebufferScale.x);
  const int h = static_cast<int>(dd->DisplaySize.y * dd->FramebufferScale.y);
  timed_ms_ = 0;
  if (w <= 0 || h <= 0) return {};
  resize(w, h);
  std::vector<PixelRect> rects = tracker_.update(*dd);
  for (PixelRect& r : extra) {
    r.x0 = std::max(r.x0, 0), r.y0 = std::max(r.y0, 0), r.x1 = std::min(r.x1, w), r.y1 = std::min(r.y1, h);
    rects.push_back(r);
  }
  rects = merge_rects(std::move(rects));
  if (rects.empty()) return rects;
  int timed = -1;
  for (int l = 0; timed_owner && l < dd->CmdListsCount && timed < 0; ++l)
    if (dd->CmdLists[l]->_OwnerName && std::strstr(dd->CmdLists[l]->_OwnerName, timed_owner)) timed = l;

  // Each command's clip rectangle narrowed to the redrawn rectangle (the backend skips empty ones).
  std::vector<ImVec4> saved;
  for (int l = 0; l < dd->CmdListsCount; ++l)
    for (const ImDrawCmd& c : dd->CmdLists[l]->CmdBuffer) saved.push_back(c.ClipRect);
  auto render_lists = [&](int first, int count) {
    if (count <= 0) return;
    ImDrawData part = *dd;
    part.CmdLists = dd->CmdLists + first;
    part.CmdListsCount = count;
    ImGui_ImplOpenGL3_RenderDrawData(&part);
  };
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glEnable(GL_SCISSOR_TEST);
  for (const PixelRect& r : rects) {
    glViewport(0, 0, w, h);
    glScissor(r.x0, h - r.y1, r.x1 - r.x0, r.y1 - r.y0);
    glClearColor(bg[0], bg[1], bg[2], 1);
    glClear(GL_COLOR_BUFFER_BIT);
    const ImVec2 o = dd->DisplayPos, s = dd->FramebufferScale;
    const ImVec4 rr(o.x + r.x0 / s.x, o.y + r.y0 / s.y, o.x + r.x1 / s.x, o.y + r.y1 / s.y);
    size_t k = 0;
    for (int l = 0; l < dd->CmdListsCount; ++l)
      for (ImDrawCmd& c : dd->CmdLists[l]->CmdBuffer) {
        const ImVec4& a = saved[k++];
        c.ClipRect = ImVec4(std::max(a.x, rr.x), std::max(a.y, rr.y), std::min(a.z, rr.z), std::min(a.w, rr.w));
      }
    if (timed < 0) {
      render_lists(0, dd->CmdListsCount);
    } else {  // timing (--report-timing): the one list finished apart from the others
      render_lists(0, timed);
      glFinish();
      const auto t0 = std::chrono::steady_clock::now();
      render_lists(timed, 1);
      glFinish();
      timed_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      render_lists(timed + 1, dd->CmdListsCount - timed - 1);
    }
    glEnable(GL_SCISSOR_TEST);
  }
  size_t k = 0;
  for (int l = 0; l < dd->CmdListsCount; ++l)
    for (ImDrawCmd& c : dd->CmdLists[l]->CmdBuffer) c.ClipRect = saved[k++];
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return rects;
}

void Compositor::present() {
  if (width_ <= 0 || height_ <= 0) return;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glDisable(GL_SCISSOR_TEST);
  glBlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

std::vector<unsigned char> Compositor::read_pixels() const {
  std::vector<unsigned char> px(static_cast<size_t>(width_) * height_ * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  return px;
}

}  // namespace mien::studio
