#include "stages/mesh/turtle.h"

#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"

namespace sylva::mesh {

size_t Skeleton::segment_count() const {
  size_t n = 0;
  for (const auto& r : rings) n += r.prev >= 0;
  return n;
}

size_t Skeleton::closed_count() const {
  size_t n = 0;
  for (const auto& r : rings) n += r.prev >= 0 && r.radius == 0;
  return n;
}

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Right-handed rotation of v about the unit axis k by angle a (Rodrigues).
glm::dvec3 rotate(const glm::dvec3& v, const glm::dvec3& k, double a) {
  double c = std::cos(a), s = std::sin(a);
  return v * c + glm::cross(k, v) * s + k * (glm::dot(k, v) * (1 - c));
}

struct TurtleState {
  glm::dvec3 pos{0};
  glm::dvec3 heading{0, 1, 0};
  glm::dvec3 up{0, 0, 1};
  glm::dvec3 ring_a{0, 0, 1};  // cross-section axes: rotate with yaw/pitch/tropism, not roll
  glm::dvec3 ring_b{1, 0, 0};
  double radius = 0.5;
  glm::dvec3 tropism{0, -1, 0};
  double elasticity = 0;
  bool tropism_on = false;
  int32_t last_ring = -1;  // open strip's last ring; -1 = no open strip
  uint32_t depth = 0;

  glm::dvec3 right() const { return glm::cross(up, heading); }

  // Keeps the frame orthonormal against drift over millions of rotations.
  void orthonormalise() {
    heading = glm::normalize(heading);
    up = glm::normalize(up - heading * glm::dot(up, heading));
    ring_a = glm::normalize(ring_a - heading * glm::dot(ring_a, heading));
    ring_b = glm::cross(heading, ring_a);
  }
  // Rotation of the whole turtle (heading, up and cross-section) about axis k.
  void turn(const glm::dvec3& k, double a) {
    heading = rotate(heading, k, a);
    up = rotate(up, k, a);
    ring_a = rotate(ring_a, k, a);
    ring_b = rotate(ring_b, k, a);
    orthonormalise();
  }
  // Tropism (ABOP §2.2): rotate towards T by α = e·|H × T| about H × T.
  void apply_tropism() {
    if (!tropism_on || elasticity == 0) return;
    glm::dvec3 k = glm::cross(heading, tropism);
    double len = glm::length(k);
    if (!(len > 1e-12)) return;  // parallel or anti-parallel: no defined bending plane
    turn(k / len, elasticity * len);
  }
};

class Interpreter {
 public:
  Interpreter(const ModuleString& s, const TurtleOptions& o) : s_(s), o_(o) {
    st_.radius = o.initial_radius;
  }

  Skeleton run() {
    auto symbols = s_.symbols();
    auto arities = s_.arities();
    auto all = s_.params();
    size_t offset = 0;
    for (size_t i = 0; i < symbols.size(); ++i) {
      std::span<const double> p = all.subspan(offset, arities[i]);
      offset += arities[i];
      index_ = i;
      symbol_ = symbols[i];
      step(symbols[i], p);
    }
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(SourceLoc{o_.source, 0, 0},
                     "module " + std::to_string(index_) + " '" + std::string(1, symbol_) +
                         "': " + what);
  }
  void expect_arity(std::span<const double> p, size_t a, size_t b, const char* forms) const {
    if (p.size() != a && p.size() != b)
      fail(std::string("expected ") + forms + ", found " + std::to_string(p.size()) +
           " parameter(s)");
    for (double x : p)
      if (!std::isfinite(x)) fail("parameter is not a finite number");
  }

