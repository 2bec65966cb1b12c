// The GLSL port of the per-cell projections (shaders/polytile_projection.glsl, run by
// shaders/test_projection.comp.glsl) against the CPU reference projectInCell, for all 126
// manifold patterns: random points in the cell, points on the cell faces (q[k] = +-1/2), on
// the facelet planes (q[k] = 0), on and near the lines where facelets meet (where float and
// double may pick different, equally right facelets) and on the cell edges and corners (where
// the singular sets are). Same valid flag everywhere; where valid, the same facelet (axis, solid
// octant), point and Jacobian up to float rounding.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mapping/cell_projection.h"
#include "mapping/polycell_map.h"
#include "polycube/cell_config.h"
#include "support/test_support.h"
#include "vk/buffer.h"
#include "vk/context.h"
#include "vk/pipeline.h"

namespace polytile {
namespace {

// std430 layouts of test_projection.comp.glsl.
struct ProjectionInput {
  glm::vec3 q;
  uint32_t config = 0;
};
struct ProjectionOutput {
  glm::vec4 point;
  glm::ivec4 info;  // octant, axis, valid, 0
  glm::vec4 jacobian[3];  // w of 0 and 2: step_squared along (x, y) and along z
};
static_assert(sizeof(ProjectionInput) == 16 && offsetof(ProjectionInput, config) == 12);
static_assert(sizeof(ProjectionOutput) == 80 && offsetof(ProjectionOutput, info) == 16 &&
              offsetof(ProjectionOutput, jacobian) == 32);

constexpr uint32_t kGroupSize = 64;  // local_size_x of the shader
constexpr int kRandomSamples = 2048;
constexpr int kFaceSamples = 128;      // per cell face
constexpr int kPlaneSamples = 256;     // per facelet plane q[k] = 0
constexpr int kEdgeSamples = 8;        // per cell edge (plus the 8 corners)
constexpr int kLineSamples = 32;       // per centre axis and per diagonal
constexpr int kNearEdgeSamples = 128;  // per facelet plane, within 1e-5 of a facelet edge

// Float (GPU) against double (CPU).
constexpr double kPointTolerance = 1e-4;
constexpr double kJacobianTolerance = 1e-3;  // relative to max(1, |J|)
constexpr double kFaceletEdgeDistance = 1e-4;
// Near a singular set |J| ~ 1.5 / distance amplifies float rounding: points whose reference
// |J| exceeds this (within ~1e-2 of the set) are skipped, after the valid flags are compared.
constexpr double kSingularJacobian = 200.0;

enum class SampleKind { Random, Face, Plane, FaceletEdge, Edge };
constexpr std::array<const char*, 5> kKindNames = {"random", "face", "plane", "facelet edge",
                                                   "edge"};

struct Sample {
  uint8_t pattern = 0;
  SampleKind kind = SampleKind::Random;
  glm::dvec3 q{0.0};  // exactly representable in float: the GPU sees the same point
};

std::vector<uint8_t> manifoldPatterns() {
  std::vector<uint8_t> patterns;
  for (int pattern = 0; pattern < 256; ++pattern)
    if (!isTrivialPattern(uint8_t(pattern)) && isManifoldPattern(uint8_t(pattern)))
      patterns.push_back(uint8_t(pattern));
  return patterns;
}

std::vector<Sample> makeSamples(const std::vector<uint8_t>& patterns) {
  std::mt19937_64 rng(0x9e3779b97f4a7c15ull);
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  std::vector<Sample> samples;
  const auto add = [&](uint8_t pattern, SampleKind kind, glm::dvec3 q) {
    samples.push_back({pattern, kind, glm::dvec3(glm::vec3(q))});
  };
  const auto random = [&] { return glm::dvec3(uniform(rng), uniform(rng), uniform(rng)); };
  for (uint8_t pattern : patterns) {
    for (int i = 0; i < kRandomSamples; ++i) add(pattern, SampleKind::Random, random());
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = -1; side <= 1; side += 2)
        for (int i = 0; i < kFaceSamples; ++i) {
          glm::dvec3 q = random();
          q[axis] = 0.5 * side;
          add(pattern, SampleKind::Face, q);
        }
      for (int i = 0; i < kPlaneSamples; ++i) {
        glm::dvec3 q = random();
        q[axis] = 0.0;
        add(pattern, SampleKind::Plane, q);
      }
      // On the plane, a tiny distance (1e-7 .. 1e-5) from one of its facelet edges.
      for (int i = 0; i < kNearEdgeSamples; ++i) {
        glm::dvec3 q = random();
        q[axis] = 0.0;
        const int other = (axis + 1 + i % 2) % 3;
        q[other] = std::copysign(std::pow(10.0, -7.0 + 2.0 * (uniform(rng) + 0.5)), q[other]);
        add(pattern, SampleKind::FaceletEdge, q);
      }
      // The centre line along `axis`, where the facelets of the two other planes meet.
      for (int i = 0; i < kLineSamples; ++i) {
        glm::dvec3 q(0.0);
        q[axis] = uniform(rng);
        add(pattern, SampleKind::FaceletEdge, q);
      }
      // Edges along `axis`: the other two coordinates at +-1/2; endpoints are the corners.
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;
      for (int su = -1; su <= 1; su += 2)
        for (int sw = -1; sw <= 1; sw += 2)
          for (int i = 0; i <= kEdgeSamples + 1; ++i) {
            if (axis > 0 && (i == 0 || i == kEdgeSamples + 1)) continue;  // corners once
            glm::dvec3 q(0.0);
            q[axis] = -0.5 + double(i) / double(kEdgeSamples + 1);
            q[u] = 0.5 * su;
            q[w] = 0.5 * sw;
            add(pattern, SampleKind::Edge, q);
          }
    }
    // The four diagonals through the centre (Corner3 and Tripod6a map theirs to the centre).
    for (int signs = 0; signs < 4; ++signs)
      for (int i = 0; i < kLineSamples; ++i) {
        const double t = uniform(rng);
        add(pattern, SampleKind::FaceletEdge,
            glm::dvec3(t, (signs & 1) ? -t : t, (signs & 2) ? -t : t));
      }
  }
  return samples;
}

