// The A* family on a dense VoxelGrid. One engine: dense per-cell nodes with generation stamps
// (a new search bumps the stamp instead of clearing memory), an indexed 4-ary heap with
// decrease-key and deterministic ties (lower f, then higher g, then lower cell index), moves
// pre-expanded into index deltas and 27-bit "must be free" masks so the no-corner-cutting rule
// costs one AND.
#include "skylane/planner/grid_search.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>

#include "grid_moves.hpp"
#include "skylane/planner/grid_lining.hpp"
#include "skylane/planner/grid_shortcut.hpp"
#include "skylane/planner/line_of_sight.hpp"

namespace skylane::planner {
namespace {

constexpr double kSqrt2 = 1.4142135623730951;
constexpr double kSqrt3 = 1.7320508075688772;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint8_t kNoDir = 255;

using detail::nb_bit;

double unit_move_cost(int dx, int dy, int dz) {
  const int k = (dx != 0) + (dy != 0) + (dz != 0);
  return k == 1 ? 1.0 : k == 2 ? kSqrt2 : kSqrt3;
}

struct Move {
  int dx, dy, dz;
  std::ptrdiff_t didx;  // index delta on the grid
  double cost_m;
  std::uint32_t need;  // bits of the 3x3x3 neighbourhood that must be free (bounding box)
};

struct Node {
  double g;             // cost from the search's root (m)
  std::uint32_t stamp;  // == Space::gen when this node belongs to the current search
  std::uint8_t dir;     // index of the move that reached it (kNoDir at the root)
  std::uint8_t closed;
};
static_assert(sizeof(Node) == 16, "two nodes per 32-byte half cache line");

struct Entry {
  double f, g;
  std::uint32_t idx;
};

// Heap order: lower f first; ties broken by deeper g, then lower index (deterministic).
inline bool before(const Entry& a, const Entry& b) {
  if (a.f != b.f) return a.f < b.f;
  if (a.g != b.g) return a.g > b.g;
  return a.idx < b.idx;
}

// A zero-filled per-cell array that costs only the pages a search touches: calloc of a large
// block maps fresh zero pages on demand, where std::vector::assign would write (and fault in)
// every byte of the grid-sized array up front (Complex: 125 MB; the default city's echelon
// grids: 80-160 MB per planner), most of which a search never visits.
template <class T>
class CellArray {
 public:
  std::size_t size() const { return n_; }
  void reset(std::size_t n) {
    data_.reset(static_cast<T*>(std::calloc(n, sizeof(T))));
    if (!data_) throw std::bad_alloc();
    n_ = n;
  }
  T& operator[](std::size_t i) { return data_.get()[i]; }
  const T& operator[](std::size_t i) const { return data_.get()[i]; }

 private:
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  std::size_t n_ = 0;
};

// Scratch memory of one search direction, kept across searches: the dense nodes (16 B each),
// their heap positions, and an indexed 4-ary heap of the open nodes (decrease-key in place, so
// the heap holds each open node once and no stale entries).
struct Space {
  CellArray<Node> nodes;            // (cells) all zero = unseen (gen starts at 1)
  CellArray<std::uint32_t> pos;     // (cells) index in the heap while open
  CellArray<std::uint32_t> depth;   // (cells) moves from the root; improved only
  CellArray<std::uint32_t> parent;  // (cells) lazy Theta*: the any-angle parent cell
  std::vector<Entry> heap;
  std::uint32_t gen = 0;

  void begin(std::size_t n, bool want_depth, bool want_parent) {
    if (nodes.size() < n) {
      nodes.reset(n);
      pos.reset(n);
      gen = 0;
    }
    if (want_depth && depth.size() < n) depth.reset(n);
    if (want_parent && parent.size() < n) parent.reset(n);
    if (++gen == 0) {  // the stamp wrapped: clear once every 2^32 searches
      for (std::size_t i = 0; i < nodes.size(); ++i) nodes[i].stamp = 0;
      gen = 1;
    }
    heap.clear();
  }
  bool seen(std::uint32_t i) const { return nodes[i].stamp == gen; }
  // Offers cost ng to node v; false when it does not improve v (or v is closed and may not be
  // re-opened). On true, v's g is set and `open` tells whether v is already in the heap.
  bool offer(std::uint32_t v, double ng, bool reopen, bool& open) {
    Node& nv = nodes[v];
    open = false;
    if (nv.stamp == gen) {
      if (ng >= nv.g) return false;
      if (nv.closed) {
        if (!reopen) return false;
        nv.closed = 0;
      } else {
        open = true;
      }
    } else {
      nv.stamp = gen;
      nv.closed = 0;
    }
    nv.g = ng;
    return true;
  }
  bool settle() const { return !heap.empty(); }
  std::size_t size() const { return heap.size(); }
  const Entry& top() const { return heap.front(); }

