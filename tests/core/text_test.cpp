#include <gtest/gtest.h>

#include <clocale>
#include <cmath>

#include "pipeline/core/text.h"

using namespace sylva;

TEST(text, doubles_round_trip_shortest) {
  EXPECT_EQ(format_double(0.1), "0.1");
  EXPECT_EQ(format_double(2.0), "2");
  EXPECT_EQ(format_double(-0.5), "-0.5");
  for (double v : {0.1 + 0.2, 1e-300, 123456789.123, -7.0 / 3, 5e-324}) {
    auto back = parse_double(format_double(v));
    ASSERT_TRUE(back);
    EXPECT_EQ(*back, v);
  }
}

TEST(text, ignores_locale) {
  const char* old = std::setlocale(LC_ALL, nullptr);
  std::string saved = old ? old : "C";
  if (std::setlocale(LC_ALL, "de_DE.UTF-8") == nullptr) std::setlocale(LC_NUMERIC, "C");
  EXPECT_EQ(format_double(1.5), "1.5");
  EXPECT_EQ(*parse_double("1.5"), 1.5);
  std::setlocale(LC_ALL, saved.c_str());
}

TEST(text, parse_rejects_partial_numbers) {
  EXPECT_FALSE(parse_double("1.5x"));
  EXPECT_FALSE(parse_double(""));
  EXPECT_FALSE(parse_int("3.0"));
  EXPECT_EQ(*parse_int("+12"), 12);
}

TEST(text, suggestions) {
  std::vector<std::string> keys{"density", "steps", "seed_radius"};
  EXPECT_EQ(nearest("denisty", keys), "density");
  EXPECT_EQ(nearest("zzzzzzzzzz", keys), "");
  EXPECT_EQ(did_you_mean("step", keys), " (did you mean 'steps'?)");
  // A huge unknown word is no misspelling, and costs nothing (no |a|·|b| distance).
  EXPECT_EQ(nearest(std::string(1 << 20, 'd') + "ensity", keys), "");
  const std::vector<std::string> huge = {std::string(1 << 20, 'x'), "density"};
  EXPECT_EQ(nearest("densty", huge), "density");
}
