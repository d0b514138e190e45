// Numbers a reader narrows: a value beyond the field's type is refused, never wrapped into
// a valid-looking one (found by fuzz_sizes_table; tests/fuzz/regressions/).
#include <gtest/gtest.h>

#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/sizes_table.h"

using namespace sylva;

namespace {
const std::string kSizesHeader =
    "growth_stage,iterations,trunk_radius,trunk_height,canopy_radius,canopy_bottom,canopy_top,height\n";
}

TEST(formats_limits, sizes_table_stage_beyond_int_is_refused) {
  // 2^32 would wrap to growth stage 0.
  EXPECT_THROW(decode_sizes_csv(kSizesHeader + "4294967296,5,0.05,0.75,0.6,0.75,2.5,2.6\n", "s.csv", "oak"),
               InputError);
  EXPECT_THROW(decode_sizes_csv(kSizesHeader + "0,4294967301,0.05,0.75,0.6,0.75,2.5,2.6\n", "s.csv", "oak"),
               InputError);
  // INT32_MAX then its successor: no signed overflow while checking that stages are consecutive.
  EXPECT_THROW(decode_sizes_csv(kSizesHeader + "2147483647,5,0.05,0.75,0.6,0.75,2.5,2.6\n"
                                               "0,5,0.05,0.75,0.6,0.75,2.5,2.6\n", "s.csv", "oak"),
               InputError);
}
