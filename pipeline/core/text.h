#pragma once
// Locale-independent number text and small string helpers.
//
// Floats are printed shortest-round-trip (std::to_chars) and parsed with std::from_chars,
// so text outputs are exact and identical whatever the process locale.

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace sylva {

// Shortest text that parses back to exactly `v` ("0.1", "1e+30", "-0", "inf", "nan").
std::string format_double(double v);
void append_double(std::string& out, double v);
std::string format_float(float v);

// Whole-string parses; nullopt when `s` is not entirely a number.
std::optional<double> parse_double(std::string_view s);
std::optional<long long> parse_int(std::string_view s);
std::optional<unsigned long long> parse_uint(std::string_view s);

// Levenshtein distance (for "did you mean" suggestions).
size_t edit_distance(std::string_view a, std::string_view b);
// The candidate closest to `word` if it is plausibly a misspelling, else empty.
std::string nearest(std::string_view word, std::span<const std::string> candidates);
// " (did you mean 'x'?)" or "" — appended to unknown-name messages.
std::string did_you_mean(std::string_view word, std::span<const std::string> candidates);

std::vector<std::string> split(std::string_view s, char sep);
std::string trim(std::string_view s);
std::string join(std::span<const std::string> parts, std::string_view sep);

}  // namespace sylva
