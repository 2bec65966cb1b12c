#include "render/render_reference.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "render/render_setup.h"
#include "render_layout.h"

namespace polytile {
namespace {

// Level-0 texels in linear light, fetched bilinearly with wrap-around as a Vulkan sampler with
// VK_FILTER_LINEAR and VK_SAMPLER_ADDRESS_MODE_REPEAT does (sRGB decoded before filtering).
class LinearTexture {
 public:
  explicit LinearTexture(const Image& image)
      : width_(image.width), height_(image.height), texels_(size_t(width_) * size_t(height_)) {
    for (size_t i = 0; i < texels_.size(); ++i)
      for (int c = 0; c < 3; ++c)
        texels_[i][c] = srgbToLinear(image.rgba[i * 4 + size_t(c)] / 255.0);
  }

  // `uv` in repeats: (0, 0) is the top-left corner of the image, (1, 1) the bottom-right.
  glm::dvec3 bilinear(glm::dvec2 uv) const {
    const double x = uv.x * width_ - 0.5, y = uv.y * height_ - 0.5;
    const double x0 = std::floor(x), y0 = std::floor(y);
    const double fx = x - x0, fy = y - y0;
    const auto texel = [&](double tx, double ty) {
      const int ix = wrap(tx, width_), iy = wrap(ty, height_);
      return texels_[size_t(iy) * size_t(width_) + size_t(ix)];
    };
    return (1 - fy) * ((1 - fx) * texel(x0, y0) + fx * texel(x0 + 1, y0)) +
           fy * ((1 - fx) * texel(x0, y0 + 1) + fx * texel(x0 + 1, y0 + 1));
  }

 private:
  static int wrap(double i, int size) {
    const double m = std::fmod(i, double(size));
    return int(m < 0 ? m + size : m);
  }