std::vector<ProjectionOutput> projectOnGpu(gpu::Context& context,
                                           const std::vector<ProjectionInput>& inputs) {
  const VkDeviceSize input_bytes = inputs.size() * sizeof(ProjectionInput);
  const VkDeviceSize output_bytes = inputs.size() * sizeof(ProjectionOutput);
  gpu::Buffer input(context, input_bytes, gpu::MemoryDomain::Upload);
  gpu::Buffer output(context, output_bytes, gpu::MemoryDomain::Readback);
  std::copy_n(reinterpret_cast<const std::byte*>(inputs.data()), input_bytes, input.mapped());
  const gpu::ComputePipeline& pipeline = context.computePipeline("test_projection.comp", 2, 0);
  gpu::DescriptorPool pool(context, 1, 2);
  const gpu::BufferBinding bindings[2] = {{input.get(), 0, input_bytes},
                                          {output.get(), 0, output_bytes}};
  const VkDescriptorSet set = pool.allocate(pipeline, bindings);
  const uint32_t groups = uint32_t((inputs.size() + kGroupSize - 1) / kGroupSize);
  EXPECT_LE(groups, context.limits().maxComputeWorkGroupCount[0]);
  context.submitAndWait([&](VkCommandBuffer cmd) {
    pipeline.bind(cmd, set);
    vkCmdDispatch(cmd, groups, 1, 1);
    gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  });
  std::vector<ProjectionOutput> outputs(inputs.size());
  std::copy_n(output.mapped(), output_bytes, reinterpret_cast<std::byte*>(outputs.data()));
  return outputs;
}

double frobenius(const glm::dmat3& m) {
  double sum = 0.0;
  for (int j = 0; j < 3; ++j) sum += glm::dot(m[j], m[j]);
  return std::sqrt(sum);
}

struct ClassStats {
  int samples = 0, skipped = 0, edge_ambiguous = 0;
  double max_point_error = 0.0, max_jacobian_error = 0.0;  // the latter relative
  Sample worst_point{};                                    // where max_point_error was met
  double worst_norm = 0.0;                                 // |J| there
};

