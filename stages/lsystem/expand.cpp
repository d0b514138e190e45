#include "stages/lsystem/expand.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <type_traits>

#include <sys/mman.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "pipeline/core/text.h"

namespace sylva::lsystem {

namespace {

constexpr uint64_t kModelTag = ~uint64_t{0};
constexpr uint64_t kSlotTag = ~uint64_t{0} - 1;
constexpr double kMaxRepeat = 1e9;

struct FreeDeleter {
  void operator()(void* p) const { std::free(p); }
};

// A growable array of a trivially copyable T without value-initialisation (the rewriter
// writes every element). Large buffers are 2 MiB-aligned and advised for transparent huge
// pages: the strings are written once each, so first-touch page faults are a large part of
// the cost otherwise.
template <class T>
struct Buf {
  static_assert(std::is_trivially_copyable_v<T>);
  std::unique_ptr<T[], FreeDeleter> data;
  size_t size = 0, cap = 0;

  T* room(size_t k) {
    if (size + k > cap) grow(size + k);
    return data.get() + size;
  }
  void grow(size_t need) {
    constexpr size_t kHuge = size_t{2} << 20;
    size_t nc = std::max(need, 2 * cap + 4096);
    size_t bytes = nc * sizeof(T);
    void* p = nullptr;
    if (bytes >= 2 * kHuge) {
      bytes = (bytes + kHuge - 1) / kHuge * kHuge;
      nc = bytes / sizeof(T);
      p = std::aligned_alloc(kHuge, bytes);
#ifdef MADV_HUGEPAGE
      if (p) ::madvise(p, bytes, MADV_HUGEPAGE);
#endif
    } else {
      p = std::malloc(bytes);
    }
    if (!p) throw std::bad_alloc();
    if (size) std::memcpy(p, data.get(), size * sizeof(T));
    data.reset(static_cast<T*>(p));
    cap = nc;
  }
};

// A module string under construction (or an intermediate one).
struct Str {
  Buf<char> sym;
  Buf<uint8_t> ar;
  Buf<double> par;
  void clear() { sym.size = ar.size = par.size = 0; }
  // Empties and makes room for `modules` modules and `params` parameters without copying.
  void reset(size_t modules, size_t params) {
    clear();
    if (sym.cap < modules) sym.grow(modules);
    if (ar.cap < modules) ar.grow(modules);
    if (par.cap < params) par.grow(params);
  }
  size_t size() const { return sym.size; }
};

struct View {
  const char* sym;
  const uint8_t* ar;
  const double* par;
  size_t n;
};

View view_of(const Str& s) { return {s.sym.data.get(), s.ar.data.get(), s.par.data.get(), s.sym.size}; }

struct LimitHit {};  // thrown inside a chunk; turned into a LimitError with the iteration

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

[[noreturn]] void limit_error(int k, int n, int64_t max) {
  std::string when = k == 0 ? "the axiom" : k > n ? "the final rules" :
                     "iteration " + std::to_string(k) + " of " + std::to_string(n);
  throw LimitError(when + " would produce more than " + std::to_string(max) +
                   " modules, the limit; raise it with --max-modules (recipe key "
                   "lsystem.max_modules) or use fewer iterations");
}

// Rewrites modules of one input string; one per iteration, shared by all chunks.
class Rewriter {
 public:
  Rewriter(const Grammar& g, const RuleSet& rs, const ModelValues& m,
           const std::vector<std::vector<double>>& cdf, View in, int k, const ExpandOptions& o,
           uint64_t base = 0)
      : g_(g), rs_(rs), m_(m), cdf_(cdf), in_(in), k_(static_cast<uint64_t>(k)), o_(o),
        max_(static_cast<size_t>(o.max_modules)), base_(base) {}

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
        emit(s, k + 1, it.end, env, out);
        if (out.size() > max_) throw LimitHit{};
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
          stream = RandomStream(o_.seed, {o_.model_id, k_, base_ + i});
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
// iteration, and their buffers are recycled two steps later.
struct Pieces {
  std::vector<Str> p;
  size_t count = 0;
};

// Concatenates pieces, in order and in parallel, into raw destination arrays.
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
        std::memcpy(sym + mo[c], p.sym.data.get(), p.sym.size);
        std::memcpy(ar + mo[c], p.ar.data.get(), p.ar.size);
      }
      if (p.par.size) std::memcpy(par + po[c], p.par.data.get(), p.par.size * sizeof(double));
    }
  }, tbb::simple_partitioner());
}

