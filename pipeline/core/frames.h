#pragma once
// Frame specifications shared by the renderer, the driver and the farm.
//
//   "7"          one frame
//   "1-100"      an inclusive range (the end frame IS rendered — no OpenCue-style off-by-one)
//   "1-100:5"    every 5th frame: 1, 6, 11, … ≤ 100
//   "1-10,20,30-32"  comma-separated parts, in order, duplicates removed
//
// Frames are 1-based positive integers. Chunking splits a frame list into consecutive
// pieces of at most N frames; the last chunk is clamped to the list's end.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace sylva {

// Parses a frame spec; throws InputError naming `origin` (e.g. "--frames") and the column.
std::vector<int> parse_frames(std::string_view spec, const std::string& origin = "--frames");

// Formats a sorted frame list compactly ("1-4,7,9-11"); the inverse of parse_frames.
std::string format_frames(const std::vector<int>& frames);

struct FrameChunk {
  int index = 0;            // 0-based chunk number
  std::vector<int> frames;  // at most chunk_size frames
};
std::vector<FrameChunk> chunk_frames(const std::vector<int>& frames, int chunk_size);

// The part "N/M" (1 <= N <= M) of a frame list: the N-th of M contiguous parts whose sizes
// differ by at most one (the later parts are the larger ones), in the list's order; the M
// parts of any list together are the list. A farm task renders `--chunk $TASK/$TASKS`
// without knowing the list. Throws InputError naming `origin` for a malformed part; a part
// may be empty when M exceeds the frame count.
std::vector<int> frames_of_part(const std::vector<int>& frames, std::string_view part,
                                const std::string& origin = "--chunk");

}  // namespace sylva
