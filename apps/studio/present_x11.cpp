#include "present_x11.h"

#include <epoxy/gl.h>
#include <epoxy/glx.h>

namespace mien::studio {

std::function<void(int, int, int, int)> copy_sub_buffer(GLFWwindow* window) {
  Display* display = glXGetCurrentDisplay();  // null unless the current context is GLX's
  if (!display || !window || !epoxy_has_glx_extension(display, DefaultScreen(display), "GLX_MESA_copy_sub_buffer"))
    return {};
  const GLXDrawable drawable = glXGetCurrentDrawable();
  if (!drawable) return {};
  return [display, drawable](int x, int y, int w, int h) { glXCopySubBufferMESA(display, drawable, x, y, w, h); };
}

}  // namespace mien::studio
