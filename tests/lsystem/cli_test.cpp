// The sylva-lsystem executable: exit codes, messages, outputs (DESIGN.md "Errors and exit
// codes"): invalid grammar → 2 with file:line:col and no output; too many modules → 4.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pipeline/formats/module_string.h"
#include "tests/support/scratch_dir.h"

namespace fs = std::filesystem;

namespace {
std::string bin() {
  const char* d = std::getenv("SYLVA_BIN_DIR");
  return (d ? std::string(d) : std::string(SYLVA_BINARY_DIR) + "/bin") + "/sylva-lsystem";
}

struct Result {
  int code;  // -1 when killed by a signal
  std::string out, err;
};

std::string repeat(const std::string& s, size_t n) {
  std::string r;
  r.reserve(s.size() * n);
  for (size_t i = 0; i < n; ++i) r += s;
  return r;
}

class lsystem_cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = sylva::test::scratch_dir(std::string("lsystem_cli_") +
                                    ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }

  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  static std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  Result run(const std::string& args) {
    // A time limit, so that a hang fails the test instead of stalling the suite.
    std::string cmd = "cd '" + dir_.string() + "' && timeout 300 '" + bin() + "' " + args +
                      " > out.txt 2> err.txt";
    int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(dir_ / "out.txt"), slurp(dir_ / "err.txt")};
  }
  fs::path dir_;
};

const char* kAbop110 =
    "axiom: \"B(2)A(4,4)\"\nrules:\n  - \"A(x,y) : y <= 3 -> A(x*2, x+y)\"\n"
    "  - \"A(x,y) : y > 3 -> B(x)A(x/y, 0)\"\n  - \"B(x) : x < 1 -> C\"\n  - \"B(x) : x >= 1 -> B(x-1)\"\n";
}  // namespace

TEST_F(lsystem_cli, text_to_stdout) {
  write("g.yaml", kAbop110);
  Result r = run("g.yaml -n 2 -q");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "B(0)B(3)A(2,1)\n");
}

TEST_F(lsystem_cli, binary_file_and_cat) {
  write("g.yaml", kAbop110);
  Result r = run("g.yaml --iterations 4 -o out.mods -q");
  ASSERT_EQ(r.code, 0) << r.err;
  std::string bytes = slurp(dir_ / "out.mods");
  ASSERT_TRUE(sylva::is_module_binary(bytes));
  Result c = run("cat out.mods");
  EXPECT_EQ(c.code, 0) << c.err;
  EXPECT_EQ(c.out, "CB(1)A(8,7)\n");
  // text file -> cat prints the same; cat --format binary -o round-trips.
  ASSERT_EQ(run("g.yaml -n 4 --format text -o out.txt2 -q").code, 0);
  EXPECT_EQ(slurp(dir_ / "out.txt2"), "CB(1)A(8,7)\n");
  EXPECT_EQ(run("cat out.txt2").out, "CB(1)A(8,7)\n");
  ASSERT_EQ(run("cat out.txt2 --format binary -o again.mods").code, 0);
  EXPECT_EQ(slurp(dir_ / "again.mods"), bytes);
}

TEST_F(lsystem_cli, same_bytes_for_any_thread_count) {
  write("g.yaml",
        "axiom: A\nconstants:\n  a: [10, 20]\nrules:\n  - \"A -> (0.5) F(a)[+A]A\"\n"
        "  - \"A -> (0.5) F(a)A\"\n  - \"F(x) -> F(x*1.1)\"\n");
  ASSERT_EQ(run("g.yaml -n 12 --seed 5 --threads 1 --grain 100 -o t1.mods -q").code, 0);
  ASSERT_EQ(run("g.yaml -n 12 --seed 5 --threads 2 --grain 100 -o t2.mods -q").code, 0);
  ASSERT_EQ(run("g.yaml -n 12 --seed 5 --threads 2 -o t3.mods -q").code, 0);
  EXPECT_EQ(slurp(dir_ / "t1.mods"), slurp(dir_ / "t2.mods"));
  EXPECT_EQ(slurp(dir_ / "t1.mods"), slurp(dir_ / "t3.mods"));
  ASSERT_EQ(run("g.yaml -n 12 --seed 6 -o t4.mods -q").code, 0);
  EXPECT_NE(slurp(dir_ / "t1.mods"), slurp(dir_ / "t4.mods"));
}

