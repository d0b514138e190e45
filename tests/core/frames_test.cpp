#include <gtest/gtest.h>

#include <algorithm>

#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"

using namespace sylva;

TEST(frames, specs) {
  EXPECT_EQ(parse_frames("7"), (std::vector<int>{7}));
  EXPECT_EQ(parse_frames("1-4"), (std::vector<int>{1, 2, 3, 4}));  // end frame included
  EXPECT_EQ(parse_frames("1-10:4"), (std::vector<int>{1, 5, 9}));
  EXPECT_EQ(parse_frames("3,1-2,3"), (std::vector<int>{3, 1, 2}));
  EXPECT_EQ(parse_frames("2-11:3"), (std::vector<int>{2, 5, 8, 11}));
  EXPECT_EQ(format_frames({1, 2, 3, 7, 9, 10}), "1-3,7,9-10");
}

TEST(frames, bad_specs_name_the_column) {
  for (const char* bad : {"", "a", "0", "5-2", "1-3:0", "1-2x", "1,,2", "99999999", "0-3", "a-b", "5-1"}) {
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

// The renderer's and the driver's specs are one grammar: lists and steps as well as ranges.
TEST(frames, lists_and_steps) {
  EXPECT_EQ(parse_frames("1,3,5"), (std::vector<int>{1, 3, 5}));
  EXPECT_EQ(parse_frames("1-9:2"), (std::vector<int>{1, 3, 5, 7, 9}));
  EXPECT_EQ(parse_frames("1-10,20,30-32"), (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 20, 30, 31, 32}));
  // format_frames of a chunk is what the driver passes to sylva-render: it parses back
  for (const char* spec : {"1-9:2", "1,3,5", "1-4", "2-11:3,40"}) {
    const std::vector<int> f = parse_frames(spec);
    EXPECT_EQ(parse_frames(format_frames(f)), f) << spec;
  }
}

TEST(frames, parts_cover_the_list_in_order) {
  const std::vector<int> all = parse_frames("1-10");
  std::vector<int> joined;
  size_t smallest = all.size(), largest = 0;
  for (int n = 1; n <= 3; ++n) {
    const std::vector<int> part = frames_of_part(all, std::to_string(n) + "/3");
    smallest = std::min(smallest, part.size()), largest = std::max(largest, part.size());
    joined.insert(joined.end(), part.begin(), part.end());
  }
  EXPECT_EQ(joined, all);
  EXPECT_LE(largest - smallest, 1u);
  EXPECT_EQ(frames_of_part(all, "1/1"), all);
  EXPECT_EQ(frames_of_part(parse_frames("1-9:2"), "2/2"), (std::vector<int>{5, 7, 9}));
  EXPECT_TRUE(frames_of_part(parse_frames("4"), "1/2").empty());  // more parts than frames
  for (const char* bad : {"4/3", "0/3", "1/0", "x", "1", "/", "1/x", "-1/3"}) {
    EXPECT_THROW(frames_of_part(all, bad), InputError) << bad;
  }
  try {
    frames_of_part(all, "5/2");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--chunk"), std::string::npos) << e.what();
  }
}
