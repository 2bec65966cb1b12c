#include "pipeline/render_pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>

#include "core/error.h"
#include "mapping/polycell_gpu.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "render/render_setup.h"
#include "vk/context.h"
#include "wang/tile_set.h"

namespace polytile {

namespace {
constexpr std::pair<RenderShader, std::string_view> kShaderNames[] = {
    {RenderShader::Polytile, "polytile"}, {RenderShader::Triplanar, "triplanar"},
    {RenderShader::Naive, "naive"},       {RenderShader::Polycube, "polycube"},
    {RenderShader::Cells, "cells"},       {RenderShader::Distortion, "distortion"},
    {RenderShader::Borders, "borders"},   {RenderShader::Plain, "plain"}};
}  // namespace

std::string_view renderShaderName(RenderShader shader) {
  for (const auto& [value, name] : kShaderNames)
    if (value == shader) return name;
  return "?";
}

RenderShader parseRenderShader(std::string_view name) {
  std::string names;
  for (const auto& [value, known] : kShaderNames) {
    if (known == name) return value;
    names += (names.empty() ? "" : ", ") + std::string(known);
  }
  throw Error("unknown shader '" + std::string(name) + "'; use one of " + names);
}

bool renderShaderNeedsTexture(RenderShader shader) {
  return shader == RenderShader::Triplanar || shader == RenderShader::Naive || shader == RenderShader::Plain;
}

ShadingMode shadingModeOf(RenderShader shader) {
  switch (shader) {
    case RenderShader::Triplanar: return ShadingMode::Triplanar;
    case RenderShader::Plain: return ShadingMode::Plain;
    case RenderShader::Cells: return ShadingMode::Cells;
    case RenderShader::Distortion: return ShadingMode::Distortion;
    case RenderShader::Borders: return ShadingMode::TileBorders;
    default: return ShadingMode::Polytile;
  }
}

Image renderDeferred(Renderer& renderer, GpuPolycellMapper& mapper, const Mesh& mesh, const RenderOptions& options) {
  const GBuffer gbuffer = renderer.renderGBuffer(options);
  const RenderView view = makeRenderView(options.frame_bounds ? *options.frame_bounds : meshBounds(mesh), options);
  GpuPolycellMapper::ShadeInput input = GpuPolycellMapper::shadeInputOf(gbuffer);
  input.lit = options.lit;
  input.mip0 = !options.mipmaps;
  input.camera_position = glm::vec3(view.eye);
  input.light_direction = glm::vec3(view.light);
  const std::vector<glm::vec4> colours = mapper.shade(input);
  Image image{gbuffer.width, gbuffer.height, std::vector<uint8_t>(colours.size() * 4)};
  for (size_t i = 0; i < colours.size(); ++i) {
    const bool covered = gbuffer.coverage[i] != 0;
    for (int c = 0; c < 3; ++c)
      image.rgba[i * 4 + size_t(c)] = covered ? encodeSrgb8(colours[i][c]) : uint8_t(std::lround(options.background[c] * 255.0));
    image.rgba[i * 4 + 3] = covered ? 255 : uint8_t(std::lround(options.background.a * 255.0));
  }
  return image;
}

Mesh polycubeMesh(const PolytileAsset& asset) {
  Mesh mesh;
  const PolycubeSurface& surface = asset.surface;
  mesh.positions.reserve(surface.vertices.size());
  for (const PolycubeSurface::Vertex& vertex : surface.vertices)
    mesh.positions.push_back(glm::vec3(asset.grid.toWorld(glm::dvec3(vertex.lattice))));
  mesh.triangles.reserve(surface.faces.size() * 2);
  for (const PolycubeSurface::Face& face : surface.faces) {
    mesh.triangles.push_back({face.vertices[0], face.vertices[1], face.vertices[2]});
    mesh.triangles.push_back({face.vertices[0], face.vertices[2], face.vertices[3]});
  }
  return mesh;
}

RenderViewResult renderView(gpu::Context& context, const Mesh& input_mesh,
                            const PolytileAsset& asset, const Image* texture,
                            const RenderViewOptions& options) {
  // The mesh the asset maps (its subdivision, when it was built with one): the same surface.
  const Mesh mesh = assetMesh(asset, input_mesh, "render");
  const bool needs_texture = renderShaderNeedsTexture(options.shader);
  if (needs_texture && (texture == nullptr || texture->rgba.empty()))
    throw Error("render: the " + std::string(renderShaderName(options.shader)) +
                " shader needs the texture the asset was built from (--texture)");
  if (options.turntable < 1 || options.turntable > 64)
    throw Error("render: turntable must be in [1, 64], not " + std::to_string(options.turntable));

  RenderOptions render = options.render;
  render.mode = shadingModeOf(options.shader);
  // Every shader frames the mesh's own box, so the polycube is drawn in the mesh's view.
  if (!render.frame_bounds) render.frame_bounds = meshBounds(mesh);

  // The asset whose tiles are drawn: the naive ablation rebuilds them unmatched.
  const PolytileAsset* drawn = &asset;
  PolytileAsset naive;
  if (options.shader == RenderShader::Naive) {
    TileSetOptions tile_options = tileSetOptionsOf(asset, options.threads);
    tile_options.colouring.naive = true;
    naive = withTileSet(asset, buildTileSet(asset.surface, *texture, tile_options));
    drawn = &naive;
  }
  const Mesh polycube = options.shader == RenderShader::Polycube ? polycubeMesh(asset) : Mesh{};
  const Mesh& drawn_mesh = options.shader == RenderShader::Polycube ? polycube : mesh;

  std::unique_ptr<PolycellResources> resources;
  std::optional<PolycellTables> tables;
  RenderViewResult result;
  if (isPolycellMode(render.mode)) {
    tables = buildPolycellTables(*drawn, &mesh);
    resources = std::make_unique<PolycellResources>(context, *tables, *drawn);
    result.polycell_bytes = resources->deviceBytes();
  }
  Renderer renderer(context, drawn_mesh, needs_texture ? *texture : Image{});
  renderer.setPolycell(resources.get());
  // The polycube coordinates belong to the mesh's vertices; the polycube shader draws the
  // polycube, whose own positions are already on it.
  result.optimized_coordinates = isPolycellMode(render.mode) &&
                                 options.shader != RenderShader::Polycube &&
                                 !options.raw_positions && !asset.polycube_positions.empty();
  if (result.optimized_coordinates) renderer.setPolytilePositions(asset.polycube_positions);
  // Every triangle with the one pipeline that handles every case: a render of a few views
  // would pay more for the specialized pipelines' compiles (tens of ms each on lavapipe) than
  // they save (a few ms a 720p frame); the viewer, which draws frame after frame, splits them.
  const bool deferred = options.deferred && render.mode == ShadingMode::Polytile;
  if (options.deferred && !deferred)
    throw Error("render: --deferred draws the polytile, naive and polycube shaders only");
  if (deferred && render.msaa != 1)
    throw Error("render: the deferred path shades one sample per pixel; use msaa 1");
  std::unique_ptr<GpuPolycellMapper> mapper;
  if (deferred) mapper = std::make_unique<GpuPolycellMapper>(context, *resources);

  const int views = options.turntable;
  result.image = {render.width * views, render.height, std::vector<uint8_t>(size_t(render.width) * size_t(views) * size_t(render.height) * 4)};
  for (int view = 0; view < views; ++view) {
    RenderOptions view_options = render;
    view_options.camera.yaw_degrees = render.camera.yaw_degrees + 360.0 * view / views;
    RenderResult frame;
    if (deferred) frame.image = renderDeferred(renderer, *mapper, drawn_mesh, view_options);
    else frame = renderer.render(view_options);
    result.gpu_frame_ms.insert(result.gpu_frame_ms.end(), frame.gpu_frame_ms.begin(), frame.gpu_frame_ms.end());
    for (int y = 0; y < render.height; ++y)
      std::memcpy(&result.image.rgba[(size_t(y) * size_t(result.image.width) + size_t(view) * size_t(render.width)) * 4],
                  &frame.image.rgba[size_t(y) * size_t(render.width) * 4], size_t(render.width) * 4);
  }
  return result;
}

}  // namespace polytile
