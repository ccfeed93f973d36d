#pragma once

namespace mien::studio {

/// In an AddressSanitizer build, keeps the OpenGL driver (Mesa's DRI/gallium library) loaded
/// until the process ends; elsewhere it does nothing. Call it once the GL context exists.
///
/// Why: XCloseDisplay (glfwTerminate) dlcloses the driver before LeakSanitizer's check at exit.
/// Blocks the driver keeps for the whole run, whose only pointers live in its own static data,
/// then look leaked (240 bytes with llvmpipe), and their stacks cannot be symbolized because the
/// module is gone, so scripts/lsan.supp cannot match them by the library's name. With the driver
/// kept, its static data stays mapped and is scanned, and those blocks are reachable.
void keep_gl_driver_loaded_for_leak_check();

}  // namespace mien::studio
