#include "pipeline/core/frames.h"

#include <algorithm>
#include <optional>
#include <set>

#include "pipeline/core/error.h"
#include "pipeline/core/text.h"

namespace sylva {

// The largest frame number accepted: keeps a typo like 1-1000000000 from allocating.
static constexpr long long kMaxFrame = 10'000'000;

std::vector<int> parse_frames(std::string_view spec, const std::string& origin) {
  std::vector<int> out;
  std::set<int> seen;
  size_t col = 0;
  auto fail = [&](size_t at, const std::string& what) {
    throw InputError(SourceLoc{origin, 1, static_cast<int>(at) + 1},
                     what + " in frame spec '" + std::string(spec) +
                         "' (expected e.g. 7, 1-100, 1-100:5 or 1-10,20)");
  };
  if (trim(spec).empty()) fail(0, "empty frame list");
  for (const std::string& part : split(spec, ',')) {
    std::string p = trim(part);
    auto number = [&](const std::string& s, size_t at) {
      auto v = parse_int(s);
      if (!v) fail(at, "'" + s + "' is not a frame number");
      if (*v < 1 || *v > kMaxFrame)
        fail(at, "frame " + s + " is outside 1.." + std::to_string(kMaxFrame));
      return static_cast<int>(*v);
    };
    int first, last, step = 1;
    std::string range = p;
    auto colon = p.find(':');
    if (colon != std::string::npos) {
      range = p.substr(0, colon);
      step = number(p.substr(colon + 1), col + colon + 1);
    }
    auto dash = range.find('-', 1);
    if (dash == std::string::npos) {
      first = last = number(range, col);
    } else {
      first = number(range.substr(0, dash), col);
      last = number(range.substr(dash + 1), col + dash + 1);
      if (last < first) fail(col + dash + 1, "the range ends before it starts");
    }
    for (long long f = first; f <= last; f += step)
      if (seen.insert(static_cast<int>(f)).second) out.push_back(static_cast<int>(f));
    col += part.size() + 1;
  }
  return out;
}

std::string format_frames(const std::vector<int>& frames) {
  std::string s;
  for (size_t i = 0; i < frames.size();) {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (!s.empty()) s += ',';
    s += std::to_string(frames[i]);
    if (j > i) s += "-" + std::to_string(frames[j]);
    i = j + 1;
  }
  return s;
}

std::vector<FrameChunk> chunk_frames(const std::vector<int>& frames, int chunk_size) {
  SYLVA_CHECK_GE(chunk_size, 1);
  std::vector<FrameChunk> out;
  for (size_t i = 0; i < frames.size(); i += static_cast<size_t>(chunk_size)) {
    FrameChunk c;
    c.index = static_cast<int>(out.size());
    size_t end = std::min(frames.size(), i + static_cast<size_t>(chunk_size));
    c.frames.assign(frames.begin() + static_cast<long>(i), frames.begin() + static_cast<long>(end));
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<int> frames_of_part(const std::vector<int>& frames, std::string_view part,
                                const std::string& origin) {
  const std::string text(part);
  const auto slash = text.find('/');
  const auto n = slash == std::string::npos ? std::nullopt : parse_int(trim(text.substr(0, slash)));
  const auto m = slash == std::string::npos ? std::nullopt : parse_int(trim(text.substr(slash + 1)));
  if (!n || !m || *m < 1 || *n < 1 || *n > *m || *m > kMaxFrame)
    throw InputError(SourceLoc{origin, 1, 1}, "expected N/M with 1 <= N <= M, found '" + text + "'");
  const size_t count = frames.size(), parts = static_cast<size_t>(*m), k = static_cast<size_t>(*n - 1);
  const size_t begin = count * k / parts, end = count * (k + 1) / parts;
  return {frames.begin() + static_cast<long>(begin), frames.begin() + static_cast<long>(end)};
}

}  // namespace sylva
