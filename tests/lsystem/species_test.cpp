// The seed's grammars written as data: the monopodial (Aspen) trunk with per-slot constants
// and the twig grammar of the ground cover.
#include <gtest/gtest.h>

#include <set>

#include "lsystem_test_util.h"
#include "pipeline/core/text.h"
#include "pipeline/core/yaml.h"

using namespace sylva;
using namespace sylva::lsystem;
using namespace sylva::lsystem::test;

namespace {
Grammar load(const std::string& name) { return load_grammar(data_file(name)); }

struct Block {
  std::vector<double> divergence;  // '/' just before each '[' (aS_i)
  std::vector<double> pitch;       // '&' first in each branch (alpha_i)
  std::vector<double> internode;   // F after each branch (l1_i)
};

// Splits the trunk into its per-iteration blocks of nB slots.
std::vector<Block> blocks(const ModuleString& s, size_t nB) {
  std::vector<Block> out;
  auto sym = s.symbols();
  auto off = s.offsets();
  auto par = s.params();
  std::vector<double> div, pitch, l1;
  for (size_t i = 0; i + 1 < s.size(); ++i) {
    if (sym[i] == '/' && sym[i + 1] == '[') {
      div.push_back(par[off[i]]);
      pitch.push_back(par[off[i + 2]]);
    }
    if (sym[i] == ']' && sym[i + 1] == '!' && i + 2 < s.size() && sym[i + 2] == 'F')
      l1.push_back(par[off[i + 2]]);
  }
  EXPECT_EQ(div.size() % nB, 0u);
  for (size_t b = 0; b * nB < div.size(); ++b) {
    Block k;
    for (size_t i = 0; i < nB; ++i) {
      k.divergence.push_back(div[b * nB + i]);
      k.pitch.push_back(pitch[b * nB + i]);
      k.internode.push_back(l1[b * nB + i]);
    }
    out.push_back(k);
  }
  return out;
}
}  // namespace

TEST(lsystem, monopodial_trunk_per_slot_constants) {
  Grammar g = load("aspen_trunk.yaml");
  std::set<std::vector<double>> seen_models;
  for (uint64_t model = 0; model < 4; ++model) {
    ModelValues mv = draw_model(g, 7, model);
    auto nB = static_cast<size_t>(model_constant(g, mv, "nB"));
    ASSERT_TRUE(nB == 7 || nB == 8) << nB;
    const double wB = model_constant(g, mv, "wB");
    for (int n = 1; n <= 5; ++n) {
      ExpandOptions o;
      o.iterations = n;
      o.seed = 7;
      o.model_id = model;
      o.grain = 16;
      ModuleString s = expand(g, o);
      auto sym = s.symbols();
      // nB new side branches per iteration, each in its own balanced branch.
      EXPECT_EQ(static_cast<size_t>(std::count(sym.begin(), sym.end(), 'B')), nB * static_cast<size_t>(n));
      EXPECT_EQ(std::count(sym.begin(), sym.end(), '['), std::count(sym.begin(), sym.end(), ']'));
      std::vector<Block> bl = blocks(s, nB);
      ASSERT_EQ(bl.size(), static_cast<size_t>(n));
      for (size_t it = 0; it < bl.size(); ++it) {
        // Per-slot constants: the same in every iteration of the model, one value per slot.
        for (size_t i = 0; i < nB; ++i) {
          EXPECT_EQ(bl[it].divergence[i], slot_constant(g, mv, "aS", i));
          EXPECT_EQ(bl[it].internode[i], slot_constant(g, mv, "l1", i));
          EXPECT_GE(bl[it].divergence[i], 65);
          EXPECT_LT(bl[it].divergence[i], 95);
        }
        std::set<double> distinct(bl[it].divergence.begin(), bl[it].divergence.end());
        EXPECT_EQ(distinct.size(), nB);
        // Height-varying pitch: aMax at the first expansion (h = 1), then
        // aMin + (aMax - aMin)·(w/wB + (i/nB)/m) with w = wB·(1 - it/m).
        for (size_t i = 0; i < nB; ++i) {
          double w = it == 0 ? wB : std::max(wB - static_cast<double>(it) * wB / 6, 0.0);
          double h = it == 0 ? 1.0 : w / wB + (static_cast<double>(i) / static_cast<double>(nB)) / 6;
          EXPECT_NEAR(bl[it].pitch[i], 30 + 85 * h, 1e-9) << "iteration " << it << " slot " << i;
        }
      }
      if (n == 5) seen_models.insert(bl[0].divergence);
    }
  }
  EXPECT_EQ(seen_models.size(), 4u) << "per-slot constants differ between models";
}

