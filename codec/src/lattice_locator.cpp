#include "lattice_locator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace lodglobe {

namespace {
constexpr uint32_t kEmpty = UINT32_MAX;
// A walk longer than this falls back to a scan of every face (never seen on a triangulation of
// the sphere; it bounds the time if the mesh is not one).
constexpr int kMaxWalkSteps = 4096;
}  // namespace

LatticeLocator::LatticeLocator(std::shared_ptr<const LatticePoints> points, size_t capacity)
    : points_(std::move(points)), presence_(points_->size()), lattice_of_(capacity, kEmpty), seen_(points_->size(), 0) {
  // Cube-map cells down to about one present vertex per cell once the stream is complete.
  int levels = 1;
  while (levels < 12 && 6.0 * double(uint64_t(1) << (2 * levels)) * 2 <= double(points_->size())) ++levels;
  cells_.resize(size_t(levels));
  for (int j = 0; j < levels; ++j) cells_[size_t(j)].assign(6 * (size_t(1) << (2 * j)), kEmpty);
}

void LatticeLocator::add_all(std::span<const uint32_t> ids) {
  if (presence_.absent_count() != presence_.size()) throw std::logic_error("lattice: add_all on a locator that holds vertices");
  if (ids.size() > lattice_of_.size()) throw InputError("lattice: more vertices than the stream has");
  if (!presence_.set_present_all(ids)) {
    for (size_t v = 0; v < ids.size(); ++v)
      if (ids[v] >= presence_.size()) throw InputError("lattice: vertex " + std::to_string(v) + " names point " + std::to_string(ids[v]) + ", beyond the lattice");
    throw InputError("lattice: two vertices name the same lattice point");
  }
  for (uint32_t v = 0; v < ids.size(); ++v) {
    lattice_of_[v] = ids[v];
    mark_cells(v);
  }
}

void LatticeLocator::mark_cells(uint32_t v) {
  // Vertices come in increasing id, so the first one in a cell is its lowest: the same cells
  // whether the vertices came one record at a time or all at once from a snapshot.
  const CubeCell fine = finest_cell(at(v));
  for (int j = int(cells_.size()) - 1; j >= 0; --j) {
    uint32_t& c = cells_[size_t(j)][cell_at(fine, j)];
    if (c != kEmpty) break;  // set here, so set at every coarser level too
    c = v;
  }
}

LatticeLocator::CubeCell LatticeLocator::finest_cell(const LatticePoint& x) const {
  const int a = dominant_axis(x);
  const int64_t big = std::abs(int64_t(x[a]));
  const int64_t side = int64_t(1) << (cells_.size() - 1);
  auto coord = [&](int i) {
    // floor((x_i / |x_a| + 1) / 2 * side) in integers: exact, the same everywhere.
    const int64_t c = ((int64_t(x[i]) + big) * side) / (2 * big);
    return size_t(std::clamp<int64_t>(c, 0, side - 1));
  };
  return {size_t(2 * a + (x[a] < 0 ? 1 : 0)), coord((a + 1) % 3), coord((a + 2) % 3)};
}

size_t LatticeLocator::cell_at(const CubeCell& c, int level) const {
  const int shift = int(cells_.size()) - 1 - level;
  const size_t side = size_t(1) << level;
  return (c.face * side + (c.u >> shift)) * side + (c.w >> shift);
}

void LatticeLocator::add_vertex(uint32_t v, uint32_t id) {
  if (v >= lattice_of_.size()) throw InputError("lattice: stream vertex " + std::to_string(v) + " out of range");
  if (id >= presence_.size() || presence_.present(id))
    throw InputError("lattice: point " + std::to_string(id) + " is not an absent point of the lattice");
  presence_.set_present(id);
  lattice_of_[v] = id;
  mark_cells(v);
}

uint32_t LatticeLocator::nearby_vertex(const LatticePoint& x) const {
  const CubeCell fine = finest_cell(x);
  for (int j = int(cells_.size()) - 1; j >= 0; --j) {
    const uint32_t c = cells_[size_t(j)][cell_at(fine, j)];
    if (c != kEmpty) return c;
  }
  for (uint32_t c : cells_[0])
    if (c != kEmpty) return c;
  return 0;
}

