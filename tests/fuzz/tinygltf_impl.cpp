// tinygltf's implementation, compiled into the fuzz build with the sanitizers and coverage
// (mien's own build links the system library). Images are not decoded (mien skips them).
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>