TEST(lsystem, monopodial_trunk_axiom_widens_the_base) {
  Grammar g = load("aspen_trunk.yaml");
  ExpandOptions o;
  o.seed = 3;
  ModuleString ax = evaluate_axiom(g, o);
  ModelValues mv = draw_model(g, 3, 0);
  double wB = model_constant(g, mv, "wB"), tF = model_constant(g, mv, "tF"),
         tP = model_constant(g, mv, "tP"), lB = model_constant(g, mv, "lB");
  // T(0,-1,0,e) !(wB(1+tF)) then nT = 10 pairs !(...) F(lB/nT), then A(wB, 0).
  ASSERT_EQ(ax.size(), 1u + 1 + 20 + 1);
  auto off = ax.offsets();
  auto par = ax.params();
  EXPECT_EQ(ax.symbols()[0], 'T');
  EXPECT_DOUBLE_EQ(par[off[1]], wB * (1 + tF));
  for (int i = 1; i <= 10; ++i) {
    size_t m = 2 + 2 * static_cast<size_t>(i - 1);
    EXPECT_EQ(ax.symbols()[m], '!');
    EXPECT_DOUBLE_EQ(par[off[m]], wB * (1 + std::pow((10.0 - i) / 10.0, tP) * tF));
    EXPECT_DOUBLE_EQ(par[off[m + 1]], lB / 10);
  }
  EXPECT_EQ(ax.symbols()[22], 'A');
  EXPECT_EQ(par[off[22]], wB);
}

TEST(lsystem, twig_grammar_expands) {
  Grammar g = load("twig_grammar.yaml");
  // First step: exactly one of the two alternatives of A, with their frequencies.
  const std::string branch = "!(2)!(1)F(10)[&(22.5)B(" + format_double(0.6 * 10) + "," +
                             format_double(0.707 * 1) + ")]/(137.5)A(" + format_double(0.9 * 10) +
                             "," + format_double(0.707 * 1) + ")";
  const std::string straight = "!(2)!(1)F(10)A(" + format_double(0.9 * 10) + "," +
                               format_double(0.707 * 1) + ")";
  int branched = 0;
  const int seeds = 2000;
  for (int seed = 0; seed < seeds; ++seed) {
    std::string s = derive(g, 1, static_cast<uint64_t>(seed));
    ASSERT_TRUE(s == branch || s == straight) << s;
    branched += s == branch;
  }
  // Binomial(2000, 0.4): sd ≈ 21.9; 5 sd.
  EXPECT_NEAR(branched, 0.4 * seeds, 110);
  // Full derivations (5 or 6 steps): balanced, only the grammar's symbols, lengths decay by
  // r1 along an axis so every F is at most 10 long, and widths stay positive.
  for (int n : {5, 6}) {
    for (uint64_t seed = 0; seed < 20; ++seed) {
      ExpandOptions o;
      o.iterations = n;
      o.seed = seed;
      ModuleString s = expand(g, o);
      int depth = 0;
      size_t p = 0;
      size_t fs = 0;
      for (size_t i = 0; i < s.size(); ++i) {
        char c = s.symbols()[i];
        ASSERT_NE(std::string("!F[]&/+$AB").find(c), std::string::npos) << c;
        if (c == '[') ++depth;
        if (c == ']') {
          ASSERT_GT(depth, 0);
          --depth;
        }
        if (c == 'F') {
          ++fs;
          EXPECT_LE(s.params()[p], 10);
          EXPECT_GT(s.params()[p], 0);
        }
        p += s.arities()[i];
      }
      EXPECT_EQ(depth, 0);
      EXPECT_GE(fs, static_cast<size_t>(n));  // the main axis grows one F per step
    }
  }
}
