#include "stages/lsystem/expand.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <type_traits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "pipeline/core/text.h"

namespace sylva::lsystem {

namespace {

constexpr uint64_t kModelTag = ~uint64_t{0};
constexpr uint64_t kSlotTag = ~uint64_t{0} - 1;
constexpr double kMaxRepeat = 1e9;

// Memory for the chunk buffers of the strings of every other iteration (and for scratch
// strings). Iteration k writes into the arena that held iteration k - 2 — recycle() forgets
// those strings but keeps the blocks — so those pages are already mapped, and blocks of
// 2 MiB or more get transparent huge pages (allocate_module_memory), so the fresh memory a
// growing string needs costs one page fault per 2 MiB. Why it matters: first-touch faults
// of 4 KiB pages were most of the time of a cheap grammar, and they do not run in parallel
// (BENCHMARKS.md "L-system"); separately malloc'd chunk buffers of ~100 KiB are too small
// for huge pages and are often handed back to the system and faulted again.
class Arena {
 public:
  Arena() = default;
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  ~Arena() {
    for (Block& b : blocks_) free_module_memory(b.data);
  }

  // `bytes` of memory, 64-byte aligned so that buffers written by different threads never
  // share a cache line. Thread-safe; valid until recycle() or the arena's end.
  void* take(size_t bytes) {
    bytes = (bytes + 63) / 64 * 64;
    std::lock_guard lock(mu_);
    for (; cur_ < blocks_.size(); ++cur_) {  // a request too big for the rest of a block
      Block& b = blocks_[cur_];               // moves on; the rest waits for recycle()
      if (b.size - b.used >= bytes) {
        void* p = b.data + b.used;
        b.used += bytes;
        return p;
      }
    }
    // Blocks double (few blocks, little waste); small ones for small strings (the tests
    // expand thousands), and once past 512 KiB straight to huge-page multiples of 2 MiB.
    constexpr size_t kHuge = size_t{2} << 20;
    size_t size = std::max({bytes, total_, size_t{64} << 10});
    if (size >= (size_t{512} << 10)) size = (std::max(size, kHuge) + kHuge - 1) / kHuge * kHuge;
    blocks_.push_back({static_cast<char*>(allocate_module_memory(size)), size, bytes});
    total_ += size;
    cur_ = blocks_.size() - 1;
    return blocks_.back().data;
  }

  // Every buffer taken is free again (the strings in them are dead). Not thread-safe.
  void recycle() {
    for (Block& b : blocks_) b.used = 0;
    cur_ = 0;
  }

 private:
  struct Block {
    char* data;
    size_t size, used;
  };
  std::mutex mu_;
  std::vector<Block> blocks_;
  size_t cur_ = 0, total_ = 0;
};

// A growable array of a trivially copyable T in an Arena, without value-initialisation
// (the rewriter writes every element). Growing takes a new buffer and copies; the old one
// is reclaimed with the arena.
template <class T>
struct Buf {
  static_assert(std::is_trivially_copyable_v<T>);
  T* data = nullptr;
  size_t size = 0, cap = 0;
  Arena* arena = nullptr;

