// YAML loading checks: duplicate keys, nesting depth, file size, one document, alias
// cycles, and inputs that are not regular files (issue 15, defects 4, 7 and 10).
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/params.h"
#include "pipeline/core/yaml.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;
using namespace sylva;

namespace {

fs::path scratch(const std::string& name) {
  return sylva::test::scratch_dir("yaml_" + name);
}

// The diagnostics of parsing `text` as "r.yaml", one per line; "" when it parses.
std::string problems(const std::string& text) {
  try {
    parse_yaml_text(text, "r.yaml");
    return "";
  } catch (const InputError& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    return e.what();
  }
}

std::string repeat(const std::string& s, size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (size_t i = 0; i < n; ++i) out += s;
  return out;
}

}  // namespace

// ---- duplicate keys -------------------------------------------------------------------

TEST(yaml, duplicate_key_names_both_locations) {
  EXPECT_EQ(problems("seed: 5\nseed: 6\n"),
            "r.yaml:2:1: duplicate key 'seed' (first at r.yaml:1:1); a key may appear once in a mapping");
}

TEST(yaml, duplicate_sections_and_nested_keys_name_their_mapping) {
  EXPECT_EQ(problems("terrain:\n  width: 1\nterrain:\n  depth: 2\n"),
            "r.yaml:3:1: duplicate key 'terrain' (first at r.yaml:1:1); a key may appear once in a mapping");
  EXPECT_EQ(problems("terrain:\n  noise: {octaves: 2, gain: 0.5, octaves: 3}\n"),
            "r.yaml:2:34: duplicate key 'octaves' in 'terrain.noise' (first at r.yaml:2:11); a key may "
            "appear once in a mapping");
  EXPECT_EQ(problems("species:\n  - use: a.yaml\n  - {use: b.yaml, density: 1, 'use': c.yaml}\n"),
            "r.yaml:3:31: duplicate key 'use' in 'species[1]' (first at r.yaml:3:6); a key may appear "
            "once in a mapping");
}

TEST(yaml, every_duplicate_of_a_file_is_reported_together) {
  const std::string m = problems("a: 1\nb: {x: 1, x: 2}\na: 3\n");
  EXPECT_EQ(m, "r.yaml:2:11: duplicate key 'x' in 'b' (first at r.yaml:2:5); a key may appear once in a mapping\n"
               "r.yaml:3:1: duplicate key 'a' (first at r.yaml:1:1); a key may appear once in a mapping");
}

TEST(yaml, equal_keys_in_different_mappings_are_not_duplicates) {
  YamlFile f = parse_yaml_text("a: {x: 1}\nb: {x: 2}\nl: [{x: 1}, {x: 2}]\nk: [x, x]\n", "r.yaml");
  EXPECT_EQ(f.root["b"]["x"].as<int>(), 2);
}

TEST(yaml, duplicate_key_in_a_set_value) {
  params::Overrides o;
  DiagnosticSink sink;
  params::apply_overrides(YAML::Node(), {"terrain={width: 1, width: 2}"}, o, sink);
  ASSERT_EQ(sink.size(), 1u);
  EXPECT_EQ(sink.diagnostics()[0].str(),
            "--set terrain={width: 1, width: 2}: value is not valid YAML: duplicate key 'width' "
            "(first at --set terrain={width: 1, width: 2}:1:2); a key may appear once in a mapping "
            "(at character 12 of the value)");
}

// ---- structure ------------------------------------------------------------------------

TEST(yaml, a_second_document_is_an_error) {
  EXPECT_EQ(problems("a: 1\n---\nb: 2\n"),
            "r.yaml:2:1: a second YAML document starts here; a file holds one document (remove the "
            "'---' line or split the file)");
  // One document with its optional start and end markers is fine.
  EXPECT_EQ(problems("---\na: 1\n...\n"), "");
}

