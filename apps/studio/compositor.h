#pragma once
// The window's pixels kept between frames: ImGui's frame is drawn into a persistent off-screen
// image only where it changed (RedrawTracker), then copied to the window. On a software renderer
// this makes an idle frame cost ~0 and a drag frame cost only the panels that move.
// Needs a current GL context.
#include <imgui.h>

#include <vector>

#include "redraw.h"

namespace mien::studio {

class Compositor {
 public:
  Compositor();
  ~Compositor();
  Compositor(const Compositor&) = delete;
  Compositor& operator=(const Compositor&) = delete;

  /// Redraws the frame into the window image where it changed or where `extra` says (e.g. the
  /// 3D view's texture was redrawn), clearing those pixels to `bg` first. Returns the
  /// rectangles redrawn; empty means the image is unchanged. `timed_owner`: a window name part
  /// ("/##portrait_") whose list is drawn and glFinish-timed apart (last_timed_ms).
  std::vector<PixelRect> draw(ImDrawData* dd, std::vector<PixelRect> extra, const float bg[3],
                              const char* timed_owner = nullptr);
  /// Copies the window image to the default framebuffer (before a swap).
  void present();
  /// Reads the window image: RGBA, bottom row first (glReadPixels order).
  std::vector<unsigned char> read_pixels() const;
  /// Forces a full redraw next frame.
  void invalidate() { tracker_.invalidate(); }
  int width() const { return width_; }
  int height() const { return height_; }
  double last_timed_ms() const { return timed_ms_; }

 private:
  void resize(int w, int h);
  RedrawTracker tracker_;
  unsigned fbo_ = 0, tex_ = 0;
  int width_ = 0, height_ = 0;
  double timed_ms_ = 0;
};

}  // namespace mien::studio