  T* room(size_t k) {
    if (size + k > cap) grow(size + k);
    return data + size;
  }
  void grow(size_t need) {
    size_t nc = std::max(need, 2 * cap + 1024);
    T* p = static_cast<T*>(arena->take(nc * sizeof(T)));
    if (size) std::memcpy(p, data, size * sizeof(T));
    data = p;
    cap = nc;
  }
  // Empty, in `a`, with room for `n` elements; forgets any memory held before (its arena
  // may have been recycled).
  void reset(Arena& a, size_t n) {
    data = nullptr;
    size = cap = 0;
    arena = &a;
    if (n) grow(n);
  }
};

// A module string under construction (or an intermediate one). Aligned to a cache line:
// chunk tasks on different threads update the sizes of neighbouring Strs of one vector
// after every module, which would otherwise make the line bounce between cores.
struct alignas(64) Str {
  Buf<char> sym;
  Buf<uint8_t> ar;
  Buf<double> par;
  // Empties the string and makes room for about `modules` modules and `params` parameters,
  // in `a` (see Buf::reset).
  void reset(Arena& a, size_t modules, size_t params) {
    sym.reset(a, modules);
    ar.reset(a, modules);
    par.reset(a, params);
  }
  size_t size() const { return sym.size; }
};

struct View {
  const char* sym;
  const uint8_t* ar;
  const double* par;
  size_t n;
  size_t np;  // parameters
};

View view_of(const Str& s) { return {s.sym.data, s.ar.data, s.par.data, s.sym.size, s.par.size}; }

// Thrown inside a chunk; turned into a LimitError with the iteration.
struct LimitHit {
  bool empty_repeats = false;  // @repeat passes that emit nothing, not modules
};

std::string module_text(const View& in, size_t i, size_t pi) {
  std::string t(1, in.sym[i]);
  if (in.ar[i]) {
    t += '(';
    for (size_t q = 0; q < in.ar[i]; ++q) {
      if (q) t += ',';
      append_double(t, in.par[pi + q]);
    }
    t += ')';
  }
  return t;
}

[[noreturn]] void limit_error(int k, int n, int64_t max, bool empty_repeats = false) {
  std::string when = k == 0 ? "the axiom" : k > n ? "the final rules" :
                     "iteration " + std::to_string(k) + " of " + std::to_string(n);
  if (empty_repeats)
    throw LimitError(when + " would run @repeat bodies that emit no module more than " +
                     std::to_string(max) + " times (each such pass counts as a module toward "
                     "the limit); lower the @repeat counts, or raise the limit with "
                     "--max-modules (recipe key lsystem.max_modules)");
  throw LimitError(when + " would produce more than " + std::to_string(max) +
                   " modules, the limit; raise it with --max-modules (recipe key "
                   "lsystem.max_modules) or use fewer iterations");
}

// Rewrites modules of one input string; one per iteration, shared by all chunks.
class Rewriter {
 public:
  // `empty_passes` counts the @repeat passes that emitted nothing, over the whole step (all
  // chunks): they produce no module, so only this bounds their time.
  Rewriter(const Grammar& g, const RuleSet& rs, const ModelValues& m,
           const std::vector<std::vector<double>>& cdf, View in, int k, const ExpandOptions& o,
           std::atomic<uint64_t>& empty_passes, uint64_t base = 0)
      : g_(g), rs_(rs), m_(m), cdf_(cdf), in_(in), k_(static_cast<uint64_t>(k)), o_(o),
        max_(static_cast<size_t>(o.max_modules)), base_(base), empty_passes_(empty_passes) {}

  // Rewrites modules [b, e) of the view, whose parameters start at `pb`, into `out`. Module
  // i of the view is module base + i of the whole string (its random stream id).
  void chunk(size_t b, size_t e, size_t pb, Str& out) const;

  // Emits a successor (the axiom uses this with no matched module).
  void emit(const Successor& s, size_t b, size_t e, Env& env, Str& out) const;

 private:
  bool match_left(const Rule& r, size_t i, size_t pi, double* locals) const;
  bool match_right(const Rule& r, size_t i, size_t pi, double* locals) const;

