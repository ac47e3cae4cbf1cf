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
    const CoreSegment a = segment(i), b = segment(j);
    const double radius_i = bodies_.radius[i], radius_j = bodies_.radius[j];
    const double reach = radius_i + radius_j + alert_;
    // i's centre in j's frame: (along, across) with the side normal perp_j = (-u_jy, u_jx).
    const double rx = a.cx - b.cx, ry = a.cy - b.cy;
    const double along = rx * b.ux + ry * b.uy;
    const double across = ry * b.ux - rx * b.uy;
    // Prefilter: a contact needs i's centre inside j's core box grown by h_i + reach.
    if (std::abs(across) >= a.half_length + reach || std::abs(along) >= a.half_length + b.half_length + reach) return;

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

 private:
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

}  // namespace

void ContactDetector::detect(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads) {
  out.clear();
  stats_ = {};
  const int n = bodies.size();
  axis_x_.resize(n);
  axis_y_.resize(n);
  particles_.clear();
  walls_.clear();
  double largest = 0.0;  // largest particle diameter 2 (h + R')
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (int k = 0; k < n; ++k) {
    axis_x_[k] = std::cos(bodies.theta[k]);
    axis_y_[k] = std::sin(bodies.theta[k]);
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
  if (np == 0) return;

  // Cells of the largest interaction range (plus a margin against rounding at cell
  // borders), so that interacting centres lie in neighbouring cells; enlarged if needed
  // so that the grid over the centres' bounding box has at most 4 N cells.
  const double span_x = xmax - xmin, span_y = ymax - ymin;
  const double cells_per_side = std::floor(2.0 * std::sqrt(static_cast<double>(np))) - 1.0;  // (k + 1)^2 <= 4 N
  double cell = std::max((largest + options.alert_distance) * (1.0 + 1e-9), std::max(span_x, span_y) / cells_per_side);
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
  // own, then the walls, in increasing index) through the narrow phase.
  const int* cell_start = cell_start_.data();
  const int* cell_items = cell_items_.data();
  const auto scan = [&](int p, std::vector<int>& partners, NarrowPhase& narrow, long long& pairs) {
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
    for (const int j : partners) {
      if (both_imposed(bodies, i, j)) continue;
      ++pairs;
      narrow.test(i, j);
    }
  };
  threads = thread_count(threads);
  const int chunks = threads > 1 && np >= 1024 ? threads : 1;
  if (chunks == 1) {
    NarrowPhase narrow(bodies, axis_x_.data(), axis_y_.data(), options, out);
    for (int p = 0; p < np; ++p) scan(p, partners_, narrow, stats_.candidate_pairs);
    return;
  }
  // In parallel: chunk t takes the particles [np t / chunks, np (t + 1) / chunks) into its
  // own list; the lists are appended in chunk order (group indices shifted), so the
  // contacts are those of the serial loop, in its order, for any number of chunks.
  chunk_contacts_.resize(chunks);
  chunk_partners_.resize(chunks);
  chunk_pairs_.assign(chunks, 0);
#pragma omp parallel for schedule(static, 1) num_threads(chunks)
  for (int t = 0; t < chunks; ++t) {
    Contacts& found = chunk_contacts_[t];
    found.clear();
    NarrowPhase narrow(bodies, axis_x_.data(), axis_y_.data(), options, found);
    const int begin = static_cast<int>(static_cast<long long>(np) * t / chunks);
    const int end = static_cast<int>(static_cast<long long>(np) * (t + 1) / chunks);
    for (int p = begin; p < end; ++p) scan(p, chunk_partners_[t], narrow, chunk_pairs_[t]);
  }
  for (int t = 0; t < chunks; ++t) {
    const Contacts& found = chunk_contacts_[t];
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
    stats_.candidate_pairs += chunk_pairs_[t];
  }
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