  void sift_up(std::size_t i, const Entry& e) {
    Entry* h = heap.data();
    while (i > 0) {
      const std::size_t up = (i - 1) / 4;
      if (!before(e, h[up])) break;
      h[i] = h[up];
      pos[h[i].idx] = static_cast<std::uint32_t>(i);
      i = up;
    }
    h[i] = e;
    pos[e.idx] = static_cast<std::uint32_t>(i);
  }
  // Inserts a node that is not in the heap, or lowers the key of one that is (open == true).
  void push(const Entry& e, bool open) {
    if (open) {
      sift_up(pos[e.idx], e);
    } else {
      heap.emplace_back();
      sift_up(heap.size() - 1, e);
    }
  }
  Entry pop_raw() {
    Entry* h = heap.data();
    const Entry top_e = h[0];
    const Entry last = heap.back();
    heap.pop_back();
    const std::size_t n = heap.size();
    if (n > 0) {
      std::size_t i = 0;
      for (;;) {
        const std::size_t c0 = 4 * i + 1;
        if (c0 >= n) break;
        std::size_t best = c0;
        const std::size_t c_end = std::min(c0 + 4, n);
        for (std::size_t c = c0 + 1; c < c_end; ++c)
          if (before(h[c], h[best])) best = c;
        if (!before(h[best], last)) break;
        h[i] = h[best];
        pos[h[i].idx] = static_cast<std::uint32_t>(i);
        i = best;
      }
      h[i] = last;
      pos[last.idx] = static_cast<std::uint32_t>(i);
    }
    return top_e;
  }
};

struct Octile {
  int gx, gy, gz;
  double res;
  double operator()(int x, int y, int z) const {
    // Sorted |d| (hi >= mid >= lo) without branches: the same value as the textbook form.
    const int a = std::abs(x - gx), b = std::abs(y - gy), c = std::abs(z - gz);
    const int hi = std::max(std::max(a, b), c), lo = std::min(std::min(a, b), c);
    const int mid = a + b + c - hi - lo;
    return res * (lo * kSqrt3 + (mid - lo) * kSqrt2 + (hi - mid));
  }
};

struct UserHeuristic {
  const Heuristic* h;
  Cell target;
  double operator()(int x, int y, int z) const { return (*h)(Cell{x, y, z}, target); }
};

// kXdp: Chen and Sturtevant's convex downward parabola (IJCAI 2019), with w = 1 + epsilon:
//   f = (g + (2w - 1) h + sqrt((g - h)^2 + 4 w g h)) / (2w),
// which orders like A* (f ~ g + h) near the start and like g + (2w - 1) h near the goal; with a
// consistent h it returns cost <= w * optimal without ever re-opening a node.
enum class Weighting : std::uint8_t { kNone, kConstant, kDynamic, kXdp };

// Everything a search needs about the grid and the moves, fixed for one solve().
struct Context {
  const VoxelGrid* grid;
  std::vector<Move> moves;
  std::vector<std::pair<std::uint32_t, std::ptrdiff_t>> probes;  // (bit, index delta)
  bool flat;  // 8-connected: only the z = 0 layer of the neighbourhood matters
  std::size_t n;
  std::uint32_t nx, nxy;
  double inv_nx, inv_nxy;  // 1 / nx, 1 / (nx * ny): division by multiplication

