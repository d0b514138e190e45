// plants.csv (FORMATS.md "Plant list"): round trip, the version line, and every check of
// the reader with its file:line:col.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pipeline/core/error.h"
#include "pipeline/formats/plants_csv.h"

using namespace sylva;

namespace {

std::vector<PlantRow> sample() {
  std::vector<PlantRow> rows(3);
  rows[0] = {0, "oak", -12.5, 3.25, 40, 120, 3, 9, 1, 1.02, 4.7, 0.81, 14.2, 4.1, 5.5, 14.2, 0.31};
  rows[1] = {7, "pine", 0.1, -0.0, 49.999, 0, 0, 5, 0, 0.5, 0, 0, 0.25, 0.1, 0.05, 0.25, 0.01};
  rows[2] = {1073741823, "oak", 50, 1e-300, -50, 400, 5, 11, 3, 3, 6.283185307179586 - 1e-9, 1, 30,
             7, 10, 30, 0.9};
  return rows;
}

const char* kHead =
    "# sylva plants.csv 1\n"
    "id,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,"
    "crown_radius,crown_bottom,crown_top,trunk_radius\n";
const char* kRow = "0,oak,1,2,3,10,1,7,0,1,0.5,0.5,10,2,3,10,0.2";

// The message of the InputError parsing `text` throws ("" when it parses).
std::string problem(const std::string& text, const PlantsCheck& check = {}) {
  try {
    parse_plants_csv(text, "plants.csv", check);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// `kRow` with field `column` (0-based) replaced by `value`.
std::string row_with(size_t column, const std::string& value) {
  std::string row = kRow, out;
  size_t c = 0, start = 0;
  for (size_t i = 0; i <= row.size(); ++i)
    if (i == row.size() || row[i] == ',') {
      out += (c == column ? value : row.substr(start, i - start));
      if (i < row.size()) out += ',';
      ++c, start = i + 1;
    }
  return out;
}

}  // namespace

TEST(plants_csv, round_trip_is_exact) {
  std::vector<PlantRow> rows = sample();
  std::string text = format_plants_csv(rows);
  EXPECT_EQ(text.substr(0, 21), "# sylva plants.csv 1\n");
  std::vector<PlantRow> back = parse_plants_csv(text, "p.csv");
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(back[i], rows[i]) << i;
  EXPECT_EQ(format_plants_csv(back), text);
  // CRLF line ends and no final newline read the same
  std::string crlf;
  for (char c : text) crlf += (c == '\n') ? std::string("\r\n") : std::string(1, c);
  crlf.resize(crlf.size() - 2);
  EXPECT_EQ(parse_plants_csv(crlf, "p.csv"), rows);
  EXPECT_TRUE(parse_plants_csv(format_plants_csv({}), "p.csv").empty());
}

TEST(plants_csv, version_line_and_header_are_required) {
  std::string old = std::string(kHead).substr(21) + kRow + "\n";  // header, no version line
  EXPECT_NE(problem(old).find("plants.csv:1:1: no version line"), std::string::npos) << problem(old);
  EXPECT_NE(problem(old).find("rerun the ecosystem stage"), std::string::npos);
  EXPECT_NE(problem("").find("plants.csv:1:1: empty file"), std::string::npos);
  EXPECT_NE(problem("hello\n").find("not a Sylva plant list"), std::string::npos);
  std::string newer = "# sylva plants.csv 2\n" + std::string(kHead).substr(21);
  EXPECT_NE(problem(newer).find("plants.csv:1:20: plants.csv version 2 is newer than this sylva reads (1)"),
            std::string::npos)
      << problem(newer);
  EXPECT_NE(problem("# sylva plants.csv x\n").find("bad format version 'x'"), std::string::npos);
  EXPECT_NE(problem("# sylva plants.csv 1\nid,species,x\n").find("plants.csv:2:1: the header"),
            std::string::npos);
}

TEST(plants_csv, every_violation_names_line_column_and_field) {
  const std::string h = kHead;
  EXPECT_EQ(problem(h + kRow + "\n"), "");
  struct Case {
    size_t column;
    std::string value;
    std::string expect;  // substring of the message, starting at the location
  };
  // column offsets of kRow's fields: 0,oak,1,2,3,10,1,7,0,1,0.5,0.5,10,2,3,10,0.2
  const std::vector<Case> cases = {
      {0, "x", "plants.csv:3:1: column 'id': 'x' is not an integer"},
      {0, "-1", "plants.csv:3:1: column 'id': -1 is outside 0..1073741823"},
      {0, "1073741824", "column 'id': 1073741824 is outside 0..1073741823"},
      {1, "../oak", "plants.csv:3:3: column 'species': '../oak' contains '/'"},
      {1, "", "column 'species': '' is empty"},
      {2, "nan", "plants.csv:3:7: column 'x': 'nan' is not a finite number"},
      {2, "inf", "column 'x': 'inf' is not a finite number"},
      {2, "1e999", "column 'x': '1e999' is not a finite number"},
      {3, "", "plants.csv:3:9: column 'y': '' is not a finite number"},
      {5, "1.5", "column 'age': '1.5' is not an integer"},
      {6, "-2", "column 'growth_stage': -2 is outside 0..2147483647"},
      {8, "99999999999", "column 'variant': 99999999999 is outside"},
      {9, "0", "column 'scale': 0 is outside (0, inf)"},
      {10, "7", "column 'yaw': 7 is outside [0, 2pi)"},
      {11, "1.5", "column 'viability': 1.5 is outside [0, 1]"},
      {12, "-1", "column 'height': -1 is outside [0, inf)"},
      {16, "-0.1", "column 'trunk_radius': -0.1 is outside [0, inf)"},
      {15, "2", "column 'crown_top': 2 is below crown_bottom 3"},
  };
  for (const Case& c : cases) {
    std::string msg = problem(h + row_with(c.column, c.value) + "\n");
    EXPECT_NE(msg.find(c.expect), std::string::npos) << "column " << c.column << " = '" << c.value
                                                     << "': " << msg;
  }
  EXPECT_NE(problem(h + "0,oak,1\n").find("plants.csv:3:8: 3 fields, expected 17"), std::string::npos);
  EXPECT_NE(problem(h + kRow + ",9\n").find("18 fields, expected 17"), std::string::npos);
  EXPECT_NE(problem(h + kRow + "\n\n" + row_with(0, "5") + "\n").find("plants.csv:4:1: empty line"),
            std::string::npos);
  EXPECT_EQ(problem(h + kRow + "\n\n\n"), "");  // blank lines at the end are fine
}

TEST(plants_csv, ids_are_unique_and_ascending) {
  const std::string h = kHead;
  std::string dup = h + kRow + "\n" + kRow + "\n";
  EXPECT_NE(problem(dup).find("plants.csv:4:1: column 'id': 0 repeats the previous row's id 0"),
            std::string::npos)
      << problem(dup);
  std::string down = h + row_with(0, "5") + "\n" + row_with(0, "4") + "\n";
  EXPECT_NE(problem(down).find("column 'id': 4 is lower than the previous row's id 5"), std::string::npos);
  EXPECT_EQ(problem(h + row_with(0, "5") + "\n" + row_with(0, "9") + "\n"), "");  // gaps are fine
}

TEST(plants_csv, positions_inside_the_terrain_and_known_species) {
  const std::string h = kHead;
  PlantsCheck check;
  check.terrain_width = 100;
  check.species = std::vector<std::string>{"oak", "pine"};
  EXPECT_EQ(problem(h + row_with(2, "50") + "\n", check), "");   // the edge is inside
  EXPECT_EQ(problem(h + row_with(4, "-50") + "\n", check), "");
  std::string out = problem(h + row_with(2, "50.001") + "\n", check);
  EXPECT_NE(out.find("plants.csv:3:7: column 'x': 50.001 is outside the terrain [-50, 50]"), std::string::npos) << out;
  EXPECT_NE(problem(h + row_with(4, "-51") + "\n", check).find("column 'z': -51 is outside the terrain"),
            std::string::npos);
  std::string sp = problem(h + row_with(1, "oaks") + "\n", check);
  EXPECT_NE(sp.find("column 'species': 'oaks' is not a species of the recipe (did you mean 'oak'?)"),
            std::string::npos)
      << sp;
}

TEST(plants_csv, all_problems_are_reported_together_up_to_a_cap) {
  std::string text = kHead;
  for (int i = 0; i < 50; ++i) text += row_with(0, "x") + "\n";
  std::string msg = problem(text);
  EXPECT_NE(msg.find("plants.csv:3:1"), std::string::npos);
  EXPECT_NE(msg.find("plants.csv:22:1"), std::string::npos);  // 20 listed
  EXPECT_EQ(msg.find("plants.csv:23:1"), std::string::npos);
  EXPECT_NE(msg.find("... and 30 more problem(s)"), std::string::npos) << msg;
}

TEST(plants_csv, every_prefix_of_a_file_is_either_a_valid_shorter_list_or_an_error) {
  std::string text = format_plants_csv(sample());
  const size_t rows_start = text.find('\n', 21) + 1;
  for (size_t n = 0; n < text.size(); ++n) {
    std::string prefix = text.substr(0, n);
    try {
      auto rows = parse_plants_csv(prefix, "p.csv");
      // A prefix that parses ends at a row boundary or cuts a row into valid numbers; it
      // never yields more rows than the file, and the complete rows are the file's.
      ASSERT_GE(n, rows_start - 1) << n;
      ASSERT_LE(rows.size(), 3u);
      for (size_t i = 0; i + 1 < rows.size(); ++i) EXPECT_EQ(rows[i], sample()[i]) << n;
    } catch (const InputError&) {
    }
  }
}
