// The full chain on the six species files: sylva-lsystem (the executable) expands every
// growth stage, the mesh library builds the three LODs, and the results are checked for
// validity, growth, crown shape, LOD budgets, determinism and glTF validity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

#include "mesh_test_util.h"
#include "pipeline/dataset/layout.h"
#include "raster.h"
#include "stages/mesh/mesh_stage.h"
#include "stages/mesh/tree_sizes.h"

using namespace sylva;
using namespace sylva::mesh;
using namespace sylva::mesh::test;

namespace {

int stage_count(const Species& s) {
  return s.params.growth.max_iterations - s.params.growth.min_iterations + 1;
}

// Geometry the module string asks for, counted independently of the turtle: F with a
// length, `%` closing an open branch, sub-models (leafy F with a length, and ~).
struct Expected {
  size_t segments = 0, tips = 0, sub_models = 0;
  size_t trunk_segments = 0, trunk_tips = 0;  // outside any bracket
};
Expected expected_geometry(const ModuleString& s) {
  Expected e;
  std::vector<bool> stack;
  bool open = false;
  auto sym = s.symbols();
  auto ar = s.arities();
  auto par = s.params();
  size_t off = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const double* p = par.data() + off;
    off += ar[i];
    switch (sym[i]) {
      case 'F':
        if (p[0] != 0) {
          ++e.segments;
          e.trunk_segments += stack.empty();
          open = true;
          if (ar[i] == 5 && std::floor(p[1]) > 0) e.sub_models += static_cast<size_t>(std::floor(p[1]));
        }
        break;
      case 'f': open = false; break;
      case '%':
        e.tips += open, e.trunk_tips += open && stack.empty(), open = false;
        break;
      case '[': stack.push_back(open), open = false; break;
      case ']': open = stack.back(), stack.pop_back(); break;
      case '~': ++e.sub_models; break;
      default: break;
    }
  }
  return e;
}

struct Node {
  int stage = 0;
  ModuleString mods;
  Skeleton skel;
  TreeModel tree;
  GrowthStageSize size;
};

Node make_node(const Species& sp, int stage, int variant, const std::filesystem::path& dir,
               bool meshes = true) {
  Node n;
  n.stage = stage;
  n.mods = expand_species(sp.name, sp.params.growth.min_iterations + stage, variant, dir);
  n.skel = interpret(n.mods, turtle_options(sp, 1, stage, variant, sp.name));
  if (meshes) n.tree = make_tree(sp, n.mods, 1, stage, variant, sp.name);
  n.size = measure(n.skel, sp.params.geometry, sp.params.growth.scale);
  return n;
}

size_t total(const LodCounts& c) { return c.branch_vertices + c.canopy_vertices; }

// Bark normals point away from their ring's centre: no tube is inside out.
void expect_outward(const Node& n, const Species& sp) {
  const auto& g = sp.params.geometry;
  const MeshPrimitive& bark = n.tree.lods[0].primitives.at(0);
  ASSERT_EQ(bark.material, "bark");
  const double a = g.ground_rotation * std::numbers::pi / 180;
  size_t v = 0, bad = 0;
  const uint32_t edges = static_cast<uint32_t>(g.edges);
  for (const auto& r : n.skel.rings) {
    if (r.radius == 0) {
      v += edges;
      continue;
    }
    glm::dvec3 c = r.center * sp.params.growth.scale;
    c = glm::dvec3(c.x, std::cos(a) * c.y - std::sin(a) * c.z, std::sin(a) * c.y + std::cos(a) * c.z);
    for (uint32_t j = 0; j <= edges; ++j, ++v) {
      bool inward = glm::dot(glm::dvec3(bark.normals[v]), glm::dvec3(bark.positions[v]) - c) <= 0;
      if (inward && bad++ < 3) {
        double seg = r.prev >= 0 ? glm::length(r.center - n.skel.rings[static_cast<size_t>(r.prev)].center) : -1;
        ADD_FAILURE() << sp.name << " stage " << n.stage << ": inward normal at a ring of radius "
                      << r.radius << " depth " << r.depth << ", segment length " << seg
                      << (r.prev >= 0 ? ", previous radius " + std::to_string(n.skel.rings[static_cast<size_t>(r.prev)].radius) : "");
      }
    }
  }
  EXPECT_EQ(v, bark.positions.size());
  EXPECT_EQ(bad, 0u) << sp.name << " stage " << n.stage;
}

}  // namespace

