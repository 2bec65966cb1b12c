// polytile.glsl: the polycell mapping as an include for any Vulkan shader (DESIGN §4).
//
//   #define POLYTILE_SET 1          // the descriptor set the three bindings live in
//   #include "polytile.glsl"
//   ...
//   vec4 albedo = polytileTexture(object_position, dFdx(object_position), dFdy(object_position));
//
// Pass the object-space position the asset was built in (or the optimized polycube-space
// attribute) and its screen derivatives. Never let the hardware differentiate the tile
// coordinate: it jumps at tile borders; polytileTexture takes the filter's level from the
// position's derivatives pushed through the projection's Jacobian. Bindings and table layout:
// shared/polytile_layout.h. No push constants. The CPU reference is mapPoint() in
// host/mapping/polycell_map.cpp; the two agree to float precision.
#ifndef POLYTILE_GLSL
#define POLYTILE_GLSL

#ifndef POLYTILE_SET
#error "polytile.glsl: #define POLYTILE_SET (the descriptor set of its bindings) before including it"
#endif

#include "shared/polytile_layout.h"
#include "polytile_projection.glsl"

// Whether the tables store every brick (kPolytileEveryBrick in the uniforms' offsets.x): an
// includer that knows it (a specialization constant, say) defines it true first, and the lookup
// then skips the brick index, one dependent fetch a fragment.
#ifndef POLYTILE_EVERY_BRICK
#define POLYTILE_EVERY_BRICK false
#endif

layout(std140, set = POLYTILE_SET, binding = kPolytileUniformsBinding) uniform PolytileUniformBlock {
  PolytileUniforms polytile_uniforms;
};
layout(set = POLYTILE_SET, binding = kPolytileTablesBinding) uniform usamplerBuffer polytile_tables;
#ifndef POLYTILE_NO_TILES
layout(set = POLYTILE_SET, binding = kPolytileTilesBinding) uniform sampler2DArray polytile_tiles;
#endif

struct PolytileMapping {
  uint kind;         // kPolytileKind* + 1, or 0 when unmapped
  uint cell_class;   // class of the projecting cell (CellClass values)
  ivec3 cell;        // lattice vertex whose record was read
  vec3 surface;      // projected point, grid coordinates
  uint face;         // polycube surface face
  vec2 face_uv;      // [0, 1]^2 in the face's frame
  uint tile;         // array layer
  uint rotation;     // quarter turns
  vec2 tile_uv;      // stored tile coordinates, gutter excluded
  vec2 duv_dx;       // d tile_uv / d screen x and y (zero without derivatives)
  vec2 duv_dy;
  float footprint;   // max(|duv_dx|^2, |duv_dy|^2): the filter's footprint, squared
  int facelet_axis;  // the face's axis and outward normal
  vec3 facelet_normal;
  bool slab_across;  // the cell across the face's plane can map to the opposite face
};

const uint kPolytileUnmapped = 0u;

// Texel i of the lookup tables: two words.
uvec2 polytileTexel(uint i) { return texelFetch(polytile_tables, int(i)).xy; }

// Unit axis vector of a face frame: +-e_axis.
vec3 polytileAxis(int axis, float sign_value) {
  vec3 e = vec3(0.0);
  e[axis] = sign_value;
  return e;
}