  const Grammar& g_;
  const RuleSet& rs_;
  const ModelValues& m_;
  const std::vector<std::vector<double>>& cdf_;
  View in_;
  uint64_t k_;
  const ExpandOptions& o_;
  size_t max_;
  uint64_t base_;
  std::atomic<uint64_t>& empty_passes_;
};

bool Rewriter::match_left(const Rule& r, size_t i, size_t pi, double* locals) const {
  const char* sym = in_.sym;
  const uint8_t* ar = in_.ar;
  const auto& ignore = g_.ignore;
  ptrdiff_t j = static_cast<ptrdiff_t>(i) - 1;
  size_t pj = pi;  // parameter offset of module j + 1
  for (size_t p = r.left.size(); p-- > 0;) {
    const ContextItem& c = r.left[p];
    while (true) {
      if (j < 0) return false;
      char s = sym[j];
      if (s == ']') {  // skip a complete branch
        int depth = 1;
        pj -= ar[j--];
        while (j >= 0 && depth > 0) {
          if (sym[j] == ']') ++depth;
          else if (sym[j] == '[') --depth;
          pj -= ar[j--];
        }
        if (depth > 0) return false;
        continue;
      }
      if (s == '[' || ignore[static_cast<unsigned char>(s)]) {  // '[': step out to the parent
        pj -= ar[j--];
        continue;
      }
      break;
    }
    if (sym[j] != c.symbol || ar[j] != c.arity) return false;
    pj -= ar[j];
    for (uint8_t q = 0; q < c.arity; ++q) locals[c.first_local + q] = in_.par[pj + q];
    --j;
  }
  return true;
}

bool Rewriter::match_right(const Rule& r, size_t i, size_t pi, double* locals) const {
  const char* sym = in_.sym;
  const uint8_t* ar = in_.ar;
  const size_t n = in_.n;
  const auto& ignore = g_.ignore;
  size_t j = i + 1, pj = pi + ar[i];
  for (const ContextItem& c : r.right) {
    switch (c.kind) {
      case ContextItem::Kind::kPush:
        while (j < n && ignore[static_cast<unsigned char>(sym[j])]) pj += ar[j++];
        if (j >= n || sym[j] != '[') return false;
        pj += ar[j++];
        break;
      case ContextItem::Kind::kPop: {  // the rest of the current branch, then its ']'
        int depth = 0;
        while (j < n) {
          char s = sym[j];
          if (s == '[') ++depth;
          else if (s == ']' && depth-- == 0) break;
          pj += ar[j++];
        }
        if (j >= n) return false;
        pj += ar[j++];
        break;
      }
      case ContextItem::Kind::kModule:
        while (true) {
          if (j >= n) return false;
          char s = sym[j];
          if (ignore[static_cast<unsigned char>(s)]) {
            pj += ar[j++];
          } else if (s == '[') {  // skip a complete branch
            int depth = 0;
            do {
              if (sym[j] == '[') ++depth;
              else if (sym[j] == ']') --depth;
              pj += ar[j++];
            } while (j < n && depth > 0);
            if (depth > 0) return false;
          } else {
            break;
          }
        }
        if (sym[j] != c.symbol || ar[j] != c.arity) return false;
        for (uint8_t q = 0; q < c.arity; ++q) locals[c.first_local + q] = in_.par[pj + q];
        pj += ar[j++];
        break;
    }
  }
  return true;
}

void Rewriter::emit(const Successor& s, size_t b, size_t e, Env& env, Str& out) const {
  const Instr* code = g_.code.data();
  for (size_t k = b; k < e; ++k) {
    const SuccessorItem& it = s.items[k];
    if (it.kind == SuccessorItem::Kind::kModule) {
      *out.sym.room(1) = it.symbol;
      ++out.sym.size;
      *out.ar.room(1) = it.arity;
      ++out.ar.size;
      if (it.arity) {
        double* p = out.par.room(it.arity);
        for (uint32_t q = 0; q < it.arity; ++q) {
          const ParamValue& pv = s.params[it.first_param + q];
          if (pv.literal) {
            p[q] = pv.value;
          } else {
            double v = evaluate(code, pv.prog, env);
            if (!std::isfinite(v))
              throw EvalFault{"parameter " + std::to_string(q + 1) + " of successor module '" +
                              std::string(1, it.symbol) + "' is " +
                              (std::isnan(v) ? std::string("NaN") : format_double(v))};
            p[q] = v;
          }
        }
        out.par.size += it.arity;
      }
    } else if (it.kind == SuccessorItem::Kind::kRepeat) {
      double c = evaluate(code, it.count, env);
      if (!(c >= 0) || c != std::floor(c))
        throw EvalFault{"@repeat count " + format_double(c) + " is not a non-negative integer"};
      if (c > kMaxRepeat) throw EvalFault{"@repeat count " + format_double(c) + " is too large"};
      auto count = static_cast<uint64_t>(c);
      for (uint64_t r = 0; r < count; ++r) {
        env.locals[it.var] = static_cast<double>(r);
        const size_t before = out.size();
        emit(s, k + 1, it.end, env, out);
        if (out.size() > max_) throw LimitHit{};
        if (out.size() == before &&
            empty_passes_.fetch_add(1, std::memory_order_relaxed) >= max_)
          throw LimitHit{true};
      }
      k = it.end;
    }
  }
}

void Rewriter::chunk(size_t b, size_t e, size_t pb, Str& out) const {
  const char* sym = in_.sym;
  const uint8_t* ar = in_.ar;
  const double* par = in_.par;
  const Instr* code = g_.code.data();
  std::vector<double> locals_buf(std::max<size_t>(rs_.max_locals, 1));
  double* locals = locals_buf.data();
  Env env;
  env.locals = locals;
  env.model = m_.model.data();
  env.slot_keys = m_.slot_keys.data();
  env.use_ranges = g_.use_ranges.data();
  env.slot_ranges = g_.slot_ranges.data();
  RandomStream stream(0);
  size_t i = b, pi = pb;
  const Rule* current = nullptr;
  try {
    for (; i < e; pi += ar[i], ++i) {
      const char s = sym[i];
      const uint8_t a = ar[i];
      auto [gb, ge] = rs_.by_symbol[static_cast<unsigned char>(s)];
      bool have_stream = false;
      bool done = false;
      for (uint32_t go = gb; go < ge; ++go) {
        const uint32_t gi = rs_.group_order[go];
        const RuleGroup& grp = rs_.groups[gi];
        const Rule& r0 = rs_.rules[grp.rules[0]];
        if (r0.arity != a) continue;
        current = &r0;
        for (uint8_t q = 0; q < a; ++q) locals[q] = par[pi + q];
        if (grp.context) {
          if (!r0.left.empty() && !match_left(r0, i, pi, locals)) continue;
          if (!r0.right.empty() && !match_right(r0, i, pi, locals)) continue;
        }
        if (grp.random && !have_stream) {
          stream = RandomStream(m_.stream_root, {o_.model_id, k_, base_ + i});
          env.stream = &stream;
          have_stream = true;
        }
        if (r0.has_condition) {
          double c = evaluate(code, r0.condition, env);
          if (std::isnan(c)) throw EvalFault{"the condition is NaN"};
          if (c == 0) continue;
        }
        const Rule* r = &r0;
        if (grp.stochastic) {
          const std::vector<double>& cdf = cdf_[gi];
          double u = stream.next_double() * cdf.back();
          size_t pick = 0;
          while (pick + 1 < cdf.size() && !(u < cdf[pick])) ++pick;
          r = &rs_.rules[grp.rules[pick]];
          current = r;
        }
        const Successor& su = r->successor;
        if (su.is_template) {
          size_t m = su.t_symbols.size(), np = su.t_params.size();
          if (m) {  // an empty successor (A -> ) erases the module; memcpy wants non-null
            std::memcpy(out.sym.room(m), su.t_symbols.data(), m);
            out.sym.size += m;
            std::memcpy(out.ar.room(m), su.t_arities.data(), m);
            out.ar.size += m;
          }
          if (np) {
            std::memcpy(out.par.room(np), su.t_params.data(), np * sizeof(double));
            out.par.size += np;
          }
        } else {
          emit(su, 0, su.items.size(), env, out);
        }
        done = true;
        break;
      }
      if (!done) {  // no rule: the module is copied
        *out.sym.room(1) = s;
        ++out.sym.size;
        *out.ar.room(1) = a;
        ++out.ar.size;
        if (a) {
          std::memcpy(out.par.room(a), par + pi, a * sizeof(double));
          out.par.size += a;
        }
      }
      if (out.size() > max_) throw LimitHit{};
    }
  } catch (const EvalFault& f) {
    std::string where = k_ == 0 ? std::string("in the axiom")
                                : "while rewriting module " + std::to_string(base_ + i) + " " +
                                      module_text(in_, i, pi) + " in iteration " +
                                      std::to_string(k_);
    throw InputError(current ? current->loc : SourceLoc{g_.file, 0, 0},
                     "rule \"" + (current ? current->text : std::string()) + "\": " + f.message +
                         " " + where);
  }
}

Env model_env(const Grammar& g, const ModelValues& m) {
  Env env;
  env.model = m.model.data();
  env.slot_keys = m.slot_keys.data();
  env.use_ranges = g.use_ranges.data();
  env.slot_ranges = g.slot_ranges.data();
  return env;
}

void cumulative(const Grammar& g, const RuleSet& rs, const ModelValues& m, uint64_t model_id,
                std::vector<std::vector<double>>& out) {
  out.assign(rs.groups.size(), {});
  Env env = model_env(g, m);
  for (size_t gi = 0; gi < rs.groups.size(); ++gi) {
    const RuleGroup& grp = rs.groups[gi];
    if (!grp.stochastic) continue;
    double sum = 0;
    std::string list;
    for (uint32_t ri : grp.rules) {
      double p = evaluate(g.code.data(), rs.rules[ri].probability, env);
      if (!(p >= 0 && p <= 1))
        throw InputError(rs.rules[ri].loc, "probability " + format_double(p) +
                                               " is outside [0, 1] for model " +
                                               std::to_string(model_id));
      sum += p;
      list += (list.empty() ? "" : " + ") + format_double(p);
      out[gi].push_back(sum);
    }
    if (std::fabs(sum - 1.0) > 1e-9)
      throw InputError(rs.rules[grp.rules[0]].loc,
                       "the probabilities of these alternatives sum to " + format_double(sum) +
                           " (" + list + ") for model " + std::to_string(model_id) +
                           ", not 1");
  }
}

// A string between iterations: a sequence of pieces (the chunk outputs of the previous
// step, in order). Keeping the pieces instead of concatenating them saves a copy per
// iteration; their memory is recycled two steps later (see Arena).
struct Pieces {
  std::vector<Str> p;
  size_t count = 0;
  std::unique_ptr<Arena> arena = std::make_unique<Arena>();  // every piece's buffers
  // Modules and parameters written per input module by the step that made this string: the
  // next step sizes its chunk buffers from them (speed only; a buffer that is short grows).
  double modules_per_input = 2, params_per_input = 2;