TEST(yaml, an_alias_inside_the_collection_it_names_is_an_error) {
  EXPECT_NE(problems("a: &loop\n  b: *loop\n").find("r.yaml:2:6: alias '*loop' names a collection "
                                                     "that contains it (a cycle)"),
            std::string::npos);
  EXPECT_EQ(problems("a: &ok {x: 1}\nb: *ok\n"), "");
}

// ---- nesting depth --------------------------------------------------------------------

TEST(yaml, nesting_is_limited_before_the_recursive_parser_goes_deep) {
  const std::string why = "YAML nesting deeper than 64 levels (kMaxYamlDepth): mappings and lists nest at most 64 deep";
  // 100 000 '[' / '{a: ' (closed): the 65th collection is reported, at its column.
  EXPECT_EQ(problems(std::string(100000, '[') + std::string(100000, ']')), "r.yaml:1:65: " + why);
  EXPECT_EQ(problems(repeat("{a: ", 100000) + "1" + std::string(100000, '}')), "r.yaml:1:257: " + why);
  // Unclosed, yaml-cpp reads each '[' as a mapping holding a list (two levels), so the
  // limit is reached at the 33rd; either way an error, not a stack overflow.
  EXPECT_EQ(problems(std::string(100000, '[')), "r.yaml:1:33: " + why);
  EXPECT_NE(problems(repeat("{a: ", 100000)).find(why), std::string::npos);
  EXPECT_EQ(problems(repeat("- ", 100000) + "x\n"), "r.yaml:1:129: " + why);
  // Block mappings: level k starts on line k at column k.
  std::string block;
  for (int i = 0; i < 2000; ++i) block += std::string(static_cast<size_t>(i), ' ') + "k:\n";
  EXPECT_EQ(problems(block), "r.yaml:65:65: " + why);
  // Exactly the limit is fine.
  EXPECT_EQ(problems(std::string(64, '[') + std::string(64, ']')), "");
}

// ---- size -----------------------------------------------------------------------------

TEST(yaml, files_larger_than_the_limit_are_refused_without_reading_them) {
  fs::path d = scratch("size");
  const fs::path big = d / "big.yaml";
  write_file_atomic(big, "a: 1\n");
  fs::resize_file(big, kMaxYamlFileBytes + 1);  // sparse: nothing is written
  try {
    load_yaml_file(big);
    FAIL() << "a file over kMaxYamlFileBytes was read";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), big.string() + ": larger than 16 MiB, the limit on YAML files (kMaxYamlFileBytes)");
  }
  EXPECT_NE(problems(std::string(kMaxYamlFileBytes + 1, '#')).find("larger than 16 MiB"), std::string::npos);
}

// ---- inputs that are not regular files --------------------------------------------------

TEST(yaml, a_fifo_is_refused_without_blocking) {
  fs::path d = scratch("fifo");
  const fs::path fifo = d / "fifo.yaml";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // Nobody writes to it: a blocking open or read would hang the test.
  for (int pass = 0; pass < 2; ++pass) {
    try {
      if (pass == 0) load_yaml_file(fifo);
      else read_file(fifo);
      FAIL() << "a FIFO was read";
    } catch (const NotRegularFileError& e) {
      EXPECT_EQ(e.code(), ExitCode::kIo);
      EXPECT_FALSE(e.directory());
      EXPECT_EQ(std::string(e.what()), "cannot read '" + fifo.string() +
                                           "': it is a FIFO (named pipe), not a regular file (inputs "
                                           "are read from regular files only)");
    }
  }
  EXPECT_THROW(require_regular_file(fifo), NotRegularFileError);
  EXPECT_NO_THROW(require_regular_file(d / "missing"));
}

TEST(yaml, a_directory_is_refused_as_not_a_file) {
  fs::path d = scratch("dir");
  try {
    load_yaml_file(d);
    FAIL();
  } catch (const NotRegularFileError& e) {
    EXPECT_TRUE(e.directory());
    EXPECT_EQ(e.kind(), "a directory");
  }
  EXPECT_THROW(read_file("/dev/null"), NotRegularFileError);  // a character device
}