bool LatticeLocator::contains(const Refiner& r, uint32_t f, const LatticePoint& x) const {
  const Triangle& t = r.face(f);
  for (int e = 0; e < 3; ++e)
    if (exact::orient_sphere(at(t[e]), at(t[(e + 1) % 3]), x) < 0) return false;
  return true;
}

int LatticeLocator::apply_tie_rule(const Refiner& r, uint32_t f, const LatticePoint& x) const {
  const Triangle& t = r.face(f);
  for (int e = 0; e < 3; ++e) {
    const uint32_t a = t[e], b = t[(e + 1) % 3];
    if (a > b && exact::orient_sphere(at(a), at(b), x) == 0) {
      const int g = r.face_across(f, e);
      if (g >= 0 && contains(r, uint32_t(g), x)) return g;
    }
  }
  return int(f);
}

int LatticeLocator::locate(const Refiner& r, uint32_t x_id) const {
  const LatticePoint& x = points_->point(x_id);
  const uint32_t start = nearby_vertex(x);
  const auto around = r.faces_of(start);
  if (!around.empty()) {
    uint32_t f = *std::min_element(around.begin(), around.end());
    int entry = -1;  // the edge of f the walk came in by: x lies on its inner side
    for (int step = 0; step < kMaxWalkSteps; ++step) {
      const Triangle& t = r.face(f);
      int out = -1;
      for (int e = 0; e < 3; ++e) {
        if (e == entry) continue;
        if (exact::orient_sphere(at(t[e]), at(t[(e + 1) % 3]), x) < 0) {
          out = e;
          break;
        }
      }
      if (out < 0) return apply_tie_rule(r, f, x);
      const Refiner::Across g = r.across(f, out);
      if (g.face < 0) break;
      entry = g.edge;
      f = uint32_t(g.face);
    }
  }
  for (uint32_t f = 0; f < r.face_slots(); ++f)
    if (r.face_alive(f) && contains(r, f, x)) return apply_tie_rule(r, f, x);
  return -1;
}

Vec3 LatticeLocator::direction(uint32_t id) const {
  const LatticePoint& q = points_->point(id);
  const double x = double(q[0]), y = double(q[1]), z = double(q[2]);
  const double len = std::sqrt(x * x + y * y + z * z);
  return {x / len, y / len, z / len};
}

bool LatticeLocator::in_circumcircle(const Refiner& r, uint32_t f, const Vec3& x) const {
  // x (a unit vector) lies inside the spherical circumcircle of f's corners, taken as directions,
  // when it lies beyond the plane through their unit vectors. In double: the few configurations
  // too close to call get a sign that is wrong but the same everywhere (IEEE arithmetic in the
  // same order), and this is only a prediction.
  const Triangle& t = r.face(f);
  const Vec3 a = direction(lattice_of_[t[0]]), b = direction(lattice_of_[t[1]]), c = direction(lattice_of_[t[2]]);
  const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  const double wx = x[0] - a[0], wy = x[1] - a[1], wz = x[2] - a[2];
  const double det = ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx);
  return det > 0;
}

int LatticeLocator::conflicts(const Refiner& r, uint32_t f, uint32_t x_id) const {
  const Triangle& t = r.face(f);
  const int hull = exact::orient3d(at(t[0]), at(t[1]), at(t[2]), points_->point(x_id)) > 0;
  return 2 * hull + (in_circumcircle(r, f, direction(x_id)) ? 1 : 0);
}

bool LatticeLocator::cavity(const Refiner& r, CavityKind kind, uint32_t x_id, uint32_t f0, size_t max_faces,
                            std::vector<uint32_t>& out) const {
  const Vec3 x = direction(x_id);
  const LatticePoint& xq = points_->point(x_id);
  out.clear();
  out.push_back(f0);
  for (size_t i = 0; i < out.size(); ++i) {
    for (int e = 0; e < 3; ++e) {
      const int g = r.face_across(out[i], e);
      if (g < 0 || std::find(out.begin(), out.end(), uint32_t(g)) != out.end()) continue;
      if (kind == CavityKind::hull) {
        const Triangle& t = r.face(uint32_t(g));
        if (exact::orient3d(at(t[0]), at(t[1]), at(t[2]), xq) <= 0) continue;
      } else if (!in_circumcircle(r, uint32_t(g), x)) {
        continue;
      }
      if (out.size() >= max_faces) return false;
      out.push_back(uint32_t(g));
    }
  }
  return true;
}

}  // namespace lodglobe