void join_into(const Pieces& in, Str& out) {
  size_t n = 0, np = 0;
  for (size_t c = 0; c < in.count; ++c) n += in.p[c].sym.size, np += in.p[c].par.size;
  out.clear();
  out.sym.room(n);
  out.ar.room(n);
  out.par.room(np);
  copy_pieces(in, out.sym.data.get(), out.ar.data.get(), out.par.data.get());
  out.sym.size = out.ar.size = n;
  out.par.size = np;
}

ModuleString join_into_module_string(const Pieces& in) {
  size_t n = 0, np = 0;
  for (size_t c = 0; c < in.count; ++c) n += in.p[c].sym.size, np += in.p[c].par.size;
  ModuleString out;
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

// One derivation step from `in` into `out` (whose buffers are reused). `joined` is scratch
// for rule sets with context, which read the whole string contiguously.
void step(const Grammar& g, const RuleSet& rs, const ModelValues& m,
          const std::vector<std::vector<double>>& cdf, Pieces& in, int k, const ExpandOptions& o,
          Pieces& out, Str& joined) {
  const size_t grain = std::max<size_t>(o.grain, 1);
  std::vector<View> views;
  if (context_sensitive(rs) && in.count > 1) {
    join_into(in, joined);
    views.push_back(view_of(joined));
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
  // Parameter offset of each item's first module (items of one view are consecutive).
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nitems, 1), [&](const tbb::blocked_range<size_t>& r) {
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

  // Room for each output as large as the largest buffer seen, so that buffers rarely grow
  // (and copy) while rewriting.
  size_t hint_m = 0, hint_p = 0;
  for (const Str& p : out.p) {
    hint_m = std::max(hint_m, p.sym.cap);
    hint_p = std::max(hint_p, p.par.cap);
  }
  for (const Str& p : in.p) {
    hint_m = std::max(hint_m, p.sym.cap);
    hint_p = std::max(hint_p, p.par.cap);
  }
  if (out.p.size() < nitems) out.p.resize(nitems);
  out.count = nitems;

  std::vector<std::exception_ptr> errors(nitems);
  std::atomic<size_t> first_error{SIZE_MAX};
  std::atomic<size_t> produced{0};
  const auto max = static_cast<size_t>(o.max_modules);
  // An item is skipped only when an item before it has failed, so the item reported (the
  // first failing one) is the same for any thread count. (Only when one iteration both
  // exceeds the limit across items and has a faulty module may either be reported.)
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nitems, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      if (c > first_error.load(std::memory_order_relaxed)) continue;
      Str& dst = out.p[c];
      dst.reset(hint_m, hint_p);
      try {
        const Item& it = items[c];
        Rewriter rw(g, rs, m, cdf, views[it.view], k, o, it.base - it.b);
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
    } catch (const LimitHit&) {
      limit_error(k, o.iterations, o.max_modules);
    }
  }
}

ModuleString to_module_string(const Str& s) {
  ModuleString out;
  auto& sym = out.mutable_symbols();
  auto& ar = out.mutable_arities();
  auto& par = out.mutable_params();
  sym.assign(s.sym.data.get(), s.sym.data.get() + s.sym.size);
  ar.assign(s.ar.data.get(), s.ar.data.get() + s.ar.size);
  par.assign(s.par.data.get(), s.par.data.get() + s.par.size);
  return out;
}

void axiom_into(const Grammar& g, const ModelValues& m, const ExpandOptions& o, Str& out) {
  View none{nullptr, nullptr, nullptr, 0};
  std::vector<std::vector<double>> no_cdf;
  Rewriter rw(g, g.rules, m, no_cdf, none, 0, o);
  std::vector<double> locals(std::max<uint32_t>(g.axiom_locals, 1));
  Env env = model_env(g, m);
  env.locals = locals.data();
  RandomStream stream(o.seed, {o.model_id, 0, 0});
  env.stream = &stream;
  out.clear();
  try {
    rw.emit(g.axiom, 0, g.axiom.items.size(), env, out);
  } catch (const EvalFault& f) {
    throw InputError(g.axiom_loc, "axiom: " + f.message);
  } catch (const LimitHit&) {
    limit_error(0, o.iterations, o.max_modules);
  }
  if (out.size() > static_cast<size_t>(o.max_modules)) limit_error(0, o.iterations, o.max_modules);
}

void check_options(const ExpandOptions& o) {
  if (o.iterations < 0) throw InputError(SourceLoc{}, "iterations must be >= 0");
  if (o.max_modules < 1) throw InputError(SourceLoc{}, "max_modules must be >= 1");
}

}  // namespace

