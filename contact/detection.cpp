#include "contact/detection.hpp"

#include "contact/geometry.hpp"
#include "formulation/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nscd {

namespace {

bool all_dofs_imposed(const Bodies& bodies, int k) {
  const auto& c = bodies.control[k];
  return c[0] == DofControl::velocity && c[1] == DofControl::velocity && c[2] == DofControl::velocity;
}

// Neither body of the pair can move in response to a contact.
bool both_imposed(const Bodies& bodies, int i, int j) {
  return all_dofs_imposed(bodies, i) && all_dofs_imposed(bodies, j);
}

// Shared by the grid and the brute force, so both give bit-identical contacts.
class NarrowPhase {
 public:
  NarrowPhase(const Bodies& bodies, const double* axis_x, const double* axis_y, const DetectionOptions& options,
              Contacts& out)
      : bodies_(bodies),
        axis_x_(axis_x),
        axis_y_(axis_y),
        alert_(options.alert_distance),
        sin_parallel_(std::sin(options.parallel_tolerance)),
        out_(out) {}

  // Contacts of the pair (i, j) into `out`: i a particle, j a particle of higher index or a wall.
  void test(int i, int j) {
    const PairFrame f = frame(i, j, alert_);
    if (!f.in_box) return;
    const CoreSegment& a = f.a;
    const CoreSegment& b = f.b;
    const double radius_i = f.radius_i, radius_j = f.radius_j, along = f.along, across = f.across;

    const auto [s, t] = closest_segment_parameters(a, b);
    const double pix = a.cx + s * a.ux, piy = a.cy + s * a.uy;  // closest core points
    const double pjx = b.cx + t * b.ux, pjy = b.cy + t * b.uy;
    const double dx = pix - pjx, dy = piy - pjy;
    const double distance = std::sqrt(dx * dx + dy * dy);
    if (!(distance - radius_i - radius_j < alert_)) return;

    const double sin_ab = a.ux * b.uy - a.uy * b.ux;
    if (a.half_length > 0.0 && b.half_length > 0.0 && std::abs(sin_ab) <= sin_parallel_ &&
        side_side(i, j, a, b, along, across))
      return;

    // Crossing cores (deep overlap, no cap involved): one contact at the crossing,
    // normal the side normal of j towards i's centre.
    const bool cap_i = std::abs(s) == a.half_length, cap_j = std::abs(t) == b.half_length;
    if (!cap_i && !cap_j) {
      const double side = across >= 0.0 ? 1.0 : -1.0;
      add_point(i, j, pjx, pjy, -side * b.uy, side * b.ux, distance, ContactType::cs, 10, out_.size());
      return;
    }
    // Otherwise each cap is a disk against the other core (an RCR is its rectangle and two
    // cap disks): the closest points of every end of i to j's core, and of every end of j
    // to i's core when that point is on i's side away from its ends (see below).
    // The global closest pair is among them; a near-parallel pair outside the side-side
    // tolerance gets both caps, so neither end can sink in while the other one holds.
    // All points of the pair form one group (one contact in statistics).
    Candidate found[4];
    int count = 0;
    for (int end = 0; end < (a.half_length > 0.0 ? 2 : 1); ++end) {
      const double e = a.half_length > 0.0 ? (end ? a.half_length : -a.half_length) : 0.0;
      const double ex = a.cx + e * a.ux, ey = a.cy + e * a.uy;
      const double tt = std::clamp((ex - b.cx) * b.ux + (ey - b.cy) * b.uy, -b.half_length, b.half_length);
      const bool on_cap_j = std::abs(tt) == b.half_length;
      const int end_j = tt > 0.0;
      const int e_i = a.half_length > 0.0 ? end : 0;
      consider(found, count, ex, ey, b.cx + tt * b.ux, b.cy + tt * b.uy, on_cap_j ? 2 * e_i + end_j : 4 + e_i,
               on_cap_j ? ContactType::cc : ContactType::cs, radius_i + radius_j);
    }
    if (b.half_length > 0.0)
      for (int end = 0; end < 2; ++end) {
        const double e = end ? b.half_length : -b.half_length;
        const double ex = b.cx + e * b.ux, ey = b.cy + e * b.uy;
        const double ss_ = std::clamp((ex - a.cx) * a.ux + (ey - a.cy) * a.uy, -a.half_length, a.half_length);
        if (std::abs(ss_) == a.half_length) continue;  // on i's cap: an end-end pair, i's candidate
        const double px = a.cx + ss_ * a.ux, py = a.cy + ss_ * a.uy;
        // The same pair of points as one of i's candidates (aligned corners of near-parallel
        // cores), to within a hundredth of the smaller radius: a duplicate.
        const double same = 1e-2 * std::min(radius_i, radius_j);
        bool duplicate = false;
        for (int k = 0; k < count; ++k)
          duplicate = duplicate || (std::hypot(found[k].px - px, found[k].py - py) <= same &&
                                    std::hypot(found[k].qx - ex, found[k].qy - ey) <= same);
        if (!duplicate) consider(found, count, px, py, ex, ey, 6 + end, ContactType::cs, radius_i + radius_j);
      }
    if (count == 0) {
      // Coincident closest points (distance 0): no direction from the points; j's side
      // normal towards i's centre, deterministic.
      const double side = across >= 0.0 ? 1.0 : -1.0;
      const int feature = cap_i ? (cap_j ? 2 * (s > 0.0) + (t > 0.0) : 4 + (s > 0.0)) : 6 + (t > 0.0);
      add_point(i, j, pjx, pjy, -side * b.uy, side * b.ux, distance, cap_i && cap_j ? ContactType::cc : ContactType::cs,
                feature, out_.size());
      return;
    }
    for (int k = 1; k < count; ++k)  // insertion sort by feature (at most 4): keys increase
      for (int m = k; m > 0 && found[m].feature < found[m - 1].feature; --m) std::swap(found[m], found[m - 1]);
    const int group = out_.size();
    for (int k = 0; k < count; ++k) {
      const Candidate& c = found[k];
      add_point(i, j, c.qx, c.qy, c.nx, c.ny, c.distance, c.type, c.feature, group);
    }
  }

