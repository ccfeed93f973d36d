// tinygltf's implementation, compiled into the fuzz build with the sanitizers and coverage
// (mien's own build links the system library). Images are not decoded (mien skips them);
// the writer's stb_image_write comes from stb_impl.cpp.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>
