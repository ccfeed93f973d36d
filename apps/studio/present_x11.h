#pragma once
// The window-system side of showing part of a frame. Its own file: X11's macros (Status,
// Success, None) must not meet the studio's and Eigen's names.
#include <functional>

struct GLFWwindow;

namespace mien::studio {

/// Returns a function that copies a rectangle (GL pixels, y up) of the window's back buffer to
/// its front (glXCopySubBufferMESA), or an empty one when the window system or driver has none.
/// Needs the window's GL context current.
std::function<void(int, int, int, int)> copy_sub_buffer(GLFWwindow* window);

}  // namespace mien::studio
