// The implementations of the header-only parsers the readers use, compiled with the fuzzer's
// instrumentation (the library links Debian's prebuilt tinygltf and tinyobjloader instead).
// tinygltf never decodes or writes images for polytile (mesh_io installs its own image
// callback), so its stb_image copy is left out (TINYGLTF_NO_STB_IMAGE, _NO_STB_IMAGE_WRITE and
// _NO_EXTERNAL_IMAGE come from CMakeLists.txt, for every file of the target); image_io.cpp
// carries its own static stb_image, limited to PNG, JPEG, TGA and BMP.
#define TINYGLTF_IMPLEMENTATION
#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_gltf.h>
#include <tiny_obj_loader.h>