  // True when the cores of i and j are closer than R'_i + R'_j + limit (the test's
  // prefilter and distance, with `limit` for the alert distance): the Verlet list's criterion.
  bool near(int i, int j, double limit) const {
    const PairFrame f = frame(i, j, limit);
    if (!f.in_box) return false;
    const auto [s, t] = closest_segment_parameters(f.a, f.b);
    const double dx = f.a.cx + s * f.a.ux - (f.b.cx + t * f.b.ux), dy = f.a.cy + s * f.a.uy - (f.b.cy + t * f.b.uy);
    return std::sqrt(dx * dx + dy * dy) - f.radius_i - f.radius_j < limit;
  }

 private:
  // The pair in j's frame: i's centre at (along, across), the side normal perp_j =
  // (-u_jy, u_jx); in_box: i's centre inside j's core box grown by h_i + R'_i + R'_j +
  // limit, which a contact within `limit` needs (the prefilter).
  struct PairFrame {
    CoreSegment a, b;
    double radius_i, radius_j, along, across;
    bool in_box;
  };
  PairFrame frame(int i, int j, double limit) const {
    PairFrame f{segment(i), segment(j), bodies_.radius[i], bodies_.radius[j], 0.0, 0.0, false};
    const double reach = f.radius_i + f.radius_j + limit;
    const double rx = f.a.cx - f.b.cx, ry = f.a.cy - f.b.cy;
    f.along = rx * f.b.ux + ry * f.b.uy;
    f.across = ry * f.b.ux - rx * f.b.uy;
    f.in_box = !(std::abs(f.across) >= f.a.half_length + reach ||
                 std::abs(f.along) >= f.a.half_length + f.b.half_length + reach);
    return f;
  }

  // A cap-against-core candidate: the points p (on i's core) and q (on j's core).
  struct Candidate {
    double px, py, qx, qy, nx, ny, distance;
    int feature;
    ContactType type;
  };