ModelValues draw_model(const Grammar& g, uint64_t seed, uint64_t model_id) {
  ModelValues m;
  for (uint32_t ci : g.model_constants) {
    const Constant& c = g.constants[ci];
    m.model.push_back(c.range.draw(RandomStream(seed, {model_id, kModelTag, c.name_hash}).at(0)));
  }
  for (uint32_t ci : g.slot_constants)
    m.slot_keys.push_back(derive_key(seed, {model_id, kSlotTag, g.constants[ci].name_hash}));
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
  Str s;
  axiom_into(g, m, o, s);
  return to_module_string(s);
}

ModuleString rewrite(const Grammar& g, const RuleSet& rules, const ModelValues& m,
                     const ModuleString& in, int k, const ExpandOptions& o) {
  check_options(o);
  Pieces a, b;
  a.p.resize(1);
  a.count = 1;
  Str& s = a.p[0];
  if (in.size()) {  // an empty axiom has no data pointer
    std::memcpy(s.sym.room(in.size()), in.symbols().data(), in.size());
    std::memcpy(s.ar.room(in.size()), in.arities().data(), in.size());
  }
  if (in.param_count())
    std::memcpy(s.par.room(in.param_count()), in.params().data(), in.param_count() * sizeof(double));
  s.sym.size = s.ar.size = in.size();
  s.par.size = in.param_count();
  Str joined;
  const auto& cdf = &rules == &g.final_rules ? m.final_cdf : m.cdf;
  step(g, rules, m, cdf, a, k, o, b, joined);
  return join_into_module_string(b);
}

ModuleString expand(const Grammar& g, const ExpandOptions& o) {
  check_options(o);
  ModelValues m = draw_model(g, o.seed, o.model_id);
  Pieces cur, next;
  Str joined;
  cur.p.resize(1);
  cur.count = 1;
  axiom_into(g, m, o, cur.p[0]);
  auto counts = [](const Pieces& p) {
    size_t n = 0, np = 0;
    for (size_t c = 0; c < p.count; ++c) n += p.p[c].size(), np += p.p[c].par.size;
    return std::pair{n, np};
  };
  for (int k = 1; k <= o.iterations; ++k) {
    if (!g.rules.empty()) {
      step(g, g.rules, m, m.cdf, cur, k, o, next, joined);
      std::swap(cur, next);
    }
    if (o.on_iteration) {
      auto [n, np] = counts(cur);
      o.on_iteration(k, n, np);
    }
  }
  if (o.apply_final && !g.final_rules.empty()) {
    step(g, g.final_rules, m, m.final_cdf, cur, o.iterations + 1, o, next, joined);
    std::swap(cur, next);
    if (o.on_iteration) {
      auto [n, np] = counts(cur);
      o.on_iteration(o.iterations + 1, n, np);
    }
  }
  return join_into_module_string(cur);
}

}  // namespace sylva::lsystem