  std::pair<size_t, size_t> counts() const {
    size_t n = 0, np = 0;
    for (size_t c = 0; c < count; ++c) n += p[c].sym.size, np += p[c].par.size;
    return {n, np};
  }
};

// The whole string, contiguous, for rule sets with context (which read across pieces).
struct Joined {
  Arena arena;
  Str s;
};

// Concatenates pieces, in order and in parallel, into raw destination arrays. When these
// are fresh memory, this is where their pages are first touched: in parallel too.
void copy_pieces(const Pieces& in, char* sym, uint8_t* ar, double* par) {
  std::vector<size_t> mo(in.count + 1, 0), po(in.count + 1, 0);
  for (size_t c = 0; c < in.count; ++c) {
    mo[c + 1] = mo[c] + in.p[c].sym.size;
    po[c + 1] = po[c] + in.p[c].par.size;
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, in.count, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      const Str& p = in.p[c];
      if (p.sym.size) {
        std::memcpy(sym + mo[c], p.sym.data, p.sym.size);
        std::memcpy(ar + mo[c], p.ar.data, p.ar.size);
      }
      if (p.par.size) std::memcpy(par + po[c], p.par.data, p.par.size * sizeof(double));
    }
  }, tbb::simple_partitioner());
}

void join_into(const Pieces& in, Joined& out) {
  auto [n, np] = in.counts();
  out.arena.recycle();
  out.s.reset(out.arena, n, np);
  copy_pieces(in, out.s.sym.data, out.s.ar.data, out.s.par.data);
  out.s.sym.size = out.s.ar.size = n;
  out.s.par.size = np;
}