  // Keeps the candidate when its gap is below the alert distance; n from q to p.
  void consider(Candidate* found, int& count, double px, double py, double qx, double qy, int feature,
                ContactType type, double radii) const {
    const double dx = px - qx, dy = py - qy, d = std::sqrt(dx * dx + dy * dy);
    if (!(d - radii < alert_) || !(d > 0.0)) return;
    found[count++] = {px, py, qx, qy, dx / d, dy / d, d, feature, type};
  }

  // Appends a point contact from j's core point q along n, at core distance `distance`.
  void add_point(int i, int j, double qx, double qy, double nx, double ny, double distance, ContactType type,
                 int feature, int group) {
    const double gap = distance - bodies_.radius[i] - bodies_.radius[j];
    const double lift = bodies_.radius[j] + 0.5 * gap;
    out_.add(i, j, qx + lift * nx, qy + lift * ny, nx, ny, gap, type, group, contact_key(i, j, feature));
  }

  CoreSegment segment(int k) const {
    return {bodies_.x[k], bodies_.y[k], axis_x_[k], axis_y_[k], bodies_.half_length[k]};
  }

  // Shadow overlap of two (near) parallel cores on j's axis: i's core projects onto
  // [along - h_i |cos|, along + h_i |cos|], j's onto [-h_j, h_j]. At each end t of the
  // overlap, i's core point above t (s = (t - along) / cos) sits at the signed offset
  // across + s (u_i . perp_j) from j's core; gap = offset along n - R'_i - R'_j.
  // Adds the two grouped ss contacts and returns true, or false if the overlap is empty.
  bool side_side(int i, int j, const CoreSegment& a, const CoreSegment& b, double along, double across) {
    const double cos_ab = a.ux * b.ux + a.uy * b.uy;
    const double shadow = a.half_length * std::abs(cos_ab);
    const double lo = std::max(-b.half_length, along - shadow), hi = std::min(b.half_length, along + shadow);
    if (!(hi - lo > 1e-12 * (a.half_length + b.half_length))) return false;
    const double tilt = (a.uy * b.ux - a.ux * b.uy) / cos_ab;  // d offset / d t
    const double offset[2] = {across + tilt * (lo - along), across + tilt * (hi - along)};
    const double side = offset[0] + offset[1] >= 0.0 ? 1.0 : -1.0;
    const double nx = -side * b.uy, ny = side * b.ux;
    const double abscissa[2] = {lo, hi};
    const int first = out_.size();
    for (int end = 0; end < 2; ++end) {
      const double gap = side * offset[end] - bodies_.radius[i] - bodies_.radius[j];
      const double lift = bodies_.radius[j] + 0.5 * gap;
      out_.add(i, j, b.cx + abscissa[end] * b.ux + lift * nx, b.cy + abscissa[end] * b.uy + lift * ny, nx, ny, gap,
               ContactType::ss, first, contact_key(i, j, 8 + end));
    }
    return true;
  }

