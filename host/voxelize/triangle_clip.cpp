#include "voxelize/triangle_clip.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace polytile {

namespace {

using Polygon = std::vector<glm::dvec3>;

// Splits `polygon` by the plane x[axis] = at into the part below and the part at or above.
// A polygon lying in the plane goes above.
void splitPolygon(const Polygon& polygon, int axis, double at, Polygon& below, Polygon& above) {
  below.clear();
  above.clear();
  bool any_below = false, any_above = false;
  for (const glm::dvec3& p : polygon) {
    any_below |= p[axis] < at;
    any_above |= p[axis] > at;
  }
  if (!any_below) {
    above = polygon;
    return;
  }
  if (!any_above) {
    below = polygon;
    return;
  }
  for (size_t i = 0; i < polygon.size(); ++i) {
    const glm::dvec3& p = polygon[i];
    const glm::dvec3& q = polygon[(i + 1) % polygon.size()];
    const double dp = p[axis] - at, dq = q[axis] - at;
    if (dp <= 0) below.push_back(p);
    if (dp >= 0) above.push_back(p);
    if ((dp < 0 && dq > 0) || (dp > 0 && dq < 0)) {
      glm::dvec3 crossing = p + (q - p) * (dp / (dp - dq));
      crossing[axis] = at;
      below.push_back(crossing);
      above.push_back(crossing);
    }
  }
}

double polygonArea(const Polygon& polygon) {
  glm::dvec3 twice_area(0.0);
  for (size_t i = 1; i + 1 < polygon.size(); ++i)
    twice_area += glm::cross(polygon[i] - polygon[0], polygon[i + 1] - polygon[0]);
  return 0.5 * glm::length(twice_area);
}

// Recursively slices along axis 0, then 1, then 2.
void slice(const Polygon& polygon, int axis, glm::ivec3 voxel,
           const std::function<void(glm::ivec3, double)>& visit) {
  if (polygon.size() < 3) return;
  if (axis == 3) {
    const double area = polygonArea(polygon);
    if (area > 0.0) visit(voxel, area);
    return;
  }
  double lo = polygon[0][axis], hi = lo;
  for (const glm::dvec3& p : polygon) {
    lo = std::min(lo, p[axis]);
    hi = std::max(hi, p[axis]);
  }
  const int first = int(std::floor(lo)), last = int(std::floor(hi));
  Polygon rest = polygon, below, above;
  for (int index = first; index <= last; ++index) {
    if (index < last) {
      splitPolygon(rest, axis, double(index + 1), below, above);
    } else {
      below = rest;
      above.clear();
    }
    voxel[axis] = index;
    slice(below, axis + 1, voxel, visit);
    rest.swap(above);
    if (rest.size() < 3) break;
  }
}

}  // namespace

void forEachVoxelPiece(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                       const std::function<void(glm::ivec3 voxel, double area)>& visit) {
  slice({a, b, c}, 0, glm::ivec3(0), visit);
}

}  // namespace polytile