class mesh_species : public ::testing::TestWithParam<std::string> {};

TEST_P(mesh_species, every_growth_stage_valid_and_growing) {
  Species sp = load_species(species_file(GetParam()));
  auto dir = scratch(GetParam());
  const auto& g = sp.params.geometry;
  const size_t leaf_tris = g.sub_models[0].outline.size() / 2 - 2;
  std::vector<Node> nodes;
  for (int s = 0; s < stage_count(sp); ++s) {
    Node n = make_node(sp, s, 0, dir);
    std::string what = sp.name + " stage " + std::to_string(s);
    for (int l = 0; l < kLodCount; ++l)
      expect_valid_mesh(n.tree.lods[static_cast<size_t>(l)], what + " lod " + std::to_string(l));
    // Triangles match the module string.
    Expected e = expected_geometry(n.mods);
    const auto& c = n.tree.counts;
    const size_t N = static_cast<size_t>(g.edges);
    EXPECT_EQ(c[0].branch_triangles, e.segments * 2 * N + e.tips * N) << what;
    EXPECT_EQ(c[0].canopy_triangles, e.sub_models * leaf_tris) << what;
    EXPECT_EQ(c[1].branch_triangles, e.trunk_segments * 2 * N + e.trunk_tips * N +
                                         (e.segments - e.trunk_segments) * 2 + (e.tips - e.trunk_tips))
        << what;
    EXPECT_EQ(n.skel.instances.size(), e.sub_models) << what;
    // Radii: positive everywhere except `%` tips; no NaN anywhere in the skeleton.
    for (const auto& r : n.skel.rings) {
      ASSERT_TRUE(std::isfinite(r.center.x + r.center.y + r.center.z)) << what;
      if (r.radius == 0) EXPECT_GE(r.prev, 0) << what;
      else EXPECT_GE(r.radius, 0.999 * g.min_radius / sp.params.growth.scale) << what;
    }
    expect_outward(n, sp);
    // Every LOD lies inside the sphere around the coarsest LOD's box: the quadtree's node
    // bounds and the renderer's culling of trees by their own spheres use that box alone.
    {
      const sylva::Mesh& coarse = n.tree.lods[kLodCount - 1];
      glm::dvec3 lo(1e300), hi(-1e300);
      for (const auto& p : coarse.primitives)
        for (const glm::vec3& v : p.positions) lo = glm::min(lo, glm::dvec3(v)), hi = glm::max(hi, glm::dvec3(v));
      const glm::dvec3 centre = (lo + hi) * 0.5;
      const double radius = 0.5 * glm::length(hi - lo);
      double reach = 0;
      for (int l = 0; l < kLodCount; ++l)
        for (const auto& p : n.tree.lods[static_cast<size_t>(l)].primitives)
          for (const glm::vec3& v : p.positions) reach = std::max(reach, glm::length(glm::dvec3(v) - centre));
      EXPECT_LE(reach, radius * (1 + 1e-6)) << what;
    }
    // LOD budgets: LOD 2 at most 10 % of LOD 0.
    EXPECT_LE(total(c[2]) * 10, total(c[0])) << what;
    EXPECT_LT(total(c[1]), total(c[0])) << what;
    nodes.push_back(std::move(n));
  }
  // Growth: every stage is taller and has more vertices than the one before.
  for (size_t s = 1; s < nodes.size(); ++s) {
    if (g.ground_rotation == 0)
      EXPECT_GT(nodes[s].size.height, nodes[s - 1].size.height) << sp.name << " stage " << s;
    else  // lying on the ground: it grows in extent
      EXPECT_GT(nodes[s].size.canopy_radius, nodes[s - 1].size.canopy_radius) << sp.name << " stage " << s;
    EXPECT_GT(total(nodes[s].tree.counts[0]), total(nodes[s - 1].tree.counts[0]))
        << sp.name << " stage " << s;
  }
  // The sizes table: one row per stage, consistent cylinders, exact CSV round trip.
  std::vector<std::pair<int, const ModuleString*>> refs;
  for (const auto& n : nodes) refs.emplace_back(n.stage, &n.mods);
  SizesTable t = sizes_table(sp, refs);
  ASSERT_EQ(t.stages.size(), nodes.size());
  for (const auto& st : t.stages) {
    EXPECT_GT(st.trunk_radius, 0);
    EXPECT_LE(st.trunk_height, st.height);
    EXPECT_LE(st.canopy_bottom, st.canopy_top);
    EXPECT_LE(st.canopy_top, st.height + 1e-9);
    EXPECT_GT(st.canopy_radius, st.trunk_radius);
    EXPECT_EQ(st.iterations, sp.params.growth.min_iterations + st.growth_stage);
  }
  SizesTable back = decode_sizes_csv(encode_sizes_csv(t), "sizes.csv", sp.name);
  ASSERT_EQ(back.stages.size(), t.stages.size());
  EXPECT_EQ(back.stages.back().canopy_radius, t.stages.back().canopy_radius);
}