  const Bodies& bodies_;
  const double* axis_x_;
  const double* axis_y_;
  double alert_;
  double sin_parallel_;
  Contacts& out_;
};

// The narrow phase's chunks: one per thread from 1024 particles, else one.
int detection_chunks(int np, int threads) { return threads > 1 && np >= 1024 ? threads : 1; }

// visit(p, narrow, pairs, chunk) for the particles p = 0 .. np - 1: in one chunk into
// `out`, or in detection_chunks() chunks of consecutive particles, chunk t into
// chunk_contacts[t] (then appended to `out` in chunk order, group indices shifted), so
// that the contacts and their order do not depend on the thread count. `pairs` gets the
// narrow-phase tests.
template <class Visit>
void over_particle_chunks(int np, int threads, const Bodies& bodies, const double* axis_x, const double* axis_y,
                          const DetectionOptions& options, Contacts& out, std::vector<Contacts>& chunk_contacts,
                          std::vector<long long>& chunk_pairs, long long& pairs, Visit&& visit) {
  const int chunks = detection_chunks(np, threads);
  if (chunks == 1) {
    NarrowPhase narrow(bodies, axis_x, axis_y, options, out);
    for (int p = 0; p < np; ++p) visit(p, narrow, pairs, 0);
    return;
  }
  chunk_contacts.resize(chunks);
  chunk_pairs.assign(chunks, 0);
#pragma omp parallel for schedule(static, 1) num_threads(chunks)
  for (int t = 0; t < chunks; ++t) {
    Contacts& found = chunk_contacts[t];
    found.clear();
    NarrowPhase narrow(bodies, axis_x, axis_y, options, found);
    const int begin = static_cast<int>(static_cast<long long>(np) * t / chunks);
    const int end = static_cast<int>(static_cast<long long>(np) * (t + 1) / chunks);
    for (int p = begin; p < end; ++p) visit(p, narrow, chunk_pairs[t], t);
  }
  for (int t = 0; t < chunks; ++t) {
    const Contacts& found = chunk_contacts[t];
    const int offset = out.size();
    const auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    append(out.body_i, found.body_i);
    append(out.body_j, found.body_j);
    append(out.px, found.px);
    append(out.py, found.py);
    append(out.nx, found.nx);
    append(out.ny, found.ny);
    append(out.gap, found.gap);
    append(out.type, found.type);
    append(out.key, found.key);
    append(out.rn, found.rn);
    append(out.rt, found.rt);
    for (const int g : found.group) out.group.push_back(g + offset);
    pairs += chunk_pairs[t];
  }
}

}  // namespace

// The Verlet list (DetectionOptions::verlet_skin = s > 0). At a rebuild the grid lists
// every pair whose core gap is below a_0 + s (a_0: that call's alert distance). A point
// of body k's core moves, since then, by at most D_k = |c_k - c_k0| + h_k |theta_k -
// theta_k0| (|u(theta) - u(theta_0)| <= |theta - theta_0|), so a pair's core gap fell by
// at most D_i + D_j <= D_(1) + D_(2), the two largest. A pair left off the list is then
// still above a_0 + s - D_(1) - D_(2); while that is at least the alert distance a of
// the call, no contact can be missed. Otherwise (or when a body was added, or a shape
// or the skin changed) the list is rebuilt. Each call tests the listed pairs in the
// grid's order (i, then j increasing) with the same narrow phase: the contacts and
// their order are those of the grid, bit for bit.
void ContactDetector::detect(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads) {
  out.clear();
  const DetectionStats previous = stats_;  // the grid's size and the rebuild count carry over
  stats_ = {};
  const int n = bodies.size();
  axis_x_.resize(n);
  axis_y_.resize(n);
  for (int k = 0; k < n; ++k) {
    axis_x_[k] = std::cos(bodies.theta[k]);
    axis_y_[k] = std::sin(bodies.theta[k]);
  }
  threads = thread_count(threads);
  if (options.verlet_skin > 0.0 && list_holds(bodies, options)) {
    stats_.cells_x = previous.cells_x;
    stats_.cells_y = previous.cells_y;
    stats_.listed_pairs = static_cast<long long>(near_items_.size());
    stats_.rebuilds = previous.rebuilds;
    test_listed(bodies, options, out, threads);
    return;
  }
  stats_.rebuilds = previous.rebuilds + 1;
  stats_.list_rebuilt = true;
  list_valid_ = false;
  grid_pass(bodies, options, out, threads);
  if (!(options.verlet_skin > 0.0)) return;
  // Record the list's reference state, then test its pairs for this call.
  list_valid_ = true;
  list_reach_ = options.alert_distance + options.verlet_skin;
  list_skin_ = options.verlet_skin;
  list_x_ = bodies.x;
  list_y_ = bodies.y;
  list_theta_ = bodies.theta;
  list_radius_ = bodies.radius;
  list_half_length_ = bodies.half_length;
  list_shape_ = bodies.shape;
  stats_.listed_pairs = static_cast<long long>(near_items_.size());
  test_listed(bodies, options, out, threads);
}