  void step(char c, std::span<const double> p) {
    switch (c) {
      case 'F': {
        expect_arity(p, 1, 5, "F(d) or F(d, n_l, m_i, a_r, a_l)");
        if (p.size() == 5) {
          int64_t n = static_cast<int64_t>(std::floor(p[1]));
          if (n > 0) check_model(p[2]);
          draw(p[0], n, static_cast<uint32_t>(p[2]), p[3], p[4]);
        } else {
          draw(p[0], 0, 0, 0, 0);
        }
        break;
      }
      case 'f':
        expect_arity(p, 1, 1, "f(d)");
        st_.pos += st_.heading * p[0];
        st_.apply_tropism();
        st_.last_ring = -1;  // the branch is interrupted
        break;
      case 'T':
        expect_arity(p, 1, 4, "T(v1, v2, v3, e) or T(0)");
        if (p.size() == 1) {
          if (p[0] != 0) fail("T with one parameter must be T(0) (tropism off)");
          st_.tropism_on = false;
        } else {
          st_.tropism = glm::dvec3(p[0], p[1], p[2]);
          st_.elasticity = p[3];
          st_.tropism_on = true;
        }
        break;
      case '+': expect_arity(p, 1, 1, "+(angle)"); yaw(p[0] * kDeg); break;
      case '-': expect_arity(p, 1, 1, "-(angle)"); yaw(-p[0] * kDeg); break;
      case '&': expect_arity(p, 1, 1, "&(angle)"); pitch(p[0] * kDeg); break;
      case '^': expect_arity(p, 1, 1, "^(angle)"); pitch(-p[0] * kDeg); break;
      case '/': expect_arity(p, 1, 1, "/(angle)"); roll(p[0] * kDeg); break;
      case '\\': expect_arity(p, 1, 1, "\\(angle)"); roll(-p[0] * kDeg); break;
      case '|':
        expect_arity(p, 0, 0, "| without parameters");
        yaw(std::numbers::pi);
        break;
      case '$': {
        expect_arity(p, 0, 0, "$ without parameters");
        reset_heading();
        break;
      }
      case '!':
        expect_arity(p, 1, 1, "!(radius)");
        if (p[0] < o_.min_radius) {
          st_.radius = o_.min_radius;
          ++out_.clamped_radii;
        } else {
          st_.radius = p[0];
        }
        break;
      case '%':
        expect_arity(p, 0, 0, "% without parameters");
        close();
        break;
      case '~':
        expect_arity(p, 1, 1, "~(m_i)");
        check_model(p[0]);
        out_.instances.push_back(SubModelInstance{st_.pos, st_.heading, st_.up,
                                                  static_cast<uint32_t>(p[0]), 1, 1});
        break;
      case '[':
        stack_.push_back(st_);
        st_.last_ring = -1;  // a child branch starts its own strip at its first F
        ++st_.depth;
        break;
      case ']':
        if (stack_.empty()) fail("']' without a matching '['");
        st_ = stack_.back();
        stack_.pop_back();
        break;
      default:
        break;  // not a turtle symbol (A, B, ...): skipped
    }
  }

  void check_model(double m) const {
    if (m < 0 || m != std::floor(m) || m >= o_.sub_model_count)
      fail("sub-model index " + std::to_string(m) + " does not exist (the species defines " +
           std::to_string(o_.sub_model_count) + " sub-model(s))");
  }

  void yaw(double a) { st_.turn(st_.up, a); }
  void pitch(double a) { st_.turn(st_.right(), a); }
  // Roll turns only the turtle's up vector: the cross-section keeps its orientation so
  // that a tube never twists between two rings.
  void roll(double a) {
    st_.up = rotate(st_.up, st_.heading, a);
    st_.orthonormalise();
  }
  // The paper's `$`: heading back to world up (0, 1, 0) by the shortest rotation.
  void reset_heading() {
    const glm::dvec3 y(0, 1, 0);
    glm::dvec3 k = glm::cross(st_.heading, y);
    double s = glm::length(k), c = glm::dot(st_.heading, y);
    if (s > 1e-12) st_.turn(k / s, std::atan2(s, c));
    else if (c < 0) st_.turn(st_.up, std::numbers::pi);
  }

