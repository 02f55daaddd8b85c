#include "sim/occupancy_grid.hpp"

#include <octomap/octomap.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "sim/worker_pool.hpp"

namespace agv {

namespace {

// OctoMap's own conversions (octomap_utils.h), repeated so that the dense grid computes the same
// float log-odds and the same probability from them.
float to_log_odds(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }
double to_probability(double log_odds) { return 1.0 - 1.0 / (1.0 + std::exp(log_odds)); }
}  // namespace

// VFH+'s certainty value c (Borenstein & Koren: evidence of an obstacle, 0 for free space): the
// occupancy probability's excess over the 0.5 prior, scaled to [0, 1]. Free and unknown cells
// read 0, so they add nothing to m = c²(a − b·d²).
double certainty_of(double probability) { return std::max(0.0, 2.0 * probability - 1.0); }

namespace {

bool finite(Vec2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

// Bounds snapped outwards to the resolution: a value within 1e-9 cells of a multiple counts as
// that multiple, so that -10 / 0.05 gives -200 and not -201 through rounding.
long snap_down(double v, double res) {
  const double q = v / res;
  const double r = std::round(q);
  return std::abs(q - r) <= 1e-9 * std::max(1.0, std::abs(q)) ? static_cast<long>(r)
                                                              : static_cast<long>(std::floor(q));
}
long snap_up(double v, double res) {
  const double q = v / res;
  const double r = std::round(q);
  return std::abs(q - r) <= 1e-9 * std::max(1.0, std::abs(q)) ? static_cast<long>(r)
                                                              : static_cast<long>(std::ceil(q));
}

/// The grid's cells in OctoMap keys: [x0, x1) x [y0, y1), at least one cell each way.
struct KeyRange {
  long x0, y0, x1, y1;
  long cells() const { return (x1 - x0) * (y1 - y0); }
};
KeyRange key_range(const Bounds& bounds, double res) {
  const long x0 = snap_down(bounds.min_x_m, res);
  const long y0 = snap_down(bounds.min_y_m, res);
  return {x0, y0, std::max(snap_up(bounds.max_x_m, res), x0 + 1),
          std::max(snap_up(bounds.max_y_m, res), y0 + 1)};
}

constexpr std::uint8_t kKnown = 1;
constexpr std::uint8_t kDirty = 2;
constexpr long kKeyCentre = 32768;  // OcTree (16 levels): key = floor(x / res) + 32768

// The free cells of one templated beam: offsets [off, end) from the origin cell `base`. A cell
// is collected when its stamp is below the scan's tag (neither collected in this scan nor
// saturated). Most stamps are not, after the first scans of an area, so the loop is a load, a
// compare and a well-predicted branch per cell; it is a function of its own so that the tag and
// the count stay in registers (the stores through `stamp` may alias anything of type uint32).
[[gnu::always_inline]] inline std::size_t collect_free_run(const std::int32_t* off,
                                                           const std::int32_t* end,
                                                           std::uint32_t* stamp, std::int64_t base,
                                                           std::uint32_t tag,
                                                           std::uint32_t* touched, std::size_t n) {
  std::uint32_t* cells = stamp + base;
  // Hides that cells == stamp + base: otherwise GCC shares base + o between the address and the
  // (rarely taken) store below, and pays two more instructions per cell on the hot path.
  asm("" : "+r"(cells));
#pragma GCC unroll 4
  for (; off != end; ++off) {
    std::uint32_t* const c = cells + *off;
    if (*c < tag) {
      *c = tag;
      touched[n++] = static_cast<std::uint32_t>(c - stamp);
    }
  }
  return n;
}

// The same for a scan that reaches beyond its thread's band of rows (insert_scans): only cells
// with linear index in [lo, lo + span) are collected.
[[gnu::always_inline]] inline std::size_t collect_free_run_in(
    const std::int32_t* off, const std::int32_t* end, std::uint32_t* stamp, std::int64_t base,
    std::uint32_t tag, std::uint32_t* touched, std::size_t n, std::uint32_t lo,
    std::uint32_t span) {
  for (; off != end; ++off) {
    const auto c = static_cast<std::uint32_t>(base + *off);
    if (c - lo < span && stamp[c] < tag) {
      stamp[c] = tag;
      touched[n++] = c;
    }
  }
  return n;
}

}  // namespace

std::vector<std::string> GridParams::validate() const {
  return check_params<GridParams>(*this, kGridFields, kGridOrders);
}

struct OccupancyGrid::Impl {
  explicit Impl(double res) : tree(res) {}

  octomap::OcTree tree;
  long key_x0 = 0, key_y0 = 0;  // global cell index (floor(x / res)) of dense cell (0, 0)
  int w = 0, h = 0;
  float hit = 0.f, miss = 0.f, lo_min = 0.f, lo_max = 0.f;
  bool dedupe = true;

