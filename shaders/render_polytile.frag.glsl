// The polytile shading modes: the runtime include (polytile.glsl, set kRenderPolytileSet) on
// the mapped position (_POLYTILE_POS: the optimized polycube coordinates, or the object-space
// position) and its screen derivatives; lighting and the distortion measure use the real
// surface (object position and normal). Specialization constants pick the view (kView:
// 0 the tiles, 1 cells coloured by class, 2 a distortion heat map, 3 the tiles with their
// borders drawn), the filter (kLevel0: mip level 0 only, the CPU reference's filter), the
// thin-part blend (kThinParts) and the lighting (kLit): a uniform would leave every view's code
// in the shader, and a CPU device runs all of it.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"
// The cells the triangles drawn map through (kPolytileCells*: 0 direct Flat4b records, 1 direct
// records of no Stair6b cell, 2 any; triangleCases in host/mapping/polycell_map.h).
layout(constant_id = 3) const uint kCells = 2u;
// The tables store every brick (PolycellResources::everyBrick): the lookup skips the brick index.
layout(constant_id = 4) const bool kEveryBrick = false;
#define POLYTILE_CELLS kCells
#define POLYTILE_EVERY_BRICK kEveryBrick
#define POLYTILE_SET kRenderPolytileSet
#include "polytile.glsl"

layout(std140, set = kRenderSet, binding = kRenderUniformsBinding) uniform Uniforms {
  RenderUniforms u;
};

layout(constant_id = 0) const uint kView = 0u;
layout(constant_id = 1) const bool kLevel0 = false;
// false: the triangles drawn cannot need the thin-part blend's second mapping
// (thinPartTriangles in host/mapping/polycell_map.h), so they take polytileMap alone, which a
// CPU device runs without the blend's loop.
layout(constant_id = 2) const bool kThinParts = true;
// Lit (RenderOptions::lit), as render_plain.frag: unlit, the tile views neither light nor read
// the object position (nor, but for the blend, the normal).
layout(constant_id = 5) const bool kLit = true;

layout(location = 0) in vec3 object_position;
layout(location = 1) in vec3 object_normal;
layout(location = kRenderPolytilePositionLocation) in vec3 polytile_position;

layout(location = 0) out vec4 out_colour;

// Colours per cell class (CellClass 3..8), fallbacks darkened; magenta: unmapped.
vec3 classColour(uint cell_class) {
  const vec3 colours[6] = vec3[6](vec3(0.90, 0.30, 0.25), vec3(0.95, 0.70, 0.20), vec3(0.35, 0.70, 0.35),
                                  vec3(0.25, 0.55, 0.90), vec3(0.60, 0.40, 0.85), vec3(0.30, 0.80, 0.80));
  return cell_class >= 3u && cell_class <= 8u ? colours[cell_class - 3u] : vec3(1.0, 0.0, 1.0);
}

// Blue (isotropic) through green and yellow to red (anisotropy 4 and more), on log2.
vec3 heat(float anisotropy) {
  const float x = clamp(log2(max(anisotropy, 1.0)) / 2.0, 0.0, 1.0);
  return clamp(vec3(2.0 * x - 0.5, 1.5 - abs(2.0 * x - 1.0) * 1.5, 1.0 - 2.0 * x), 0.0, 1.0);
}

// Anisotropy of surface -> tile from the screen derivatives of both (a 2x2 in the tangent
// basis of dpdx, dpdy).
float anisotropy(vec3 dpdx, vec3 dpdy, vec2 duv_dx, vec2 duv_dy) {
  const float a11 = length(dpdx);
  if (a11 <= 0.0) return 1.0;
  const vec3 e1 = dpdx / a11;
  const float a12 = dot(dpdy, e1);
  const float a22 = length(dpdy - a12 * e1);
  if (a22 <= 0.0) return 1.0;
  // J = B S^-1, S = [[a11, a12], [0, a22]] (columns: screen x, y in the tangent basis).
  const mat2 s_inverse = mat2(vec2(1.0 / a11, 0.0), vec2(-a12 / (a11 * a22), 1.0 / a22));
  const mat2 j = mat2(duv_dx, duv_dy) * s_inverse;
  const float p = dot(j[0], j[0]) + dot(j[1], j[1]);
  const float det = abs(determinant(j));
  const float root = sqrt(max(p * p - 4.0 * det * det, 0.0));
  const float s1 = sqrt(0.5 * (p + root)), s2 = sqrt(max(0.5 * (p - root), 0.0));
  return s2 > 0.0 ? s1 / s2 : 1e3;
}

void main() {
  PolytileMapping m;
  vec4 texel;
  if (kThinParts) {
    texel = polytileTextureBlend(polytile_position, object_normal, dFdxFine(polytile_position),
                                 dFdyFine(polytile_position), kLevel0, m);
  } else {
    m = polytileMap(polytile_position, dFdxFine(polytile_position), dFdyFine(polytile_position));
    PolytileMapping sampled = m;
    if (kLevel0) sampled.footprint = 0.0;
    texel = polytileSample(sampled);
  }
  // The real surface's footprint, for the distortion view (outside the branches below, which
  // depend on the mapping: derivatives need uniform control flow).
  const vec3 dsdx = dFdxFine(object_position), dsdy = dFdyFine(object_position);
  const uint view = kView;
  vec3 albedo;
  if (m.kind == kPolytileUnmapped) {
    albedo = vec3(1.0, 0.0, 1.0);
  } else if (view == 1u) {
    albedo = classColour(m.cell_class) * (m.kind == kPolytileKindDirect + 1u ? 1.0 : 0.45);
  } else if (view == 2u) {
    albedo = heat(anisotropy(dsdx, dsdy, m.duv_dx, m.duv_dy));  // surface -> tile
  } else {
    albedo = texel.rgb;
    if (view == 3u) {
      // Tile borders: about one pixel wide, from the tile coordinate's screen footprint.
      const vec2 footprint = abs(m.duv_dx) + abs(m.duv_dy);
      const vec2 edge = min(m.tile_uv, 1.0 - m.tile_uv) / max(footprint, vec2(1e-6));
      if (min(edge.x, edge.y) < 1.0) albedo = vec3(1.0, 0.9, 0.1);
    }
  }
  vec3 colour = albedo;
  if (kLit) {
    const float length_n = length(object_normal);
    const vec3 n = length_n > 0.0 ? object_normal / length_n : vec3(0.0, 1.0, 0.0);
    colour = renderLight(albedo, n, u.camera_position.xyz - object_position, u.light_direction.xyz, true);
  }
  out_colour = vec4(colour, 1.0);
}
