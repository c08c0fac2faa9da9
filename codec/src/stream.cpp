#include "lodglobe/stream.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>

#include "lattice_locator.hpp"
#include "lodglobe/icosphere.hpp"
#include "range_coder.hpp"
#include "synthesis_pipeline.hpp"
#if !defined(__EMSCRIPTEN__)
#include "start_task.hpp"
#endif

namespace lodglobe {

// ---------------------------------------------------------------------------------------------
// Parameters

nlohmann::json StreamParams::to_json() const {
  nlohmann::json j = {{"domain", to_string(domain)},
          {"k", k},
          {"n", n},
          {"m", m},
          {"chunk_records", chunk_records},
          {"position_grid", {{"bits", grid.bits}, {"origin", grid.origin}, {"range", grid.range}}},
          {"value_step", value_step},
          {"integer_values", integer_values},
          {"final_step", final_step}};
  if (lattice_level >= 0) j["lattice"] = {{"icosphere", lattice_level}};
  if (near_seed) j["seed"] = "near";
  return j;
}

StreamParams StreamParams::from_json(const nlohmann::json& j) {
  auto fail = [](const std::string& what) -> StreamParams {
    throw InputError("stream parameters: " + what);
  };
  if (!j.is_object()) return fail("not an object");
  try {
    StreamParams p;
    const std::string d = j.at("domain").get<std::string>();
    if (d == "sphere") p.domain = Domain::sphere;
    else if (d == "plane") p.domain = Domain::plane;
    else return fail("domain '" + d + "' is neither sphere nor plane");
    p.k = j.at("k").get<int>();
    p.n = j.at("n").get<uint64_t>();
    p.m = j.at("m").get<uint64_t>();
    p.chunk_records = j.at("chunk_records").get<uint32_t>();
    const auto& g = j.at("position_grid");
    p.grid.bits = g.at("bits").get<int>();
    p.grid.origin = g.at("origin").get<std::array<float, 3>>();
    p.grid.range = g.at("range").get<float>();
    p.value_step = j.at("value_step").get<double>();
    p.integer_values = j.at("integer_values").get<bool>();
    p.final_step = j.at("final_step").get<double>();
    if (p.k < 1 || p.k > 8) return fail("k = " + std::to_string(p.k) + " is outside 1..8");
    if (p.m < 3 || p.n < p.m || p.n > (uint64_t(1) << 31))
      return fail("vertex counts n = " + std::to_string(p.n) + ", m = " + std::to_string(p.m) + " are not valid");
    if (p.chunk_records < 1 || p.chunk_records > (1u << 20)) return fail("chunk_records is outside 1..2^20");
    if (p.grid.bits < 4 || p.grid.bits > 30 || !(p.grid.range > 0) || !std::isfinite(p.grid.range))
      return fail("position grid is not valid (bits 4..30, range > 0)");
    for (float o : p.grid.origin)
      if (!std::isfinite(o)) return fail("position grid origin is not finite");
    if (!(p.value_step > 0) || !std::isfinite(p.value_step) || !(p.final_step > 0) || !std::isfinite(p.final_step))
      return fail("value_step and final_step must be positive");
    if (j.contains("lattice")) {
      p.lattice_level = j.at("lattice").at("icosphere").get<int>();
      if (p.lattice_level < 0 || p.lattice_level > kMaxIcosphereLevel)
        return fail("lattice level " + std::to_string(p.lattice_level) + " is outside 0.." + std::to_string(kMaxIcosphereLevel));
      if (p.domain != Domain::sphere || !LatticePoints::grid_supported(p.grid))
        return fail("a lattice needs sphere data on the sphere's position grid (at most 21 bits)");
      if (p.n != icosphere_vertex_count(p.lattice_level))
        return fail("n = " + std::to_string(p.n) + " is not the vertex count of the level-" +
                    std::to_string(p.lattice_level) + " lattice");
    }
    if (j.contains("seed")) {
      const std::string seed = j.at("seed").get<std::string>();
      if (seed != "near") return fail("seed '" + seed + "' is not a known seed code (near)");
      p.near_seed = true;
    }
    return p;
  } catch (const nlohmann::json::exception& e) {
    return fail(std::string("missing or mistyped field (") + e.what() + ")");
  }
}

bool all_integers(std::span<const double> values) {
  for (double v : values)
    if (v != std::nearbyint(v) || std::abs(v) > 1e9) return false;
  return true;
}

// ---------------------------------------------------------------------------------------------
// The record code, shared by encoder and decoder (FORMAT.md, "Records"). Both sides hold the same
// Refiner state, so everything derived from it (face slots, adjacency, the ring, the predicted
// position) is the same on both sides and costs no bits.

namespace {

constexpr int kPiContexts = 8 * 3;
constexpr size_t kMaxPiTriangles = kMaxRingSize - 2;

struct RecordModels {
  rc::Bit pi[kPiContexts];
  rc::IntModel position_free;     // the two non-dominant axes (sphere), x and y (plane)
  rc::IntModel position_implied;  // the dominant axis, predicted from |p| = 1 (sphere), z (plane)
  rc::IntModel detail;
  // Drift corrections (FORMAT.md, "Drift control"): a flag per record, then per stencil vertex.
  rc::Bit any_correction;
  // Lattice records: "the PI is the predicted cavity", "the seed is the face the point falls in".
  rc::Bit predicted_pi[2], seed_located;  // predicted_pi[0]: the hull cavity, [1]: the sphere's Delaunay cavity
  rc::Bit pi_lattice[kPiContexts * 4];    // the walk's bits, also in context of LatticeLocator::conflicts
  // "The point is within kNearRings rings of the previous record's", then "in this ring". The
  // first bit spares a decoder the walk over all the rings for the points that are far.
  rc::Bit near_any, near_ring[LatticeLocator::kNearRings];
  // Seed faces near the previous record (StreamParams::near_seed): "found in the search", then
  // its place in the search.
  rc::Bit seed_near;
  rc::UIntModel seed_place;
  rc::Bit corrected[2];  // context: the new vertex, another stencil vertex
  rc::IntModel correction;
};

// A stencil vertex is corrected when the decoder's value strays further than this many value
// steps from the exact hierarchy's: the encoder's bound on drift between records.
constexpr double kDriftSteps = 3.0;

int pi_context(size_t visited, int edge_kind) { return int(std::min<size_t>(visited, 7)) * 3 + edge_kind; }

// Seed faces near the previous record: a breadth-first search over the faces from those around the
// previous record's vertex (ascending slots), crossing edges 0, 1, 2 of each face in turn. Slots
// and triangles are the same in every decoder (a restored one included), so the order is too.
// The limit bounds a decoder's search per record: on the planar 25,000 set 4,096 made decoding
// 1.4-2.3x slower for 0.5 % less stream than 256.
constexpr size_t kSeedSearchFaces = 256;
// The largest Elias-gamma bucket of a place: floor(log2(place + 1)) for place < kSeedSearchFaces.
constexpr int kSeedPlaceMaxBucket = std::bit_width(kSeedSearchFaces) - 1;
class SeedSearch {
 public:
  // Calls take(face, place) for each face in search order until it returns true or the search
  // has visited kSeedSearchFaces faces. Returns whether take accepted one.
  template <class Take>
  bool run(const Refiner& r, uint32_t from_vertex, Take take) {
    order_.clear();
    if (stamp_.size() < r.face_slots()) stamp_.resize(r.face_slots(), 0);
    if (++epoch_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0);
      epoch_ = 1;
    }
    for (uint32_t f : r.faces_of(from_vertex))
      if (r.face_alive(f)) order_.push_back(f);
    std::sort(order_.begin(), order_.end());
    for (uint32_t f : order_) stamp_[f] = epoch_;
    for (size_t i = 0; i < order_.size() && i < kSeedSearchFaces; ++i) {
      const uint32_t f = order_[i];
      if (take(f, uint32_t(i))) return true;
      for (int e = 0; e < 3; ++e) {
        const int g = r.face_across(f, e);
        if (g < 0 || !r.face_alive(uint32_t(g)) || stamp_[size_t(g)] == epoch_) continue;
        stamp_[size_t(g)] = epoch_;
        order_.push_back(uint32_t(g));
      }
    }
    return false;
  }