  std::vector<float> log_odds;       // valid where flags & kKnown
  std::vector<float> certainty;      // certainty of occupancy: max(0, 2p - 1); 0 = free or unknown
  std::vector<std::uint8_t> flags;   // kKnown | kDirty
  std::vector<std::uint32_t> dirty;  // cells with kDirty, in first-change order
  // Each cell's OctoMap leaf once it exists. Leaves never move or die: only the z = 0 slice is
  // written, so no inner node ever has all 8 children and pruneNode never collapses one, and
  // nothing else prunes or expands this private tree. A lazy sync of a cell already in the tree
  // then sets the leaf directly, which is what setNodeValueRecurs does with lazy_eval at the
  // last level, without descending the 16 levels again.
  std::vector<octomap::OcTreeNode*> leaf;
  // The inner node at depth 16 - kBlockBits over each 16 × 16 block of keys (never pruned
  // either), so that a lazy sync of a new cell creates its leaf from there: 4 levels down
  // instead of setNodeValue's 16 from the root.
  static constexpr int kBlockBits = 4;
  std::vector<octomap::OcTreeNode*> block;
  long block_x0 = 0, block_y0 = 0, block_w = 0;  // key >> kBlockBits of block (0, 0); row length

  // Follows `key` from `node` at depth `from` down to depth `to`, creating missing children as
  // setNodeValueRecurs does (the tree never holds pruned nodes to expand, see `leaf`).
  octomap::OcTreeNode* descend(octomap::OcTreeNode* node, const octomap::OcTreeKey& key, int from,
                               int to) {
    const int depth = static_cast<int>(tree.getTreeDepth());
    for (int d = from; d < to; ++d) {
      const unsigned pos = octomap::computeChildIdx(key, depth - 1 - d);
      node = tree.nodeChildExists(node, pos) ? tree.getNodeChild(node, pos)
                                             : tree.createNodeChild(node, pos);
    }
    return node;
  }
  std::size_t known = 0;

  // Per-scan dedupe: stamp[c] = epoch << 1 | occupied for a cell collected in the current scan
  // (one uint32 array: no char stores in the hot loop, which would alias every other member),
  // or kSaturated for a known cell at the lower clamp, which a miss cannot change (clamp(lo_min +
  // miss) = lo_min): free visits skip it without collecting it. Stamps of older scans are
  // smaller than this scan's tag, and kSaturated is larger than every tag | 1, so a free visit
  // has work to do exactly when stamp < tag.
  static constexpr std::uint32_t kSaturated = 0xffffffffu;
  std::vector<std::uint32_t> stamp;
  std::vector<std::uint32_t> touched;  // cells + 1 slots; the first n_touched are this scan's
  std::uint32_t epoch = 0;             // < 2^31 - 1, so that tag | 1 < kSaturated

  // What an update writes besides the cell: the grid's own lists in a serial insert, a band's
  // in insert_scans (merged afterwards).
  struct Tally {
    std::vector<std::uint32_t>* dirty = nullptr;
    std::size_t known = 0;  // cells observed for the first time
    bool changed = false;   // any cell changed
  };
  // A band of rows for insert_scans: its cells are [lo, lo + span) of the linear index.
  struct Band {
    std::vector<std::uint32_t> touched, dirty;
    std::vector<std::uint8_t> changed;  // per scan of the batch
    std::size_t known = 0;
  };
  std::vector<Band> bands;

  // Ray templates (GridParams::ray_templates): for direction k·2π/kTemplates, the cells a ray
  // from a cell centre crosses before it reaches distance `template_len` (cells), as linear
  // index offsets, with the distance at which the ray leaves each cell.
  static constexpr int kTemplates = 4096;
  bool use_templates = true;
  double template_len = -1.0;
  std::vector<std::uint32_t> tpl_begin;  // kTemplates + 1 offsets into tpl_off / tpl_exit
  std::vector<std::int32_t> tpl_off;
  std::vector<float> tpl_exit;
  std::vector<std::int32_t> tpl_box;  // per template: min dx, max dx, min dy, max dy