// The mapping of grid point g (cube edge 1) through the record of lattice vertex v; with
// `outside` (the cell across a thin part), g may lie in a neighbouring cell and is mirrored
// through their shared face into v's.
PolytileMapping polytileMapThroughCell(vec3 g, ivec3 v, bool outside, vec3 dpdx, vec3 dpdy) {
  PolytileMapping m;
  m.kind = kPolytileUnmapped;
  m.cell_class = 0u;
  m.cell = ivec3(0);
  m.surface = vec3(0.0);
  m.face = 0u;
  m.face_uv = vec2(0.0);
  m.tile = 0u;
  m.rotation = 0u;
  m.tile_uv = vec2(0.0);
  m.duv_dx = vec2(0.0);
  m.duv_dy = vec2(0.0);
  m.footprint = 0.0;
  m.facelet_axis = 0;
  m.facelet_normal = vec3(0.0);
  m.slab_across = false;

  const float inverse_size = polytile_uniforms.origin.w;
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, polytile_uniforms.lattice.xyz))) return m;
  m.cell = v;
  const uvec3 b = uvec3(v) >> kPolytileBrickShift;
  const uvec3 bricks = uvec3(polytile_uniforms.bricks.xyz);
  const uint brick_slot = b.x + bricks.x * (b.y + bricks.y * b.z);
  const uint brick = POLYTILE_EVERY_BRICK ? brick_slot : polytileTexel(polytile_uniforms.offsets.y + brick_slot).x;
  if (!POLYTILE_EVERY_BRICK && brick == kPolytileNoCell) return m;
  const uvec3 local = uvec3(v) & (kPolytileBrickSize - 1u);
  const uvec2 record =
      polytileTexel(polytile_uniforms.offsets.z + brick * kPolytileBrickSize * kPolytileBrickSize * kPolytileBrickSize +
                    local.x + kPolytileBrickSize * (local.y + kPolytileBrickSize * local.z));
  const uint head = record.x;
  if (head == kPolytileNoCell) return m;
  uint facelet_word = record.y;
  const uint config = head & kPolytileRecordConfigMask;
  const uint kind = POLYTILE_CELLS != kPolytileCellsAny ? kPolytileKindDirect : (head >> kPolytileKindShift) & 3u;
  // A direct record's target is the cell itself, a rectangular one's its neighbour across the
  // merge side; only the last resort (rare) reads its target.
  ivec3 target = v;
  if (kind == kPolytileKindRectangular) {
    const int side = ((head >> kPolytileMergeSideBit) & 1u) != 0u ? 1 : -1;
    target += mix(ivec3(0), ivec3(side), equal(ivec3(int((head >> kPolytileMergeAxisShift) & 3u)), ivec3(0, 1, 2)));
  } else if (kind == kPolytileKindNearest) {
    const uint entry = polytile_uniforms.offsets.w + record.y * kPolytileNearestTexels;
    const uvec2 first = polytileTexel(entry);
    facelet_word = first.x;
    target = ivec3(int(first.y & 0xFFFFu), int(first.y >> 16), int(polytileTexel(entry + 1u).x));
  }
  const uint facelet_base = facelet_word & kPolytileFaceletBaseMask;

  // Cell-local coordinates of the target and d q / d g (diagonal).
  vec3 q = g - vec3(target);
  vec3 dq_dg = vec3(1.0);
  if (kind == kPolytileKindRectangular) {
    // The two cells as one box, squeezed along the merge axis onto the target cell.
    const int axis = int((head >> kPolytileMergeAxisShift) & 3u);
    const float side = ((head >> kPolytileMergeSideBit) & 1u) != 0u ? 1.0 : -1.0;
    q[axis] = (q[axis] + 0.5 * side) * 0.5;
    dq_dg[axis] = 0.5;
  } else if (kind == kPolytileKindNearest) {
    dq_dg = vec3(lessThanEqual(abs(q), vec3(0.5)));
  } else if (outside) {
    // The cell across a thin part: g, in the neighbouring cell, mirrored through the cell face
    // between them (clamped onto that face, a face of another axis here would map it rank 1).
    const bvec3 beyond = greaterThan(abs(q), vec3(0.5));
    q = mix(q, sign(q) * (1.0 - abs(q)), beyond);
    dq_dg = mix(vec3(1.0), vec3(-1.0), beyond);
  }
  q = clamp(q, vec3(-0.5), vec3(0.5));

  // The position's screen steps in cell units, through dq / dg (diagonal).
  const PolytileProjection projection =
      polytileProjectInCell(config, q, dq_dg * (dpdx * inverse_size), dq_dg * (dpdy * inverse_size));
  if (!projection.valid) return m;
  const int axis = projection.axis;
  const int octant = projection.octant;
  m.surface = vec3(target) + projection.point;
  m.cell_class = config & kPolytileConfigClassMask;

  // The facelet's surface face: its index among the set bits of the facelet mask.
  const int lower = axis == 0 ? 1 : 0;
  const int higher = axis == 2 ? 1 : 2;
  const uint bit = uint(4 * axis + ((octant >> lower) & 1) + 2 * ((octant >> higher) & 1));
  const uint mask = config >> kPolytileConfigFaceletShift;
  const uint facelet = uint(bitCount(mask & ((1u << bit) - 1u)));
  // The face and its (tile, rotation) in one texel.
  const uvec2 facelet_texel = polytileTexel(polytile_uniforms.offsets2.x + facelet_base + facelet);
  m.face = facelet_texel.x;
  const uint face_word = facelet_texel.y;
  m.tile = face_word & kPolytileTileMask;
  m.rotation = face_word >> kPolytileRotationShift;

  const bool solid_on_plus = ((octant >> axis) & 1) != 0;
  m.facelet_axis = axis;
  m.facelet_normal = polytileAxis(axis, solid_on_plus ? -1.0 : 1.0);  // out of the solid cube
  m.slab_across = ((facelet_word >> (kPolytileSlabShift + uint(2 * axis) + (solid_on_plus ? 1u : 0u))) & 1u) != 0u;

  // The point from the centre of the face's solid cube (along the face's axis it is not read).
  const vec3 from_centre =
      projection.point + 0.5 - vec3(ivec3(octant & 1, (octant >> 1) & 1, (octant >> 2) & 1));
  // Stored tile coordinates and their screen steps through the tile frame (signed axes).
  const uint frame = face_word >> kPolytileTileFrameShift;
  const int axis_u = int(frame & 3u), axis_v = int((frame >> 3) & 3u);
  const vec2 frame_sign = vec2((frame & 4u) != 0u ? -1.0 : 1.0, (frame & 32u) != 0u ? -1.0 : 1.0);
  m.tile_uv = clamp(0.5 + frame_sign * vec2(from_centre[axis_u], from_centre[axis_v]), 0.0, 1.0);
  m.duv_dx = frame_sign * vec2(projection.dpoint_x[axis_u], projection.dpoint_x[axis_v]);
  m.duv_dy = frame_sign * vec2(projection.dpoint_y[axis_u], projection.dpoint_y[axis_v]);
  m.footprint = projection.step_squared;  // the tile axes span the facelet's plane

  // The face's own frame (faceFrame in host/wang/edge_colouring.cpp; a shader that reads only
  // the tile drops it): side faces have v = up, top and bottom u = the axis after up.
  const vec3 n = m.facelet_normal;
  const int up = polytile_uniforms.lattice.w;
  vec3 fu, fv;
  if (axis != up) {
    fv = polytileAxis(up, 1.0);
    fu = cross(fv, n);
  } else {
    fu = polytileAxis((up + 1) % 3, 1.0);
    fv = cross(n, fu);
  }
  m.face_uv = clamp(vec2(dot(fu, from_centre), dot(fv, from_centre)) + 0.5, 0.0, 1.0);
  m.kind = kind + 1u;
  return m;
}