 private:
  std::vector<uint32_t> order_, stamp_;
  uint32_t epoch_ = 0;
};

// The polygon of influence as a set of face slots, in depth-first order from the seed; each PI
// face's edges are tested in the order (seed: 0, 1, 2; others: the two after the entry edge).
// `step(f, e, g, kind)` is called for every edge with a face g on the other side and returns
// whether g is in the PI.
template <class Step>
bool walk_pi(const Refiner& r, uint32_t seed, std::vector<uint32_t>& pi, Step step) {
  pi.clear();
  pi.push_back(seed);
  struct Item {
    uint32_t f;
    int entry;  // edge through which f was entered (-1 for the seed)
  };
  Item stack[kMaxPiTriangles + 1];
  int top = 0;
  stack[top++] = {seed, -1};
  while (top > 0) {
    const Item it = stack[--top];
    const int first = it.entry < 0 ? 0 : it.entry + 1;
    const int count = it.entry < 0 ? 3 : 2;
    // Children are pushed in reverse so they are visited in edge order.
    uint32_t children[3];
    int children_entry[3];
    int nc = 0;
    for (int j = 0; j < count; ++j) {
      const int e = (first + j) % 3;
      const Refiner::Across across = r.across(it.f, e);
      const int g = across.face;
      if (g < 0) continue;
      const int kind = it.entry < 0 ? 0 : 1 + j;
      if (!step(uint32_t(g), pi.size(), kind)) continue;
      if (std::find(pi.begin(), pi.end(), uint32_t(g)) != pi.end()) return false;
      if (pi.size() >= kMaxPiTriangles) return false;
      pi.push_back(uint32_t(g));
      children[nc] = uint32_t(g);
      children_entry[nc++] = across.edge;  // g is entered by its edge that is it.f's edge e
    }
    for (int c = nc - 1; c >= 0; --c) stack[top++] = {children[c], children_entry[c]};
  }
  return true;
}

// The CCW ring of the PI and its triangles in ring positions. False when the PI is not a disc
// with a simple boundary.
bool pi_ring(const Refiner& r, const std::vector<uint32_t>& pi, std::vector<uint32_t>& ring,
             std::vector<RingTriangle>& coarse) {
  std::array<uint32_t, kMaxRingSize + 2> from, to;
  size_t nb = 0;
  for (uint32_t f : pi)
    for (int e = 0; e < 3; ++e) {
      const int g = r.face_across(f, e);
      if (g >= 0 && std::find(pi.begin(), pi.end(), uint32_t(g)) != pi.end()) continue;
      if (nb >= from.size()) return false;
      from[nb] = r.face(f)[e];
      to[nb] = r.face(f)[(e + 1) % 3];
      ++nb;
    }
  if (nb != pi.size() + 2) return false;
  size_t start = 0;
  for (size_t i = 1; i < nb; ++i)
    if (from[i] < from[start]) start = i;
  ring.clear();
  uint32_t v = from[start];
  for (size_t s = 0; s < nb; ++s) {
    ring.push_back(v);
    size_t next = nb;
    for (size_t i = 0; i < nb; ++i)
      if (from[i] == v) {
        if (next != nb) return false;  // v twice on the boundary
        next = i;
      }
    if (next == nb) return false;
    v = to[next];
  }
  if (v != ring[0]) return false;
  for (size_t i = 0; i < ring.size(); ++i)
    for (size_t j = i + 1; j < ring.size(); ++j)
      if (ring[i] == ring[j]) return false;
  coarse.clear();
  for (uint32_t f : pi) {
    RingTriangle t;
    for (int c = 0; c < 3; ++c) {
      const auto it = std::find(ring.begin(), ring.end(), r.face(f)[c]);
      if (it == ring.end()) return false;  // an interior vertex: not a triangulated polygon
      t[c] = uint8_t(it - ring.begin());
    }
    coarse.push_back(t);
  }
  return true;
}

// The predicted position of the vertex coming back: the ring's centroid (on the sphere: projected
// to it).
Vec3 predict_position(const Refiner& r, Domain domain, const std::vector<uint32_t>& ring) {
  // The mean of the ring's corners (on the sphere: projected to it). Measured against the PI's area
  // centroid on ETOPO5 level 6, the mean costs 0.8 bits per record less.
  Vec3 c{0, 0, 0};
  for (uint32_t v : ring)
    for (int i = 0; i < 3; ++i) c[i] += r.position(v)[i];
  for (double& x : c) x /= double(ring.size());
  if (domain == Domain::sphere) {
    const double len = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    if (len > 0)
      for (double& x : c) x /= len;
  }
  return c;
}

bool in_set(const std::vector<uint32_t>& set, uint32_t f) { return std::find(set.begin(), set.end(), f) != set.end(); }

// Whether two small face sets (at most kMaxPiTriangles, no repeats) are equal, without allocating:
// same size and every face of one in the other.
bool same_set(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  if (a.size() != b.size()) return false;
  for (uint32_t f : a)
    if (!in_set(b, f)) return false;
  return true;
}

// The lattice beside a decoder's mesh of stream vertices 0..count-1 (position(v) gives each): each
// vertex's point found from its position, or, from a snapshot that carries them, checked against it.
template <class Position>
std::unique_ptr<LatticeLocator> make_locator(const StreamParams& p, uint32_t count, Position position,
                                             std::span<const uint32_t> known = {}) {
  auto points = LatticePoints::get(p.lattice_level, p.grid);
  auto locator = std::make_unique<LatticeLocator>(points, size_t(p.n));
  std::vector<uint32_t> ids(count);
  for (uint32_t v = 0; v < count; ++v) {
    const Vec3& x = position(v);
    int64_t id = -1;
    // Draco's vertex order walks the base mesh: the previous vertex is a close start.
    if (known.empty()) id = points->find_near(x, v > 0 ? ids[v - 1] : 0);
    else if (known[v] < points->size() && points->position(known[v]) == x) id = known[v];
    if (id < 0)
      throw StreamError("vertex " + std::to_string(v) + " is not a point of the level-" + std::to_string(p.lattice_level) +
                        " lattice" + (known.empty() ? "" : " (or not the point the snapshot names)"));
    ids[v] = uint32_t(id);
  }
  try {
    locator->add_all(ids);
  } catch (const InputError& e) {
    throw StreamError(std::string(e.what()) + " (the mesh repeats a lattice point)");
  }
  return locator;
}

// On the sphere the dominant coordinate follows from the other two: |p| = 1.
int32_t implied_coordinate(const PositionGrid& grid, const Vec3& predicted, int axis,
                           const std::array<int32_t, 3>& q) {
  double s = 1;
  for (int i = 0; i < 3; ++i)
    if (i != axis) {
      const double x = grid.dequantize(i, q[i]);
      s -= x * x;
    }
  Vec3 p{0, 0, 0};
  p[axis] = std::copysign(std::sqrt(std::max(0.0, s)), predicted[axis]);
  return grid.quantize(p)[axis];
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Decoder

struct StreamDecoder::ChunkState {
  size_t index = 0;
  bool final_chunk = false;
  std::span<const uint8_t> bytes;
  rc::Decoder dec;
  RecordModels models;
  uint64_t remaining = 0;  // records left in this chunk
  std::vector<uint32_t> pi, ring, cavity, cavity_tried;
  std::vector<RingTriangle> coarse;
  uint32_t lattice_point = 0;
  SeedSearch seed_search;
};

StreamDecoder::StreamDecoder(const StreamParams& params)
    : params_(params), refiner_(std::make_unique<Refiner>(params.domain, params.k, size_t(params.n))) {}
StreamDecoder::~StreamDecoder() = default;
StreamDecoder::StreamDecoder(StreamDecoder&&) noexcept = default;
StreamDecoder& StreamDecoder::operator=(StreamDecoder&&) noexcept = default;

uint64_t StreamDecoder::vertex_count() const { return refiner_->vertex_count(); }

void StreamDecoder::set_base(std::span<const Vec3> positions, std::span<const int32_t> values,
                             std::span<const Triangle> triangles) {
  if (refiner_->vertex_count() != 0) throw StreamError("base mesh: set twice");
  if (positions.size() != params_.m || values.size() != params_.m)
    throw StreamError("base mesh: " + std::to_string(positions.size()) + " vertices and " +
                      std::to_string(values.size()) + " values, the metadata says m = " + std::to_string(params_.m));
  // A canonical face order (each face rotated to start at its smallest id, then sorted) so that
  // face slots do not depend on the order in which a Draco decoder returns the faces.
  std::vector<Triangle> faces(triangles.begin(), triangles.end());
  for (Triangle& t : faces) {
    for (uint32_t v : t)
      if (v >= params_.m) throw StreamError("base mesh: a triangle names vertex " + std::to_string(v) + " >= m");
    int r = 0;
    if (t[1] < t[r]) r = 1;
    if (t[2] < t[r]) r = 2;
    t = Triangle{t[r], t[(r + 1) % 3], t[(r + 2) % 3]};
  }
  std::sort(faces.begin(), faces.end());
  if (std::adjacent_find(faces.begin(), faces.end()) != faces.end()) throw StreamError("base mesh: a triangle is repeated");
  std::vector<uint32_t> ids(params_.m);
  std::vector<double> vals(params_.m);
  for (size_t i = 0; i < params_.m; ++i) {
    ids[i] = uint32_t(i);
    vals[i] = double(values[i]) * params_.value_step;
  }
  try {
    refiner_->add_base(ids, positions, vals, faces);
  } catch (const RefineError& e) {
    throw StreamError(std::string("base mesh: ") + e.what());
  }
}

void StreamDecoder::restore(const ScalarMesh& mesh, std::span<const uint32_t> lattice_ids) {
  if (refiner_->vertex_count() != 0) throw StreamError("restore: the decoder already holds a mesh");
  const size_t N = mesh.vertex_count();
  if (N < params_.m || N > params_.n || (N - params_.m) % params_.chunk_records != 0 || mesh.values.size() != N)
    throw StreamError("restore: a mesh of " + std::to_string(N) + " vertices is not at a chunk boundary of this stream");
  if (!lattice_ids.empty() && (params_.lattice_level < 0 || lattice_ids.size() != N))
    throw StreamError("restore: " + std::to_string(lattice_ids.size()) + " lattice ids for a mesh of " + std::to_string(N) +
                      " vertices" + (params_.lattice_level < 0 ? " of a stream without a lattice" : ""));
  std::vector<uint32_t> ids(N);
  for (size_t i = 0; i < N; ++i) ids[i] = uint32_t(i);
  auto make_lattice = [&] {
    try {
      return make_locator(params_, uint32_t(N), [&](uint32_t v) -> const Vec3& { return mesh.positions[v]; }, lattice_ids);
    } catch (const StreamError& e) {
      throw StreamError(std::string("restore: ") + e.what());
    }
  };
  auto add_mesh = [&] {
    try {
      refiner_->reserve(size_t(params_.n));  // every vertex of the snapshot arrives at once
      refiner_->add_base(ids, mesh.positions, mesh.values, mesh.triangles);
    } catch (const RefineError& e) {
      throw StreamError(std::string("restore: ") + e.what());
    }
  };
  if (lattice_ids.empty()) {
    add_mesh();
    return;
  }
#if defined(__EMSCRIPTEN__)  // built without threads
  add_mesh();
  lattice_ = make_lattice();
#else
  // The lattice and the refiner's mesh depend only on the snapshot: made at the same time (each
  // was about half of a restore, a tenth of a cold /mesh request).
  auto lattice = detail::start_task(make_lattice);
  add_mesh();  // on an error, the future's destructor waits for the other thread
  lattice_ = lattice.get();
#endif
}

std::vector<uint32_t> StreamDecoder::lattice_ids() const {
  std::vector<uint32_t> out;
  if (!lattice_) return out;
  out.resize(size_t(vertex_count()));
  for (uint32_t v = 0; v < out.size(); ++v) out[v] = lattice_->lattice_of(v);
  return out;
}

void StreamDecoder::ensure_lattice() {
  if (params_.lattice_level >= 0 && !lattice_) {
    const Refiner& r = *refiner_;
    for (uint32_t v = 0; v < r.vertex_count(); ++v)
      if (!r.alive(v)) throw StreamError("vertex " + std::to_string(v) + " is not present");  // stream ids are 0..N-1
    lattice_ = make_locator(params_, uint32_t(r.vertex_count()), [&](uint32_t v) -> const Vec3& { return r.position(v); });
  }
}

bool StreamDecoder::in_chunk() const { return chunk_ && (chunk_->remaining > 0 || chunk_->final_chunk); }

void StreamDecoder::begin_chunk(size_t index, std::span<const uint8_t> bytes) {
  const uint64_t records = params_.record_count();
  const size_t record_chunks = size_t(params_.chunk_count() - 1);
  if (refiner_->vertex_count() == 0) throw StreamError("chunk " + std::to_string(index) + ": no base mesh yet");
  if (!failed_.empty()) throw StreamError("chunk " + std::to_string(index) + ": the decoder stopped at an earlier error (" + failed_ + ")");
  if (chunk_ && chunk_->remaining > 0)
    throw StreamError("chunk " + std::to_string(index) + ": chunk " + std::to_string(chunk_->index) + " is not finished");
  const uint64_t next = records_applied();
  if (index < record_chunks) {
    if (uint64_t(index) * params_.chunk_records != next)
      throw StreamError("chunk " + std::to_string(index) + " starts at record " +
                        std::to_string(uint64_t(index) * params_.chunk_records) + " but the decoder is at record " +
                        std::to_string(next));
  } else if (index != record_chunks || next != records || final_applied_) {
    throw StreamError("chunk " + std::to_string(index) + " is not the next chunk (decoder at record " +
                      std::to_string(next) + ")");
  }
  if (index < record_chunks) {
    ensure_lattice();
    refiner_->reserve(size_t(params_.n));
  }
  chunk_ = std::make_unique<ChunkState>();
  chunk_->index = index;
  chunk_->final_chunk = index == record_chunks;
  chunk_->bytes = bytes;
  chunk_->dec = rc::Decoder(bytes);
  chunk_->remaining = chunk_->final_chunk ? 0 : std::min<uint64_t>(params_.chunk_records, records - next);
}

namespace {

// step() and apply_records(): `apply(pipe)` applies records through the pipeline and returns how
// many. Outside them the helper is idle, so the pipeline is drained on every way out (after an
// error without a word: the decoder refuses to go on anyway); a record that failed on the helper
// becomes the decoder's error. `failed` and `helper_records` are the decoder's.
template <class Apply>
size_t run_records(detail::SynthesisPipeline& pipe, std::string& failed, uint64_t& helper_records, Apply apply) {
  struct DrainOnExit {
    detail::SynthesisPipeline& p;
    ~DrainOnExit() {
      try {
        p.drain();
      } catch (const detail::SynthesisFailure&) {
      }
    }
  } drain_on_exit{pipe};
  try {
    const size_t applied = apply(pipe);
    pipe.drain();
    if (pipe.threaded()) helper_records += applied;
    return applied;
  } catch (const detail::SynthesisFailure& f) {
    failed = f.message;
    throw StreamError(failed);
  }
}

// A record is refused with `message` while the pipeline may still hold earlier ones: the earliest
// failure is the decoder's error (one synthesised on the helper may have failed meanwhile).
[[noreturn]] void fail_record(detail::SynthesisPipeline& pipe, std::string& failed, std::string message) {
  failed = std::move(message);
  try {
    pipe.drain();
  } catch (const detail::SynthesisFailure& earlier) {
    failed = earlier.message;
  }
  throw StreamError(failed);
}

// A record's vertex into the mesh, its stencil gathered into the job unless topology_only (the
// helper, or the decoder the record is exported to, gathers on its own copy of the mesh). Returns
// the stencil's local vertex count, the range of the record's corrections. Throws RefineError.
size_t insert_record(Refiner& r, detail::SynthesisJob& job, uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                     std::span<const RingTriangle> coarse, bool topology_only) {
  if (topology_only) {
    r.insert_topology(v, p, ring, coarse);
    return size_t(r.local_count(v, ring)) + 1;
  }
  r.insert_topology(v, p, ring, coarse, job.stencil, job.ids);
  return size_t(job.stencil.k) + 1;
}

}  // namespace

detail::SynthesisPipeline& StreamDecoder::pipeline() {
  if (!pipeline_) {
    // The synthesis writes through Refiner::value_storage(): the storage must not move while the
    // pipeline lives (begin_chunk reserves the whole stream already; this is the guarantee).
    if (refiner_->value_storage_capacity() < params_.n) refiner_->reserve(size_t(params_.n));
    // Who gathers: at K = 1 reading the records is about three quarters of a decode, so the helper
    // takes the gathering too (on its copy of the mesh); at K = 2 the local problems are three
    // times larger and the helper's assembly alone balances the threads. Level 8, bench_decode,
    // against one thread: K = 1 (the demo's stream) 1.46 times as fast so, ~1.3 the other way;
    // K = 2 (the default stream) 1.37 so, 1.22 the other way.
    pipeline_ = std::make_unique<detail::SynthesisPipeline>(*refiner_, pipelined_, params_.k == 1);
  }
  return *pipeline_;
}

size_t StreamDecoder::step(size_t max_records) {
  if (!failed_.empty()) throw StreamError("the decoder stopped at an earlier error (" + failed_ + ")");
  if (!chunk_) throw StreamError("no chunk begun");
  ChunkState& c = *chunk_;
  Refiner& r = *refiner_;
  if (c.final_chunk) {
    // One correction per vertex, in stream order.
    rc::IntModel model;
    const uint64_t n = params_.n;
    for (uint32_t v = 0; v < n; ++v) {
      int32_t q;
      if (!model.decode(c.dec, q) || c.dec.overrun()) {
        failed_ = "chunk " + std::to_string(c.index) + " (final corrections): corrupt at vertex " + std::to_string(v);
        throw StreamError(failed_);
      }
      if (params_.integer_values) r.set_value(v, std::round(r.value(v)) + double(q));
      else r.set_value(v, r.value(v) + double(q) * params_.final_step);
    }
    final_applied_ = true;
    chunk_.reset();
    return 0;
  }
  const PositionGrid& grid = params_.grid;
  return run_records(pipeline(), failed_, helper_records_, [&](detail::SynthesisPipeline& pipe) {
    // The helper, or the decoder the records are exported to, inserts and gathers them itself.
    const bool topology_only = export_ || pipe.helper_gathers();
    size_t applied = 0;
    while (applied < max_records && c.remaining > 0) {
      const uint64_t record = records_applied();
      const uint32_t v = uint32_t(r.vertex_count());
      auto fail = [&](const std::string& what) -> void {
        fail_record(pipe, failed_, "chunk " + std::to_string(c.index) + ", record " + std::to_string(record) + ": " + what);
      };
      Vec3 position;
      if (lattice_) {
        // Lattice: the point's rank among the absent points, then the PI (FORMAT.md).
        LatticeLocator& lat = *lattice_;
        const uint32_t absent = lat.presence().absent_count();
        if (absent == 0) fail("every lattice point is already present");
        uint32_t x = UINT32_MAX;
        if (c.dec.bit(c.models.near_any)) {
          lat.for_each_ring(lat.lattice_of(v - 1), [&](std::span<const uint32_t> ring_absent, int d) {
            if (ring_absent.empty() || (d < LatticeLocator::kNearRings && !c.dec.bit(c.models.near_ring[d - 1])))
              return false;
            x = ring_absent[rc::decode_uniform(c.dec, uint32_t(ring_absent.size()))];
            return true;
          });
          if (x == UINT32_MAX) fail("no absent lattice point near the previous record's");
        }
        if (x == UINT32_MAX) {
          const uint32_t rank = rc::decode_uniform(c.dec, absent);
          if (rank >= absent || c.dec.overrun()) fail("the position rank is out of range");
          x = lat.presence().absent_select(rank);
        }
        if (c.dec.overrun()) fail("the position is corrupt");
        const int located = lat.locate(r, x);
        bool walked = false, ok = true;
        if (located >= 0) {
          c.cavity_tried.clear();
          for (int kind = 0; kind < 2 && !walked; ++kind) {
            if (!lat.cavity(r, LatticeLocator::CavityKind(kind), x, uint32_t(located), kMaxPiTriangles, c.cavity)) continue;
            if (kind == 1 && same_set(c.cavity, c.cavity_tried)) continue;  // the same guess again: no bit
            if (c.dec.bit(c.models.predicted_pi[kind])) {
              ok = walk_pi(r, uint32_t(located), c.pi, [&](uint32_t g, size_t, int) { return in_set(c.cavity, g); }) &&
                   c.pi.size() == c.cavity.size();
              walked = true;
            }
            c.cavity_tried = c.cavity;
          }
        }
        if (!walked) {
          uint32_t seed;
          if (located >= 0 && c.dec.bit(c.models.seed_located)) {
            seed = uint32_t(located);
          } else {
            const uint32_t slots = uint32_t(r.face_slots());
            seed = rc::decode_uniform(c.dec, slots);
            if (seed >= slots || !r.face_alive(seed)) fail("seed face " + std::to_string(seed) + " does not exist");
          }
          ok = walk_pi(r, seed, c.pi, [&](uint32_t g, size_t visited, int kind) {
            return c.dec.bit(c.models.pi_lattice[pi_context(visited, kind) * 4 + lat.conflicts(r, g, x)]) == 1;
          });
        }
        if (!ok || c.dec.overrun()) fail("the polygon of influence is not valid");
        if (!pi_ring(r, c.pi, c.ring, c.coarse)) fail("the polygon of influence is not a disc with a simple boundary");
        position = lat.points().position(x);
        c.lattice_point = x;
      } else {
        // Connectivity: the seed face, then the PI's depth-first walk.
        const uint32_t slots = uint32_t(r.face_slots());
        uint32_t seed = 0;
        if (params_.near_seed && c.dec.bit(c.models.seed_near)) {
          uint32_t place = 0;
          if (!c.models.seed_place.decode(c.dec, place, kSeedPlaceMaxBucket) || c.dec.overrun()) fail("the seed face's place is corrupt");
          const bool found = c.seed_search.run(r, uint32_t(v - 1), [&](uint32_t f, uint32_t i) {
            if (i != place) return false;
            seed = f;
            return true;
          });
          if (!found) fail("the seed face's place " + std::to_string(place) + " is beyond the faces near the previous record");
        } else {
          seed = rc::decode_uniform(c.dec, slots);
          if (seed >= slots || !r.face_alive(seed)) fail("seed face " + std::to_string(seed) + " does not exist");
        }
        const bool ok = walk_pi(r, seed, c.pi, [&](uint32_t, size_t visited, int kind) {
          return c.dec.bit(c.models.pi[pi_context(visited, kind)]) == 1;
        });
        if (!ok || c.dec.overrun()) fail("the polygon of influence is not valid");
        if (!pi_ring(r, c.pi, c.ring, c.coarse)) fail("the polygon of influence is not a disc with a simple boundary");
        // Position.
        const Vec3 predicted = predict_position(r, params_.domain, c.ring);
        const std::array<int32_t, 3> qp = grid.quantize(predicted);
        std::array<int32_t, 3> q{};
        const int axis = params_.domain == Domain::sphere ? dominant_axis(predicted) : 2;
        bool pos_ok = true;
        for (int i = 0; i < 3; ++i)
          if (i != axis) {
            int32_t d;
            pos_ok &= c.models.position_free.decode(c.dec, d);
            q[i] = int32_t(int64_t(qp[i]) + d);
          }
        {
          const int32_t implied = params_.domain == Domain::sphere ? implied_coordinate(grid, predicted, axis, q) : qp[axis];
          int32_t d;
          pos_ok &= c.models.position_implied.decode(c.dec, d);
          q[axis] = int32_t(int64_t(implied) + d);
        }
        for (int i = 0; i < 3; ++i)
          if (q[i] < 0 || q[i] > grid.max_q()) pos_ok = false;
        if (!pos_ok || c.dec.overrun()) fail("the position is outside the grid");
        position = grid.dequantize(q);
      }
      // Detail.
      int32_t e;
      if (!c.models.detail.decode(c.dec, e) || c.dec.overrun()) fail("the detail is corrupt");
      // The topology and the stencil here; the synthesis in the pipeline (now, or on its helper).
      detail::SynthesisJob& job = pipe.next();
      size_t local = 0;  // the stencil's local vertices 0..k
      try {
        local = insert_record(r, job, v, position, c.ring, c.coarse, topology_only);
      } catch (const RefineError& err) {
        fail(err.what());
      }
      if (topology_only) {  // what the helper or the other decoder inserts and gathers
        job.position = position;
        job.ring.assign(c.ring.begin(), c.ring.end());
        job.coarse.assign(c.coarse.begin(), c.coarse.end());
      }
      if (lattice_) lattice_->add_vertex(v, c.lattice_point);
      job.chunk = c.index;
      job.record = record;
      job.vertex = v;
      job.value_delta = double(e) * params_.value_step;
      job.corrections.clear();
      // Drift corrections, one flag per local vertex.
      if (c.dec.bit(c.models.any_correction)) {
        for (size_t i = 0; i < local; ++i) {
          if (!c.dec.bit(c.models.corrected[i == 0 ? 0 : 1])) continue;
          int32_t dq;
          if (!c.models.correction.decode(c.dec, dq) || c.dec.overrun()) fail("a drift correction is corrupt");
          job.corrections.emplace_back(uint32_t(i), double(dq) * params_.value_step);
        }
      }
      if (c.dec.overrun()) fail("the record is truncated");
      if (export_) export_job(job, exported_);
      else pipe.submit();
      --c.remaining;
      ++applied;
    }
    return applied;
  });
}

// ---------------------------------------------------------------------------------------------
// Records passed from a reading decoder to an applying one (FORMAT.md does not cover this: it
// never leaves one browser or process, and both ends are this code, so numbers are in the host's
// byte order). Per record: u32 vertex, 3 f64 position, u8 ring size l, l u32 ring, 3 (l - 2) u8
// coarse corners, f64 value change, u16 correction count c, c (u16 local index, f64 value change)
// (a stencil at K = 8 can have more than 255 local vertices).

namespace {

template <class T>
void put(std::vector<uint8_t>& out, T x) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &x, sizeof(T));
}

struct JobReader {
  std::span<const uint8_t> bytes;
  size_t pos = 0;
  template <class T>
  bool get(T& x) {
    if (bytes.size() - pos < sizeof(T)) return false;
    std::memcpy(&x, bytes.data() + pos, sizeof(T));
    pos += sizeof(T);
    return true;
  }
};

}  // namespace

