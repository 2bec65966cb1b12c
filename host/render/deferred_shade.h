#pragma once
// The input side of the deferred shades (shaders/shade_points.comp.glsl through
// GpuPolycellMapper::shade, shaders/shade_baseline.comp.glsl through Renderer::shadeGBuffer):
// only the covered pixels of a G-buffer go to the device, packed as the shade input texels
// (render_layout.h, packShadeInput), in submissions that fit the device's texel buffers.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include <vulkan/vulkan.h>
#include <glm/glm.hpp>

#include "mapping/polycell_map.h"
#include "vk/buffer.h"
#include "vk/context.h"
#include "vk/handle.h"

namespace polytile {

// One submission's buffers: `count` packed pixels as kShadeTexelsPerPixel RGBA32F texels each
// (a uniform texel buffer view), and room for their `count` vec4 colours (a storage buffer
// the host reads back). The pixels come in TriangleCase order: case c's are
// [case_begin[c], case_begin[c + 1]).
struct ShadeSubmission {
  VkBufferView input = VK_NULL_HANDLE;
  VkBuffer colours = VK_NULL_HANDLE;
  uint32_t count = 0;
  std::array<uint32_t, kTriangleCaseCount + 1> case_begin{};
};

// The device buffers of the submissions, kept from call to call by their owner (a renderer,
// a mapper) and grown when a submission needs more: on a CPU device the first touch of new
// host-visible memory happens inside the submission, and its page faults would come back every
// frame (measured on spot at 1280x720 right after a G-buffer pass, on the project's 2-core
// reference machine: polytile's shade 4.0 ms with new buffers, 3.0 ms with kept ones).
struct ShadeBuffers {
  gpu::Buffer input;  // the packed pixels' texels
  gpu::UniqueBufferView input_view;
  gpu::Buffer colours;
  size_t pixels = 0;  // room for this many
};

// Shades the covered pixels (positions' w >= 0.5) of the G-buffer planes, which have one entry
// per pixel, at most `max_pixels` per submission, in `buffers`: `submit` records and runs each
// one and returns when the colours are written. `cases` (GBuffer::cases: one per pixel, or empty:
// every pixel ThinPart) orders the pixels by their triangles' case, cheapest first, for a
// submission to shade each case with its own pipeline. Returns the colours per pixel, zeros
// where uncovered.
std::vector<glm::vec4> shadeCoveredPixels(
    const gpu::Context& context, std::span<const glm::vec4> positions,
    std::span<const glm::vec4> ddx, std::span<const glm::vec4> ddy,
    std::span<const glm::vec4> normals, std::span<const TriangleCase> cases, size_t max_pixels,
    ShadeBuffers& buffers, const std::function<void(const ShadeSubmission&)>& submit);

}  // namespace polytile
