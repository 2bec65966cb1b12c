cmake_minimum_required(VERSION 3.22)
project(polytile VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(POLYTILE_BUILD_TESTS "Build the test suite" ON)
option(POLYTILE_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(POLYTILE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PolytileWarnings)
include(EmbedShaders)

if(POLYTILE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Vulkan REQUIRED)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_path(STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

# ---- shaders: compiled at build time, embedded as SPIR-V words ----
file(GLOB POLYTILE_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.glsl)
list(FILTER POLYTILE_SHADERS EXCLUDE REGEX "/polytile\\.glsl$")
list(FILTER POLYTILE_SHADERS EXCLUDE REGEX "/polytile_projection\\.glsl$")
polytile_embed_shaders(polytile_shaders
  SOURCES ${POLYTILE_SHADERS}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/shaders)

# ---- library ----
file(GLOB_RECURSE POLYTILE_LIB_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/host/*.cpp)
list(FILTER POLYTILE_LIB_SOURCES EXCLUDE REGEX "/host/(cli|viewer)/")
add_library(polytile ${POLYTILE_LIB_SOURCES})
add_library(polytile::polytile ALIAS polytile)
target_include_directories(polytile
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/host>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/shaders/shared>
    $<INSTALL_INTERFACE:include/polytile>
  PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(polytile
  PUBLIC Vulkan::Vulkan glm::glm Threads::Threads
  PRIVATE polytile_shaders tinyobjloader::tinyobjloader TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          ZLIB::ZLIB)
target_compile_definitions(polytile PRIVATE POLYTILE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
polytile_set_warnings(polytile)

# ---- viewer: the window system stays out of the library engines link ----
option(POLYTILE_BUILD_VIEWER "Build 'polytile view' (needs libglfw3-dev; Dear ImGui optional)" ON)
if(POLYTILE_BUILD_VIEWER)
  find_package(glfw3 3.3 REQUIRED)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
  endif()
  file(GLOB POLYTILE_VIEWER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/viewer/*.cpp)
  add_library(polytile_viewer STATIC ${POLYTILE_VIEWER_SOURCES})
  target_link_libraries(polytile_viewer PUBLIC polytile::polytile PRIVATE glfw nlohmann_json::nlohmann_json)
  # Debian's libimgui.a carries the GLFW and Vulkan backends (their headers in backends/).
  if(IMGUI_FOUND AND EXISTS "${IMGUI_INCLUDEDIR}/backends/imgui_impl_vulkan.h")
    target_link_libraries(polytile_viewer PRIVATE PkgConfig::IMGUI)
    target_include_directories(polytile_viewer SYSTEM PRIVATE ${IMGUI_INCLUDEDIR}/backends)
    target_compile_definitions(polytile_viewer PRIVATE POLYTILE_HAS_IMGUI=1)
  else()
    message(STATUS "polytile view: Dear ImGui (libimgui-dev) not found; the stats go to the window title")
    target_compile_definitions(polytile_viewer PRIVATE POLYTILE_HAS_IMGUI=0)
  endif()
  polytile_set_warnings(polytile_viewer)
endif()

# ---- CLI ----
add_executable(polytile_cli host/cli/main.cpp)
set_target_properties(polytile_cli PROPERTIES OUTPUT_NAME polytile)
target_link_libraries(polytile_cli PRIVATE polytile::polytile nlohmann_json::nlohmann_json)
target_compile_definitions(polytile_cli PRIVATE POLYTILE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
if(CLI11_FOUND)
  target_link_libraries(polytile_cli PRIVATE CLI11::CLI11)
endif()
if(TARGET polytile_viewer)
  target_link_libraries(polytile_cli PRIVATE polytile_viewer)
  target_compile_definitions(polytile_cli PRIVATE POLYTILE_HAS_VIEWER=1)
endif()
polytile_set_warnings(polytile_cli)

# ---- asset generator (bundled mesh + texture) ----
add_executable(polytile_make_assets tools/make_assets.cpp)
target_link_libraries(polytile_make_assets PRIVATE polytile::polytile)
target_include_directories(polytile_make_assets PRIVATE ${STB_INCLUDE_DIR})
polytile_set_warnings(polytile_make_assets)

if(POLYTILE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POLYTILE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
option(POLYTILE_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (clang; scripts/fuzz)" OFF)
if(POLYTILE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# ---- install + package: find_package(polytile CONFIG) gives polytile::polytile ----
# polytile is a static library, so its private dependencies (the embedded shaders, the file
# readers' libraries) are exported as link-only; polytileConfig.cmake finds them again.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(POLYTILE_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/polytile)
install(TARGETS polytile polytile_shaders EXPORT polytileTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS polytile_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Headers keep the host/ layout: #include "asset/asset.h", "runtime/device_upload.h".
install(DIRECTORY host/ DESTINATION include/polytile FILES_MATCHING PATTERN "*.h" PATTERN "*.inl" PATTERN "cli" EXCLUDE)
install(DIRECTORY shaders/shared/ DESTINATION include/polytile FILES_MATCHING PATTERN "*.h")
# The runtime include for the engine's own shaders: -I<prefix>/share/polytile/shaders.
install(FILES shaders/polytile.glsl shaders/polytile_projection.glsl DESTINATION ${CMAKE_INSTALL_DATADIR}/polytile/shaders)
install(FILES shaders/shared/polytile_layout.h DESTINATION ${CMAKE_INSTALL_DATADIR}/polytile/shaders/shared)
install(EXPORT polytileTargets NAMESPACE polytile:: DESTINATION ${POLYTILE_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/polytileConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/polytileConfig.cmake
  INSTALL_DESTINATION ${POLYTILE_INSTALL_CMAKEDIR}
  PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/polytileConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/polytileConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/polytileConfigVersion.cmake
  DESTINATION ${POLYTILE_INSTALL_CMAKEDIR})
