# libFuzzer targets for every file reader (clang only; configure with -DPOLYTILE_BUILD_FUZZERS=ON,
# run them with scripts/fuzz). The readers and the third-party parsers they call (tinygltf,
# tinyobjloader, stb_image) are compiled here from source with the fuzzer's coverage and
# ASan/UBSan, so the fuzzer sees inside them; Debian's prebuilt libraries are not used.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "POLYTILE_BUILD_FUZZERS needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

set(POLYTILE_FUZZ_FLAGS
  -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)

# The readers and what they call, and nothing that needs Vulkan.
set(host ${CMAKE_SOURCE_DIR}/host)
add_library(polytile_fuzz_readers STATIC
  ${host}/asset/asset.cpp
  ${host}/core/atomic_file.cpp
  ${host}/core/grid.cpp
  ${host}/core/interrupt.cpp
  ${host}/core/mesh.cpp
  ${host}/core/mesh_subdivision.cpp
  ${host}/io/file_bytes.cpp
  ${host}/io/image_io.cpp
  ${host}/io/mesh_io.cpp
  ${host}/polycube/cell_config.cpp
  ${host}/polycube/polycube.cpp
  ${host}/polycube/winding_number.cpp
  ${host}/voxelize/triangle_clip.cpp
  ${host}/voxelize/voxelize_reference.cpp
  third_party.cpp)
target_include_directories(polytile_fuzz_readers
  PUBLIC ${host} ${CMAKE_SOURCE_DIR}/shaders/shared
  PRIVATE ${STB_INCLUDE_DIR})
# tinygltf's inline constructor refers to its stb image hooks unless every includer agrees they
# are left out; polytile never lets tinygltf decode or write images (mesh_io.cpp).
target_compile_definitions(polytile_fuzz_readers PRIVATE
  TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_compile_options(polytile_fuzz_readers PUBLIC ${POLYTILE_FUZZ_FLAGS}
  PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(polytile_fuzz_readers PUBLIC -fsanitize=address,undefined)
# stb_image (inside image_io.cpp) copies an empty first IDAT chunk with memcpy(NULL, p, 0):
# formally undefined, harmless everywhere, and defined from C2y on; every other check stays.
set_source_files_properties(${host}/io/image_io.cpp PROPERTIES
  COMPILE_OPTIONS -fno-sanitize=nonnull-attribute)
target_link_libraries(polytile_fuzz_readers
  PUBLIC glm::glm Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json)

foreach(target obj gltf image asset)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE polytile_fuzz_readers)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  polytile_set_warnings(fuzz_${target})
endforeach()

# Writes the seed corpora (corpus/<target>/) and the bad-input corpus (tests/data/bad/).
add_executable(polytile_make_corpus make_corpus.cpp)
target_link_libraries(polytile_make_corpus PRIVATE polytile_fuzz_readers)
target_include_directories(polytile_make_corpus PRIVATE ${STB_INCLUDE_DIR})
target_compile_options(polytile_make_corpus PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(polytile_make_corpus PRIVATE -fsanitize=fuzzer-no-link)
polytile_set_warnings(polytile_make_corpus)
