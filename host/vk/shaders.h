#pragma once
// SPIR-V compiled from shaders/<name>.<stage>.glsl at build time (cmake/EmbedShaders.cmake)
// and linked into the library, so no shader is ever read from the working directory.
#include <cstdint>
#include <span>
#include <string_view>

namespace polytile {

// The SPIR-V words of shader "name.stage" (e.g. "voxelize.comp"). Throws std::logic_error
// for an unknown id (a programming error: the set of shaders is fixed at build time).
std::span<const uint32_t> embeddedShader(std::string_view shader_id);

}  // namespace polytile