  void build_templates(double len_cells) {
    template_len = len_cells;
    tpl_begin.assign(kTemplates + 1, 0);
    tpl_off.clear();
    tpl_exit.clear();
    tpl_box.assign(4 * kTemplates, 0);
    for (int k = 0; k < kTemplates; ++k) {
      tpl_begin[k] = static_cast<std::uint32_t>(tpl_off.size());
      const double th = 2.0 * kPi * k / kTemplates;
      const double dx = std::cos(th), dy = std::sin(th);
      // Amanatides & Woo from (0.5, 0.5) in cell units; t is the distance travelled.
      constexpr double inf = std::numeric_limits<double>::infinity();
      const double tdx = dx != 0.0 ? 1.0 / std::abs(dx) : inf;
      const double tdy = dy != 0.0 ? 1.0 / std::abs(dy) : inf;
      double tmx = dx != 0.0 ? 0.5 * tdx : inf, tmy = dy != 0.0 ? 0.5 * tdy : inf;
      int cx = 0, cy = 0;
      std::int32_t* box = &tpl_box[4 * static_cast<std::size_t>(k)];
      while (true) {
        const double t_exit = std::min(tmx, tmy);
        tpl_off.push_back(cy * w + cx);
        tpl_exit.push_back(static_cast<float>(std::min(t_exit, len_cells + 2.0)));
        box[0] = std::min(box[0], cx);
        box[1] = std::max(box[1], cx);
        box[2] = std::min(box[2], cy);
        box[3] = std::max(box[3], cy);
        if (t_exit > len_cells) break;
        if (tmx < tmy) {
          cx += dx > 0.0 ? 1 : -1;
          tmx += tdx;
        } else {
          cy += dy > 0.0 ? 1 : -1;
          tmy += tdy;
        }
      }
    }
    tpl_begin[kTemplates] = static_cast<std::uint32_t>(tpl_off.size());
  }

  std::uint32_t index(int ix, int iy) const {
    return static_cast<std::uint32_t>(iy) * static_cast<std::uint32_t>(w) +
           static_cast<std::uint32_t>(ix);
  }

  [[gnu::always_inline]] inline void update(std::uint32_t c, float delta, Tally& t) {
    std::uint8_t& f = flags[c];
    const bool was_known = (f & kKnown) != 0;
    const float old = was_known ? log_odds[c] : 0.f;  // OctoMap creates nodes at log-odds 0
    // Add, then clamp: OccupancyOcTreeBase::updateNodeLogOdds.
    const float v = std::clamp(old + delta, lo_min, lo_max);
    if (was_known && v == old) return;
    log_odds[c] = v;
    if (v == lo_min && !stamp.empty()) stamp[c] = kSaturated;
    // certainty_of() is 0 for p <= 0.5, i.e. log-odds <= 0: most updates (misses) need no exp().
    certainty[c] = v > 0.f ? static_cast<float>(certainty_of(to_probability(v))) : 0.f;
    if (!was_known) ++t.known;
    if ((f & kDirty) == 0) t.dirty->push_back(c);
    f = static_cast<std::uint8_t>(f | kKnown | kDirty);
    t.changed = true;
  }

  // A new scan's stamp epoch; when the counter wraps, every stamp but saturation is forgotten.
  void next_epoch() {
    if (++epoch != (1u << 31) - 1) return;
    for (std::uint32_t& st : stamp) st = st == kSaturated ? st : 0u;
    epoch = 1;
  }

  // The dedupe collector's cells of one scan, each updated once: hit if any beam ended there.
  void apply_collected(const std::uint32_t* cells, std::size_t n_touched, Tally& t) {
    for (std::size_t k = 0; k < n_touched; ++k) {
      const std::uint32_t c = cells[k];
      update(c, (stamp[c] & 1u) != 0 ? hit : miss, t);
    }
  }

  // One scan (insert_scan's work) with the scan's tag, restricted to the cells [lo, lo + span)
  // when kBand; `out` receives the collected cells (room for every cell the scan can reach).
  template <bool kBand>
  void insert(const ScanInsert& scan, Vec2 origin, double res, std::uint32_t tag, std::uint32_t lo,
              std::uint32_t span, std::uint32_t* out, Tally& t);