void StreamDecoder::export_job(const detail::SynthesisJob& job, std::vector<uint8_t>& out) {
  put(out, job.vertex);
  for (double x : job.position) put(out, x);
  put(out, uint8_t(job.ring.size()));
  for (uint32_t u : job.ring) put(out, u);
  for (const RingTriangle& t : job.coarse)
    for (uint8_t x : t) put(out, x);
  put(out, job.value_delta);
  put(out, uint16_t(job.corrections.size()));
  for (const auto& [i, change] : job.corrections) {
    put(out, uint16_t(i));
    put(out, change);
  }
}

void StreamDecoder::set_export(bool on) {
  export_ = on;
  exported_.clear();
}

size_t StreamDecoder::apply_records(std::span<const uint8_t> bytes, size_t max_records, size_t* consumed) {
  if (consumed) *consumed = 0;
  if (!failed_.empty()) throw StreamError("the decoder stopped at an earlier error (" + failed_ + ")");
  if (refiner_->vertex_count() == 0) throw StreamError("exported records: no base mesh yet");
  if (chunk_ && chunk_->remaining > 0) throw StreamError("exported records: chunk " + std::to_string(chunk_->index) + " is being decoded");
  if (export_) throw StreamError("exported records: this decoder exports its own");
  Refiner& r = *refiner_;
  return run_records(pipeline(), failed_, helper_records_, [&](detail::SynthesisPipeline& pipe) {
    const bool topology_only = pipe.helper_gathers();
    JobReader in{bytes};
    size_t applied = 0;
    while (applied < max_records && in.pos < bytes.size()) {
      const uint64_t record = records_applied();
      auto fail = [&](const std::string& what) -> void {
        fail_record(pipe, failed_, "exported record " + std::to_string(record) + ": " + what);
      };
      if (record >= params_.record_count()) fail("every record of the stream is already applied");
      detail::SynthesisJob& job = pipe.next();
      uint32_t v = 0;
      uint8_t l = 0;
      uint16_t nc = 0;
      bool ok = in.get(v);
      for (double& x : job.position) ok = ok && in.get(x);
      ok = ok && in.get(l);
      if (!ok) fail("truncated");
      if (v != r.vertex_count()) fail("not the next vertex (" + std::to_string(v) + ")");
      if (l < 3 || l > kMaxRingSize) fail("a ring of " + std::to_string(l) + " vertices");
      job.ring.resize(l);
      job.coarse.resize(size_t(l) - 2);
      for (uint32_t& u : job.ring) ok = ok && in.get(u);
      for (RingTriangle& t : job.coarse)
        for (uint8_t& x : t) ok = ok && in.get(x);
      ok = ok && in.get(job.value_delta) && in.get(nc);
      job.corrections.resize(nc);
      for (auto& [i, change] : job.corrections) {
        uint16_t index = 0;
        ok = ok && in.get(index) && in.get(change);
        i = index;
      }
      if (!ok) fail("truncated");
      size_t local = 0;
      try {
        local = insert_record(r, job, v, job.position, job.ring, job.coarse, topology_only);
      } catch (const RefineError& err) {
        fail(err.what());
      }
      for (const auto& corr : job.corrections)
        if (corr.first >= local) fail("a correction names local vertex " + std::to_string(corr.first) + " of " + std::to_string(local));
      job.chunk = size_t(record / params_.chunk_records);
      job.record = record;
      job.vertex = v;
      pipe.submit();
      ++applied;
      if (consumed) *consumed = in.pos;
    }
    return applied;
  });
}