bool ContactDetector::list_holds(const Bodies& bodies, const DetectionOptions& options) const {
  const int n = bodies.size();
  if (!list_valid_ || options.verlet_skin != list_skin_ || static_cast<int>(list_x_.size()) != n) return false;
  double largest = 0.0, second = 0.0;  // the two largest core displacements D_k (m)
  double size = 0.0;                   // a length scale of the scene for the rounding margin
  for (int k = 0; k < n; ++k) {
    if (bodies.shape[k] != list_shape_[k] || bodies.radius[k] != list_radius_[k] ||
        bodies.half_length[k] != list_half_length_[k])
      return false;
    const double dx = bodies.x[k] - list_x_[k], dy = bodies.y[k] - list_y_[k];
    const double moved = std::sqrt(dx * dx + dy * dy) + bodies.half_length[k] * std::abs(bodies.theta[k] - list_theta_[k]);
    if (!(moved <= std::numeric_limits<double>::max())) return false;  // NaN or infinite
    if (moved > largest) {
      second = largest;
      largest = moved;
    } else if (moved > second) {
      second = moved;
    }
    size = std::max(size, std::abs(bodies.x[k]) + std::abs(bodies.y[k]) + bodies.half_length[k] + bodies.radius[k]);
  }
  // The computed gaps carry rounding errors of a few ulps of the coordinates: a margin of
  // 1e-12 of the scene's size keeps the bound rigorous.
  return options.alert_distance + largest + second <= list_reach_ - 1e-12 * size;
}

void ContactDetector::grid_pass(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads) {
  const int n = bodies.size();
  const double skin = options.verlet_skin > 0.0 ? options.verlet_skin : 0.0;
  particles_.clear();
  walls_.clear();
  near_items_.clear();
  double largest = 0.0;  // largest particle diameter 2 (h + R')
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (int k = 0; k < n; ++k) {
    if (bodies.shape[k] == ShapeKind::wall) {
      walls_.push_back(k);
      continue;
    }
    particles_.push_back(k);
    largest = std::max(largest, 2.0 * (bodies.half_length[k] + bodies.radius[k]));
    xmin = std::min(xmin, bodies.x[k]);
    xmax = std::max(xmax, bodies.x[k]);
    ymin = std::min(ymin, bodies.y[k]);
    ymax = std::max(ymax, bodies.y[k]);
  }
  const int np = static_cast<int>(particles_.size());
  near_start_.assign(np + 1, 0);
  near_count_.assign(np, 0);
  if (np == 0) return;

  // Cells of the largest interaction range (plus the skin, and a margin against rounding
  // at cell borders), so that interacting centres lie in neighbouring cells; enlarged if
  // needed so that the grid over the centres' bounding box has at most 4 N cells.
  const double span_x = xmax - xmin, span_y = ymax - ymin;
  const double cells_per_side = std::floor(2.0 * std::sqrt(static_cast<double>(np))) - 1.0;  // (k + 1)^2 <= 4 N
  double cell = std::max((largest + options.alert_distance + skin) * (1.0 + 1e-9), std::max(span_x, span_y) / cells_per_side);
  if (!(cell > 0.0)) cell = 1.0;  // point particles at one location: any size will do
  const int nx = static_cast<int>(span_x / cell) + 1, ny = static_cast<int>(span_y / cell) + 1;
  stats_.cells_x = nx;
  stats_.cells_y = ny;

  // Counting sort of the particles by cell; each cell lists its bodies in increasing index.
  cell_start_.assign(static_cast<std::size_t>(nx) * ny + 1, 0);
  body_cell_.resize(np);
  cell_items_.resize(np);
  for (int p = 0; p < np; ++p) {
    const int k = particles_[p];
    const int c = static_cast<int>((bodies.y[k] - ymin) / cell) * nx + static_cast<int>((bodies.x[k] - xmin) / cell);
    body_cell_[p] = c;
    ++cell_start_[c + 1];
  }
  for (int c = 0; c < nx * ny; ++c) cell_start_[c + 1] += cell_start_[c];
  for (int p = 0; p < np; ++p) cell_items_[cell_start_[body_cell_[p]]++] = particles_[p];
  for (int c = nx * ny; c > 0; --c) cell_start_[c] = cell_start_[c - 1];  // undo the fill's shift
  cell_start_[0] = 0;

  // The partners of particle p (higher-index particles of the 3 x 3 cells around its
  // own, then the walls, in increasing index): through the narrow phase without a skin,
  // else those nearer than alert + skin onto the list.
  const int* cell_start = cell_start_.data();
  const int* cell_items = cell_items_.data();
  const double list_limit = options.alert_distance + skin;
  const int chunks = detection_chunks(np, threads);
  chunk_partners_.resize(chunks);
  chunk_near_.resize(chunks);
  for (auto& listed : chunk_near_) listed.clear();
  const auto scan = [&](int p, NarrowPhase& narrow, long long& pairs, int chunk) {
    std::vector<int>& partners = chunk_partners_[chunk];
    const int i = particles_[p];
    const int cx = body_cell_[p] % nx, cy = body_cell_[p] / nx;
    const int x_lo = std::max(cx - 1, 0), x_hi = std::min(cx + 1, nx - 1);
    partners.clear();
    for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, ny - 1); ++y) {
      // Cells x_lo .. x_hi of row y are contiguous in cell_items.
      const int* first = cell_items + cell_start[y * nx + x_lo];
      const int* last = cell_items + cell_start[y * nx + x_hi + 1];
      for (const int* q = first; q != last; ++q)
        if (*q > i) partners.push_back(*q);
    }
    partners.insert(partners.end(), walls_.begin(), walls_.end());
    std::sort(partners.begin(), partners.end());
    if (skin > 0.0) {
      // Every near pair is listed, imposed or not (controls may change before a rebuild);
      // test_listed skips the imposed ones.
      std::vector<int>& listed = chunk_near_[chunk];
      const std::size_t before = listed.size();
      for (const int j : partners)
        if (narrow.near(i, j, list_limit)) listed.push_back(j);
      near_count_[p] = static_cast<int>(listed.size() - before);
      return;
    }
    for (const int j : partners) {
      if (both_imposed(bodies, i, j)) continue;
      ++pairs;
      narrow.test(i, j);
    }
  };
  over_particle_chunks(np, threads, bodies, axis_x_.data(), axis_y_.data(), options, out, chunk_contacts_, chunk_pairs_,
                       stats_.candidate_pairs, scan);
  if (!(skin > 0.0)) return;
  // The chunks' lists in chunk order: particle p's partners at near_start_[p] ..
  for (const auto& listed : chunk_near_) near_items_.insert(near_items_.end(), listed.begin(), listed.end());
  for (int p = 0; p < np; ++p) near_start_[p + 1] = near_start_[p] + near_count_[p];
}