ModuleString join_into_module_string(const Pieces& in) {
  auto [n, np] = in.counts();
  ModuleString out;
  // No zeroing here (ModuleArrayAllocator): the parallel copy writes every element.
  out.mutable_symbols().resize(n);
  out.mutable_arities().resize(n);
  out.mutable_params().resize(np);
  copy_pieces(in, out.mutable_symbols().data(), out.mutable_arities().data(),
              out.mutable_params().data());
  return out;
}

bool context_sensitive(const RuleSet& rs) {
  for (const RuleGroup& g : rs.groups)
    if (g.context) return true;
  return false;
}

// One derivation step from `in` into `out` (whose arena is recycled). `joined` is scratch
// for rule sets with context, which read the whole string contiguously.
void step(const Grammar& g, const RuleSet& rs, const ModelValues& m,
          const std::vector<std::vector<double>>& cdf, Pieces& in, int k, const ExpandOptions& o,
          Pieces& out, Joined& joined) {
  const size_t grain = std::max<size_t>(o.grain, 1);
  std::vector<View> views;
  if (context_sensitive(rs) && in.count > 1) {
    join_into(in, joined);
    views.push_back(view_of(joined.s));
  } else {
    for (size_t c = 0; c < in.count; ++c) views.push_back(view_of(in.p[c]));
  }

  // Work items: each piece cut into runs of at most `grain` modules. The partition depends
  // only on the string and the grain, never on the thread count.
  struct Item {
    size_t view, b, e, pb = 0;
    uint64_t base;
  };
  std::vector<Item> items;
  uint64_t base = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    for (size_t b = 0; b < views[v].n; b += grain)
      items.push_back({v, b, std::min(views[v].n, b + grain), 0, base + b});
    base += views[v].n;
  }
  if (items.empty()) items.push_back({0, 0, 0, 0, 0});
  const size_t nitems = items.size();
  // Parameter offset of each item's first module (items of one view are consecutive). A
  // string without parameters (a plain bracketed tree) needs no pass over its arities.
  bool any_params = false;
  for (const View& v : views) any_params |= v.np > 0;
  if (any_params) tbb::parallel_for(tbb::blocked_range<size_t>(0, nitems, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      size_t s = 0;
      const View& v = views[items[c].view];
      for (size_t i = items[c].b; i < items[c].e; ++i) s += v.ar[i];
      items[c].pb = s;  // the run's own count, turned into offsets below
    }
  }, tbb::simple_partitioner());
  for (size_t c = 0, acc = 0; c < nitems; ++c) {
    if (c > 0 && items[c].view != items[c - 1].view) acc = 0;
    size_t own = items[c].pb;
    items[c].pb = acc;
    acc += own;
  }

  // Room for each output as much as the previous step wrote per input module, plus 1/8:
  // few buffers grow (a copy, and the old buffer is wasted until the arena is recycled),
  // and little memory is reserved and not written. Capped, because a ratio measured on a
  // tiny string (an axiom that explodes) says little; beyond the cap buffers double.
  auto room_for = [](double per_input, size_t modules) {
    constexpr double kMaxRoom = 1 << 20;  // elements
    if (!(per_input > 0)) return size_t{0};
    double room = std::min(per_input * 1.125 * static_cast<double>(modules), kMaxRoom);
    return static_cast<size_t>(room) + 64;
  };
  out.arena->recycle();
  if (out.p.size() < nitems) out.p.resize(nitems);
  out.count = nitems;

  std::vector<std::exception_ptr> errors(nitems);
  std::atomic<size_t> first_error{SIZE_MAX};
  std::atomic<size_t> produced{0};
  std::atomic<uint64_t> empty_passes{0};
  const auto max = static_cast<size_t>(o.max_modules);
  // An item is skipped only when an item before it has failed, so the item reported (the
  // first failing one) is the same for any thread count. (Only when one iteration both
  // exceeds the limit across items and has a faulty module may either be reported.)
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nitems, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      if (c > first_error.load(std::memory_order_relaxed)) continue;
      const Item& it = items[c];
      Str& dst = out.p[c];
      try {
        dst.reset(*out.arena, room_for(in.modules_per_input, it.e - it.b),
                  room_for(in.params_per_input, it.e - it.b));
        Rewriter rw(g, rs, m, cdf, views[it.view], k, o, empty_passes, it.base - it.b);
        rw.chunk(it.b, it.e, it.pb, dst);
        if (produced.fetch_add(dst.size(), std::memory_order_relaxed) + dst.size() > max)
          throw LimitHit{};
      } catch (...) {
        errors[c] = std::current_exception();
        size_t cur = first_error.load();
        while (c < cur && !first_error.compare_exchange_weak(cur, c)) {
        }
      }
    }
  }, tbb::simple_partitioner());
  for (size_t c = 0; c < nitems; ++c) {
    if (!errors[c]) continue;
    try {
      std::rethrow_exception(errors[c]);
    } catch (const LimitHit& hit) {
      limit_error(k, o.iterations, o.max_modules, hit.empty_repeats);
    }
  }
  if (const uint64_t n_in = base) {  // all the input modules
    auto [n_out, np_out] = out.counts();
    out.modules_per_input = static_cast<double>(n_out) / static_cast<double>(n_in);
    out.params_per_input = static_cast<double>(np_out) / static_cast<double>(n_in);
  }
}

