#include "compositor.h"

#include <epoxy/gl.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace mien::studio {

Compositor::Compositor(Target target, std::function<void(int, int, int, int)> copy_to_front)
    : target_(copy_to_front ? target : Target::Offscreen), copy_to_front_(std::move(copy_to_front)) {
  if (target_ == Target::Offscreen) {
    glGenFramebuffers(1, &fbo_);
    glGenTextures(1, &tex_);
  }
}

Compositor::~Compositor() {
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (tex_) glDeleteTextures(1, &tex_);
}

void Compositor::resize(int w, int h) {
  if (w == width_ && h == height_) return;
  width_ = w, height_ = h;
  tracker_.invalidate();
  if (target_ == Target::BackBuffer) return;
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
}

namespace {

PixelRect intersect(const PixelRect& a, const PixelRect& b) {
  return {std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
}

void disable_blend(const ImDrawList*, const ImDrawCmd*) { glDisable(GL_BLEND); }
void enable_blend(const ImDrawList*, const ImDrawCmd*) { glEnable(GL_BLEND); }

}  // namespace

std::vector<PixelRect> Compositor::draw(ImDrawData* dd, std::vector<PixelRect> extra, const float bg[3],
                                        const char* timed_owner, ImTextureID opaque) {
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
  opaque_rects_.clear();
  if (rects.empty()) return rects;
  const ImVec2 o = dd->DisplayPos, sc = dd->FramebufferScale;
  // The opaque image: its list, its command, the whole pixels it fills.
  int image_list = -1, image_cmd = -1;
  PixelRect image{};
  for (int l = 0; opaque && l < dd->CmdListsCount && image_list < 0; ++l)
    for (int c = 0; c < dd->CmdLists[l]->CmdBuffer.Size; ++c)
      if (const ImDrawCmd& cmd = dd->CmdLists[l]->CmdBuffer[c]; !cmd.UserCallback && cmd.GetTexID() == opaque) {
        image = intersect(image_pixels(*dd->CmdLists[l], cmd, o, sc, h), PixelRect{0, 0, w, h});
        if (!image.empty()) image_list = l, image_cmd = c;
        break;
      }
  // The redrawn pixels in pieces: those the image fills (inside) and the rest.
  struct Piece {
    PixelRect r;
    bool inside;
  };
  std::vector<Piece> pieces;
  for (const PixelRect& r : rects) {
    if (image_list < 0) {
      pieces.push_back({r, false});
      continue;
    }
    for (const PixelRect& p : subtract_rect(r, image)) pieces.push_back({p, false});
    if (const PixelRect i = intersect(r, image); !i.empty()) {
      pieces.push_back({i, true});
      opaque_rects_.push_back(i);
    }
  }
  int timed = -1;
  for (int l = 0; timed_owner && l < dd->CmdListsCount && timed < 0; ++l)
    if (dd->CmdLists[l]->_OwnerName && std::strstr(dd->CmdLists[l]->_OwnerName, timed_owner)) timed = l;

  // The rectangles cleared first, then every list drawn once for all of them: each command
  // repeated per rectangle it reaches, its clip narrowed to that rectangle, and lists reaching
  // none left out. One upload of each list a frame (the library's is ~1 MB) where a pass per
  // rectangle uploaded every list per rectangle. The rectangles are disjoint (merge_rects), so
  // each pixel sees the same draws in the same order as a pass per rectangle would give it.
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, w, h);
  glEnable(GL_SCISSOR_TEST);
  glClearColor(bg[0], bg[1], bg[2], 1);
  for (const Piece& p : pieces) {
    if (p.inside) continue;  // the image's pixels: nothing under it shows
    const PixelRect& r = p.r;
    glScissor(r.x0, h - r.y1, r.x1 - r.x0, r.y1 - r.y0);
    glClear(GL_COLOR_BUFFER_BIT);
  }
  std::vector<ImVec4> clips;
  for (const Piece& p : pieces) {
    const PixelRect& r = p.r;
    clips.emplace_back(o.x + r.x0 / sc.x, o.y + r.y0 / sc.y, o.x + r.x1 / sc.x, o.y + r.y1 / sc.y);
  }
  std::vector<ImVector<ImDrawCmd>> own(dd->CmdListsCount);  // each list's commands, put back below
  std::vector<ImDrawList*> drawn;
  int timed_at = -1;  // the timed list's place in `drawn`
  for (int l = 0; l < dd->CmdListsCount; ++l) {
    ImDrawList* list = dd->CmdLists[l];
    own[l].swap(list->CmdBuffer);
    for (size_t pi = 0; pi < clips.size(); ++pi) {
      const ImVec4& rr = clips[pi];
      for (int ci = 0; ci < own[l].Size; ++ci) {
        const ImDrawCmd& c = own[l][ci];
        // Inside the opaque image: only the image and what is drawn over it.
        const bool under = l < image_list || (l == image_list && ci < image_cmd);
        if (pieces[pi].inside && under) continue;
        ImDrawCmd n = c;
        if (!c.UserCallback) {
          n.ClipRect = ImVec4(std::max(c.ClipRect.x, rr.x), std::max(c.ClipRect.y, rr.y), std::min(c.ClipRect.z, rr.z),
                              std::min(c.ClipRect.w, rr.w));
          if (n.ClipRect.z <= n.ClipRect.x || n.ClipRect.w <= n.ClipRect.y || c.ElemCount == 0) continue;
        }
        const bool unblended = pieces[pi].inside && l == image_list && ci == image_cmd;
        if (unblended) {
          ImDrawCmd cb{};
          cb.UserCallback = disable_blend;
          list->CmdBuffer.push_back(cb);
        }
        list->CmdBuffer.push_back(n);
        if (unblended) {
          ImDrawCmd cb{};
          cb.UserCallback = enable_blend;
          list->CmdBuffer.push_back(cb);
        }
      }
    }
    if (list->CmdBuffer.empty()) continue;
    if (l == timed) timed_at = static_cast<int>(drawn.size());
    drawn.push_back(list);
  }
  auto render_lists = [&](int first, int count) {
    if (count <= 0) return;
    ImDrawData part = *dd;
    part.CmdLists = drawn.data() + first;
    part.CmdListsCount = count;
    ImGui_ImplOpenGL3_RenderDrawData(&part);
  };
  const int n = static_cast<int>(drawn.size());
  if (timed_at < 0) {
    render_lists(0, n);
  } else {  // timing (--report-timing): the one list finished apart from the others
    render_lists(0, timed_at);
    glFinish();
    const auto t0 = std::chrono::steady_clock::now();
    render_lists(timed_at, 1);
    glFinish();
    timed_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    render_lists(timed_at + 1, n - timed_at - 1);
  }
  for (int l = 0; l < dd->CmdListsCount; ++l) dd->CmdLists[l]->CmdBuffer.swap(own[l]);
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return rects;
}

bool Compositor::present(const std::vector<PixelRect>& rects) {
  if (width_ <= 0 || height_ <= 0 || rects.empty()) return false;
  if (target_ == Target::BackBuffer) {
    glFlush();
    for (const PixelRect& r : rects) copy_to_front_(r.x0, height_ - r.y1, r.x1 - r.x0, r.y1 - r.y0);
    return false;
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glDisable(GL_SCISSOR_TEST);
  glBlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return true;
}

std::vector<unsigned char> Compositor::read_pixels() const {
  std::vector<unsigned char> px(static_cast<size_t>(width_) * height_ * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);  // 0 for the back buffer
  glReadBuffer(fbo_ ? GL_COLOR_ATTACHMENT0 : GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  return px;
}

}  // namespace mien::studio
