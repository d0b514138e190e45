#include <gtest/gtest.h>

#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"

using namespace sylva;

TEST(frames, specs) {
  EXPECT_EQ(parse_frames("7"), (std::vector<int>{7}));
  EXPECT_EQ(parse_frames("1-4"), (std::vector<int>{1, 2, 3, 4}));  // end frame included
  EXPECT_EQ(parse_frames("1-10:4"), (std::vector<int>{1, 5, 9}));
  EXPECT_EQ(parse_frames("3,1-2,3"), (std::vector<int>{3, 1, 2}));
  EXPECT_EQ(format_frames({1, 2, 3, 7, 9, 10}), "1-3,7,9-10");
  EXPECT_EQ(frame_name(1), "frame.0001.exr");
  EXPECT_EQ(frame_name(12345), "frame.12345.exr");
}

TEST(frames, bad_specs_name_the_column) {
  for (const char* bad : {"", "a", "0", "5-2", "1-3:0", "1-2x", "1,,2", "99999999"}) {
    EXPECT_THROW(parse_frames(bad), InputError) << bad;
  }
  try {
    parse_frames("1-4,9-x");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics()[0].loc.column, 7);
  }
}

TEST(frames, chunks_clamp_the_last) {
  auto c = chunk_frames(parse_frames("1-7"), 3);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[2].frames, (std::vector<int>{7}));
  EXPECT_EQ(c[1].index, 1);
}