TEST(CellProjectionGpu, MatchesCpuReferenceForEveryManifoldPattern) {
  const std::vector<uint8_t> patterns = manifoldPatterns();
  ASSERT_EQ(patterns.size(), 126u);
  const std::vector<Sample> samples = makeSamples(patterns);
  std::vector<ProjectionInput> inputs(samples.size());
  for (size_t i = 0; i < samples.size(); ++i)
    inputs[i] = {glm::vec3(samples[i].q), polycellConfigWord(samples[i].pattern)};
  const std::vector<ProjectionOutput> outputs = projectOnGpu(test::sharedContext(), inputs);

  std::array<ClassStats, kCellClassCount> stats{};
  std::array<int, 5> invalid_by_kind{};
  int failures = 0, skipped = 0, valid_samples = 0;
  double max_point_error = 0.0, max_jacobian_error = 0.0;
  const auto fail = [&](const Sample& s, const std::string& what) {
    if (++failures <= 10)
      ADD_FAILURE() << "pattern " << int(s.pattern) << " (class "
                    << cellClassName(cellConfig(s.pattern).cell_class) << "), "
                    << kKindNames[size_t(s.kind)] << " q = (" << s.q.x << ", " << s.q.y << ", "
                    << s.q.z << "): " << what;
  };
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    const ProjectionOutput& out = outputs[i];
    const CellProjection cpu = projectInCell(s.pattern, s.q);
    ClassStats& cls = stats[size_t(cellConfig(s.pattern).cell_class)];
    ++cls.samples;
    const bool gpu_valid = out.info.z != 0;
    if (gpu_valid != cpu.valid) {
      fail(s, std::string("valid: gpu ") + (gpu_valid ? "true" : "false") + ", cpu " +
                  (cpu.valid ? "true" : "false"));
      continue;
    }
    if (!cpu.valid) {
      ++invalid_by_kind[size_t(s.kind)];
      if (out.info.x != -1 || out.info.y != -1) fail(s, "invalid but octant / axis set");
      continue;
    }
    ++valid_samples;
    const double norm = frobenius(cpu.jacobian);
    if (norm > kSingularJacobian) {
      ++cls.skipped;
      ++skipped;
      continue;
    }
    const glm::dvec3 gpu_point(out.point);
    const double point_error = glm::length(gpu_point - cpu.point);
    if (point_error > cls.max_point_error) {
      cls.max_point_error = point_error;
      cls.worst_point = s;
      cls.worst_norm = norm;
    }
    max_point_error = std::max(max_point_error, point_error);
    if (point_error > kPointTolerance) fail(s, "point error " + std::to_string(point_error));
    if (out.info.x != cpu.octant || out.info.y != cpu.axis) {
      // On a facelet edge two facelets hold the same point: either answer is right.
      double edge_distance = 1.0;
      for (int k = 0; k < 3; ++k)
        if (k != cpu.axis) edge_distance = std::min(edge_distance, std::fabs(cpu.point[k]));
      if (edge_distance >= kFaceletEdgeDistance)
        fail(s, "gpu octant " + std::to_string(out.info.x) + " axis " + std::to_string(out.info.y) +
                    ", cpu octant " + std::to_string(cpu.octant) + " axis " +
                    std::to_string(cpu.axis));
      ++cls.edge_ambiguous;
      continue;
    }
    double jacobian_error = 0.0;
    for (int j = 0; j < 3; ++j)
      for (int r = 0; r < 3; ++r)
        jacobian_error =
            std::max(jacobian_error, std::fabs(double(out.jacobian[j][r]) - cpu.jacobian[j][r]));
    // The filter's footprint: the longer of the two steps' squared lengths, as a length.
    const double step_xy = std::sqrt(std::max(glm::dot(cpu.jacobian[0], cpu.jacobian[0]),
                                              glm::dot(cpu.jacobian[1], cpu.jacobian[1])));
    const double step_z = glm::length(cpu.jacobian[2]);
    jacobian_error =
        std::max({jacobian_error, std::fabs(std::sqrt(double(out.jacobian[0].w)) - step_xy),
                  std::fabs(std::sqrt(double(out.jacobian[2].w)) - step_z)});
    jacobian_error /= std::max(1.0, norm);
    cls.max_jacobian_error = std::max(cls.max_jacobian_error, jacobian_error);
    max_jacobian_error = std::max(max_jacobian_error, jacobian_error);
    if (jacobian_error > kJacobianTolerance)
      fail(s, "relative Jacobian error " + std::to_string(jacobian_error));
  }
  EXPECT_EQ(failures, 0);
  // Skipping must stay the exception, or the comparison would prove little.
  EXPECT_LT(skipped, valid_samples / 100);
  // The singular sets were reached (all classes but Flat4b have some), and only on edges.
  EXPECT_GT(invalid_by_kind[size_t(SampleKind::Edge)], 0);
  EXPECT_EQ(invalid_by_kind[size_t(SampleKind::Random)], 0);

  for (int c = 0; c < kCellClassCount; ++c) {
    const ClassStats& cls = stats[size_t(c)];
    if (cls.samples == 0) continue;
    char worst[160] = "";
    if (cls.max_point_error > 0.0)
      std::snprintf(worst, sizeof(worst), " (%s q = (%.4g, %.4g, %.4g), |J| = %.3g)",
                    kKindNames[size_t(cls.worst_point.kind)], cls.worst_point.q.x,
                    cls.worst_point.q.y, cls.worst_point.q.z, cls.worst_norm);
    std::printf(
        "[ report ] class %s: %d samples, %d skipped (|J| > %.0f), %d on facelet edges "
        "with another facelet; max point error %.3g%s, max relative Jacobian error "
        "%.3g\n",
        std::string(cellClassName(CellClass(c))).c_str(), cls.samples, cls.skipped,
        kSingularJacobian, cls.edge_ambiguous, cls.max_point_error, worst, cls.max_jacobian_error);
  }
  std::printf(
      "[ report ] %zu samples (%d invalid on edges / corners), %d skipped; max point "
      "error %.3g, max relative Jacobian error %.3g\n",
      samples.size(), invalid_by_kind[size_t(SampleKind::Edge)], skipped, max_point_error,
      max_jacobian_error);
  RecordProperty("samples", int(samples.size()));
  RecordProperty("skipped", skipped);
  RecordProperty("max_point_error", std::to_string(max_point_error));
  RecordProperty("max_jacobian_error", std::to_string(max_jacobian_error));
}

}  // namespace
}  // namespace polytile