// The lattice vertex of grid point g (cube edge 1), or -1 outside the lattice.
ivec3 polytileNearestCell(vec3 g) {
  const vec3 rounded = floor(g + 0.5);
  return any(lessThan(rounded, vec3(0.0))) || any(greaterThanEqual(rounded, vec3(polytile_uniforms.lattice.xyz)))
             ? ivec3(-1)
             : ivec3(rounded);
}

// The mapping of an object-space position (the asset's build space, or _POLYTILE_POS) with
// its screen derivatives.
PolytileMapping polytileMap(vec3 position, vec3 dpdx, vec3 dpdy) {
  const vec3 g = (position - polytile_uniforms.origin.xyz) * polytile_uniforms.origin.w;
  return polytileMapThroughCell(g, polytileNearestCell(g), false, dpdx, dpdy);
}

// Thin parts: a side of a part thinner than a cube shares its cells with the other side, so
// where the face found faces away from the surface normal, the cell across that face's plane
// maps it too, and the colour blends the two (rather than switching, a jump wherever the normal
// turns) with this weight of the cell across, from the cosines of the face found (`away`) and
// of the face across (`facing`) with the unit normal (mapPointBlend in
// host/mapping/polycell_map.cpp). Where the two faces are opposite (a slab one cube thick),
// what these weights of the two cells leave to neither fades across the cell face between them
// (kPolytileSlabBand).
float polytileAcrossWeight(float away, float facing) {
  return smoothstep(kPolytileAwayNear, kPolytileAwayFar, -away) *
         smoothstep(kPolytileAcrossLow, kPolytileAcrossHigh, facing);
}

// The tile array coordinate (xy, layer) of stored tile coordinates: inside the tile's slot
// (gutters included; one slot a layer unless the layers are atlases, uniforms.offsets2.w),
// pinned to the circle of kPolytileCornerRadius texels around a tile corner within it. One
// division (a CPU device divides lane by lane): the slot's row and layer come from reciprocals,
// exact while tile indices stay below 2^20 (the +0.5 keeps a product's rounding inside its
// floor's interval).
vec3 polytileTexcoord(uint tile, vec2 tile_uv) {
  const float t = float(polytile_uniforms.tiles.x);
  const float g = float(polytile_uniforms.tiles.y);
  const float columns = float(max(polytile_uniforms.offsets2.w, 1u));
  const float inverse_layer_texels = 1.0 / ((t + 2.0 * g) * columns);  // of a layer side
  const float inverse_columns = (t + 2.0 * g) * inverse_layer_texels;
  vec2 texels = tile_uv * t;
  const vec2 corner = floor(tile_uv + 0.5) * t;
  const vec2 from_corner = texels - corner;
  const float squared_distance = dot(from_corner, from_corner);
  if (squared_distance > 0.0 && squared_distance < kPolytileCornerRadius * kPolytileCornerRadius)
    texels = corner + from_corner * (kPolytileCornerRadius * inversesqrt(squared_distance));
  const float index = float(tile);
  const float layer = floor((index + 0.5) * (inverse_columns * inverse_columns));
  const float slot = index - layer * (columns * columns);
  const float row = floor((slot + 0.5) * inverse_columns);
  const vec2 slot_origin = vec2(slot - row * columns, row) * (t + 2.0 * g);
  return vec3((slot_origin + g + texels) * inverse_layer_texels, layer);
}