void StreamDecoder::set_pipelined(bool on) {
  if (on == pipelined_) return;
  pipelined_ = on;
  pipeline_.reset();  // the next step() makes the pipeline anew
}

void StreamDecoder::refine_to(uint64_t vertices, const std::function<std::span<const uint8_t>(size_t)>& chunk) {
  if (vertices < vertex_count() || vertices > params_.n)
    throw InputError("vertex count " + std::to_string(vertices) + " is outside [" + std::to_string(vertex_count()) +
                     ", " + std::to_string(params_.n) + "]");
  while (vertex_count() < vertices) {
    if (!in_chunk()) begin_chunk(size_t(records_applied() / params_.chunk_records), chunk(size_t(records_applied() / params_.chunk_records)));
    step(size_t(vertices - vertex_count()));
  }
  if (vertices == params_.n && !final_applied_) {
    const size_t last = size_t(params_.chunk_count() - 1);
    begin_chunk(last, chunk(last));
    step();
  }
}

ScalarMesh StreamDecoder::mesh() const { return refiner_->mesh(); }

// ---------------------------------------------------------------------------------------------
// Encoder

EncodedStream encode_stream(const Hierarchy& h, const PositionGrid& grid, const StreamEncodeOptions& options,
                            const BaseEncoder& base_encoder) {
  EncodedStream out;
  StreamParams& p = out.params;
  p.domain = h.domain;
  p.k = h.k;
  p.n = h.n();
  p.m = h.m();
  p.chunk_records = options.chunk_records;
  p.grid = grid;
  p.lattice_level = options.lattice_level;
  p.near_seed = options.near_seed && options.lattice_level < 0;
  if (p.lattice_level >= 0 && (h.domain != Domain::sphere || h.n() != icosphere_vertex_count(p.lattice_level) ||
                               !LatticePoints::grid_supported(grid)))
    throw std::logic_error("encode_stream: the hierarchy is not on the requested lattice");
  p.integer_values = all_integers(h.original_values);
  double lo = 0, hi = 0;
  if (!h.original_values.empty()) {
    const auto [a, b] = std::minmax_element(h.original_values.begin(), h.original_values.end());
    lo = *a, hi = *b;
  }
  const double span = std::max(hi - lo, std::max(std::abs(hi), std::abs(lo)) * 1e-12) + 1e-300;
  const bool lossless = options.max_error < 0;
  if (!lossless && !(options.max_error > 0)) throw InputError("--max-error must be positive");
  const double bound = lossless ? (p.integer_values ? 0.5 : 1e-6 * span) : options.max_error;
  p.value_step = options.value_step > 0 ? options.value_step : bound;
  if (lossless && p.integer_values) {
    p.final_step = 1;
  } else {
    p.integer_values = false;
    p.final_step = 2 * bound * (1 - 1e-9);  // corrections round to within half a step: <= bound
  }
  if (std::max(std::abs(lo), std::abs(hi)) / p.value_step > 1e9)
    throw InputError("the value step " + std::to_string(p.value_step) + " is too small for values up to " +
                     std::to_string(std::max(std::abs(lo), std::abs(hi))) + " (integers would overflow): raise --max-error");
  if (p.chunk_records < 1) throw InputError("chunk records must be at least 1");
  for (const Vec3& q : h.positions)
    if (grid.dequantize(grid.quantize(q)) != q)
      throw std::logic_error("encode_stream: a position is not on the stream's grid (snap positions before the build)");

  // The base mesh, then the stream numbering from the base encoder's decoded order.
  const size_t n = h.n(), m = h.m();
  ScalarMesh base;
  base.domain = h.domain;
  base.radius = h.radius;
  std::vector<int32_t> qbase(m);
  std::vector<uint32_t> base_local(n, UINT32_MAX);
  for (size_t i = 0; i < m; ++i) {
    base.positions.push_back(h.positions[h.base_vertices[i]]);
    base.values.push_back(h.base_values[i]);
    qbase[i] = int32_t(std::llround(h.base_values[i] / p.value_step));
    base_local[h.base_vertices[i]] = uint32_t(i);
  }
  for (const Triangle& t : h.base_triangles)
    base.triangles.push_back(Triangle{base_local[t[0]], base_local[t[1]], base_local[t[2]]});
  out.base = base_encoder(base, qbase);
  if (out.base.decoded_order.size() != m || out.base.positions.size() != m)
    throw std::logic_error("encode_stream: the base encoder returned a different vertex count");
  std::vector<uint32_t> to_stream(n, UINT32_MAX);
  out.stream_to_original.resize(n);
  std::vector<int32_t> qdecoded(m);
  for (uint32_t s = 0; s < m; ++s) {
    const uint32_t orig = h.base_vertices[out.base.decoded_order[s]];
    to_stream[orig] = s;
    out.stream_to_original[s] = orig;
    qdecoded[s] = qbase[out.base.decoded_order[s]];
    if (out.base.positions[s] != h.positions[orig])
      throw std::logic_error("encode_stream: the base encoder moved a vertex off the grid");
  }
  for (size_t r = 0; r < h.removal_count(); ++r) {
    const uint32_t orig = h.removed[h.removal_count() - 1 - r];
    to_stream[orig] = uint32_t(m + r);
    out.stream_to_original[m + r] = orig;
  }

  // The decoder as a client will run it, and the exact hierarchy's values beside it (by stream
  // id). The exact hierarchy has the decoder's mesh at every step, so each record's exact values
  // come from the decoder's own local operator, synthesised from the exact coarse values and the
  // builder's detail: the same values as a second refiner would give (the operator does not
  // depend on how the stencil is numbered, up to rounding), without gathering and assembling
  // every local problem twice (that was half of writing the records).
  StreamDecoder decoder(p);
  decoder.set_base(out.base.positions, qdecoded, out.base.triangles);
  Refiner& dec = const_cast<Refiner&>(decoder.refiner());
  std::vector<double> exact(n);
  for (uint32_t s = 0; s < m; ++s) exact[s] = h.base_values[out.base.decoded_order[s]];
  std::vector<double> exact_coarse;

  size_t next_checkpoint = 0;
  auto checkpoint = [&] {
    while (next_checkpoint < options.checkpoints.size() && options.checkpoints[next_checkpoint] <= dec.vertex_count()) {
      if (options.checkpoints[next_checkpoint] == dec.vertex_count() && options.on_checkpoint)
        options.on_checkpoint(dec.vertex_count(), dec);
      ++next_checkpoint;
    }
  };
  checkpoint();

  const size_t records = h.removal_count();
  rc::Encoder enc;
  auto models = std::make_unique<RecordModels>();
  std::vector<uint32_t> ring, pi_target, pi, cavity, cavity_tried;
  std::vector<int> nonempty_rings;
  SeedSearch seed_search;
  std::vector<RingTriangle> coarse;
  // Lattice streams: the encoder's own locator beside its decoder (the same state a client's
  // decoder builds), and each input vertex's lattice point.
  std::unique_ptr<LatticeLocator> locator;
  std::vector<uint32_t> lattice_of_original;
  if (p.lattice_level >= 0) {
    locator = make_locator(p, uint32_t(dec.vertex_count()), [&](uint32_t v) -> const Vec3& { return dec.position(v); });
    const auto& points = locator->points();
    lattice_of_original.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const int64_t id = points.find(h.positions[i]);
      if (id < 0) throw std::logic_error("encode_stream: a vertex is not a point of the lattice");
      lattice_of_original[i] = uint32_t(id);
    }
  }
  std::vector<double> target, corrections;
  for (size_t r = 0; r < records; ++r) {
    if (r > 0 && r % p.chunk_records == 0) {
      out.chunks.push_back(enc.finish());
      enc = rc::Encoder();
      models = std::make_unique<RecordModels>();
    }
    const size_t rec = records - 1 - r;
    const uint32_t orig = h.removed[rec];
    const uint32_t v = uint32_t(m + r);
    // Connectivity: the PI's faces in the decoder's mesh; the seed is the lowest slot.
    pi_target.clear();
    const auto ring_orig = h.ring_of(rec);
    for (const RingTriangle& t : h.coarse_of(rec)) {
      const int f = dec.find_face(Triangle{to_stream[ring_orig[t[0]]], to_stream[ring_orig[t[1]]], to_stream[ring_orig[t[2]]]});
      if (f < 0) throw std::logic_error("encode_stream: a coarse triangle is missing from the decoder's mesh");
      pi_target.push_back(uint32_t(f));
    }
    const uint32_t min_slot = *std::min_element(pi_target.begin(), pi_target.end());
    const Vec3& pos = h.positions[orig];
    auto walk_explicit = [&](uint32_t seed) {
      return walk_pi(dec, seed, pi, [&](uint32_t g, size_t visited, int kind) {
        const int b = in_set(pi_target, g);
        enc.bit(models->pi[pi_context(visited, kind)], b);
        return b == 1;
      });
    };
    uint32_t lattice_point = 0;
    // Lattice records: the walk's bits in context of the two conflict tests for the face.
    auto walk_lattice = [&](uint32_t seed) {
      return walk_pi(dec, seed, pi, [&](uint32_t g, size_t visited, int kind) {
        const int b = in_set(pi_target, g);
        enc.bit(models->pi_lattice[pi_context(visited, kind) * 4 + locator->conflicts(dec, g, lattice_point)], b);
        return b == 1;
      });
    };
    size_t before = enc.bytes_so_far();
    size_t after = before;
    if (locator) {
      // Position first (the rank of its lattice point), then the PI: predicted, or walked from
      // the face the point falls in, or from a coded seed.
      lattice_point = lattice_of_original[orig];
      if (locator->points().position(lattice_point) != pos)
        throw std::logic_error("encode_stream: a lattice point does not reproduce its vertex's position");
      // Within the rings? One walk finds the ring and notes the non-empty rings before it, whose
      // "not here" bits follow the "near" bit (a decoder walks the rings only when it is set).
      int near_d = 0;
      uint32_t index = 0, count = 0;
      nonempty_rings.clear();
      locator->for_each_ring(locator->lattice_of(v - 1), [&](std::span<const uint32_t> ring_absent, int d) {
        const auto it = std::find(ring_absent.begin(), ring_absent.end(), lattice_point);
        if (it == ring_absent.end()) {
          if (!ring_absent.empty()) nonempty_rings.push_back(d);
          return false;
        }
        near_d = d, index = uint32_t(it - ring_absent.begin()), count = uint32_t(ring_absent.size());
        return true;
      });
      enc.bit(models->near_any, near_d > 0);
      if (near_d > 0) {
        for (int d : nonempty_rings) enc.bit(models->near_ring[d - 1], 0);
        if (near_d < LatticeLocator::kNearRings) enc.bit(models->near_ring[near_d - 1], 1);
        rc::encode_uniform(enc, index, count);
      } else {
        rc::encode_uniform(enc, locator->presence().absent_rank(lattice_point), locator->presence().absent_count());
      }
      after = enc.bytes_so_far();
      out.stats.position_bits += 8.0 * double(after - before);
      before = after;
      const int located = locator->locate(dec, lattice_point);
      bool walked = false, ok = true;
      if (located >= 0) {
        cavity_tried.clear();
        for (int kind = 0; kind < 2 && !walked; ++kind) {
          if (!locator->cavity(dec, LatticeLocator::CavityKind(kind), lattice_point, uint32_t(located), kMaxPiTriangles, cavity))
            continue;
          if (kind == 1 && same_set(cavity, cavity_tried)) continue;
          const bool predicted = same_set(cavity, pi_target);
          enc.bit(models->predicted_pi[kind], predicted);
          if (predicted) {
            ok = walk_pi(dec, uint32_t(located), pi, [&](uint32_t g, size_t, int) { return in_set(cavity, g); });
            walked = true;
            ++out.stats.pi_predicted;
          }
          cavity_tried = cavity;
        }
      }
      if (!walked) {
        const bool seed_located = located >= 0 && in_set(pi_target, uint32_t(located));
        if (located >= 0) enc.bit(models->seed_located, seed_located);
        if (seed_located) {
          ++out.stats.pi_seed_located;
          ok = walk_lattice(uint32_t(located));
        } else {
          ++out.stats.pi_seed_coded;
          rc::encode_uniform(enc, min_slot, uint32_t(dec.face_slots()));
          ok = walk_lattice(min_slot);
        }
      }
      if (!ok || pi.size() != pi_target.size() || !pi_ring(dec, pi, ring, coarse))
        throw std::logic_error("encode_stream: the polygon of influence does not round-trip");
      after = enc.bytes_so_far();
      out.stats.connectivity_bits += 8.0 * double(after - before);
    } else {
      // The seed: the first PI face in the search from the previous record's vertex, else the
      // PI's lowest slot among all faces.
      uint32_t seed = min_slot, place = 0;
      bool near = false;
      if (p.near_seed) {
        near = seed_search.run(dec, uint32_t(v - 1), [&](uint32_t f, uint32_t i) {
          if (!in_set(pi_target, f)) return false;
          seed = f, place = i;
          return true;
        });
        enc.bit(models->seed_near, near);
      }
      if (near) models->seed_place.encode(enc, place);
      else rc::encode_uniform(enc, min_slot, uint32_t(dec.face_slots()));
      const bool walked = walk_explicit(seed);
      if (!walked || pi.size() != pi_target.size() || !pi_ring(dec, pi, ring, coarse))
        throw std::logic_error("encode_stream: the polygon of influence does not round-trip");
      after = enc.bytes_so_far();
      out.stats.connectivity_bits += 8.0 * double(after - before);
      // Position.
      before = after;
      const std::array<int32_t, 3> q = grid.quantize(pos);
      const Vec3 predicted = predict_position(dec, p.domain, ring);
      const std::array<int32_t, 3> qp = grid.quantize(predicted);
      const int axis = p.domain == Domain::sphere ? dominant_axis(predicted) : 2;
      for (int i = 0; i < 3; ++i)
        if (i != axis) models->position_free.encode(enc, int32_t(int64_t(q[i]) - qp[i]));
      const int32_t implied = p.domain == Domain::sphere ? implied_coordinate(grid, predicted, axis, q) : qp[axis];
      models->position_implied.encode(enc, int32_t(int64_t(q[axis]) - implied));
      after = enc.bytes_so_far();
      out.stats.position_bits += 8.0 * double(after - before);
    }
    // Detail, closed loop: fit the decoder's synthesis to the exact values at this level.
    before = after;
    dec.prepare_insert(v, pos, ring, coarse);
    if (locator) locator->add_vertex(v, lattice_point);
    const auto ids = dec.stencil_ids();
    exact_coarse.resize(ids.size() - 1);
    for (size_t i = 1; i < ids.size(); ++i) exact_coarse[i - 1] = exact[ids[i]];
    target.resize(ids.size());
    dec.local_operator().synthesise(exact_coarse.data(), h.detail[rec], target.data());
    for (size_t i = 0; i < ids.size(); ++i) exact[ids[i]] = target[i];
    const double delta = dec.local_operator().fit_value_delta(dec.coarse_values().data(), target.data());
    const double e = std::round(delta / p.value_step);
    if (!(std::abs(e) < 1e9)) throw std::logic_error("encode_stream: a detail does not fit the integer range");
    models->detail.encode(enc, int32_t(e));
    dec.finish_insert_value(e * p.value_step);
    after = enc.bytes_so_far();
    out.stats.detail_bits += 8.0 * double(after - before);
    // Drift: correct the stencil vertices the decoder holds too far from the exact values, so that
    // quantization errors cannot compound through later syntheses.
    before = after;
    {
      const double limit = kDriftSteps * p.value_step;
      corrections.clear();
      for (size_t i = 0; i < ids.size(); ++i) {
        const double err = target[i] - dec.value(ids[i]);  // exact value after this record
        corrections.push_back(std::abs(err) > limit ? std::round(err / p.value_step) : 0.0);
      }
      const bool any = std::any_of(corrections.begin(), corrections.end(), [](double x) { return x != 0; });
      enc.bit(models->any_correction, any);
      if (any) {
        for (size_t i = 0; i < ids.size(); ++i) {
          enc.bit(models->corrected[i == 0 ? 0 : 1], corrections[i] != 0);
          if (corrections[i] == 0) continue;
          if (!(std::abs(corrections[i]) < 1e9)) throw std::logic_error("encode_stream: a drift correction does not fit");
          models->correction.encode(enc, int32_t(corrections[i]));
          dec.set_value(ids[i], dec.value(ids[i]) + corrections[i] * p.value_step);
          ++out.stats.drift_corrections;
        }
      }
    }
    after = enc.bytes_so_far();
    out.stats.correction_bits += 8.0 * double(after - before);
    checkpoint();
    if (options.progress && (r & 4095) == 0) options.progress(r, records);
  }
  if (records > 0) out.chunks.push_back(enc.finish());

  // Final corrections, from the decoder's own result.
  {
    rc::Encoder fin;
    rc::IntModel model;
    for (uint32_t s = 0; s < n; ++s) {
      const double truth = h.original_values[out.stream_to_original[s]];
      const double have = dec.value(s);
      out.max_error_before_final = std::max(out.max_error_before_final, std::abs(have - truth));
      double c;
      if (p.integer_values) c = truth - std::round(have);
      else c = std::round((truth - have) / p.final_step);
      if (!(std::abs(c) < 1e9)) throw std::logic_error("encode_stream: a final correction does not fit");
      model.encode(fin, int32_t(c));
      if (c != 0) ++out.stats.final_nonzero;
    }
    out.chunks.push_back(fin.finish());
    out.stats.final_bytes = out.chunks.back().size();
  }
  // Decode the final chunk exactly as a client does and measure the bound.
  decoder.begin_chunk(out.chunks.size() - 1, out.chunks.back());
  decoder.step();
  for (uint32_t s = 0; s < n; ++s)
    out.max_final_error = std::max(out.max_final_error, std::abs(dec.value(s) - h.original_values[out.stream_to_original[s]]));
  if (options.on_final) options.on_final(dec);
  if (options.progress) options.progress(records, records);
  return out;
}

}  // namespace lodglobe