  int32_t push_ring(double radius, int32_t prev) {
    CrossSection r;
    r.center = st_.pos;
    r.axis_a = st_.ring_a;
    r.axis_b = st_.ring_b;
    r.heading = st_.heading;
    r.radius = radius;
    r.prev = prev;
    r.depth = st_.depth;
    if (prev >= 0) {
      const auto& q = out_.rings[static_cast<size_t>(prev)];
      r.length = q.length + glm::length(r.center - q.center);
    }
    out_.rings.push_back(r);
    return static_cast<int32_t>(out_.rings.size() - 1);
  }

  // A segment along the current heading. Each ring is first pushed perpendicular to the
  // segment that ends there; when the strip continues, the joint ring is turned to the
  // bisector of the two segment directions (a mitred joint), so that consecutive rings of
  // a bending tube do not cross each other.
  void draw(double d, int64_t leaves, uint32_t model, double a_r, double a_l) {
    if (d == 0) return;
    if (st_.last_ring < 0) st_.last_ring = push_ring(st_.radius, -1);
    CrossSection& last = out_.rings[static_cast<size_t>(st_.last_ring)];
    if (last.prev >= 0) mitre(last, st_.heading);
    double r0 = last.radius;
    if (leaves > 0) place_leaves(d, leaves, model, a_r * kDeg, a_l * kDeg, r0);
    st_.pos += st_.heading * d;
    st_.last_ring = push_ring(st_.radius, st_.last_ring);
    st_.apply_tropism();
  }

  static void mitre(CrossSection& r, const glm::dvec3& out_dir) {
    glm::dvec3 b = r.heading + out_dir;
    double len = glm::length(b);
    if (!(len > 1e-9)) return;  // a full reversal: keep the ring as it is
    b /= len;
    glm::dvec3 k = glm::cross(r.heading, b);
    double s = glm::length(k), c = glm::dot(r.heading, b);
    if (s > 1e-15) {
      double a = std::atan2(s, c);
      k /= s;
      r.axis_a = rotate(r.axis_a, k, a);
      r.axis_b = rotate(r.axis_b, k, a);
      r.axis_a = glm::normalize(r.axis_a - b * glm::dot(r.axis_a, b));
      r.axis_b = glm::cross(b, r.axis_a);
    }
    r.heading = b;
  }

  // n sub-models along the coming segment, on a spiral around it (seed paper supplement):
  // azimuth (i+1)·a_r and spacing d/(n+1), both jittered uniformly by ±50 %; each leans
  // a_l away from the stem and sits on the bark (radius interpolated along the segment).
  void place_leaves(double d, int64_t n, uint32_t model, double a_r, double a_l, double r0) {
    RandomStream rng(o_.jitter_key, {static_cast<uint64_t>(index_)});
    const glm::dvec3 h = st_.heading, u = st_.up, side = glm::cross(h, u);
    const double step = 1.0 / static_cast<double>(n + 1);
    const double cl = std::cos(a_l), sl = std::sin(a_l);
    for (int64_t i = 0; i < n; ++i) {
      double t = (static_cast<double>(i) + 1) * step + rng.uniform(-0.5, 0.5) * step;
      double phi = (static_cast<double>(i) + 1) * a_r + rng.uniform(-0.5, 0.5) * a_r;
      glm::dvec3 radial = u * std::cos(phi) + side * std::sin(phi);
      double r = r0 + (st_.radius - r0) * t;
      SubModelInstance leaf;
      leaf.position = st_.pos + h * (d * t) + radial * r;
      leaf.heading = h * cl + radial * sl;
      leaf.up = radial * cl - h * sl;
      leaf.model = model;
      out_.instances.push_back(leaf);
    }
  }

  // `%`: a radius-0 ring at the current position closes the branch into a cone tip.
  void close() {
    if (st_.last_ring < 0) return;  // nothing drawn since the branch began
    push_ring(0, st_.last_ring);
    st_.last_ring = -1;
  }

  const ModuleString& s_;
  const TurtleOptions& o_;
  TurtleState st_;
  std::vector<TurtleState> stack_;
  Skeleton out_;
  size_t index_ = 0;
  char symbol_ = 0;
};

}  // namespace

Skeleton interpret(const ModuleString& s, const TurtleOptions& options) {
  return Interpreter(s, options).run();
}

}  // namespace sylva::mesh