TEST_F(lsystem_cli, bad_grammars_exit_2_with_location_and_write_nothing) {
  struct Case {
    const char* name;
    const char* yaml;
    const char* where;
    const char* what;
  };
  const Case cases[] = {
      {"brackets", "axiom: A\nrules:\n  - \"A -> F[+A\"\n", "brackets.yaml:3:12:", "unbalanced '['"},
      {"function", "axiom: \"A(1)\"\nrules:\n  - \"A(x) -> A(sine(x))\"\n", "function.yaml:3:16:",
       "unknown function 'sine' (did you mean 'sin'?)"},
      {"arity", "axiom: \"A(1)\"\nrules:\n  - \"A(x) -> A(x, 2)\"\n", "arity.yaml:3:14:",
       "module 'A' has 2 parameters here"},
      {"undefined", "axiom: \"A(1)\"\nrules:\n  - \"A(x) -> A(y)\"\n", "undefined.yaml:3:16:",
       "undefined name 'y'"},
      {"syntax", "axiom: A\nrules:\n  - \"A -> B(1,)\"\n", "syntax.yaml:3:15:",
       "expected an expression, found ')'"},
      {"key", "axiom: A\nrulse: []\n", "key.yaml:2:1:", "did you mean 'rules'?"},
  };
  for (const Case& c : cases) {
    std::string file = std::string(c.name) + ".yaml";
    write(file, c.yaml);
    Result r = run(file + " -n 3 -o out.mods");
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.where), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.what), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "out.mods")) << c.name;
  }
  // Result-time faults are invalid input too.
  write("div.yaml", "axiom: \"A(1)\"\nrules:\n  - \"A(x) -> A(x - 1) F(1 / x)\"\n");
  Result r = run("div.yaml -n 3 -o out.mods");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("div.yaml:3:6: rule \"A(x) -> A(x - 1) F(1 / x)\": division by zero"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.mods"));
  // Command-line mistakes.
  write("ok.yaml", kAbop110);
  EXPECT_EQ(run("ok.yaml").code, 2);                           // no -n
  EXPECT_EQ(run("ok.yaml -n 2 --format json").code, 2);
  EXPECT_EQ(run("ok.yaml -n 2 --set constants.q=1").code, 2);  // no such constant
  EXPECT_EQ(run("missing.yaml -n 2").code, 3);                 // unreadable: I/O
}

TEST_F(lsystem_cli, max_modules_exit_4_and_nothing_written) {
  write("g.yaml", "axiom: A\nrules:\n  - \"A -> AA\"\n");
  write("old.mods", "previous");
  Result r = run("g.yaml -n 20 --max-modules 100000 -o old.mods");
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("iteration 17 of 20 would produce more than 100000 modules"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--max-modules"), std::string::npos);
  EXPECT_EQ(slurp(dir_ / "old.mods"), "previous") << "an earlier output is not damaged";
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  EXPECT_EQ(run("g.yaml -n 16 --max-modules 100000 -o new.mods -q").code, 0);
  EXPECT_TRUE(fs::exists(dir_ / "new.mods"));
}

TEST_F(lsystem_cli, help_lists_options_with_defaults) {
  Result r = run("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* s : {"--iterations", "--max-modules", "50000000", "--max-iterations", "1000",
                        "--format", "--seed", "--threads", "--set", "--model", "cat"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
}

TEST_F(lsystem_cli, species_file_and_set) {
  write("oak.yaml",
        "name: oak\necology:\n  density: 0.5\ngrammar:\n  axiom: A\n  constants:\n    n: 2\n"
        "  rules:\n    - \"A -> @repeat(i, n) F @end A\"\n");
  Result r = run("oak.yaml -n 2 -q");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "FFFFA\n");
  r = run("oak.yaml -n 2 -q --set constants.n=1");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "FFA\n");
}