#ifndef POLYTILE_NO_TILES
// The texel of a mapping, filtered with the footprint of the position's derivatives: the level
// an isotropic filter takes from textureGrad's gradients (lambda = log2 rho, rho the longer
// screen step in texels, Vulkan's "Scale Factor Operation"), given to textureLod. The same
// level as textureGrad without anisotropic filtering (and a little cheaper on a CPU device).
// The level is capped at the coarsest stored one so the filter never reads past a gutter.
vec4 polytileSample(PolytileMapping m) {
  if (m.kind == kPolytileUnmapped) return vec4(1.0, 0.0, 1.0, 1.0);
  const float texels_per_tile = float(polytile_uniforms.tiles.x);
  // log2 rho = log2(rho^2) / 2: no square roots.
  const float rho_squared = m.footprint * (texels_per_tile * texels_per_tile);
  const float coarsest = float(polytile_uniforms.tiles.z - 1);
  const float level = min(0.5 * log2(max(rho_squared, 1e-30)), coarsest);
  return textureLod(polytile_tiles, polytileTexcoord(m.tile, m.tile_uv), level);
}

vec4 polytileTexture(vec3 position, vec3 dpdx, vec3 dpdy) {
  return polytileSample(polytileMap(position, dpdx, dpdy));
}

// The texel with the surface normal (object space, any length): on the far side of a thin
// part, the blend of the two mappings (polytileAcrossWeight), and in `dominant` the one that
// weighs more (the cell across from weight 1/2), for what shows one mapping (a view of the
// cells, the distortion). One two-pass loop that maps and samples, one call site of each
// (inlined once: lavapipe runs a quarter faster than with the second pass written out; a lane
// leaves after the first pass unless the face it found faces away from its normal or it lies
// in the slab band next to the cell across, and samples the second mapping only where it has
// weight). With `level0`, the sample reads level 0 only (a zero footprint); `dominant` keeps
// its derivatives.
vec4 polytileTextureBlend(vec3 position, vec3 normal, vec3 dpdx, vec3 dpdy, bool level0,
                          out PolytileMapping dominant) {
  const vec3 g = (position - polytile_uniforms.origin.xyz) * polytile_uniforms.origin.w;
  ivec3 cell = polytileNearestCell(g);
  const float normal_length = length(normal);
  vec4 own_colour = vec4(0.0);
  vec3 own_normal = vec3(0.0);
  float away = 0.0;
  float towards_across = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    PolytileMapping m = polytileMapThroughCell(g, cell, pass == 1, dpdx, dpdy);
    bool second_pass = false;
    float weight = 0.0;
    if (pass == 0) {
      dominant = m;
      if (m.kind != kPolytileUnmapped && normal_length > 0.0) {
        const int axis = m.facelet_axis;
        own_normal = m.facelet_normal;
        away = dot(own_normal, normal) / normal_length;
        towards_across = -(g[axis] - float(m.cell[axis])) * own_normal[axis];
        const bool in_band =
            m.slab_across && towards_across > 0.5 - kPolytileSlabBand && away < kPolytileAwayFar;
        second_pass = away < -kPolytileAwayNear || in_band;
        cell = m.cell;
        cell[axis] += own_normal[axis] > 0.0 ? -1 : 1;
      }
    } else {
      // Decided before the sample: most lanes that try the cell across give it no weight.
      if (m.kind == kPolytileUnmapped) break;
      const float facing = dot(m.facelet_normal, normal) / normal_length;
      weight = polytileAcrossWeight(away, facing);
      if (dot(m.facelet_normal, own_normal) < -0.5) {
        const float unclaimed = 1.0 - weight - polytileAcrossWeight(facing, away);
        weight += unclaimed * smoothstep(0.5 - kPolytileSlabBand, 0.5 + kPolytileSlabBand, towards_across);
      }
      if (!(weight > 0.0)) break;
      if (weight >= 0.5) dominant = m;
    }
    PolytileMapping sampled = m;
    if (level0) sampled.footprint = 0.0;
    const vec4 colour = polytileSample(sampled);
    if (pass == 1) return mix(own_colour, colour, weight);
    own_colour = colour;
    if (!second_pass) return colour;
  }
  return own_colour;
}

// With the surface normal: thin parts show each side its own face (polytileTextureBlend).
vec4 polytileTextureOriented(vec3 position, vec3 normal, vec3 dpdx, vec3 dpdy) {
  PolytileMapping dominant;
  return polytileTextureBlend(position, normal, dpdx, dpdy, false, dominant);
}
#endif

#endif  // POLYTILE_GLSL