  // One beam from s to e in grid coordinates (cell units, origin at the grid's lower-left
  // corner); calls visit(cell, occupied) for each cell. `is_hit`: the end is a real return.
  template <class Visit>
  void trace(double sx, double sy, double ex, double ey, bool is_hit, Visit&& visit) const {
    double dx = ex - sx, dy = ey - sy;
    if (!(std::isfinite(sx) && std::isfinite(sy) && std::isfinite(dx) && std::isfinite(dy))) return;
    // Liang–Barsky clip of s + t·d, t in [0, 1], to the closed box [0, w] × [0, h].
    double t0 = 0.0, t1 = 1.0;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {sx, static_cast<double>(w) - sx, sy, static_cast<double>(h) - sy};
    for (int k = 0; k < 4; ++k) {
      if (p[k] == 0.0) {
        if (q[k] < 0.0) return;  // parallel to this edge and outside
      } else {
        const double r = q[k] / p[k];
        if (p[k] < 0.0)
          t0 = std::max(t0, r);
        else
          t1 = std::min(t1, r);
      }
    }
    if (t0 > t1) return;
    // The end point is inside the grid unless the far end was clipped away; within 1e-9 of
    // the beam (far below a cell) counts as inside, so a return exactly on the far edge is
    // not lost to rounding.
    const bool end_inside = t1 >= 1.0 - 1e-9;
    const double ax = sx + t0 * dx, ay = sy + t0 * dy;
    const double bx = sx + t1 * dx, by = sy + t1 * dy;
    dx = bx - ax;
    dy = by - ay;

    // Clamping puts points on the far edges (u == w) into the last cell.
    auto cell = [](double u, int n) {
      return std::clamp(static_cast<int>(std::floor(u)), 0, n - 1);
    };
    int ix = cell(ax, w), iy = cell(ay, h);
    const int jx = cell(bx, w), jy = cell(by, h);

    // Amanatides & Woo: t at which the segment crosses the next x (y) cell boundary, and the t
    // step per cell. Each axis steps only towards the end cell and at most |jx - ix| (|jy - iy|)
    // times, so the walk ends exactly on the end cell and never leaves the box spanned by both
    // cells, whatever the rounding. The loop body is branch-free: on diagonal beams the x/y
    // choice is a coin flip that a branch predictor loses about half the time.
    // tdx = 0 when dx = 0: then nx = 0, x never steps, and 0 · tdx stays 0 (not 0 · inf).
    constexpr double inf = std::numeric_limits<double>::infinity();
    const double tdx = dx != 0.0 ? 1.0 / std::abs(dx) : 0.0;
    const double tdy = dy != 0.0 ? 1.0 / std::abs(dy) : 0.0;
    double tmx = dx > 0.0 ? (ix + 1 - ax) * tdx : dx < 0.0 ? (ax - ix) * tdx : inf;
    double tmy = dy > 0.0 ? (iy + 1 - ay) * tdy : dy < 0.0 ? (ay - iy) * tdy : inf;
    int nx = std::abs(jx - ix), ny = std::abs(jy - iy);
    const long dcx = jx > ix ? 1 : -1, dcy = jy > iy ? w : -w;
    long c = static_cast<long>(index(ix, iy));
    for (int k = nx + ny; k > 0; --k) {
      visit(static_cast<std::uint32_t>(c), false);
      const bool xs = (ny == 0) | ((nx != 0) & (tmx < tmy));
      c += xs ? dcx : dcy;
      nx -= xs ? 1 : 0;
      ny -= xs ? 0 : 1;
      tmx += xs ? tdx : 0.0;
      tmy += xs ? 0.0 : tdy;
    }
    // Here c is the end cell (jx, jy). It is occupied for a real return inside the grid; a
    // no-return beam leaves it alone (computeRayKeys excludes it too); a clipped beam passed
    // through it, so it is free.
    if (end_inside) {
      if (is_hit) visit(static_cast<std::uint32_t>(c), true);
    } else {
      visit(static_cast<std::uint32_t>(c), false);
    }
  }
};

std::string OccupancyGrid::why_not(const Bounds& bounds, const GridParams& params) {
  if (const auto errors = params.validate(); !errors.empty())
    return "GridParams: " + errors.front();
  if (!(std::isfinite(bounds.min_x_m) && std::isfinite(bounds.min_y_m) &&
        std::isfinite(bounds.max_x_m) && std::isfinite(bounds.max_y_m)) ||
      !(bounds.max_x_m > bounds.min_x_m && bounds.max_y_m > bounds.min_y_m))
    return "bounds must be finite and non-empty";
  const double res = params.resolution_m;
  const double lim = static_cast<double>(kMaxCells);
  if (std::abs(bounds.min_x_m / res) > lim || std::abs(bounds.max_x_m / res) > lim ||
      std::abs(bounds.min_y_m / res) > lim || std::abs(bounds.max_y_m / res) > lim)
    return "bounds too large for the grid resolution";
  const KeyRange k = key_range(bounds, res);
  if (k.cells() > kMaxCells)
    return "the grid would have " + std::to_string(k.cells()) + " cells, more than " +
           std::to_string(kMaxCells);
  if (k.x0 < -kKeyCentre || k.y0 < -kKeyCentre || k.x1 > kKeyCentre || k.y1 > kKeyCentre)
    return "the grid would leave OctoMap's key range (" + std::to_string(kKeyCentre) +
           " cells either side of 0)";
  return {};
}

OccupancyGrid::OccupancyGrid(const Bounds& bounds, const GridParams& params) : params_(params) {
  if (const std::string why = why_not(bounds, params); !why.empty())
    throw std::invalid_argument("OccupancyGrid: " + why);
  const double res = params.resolution_m;
  const auto [x0, y0, x1, y1] = key_range(bounds, res);

  impl_ = std::make_unique<Impl>(res);
  Impl& m = *impl_;
  m.key_x0 = x0;
  m.key_y0 = y0;
  m.w = width_ = static_cast<int>(x1 - x0);
  m.h = height_ = static_cast<int>(y1 - y0);
  origin_ = {static_cast<double>(x0) * res, static_cast<double>(y0) * res};
  m.hit = to_log_odds(params.prob_hit);
  m.miss = to_log_odds(params.prob_miss);
  m.lo_min = to_log_odds(params.clamp_min);
  m.lo_max = to_log_odds(params.clamp_max);
  m.dedupe = params.dedupe_per_scan;
  m.use_templates = params.ray_templates;
  // Same parameters in the tree, so that its own clamping in setNodeValue is a no-op.
  m.tree.setProbHit(params.prob_hit);
  m.tree.setProbMiss(params.prob_miss);
  m.tree.setClampingThresMin(params.clamp_min);
  m.tree.setClampingThresMax(params.clamp_max);
  m.tree.setOccupancyThres(params.occupied_threshold);

  const auto n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  m.log_odds.assign(n, 0.f);
  m.certainty.assign(n, 0.f);
  m.flags.assign(n, 0);
  m.leaf.assign(n, nullptr);
  m.block_x0 = (x0 + kKeyCentre) >> Impl::kBlockBits;
  m.block_y0 = (y0 + kKeyCentre) >> Impl::kBlockBits;
  m.block_w = ((x1 - 1 + kKeyCentre) >> Impl::kBlockBits) - m.block_x0 + 1;
  const long block_h = ((y1 - 1 + kKeyCentre) >> Impl::kBlockBits) - m.block_y0 + 1;
  m.block.assign(static_cast<std::size_t>(m.block_w * block_h), nullptr);
  if (m.dedupe) {
    m.stamp.assign(n, 0);
    m.touched.assign(n + 1, 0);
  }
}

OccupancyGrid::~OccupancyGrid() = default;

void OccupancyGrid::seed_prior(const SiteGridView& map) {
  Impl& m = *impl_;
  if (map.width <= 0 || map.height <= 0 || !(map.resolution_m > 0.0)) return;
  Impl::Tally t{&m.dirty};
  const double res = params_.resolution_m;
  for (int iy = 0; iy < height_; ++iy) {
    const double fy = (origin_.y + (iy + 0.5) * res - map.origin_m.y) / map.resolution_m;
    if (!(fy >= 0.0 && fy < map.height)) continue;
    const auto row = static_cast<std::size_t>(fy) * static_cast<std::size_t>(map.width);
    for (int ix = 0; ix < width_; ++ix) {
      const double fx = (origin_.x + (ix + 0.5) * res - map.origin_m.x) / map.resolution_m;
      if (!(fx >= 0.0 && fx < map.width)) continue;
      const SiteCell cell = map.cells[row + static_cast<std::size_t>(fx)];
      if (cell == SiteCell::occupied) m.update(m.index(ix, iy), m.lo_max - m.lo_min, t);
      if (cell == SiteCell::free) m.update(m.index(ix, iy), m.miss, t);
    }
  }
  m.known += t.known;
  if (t.changed) ++revision_;
}

namespace {

bool usable(const ScanInsert& scan) {
  return finite(scan.origin) && std::isfinite(scan.heading_rad) &&
         std::isfinite(scan.max_range_m) && scan.max_range_m > 0.0;
}

}  // namespace

void OccupancyGrid::insert_scan(const ScanInsert& scan) {
  Impl& m = *impl_;
  if (!usable(scan)) return;
  if (m.dedupe) m.next_epoch();
  Impl::Tally t{&m.dirty};
  m.insert<false>(scan, origin_, params_.resolution_m, m.epoch << 1, 0, 0, m.touched.data(), t);
  m.known += t.known;
  if (t.changed) ++revision_;
}

// A free visit does something only for a cell neither collected in this scan nor saturated
// (stamp < tag, see Impl::stamp): after the first few scans of an area that is most cells, so
// the hot loop is a load, a compare and a well-predicted branch. Occupied wins over free, as in
// OctoMap's computeUpdate; a saturated cell that is hit is collected like a new one. The start
// cell divides by the resolution (not multiplies by 1/res), so it is the one cell_of() and a
// GridView reader compute, to the last bit.
template <bool kBand>
void OccupancyGrid::Impl::insert(const ScanInsert& scan, Vec2 origin, double res, std::uint32_t tag,
                                 std::uint32_t lo, std::uint32_t span, std::uint32_t* out,
                                 Tally& t) {
  Impl& m = *this;
  // The dedupe collector works on locals so that the compiler keeps them in registers; `out`
  // collects the scan's cells.
  std::uint32_t* const stamps = m.stamp.data();
  std::size_t n_touched = 0;
  const auto mine = [lo, span](std::uint32_t c) { return !kBand || c - lo < span; };
  const auto collect_free = [&](std::uint32_t c) {
    if (!mine(c) || stamps[c] >= tag) return;
    stamps[c] = tag;
    out[n_touched++] = c;
  };
  const auto collect_hit = [&](std::uint32_t c) {
    if (!mine(c)) return;
    const std::uint32_t old = stamps[c];
    if (old != tag && old != (tag | 1u)) out[n_touched++] = c;
    stamps[c] = tag | 1u;
  };
  const auto collect = [&](std::uint32_t c, bool occupied) {
    if (occupied)
      collect_hit(c);
    else
      collect_free(c);
  };
  const auto apply = [&m, &t, &mine](std::uint32_t c, bool occupied) {
    if (mine(c)) m.update(c, occupied ? m.hit : m.miss, t);
  };

  const double sx = (scan.origin.x - origin.x) / res;
  const double sy = (scan.origin.y - origin.y) / res;
  const std::size_t n = std::min(scan.ranges.size(), scan.angles.size());

  // Template fast path: the origin cell must be inside the grid and each beam's template box
  // too; otherwise that beam takes the exact traversal below.
  const double max_cells = scan.max_range_m / res;
  const bool fast = m.dedupe && m.use_templates && sx >= 0.0 && sy >= 0.0 && sx < m.w && sy < m.h &&
                    max_cells <= 4096.0;
  const int ox = fast ? static_cast<int>(sx) : 0, oy = fast ? static_cast<int>(sy) : 0;
  if (fast && m.template_len != max_cells) m.build_templates(max_cells);  // serial callers only
  const std::int64_t base = static_cast<std::int64_t>(oy) * m.w + ox;
  const auto templated_beam = [&](double th, double l, bool is_hit, double ex, double ey) {
    double u = th * (Impl::kTemplates / (2.0 * kPi));
    u -= std::floor(u / Impl::kTemplates) * Impl::kTemplates;
    auto k = static_cast<std::uint32_t>(std::lround(u)) % Impl::kTemplates;
    const std::int32_t* box = &m.tpl_box[4 * static_cast<std::size_t>(k)];
    if (ox + box[0] < 0 || ox + box[1] >= m.w || oy + box[2] < 0 || oy + box[3] >= m.h)
      return false;
    // The end point must be inside the grid too (a hit there is marked exactly).
    if (!(ex >= 0.0 && ey >= 0.0 && ex < m.w && ey < m.h)) return false;
    const auto lf = static_cast<float>(l);
    // Free: the cells the ray has left before it reaches the end point (exit distances ascend
    // along a template, so they are a prefix of it).
    const float* const exits = m.tpl_exit.data();
    const std::uint32_t b = m.tpl_begin[k];
    const std::uint32_t last = m.tpl_begin[k + 1] - 1;
    // A full-length beam (no return: the common case) has every cell but the last one behind
    // it, since only the last exits beyond the template's length; one compare on the last gives
    // what the search would. The search's probes miss the cache (the exits are megabytes).
    const auto e =
        l == m.template_len
            ? (exits[last] <= lf ? last + 1 : last)
            : static_cast<std::uint32_t>(std::upper_bound(exits + b, exits + last + 1, lf) - exits);
    if constexpr (kBand)
      n_touched = collect_free_run_in(m.tpl_off.data() + b, m.tpl_off.data() + e, stamps, base, tag,
                                      out, n_touched, lo, span);
    else
      n_touched = collect_free_run(m.tpl_off.data() + b, m.tpl_off.data() + e, stamps, base, tag,
                                   out, n_touched);
    if (is_hit) collect_hit(m.index(static_cast<int>(ex), static_cast<int>(ey)));
    return true;
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (i < scan.skip.size() && scan.skip[i] != 0) continue;
    const double a = scan.angles[i];
    const double r = scan.ranges[i];
    if (!std::isfinite(a)) continue;
    bool returned = true;
    double len = r;
    if (std::isnan(r) || r > scan.max_range_m) {  // no return (+inf included): free only
      returned = false;
      len = scan.max_range_m;
    } else if (!(r > 0.0)) {
      continue;  // zero / negative range: an invalid reading, not evidence of free space
    }
    const double th = scan.heading_rad + a;
    const double l = len / res;
    const double ex = sx + l * std::cos(th), ey = sy + l * std::sin(th);
    if (fast && templated_beam(th, l, returned, ex, ey)) continue;
    if (m.dedupe)
      m.trace(sx, sy, ex, ey, returned, collect);
    else
      m.trace(sx, sy, ex, ey, returned, apply);
  }

  if (m.dedupe) m.apply_collected(out, n_touched, t);
}

void OccupancyGrid::insert_scans(std::span<const ScanInsert> scans, WorkerPool* pool) {
  Impl& m = *impl_;
  const double res = params_.resolution_m;
  const bool same_range = std::all_of(scans.begin(), scans.end(), [&](const ScanInsert& s) {
    return s.max_range_m == scans.front().max_range_m;
  });
  // Bands pay two barriers and the scans reaching across a cut twice: not worth it for a few.
  constexpr std::size_t kMinBandedScans = 16;
  if (pool == nullptr || pool->size() < 2 || scans.size() < kMinBandedScans || !same_range) {
    for (const ScanInsert& s : scans) insert_scan(s);
    return;
  }
  const double max_cells = scans.front().max_range_m / res;
  if (!std::isfinite(max_cells) || !(max_cells > 0.0)) return;  // every scan would be ignored
  // What a thread must not do: build the shared templates, or wrap the epoch (insert_scan's).
  if (m.dedupe && m.use_templates && max_cells <= 4096.0 && m.template_len != max_cells)
    m.build_templates(max_cells);
  if (m.dedupe && m.epoch + scans.size() + 1 >= (1u << 31) - 1) {
    for (std::uint32_t& st : m.stamp) st = st == Impl::kSaturated ? st : 0u;
    m.epoch = 0;
  }
  std::vector<std::uint32_t> tags(scans.size(), 0);
  std::vector<int> row(scans.size(), 0);  // origin row, in cells (may lie outside the grid)
  for (std::size_t i = 0; i < scans.size(); ++i) {
    if (!usable(scans[i])) continue;
    if (m.dedupe) m.next_epoch();
    tags[i] = m.epoch << 1;
    row[i] =
        static_cast<int>(std::clamp(std::floor((scans[i].origin.y - origin_.y) / res), -1e9, 1e9));
  }
  // Bands of rows cut at quantiles of the scans' rows, so that each holds about as many scans;
  // where they are cut changes which thread does a cell, never its value.
  const unsigned k = pool->size();
  std::vector<int> sorted = row;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> cut(k + 1, 0);
  cut[k] = m.h;
  for (unsigned b = 1; b < k; ++b)
    cut[b] = std::clamp(sorted[sorted.size() * b / k], cut[b - 1], m.h);
  const int reach = static_cast<int>(std::ceil(max_cells)) + 2;  // a beam's rows beyond its origin
  const std::size_t side = 2 * static_cast<std::size_t>(reach) + 1;
  m.bands.resize(k);
  pool->for_blocks(k, 1, [&](std::size_t b, std::size_t, unsigned) {
    Impl::Band& band = m.bands[b];
    band.dirty.clear();
    band.known = 0;
    band.changed.assign(scans.size(), 0);
    band.touched.resize(std::min(side * side, m.touched.size()));
    const int r0 = cut[b], r1 = cut[b + 1];
    if (r0 >= r1) return;
    const auto lo = static_cast<std::uint32_t>(r0) * static_cast<std::uint32_t>(m.w);
    const auto span = static_cast<std::uint32_t>(r1 - r0) * static_cast<std::uint32_t>(m.w);
    for (std::size_t i = 0; i < scans.size(); ++i) {
      if (!usable(scans[i]) || row[i] + reach < r0 || row[i] - reach >= r1) continue;
      Impl::Tally t{&band.dirty};
      if (row[i] - reach >= r0 && row[i] + reach < r1)  // wholly inside: the unchecked loop
        m.insert<false>(scans[i], origin_, res, tags[i], 0, 0, band.touched.data(), t);
      else
        m.insert<true>(scans[i], origin_, res, tags[i], lo, span, band.touched.data(), t);
      band.known += t.known;
      band.changed[i] = t.changed ? 1 : 0;
    }
  });
  for (const Impl::Band& band : m.bands) {
    m.dirty.insert(m.dirty.end(), band.dirty.begin(), band.dirty.end());
    m.known += band.known;
  }
  for (std::size_t i = 0; i < scans.size(); ++i)
    if (std::any_of(m.bands.begin(), m.bands.end(),
                    [i](const Impl::Band& b) { return b.changed[i] != 0; }))
      ++revision_;
}

void OccupancyGrid::sync_octomap() {
  Impl& m = *impl_;
  if (m.dirty.empty()) return;
  const auto kz = static_cast<octomap::key_type>(kKeyCentre);  // the z = 0 slice, [0, res)
  // Eager setNodeValue updates the 16 ancestors of each cell (~0.37 µs a cell here); lazy
  // costs ~0.06 µs a cell plus one updateInnerOccupancy over the whole tree (~10 ns a leaf).
  // Break-even near dirty = leaves / 30 (BM_GridOctomapSetNodeValue, docs/benchmarks.md).
  const bool lazy = m.dirty.size() * 32 >= m.known;
  const float lo_min = m.tree.getClampingThresMinLog(), lo_max = m.tree.getClampingThresMaxLog();
  for (const std::uint32_t c : m.dirty) {
    m.flags[c] = static_cast<std::uint8_t>(m.flags[c] & ~kDirty);
    octomap::OcTreeNode*& leaf = m.leaf[c];
    const float v = std::clamp(m.log_odds[c], lo_min, lo_max);  // setNodeValue's clamp
    if (lazy && leaf != nullptr) {
      leaf->setLogOdds(v);
      continue;
    }
    const long ix = static_cast<long>(c % static_cast<std::uint32_t>(m.w));
    const long iy = static_cast<long>(c / static_cast<std::uint32_t>(m.w));
    const long kx = m.key_x0 + ix + kKeyCentre, ky = m.key_y0 + iy + kKeyCentre;
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(kx),
                                 static_cast<octomap::key_type>(ky), kz);
    octomap::OcTreeNode* const root = m.tree.getRoot();
    if (lazy && root != nullptr) {
      const int depth = static_cast<int>(m.tree.getTreeDepth());
      octomap::OcTreeNode*& block =
          m.block[static_cast<std::size_t>(((kx >> Impl::kBlockBits) - m.block_x0) +
                                           m.block_w * ((ky >> Impl::kBlockBits) - m.block_y0))];
      if (block == nullptr) block = m.descend(root, key, 0, depth - Impl::kBlockBits);
      leaf = m.descend(block, key, depth - Impl::kBlockBits, depth);
      leaf->setLogOdds(v);
      continue;
    }
    leaf = m.tree.setNodeValue(key, m.log_odds[c], lazy);
  }
  m.dirty.clear();
  if (lazy) m.tree.updateInnerOccupancy();
}

std::size_t OccupancyGrid::dirty_cell_count() const { return impl_->dirty.size(); }
std::size_t OccupancyGrid::known_cell_count() const { return impl_->known; }

GridView OccupancyGrid::view() const {
  GridView v;
  v.resolution_m = params_.resolution_m;
  v.origin_x_m = origin_.x;
  v.origin_y_m = origin_.y;
  v.width = width_;
  v.height = height_;
  v.certainty = impl_->certainty.data();
  return v;
}

std::optional<CellIndex> OccupancyGrid::cell_of(Vec2 p) const {
  if (!finite(p)) return std::nullopt;
  const double u = std::floor((p.x - origin_.x) / params_.resolution_m);
  const double v = std::floor((p.y - origin_.y) / params_.resolution_m);
  if (!(u >= 0.0 && v >= 0.0 && u < width_ && v < height_)) return std::nullopt;
  return CellIndex{static_cast<int>(u), static_cast<int>(v)};
}

Vec2 OccupancyGrid::cell_center(CellIndex c) const {
  return {origin_.x + (c.ix + 0.5) * params_.resolution_m,
          origin_.y + (c.iy + 0.5) * params_.resolution_m};
}

std::optional<float> OccupancyGrid::log_odds(CellIndex c) const {
  if (c.ix < 0 || c.iy < 0 || c.ix >= width_ || c.iy >= height_) return std::nullopt;
  const std::uint32_t i = impl_->index(c.ix, c.iy);
  if ((impl_->flags[i] & kKnown) == 0) return std::nullopt;
  return impl_->log_odds[i];
}

double OccupancyGrid::probability(Vec2 p) const {
  const auto c = cell_of(p);
  if (!c) return 0.5;
  const auto lo = log_odds(*c);
  return lo ? to_probability(*lo) : 0.5;
}

std::size_t OccupancyGrid::octomap_leaf_count() const { return impl_->tree.getNumLeafNodes(); }
std::size_t OccupancyGrid::octomap_node_count() const { return impl_->tree.size(); }

double OccupancyGrid::octomap_probability(Vec2 p) const {
  // Only the grid's own cells are ever written, so outside it OctoMap is unknown too.
  const auto c = cell_of(p);
  if (!c) return 0.5;
  const Impl& m = *impl_;
  const octomap::OcTreeKey key(static_cast<octomap::key_type>(m.key_x0 + c->ix + kKeyCentre),
                               static_cast<octomap::key_type>(m.key_y0 + c->iy + kKeyCentre),
                               static_cast<octomap::key_type>(kKeyCentre));
  const octomap::OcTreeNode* node = m.tree.search(key);
  return node != nullptr ? node->getOccupancy() : 0.5;
}

bool OccupancyGrid::write_octomap_binary(const std::string& path) {
  sync_octomap();
  return impl_->tree.writeBinaryConst(path);
}

}  // namespace agv