ModuleString to_module_string(const Str& s) {
  ModuleString out;
  auto& sym = out.mutable_symbols();
  auto& ar = out.mutable_arities();
  auto& par = out.mutable_params();
  sym.assign(s.sym.data, s.sym.data + s.sym.size);
  ar.assign(s.ar.data, s.ar.data + s.ar.size);
  par.assign(s.par.data, s.par.data + s.par.size);
  return out;
}

void axiom_into(const Grammar& g, const ModelValues& m, const ExpandOptions& o, Arena& arena,
                Str& out) {
  View none{nullptr, nullptr, nullptr, 0, 0};
  std::vector<std::vector<double>> no_cdf;
  std::atomic<uint64_t> empty_passes{0};
  Rewriter rw(g, g.rules, m, no_cdf, none, 0, o, empty_passes);
  std::vector<double> locals(std::max<uint32_t>(g.axiom_locals, 1));
  Env env = model_env(g, m);
  env.locals = locals.data();
  RandomStream stream(m.stream_root, {o.model_id, 0, 0});
  env.stream = &stream;
  out.reset(arena, 0, 0);
  try {
    rw.emit(g.axiom, 0, g.axiom.items.size(), env, out);
  } catch (const EvalFault& f) {
    throw InputError(g.axiom_loc, "axiom: " + f.message);
  } catch (const LimitHit& hit) {
    limit_error(0, o.iterations, o.max_modules, hit.empty_repeats);
  }
  if (out.size() > static_cast<size_t>(o.max_modules)) limit_error(0, o.iterations, o.max_modules);
}