  int width_, height_;
  std::vector<glm::dvec3> texels_;
};

// The fragment shaders' colour, linear light (render_plain / render_triplanar /
// render_normals.frag); `n` is unit.
glm::dvec3 shade(const RenderOptions& options, const RenderView& view, const LinearTexture* texture,
                 glm::dvec3 p, glm::dvec3 n) {
  glm::dvec3 albedo(0.0);
  const glm::dvec3 q = p * view.texture_frequency;
  switch (options.mode) {
    case ShadingMode::Plain:
      albedo = texture->bilinear({glm::dot(view.plain_u, q), glm::dot(view.plain_v, q)});
      break;
    case ShadingMode::Triplanar: {
      glm::dvec3 w;
      for (int a = 0; a < 3; ++a) w[a] = std::pow(std::abs(n[a]), double(gpu::kTriplanarSharpness));
      w /= w.x + w.y + w.z;
      albedo = w.x * texture->bilinear({q.z, -q.y}) + w.y * texture->bilinear({q.x, q.z}) +
               w.z * texture->bilinear({q.x, -q.y});
      break;
    }
    case ShadingMode::Polytile:
    case ShadingMode::Cells:
    case ShadingMode::Distortion:
    case ShadingMode::TileBorders:
      break;  // refused by renderMeshReference
    case ShadingMode::Normals: {
      // Stored bytes are n * 0.5 + 0.5: undo the attachment's sRGB encoding.
      glm::dvec3 linear;
      for (int a = 0; a < 3; ++a) linear[a] = srgbToLinear(n[a] * 0.5 + 0.5);
      return linear;
    }
  }
  if (!options.lit) return albedo;
  if (glm::dot(n, view.eye - p) < 0) n = -n;
  const double ambient = gpu::kAmbient;
  return albedo * (ambient + (1 - ambient) * std::max(glm::dot(n, view.light), 0.0));
}

}  // namespace

ReferenceRender renderMeshReference(const Mesh& mesh, const Image& texture,
                                    const RenderOptions& options) {
  checkRenderOptions(options, "renderMeshReference");
  if (isPolycellMode(options.mode))
    throw Error("renderMeshReference: the polycell modes' reference is mapPoint on the G-buffer "
                "(tests/test_render_polytile.cpp), not this rasterizer");
  validateMesh(mesh, "renderMeshReference");
  const bool samples_texture = options.mode != ShadingMode::Normals;
  if (samples_texture) checkTexture(texture, "renderMeshReference");
  const RenderView view = makeRenderView(options.frame_bounds ? *options.frame_bounds : meshBounds(mesh), options);
  const std::vector<glm::vec3> normals = vertexNormals(mesh);
  const int width = options.width, height = options.height;
  const size_t pixel_count = size_t(width) * size_t(height);

  // Visibility: per pixel the nearest triangle and its perspective-correct barycentrics.
  struct Hit {
    uint32_t triangle = UINT32_MAX;
    glm::dvec3 barycentric{0.0};
  };
  std::vector<Hit> hits(pixel_count);
  std::vector<double> depth(pixel_count, 1.0);  // cleared to 1, compare LESS, as the GPU does
  ReferenceRender result;
  result.depth.assign(pixel_count, std::numeric_limits<float>::infinity());

  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    glm::dvec4 clip[3];
    glm::dvec2 screen[3];
    bool behind = false;
    for (int corner = 0; corner < 3; ++corner) {
      clip[corner] =
          view.mvp * glm::dvec4(glm::dvec3(mesh.positions[mesh.triangles[t][corner]]), 1);
      behind = behind || clip[corner].w <= 0;
      // Viewport (0, 0, width, height): framebuffer x right, y down.
      screen[corner] = {(clip[corner].x / clip[corner].w * 0.5 + 0.5) * width,
                        (clip[corner].y / clip[corner].w * 0.5 + 0.5) * height};
    }
    if (behind) continue;
    const auto edge = [](glm::dvec2 a, glm::dvec2 b, glm::dvec2 p) {
      return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    };
    const double area = edge(screen[0], screen[1], screen[2]);
    if (area == 0) continue;
    const glm::dvec2 lo = glm::min(screen[0], glm::min(screen[1], screen[2]));
    const glm::dvec2 hi = glm::max(screen[0], glm::max(screen[1], screen[2]));
    const int x_begin = std::max(0, int(std::ceil(lo.x - 0.5)));
    const int x_end = std::min(width - 1, int(std::floor(hi.x - 0.5)));
    const int y_begin = std::max(0, int(std::ceil(lo.y - 0.5)));
    const int y_end = std::min(height - 1, int(std::floor(hi.y - 0.5)));
    for (int y = y_begin; y <= y_end; ++y)
      for (int x = x_begin; x <= x_end; ++x) {
        const glm::dvec2 p(x + 0.5, y + 0.5);
        // Screen-space barycentrics; either winding (no culling).
        const glm::dvec3 l(edge(screen[1], screen[2], p) / area,
                           edge(screen[2], screen[0], p) / area,
                           edge(screen[0], screen[1], p) / area);
        if (l.x < 0 || l.y < 0 || l.z < 0) continue;
        // Depth is affine in screen space; attributes are perspective-correct.
        const double z =
            l.x * clip[0].z / clip[0].w + l.y * clip[1].z / clip[1].w + l.z * clip[2].z / clip[2].w;
        const size_t i = size_t(y) * size_t(width) + size_t(x);
        if (z < 0 || z > 1 || !(z < depth[i])) continue;
        const glm::dvec3 perspective(l.x / clip[0].w, l.y / clip[1].w, l.z / clip[2].w);
        const double sum = perspective.x + perspective.y + perspective.z;
        depth[i] = z;
        hits[i] = {t, perspective / sum};
        result.depth[i] = float(1.0 / sum);
      }
  }

  const LinearTexture linear_texture(samples_texture ? texture : Image{1, 1, {0, 0, 0, 0}});
  const glm::dvec4 background = options.background;
  uint8_t background_bytes[4];
  for (int c = 0; c < 3; ++c) background_bytes[c] = encodeSrgb8(srgbToLinear(background[c]));
  background_bytes[3] = uint8_t(std::lround(background.a * 255.0));

  result.image = {width, height, std::vector<uint8_t>(pixel_count * 4)};
  result.coverage.assign(pixel_count, 0);
  for (size_t i = 0; i < pixel_count; ++i) {
    uint8_t* out = &result.image.rgba[i * 4];
    if (hits[i].triangle == UINT32_MAX) {
      std::copy(background_bytes, background_bytes + 4, out);
      continue;
    }
    result.coverage[i] = 1;
    const glm::uvec3 tri = mesh.triangles[hits[i].triangle];
    const glm::dvec3 l = hits[i].barycentric;
    const glm::dvec3 p = l.x * glm::dvec3(mesh.positions[tri.x]) +
                         l.y * glm::dvec3(mesh.positions[tri.y]) +
                         l.z * glm::dvec3(mesh.positions[tri.z]);
    glm::dvec3 n = l.x * glm::dvec3(normals[tri.x]) + l.y * glm::dvec3(normals[tri.y]) +
                   l.z * glm::dvec3(normals[tri.z]);
    const double length = glm::length(n);
    n = length > 0 ? n / length : glm::dvec3(0, 1, 0);
    const glm::dvec3 colour = shade(options, view, &linear_texture, p, n);
    for (int c = 0; c < 3; ++c) out[c] = encodeSrgb8(colour[c]);
    out[3] = 255;
  }
  return result;
}

}  // namespace polytile