  // q = i / d for i < 2^32: the double product is within one of the quotient, then corrected
  // (a hardware division costs 25-90 cycles, and every expansion needs two).
  static std::uint32_t div(std::uint32_t i, std::uint32_t d, double inv_d, std::uint32_t& rem) {
    auto q = static_cast<std::int64_t>(static_cast<double>(i) * inv_d);
    std::int64_t r = static_cast<std::int64_t>(i) - q * d;
    if (r < 0) {
      --q;
      r += d;
    } else if (r >= static_cast<std::int64_t>(d)) {
      ++q;
      r -= d;
    }
    rem = static_cast<std::uint32_t>(r);
    return static_cast<std::uint32_t>(q);
  }
  Cell cell_of(std::uint32_t i) const {
    std::uint32_t in_layer = 0, x = 0;
    const std::uint32_t z = div(i, nxy, inv_nxy, in_layer);
    const std::uint32_t y = div(in_layer, nx, inv_nx, x);
    return Cell{static_cast<int>(x), static_cast<int>(y), static_cast<int>(z)};
  }
  std::uint32_t index_of(const Cell& c) const {
    return static_cast<std::uint32_t>(grid->index(c.x, c.y, c.z));
  }
  // Bit b set when the neighbour with that bit is free.
  std::uint32_t free_mask(std::uint32_t i, const Cell& c) const {
    const VoxelGrid& g = *grid;
    std::uint32_t m = 0;
    const bool interior = c.x > 0 && c.y > 0 && c.x < g.nx - 1 && c.y < g.ny - 1 &&
                          (flat || (c.z > 0 && c.z < g.nz - 1));
    if (interior) {
      const std::uint8_t* b = g.blocked.data() + i;
      for (const auto& [bit, d] : probes) m |= static_cast<std::uint32_t>(b[d] == 0) << bit;
    } else {
      for (const auto& [bit, d] : probes) {
        const int dz = static_cast<int>(bit) / 9 - 1, dy = static_cast<int>(bit) / 3 % 3 - 1,
                  dx = static_cast<int>(bit) % 3 - 1;
        m |= static_cast<std::uint32_t>(!g.is_blocked(c.x + dx, c.y + dy, c.z + dz)) << bit;
      }
    }
    return m;
  }
};

Context make_context(const SearchProblem& p) {
  Context c;
  c.grid = p.grid;
  c.flat = p.connectivity == Connectivity::k8;
  c.n = p.grid->size();
  c.nx = static_cast<std::uint32_t>(p.grid->nx);
  c.nxy = c.nx * static_cast<std::uint32_t>(p.grid->ny);
  c.inv_nx = 1.0 / c.nx;
  c.inv_nxy = 1.0 / c.nxy;
  const std::ptrdiff_t sx = 1, sy = p.grid->nx,
                       sz = static_cast<std::ptrdiff_t>(p.grid->nx) * p.grid->ny;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if ((dx | dy | dz) != 0 && !(c.flat && dz != 0))
          c.probes.emplace_back(nb_bit(dx, dy, dz), dx * sx + dy * sy + dz * sz);
  for (const detail::UnitMove& m : detail::unit_moves(p.connectivity, p.max_pitch_rad))
    c.moves.push_back(Move{m.dx, m.dy, m.dz, m.dx * sx + m.dy * sy + m.dz * sz,
                           p.grid->res_m * unit_move_cost(m.dx, m.dy, m.dz), m.need});
  return c;
}

struct SearchOptions {
  Weighting weighting = Weighting::kNone;
  double epsilon = 0;
  double inv_depth = 0;  // 1 / N
  bool reopen = false;
  std::uint64_t limit = 0;
  const std::atomic<bool>* stop = nullptr;
};

// True every kStopCheckExpansions expansions once the stop flag is raised.
inline bool stop_due(const std::atomic<bool>* stop, std::uint64_t expansions) {
  return stop != nullptr && expansions % kStopCheckExpansions == 0 &&
         stop->load(std::memory_order_relaxed);
}

// Pops the best open node (s.settle() must have returned true), closes it, and offers each
// allowed neighbour its cost through it; on_improved(uc, v, ng, move) runs for every neighbour
// whose g dropped (after its move was recorded) and must push it.
template <class F>
void expand_top(const Context& c, Space& s, bool reopen, std::uint64_t& expansions,
                F&& on_improved) {
  const Entry e = s.pop_raw();
  s.nodes[e.idx].closed = 1;
  ++expansions;
  const Cell uc = c.cell_of(e.idx);
  const std::uint32_t mask = c.free_mask(e.idx, uc);
  for (std::size_t mi = 0; mi < c.moves.size(); ++mi) {
    const Move& m = c.moves[mi];
    if ((m.need & ~mask) != 0) continue;
    const auto v = static_cast<std::uint32_t>(e.idx + m.didx);
    const double ng = e.g + m.cost_m;
    bool open = false;
    if (!s.offer(v, ng, reopen, open)) continue;
    s.nodes[v].dir = static_cast<std::uint8_t>(mi);
    on_improved(uc, v, ng, open, m);
  }
}

// One-directional best-first search from `root` to `target` in space s.
template <class H>
SearchStatus search_one(const Context& c, Space& s, std::uint32_t root, std::uint32_t target,
                        const H& h, const SearchOptions& o, std::uint64_t& expansions) {
  const bool dyn = o.weighting == Weighting::kDynamic;
  s.begin(c.n, dyn, false);
  const double w_const = o.weighting == Weighting::kConstant ? 1 + o.epsilon : 1.0;
  auto weight = [&](std::uint32_t depth) {
    if (!dyn) return w_const;
    const double w = 1.0 - depth * o.inv_depth;
    return 1.0 + o.epsilon * (w > 0 ? w : 0.0);
  };
  const double w_xdp = 1 + o.epsilon;
  auto priority = [&](double g, double hv, std::uint32_t depth) {
    if (o.weighting != Weighting::kXdp) return g + weight(depth) * hv;
    return (g + (2 * w_xdp - 1) * hv + std::sqrt((g - hv) * (g - hv) + 4 * w_xdp * g * hv)) /
           (2 * w_xdp);
  };
  {
    const Cell rc = c.cell_of(root);
    s.nodes[root] = Node{0, s.gen, kNoDir, 0};
    if (dyn) s.depth[root] = 0;
    s.push(Entry{priority(0, h(rc.x, rc.y, rc.z), 0), 0, root}, false);
  }
  while (s.settle()) {
    if (s.top().idx == target) return SearchStatus::kFound;
    if (expansions >= o.limit) return SearchStatus::kLimit;
    if (stop_due(o.stop, expansions)) return SearchStatus::kStopped;
    const std::uint32_t du = dyn ? s.depth[s.top().idx] + 1 : 0;
    expand_top(
        c, s, o.reopen, expansions,
        [&](const Cell& uc, std::uint32_t v, double ng, bool open, const Move& m) {
          if (dyn) s.depth[v] = du;
          s.push(Entry{priority(ng, h(uc.x + m.dx, uc.y + m.dy, uc.z + m.dz), du), ng, v}, open);
        });
  }
  return SearchStatus::kUnreachable;
}

// Lazy Theta* (Nash, Koenig and Tovey, AAAI 2010): a node generated from u takes u's parent as
// its own, assuming line of sight; when a node is expanded the assumption is checked once, and
// on failure its parent becomes the best closed grid neighbour. Costs are Euclidean between cell
// centres, the heuristic is the Euclidean distance (consistent for any-angle paths). Homotopy
// choices are thus made on near-Euclidean lengths, not on octile ones (which differ by up to
// 8 %): that is what keeps lining within metres of the true shortest path.
SearchStatus search_theta(const Context& c, Space& s, std::uint32_t root, std::uint32_t target,
                          double max_pitch_rad, std::uint64_t limit, const std::atomic<bool>* stop,
                          std::uint64_t& expansions) {
  const VoxelGrid& grid = *c.grid;
  s.begin(c.n, false, true);
  const Cell tc = c.cell_of(target);
  auto centre = [&](std::uint32_t i) {
    const Cell q = c.cell_of(i);
    return grid.center(q.x, q.y, q.z);
  };
  auto h = [&](const Cell& q) {
    return grid.res_m *
           std::sqrt(static_cast<double>((q.x - tc.x) * (q.x - tc.x) + (q.y - tc.y) * (q.y - tc.y) +
                                         (q.z - tc.z) * (q.z - tc.z)));
  };
  auto visible = [&](std::uint32_t a, std::uint32_t b) {
    const Eigen::Vector3d pa = centre(a), pb = centre(b);
    return segment_pitch_rad(pa, pb) <= max_pitch_rad + 1e-12 && segment_free(grid, pa, pb);
  };
  s.nodes[root] = Node{0, s.gen, kNoDir, 0};
  s.parent[root] = root;
  s.push(Entry{h(c.cell_of(root)), 0, root}, false);
  while (s.settle()) {
    const Entry e = s.pop_raw();
    Node& u = s.nodes[e.idx];
    std::uint32_t& u_parent = s.parent[e.idx];
    const Cell uc = c.cell_of(e.idx);
    const std::uint32_t mask = c.free_mask(e.idx, uc);
    if (u_parent != e.idx && !visible(u_parent, e.idx)) {
      double best = kInf;
      for (std::size_t mi = 0; mi < c.moves.size(); ++mi) {
        const Move& m = c.moves[mi];
        if ((m.need & ~mask) != 0) continue;
        const auto w = static_cast<std::uint32_t>(e.idx + m.didx);
        const Node& nw = s.nodes[w];
        if (nw.stamp != s.gen || !nw.closed) continue;
        if (nw.g + m.cost_m < best) {
          best = nw.g + m.cost_m;
          u_parent = w;
        }
      }
      u.g = best;
    }
    if (e.idx == target) return SearchStatus::kFound;
    if (expansions >= limit) return SearchStatus::kLimit;
    if (stop_due(stop, expansions)) return SearchStatus::kStopped;
    u.closed = 1;
    ++expansions;
    const std::uint32_t pu = u_parent;
    const Eigen::Vector3d pp = centre(pu);
    const double gp = s.nodes[pu].g;
    for (std::size_t mi = 0; mi < c.moves.size(); ++mi) {
      const Move& m = c.moves[mi];
      if ((m.need & ~mask) != 0) continue;
      const auto v = static_cast<std::uint32_t>(e.idx + m.didx);
      const Cell vc{uc.x + m.dx, uc.y + m.dy, uc.z + m.dz};
      const double ng = gp + (grid.center(vc.x, vc.y, vc.z) - pp).norm();
      bool open = false;
      if (!s.offer(v, ng, false, open)) continue;
      s.parent[v] = pu;
      s.push(Entry{ng + h(vc), ng, v}, open);
    }
  }
  return SearchStatus::kUnreachable;
}

// Appends the chain of cells from node i back to the root of s (i first).
void chain_to_root(const Context& c, const Space& s, std::uint32_t i, std::vector<Cell>& out) {
  for (;;) {
    out.push_back(c.cell_of(i));
    const std::uint8_t d = s.nodes[i].dir;
    if (d == kNoDir) return;
    i = static_cast<std::uint32_t>(i - c.moves[d].didx);
  }
}

// Bidirectional A*: forward from start with h(x, goal), backward from goal with h(x, start);
// expands the side with the smaller open list; mu = best meeting cost seen on any relaxation.
// Stops when either side's min f >= mu: with a consistent h every cheaper path would keep a
// node of f < mu open on both sides.
template <class HF, class HB>
SearchStatus search_bidir(const Context& c, Space& sf, Space& sb, std::uint32_t start,
                          std::uint32_t goal, const HF& hf, const HB& hb, std::uint64_t limit,
                          const std::atomic<bool>* stop, std::uint64_t& expansions,
                          std::uint32_t& meet, double& mu) {
  sf.begin(c.n, false, false);
  sb.begin(c.n, false, false);
  const Cell s0 = c.cell_of(start), g0 = c.cell_of(goal);
  sf.nodes[start] = Node{0, sf.gen, kNoDir, 0};
  sb.nodes[goal] = Node{0, sb.gen, kNoDir, 0};
  sf.push(Entry{hf(s0.x, s0.y, s0.z), 0, start}, false);
  sb.push(Entry{hb(g0.x, g0.y, g0.z), 0, goal}, false);
  mu = kInf;
  auto expand = [&](Space& s, Space& other, auto& h) {
    expand_top(c, s, false, expansions,
               [&](const Cell& uc, std::uint32_t v, double ng, bool open, const Move& m) {
                 if (other.seen(v)) {
                   const double cand = ng + other.nodes[v].g;
                   if (cand < mu) {
                     mu = cand;
                     meet = v;
                   }
                 }
                 s.push(Entry{ng + h(uc.x + m.dx, uc.y + m.dy, uc.z + m.dz), ng, v}, open);
               });
  };
  for (;;) {
    if (!sf.settle() || !sb.settle()) break;
    if (sf.top().f >= mu || sb.top().f >= mu) break;
    if (expansions >= limit) return SearchStatus::kLimit;
    if (stop_due(stop, expansions)) return SearchStatus::kStopped;
    if (sf.size() <= sb.size()) {
      expand(sf, sb, hf);
    } else {
      expand(sb, sf, hb);
    }
  }
  return mu < kInf ? SearchStatus::kFound : SearchStatus::kUnreachable;
}

enum class Kind : std::uint8_t {
  kAstar,
  kImproved,
  kWeighted,
  kBidirectional,
  kLining,
  kSmoothed,
  kXdp
};

class SearchPlanner final : public GridPlanner {
 public:
  SearchPlanner(std::string name, Kind kind) : name_(std::move(name)), kind_(kind) {}
  std::string_view name() const override { return name_; }