void check_options(const ExpandOptions& o) {
  if (o.iterations < 0) throw InputError(SourceLoc{}, "iterations must be >= 0");
  if (o.max_modules < 1) throw InputError(SourceLoc{}, "max_modules must be >= 1");
  if (o.max_iterations < 0 || o.max_iterations > kMaxMaxIterations)
    throw InputError(SourceLoc{}, "max_iterations must be in [0, " +
                                      std::to_string(kMaxMaxIterations) + "]");
  check_iteration_limit(o.iterations, o.max_iterations);
}

}  // namespace

uint64_t stream_root(uint64_t seed, std::string_view species) {
  return derive_key(derive_key(seed, std::string_view("lsystem")), species);
}

void check_iteration_limit(int iterations, int max_iterations) {
  if (iterations > max_iterations)
    throw LimitError(std::to_string(iterations) + " iterations is more than the limit of " +
                     std::to_string(max_iterations) +
                     "; raise it with --max-iterations (or use fewer iterations)");
}

ModelValues draw_model(const Grammar& g, uint64_t seed, uint64_t model_id) {
  ModelValues m;
  m.stream_root = stream_root(seed, g.species);
  for (uint32_t ci : g.model_constants) {
    const Constant& c = g.constants[ci];
    m.model.push_back(
        c.range.draw(RandomStream(m.stream_root, {model_id, kModelTag, c.name_hash}).at(0)));
  }
  for (uint32_t ci : g.slot_constants)
    m.slot_keys.push_back(
        derive_key(m.stream_root, {model_id, kSlotTag, g.constants[ci].name_hash}));
  cumulative(g, g.rules, m, model_id, m.cdf);
  cumulative(g, g.final_rules, m, model_id, m.final_cdf);
  return m;
}

