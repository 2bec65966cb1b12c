#include "render/render_setup.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "core/error.h"

namespace polytile {
namespace {

// Towards the light in eye space: from the upper left, behind the viewer.
constexpr glm::dvec3 kEyeLight{-0.4, 0.6, 0.7};

std::string number(double value) {
  std::string text = std::to_string(value);
  // std::to_string prints six decimals; trim the zeros so "3.000000" reads "3".
  if (text.find('.') != std::string::npos) {
    text.erase(text.find_last_not_of('0') + 1);
    if (text.back() == '.') text.pop_back();
  }
  return text;
}

void checkRange(std::string_view what, const char* name, double value, double lo, double hi) {
  if (!std::isfinite(value) || value < lo || value > hi)
    throw Error(std::string(what) + ": " + name + " is " + number(value) + "; it must be in [" +
                number(lo) + ", " + number(hi) + "]");
}

}  // namespace

void checkRenderOptions(const RenderOptions& options, std::string_view what) {
  const std::string prefix(what);
  if (options.width < 1 || options.height < 1 || options.width > kMaxRenderDimension ||
      options.height > kMaxRenderDimension)
    throw Error(prefix + ": an image of " + std::to_string(options.width) + " x " +
                std::to_string(options.height) + " pixels; width and height must be in [1, " +
                std::to_string(kMaxRenderDimension) + "]");
  if (options.msaa != 1 && options.msaa != 2 && options.msaa != 4 && options.msaa != 8)
    throw Error(prefix + ": msaa " + std::to_string(options.msaa) +
                " is not a sample count; use 1 (off), 2, 4 or 8");
  if (options.frames < 1 || options.frames > kMaxRenderFrames)
    throw Error(prefix + ": frames is " + std::to_string(options.frames) + "; it must be in [1, " +
                std::to_string(kMaxRenderFrames) + "]");
  if (options.mode != ShadingMode::Plain && options.mode != ShadingMode::Triplanar &&
      options.mode != ShadingMode::Normals && !isPolycellMode(options.mode))
    throw Error(prefix + ": unknown shading mode " + std::to_string(int(options.mode)));
  const Camera& camera = options.camera;
  checkRange(what, "camera yaw (degrees)", camera.yaw_degrees, -1e6, 1e6);
  checkRange(what, "camera pitch (degrees)", camera.pitch_degrees, -89, 89);
  checkRange(what, "camera field of view (degrees)", camera.fov_degrees, 1, 170);
  checkRange(what, "camera distance", camera.distance, 0, 1e30);
  checkRange(what, "texture scale", options.texture_scale, 0, 1e30);
  const char* const kBackground[] = {"background red", "background green", "background blue",
                                     "background alpha"};
  for (int c = 0; c < 4; ++c) checkRange(what, kBackground[c], options.background[c], 0, 1);
}

RenderView makeRenderView(const Bounds& bounds, const RenderOptions& options) {
  RenderView view;
  const glm::dvec3 centre = 0.5 * (bounds.min + bounds.max);
  const glm::dvec3 extent = bounds.extent();
  const double diagonal = glm::length(extent);
  const double radius = std::max(0.5 * diagonal, 1e-30);

  // Frame the bounding sphere in the narrower of the two fields of view.
  const double aspect = double(options.width) / double(options.height);
  const double fov_y = glm::radians(options.camera.fov_degrees);
  const double fov_x = 2.0 * std::atan(std::tan(0.5 * fov_y) * aspect);
  const double distance = options.camera.distance > 0
                              ? options.camera.distance
                              : radius / std::sin(0.5 * std::min(fov_x, fov_y));
  const double yaw = glm::radians(options.camera.yaw_degrees);
  const double pitch = glm::radians(options.camera.pitch_degrees);
  const glm::dvec3 direction(std::cos(pitch) * std::sin(yaw), std::sin(pitch),
                             std::cos(pitch) * std::cos(yaw));
  view.eye = centre + distance * direction;
  view.view = glm::lookAtRH(view.eye, centre, glm::dvec3(0, 1, 0));

  // Depth range: the bounding sphere with a margin; a camera inside it keeps a near plane at
  // a small fraction of the radius (closer geometry is clipped).
  const double near_plane = std::max(distance - radius, 1e-3 * radius) * 0.99;
  const double far_plane = (distance + radius) * 1.01;
  view.projection = glm::perspectiveRH_ZO(fov_y, aspect, near_plane, far_plane);
  view.projection[1][1] *= -1.0;  // Vulkan's y points down the framebuffer
  view.mvp = view.projection * view.view;
  view.light = glm::normalize(glm::transpose(glm::dmat3(view.view)) * kEyeLight);

  const double scale = options.texture_scale > 0 ? options.texture_scale : diagonal / 8.0;
  view.texture_frequency = 1.0 / std::max(scale, 1e-30);

  // Project along the axis of least extent (the first on ties), as the triplanar mode
  // projects along that axis: x -> (z, -y), y -> (x, z), z -> (x, -y).
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (extent[a] < extent[axis]) axis = a;
  if (axis == 0) {
    view.plain_u = {0, 0, 1};
    view.plain_v = {0, -1, 0};
  } else if (axis == 1) {
    view.plain_u = {1, 0, 0};
    view.plain_v = {0, 0, 1};
  } else {
    view.plain_u = {1, 0, 0};
    view.plain_v = {0, -1, 0};
  }
  return view;
}

double srgbToLinear(double encoded) {
  return encoded <= 0.04045 ? encoded / 12.92 : std::pow((encoded + 0.055) / 1.055, 2.4);
}

double linearToSrgb(double linear) {
  return linear <= 0.0031308 ? linear * 12.92 : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

uint8_t encodeSrgb8(double linear) {
  return uint8_t(std::lround(linearToSrgb(std::clamp(linear, 0.0, 1.0)) * 255.0));
}

void checkTexture(const Image& texture, std::string_view what) {
  if (texture.width < 1 || texture.height < 1)
    throw Error(std::string(what) + ": the texture is " + std::to_string(texture.width) + " x " +
                std::to_string(texture.height) + " pixels; it needs at least 1 x 1");
  if (texture.rgba.size() != size_t(texture.width) * size_t(texture.height) * 4)
    throw Error(std::string(what) + ": the texture holds " + std::to_string(texture.rgba.size()) +
                " bytes; " + std::to_string(texture.width) + " x " +
                std::to_string(texture.height) + " RGBA pixels need " +
                std::to_string(size_t(texture.width) * size_t(texture.height) * 4));
}

std::vector<Image> mipChain(const Image& texture) {
  // Source texels [s, s + 1) overlapping destination texel d's footprint
  // [d * ratio, (d + 1) * ratio), with their overlap as weight (the weights sum to ratio).
  struct Tap {
    int source;
    double weight;
  };
  const auto taps = [](int source_size, int size) {
    auto all = std::vector<std::vector<Tap>>(size_t(size));
    const double ratio = double(source_size) / double(size);
    for (int d = 0; d < size; ++d) {
      const double lo = d * ratio, hi = (d + 1) * ratio;
      for (int s = int(std::floor(lo)); s < int(std::ceil(hi)) && s < source_size; ++s) {
        const double weight = std::min(hi, double(s + 1)) - std::max(lo, double(s));
        if (weight > 0) all[size_t(d)].push_back({s, weight / ratio});
      }
    }
    return all;
  };

  std::vector<Image> levels{texture};
  // Linear-light copy of the level being reduced.
  std::vector<glm::dvec4> linear(size_t(texture.width) * size_t(texture.height));
  for (size_t i = 0; i < linear.size(); ++i) {
    const uint8_t* texel = &texture.rgba[i * 4];
    linear[i] = {srgbToLinear(texel[0] / 255.0), srgbToLinear(texel[1] / 255.0),
                 srgbToLinear(texel[2] / 255.0), texel[3] / 255.0};
  }
  int width = texture.width, height = texture.height;
  while (width > 1 || height > 1) {
    const int next_width = std::max(1, width / 2), next_height = std::max(1, height / 2);
    const auto x_taps = taps(width, next_width), y_taps = taps(height, next_height);
    std::vector<glm::dvec4> next(size_t(next_width) * size_t(next_height), glm::dvec4(0.0));
    Image level{next_width, next_height, std::vector<uint8_t>(next.size() * 4)};
    for (int y = 0; y < next_height; ++y)
      for (int x = 0; x < next_width; ++x) {
        glm::dvec4 sum(0.0);
        for (const Tap& ty : y_taps[size_t(y)])
          for (const Tap& tx : x_taps[size_t(x)])
            sum += ty.weight * tx.weight *
                   linear[size_t(ty.source) * size_t(width) + size_t(tx.source)];
        const size_t i = size_t(y) * size_t(next_width) + size_t(x);
        next[i] = sum;
        for (int c = 0; c < 3; ++c) level.rgba[i * 4 + size_t(c)] = encodeSrgb8(sum[c]);
        level.rgba[i * 4 + 3] = uint8_t(std::lround(std::clamp(sum.a, 0.0, 1.0) * 255.0));
      }
    levels.push_back(std::move(level));
    linear = std::move(next);
    width = next_width;
    height = next_height;
  }
  return levels;
}

}  // namespace polytile