TEST_F(lsystem_cli, deep_nesting_exits_2_with_the_location) {
  // Nested expressions deeper than kMaxExpressionDepth (256) stop at the character that opens
  // level 257; texts over kMaxTextBytes (1 MiB) are refused whole. Never a stack overflow.
  const std::string too_deep =
      ": expression nested too deeply: more than 256 levels (each parenthesis, call, index, "
      "unary operator, '^' and '?:' opens one; GRAMMAR.md \xC2\xA7" "9)";
  struct Case {
    const char* kind;
    size_t n;
    std::string expr;
    std::string where;  // file:line:col and the start of the message
  };
  std::vector<Case> cases;
  for (size_t n : {5000, 100000, 1000000}) {
    std::string paren = repeat("(", n) + "1" + repeat(")", n);
    std::string neg = repeat("-", n) + "1";
    std::string pow = "1" + repeat("^1", n);
    auto expect = [&](const std::string& e, int col) {
      if (e.size() + 3 > (size_t{1} << 20))
        return ":1:8: 'axiom' is " + std::to_string(e.size() + 3) + " bytes long";
      return ":1:" + std::to_string(col) + too_deep;
    };
    cases.push_back({"paren", n, paren, expect(paren, 11 + 256)});
    cases.push_back({"neg", n, neg, expect(neg, 11 + 256)});
    cases.push_back({"pow", n, pow, expect(pow, 11 + 2 * 257 - 1)});
  }
  for (const Case& c : cases) {
    std::string name = std::string(c.kind) + "_" + std::to_string(c.n);
    write(name + ".yaml", "axiom: \"F(" + c.expr + ")\"\nrules:\n  - \"F(x) -> F(x + 1)\"\n");
    for (const char* out : {"", " -o out.mods"}) {
      Result r = run(name + ".yaml -n 1" + out);
      EXPECT_EQ(r.code, 2) << name << out << ": " << r.err.substr(0, 300);
      EXPECT_NE(r.err.find(name + ".yaml" + c.where), std::string::npos)
          << name << ": " << r.err.substr(0, 300);
      EXPECT_EQ(r.out, "") << name;
      EXPECT_FALSE(fs::exists(dir_ / "out.mods")) << name;
    }
  }
}

TEST_F(lsystem_cli, iteration_limit_exits_4_before_any_work) {
  write("one.yaml", "axiom: A\nrules:\n  - \"A -> A\"\n");
  Result r = run("one.yaml -n 2000000000 -o out.mods");
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("2000000000 iterations is more than the limit of 1000; raise it with "
                       "--max-iterations"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.mods"));
  EXPECT_EQ(run("one.yaml -n 1001 -q").code, 4);
  r = run("one.yaml -n 1001 --max-iterations 1001 -q");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "A\n");
  EXPECT_EQ(run("one.yaml -n 5 --max-iterations -1").code, 2);
}

TEST_F(lsystem_cli, species_names_key_the_random_streams) {
  auto species = [](const std::string& name) {
    return "name: " + name + "\ngrammar:\n  axiom: \"@repeat(i, 30) A @end\"\n"
           "  constants:\n    a: [0, 1]\n  rules:\n    - \"A -> (0.5) F(a)[+A]A\"\n"
           "    - \"A -> (0.5) F(a)A\"\n";
  };
  write("oak.yaml", species("oak"));
  write("pine.yaml", species("pine"));
  fs::create_directories(dir_ / "lsystem" / "oak");
  write("lsystem/oak/species.yaml", species("oak"));
  ASSERT_EQ(run("oak.yaml -n 5 --seed 4 --model 1 --threads 1 -o a1.mods -q").code, 0);
  ASSERT_EQ(run("oak.yaml -n 5 --seed 4 --model 1 --threads 2 --grain 3 -o a2.mods -q").code, 0);
  ASSERT_EQ(run("lsystem/oak/species.yaml -n 5 --seed 4 --model 1 -o a3.mods -q").code, 0);
  ASSERT_EQ(run("pine.yaml -n 5 --seed 4 --model 1 -o p.mods -q").code, 0);
  EXPECT_EQ(slurp(dir_ / "a1.mods"), slurp(dir_ / "a2.mods"));
  EXPECT_EQ(slurp(dir_ / "a1.mods"), slurp(dir_ / "a3.mods"));
  EXPECT_NE(slurp(dir_ / "a1.mods"), slurp(dir_ / "p.mods"));
}

TEST_F(lsystem_cli, non_ascii_symbols_are_reported_whole) {
  write("utf.yaml", "axiom: A\nrules:\n  - \"A -> F\xC3\xA9\"\n");
  Result r = run("utf.yaml -n 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("utf.yaml:3:12: '\xC3\xA9' (U+00E9) is not a module symbol"),
            std::string::npos)
      << r.err;
}
