#include "sanitizer_gl.h"

#if defined(__SANITIZE_ADDRESS__)
#define MIEN_STUDIO_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MIEN_STUDIO_ASAN 1
#endif
#endif

#ifdef MIEN_STUDIO_ASAN
#include <dlfcn.h>
#include <link.h>

#include <string>
#include <vector>
#endif

namespace mien::studio {

void keep_gl_driver_loaded_for_leak_check() {
#ifdef MIEN_STUDIO_ASAN
  // The driver is whatever Mesa loaded for the context: NAME_dri.so (Mesa ≤ 23, e.g.
  // dri/swrast_dri.so for llvmpipe) or libgallium-VERSION.so (Mesa 24 on).
  std::vector<std::string> drivers;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* out) {
        const std::string path = info->dlpi_name ? info->dlpi_name : "";
        const std::string file = path.substr(path.find_last_of('/') + 1);
        const bool dri = file.size() > 7 && file.compare(file.size() - 7, 7, "_dri.so") == 0;
        if (dri || file.rfind("libgallium", 0) == 0) static_cast<std::vector<std::string>*>(out)->push_back(path);
        return 0;
      },
      &drivers);
  // RTLD_NOLOAD takes a reference on the loaded object only; RTLD_NODELETE makes every later
  // dlclose of it keep it mapped. The handle is never closed, on purpose.
  for (const std::string& path : drivers) dlopen(path.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
#endif
}

}  // namespace mien::studio