  SearchResult solve(const SearchProblem& p) override {
    const auto t0 = std::chrono::steady_clock::now();
    SearchResult r = solve_inner(p);
    r.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

 private:
  SearchResult solve_inner(const SearchProblem& p) {
    SearchResult r;
    static const VoxelGrid kEmpty;
    const VoxelGrid& grid = p.grid ? *p.grid : kEmpty;
    if (grid.is_blocked(p.start.x, p.start.y, p.start.z)) {
      r.status = SearchStatus::kStartBlocked;
      return r;
    }
    if (grid.is_blocked(p.goal.x, p.goal.y, p.goal.z)) {
      r.status = SearchStatus::kGoalBlocked;
      return r;
    }
    if (p.start == p.goal) {
      r.status = SearchStatus::kFound;
      r.cells = {p.start};
      r.waypoints_m = {grid.center(p.start.x, p.start.y, p.start.z)};
      return r;
    }
    const Context c = make_context(p);
    const std::uint32_t si = c.index_of(p.start), gi = c.index_of(p.goal);
    const std::uint64_t limit = p.max_expansions ? p.max_expansions : 8 * c.n + 64;
    const Octile oct_goal{p.goal.x, p.goal.y, p.goal.z, grid.res_m};
    const Octile oct_start{p.start.x, p.start.y, p.start.z, grid.res_m};

    if (kind_ == Kind::kBidirectional) {
      std::uint32_t meet = 0;
      double mu = kInf;
      r.status = p.heuristic
                     ? search_bidir(c, fwd_, bwd_, si, gi, UserHeuristic{&p.heuristic, p.goal},
                                    UserHeuristic{&p.heuristic, p.start}, limit, p.stop,
                                    r.expansions, meet, mu)
                     : search_bidir(c, fwd_, bwd_, si, gi, oct_goal, oct_start, limit, p.stop,
                                    r.expansions, meet, mu);
      if (r.status != SearchStatus::kFound) return r;
      chain_to_root(c, fwd_, meet, r.cells);
      std::reverse(r.cells.begin(), r.cells.end());
      std::vector<Cell> back;
      chain_to_root(c, bwd_, meet, back);
      r.cells.insert(r.cells.end(), back.begin() + 1, back.end());
    } else if (kind_ == Kind::kLining || kind_ == Kind::kSmoothed) {
      std::vector<Eigen::Vector3d> coarse_pts;
      const SearchStatus cs = coarse_theta(p, limit, r.expansions, coarse_pts);
      if (cs == SearchStatus::kLimit || cs == SearchStatus::kStopped) {
        r.status = cs;
        return r;
      }
      if (cs == SearchStatus::kFound) {
        r.status = cs;
        r.waypoints_m = std::move(coarse_pts);
        for (const auto& q : r.waypoints_m) {
          const Eigen::Vector3d f = ((q - grid.origin_m) / grid.res_m).array().floor();
          r.cells.push_back(
              Cell{static_cast<int>(f.x()), static_cast<int>(f.y()), static_cast<int>(f.z())});
        }
      } else {
        r.status = search_theta(c, fwd_, si, gi, p.max_pitch_rad, limit, p.stop, r.expansions);
        if (r.status != SearchStatus::kFound) return r;
        for (std::uint32_t i = gi;; i = fwd_.parent[i]) {
          r.cells.push_back(c.cell_of(i));
          if (i == si) break;
        }
        std::reverse(r.cells.begin(), r.cells.end());
      }
    } else {
      SearchOptions o;
      o.limit = limit;
      o.stop = p.stop;
      if (kind_ == Kind::kImproved || kind_ == Kind::kWeighted || kind_ == Kind::kXdp) {
        o.weighting = kind_ == Kind::kImproved   ? Weighting::kDynamic
                      : kind_ == Kind::kWeighted ? Weighting::kConstant
                                                 : Weighting::kXdp;
        o.epsilon = std::max(0.0, p.epsilon);
        o.reopen = kind_ != Kind::kXdp && p.reopen;  // xdp's bound needs no re-opening
        const double n_moves =
            p.anticipated_depth > 0
                ? p.anticipated_depth
                : std::max({std::abs(p.goal.x - p.start.x), std::abs(p.goal.y - p.start.y),
                            std::abs(p.goal.z - p.start.z)});
        o.inv_depth = 1.0 / std::max(1.0, n_moves);
      }
      r.status = p.heuristic ? search_one(c, fwd_, si, gi, UserHeuristic{&p.heuristic, p.goal}, o,
                                          r.expansions)
                             : search_one(c, fwd_, si, gi, oct_goal, o, r.expansions);
      if (r.status != SearchStatus::kFound) return r;
      chain_to_root(c, fwd_, gi, r.cells);
      std::reverse(r.cells.begin(), r.cells.end());
    }
    if (r.waypoints_m.empty()) {
      r.waypoints_m.reserve(r.cells.size());
      for (const Cell& cl : r.cells) r.waypoints_m.push_back(grid.center(cl.x, cl.y, cl.z));
    }
    r.grid_length_m = kind_ == Kind::kLining || kind_ == Kind::kSmoothed
                          ? polyline_length_m(r.waypoints_m)
                          : path_cost_m(r.cells, grid.res_m);
    if (kind_ == Kind::kLining || kind_ == Kind::kSmoothed) {
      r.waypoints_m = line_path(grid, r.waypoints_m, p.max_pitch_rad);
      if (kind_ == Kind::kSmoothed)
        r.waypoints_m =
            round_corners(grid, r.waypoints_m, p.smoothing, p.max_pitch_rad, &r.min_arc_radius_m);
      r.length_m = polyline_length_m(r.waypoints_m);
    } else {
      r.length_m = r.grid_length_m;
    }
    return r;
  }

  // lining's search on a grid coarsened 2 x 2 in the plane (a coarse cell is blocked when any
  // of its fine cells is, or lies outside): a quarter of the cells and half the line-of-sight
  // walk per expansion. Only for planar problems (k8, or one layer with no climbing move under
  // the pitch limit: cubic grids climb at >= 35.26 deg), where the search stays in the start
  // layer. A coarse free segment is free on the fine grid (each fine cell it touches lies in a
  // coarse cell it touches), and the fine start / goal centres join their coarse cells' centres
  // inside those free cells, so the points returned are a fine line-of-sight path that
  // line_path then pulls taut on the fine grid. kUnreachable when the coarse grid cannot do it
  // (start or goal coarse cell blocked, a gap closed by coarsening, not planar): the caller
  // then searches the fine grid.
  SearchStatus coarse_theta(const SearchProblem& p, std::uint64_t limit, std::uint64_t& expansions,
                            std::vector<Eigen::Vector3d>& pts) {
    const VoxelGrid& g = *p.grid;
    const bool planar = p.connectivity == Connectivity::k8 ||
                        (p.start.z == p.goal.z && p.max_pitch_rad < std::atan2(1.0, kSqrt2) - 1e-9);
    if (!p.coarse_lining || !planar || g.nx < 4 || g.ny < 4) return SearchStatus::kUnreachable;
    const int k = p.start.z;
    const Eigen::Vector3d fine_c = g.center(0, 0, k);
    coarse_ = VoxelGrid();
    coarse_.nx = (g.nx + 1) / 2;
    coarse_.ny = (g.ny + 1) / 2;
    coarse_.nz = 1;
    coarse_.res_m = 2 * g.res_m;
    // One layer whose centres sit at the fine layer's centre height.
    coarse_.origin_m = {g.origin_m.x(), g.origin_m.y(), fine_c.z() - g.res_m};
    coarse_.blocked.assign(static_cast<std::size_t>(coarse_.nx) * coarse_.ny, 0);
    for (int y = 0; y < g.ny; ++y) {
      const std::uint8_t* row = g.blocked.data() + g.index(0, y, k);
      std::uint8_t* crow = coarse_.blocked.data() + static_cast<std::size_t>(y / 2) * coarse_.nx;
      for (int x = 0; x < g.nx; ++x) crow[x / 2] |= row[x];
    }
    if (g.nx % 2)
      for (int y = 0; y < coarse_.ny; ++y) coarse_.set_blocked(coarse_.nx - 1, y, 0);
    if (g.ny % 2)
      for (int x = 0; x < coarse_.nx; ++x) coarse_.set_blocked(x, coarse_.ny - 1, 0);
    const Cell cs{p.start.x / 2, p.start.y / 2, 0}, cg{p.goal.x / 2, p.goal.y / 2, 0};
    if (coarse_.is_blocked(cs.x, cs.y, 0) || coarse_.is_blocked(cg.x, cg.y, 0) || cs == cg)
      return SearchStatus::kUnreachable;
    SearchProblem cp = p;
    cp.grid = &coarse_;
    cp.start = cs;
    cp.goal = cg;
    cp.connectivity = Connectivity::k8;
    const Context cc = make_context(cp);
    const std::uint32_t si = cc.index_of(cs), gi = cc.index_of(cg);
    const SearchStatus st =
        search_theta(cc, fwd_, si, gi, p.max_pitch_rad, limit, p.stop, expansions);
    if (st != SearchStatus::kFound) return st;
    std::vector<Eigen::Vector3d> rev;
    rev.push_back(g.center(p.goal.x, p.goal.y, p.goal.z));
    for (std::uint32_t i = gi;; i = fwd_.parent[i]) {
      const Cell q = cc.cell_of(i);
      rev.push_back(coarse_.center(q.x, q.y, 0));
      if (i == si) break;
    }
    rev.push_back(g.center(p.start.x, p.start.y, p.start.z));
    pts.assign(rev.rbegin(), rev.rend());
    return SearchStatus::kFound;
  }

  std::string name_;
  Kind kind_;
  Space fwd_, bwd_;
  VoxelGrid coarse_;
};

}  // namespace

const char* to_string(SearchStatus s) {
  switch (s) {
    case SearchStatus::kFound:
      return "found";
    case SearchStatus::kUnreachable:
      return "unreachable";
    case SearchStatus::kStartBlocked:
      return "start_blocked";
    case SearchStatus::kGoalBlocked:
      return "goal_blocked";
    case SearchStatus::kLimit:
      return "limit";
    case SearchStatus::kStopped:
      return "stopped";
  }
  return "unknown";
}

double octile_distance(const Cell& a, const Cell& b, double res_m) {
  return Octile{b.x, b.y, b.z, res_m}(a.x, a.y, a.z);
}

double path_cost_m(const std::vector<Cell>& cells, double res_m) {
  double sum = 0;
  for (std::size_t i = 1; i < cells.size(); ++i) {
    const int dx = cells[i].x - cells[i - 1].x, dy = cells[i].y - cells[i - 1].y,
              dz = cells[i].z - cells[i - 1].z;
    if (std::abs(dx) > 1 || std::abs(dy) > 1 || std::abs(dz) > 1 || (dx | dy | dz) == 0)
      return kInf;
    sum += res_m * unit_move_cost(dx, dy, dz);
  }
  return sum;
}

bool move_allowed(const VoxelGrid& grid, const Cell& a, int dx, int dy, int dz) {
  for (int az : {0, dz})
    for (int ay : {0, dy})
      for (int ax : {0, dx})
        if (grid.is_blocked(a.x + ax, a.y + ay, a.z + az)) return false;
  return true;
}

const std::vector<std::string>& planner_names() {
  static const std::vector<std::string> names{"astar",         "improved",     "weighted",
                                              "bidirectional", "lining",       "lining-smoothed",
                                              "xdp",           "xdp-shortcut", "weighted-shortcut"};
  return names;
}

std::unique_ptr<GridPlanner> make_planner(std::string_view name) {
  static const std::array<Kind, 7> kinds{
      Kind::kAstar,  Kind::kImproved, Kind::kWeighted, Kind::kBidirectional,
      Kind::kLining, Kind::kSmoothed, Kind::kXdp};
  // The bounded planners followed by the octile shortcut post-pass (grid_shortcut.hpp).
  if (name == "xdp-shortcut") return make_shortcut_planner(std::string(name), make_planner("xdp"));
  if (name == "weighted-shortcut")
    return make_shortcut_planner(std::string(name), make_planner("weighted"));
  const auto& names = planner_names();
  for (std::size_t i = 0; i < kinds.size(); ++i)
    if (names[i] == name) return std::make_unique<SearchPlanner>(names[i], kinds[i]);
  return nullptr;
}

}  // namespace skylane::planner