double slot_constant(const Grammar& g, const ModelValues& m, const std::string& name, uint64_t slot) {
  for (const Constant& c : g.constants)
    if (c.name == name && c.kind == ConstantKind::kSlot)
      return c.range.draw(RandomStream(m.slot_keys[c.index]).at(slot));
  throw InputError(SourceLoc{g.file, 0, 0}, "no per-slot constant '" + name + "'");
}

double model_constant(const Grammar& g, const ModelValues& m, const std::string& name) {
  for (const Constant& c : g.constants)
    if (c.name == name && c.kind == ConstantKind::kModel) return m.model[c.index];
  throw InputError(SourceLoc{g.file, 0, 0}, "no per-model constant '" + name + "'");
}

ModuleString evaluate_axiom(const Grammar& g, const ExpandOptions& o) {
  check_options(o);
  ModelValues m = draw_model(g, o.seed, o.model_id);
  Arena arena;
  Str s;
  axiom_into(g, m, o, arena, s);
  return to_module_string(s);
}

ModuleString rewrite(const Grammar& g, const RuleSet& rules, const ModelValues& m,
                     const ModuleString& in, int k, const ExpandOptions& o) {
  check_options(o);
  Pieces a, b;
  a.p.resize(1);
  a.count = 1;
  Str& s = a.p[0];
  s.reset(*a.arena, in.size(), in.param_count());
  if (in.size()) {  // an empty axiom has no data pointer
    std::memcpy(s.sym.room(in.size()), in.symbols().data(), in.size());
    std::memcpy(s.ar.room(in.size()), in.arities().data(), in.size());
  }
  if (in.param_count())
    std::memcpy(s.par.room(in.param_count()), in.params().data(), in.param_count() * sizeof(double));
  s.sym.size = s.ar.size = in.size();
  s.par.size = in.param_count();
  Joined joined;
  const auto& cdf = &rules == &g.final_rules ? m.final_cdf : m.cdf;
  step(g, rules, m, cdf, a, k, o, b, joined);
  return join_into_module_string(b);
}

ModuleString expand(const Grammar& g, const ExpandOptions& o) {
  check_options(o);
  ModelValues m = draw_model(g, o.seed, o.model_id);
  Pieces cur, next;
  Joined joined;
  cur.p.resize(1);
  cur.count = 1;
  axiom_into(g, m, o, *cur.arena, cur.p[0]);
  for (int k = 1; k <= o.iterations; ++k) {
    if (!g.rules.empty()) {
      step(g, g.rules, m, m.cdf, cur, k, o, next, joined);
      std::swap(cur, next);
    }
    if (o.on_iteration) {
      auto [n, np] = cur.counts();
      o.on_iteration(k, n, np);
    }
  }
  if (o.apply_final && !g.final_rules.empty()) {
    step(g, g.final_rules, m, m.final_cdf, cur, o.iterations + 1, o, next, joined);
    std::swap(cur, next);
    if (o.on_iteration) {
      auto [n, np] = cur.counts();
      o.on_iteration(o.iterations + 1, n, np);
    }
  }
  return join_into_module_string(cur);
}

}  // namespace sylva::lsystem
