#include "render/deferred_shade.h"

#include <algorithm>
#include <string>

#include "core/error.h"
#include "render_layout.h"
#include "vk/buffer.h"
#include "vk/pipeline.h"

namespace polytile {

std::vector<glm::vec4> shadeCoveredPixels(
    const gpu::Context& context, std::span<const glm::vec4> positions,
    std::span<const glm::vec4> ddx, std::span<const glm::vec4> ddy,
    std::span<const glm::vec4> normals, std::span<const TriangleCase> cases, size_t max_pixels,
    ShadeBuffers& buffers, const std::function<void(const ShadeSubmission&)>& submit) {
  if (!cases.empty() && cases.size() != positions.size())
    throw Error("shadeCoveredPixels: " + std::to_string(cases.size()) + " triangle cases for " +
                std::to_string(positions.size()) + " pixels");
  const auto case_of = [&](size_t i) { return cases.empty() ? TriangleCase::ThinPart : cases[i]; };
  // Only the covered pixels, packed: the pass's cost follows the mesh's pixels, as the forward
  // shader's does, not the image's. In case order, cheapest first.
  std::vector<uint32_t> of_case[kTriangleCaseCount];
  for (size_t i = 0; i < positions.size(); ++i)
    if (positions[i].w >= 0.5f) of_case[size_t(case_of(i))].push_back(uint32_t(i));
  std::vector<uint32_t> covered;
  std::array<size_t, kTriangleCaseCount + 1> case_begin{};
  for (int c = 0; c < kTriangleCaseCount; ++c) {
    case_begin[size_t(c)] = covered.size();
    covered.insert(covered.end(), of_case[c].begin(), of_case[c].end());
  }
  case_begin[kTriangleCaseCount] = covered.size();
  std::vector<glm::vec4> colours(positions.size(), glm::vec4(0.0f));
  // The packed pixels are the texels of one view: within the device's texel limit.
  const size_t per_submission =
      std::max<size_t>(1, std::min<size_t>(max_pixels, context.limits().maxTexelBufferElements /
                                                           gpu::kShadeTexelsPerPixel));
  const size_t largest = std::min(per_submission, covered.size());
  if (largest > buffers.pixels) {
    // Released before the new ones are made: at most one set is held at a time.
    buffers = ShadeBuffers{};
    const VkDeviceSize input_bytes =
        VkDeviceSize(largest) * gpu::kShadeTexelsPerPixel * sizeof(glm::vec4);
    buffers.input = gpu::Buffer(context, input_bytes, gpu::MemoryDomain::Upload,
                                VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT);
    buffers.input_view = gpu::texelBufferView(context.device(), buffers.input.get(),
                                              VK_FORMAT_R32G32B32A32_SFLOAT, input_bytes);
    buffers.colours = gpu::Buffer(context, VkDeviceSize(largest) * sizeof(glm::vec4),
                                  gpu::MemoryDomain::Readback);
    buffers.pixels = largest;
  }
  for (size_t start = 0; start < covered.size(); start += per_submission) {
    const uint32_t count = uint32_t(std::min(per_submission, covered.size() - start));
    gpu::packShadeInput(positions.data(), ddx.data(), ddy.data(), normals.data(),
                        covered.data() + start, count,
                        reinterpret_cast<glm::vec4*>(buffers.input.mapped()));
    ShadeSubmission submission{buffers.input_view.get(), buffers.colours.get(), count, {}};
    for (size_t c = 0; c <= size_t(kTriangleCaseCount); ++c)
      submission.case_begin[c] = uint32_t(std::clamp(case_begin[c], start, start + count) - start);
    submit(submission);
    const auto* shaded = reinterpret_cast<const glm::vec4*>(buffers.colours.mapped());
    for (uint32_t k = 0; k < count; ++k) colours[covered[start + k]] = shaded[k];
  }
  return colours;
}

}  // namespace polytile