INSTANTIATE_TEST_SUITE_P(all, mesh_species, ::testing::ValuesIn(all_species()),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

// The shapes that make each species itself, measured at the oldest growth stage (sizes
// averaged over the three variants) and on the skeleton of variant 0.
TEST(mesh_species_shape, crowns_are_recognisable) {
  auto dir = scratch("shape");
  std::map<std::string, GrowthStageSize> size;
  std::map<std::string, Node> node;
  for (const std::string name : {"aspen", "branching", "oak", "pine", "poplar"}) {
    Species sp = load_species(species_file(name));
    int last = stage_count(sp) - 1;
    std::vector<GrowthStageSize> v;
    for (int variant = 0; variant < 3; ++variant) {
      Node n = make_node(sp, last, variant, dir, /*meshes=*/false);
      v.push_back(n.size);
      if (variant == 0) node[name] = std::move(n);
    }
    size[name] = average(v);
  }
  auto ratio = [&](const std::string& n) { return size[n].canopy_radius / size[n].height; };
  for (const auto& [n, s] : size)
    std::printf("%-10s height %6.2f m  canopy radius %5.2f m  width/height %.3f  trunk %.2f m\n",
                n.c_str(), s.height, s.canopy_radius, 2 * ratio(n), s.trunk_height);
  // Poplar is the narrowest crown, oak the broadest.
  for (const std::string other : {"aspen", "branching", "oak", "pine"})
    EXPECT_LT(ratio("poplar"), ratio(other)) << other;
  for (const std::string other : {"aspen", "pine", "poplar"})
    EXPECT_GT(ratio("oak"), ratio(other)) << other;
  EXPECT_GT(size["poplar"].height, 4 * size["poplar"].canopy_radius);  // tall and narrow

  // Monopodial: the trunk axis (bracket depth 0) reaches the top. Branching: it forks low
  // and the forks nest as deep as the iterations.
  auto trunk_top = [&](const std::string& n) {
    double top = 0;
    for (const auto& r : node[n].skel.rings)
      if (r.depth == 0) top = std::max(top, r.center.y);
    return top * load_species(species_file(n)).params.growth.scale;
  };
  // (Poplar's steep top side branches overtop its leader, as in the reference.)
  for (const std::string n : {"aspen", "pine", "poplar"})
    EXPECT_GT(trunk_top(n), 0.6 * node[n].size.height) << n;
  for (const std::string n : {"branching", "oak"}) {
    EXPECT_LT(trunk_top(n), 0.45 * node[n].size.height) << n;
    uint32_t depth = 0;
    for (const auto& r : node[n].skel.rings) depth = std::max(depth, r.depth);
    EXPECT_GE(depth, 5u) << n;
  }

  // Pine: conical (needles spread wider in the lower third of the crown than in the upper
  // third) and branches in whorls (side branches start at few distinct heights, ~6 each).
  {
    const Node& p = node["pine"];
    double lo = p.size.canopy_bottom, hi = p.size.canopy_top, third = (hi - lo) / 3;
    double scale = load_species(species_file("pine")).params.growth.scale;
    double wide_low = 0, wide_high = 0;
    for (const auto& in : p.skel.instances) {
      double y = in.position.y * scale, r = std::hypot(in.position.x, in.position.z) * scale;
      if (y < lo + third) wide_low = std::max(wide_low, r);
      if (y > hi - third) wide_high = std::max(wide_high, r);
    }
    EXPECT_GT(wide_low, 2 * wide_high);
    std::vector<double> starts;
    for (const auto& r : p.skel.rings)
      if (r.depth == 1 && r.prev < 0) starts.push_back(r.center.y);
    std::sort(starts.begin(), starts.end());
    std::vector<size_t> whorls{1};
    for (size_t i = 1; i < starts.size(); ++i) {
      if (starts[i] - starts[i - 1] > 0.1) whorls.push_back(1);
      else ++whorls.back();
    }
    int iterations = load_species(species_file("pine")).params.growth.max_iterations;
    EXPECT_EQ(whorls.size(), static_cast<size_t>(iterations));
    for (size_t w : whorls) EXPECT_EQ(w, 6u);
  }
}

// LOD 1 keeps the paper's reduction (63 % fewer vertices on average over the species) and
// prints the table for BENCHMARKS.md.
TEST(mesh_species_lod, low_lod_reduction_matches_the_paper) {
  auto dir = scratch("lod");
  double sum0 = 0, sum1 = 0, mean_ratio = 0;
  int n = 0;
  std::printf("| species | stage (iterations) | LOD 0 branches / canopy | LOD 1 branches / canopy | LOD 2 branches / canopy |\n");
  for (const std::string name : {"aspen", "branching", "oak", "pine", "poplar"}) {
    Species sp = load_species(species_file(name));
    int last = stage_count(sp) - 1;
    Node nd = make_node(sp, last, 0, dir);
    const auto& c = nd.tree.counts;
    std::printf("| %s | %d (%d) | %zu / %zu | %zu / %zu | %zu / %zu |\n", name.c_str(), last,
                sp.params.growth.min_iterations + last, c[0].branch_vertices, c[0].canopy_vertices,
                c[1].branch_vertices, c[1].canopy_vertices, c[2].branch_vertices,
                c[2].canopy_vertices);
    sum0 += static_cast<double>(total(c[0]));
    sum1 += static_cast<double>(total(c[1]));
    mean_ratio += static_cast<double>(total(c[1])) / static_cast<double>(total(c[0]));
    ++n;
  }
  mean_ratio /= n;
  std::printf("LOD 1 / LOD 0 vertices: %.3f of the total, %.3f mean per species\n", sum1 / sum0, mean_ratio);
  EXPECT_LE(sum1 / sum0, 0.37);
  EXPECT_LE(mean_ratio, 0.37);
}

// Variants differ, the same seed gives identical bytes, and building many nodes in
// parallel gives the same bytes with 1 and 2 threads.
TEST(mesh_species_determinism, variants_differ_and_threads_do_not_matter) {
  auto dir = scratch("det");
  struct Job {
    Species sp;
    int variant;
    ModuleString mods;
  };
  std::vector<Job> jobs;
  for (const auto& name : all_species()) {
    Species sp = load_species(species_file(name));
    for (int v = 0; v < 2; ++v)
      jobs.push_back({sp, v, expand_species(name, sp.params.growth.min_iterations, v, dir)});
  }
  auto build = [&](int threads) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    std::vector<std::string> bytes(jobs.size() * kLodCount);
    tbb::parallel_for(size_t(0), jobs.size(), [&](size_t i) {
      TreeModel t = make_tree(jobs[i].sp, jobs[i].mods, 7, 0, jobs[i].variant, jobs[i].sp.name);
      for (int l = 0; l < kLodCount; ++l)
        bytes[i * kLodCount + static_cast<size_t>(l)] = encode_mesh_glb(t.lods[static_cast<size_t>(l)]);
    });
    return bytes;
  };
  auto one = build(1), two = build(2), again = build(2);
  EXPECT_TRUE(one == two);
  EXPECT_TRUE(two == again);
  for (size_t i = 0; i + 1 < jobs.size(); i += 2)
    EXPECT_NE(one[i * kLodCount], one[(i + 1) * kLodCount]) << jobs[i].sp.name << ": variants 0 and 1 are identical";
}