void ContactDetector::test_listed(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads) {
  const int np = static_cast<int>(particles_.size());
  const int* start = near_start_.data();
  const int* items = near_items_.data();
  const auto scan = [&](int p, NarrowPhase& narrow, long long& pairs, int) {
    const int i = particles_[p];
    for (int q = start[p]; q < start[p + 1]; ++q) {
      const int j = items[q];
      if (both_imposed(bodies, i, j)) continue;
      ++pairs;
      narrow.test(i, j);
    }
  };
  if (np > 0)
    over_particle_chunks(np, threads, bodies, axis_x_.data(), axis_y_.data(), options, out, chunk_contacts_,
                         chunk_pairs_, stats_.candidate_pairs, scan);
}

void detect_contacts_brute_force(const Bodies& bodies, const DetectionOptions& options, Contacts& out) {
  out.clear();
  const int n = bodies.size();
  std::vector<double> axis_x(n), axis_y(n);
  for (int k = 0; k < n; ++k) {
    axis_x[k] = std::cos(bodies.theta[k]);
    axis_y[k] = std::sin(bodies.theta[k]);
  }
  NarrowPhase narrow(bodies, axis_x.data(), axis_y.data(), options, out);
  for (int i = 0; i < n; ++i) {
    if (bodies.shape[i] == ShapeKind::wall) continue;
    for (int j = 0; j < n; ++j)
      if ((j > i || bodies.shape[j] == ShapeKind::wall) && !both_imposed(bodies, i, j)) narrow.test(i, j);
  }
}

}  // namespace nscd