// Khronos' gltf-validator (variant 0): every LOD of every growth stage.
class mesh_species_gltf : public ::testing::TestWithParam<std::string> {};

TEST_P(mesh_species_gltf, validator_reports_no_errors) {
  const std::string name = GetParam();
  auto dir = scratch("gltf_" + name);
  std::vector<std::filesystem::path> files;
  Species sp = load_species(species_file(name));
  const int stages = stage_count(sp);
  for (int s = 0; s < stages; ++s) {
    ModuleString mods = expand_species(name, sp.params.growth.min_iterations + s, 0, dir);
    TreeModel t = make_tree(sp, mods, 1, s, 0, name);
    for (int l = 0; l < kLodCount; ++l) {
      auto f = dir / (name + "_" + dataset::lod_mesh_name(s, 0, l));
      write_mesh_glb(f, t.lods[static_cast<size_t>(l)]);
      files.push_back(f);
    }
  }
  expect_gltf_valid(files);
  for (const auto& f : files) std::filesystem::remove(f);
}

INSTANTIATE_TEST_SUITE_P(all, mesh_species_gltf, ::testing::ValuesIn(all_species()),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

// Side views of every species' oldest growth stage (variant 0), one row per LOD, as one PNG
// (written to the scratch folder; with SYLVA_WRITE_GALLERY=1 also to
// tests/mesh/gallery/species.png). Checks that every picture shows something and that the
// far LOD keeps the tree's outline (its drawn height within 15 % of LOD 0's).
TEST(mesh_species_gallery, side_views) {
  auto dir = scratch("gallery");
  const int tw = 150, th = 225;
  Image sheet(tw * static_cast<int>(all_species().size()), th * kLodCount);
  int k = 0;
  for (const auto& name : all_species()) {
    Species sp = load_species(species_file(name));
    int last = stage_count(sp) - 1;
    ModuleString mods = expand_species(name, sp.params.growth.min_iterations + last, 0, dir);
    TreeModel t = make_tree(sp, mods, 1, last, 0, name);
    float extent = 0;
    std::array<int, kLodCount> rows{};
    for (int l = 0; l < kLodCount; ++l) {
      Mesh view = t.lods[static_cast<size_t>(l)];
      // Ground cover lying flat is shown from above (upright again).
      if (sp.params.geometry.ground_rotation != 0) rotate_about_x(view, -sp.params.geometry.ground_rotation);
      if (l == 0) {
        Bounds b = bounds(view);
        extent = std::max({b.hi.y, 2 * std::max(std::abs(b.lo.x), std::abs(b.hi.x)) * th / tw, 1e-3f});
      }
      Image img = render_side(view, tw, th, extent / (0.9f * th));
      auto widths = row_widths(img);
      int drawn = std::accumulate(widths.begin(), widths.end(), 0);
      EXPECT_GT(drawn, tw * th / 300) << name << " lod " << l;
      rows[static_cast<size_t>(l)] = static_cast<int>(std::count_if(widths.begin(), widths.end(), [](int w) { return w > 0; }));
      sheet.blit(img, k * tw, l * th);
    }
    if (sp.params.geometry.ground_rotation == 0) {  // trees: the outline's height is kept
      EXPECT_NEAR(rows[1], rows[0], 0.15 * rows[0]) << name;
      EXPECT_NEAR(rows[2], rows[0], 0.15 * rows[0]) << name;
    }
    ++k;
  }
  stbi_write_png_compression_level = 9;
  auto png = dir / "species.png";
  ASSERT_NE(stbi_write_png(png.c_str(), sheet.w, sheet.h, 3, sheet.rgb.data(), sheet.w * 3), 0);
  if (const char* e = std::getenv("SYLVA_WRITE_GALLERY"); e && std::string(e) == "1") {
    auto out = source_dir() / "tests" / "mesh" / "gallery" / "species.png";
    std::filesystem::create_directories(out.parent_path());
    ASSERT_NE(stbi_write_png(out.c_str(), sheet.w, sheet.h, 3, sheet.rgb.data(), sheet.w * 3), 0);
  }
  std::printf("gallery: %s\n", png.c_str());
}
